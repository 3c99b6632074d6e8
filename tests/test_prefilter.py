"""The prefilter band against a brute-force check over a dense family grid."""
import control
import numpy as np
import pytest

from qftedu import prefilter
from qftedu.cases import horowitz

s = control.tf("s")
G = (3.0787e6 * s ** 2 + 3.5365e8 * s + 3.8529e8) / (s ** 3 + 1.5288e3 * s ** 2 + 1.0636e6 * s + 4.2810e7)
F_PUBLISHED = 1 / (s ** 2 / 16 + 1.4 * s / 4 + 1)
W = np.array([0.5, 1.0, 2.0, 5.0, 10.0])


def dense_closed_loops(K, w, n=40):
    tpl = horowitz.plant.template(w, "grid", n=n)
    L0 = np.array([complex((K * horowitz.plant.tf())(1j * x)) for x in w])
    L = L0[:, None] * tpl.points / tpl.nominal_values[:, None]
    return 20 * np.log10(np.abs(L / (1 + L)))


def test_band_against_brute_force():
    tpl = horowitz.plant.template(W, "grid", n=40)
    f_lo, f_hi = prefilter.allowed_band_db(tpl, G, horowitz.tracking_upper, horowitz.tracking_lower)
    T = dense_closed_loops(G, W)
    up = 20 * np.log10(np.abs(horowitz.tracking_upper(1j * W)))
    lo = 20 * np.log10(np.abs(horowitz.tracking_lower(1j * W)))
    # any F gain in the band keeps every plant's |F T| in the corridor; just outside, some plant leaves it
    for i in range(W.size):
        for g, inside in ((f_lo[i] + 1e-6, True), (f_hi[i] - 1e-6, True), (f_lo[i] - 0.01, False), (f_hi[i] + 0.01, False)):
            ok = np.all((T[i] + g >= lo[i] - 1e-9) & (T[i] + g <= up[i] + 1e-9))
            assert ok == inside, (W[i], g)


def test_published_prefilter_lies_in_the_band_and_fit_finds_one():
    tpl = horowitz.plant.template(W, "grid", n=20)
    band = prefilter.allowed_band_db(tpl, G, horowitz.tracking_upper, horowitz.tracking_lower)
    gF = 20 * np.log10(np.abs(F_PUBLISHED(1j * W)))
    assert np.all((band[0] - 0.01 <= gF) & (gF <= band[1] + 0.01))
    F = prefilter.fit(W, band, order=2)
    assert control.dcgain(F) == pytest.approx(1.0)
    gF = 20 * np.log10(np.abs(F(1j * W)))
    assert np.all((band[0] <= gF + 1e-9) & (gF <= band[1] + 1e-9))
    # the fitted F works on a denser family than it was fitted on
    T = dense_closed_loops(G, W, n=60)
    up = 20 * np.log10(np.abs(horowitz.tracking_upper(1j * W)))
    lo = 20 * np.log10(np.abs(horowitz.tracking_lower(1j * W)))
    assert np.all((T + gF[:, None] >= lo[:, None] - 0.02) & (T + gF[:, None] <= up[:, None] + 0.02))


def test_empty_band_names_the_frequency():
    tpl = horowitz.plant.template(W, "grid", n=10)
    with pytest.raises(ValueError, match="ω = .* rad/s"):
        prefilter.allowed_band_db(tpl, 0.01 * G, horowitz.tracking_upper, horowitz.tracking_lower)
