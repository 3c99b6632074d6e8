"""The delay explorer (chapter 12) in plain pytest: its loops, verdicts and readout against independent
truths: the closed-loop roots of each loop with a 14th-order Padé approximant of the delay (accurate far
beyond every crossover here: ωτ ≤ 3 where |L| ≥ 1), bisection on the exact delay rule for the delay
margin, direct evaluation of |L/(1 + L)| with np.exp(-1j*w*tau), python-control's step responses of the
plant's Padé TransferFunction, and a method-of-steps simulation with the exact delay."""
import time

import control
import numpy as np
import pytest

from qftedu import stability
from qftedu.cases import limits
from qftedu.widgets import DelayExplorer
from qftedu.widgets import delay_explorer as module

K = limits.controller
M = 1.3
#: The dense grid the widget documents (DENSE_SPAN, DENSE_POINTS), built here from its definition.
W_DENSE = np.unique(np.concatenate([np.geomspace(0.1 / 20, 10.0 * 100, 700), limits.frequencies]))


@pytest.fixture(scope="module")
def explorer():
    return DelayExplorer()


def K_at(w):
    jw = 1j * np.asarray(w, dtype=float)
    return np.polyval(K.num[0][0], jw) / np.polyval(K.den[0][0], jw)


def loop_at(w, k, a, tau, g=1.0):
    """g·K(jω)·k·a/(jω(jω + a))·e^{−jωτ}, evaluated directly."""
    jw = 1j * np.asarray(w, dtype=float)
    return g * K_at(w) * k * a / (jw * (jw + a)) * np.exp(-1j * np.asarray(w) * tau)


def rhp_by_pade14(k, a, tau, g=1.0):
    """Closed-loop RHP roots of g·K·k·a/(s(s + a))·Padé₁₄(e^{−sτ}): the roots of the characteristic
    polynomial in σ = sτ (the approximant's coefficients moderate there; a positive scaling of s keeps
    the count)."""
    R = g * K * control.tf([k * a], [1.0, a, 0.0])
    num, den = np.asarray(R.num[0][0], float), np.asarray(R.den[0][0], float)
    if tau == 0:
        return int(np.sum(np.roots(np.polyadd(num, den)).real > 0))
    n = den.size - 1

    def in_sigma(p):            # τⁿ·p(σ/τ): the coefficient of σ^i times τ^(n − i)
        i = np.arange(p.size)[::-1]
        return p * tau ** (n - i)

    pn, pd = control.pade(1.0, 14)
    char = np.polyadd(np.polymul(in_sigma(num), pn), np.polymul(in_sigma(den), pd))
    return int(np.sum(np.roots(char).real > 0))


def test_the_pade_truth_agrees_with_unscaled_roots_where_those_are_well_conditioned():
    for k, a, tau in [(4.0, 3.0, 0.3), (4.0, 3.0, 0.36), (1.0, 1.0, 0.6), (4.0, 1.0, 0.55)]:
        L = K * control.tf([k * a], [1.0, a, 0.0]) * control.tf(*control.pade(tau, 14))
        assert rhp_by_pade14(k, a, tau) == int(np.sum(control.feedback(L, 1).poles().real > 0))
    assert rhp_by_pade14(4.0, 3.0, 0.3) == 0 and rhp_by_pade14(4.0, 3.0, 0.36) == 2


@pytest.mark.parametrize("tau", [0.0, 0.1, 0.3, 0.35, 0.42, 0.5, 0.55, 0.6])
def test_unstable_counts_match_closed_loop_roots_with_a_high_order_pade(explorer, tau):
    explorer.delay.value = tau
    assert explorer.tau == pytest.approx(tau, abs=1e-12)
    truth = np.array([rhp_by_pade14(p["k"], p["a"], tau) == 0 for p in explorer.plants])
    assert np.array_equal(explorer.stable, truth)
    assert explorer.unstable == np.count_nonzero(~truth)
    assert explorer.unstable_vertices == np.count_nonzero(~truth[:4])
    text = explorer.readout.value
    if explorer.unstable:
        assert f"{explorer.unstable} of {len(explorer.plants)} closed loops unstable" in text
    else:
        assert f"all {len(explorer.plants)} closed loops stable" in text


