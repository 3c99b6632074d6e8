"""Bode's gain–phase relation against exact phases of minimum-phase systems."""
import control
import numpy as np
import pytest

from qftedu import bode
from qftedu.systems import frequency_response, phase_deg


def test_first_order_reference():
    """1/(s+1) on [0.01, 100]: −45.000° at ω = 1 (by symmetry the piecewise-linear gain is exact
    there); elsewhere the error is the interpolation's, second order in the grid spacing."""
    s = control.tf("s")
    G = 1 / (s + 1)
    errors = []
    for per_decade in (10, 20, 40):
        w = np.logspace(-2, 2, 4 * per_decade + 1)
        gain = 20 * np.log10(np.abs(frequency_response(G, w)))
        ph = bode.phase_from_gain(w, gain, slope_lo_db=0.0, slope_hi_db=-20.0)
        assert ph[2 * per_decade] == pytest.approx(-45.0, abs=1e-9)
        errors.append(np.max(np.abs(ph - phase_deg(G, w))))
    assert errors[0] < 0.07 and errors[1] < 0.02 and errors[2] < 0.005
    assert errors[0] / errors[1] > 3.5 and errors[1] / errors[2] > 3.5  # second-order convergence


def test_phi_limits_and_oddness():
    assert bode.phi(0.0) == pytest.approx(0.0, abs=1e-12)
    assert bode.phi(50.0) == pytest.approx(np.pi ** 2 / 4)
    np.testing.assert_allclose(bode.phi(-np.array([0.3, 2.0])), -bode.phi(np.array([0.3, 2.0])))
    # Φ' = ln coth(|v|/2): compare with a numerical derivative
    v = np.array([0.2, 1.0, 3.0])
    dv = 1e-6
    np.testing.assert_allclose((bode.phi(v + dv) - bode.phi(v - dv)) / (2 * dv), np.log(1 / np.tanh(v / 2)), rtol=1e-6)


def random_minimum_phase(rng):
    s = control.tf("s")
    G = control.tf([1.0], [1.0])
    for _ in range(rng.integers(1, 4)):
        G = G / (s / 10 ** rng.uniform(-1, 2) + 1)
    for _ in range(rng.integers(0, 3)):
        G = G * (s / 10 ** rng.uniform(-1, 2) + 1)
    if rng.random() < 0.5:
        wn, z = 10 ** rng.uniform(-0.5, 1.5), rng.uniform(0.3, 0.9)
        G = G / (s ** 2 / wn ** 2 + 2 * z * s / wn + 1)
    nu = int(rng.integers(0, 3))
    return G / s ** nu if nu else G, nu


def test_random_minimum_phase_systems_within_a_degree():
    """20 points a decade, asymptotic slopes from type and relative degree: well under a degree."""
    rng = np.random.default_rng(5)
    w = np.logspace(-3, 4, 141)
    worst = 0.0
    for _ in range(40):
        G, nu = random_minimum_phase(rng)
        num, den = G.num[0][0], G.den[0][0]
        rel = (len(np.trim_zeros(den, "f")) - len(np.trim_zeros(num, "f")))
        gain = 20 * np.log10(np.abs(frequency_response(G, w)))
        ph = bode.phase_from_gain(w, gain, slope_lo_db=-20.0 * nu, slope_hi_db=-20.0 * rel)
        inner = (w > 1e-2) & (w < 1e3)
        worst = max(worst, np.max(np.abs(ph - phase_deg(G, w))[inner]))
    assert worst < 0.5


def test_phase_is_linear_in_the_log_gains():
    w = np.logspace(-1, 1, 21)
    C, c_lo, c_hi = bode.phase_matrix(w)
    g1, g2 = np.sin(np.arange(21.0)), np.cos(np.arange(21.0))
    p = lambda g: bode.phase_from_gain(w, g, 0.0, -20.0)  # noqa: E731
    lhs = p(2 * g1 + 3 * g2)
    rhs = 2 * p(g1) + 3 * p(g2) - 4 * np.degrees(c_hi * -1.0)  # the tail term enters once, not five times
    np.testing.assert_allclose(lhs, rhs, atol=1e-9)


def test_bad_grids_are_rejected():
    with pytest.raises(ValueError, match="increase strictly"):
        bode.phase_from_gain([1.0, 1.0, 2.0], [0, 0, 0])
    with pytest.raises(ValueError, match="one value per grid frequency"):
        bode.phase_from_gain([1.0, 2.0], [0.0])
