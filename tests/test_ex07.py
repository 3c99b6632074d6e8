"""The self-checks of exercises/07-lp-loop-shaping.ipynb: right answers pass, wrong ones fail with a
hint and without the expected value; expected values checked against independent computation
(quadrature of Bode's integral, the exact phase of 1/(s+1), a magnitude scan of the bound, the LP
built directly, and the realised K evaluated directly)."""
import numpy as np
from scipy.integrate import quad

from qftedu import bode
from qftedu.cases import bryant_halikias as bh
from qftedu.check import ex07
from qftedu.shaping import lp
from qftedu.systems import frequency_response, phase_deg


def _hides(result, *values):
    for v in values:
        for digits in (2, 3):
            assert f"{v:.{digits}f}" not in result.message
        assert f"{v:.4g}" not in result.message


def _lncoth(t):
    return np.log(1 / np.tanh(abs(t) / 2))


def test_bode_phase_against_quadrature():
    Phi, phase = ex07.q1_expected()
    assert abs(quad(_lncoth, 0, np.log(10.0))[0] - Phi) < 1e-8
    u0 = np.log(10.0)
    # dA/du = −1 on [ln 1, ln 100], zero elsewhere
    integral = quad(lambda u: -_lncoth(u - u0), 0.0, np.log(100.0), points=[u0], limit=200)[0]
    assert abs(np.degrees(integral / np.pi) - phase) < 1e-6
    assert -90 < phase < -78.6          # more lag than the rational (1 + s/100)/(1 + s): sharp corners
    assert ex07.bode_phase(Phi, phase)
    r = ex07.bode_phase(Phi, phase + 2)
    assert not r and "phase at 10 rad/s" in r.message and "Hint" in r.message
    _hides(r, phase)
    r = ex07.bode_phase(np.pi ** 2 / 4, phase)      # Φ(∞) instead of Φ(ln 10)
    assert not r and "Φ" in r.message
    _hides(r, Phi)
    assert not ex07.bode_phase("2.27", phase)


def test_phase_row_against_the_exact_phase():
    C, pred, err = ex07.q2_expected()
    assert C.shape == (41,) and abs(C.sum()) < 1e-12
    assert abs(pred - err - np.degrees(-np.arctan(2.0))) < 1e-12
    assert 0.01 < abs(err) < 0.07      # second order in the grid spacing: 10 points a decade
    # the row, applied to a pure slope of −1 everywhere, gives −90° (with the tails)
    w = ex07.Q2_GRID
    full, c_lo, c_hi = bode.phase_matrix(w, [2.0])
    assert abs(np.degrees(full[0] @ -np.log(w) - c_lo[0] - c_hi[0]) + 90) < 1e-9
    assert ex07.phase_row(C, pred, err)
    assert ex07.phase_row(list(C), pred, err)
    r = ex07.phase_row(np.degrees(C), pred, err)
    assert not r and "radians" in r.message
    r = ex07.phase_row(C[:40], pred, err)
    assert not r and "shape" in r.message
    r = ex07.phase_row(C, pred + 0.05, -err)
    assert not r and "predicted phase" in r.message and "error" in r.message
    _hides(r, pred, err)


def test_linearised_floor_against_a_magnitude_scan():
    floor, ok_lines, ok_exact = ex07.q3_expected()
    assert (ok_lines, ok_exact) == (False, True)
    B = bh.problem.bounds
    i = int(np.argmin(np.abs(B.w - 61.58)))
    ph, m = ex07.Q3_POINT
    # the exact bound at −118°: scan magnitudes, the lowest allowed one above the band reaching zero gain
    scan = np.arange(-60.0, -20.0, 0.001)
    forbidden = B.forbidden_at(i, np.full(scan.size, ph), scan)
    top = scan[np.flatnonzero(~forbidden)[0]]
    assert top < m < floor              # the point is between the bound and the (conservative) floor line
    assert floor - top < 1.0
    assert ex07.linearised_floor(floor, False, True)
    r = ex07.linearised_floor(floor + 0.5, True, True)
    assert not r and "floor" in r.message and "lines" in r.message and "exact" not in r.message
    _hides(r, floor)
    assert not ex07.linearised_floor(floor, "no", True)


def test_lp_solve_against_a_direct_model():
    s1, s3 = ex07.q4_solutions()
    pr = bh.problem
    B, P0 = pr.bounds, pr.nominal
    L = bh.published_controller * P0
    phi = phase_deg(L, B.w)
    m_ref = 20 * np.log10(np.abs(frequency_response(L, B.w)))
    windows = np.stack([phi - 10, phi + 10], axis=1)
    model = lp.LPModel(B, P0, lp.default_grid(B), 0, 1, 40.0, 0.1)
    direct = model.solve(windows, m_ref, phi, np.zeros(B.w.size))
    assert abs(direct.high_frequency_gain / s1.high_frequency_gain - 1) < 1e-6
    assert not (s1.slack_db > 1e-6).any() and (s3.slack_db > 1e-6).any()
    # the LP's loop lies in its windows and its phase is Bode's phase of its gain curve
    assert np.all(s1.loop_deg >= s1.windows[:, 0] - 1e-6) and np.all(s1.loop_deg <= s1.windows[:, 1] + 1e-6)
    j = int(np.argmax(s3.slack_db))
    k, wj, sj = s1.high_frequency_gain, B.w[j], s3.slack_db[j]
    assert 90 < wj < 110 and sj > 1.0
    assert ex07.lp_solve(k, wj, sj)
    r = ex07.lp_solve(k * 1.2, wj, sj)
    assert not r and "k_lp" in r.message and "w_worst" not in r.message
    _hides(r, k)
    assert not ex07.lp_solve(k, B.w[0], sj)
    assert not ex07.lp_solve(k, wj, None)


def test_realisation_against_direct_evaluation():
    order, err = ex07.q5_expected()
    w, g, ph = ex07.q5_curve()
    assert abs(ph[np.argmin(np.abs(w - np.sqrt(10.0)))] + 45) < 3      # a half integrator: about −45°
    from qftedu.shaping import fit_minimum_phase

    K = fit_minimum_phase(w, g, ph, 0, 0, max_order=order, tol_db=0.25).K
    assert np.max(np.abs(20 * np.log10(np.abs(K(1j * w))) - g)) < 0.25
    assert fit_minimum_phase(w, g, ph, 0, 0, max_order=order - 1, tol_db=1e-9).max_error_db > 0.25
    assert ex07.realisation(order, err)
    r = ex07.realisation(order + 2, err)
    assert not r and "order" in r.message and "Hint" in r.message
    assert not ex07.realisation(order, 0.6)
    assert not ex07.realisation("four", err)
