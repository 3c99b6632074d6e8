"""LP loop shaping (qftedu.shaping.lp) and the rational realisation (qftedu.shaping.realise),
checked against brute force: the specs evaluated directly over random plants and dense frequency
grids, closed-loop roots, and known rational functions."""
import control
import numpy as np
import pytest

import qftedu
from qftedu.bounds import InfeasibleSpecError
from qftedu.cases import bryant_halikias as bh
from qftedu.shaping import lp
from qftedu.shaping.realise import fit_minimum_phase


@pytest.fixture(scope="module")
def bh_design():
    pr = bh.problem
    return lp.linear_program(pr.bounds, pr.nominal, u_contour=pr.u_contour, full_output=True)


def _draws(n=3000, seed=2):
    rng = np.random.default_rng(seed)
    k, a = rng.uniform(1, 10, n), rng.uniform(1, 10, n)
    return np.concatenate([k, [1, 1, 10, 10]]), np.concatenate([a, [1, 10, 1, 10]])


def test_bryant_halikias_meets_the_corridor_and_margin_by_brute_force(bh_design):
    K = bh_design.K
    k, a = _draws()
    # tracking spread at the 23 frequencies, evaluated directly on every plant
    w = bh.frequencies[:, None]
    L = K(1j * bh.frequencies)[:, None] * k * a / (1j * w * (1j * w + a))
    T = 20 * np.log10(np.abs(L / (1 + L)))
    allowed = 20 * np.log10(np.abs(bh.tracking_upper(1j * bh.frequencies) / bh.tracking_lower(1j * bh.frequencies)))
    assert np.all(T.max(axis=1) - T.min(axis=1) <= allowed + 1e-3)
    # margin over a dense grid
    wd = np.geomspace(1e-3, 1e5, 3000)
    L = K(1j * wd)[:, None] * k * a / (1j * wd[:, None] * (1j * wd[:, None] + a))
    assert 20 * np.log10(np.abs(L / (1 + L)).max() / bh.margin) <= 1e-3
    # every closed loop of the family stable: roots of D_K s(s+a) + N_K k a
    nK, dK = K.num[0][0], K.den[0][0]
    for ki, ai in zip(k[::10], a[::10]):
        assert np.all(np.roots(np.polyadd(np.polymul(dK, [1, ai, 0]), ki * ai * nK)).real < 0)


def test_bryant_halikias_high_frequency_gain_against_the_published(bh_design):
    """The published controller meets the same specs (brute force: max|T| 1.064, the corridor to
    rounding), so an optimiser must do at least as well: the LP's high-frequency gain is below the
    published 13721 (with M = 1.2 it is about 8100, 41 % below); and the realised controller keeps
    the LP's high-frequency gain (its asymptote k in K ≈ k/s) within 10 %."""
    k_lp = bh_design.solution.high_frequency_gain
    assert k_lp < bh.published_high_frequency_gain
    assert abs(bh_design.high_frequency_gain / k_lp - 1) <= 0.10
    # the realised K is what the LP asked for: its gain within the fit's error of the LP's curve
    sol = bh_design.solution
    g = 20 * np.log10(np.abs(bh_design.K(1j * sol.grid)))
    sel = sol.grid > 1e-3
    assert np.max(np.abs(g - sol.gain_db)[sel]) <= bh_design.fit.max_error_db + 1e-9 < 2.0


def test_lp_solution_obeys_its_realisability_limits(bh_design):
    sol = bh_design.solution
    slope = np.diff(sol.gain_db) / np.diff(np.log10(sol.grid))
    assert np.all(np.abs(slope) <= 40 + 1e-6)
    top = sol.grid >= bh.problem.bounds.w.max()
    assert np.allclose(slope[top[:-1]], -20.0, atol=1e-6)     # relative degree 1 above the bounds
    # the controller phase the LP used is Bode's phase of its gain curve
    ph = qftedu.bode.phase_from_gain(sol.grid, sol.gain_db, 0.0, -20.0)
    assert np.allclose(ph, sol.controller_phase_deg, atol=1e-6)


def test_one_lp_solve_is_fast_enough_to_be_interactive():
    """Not a timing test: the LP for 200 grid points has the expected size and solves."""
    pr = bh.problem
    B = pr.bounds
    windows = np.stack([np.full(B.w.size, -200.0), np.full(B.w.size, -90.0)], axis=1)
    sol = lp.solve_lp(B, pr.nominal, windows, m_ref=np.full(B.w.size, 10.0))
    assert sol.gain_db.shape == (200,) and np.all(np.isfinite(sol.gain_db))