def test_the_plants_checked_are_the_vertices_then_the_edges():
    w = DelayExplorer(tau=0.0)
    corners = {(k, a) for k in (1.0, 4.0) for a in (1.0, 3.0)}
    assert {(p["k"], p["a"]) for p in w.plants[:4]} == corners
    assert len(w.plants) == 16 == len({(p["k"], p["a"]) for p in w.plants})
    for p in w.plants:      # every point on an edge of the box
        assert p["k"] in (1.0, 4.0) or p["a"] in (1.0, 3.0)


def _bisect_delay_margin(L, hi=5.0):
    """The least delay at which the exact rule finds L·e^{−sτ} unstable, by bisection (a delay within
    rounding of the margin, where the rule refuses a loop through −1, counts as not stable)."""
    def stable(tau):
        try:
            return stability.is_stable(L, delay=tau)
        except ValueError:
            return False

    lo = 0.0
    assert stable(lo) and not stable(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return 0.5 * (lo + hi)


def test_delay_margins_match_bisection_on_the_exact_rule(explorer):
    explorer.delay.value = 0.1
    L0 = K * control.tf([1.0], [1.0, 1.0, 0.0])
    truth = _bisect_delay_margin(L0)
    assert explorer.delay_margin == pytest.approx(truth, rel=1e-7)
    corner = K * control.tf([12.0], [1.0, 3.0, 0.0])
    assert explorer.box_delay_margin == pytest.approx(_bisect_delay_margin(corner), rel=1e-7)
    assert explorer.box_delay_margin_at == {"k": 4.0, "a": 3.0}
    for p, dm in zip(explorer.plants, explorer.plant_delay_margins):
        assert dm >= explorer.box_delay_margin
    text = explorer.readout.value
    assert f"{truth:.3f} s" in text and f"{explorer.box_delay_margin:.3f} s" in text
    assert "τ is 4 % of it" in text


@pytest.mark.parametrize("tau", [0.0, 0.1, 0.25, 0.45, 0.6])
def test_margin_excess_matches_direct_evaluation(explorer, tau):
    explorer.delay.value = tau
    assert np.allclose(explorer.w_dense, W_DENSE, rtol=1e-13, atol=0)

    def worst(w):
        out, where = -np.inf, None
        for k in (1.0, 4.0):
            for a in (1.0, 3.0):
                L = loop_at(w, k, a, tau)
                T = 20 * np.log10(np.abs(L / (1 + L)))
                if T.max() > out:
                    out, where = float(T.max()), float(w[np.argmax(T)])
        return out - 20 * np.log10(M), where

    excess, where = worst(W_DENSE)
    assert explorer.margin_excess_db == pytest.approx(excess, abs=1e-9)
    assert explorer.margin_frequency == pytest.approx(where, rel=1e-12)
    finer, _ = worst(np.geomspace(0.005, 1000, 6000))
    assert excess - 1e-9 <= finer <= excess + 0.05          # the grid is dense enough
    if excess > 0:
        assert f"missed by {excess:.2f} dB" in explorer.readout.value
    else:
        assert f"met ({-excess:.2f} dB to spare)" in explorer.readout.value
    if tau == 0.0:
        assert -0.1 < excess < 0        # the design for τ = 0 meets its margin, barely


@pytest.mark.parametrize("tau", [0.0, 0.15, 0.3, 0.6])
def test_best_gain_is_the_edge_of_stability_and_margin(explorer, tau):
    explorer.delay.value = tau
    g = explorer.best_gain
    assert 0 < g < np.inf

    def ok(gain):
        """(every vertex loop stable, the largest |T| over them on the dense grid) at ``gain``."""
        stable, Tmax = True, 0.0
        for k in (1.0, 4.0):
            for a in (1.0, 3.0):
                stable &= rhp_by_pade14(k, a, tau, gain) == 0
                L = loop_at(W_DENSE, k, a, tau, gain)
                Tmax = max(Tmax, float(np.abs(L / (1 + L)).max()))
        return stable, Tmax

    for factor in (0.25, 0.5, 0.9, 1 - 1e-9):
        stable, Tmax = ok(g * factor)
        assert stable and Tmax <= M * (1 + 1e-9)
    stable, Tmax = ok(g * (1 + 1e-6))
    assert not stable or Tmax > M
    # the nominal crossover at that gain: |g·K·P0(jω_c)| = 1, and below 1 beyond it
    wc = explorer.best_crossover
    assert abs(loop_at(wc, 1.0, 1.0, tau, g)) == pytest.approx(1.0, rel=1e-9)
    assert np.all(np.abs(loop_at(W_DENSE[W_DENSE > wc * 1.001], 1.0, 1.0, tau, g)) < 1)
    assert abs(loop_at(explorer.crossover, 1.0, 1.0, tau)) == pytest.approx(1.0, rel=1e-9)
    assert explorer.best_gain_db == pytest.approx(20 * np.log10(g))
    text = explorer.readout.value
    assert f"K × {g:.3g}" in text and f"{wc:.3g} rad/s" in text
    if tau == 0.0:
        assert g > 1                    # the design itself is feasible at τ = 0
    if tau >= 0.15:
        assert g < 1 and wc < explorer.crossover


def test_the_design_breaks_as_the_delay_grows(explorer):
    """The best gain falls, the nominal loop violates more and more bounds and the margin excess
    grows: the τ = 0 design meets every bound, the one at τ = 0.6 s misses most of them."""
    gains, violated, excess = [], [], []
    for tau in (0.0, 0.1, 0.2, 0.4, 0.6):
        explorer.delay.value = tau
        gains.append(explorer.best_gain)
        violated.append(int(np.count_nonzero(~explorer.met)))
        excess.append(explorer.margin_excess_db)
    assert np.all(np.diff(gains) < 0)
    assert violated[0] == 0 and violated[-1] >= 3 and excess[0] < 0 < excess[1]


def test_first_violating_gain_against_a_scan():
    rng = np.random.default_rng(3)
    z = rng.normal(size=50) + 1j * rng.normal(size=50)
    g = module.first_violating_gain(z, M)
    scan = np.linspace(1e-3, 3 * g, 30001)
    bad = [np.any(np.abs(x * z / (1 + x * z)) > M) for x in scan]
    assert scan[np.argmax(bad)] == pytest.approx(g, abs=3 * g / 30000)
    assert module.first_violating_gain(np.array([1.0 + 1j, 2.0]), M) == np.inf     # Re z ≥ 0: never


@pytest.mark.parametrize("tau", [0.0, 0.2, 0.6])
def test_drawn_loops_are_the_loops_with_the_exact_delay(explorer, tau):
    explorer.delay.value = tau
    w = explorer.w
    for line, (k, a) in [(explorer.loop_line, (1.0, 1.0))] + list(
            zip(explorer.vertex_lines, [(p["k"], p["a"]) for p in explorer.plants[:4]])):
        L = loop_at(w, k, a, tau)
        ph, mag = line.get_data()
        assert np.allclose(mag, 20 * np.log10(np.abs(L)), atol=1e-9)
        assert np.allclose(np.exp(1j * np.radians(ph)), L / np.abs(L), atol=1e-9)
        assert np.all(np.abs(np.diff(ph)) < 30) and -95 < ph[0] < -85       # continuous, from −90°
    # the points at the design frequencies, drawn in −360°…0°, and their verdicts against the bounds
    wd = limits.frequencies
    L0 = loop_at(wd, 1.0, 1.0, tau)
    xy = np.where(np.isnan(explorer.dots.met_artist.get_offsets()), explorer.dots.violated_artist.get_offsets(),
                  explorer.dots.met_artist.get_offsets())
    assert np.allclose(np.exp(1j * np.radians(xy[:, 0])), L0 / np.abs(L0), atol=1e-9)
    assert np.all((-360 <= xy[:, 0]) & (xy[:, 0] <= 0))
    B = limits.problem(limits.delayed(tau)).bounds
    assert np.array_equal(explorer.met, B.satisfied(L0))
    assert np.allclose(explorer.clearance_db, B.clearance_db(L0), atol=1e-9)
    for w, met, c in zip(wd, explorer.met, explorer.clearance_db):
        assert (f"{w:g} rad/s by {-c:.2f} dB" in explorer.readout.value) == (not met)
    assert ("meets all 5 bounds" in explorer.readout.value) == bool(explorer.met.all())


def test_bounds_are_those_of_the_problem_and_do_not_move_with_a_fixed_delay(explorer):
    """A fixed delay is in every plant and in the nominal alike: the bounds on L0 = K·P0 are the same
    for every τ (only the loop moves). The widget computes them once; the problem at τ, computed here,
    has the same bounds, and they are what the widget draws."""
    explorer.delay.value = 0.4
    B = limits.problem(limits.delayed(0.4)).bounds
    assert np.array_equal(explorer.bounds.w, B.w)
    B0 = limits.problem(limits.delayed(0.0)).bounds
    for i in range(len(B.w)):
        for x, y in zip(B.lo[i].ravel().tolist() + B.hi[i].ravel().tolist(),
                        B0.lo[i].ravel().tolist() + B0.hi[i].ravel().tolist()):
            assert (np.isnan(x) and np.isnan(y)) or x == y or abs(x - y) < 1e-9
        above, below = B.edges(i, module.MAG_RANGE)
        drawn_above, drawn_below = explorer.bound_lines[2 * i].get_data(), explorer.bound_lines[2 * i + 1].get_data()
        assert np.allclose(drawn_above[1], above[1], atol=1e-9, equal_nan=True)
        assert np.allclose(drawn_below[1], below[1], atol=1e-9, equal_nan=True)


@pytest.mark.parametrize("tau", [0.1, 0.3, 0.6])
def test_step_lines_are_python_controls_steps_of_the_pade_plants(explorer, tau):
    explorer.delay.value = tau
    plant = limits.delayed(tau)
    for line, p in zip(explorer.step_lines, explorer.plants[:4]):
        t, y = line.get_data()
        truth = control.step_response(control.feedback(K * plant.tf(**p), 1), T=t).outputs
        assert np.allclose(y, np.clip(truth, -module.CLIP, module.CLIP), atol=1e-4)


def _exact_delay_step(L, tau, t, h):
    """The closed loop with the exact delay, by the method of steps (Heun, step h = τ/integer):
    x' = A x + B(1 − y(t − τ)), output y = C x delayed by τ."""
    S = control.ss(L)
    A, B, C = S.A, S.B[:, 0], S.C[0]
    n, d = int(round(t[-1] / h)), int(round(tau / h))
    x, ys = np.zeros(A.shape[0]), np.zeros(n + 1)
    for k in range(n):
        f0 = A @ x + B * (1 - (ys[k - d] if k >= d else 0.0))
        f1 = A @ (x + h * f0) + B * (1 - (ys[k + 1 - d] if k + 1 >= d else 0.0))
        x = x + h / 2 * (f0 + f1)
        ys[k + 1] = C @ x
    return np.interp(t - tau, np.arange(n + 1) * h, ys, left=0.0)


@pytest.mark.parametrize("tau, h, tol", [(0.01, 0.0005, 1e-5), (0.3, 0.003, 1e-3)])
def test_step_lines_follow_the_exact_delay(explorer, tau, h, tol):
    """Against the delay itself (no Padé): at τ = 0.01 s, where the product of the Padé polynomials
    would span 24 orders of magnitude, and at τ = 0.3 s (Padé 8 and the simulation's own error)."""
    explorer.delay.value = tau
    for line, p in zip(explorer.step_lines, explorer.plants[:4]):
        t, y = line.get_data()
        truth = _exact_delay_step(K * control.tf([p["k"] * p["a"]], [1.0, p["a"], 0.0]), tau, t, h)
        assert np.max(np.abs(y - truth)) < tol * max(1.0, np.max(np.abs(truth)))


def test_a_revisited_delay_is_drawn_from_the_cache(monkeypatch):
    w = DelayExplorer(tau=0.2)
    computed, problems = [], []
    compute = w._compute
    monkeypatch.setattr(w, "_compute", lambda tau: (computed.append(tau), compute(tau))[1])
    problem = limits.problem
    monkeypatch.setattr(limits, "problem", lambda *a, **k: (problems.append(1), problem(*a, **k))[1])
    w.delay.value = 0.33
    assert computed == [0.33] and problems == [] and w.compute_seconds > 0     # (the bounds: once, built)
    first = (w.unstable, w.margin_excess_db, w.best_gain, w.met.tolist(), w.clearance_db.tolist())
    w.delay.value = 0.2
    w.delay.value = 0.33
    assert computed == [0.33] and problems == [] and w.compute_seconds == 0.0
    assert (w.unstable, w.margin_excess_db, w.best_gain, w.met.tolist(), w.clearance_db.tolist()) == first
    w.delay.value = 0.33 + 1e-15            # a browser's rounding of the same slider position
    assert computed == [0.33]


def test_update_times(record_property, capsys):
    """Kernel-side update times (time.perf_counter), with a view on a page (every update drawn and
    encoded as a frame): a new τ (everything computed: the nominal loop against the bounds, 16 stability
    verdicts, the best gain, 4 step responses) and a cached one. Reported, not asserted (speed is
    benchmarks' business) but for the cached update's computing nothing."""
    w = DelayExplorer(tau=0.1)
    w.view.show_frame = lambda *a, **k: None
    w.view._message(None, {"type": "ready", "ratio": 1.0}, [])
    new, cached, compute = [], [], []
    for tau in (0.17, 0.29, 0.41, 0.53):
        t0 = time.perf_counter()
        w.delay.value = tau
        new.append(time.perf_counter() - t0)
        compute.append(w.compute_seconds)
    for tau in (0.17, 0.29, 0.41, 0.53):
        t0 = time.perf_counter()
        w.delay.value = tau
        cached.append(time.perf_counter() - t0)
        assert w.compute_seconds == 0.0
    report = (f"delay explorer update: new τ median {1e3 * np.median(new):.0f} ms "
              f"(computing {1e3 * np.median(compute):.0f} ms), cached τ median {1e3 * np.median(cached):.1f} ms, "
              f"max {1e3 * max(cached):.1f} ms")
    record_property("delay_explorer_update", report)
    with capsys.disabled():
        print("\n" + report)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(tau=-0.1), ValueError, "tau"),
    (dict(tau=0.7), ValueError, "beyond the slider's range"),
    (dict(tau="0.1"), TypeError, "tau"),
    (dict(tau=np.nan), ValueError, "tau"),
    (dict(tau_max=0.0), ValueError, "tau_max"),
    (dict(step=1.0), ValueError, "step"),
    (dict(K="K"), TypeError, "K must be a control.TransferFunction"),
    (dict(K=control.tf([1.0, 1.0], [1.0])), ValueError, "K is improper"),
    (dict(K=control.tf([1.0], [1.0, 1.0], 0.1)), ValueError, "continuous-time"),
])
def test_bad_constructor_input_is_refused(kwargs, error, match):
    with pytest.raises(error, match=match):
        DelayExplorer(**kwargs)


