"""M/N circles and contours against direct evaluation of T = L/(1+L)."""
import numpy as np
import pytest

from qftedu import nichols


def closed_loop(phase_deg, mag_db):
    L = 10 ** (np.asarray(mag_db) / 20) * np.exp(1j * np.radians(phase_deg))
    return L / (1 + L)


@pytest.mark.parametrize("M", [0.3, 0.7, 0.999, 1.001, 1.2, 2.0, 5.0])
def test_m_circle_points_have_closed_loop_magnitude_M(M):
    c, r = nichols.m_circle(M)
    L = complex(c) + r * np.exp(1j * np.linspace(0, 2 * np.pi, 101))
    np.testing.assert_allclose(np.abs(L / (1 + L)), M, rtol=1e-9)
    x, y = c  # the centre also unpacks as coordinates
    assert y == 0 and (x < -0.5 if M > 1 else x > 0)


def test_m_circle_of_one_is_a_line():
    with pytest.raises(ValueError, match="Re L = -1/2"):
        nichols.m_circle(1.0)


@pytest.mark.parametrize("bad", [0, -1.2, np.nan, np.inf])
def test_m_must_be_positive(bad):
    with pytest.raises(ValueError, match="positive"):
        nichols.m_circle(bad)
    with pytest.raises(ValueError, match="positive"):
        nichols.m_contour(bad)


def test_m_must_be_a_number():
    with pytest.raises(TypeError, match="number"):
        nichols.m_contour("1.2")


@pytest.mark.parametrize("N", [-5, -45, -90, -135, -170, 30, -300])
def test_n_circle_points_have_closed_loop_phase_N(N):
    c, r = nichols.n_circle(N)
    L = complex(c) + r * np.exp(1j * np.linspace(0.01, 2 * np.pi - 0.01, 101))
    ang = np.angle(L / (1 + L), deg=True)
    # the circle is the locus tan(arg T) = tan N: arg T = N or N ± 180°
    d = (ang - N) % 180
    np.testing.assert_allclose(np.minimum(d, 180 - d), 0, atol=1e-7)


def test_n_circle_rejects_real_axis():
    for N in (0, -180, 360):
        with pytest.raises(ValueError, match="real axis"):
            nichols.n_circle(N)


@pytest.mark.parametrize("M", [0.2, 0.5, 0.9, 1.0, 1.05, 1.2, 3.0])
def test_m_contour_is_exact(M):
    p, m = nichols.m_contour(M)
    ok = ~np.isnan(p)
    assert ok.sum() > 500
    assert np.all((p[ok] >= -360) & (p[ok] <= 0))
    T = closed_loop(p[ok], m[ok])
    np.testing.assert_allclose(20 * np.log10(np.abs(T)), 20 * np.log10(M), atol=1e-6)


def test_m_contour_three_cases():
    # M > 1: closed, symmetric about −180°, over −180° ± arcsin(1/M)
    p, m = nichols.m_contour(1.2)
    assert not np.isnan(p).any()
    assert np.min(p) == pytest.approx(-180 - np.degrees(np.arcsin(1 / 1.2)), abs=1e-3)
    assert np.max(p) == pytest.approx(-180 + np.degrees(np.arcsin(1 / 1.2)), abs=1e-3)
    assert (p[0], m[0]) == pytest.approx((p[-1], m[-1]))
    # the reference numbers for M = 1.2
    assert np.max(m) == pytest.approx(15.563, abs=1e-3)
    assert np.min(m) == pytest.approx(-5.264, abs=1e-3)
    assert nichols.gain_margin_db(1.2) == pytest.approx(5.26, abs=0.005)
    assert nichols.phase_margin_deg(1.2) == pytest.approx(49.25, abs=0.005)
    # M = 1: open, asymptotes at −270° and −90°, magnitude rising without bound
    p, m = nichols.m_contour(1.0)
    assert np.min(p) == pytest.approx(-270, abs=0.01) and np.max(p) == pytest.approx(-90, abs=0.01)
    assert np.max(m) > 90 and np.min(m) == pytest.approx(-6.0206, abs=1e-3)
    # M < 1: open, from 0° to −360°, lowest at −180°
    p, m = nichols.m_contour(0.5)
    ok = ~np.isnan(p)
    assert np.nanmin(p) == pytest.approx(-360) and np.nanmax(p) == pytest.approx(0, abs=1e-9)
    assert p[ok][np.argmin(m[ok])] == pytest.approx(-180, abs=0.5)