def test_linearised_bounds_are_on_the_safe_side():
    """Points above every floor line and below every ceiling line of a window are outside every
    forbidden band (checked with forbidden_at on a fine magnitude scan)."""
    B = bh.problem.bounds
    rng = np.random.default_rng(0)
    for _ in range(60):
        i = int(rng.integers(B.w.size))
        c = float(rng.uniform(-250, -100))
        m_ref = float(rng.uniform(-40, 40))
        lin = lp.linearise(B, i, (c - 10, c + 10), m_ref, c)
        if lin is None:
            continue
        p_lo, p_hi, floors, ceils = lin
        for ph in np.arange(np.ceil(p_lo), np.floor(p_hi) + 1):
            lo = max([s * ph + b for s, b in floors], default=-80.0)
            hi = min([s * ph + b for s, b in ceils], default=80.0)
            m = np.linspace(lo + 1e-6, hi - 1e-6, 50) if hi > lo else np.array([])
            for d in (-0.5, 0.0, 0.5):   # anywhere between the neighbouring grid phases
                assert not B.forbidden_at(i, np.full(m.size, ph + d), m).any()


@pytest.mark.parametrize("case", ["published", "type 1, relative degree 3"])
def test_fit_recovers_known_rational_functions(s, case):
    if case == "published":
        C, r, t = bh.published_controller, 1, 0
    else:
        C, r, t = (s + 3) / (s * (s + 10) * (s ** 2 + 3 * s + 25)), 3, 1
    w = np.geomspace(1e-4, 4e4, 200)
    H = C(1j * w)
    f = fit_minimum_phase(w, 20 * np.log10(np.abs(H)), qftedu.systems.phase_deg(C, w), r, t, tol_db=1e-3)
    assert f.max_error_db < 1e-2 and f.max_error_deg < 0.1
    assert np.allclose(f.K(1j * w), H, rtol=2e-3)


def test_fit_is_stable_and_minimum_phase():
    """A gain curve with a bump, fitted: every pole and zero in the open left half-plane."""
    w = np.geomspace(1e-2, 1e3, 150)
    g = 10 * np.exp(-np.log10(w / 3) ** 2) - 20 * np.log10(np.hypot(1, w / 100))
    ph = qftedu.bode.phase_from_gain(w, g, 0.0, -20.0)
    f = fit_minimum_phase(w, g, ph, relative_degree=1)
    assert np.all(f.K.poles().real < 0) and np.all(f.K.zeros().real < 0)
    assert f.max_error_db < 0.5


def test_fit_errors():
    w = np.geomspace(1, 10, 5)
    with pytest.raises(ValueError, match="same length"):
        fit_minimum_phase(w, np.zeros(4), np.zeros(5))
    with pytest.raises(ValueError, match="integrators"):
        fit_minimum_phase(w, np.zeros(5), np.zeros(5), relative_degree=0, integrators=1)
    with pytest.raises(ValueError, match="weights"):
        fit_minimum_phase(w, np.zeros(5), np.zeros(5), weights=-np.ones(5))


def test_a_failed_search_is_not_called_infeasible():
    """With corners over a whole decade and three LP solves a start, no start finds a loop: the LP
    says what each start ran into, and that the bounds are not proved infeasible."""
    pr = bh.problem
    with pytest.raises(lp.LoopNotFoundError, match="not proved infeasible") as err:
        lp.linear_program(pr.bounds, pr.nominal, u_contour=pr.u_contour, corner_decades=5.0,
                          initial=bh.published_controller, max_iterations=3, restarts=2)
    assert not isinstance(err.value, InfeasibleSpecError)
    assert "From the given initial controller" in str(err.value) and "rad/s" in str(err.value)
    with pytest.raises(ValueError, match="slope_max_db"):
        lp.linear_program(pr.bounds, pr.nominal, slope_max_db=10.0, initial=bh.published_controller)


@pytest.mark.parametrize("scale", [1.0, 1e6, 1e-6])
def test_truly_infeasible_bounds_are_proved_so(scale):
    """|S| ≤ 0.01 at ω needs |L| ≥ 40 dB at every phase; |K S| ≤ 0.1/|P| at 2ω caps |L| below −19 dB
    at every phase: 59 dB in a third of a decade, more than the slope limit (40 dB/decade) allows.
    The LP reports it as infeasible, by the gain-only relaxation, at any time scale (ω = scale)."""
    plant = qftedu.UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), nominal=dict(k=scale, a=scale),
                                  k=(scale, 2 * scale), a=(scale, 2 * scale))
    w1, w2 = scale, 2 * scale
    B = qftedu.bounds.combine(qftedu.bounds.sensitivity(plant.template([w1], n=4), 0.01),
                              qftedu.bounds.control_effort(plant.template([w2], n=4), 0.1 / abs(plant.tf()(2j * scale))))
    floor, _ = lp.gain_envelope_db(B, 0)
    _, ceiling = lp.gain_envelope_db(B, 1)
    assert floor > 39.0 and ceiling < -18.0          # the envelopes: independent of the phase
    with pytest.raises(InfeasibleSpecError, match="any loop within the realisability limits"):
        lp.linear_program(B, plant.tf())
    # the same bounds a decade apart leave room (59 dB over 1.3 decades < 40 dB/decade): not proved
    B2 = qftedu.bounds.combine(qftedu.bounds.sensitivity(plant.template([w1], n=4), 0.01),
                               qftedu.bounds.control_effort(plant.template([20 * scale], n=4),
                                                            0.1 / abs(plant.tf()(20j * scale))))
    model = lp.LPModel(B2, plant.tf(), lp.default_grid(B2), 0, 1, 40.0, 0.3)
    assert lp.proved_infeasible(model) is None