def test_a_design_unstable_without_delay():
    """K = 5/(0.1s + 1): the corner k = 4, a = 3 is unstable even at τ = 0 (Routh: 1.3·3 < 0.1·60), the
    nominal is not. A plant unstable without delay has delay margin 0 and is checked by the exact rule
    at every τ; the best gain lies below 1."""
    Kp = control.tf([5.0], [0.1, 1.0])
    w = DelayExplorer(tau=0.0, K=Kp)
    for p, ok, dm in zip(w.plants, w.stable, w.plant_delay_margins):
        L = Kp * control.tf([p["k"] * p["a"]], [1.0, p["a"], 0.0])
        roots_stable = bool(np.all(control.feedback(L, 1).poles().real < 0))
        assert ok == roots_stable and (dm > 0) == roots_stable
    assert not w.stable[[i for i, p in enumerate(w.plants) if p == {"k": 4.0, "a": 3.0}][0]]
    assert w.delay_margin > 0 and w.box_delay_margin == 0.0
    assert "unstable without delay" in w.readout.value
    assert 0 < w.best_gain < 1
    w.delay.value = 0.2
    for p, ok in zip(w.plants, w.stable):
        L = Kp * control.tf([p["k"] * p["a"]], [1.0, p["a"], 0.0])
        assert ok == (stability.closed_loop_rhp_poles(L, delay=0.2) == 0)