@pytest.mark.parametrize("N", [-1, -10, -45, -90, -150, -210, -300, -359])
def test_n_contour_is_exact(N):
    p, m = nichols.n_contour(N)
    ok = ~np.isnan(p)
    T = closed_loop(p[ok], m[ok])
    err = (np.angle(T, deg=True) - N + 180) % 360 - 180
    np.testing.assert_allclose(err, 0, atol=1e-6)
    # it ends at the critical point
    assert p[ok][-1] == pytest.approx(-180, abs=0.01) and m[ok][-1] == pytest.approx(0, abs=0.01)


def brute_peak(L, w):
    T = np.array([complex(L(1j * wk)) for wk in w])
    T = np.abs(T / (1 + T))
    return T.max(), w[T.argmax()]


def test_closed_loop_peak_second_order(s):
    # L = wn²/(s(s + 2ζwn)) gives T = wn²/(s² + 2ζwn s + wn²)
    for zeta, wn in [(0.2, 1.0), (0.5, 3.0), (0.6, 0.1)]:
        L = wn ** 2 / (s * (s + 2 * zeta * wn))
        Mp, wp = nichols.closed_loop_peak(L)
        assert Mp == pytest.approx(1 / (2 * zeta * np.sqrt(1 - zeta ** 2)), rel=1e-8)
        assert wp == pytest.approx(wn * np.sqrt(1 - 2 * zeta ** 2), rel=1e-5)


def test_closed_loop_peak_against_brute_force(s):
    L = 5 / (s * (s + 1) * (s + 5))
    w = np.linspace(0.01, 5, 200001)
    Mp_b, wp_b = brute_peak(L, w)
    Mp, wp = nichols.closed_loop_peak(L)
    assert Mp == pytest.approx(Mp_b, rel=1e-7) and wp == pytest.approx(wp_b, abs=1e-3)


def test_closed_loop_peak_at_dc_and_unstable(s):
    Mp, wp = nichols.closed_loop_peak(0.5 / (s + 1))
    assert (Mp, wp) == (pytest.approx(1 / 3), 0.0)
    with pytest.raises(ValueError, match="unstable"):
        nichols.closed_loop_peak(50 / (s * (s + 1) * (s + 5)))


def test_bandwidth(s):
    assert nichols.bandwidth(4 / s) == pytest.approx(4 * np.sqrt(10 ** 0.3 - 1), rel=1e-9)  # T = 4/(s+4)
    # type 0: T = 1/(s + 2), DC gain 1/2; -3 dB below it at ω = 2·sqrt(10**0.3 − 1) ≈ 2
    bw = nichols.bandwidth(1 / (s + 1))
    L = 1 / (s + 1)
    T = lambda w: abs(complex(L(1j * w)) / (1 + complex(L(1j * w))))  # noqa: E731
    assert 20 * np.log10(T(bw) / T(0)) == pytest.approx(-3.0, abs=1e-9)
    wn, zeta = 2.0, 0.4
    bw = nichols.bandwidth(wn ** 2 / (s * (s + 2 * zeta * wn)))
    exact = wn * np.sqrt(1 - 2 * zeta ** 2 + np.sqrt((1 - 2 * zeta ** 2) ** 2 + 10 ** 0.3 - 1))
    assert bw == pytest.approx(exact, rel=1e-8)
    with pytest.raises(ValueError, match="positive"):
        nichols.bandwidth(1 / s, drop_db=-3)


def test_peak_and_bandwidth_with_imaginary_axis_poles(s):
    L = 2 * (s + 1) / (s ** 2 + 4)  # T = 2(s+1)/(s² + 2s + 6), stable
    Mp, wp = nichols.closed_loop_peak(L)
    w = np.linspace(0.0, 10, 400001)
    T = np.abs(2 * (1j * w + 1) / ((1j * w) ** 2 + 2j * w + 6))
    assert Mp == pytest.approx(T.max(), rel=1e-8) and wp == pytest.approx(w[T.argmax()], abs=1e-3)
    bw = nichols.bandwidth(L)
    assert 20 * np.log10(np.interp(bw, w, T) / T[0]) == pytest.approx(-3, abs=1e-3)