def test_the_gain_envelope_against_the_bands():
    """Every gain the bounds allow at a grid phase lies inside the envelope, and the envelope's
    floor and ceiling are each reached at some phase (within the grid step's allowance)."""
    B = bh.problem.bounds
    for i in range(0, B.w.size, 7):
        floor, ceiling = lp.gain_envelope_db(B, i)
        m = np.linspace(-120, 120, 2401)
        for j in range(0, B.phases.size, 5):
            lo, hi = B.lo[i][j], B.hi[i][j]
            ok = ~np.any((lo[None, :] < m[:, None]) & (m[:, None] < hi[None, :]), axis=1)
            assert np.all(m[ok] >= floor - 1e-9) and np.all(m[ok] <= ceiling + 1e-9)


@pytest.mark.parametrize("make", [
    lambda: qftedu.Problem(bh.plant, bh.frequencies, margin=bh.margin, tracking=(bh.tracking_upper, bh.tracking_lower),
                           n=16),
    lambda: qftedu.Problem(bh.plant, bh.frequencies, margin=bh.margin, tracking=(bh.tracking_upper, bh.tracking_lower),
                           template_method="grid", n=10, margin_frequencies=bh.margin_frequencies),
], ids=["no margin frequencies", "10x10 grid"])
def test_other_set_ups_of_bryant_halikias_are_solved(make):
    """The set-ups on which the first start (the PID optimum) failed: the LP restarts and meets every
    bound it was given (checked exactly), with a stable nominal loop (roots)."""
    pr = make()
    d = lp.linear_program(pr.bounds, pr.nominal, u_contour=pr.u_contour, full_output=True)
    B = lp.with_u_contour(pr.bounds, pr.u_contour)
    assert B.satisfied(qftedu.systems.frequency_response(d.K * pr.nominal, B.w)).all()
    L = d.K * pr.nominal
    assert np.all(np.roots(np.polyadd(L.num[0][0], L.den[0][0])).real < 0)
    assert d.start


def test_non_minimum_phase_plant(s):
    """An LP design for a plant with an uncertain right-half-plane zero: stable closed loops (roots)
    and the margin met over a dense grid for random plants."""
    plant = qftedu.UncertainPlant(lambda s, k, z: k * (1 - s / z) / (s * (s + 1)), k=(1.0, 3.0), z=(15.0, 25.0))
    pr = qftedu.Problem(plant, [0.1, 0.3, 1, 2, 5], margin=1.4, tracking=(1.2 / (s / 3 + 1), 1 / (s / 2 + 1) ** 2),
                        tracking_max_frequency=5, n=6, margin_frequencies=np.geomspace(0.05, 200, 30))
    K = lp.linear_program(pr.bounds, pr.nominal, u_contour=pr.u_contour)
    draws = plant.random(100, seed=3)
    w = np.geomspace(1e-3, 1e4, 2000)
    for j in range(100):
        L = K * plant.tf(k=float(draws["k"][j]), z=float(draws["z"][j]))
        assert np.all(np.roots(np.polyadd(L.num[0][0], L.den[0][0])).real < 0)
        Lw = L(1j * w)
        assert np.abs(Lw / (1 + Lw)).max() <= 1.4 * 1.001


def test_unstable_plant_is_reported_not_covered(s):
    """The LP shapes gain and phase, not encirclements: on an unstable plant it can lose the
    encirclement the closed loop needs, and says so instead of returning an unstable design."""
    plant = qftedu.UncertainPlant(lambda s, k, a: k / ((s - a) * (s + 10)), k=(20.0, 40.0), a=(0.5, 1.0))
    pr = qftedu.Problem(plant, [0.1, 0.3, 1, 2, 5], margin=1.4, tracking=(1.2 / (s / 3 + 1), 1 / (s / 2 + 1) ** 2),
                        tracking_max_frequency=5, n=6, margin_frequencies=np.geomspace(0.05, 200, 30))
    try:
        K = lp.linear_program(pr.bounds, pr.nominal, u_contour=pr.u_contour)
    except ValueError as err:
        assert "unstable" in str(err) and "encirclements" in str(err)
    else:   # if it does return, the design must be stable (closed-loop roots)
        L = K * pr.nominal
        assert np.all(np.roots(np.polyadd(L.num[0][0], L.den[0][0])).real < 0)
