"""Chapter 05: the BoundExplorer's callbacks driven by its controls in plain pytest, checked against a
direct evaluation of |L/(1+L)| over the template (the exercise's self-checks: tests/test_ex05.py)."""
import re

import numpy as np
import pytest

from qftedu import bounds, specs
from qftedu.cases import horowitz
from qftedu.widgets import BoundExplorer

TPL, T_U, T_L = horowitz.template(), horowitz.tracking_upper, horowitz.tracking_lower


def direct(w, phase_deg, mag_db):
    """Spread and largest 20·log10|T| (dB) over the template, by direct evaluation."""
    i = int(np.flatnonzero(np.isclose(TPL.w, w))[0])
    L = 10 ** (mag_db / 20) * np.exp(1j * np.radians(phase_deg)) * TPL.points[i] / TPL.points[i, 0]
    T = 20 * np.log10(np.abs(L / (1 + L)))
    return T.max() - T.min(), T.max()


def numbers(html):
    return [float(x) for x in re.findall(r"(-?\d+\.\d+) dB", html.replace("−", "-"))]


@pytest.fixture(scope="module")
def explorer():
    return BoundExplorer()


def place(explorer, spec, w, phase, mag):
    """Set the explorer's controls as a student would: spec, frequency, then L0's phase and gain."""
    explorer.spec.value = spec
    explorer.frequency.value = w
    explorer.phase.value = phase
    explorer.mag.value = mag


@pytest.mark.parametrize("w, phase, mag", [(1.0, -150.0, 8.0), (2.0, -140.0, -1.8), (0.5, -200.0, 31.0),
                                           (10.0, -180.0, 2.0), (5.0, -100.0, -12.3)])
def test_tracking_readout_matches_direct_evaluation(explorer, w, phase, mag):
    place(explorer, "tracking", w, phase, mag)
    spread, top = direct(w, phase, mag)
    delta = float(specs.allowed_spread_db(T_U, T_L, [w])[0])
    assert explorer.spread_db == pytest.approx(spread, abs=1e-9)
    assert explorer.max_T_db == pytest.approx(top, abs=1e-9)
    assert explorer.limit_db == pytest.approx(delta)
    assert explorer.excess_db == pytest.approx(spread - delta, abs=1e-9)
    text = explorer.readout.value
    assert f"{spread:.2f} dB" in text and f"δ = {delta:.2f} dB" in text
    word = "meets" if spread <= delta else "violates"
    assert word in text and f"by {abs(spread - delta):.2f} dB" in text
    # the bound's verdict agrees with the direct one (away from its edges)
    if abs(spread - delta) > 1e-3:
        assert explorer.forbidden == (spread > delta)
        assert ("inside" in text) == (spread > delta)


@pytest.mark.parametrize("w, phase, mag", [(0.1, -180.0, 10.0), (2.0, -180.0, 20.0), (100.0, -170.0, -30.0),
                                           (15.0, -220.0, -6.0)])
def test_margin_readout_matches_direct_evaluation(explorer, w, phase, mag):
    place(explorer, "margin", w, phase, mag)
    _, top = direct(w, phase, mag)
    m_db = 20 * np.log10(1.2)
    assert explorer.max_T_db == pytest.approx(top, abs=1e-9)
    assert explorer.excess_db == pytest.approx(top - m_db, abs=1e-9)
    text = explorer.readout.value
    assert f"largest |T| over the 17 template points {top:.2f} dB" in text
    assert ("meets" if top <= m_db else "violates") in text
    if abs(top - m_db) > 1e-3:
        assert explorer.forbidden == (top > m_db)


def test_bound_marks_are_the_bound_edges_and_the_template_follows(explorer):
    explorer.spec.value = "tracking"
    explorer.frequency.value = 2.0
    explorer.phase.value = -140.0
    explorer.mag.value = 0.0
    bs = bounds.tracking(TPL.at(3), T_U, T_L)
    j = int(np.flatnonzero(bs.phases == -140.0)[0])
    keep = ~np.isnan(bs.lo[0][j])
    expected = list(zip(bs.lo[0][j][keep], bs.hi[0][j][keep]))
    assert len(explorer.band_edges) == 2  # one of the phases with two forbidden bands
    np.testing.assert_allclose(np.array(explorer.band_edges), np.array(expected), atol=1e-9)
    dots = explorer.edge_dots.get_offsets()
    finite = sorted(e for band in expected for e in band if np.isfinite(e))
    np.testing.assert_allclose(np.sort(dots[:, 1]), finite, atol=1e-9)
    np.testing.assert_allclose(dots[:, 0], -140.0)
    # the template: the nominal sits on (phase, mag), every point at L0·p/p0
    explorer.mag.value = 4.0
    pts = explorer.tpl_dots.get_offsets()[:TPL.n]
    ratio = TPL.points[3] / TPL.points[3, 0]
    np.testing.assert_allclose(pts[:, 1], 4.0 + 20 * np.log10(np.abs(ratio)), atol=1e-9)
    np.testing.assert_allclose(pts[:, 0], -140.0 + np.angle(ratio, deg=True), atol=1e-9)
    np.testing.assert_allclose(explorer.L, 10 ** 0.2 * np.exp(1j * np.radians(-140.0)) * ratio)
    # the scan panel evaluates the spec along the current phase
    x, y = explorer.scan_line.get_data()
    k = int(np.argmin(np.abs(x - 10.0)))
    assert y[k] == pytest.approx(direct(2.0, -140.0, x[k])[0], abs=1e-9)


def test_the_bound_line_is_the_stay_above_line_where_single_valued(explorer):
    explorer.spec.value = "margin"
    explorer.frequency.value = 1.0
    explorer.phase.value = -180.0
    ph, mg = explorer.above_line.get_data()
    ok = np.isfinite(mg) & (ph == -180.0)
    assert ok.any()
    bs = explorer.margin_bounds
    assert np.nanmax(mg[ok]) == pytest.approx(bs.hi[2][180][0])


def test_no_tracking_spec_above_ten_rad_s(explorer):
    explorer.spec.value = "tracking"
    explorer.frequency.value = 15.0
    assert explorer.bound_set is None and explorer.excess_db is None
    assert "no tracking specification" in explorer.readout.value
    explorer.spec.value = "margin"
    assert explorer.bound_set is explorer.margin_bounds and explorer.excess_db is not None


def test_update_is_fast(explorer):
    import time

    explorer._redraw = lambda: None  # the kernel-side work only (the draw is the browser's)
    explorer.spec.value = "tracking"
    explorer.frequency.value = 2.0
    times = []
    for k in range(40):
        t0 = time.perf_counter()
        explorer.phase.value = -300.0 + 5 * k
        times.append(time.perf_counter() - t0)
    del explorer._redraw
    assert np.median(times) < 0.03

