"""qftedu.design (qftedu.automatic): the choices it makes, and its designs checked against what it
did not compute — closed-loop roots of plants drawn with another seed, and every spec evaluated
directly over a dense frequency grid."""
import control
import numpy as np
import pytest

import qftedu
from qftedu import analysis
from qftedu.automatic import DesignError, high_frequency_gain, needed_integrators
from qftedu.cases import horowitz, hydraulic_actuator, toolbox_example1 as t1
from qftedu.cases.benchmarks import benchmarks
from qftedu.cases.random_problems import random_problem

s = control.tf("s")


def _roots_stable(K, plant, params, time_scale=1.0):
    """Every closed loop's roots in the left half-plane: the roots of num + den in σ = s/time_scale
    (the same signs, the polynomial's coefficients of one scale)."""
    n = len(next(iter(params.values())))
    for j in range(n):
        L = K * plant.tf(**{k: float(v[j]) for k, v in params.items()})
        p = np.polyadd(L.num[0][0], L.den[0][0])
        p = p * float(time_scale) ** np.arange(p.size - 1, -1, -1)
        if not np.all(np.roots(p / np.abs(p).max()).real < 0):
            return False
    return True


def _direct_db(problem, K, F, params, w):
    """Worst excess (dB) of each spec by direct evaluation: |T| against M, |S|, |P S| against their
    weights up to their limits, and |F T| in the corridor up to the tracking limit."""
    P = problem.plant.response(w, params)
    Kw = np.polyval(K.num[0][0], 1j * w) / np.polyval(K.den[0][0], 1j * w)
    L = Kw[:, None] * P
    T, S = np.abs(L / (1 + L)), np.abs(1 / (1 + L))
    out = {}
    if problem.margin is not None:
        M = problem.margin
        M = np.abs(M(1j * w))[:, None] if hasattr(M, "num") else np.min(M)   # an array: its strictest
        out["margin"] = 20 * np.log10((T / M).max())
    if problem.sensitivity is not None:
        m = w <= problem.limit("sensitivity")
        W = np.abs(problem.sensitivity(1j * w[m])) if hasattr(problem.sensitivity, "num") else problem.sensitivity
        out["sensitivity"] = 20 * np.log10((S[m] / np.reshape(W, (-1, 1))).max())
    if problem.input_disturbance is not None:
        m = w <= problem.limit("input_disturbance")
        out["input disturbance"] = 20 * np.log10((np.abs(P * S)[m] / problem.input_disturbance).max())
    if problem.tracking is not None:
        m = w <= min(problem.tracking_max_frequency, problem.frequencies.max())
        up, lo = (np.abs(B(1j * w[m]))[:, None] for B in problem.tracking)
        FT = np.abs(F(1j * w[m]))[:, None] * T[m] if F is not None else None
        if FT is not None:
            out["tracking"] = 20 * np.log10(max((FT / up).max(), (lo / FT).max()))
        else:   # K alone: the spread of |T| over the plants within the corridor's width
            out["tracking spread"] = (20 * np.log10(T[m].max(axis=1) / T[m].min(axis=1))
                                      - 20 * np.log10(up[:, 0] / lo[:, 0])).max()
    return out


def test_needed_integrators():
    """Integral action only where a spec needs it, counting the plant's own integrators."""
    assert needed_integrators(horowitz.problem)[0] == 0            # corridor closes; the plant has 1/s
    assert needed_integrators(hydraulic_actuator.problem)[0] == 1  # corridor closes; type-0 plant
    assert needed_integrators(t1.problem)[0] == 0                  # constant disturbance weights
    p = qftedu.Problem(t1.plant, t1.frequencies, margin=1.2, sensitivity=s / (s / 2 + 10))
    assert needed_integrators(p)[0] == 1                            # |S| → 0 at DC: loop type 1
    p = qftedu.Problem(horowitz.plant, horowitz.frequencies, margin=1.2, input_disturbance=s / (s + 1))
    n, why = needed_integrators(p)
    assert n == 1 and any("input-disturbance" in x for x in why)  # |P S| → 1/|K|: K itself
    p = qftedu.Problem(horowitz.plant, horowitz.frequencies, margin=1.2, tracking=(1.2 / (s + 1), 1 / (s + 1) ** 2))
    assert needed_integrators(p)[0] == 0                            # the corridor stays open at DC


def test_high_frequency_gain_sees_a_hump_the_asymptote_hides():
    """For a monotone roll-off the peak of |K|ω^r above ω0 is the asymptote k; a PDD2 with a tiny
    k_d2 has a tiny asymptote and a large gain where noise meets it."""
    K = 50 * (s / 2 + 1) / (s / 100 + 1) ** 2       # k = 50/2·100² = 250000, r = 1
    k, r = high_frequency_gain(K)
    assert r == 1 and k == pytest.approx(250000, rel=1e-12)
    assert high_frequency_gain(K, 10.0)[0] == pytest.approx(250000, rel=1e-3)
    hump = (1 + 2 * s + 1e-9 * s ** 2) / (1 + s / 100) ** 3
    w = np.geomspace(10, 1e10, 20001)
    brute = np.max(np.abs(hump(1j * w)) * w)
    assert high_frequency_gain(hump)[0] == pytest.approx(1e-3, rel=1e-9)
    assert high_frequency_gain(hump, 10.0)[0] == pytest.approx(brute, rel=1e-3) and brute > 7000
    pid = control.tf([3.89, 7.03, 0.1], [1, 0])     # an ideal PID: r = −1, |K|/ω falls to k_d from above
    assert high_frequency_gain(pid) == (pytest.approx(3.89, rel=1e-12), -1)
    assert high_frequency_gain(pid, 60.0)[0] == pytest.approx(abs(3.89 * 60j + 7.03 + 0.1 / 60j) / 60, rel=1e-9)


@pytest.fixture(scope="module")
def toolbox_design():
    return qftedu.design(t1.problem, progress=False)


def test_toolbox_example_design_against_direct_evaluation(toolbox_design):
    """The toolbox's example 1 (margin, output and input disturbance up to their limits): the design
    holds on plants drawn with another seed, over a dense grid, by direct evaluation; every closed
    loop is stable by its roots; no candidate that passed validation was cheaper."""
    d, pb = toolbox_design, t1.problem
    assert d.report.ok and d.F is None
    params = pb.plant.random(200, seed=11)
    assert _roots_stable(d.K, pb.plant, params)
    w = np.geomspace(1e-3, 1e4, 3000)
    for spec, ex in _direct_db(pb, d.K, None, params, w).items():
        assert ex <= 1e-3, spec
    assert d.high_frequency_gain == pytest.approx(high_frequency_gain(d.K, pb.frequencies.max())[0])
    # no more high-frequency gain than the toolbox's own (validated) controller
    assert d.high_frequency_gain <= high_frequency_gain(t1.published_controller, pb.frequencies.max())[0]
    # the winner is the cheapest candidate that passed: no validated candidate of the table is cheaper
    passed = [c.high_frequency_gain for _, c in d.candidates if c.ok and c.stable and not c.error]
    assert passed and d.high_frequency_gain <= min(passed) * (1 + 1e-12)
    assert d.relative_degree == 1 and high_frequency_gain(d.K)[1] == 1
    text = str(d)
    assert "integrators" in text and "validated" in text and "every spec met" in text


def test_no_design_is_an_error_naming_what_binds():
    """The ACC benchmark (a non-collocated double integrator) with PIDs only and one round: no PID
    meets it, and the error says what was tried and what binds; nothing invalid is returned."""
    acc = benchmarks(["ACC benchmark"])[0].problem
    with pytest.raises(DesignError, match="PID") as err:
        qftedu.design(acc, structures=("pid",), lp=False, rounds=1, progress=False)
    assert "no design" in str(err.value) and "round 1" in str(err.value)


def test_bad_arguments_are_named():
    with pytest.raises(TypeError, match="qftedu.Problem"):
        qftedu.design("not a problem")
    with pytest.raises(ValueError, match="unknown structure"):
        qftedu.design(t1.problem, structures=("pidd",))
    with pytest.raises(ValueError, match="rounds"):
        qftedu.design(t1.problem, rounds=0)
    with pytest.raises(ValueError, match="room_db"):
        qftedu.design(t1.problem, room_db=float("nan"))


@pytest.mark.parametrize("seed,time_scale", [(seed, 1.0) for seed in range(6)] + [(6, 1e6), (7, 1e-6)])
def test_random_well_posed_problems_are_designed_and_validated(seed, time_scale):
    """Problems design has never seen (random families, time scales from 10⁻² to 10² rad/s, and two
    in other units, s → s/10⁶ and s → s/10⁻⁶; specs a known controller meets with room): a validated
    2-DOF design, checked here on other plants by roots and by direct evaluation of |T| and |F T|
    over a dense grid. (The benchmark `make bench` runs 20 seeds for the success rate.)"""
    rp = random_problem(seed, time_scale=time_scale)
    pb = rp.problem
    d = qftedu.design(pb, progress=False)
    assert d.report.ok
    params = pb.plant.random(150, seed=seed + 100)
    assert _roots_stable(d.K, pb.plant, params, time_scale)
    w = np.geomspace(pb.frequencies.min() / 10, pb.frequencies.max() * 10, 2000)
    for spec, ex in _direct_db(pb, d.K, d.F, params, w).items():
        assert ex <= 0.01, (spec, rp.description)


def test_problem_max_frequency():
    """A spec imposed up to a frequency: bounds only at the design frequencies up to there, validation
    only up to there; errors name the spec."""
    p = qftedu.Problem(t1.plant, t1.frequencies, margin=1.2, sensitivity=t1.output_disturbance,
                       max_frequency={"sensitivity": 10.0})
    assert p.bound_sets["sensitivity"].w.tolist() == [0.1, 5.0, 10.0]
    assert p.limit("sensitivity") == 10.0 and p.limit("input_disturbance") == np.inf
    rep = analysis.validate(p, t1.published_controller, n_random=20)
    w, ex = rep.curves["sensitivity |S|"]
    assert np.all(np.isneginf(ex[w > 10])) and rep.excess("sensitivity |S|") <= 0
    # tracking is held up to its limit, but no higher than the highest design frequency
    from qftedu.cases import horowitz
    q = qftedu.Problem(horowitz.plant, horowitz.frequencies, tracking=horowitz.problem.tracking)
    assert q.limit("tracking") == horowitz.frequencies.max()
    q = qftedu.Problem(horowitz.plant, horowitz.frequencies, tracking=horowitz.problem.tracking, tracking_max_frequency=5.0)
    assert q.limit("tracking") == 5.0 and q.bound_sets["tracking"].w.max() <= 5.0
    grid = analysis.dense_grid(q)
    assert grid.size == 400 and np.isclose(grid[0], q.frequencies.min() / 10) and np.isclose(grid[-1], q.frequencies.max() * 10)
    assert analysis.validate(q, horowitz.controller, horowitz.prefilter, n_random=5).curves["tracking |F T|"][0].max() <= 5.0
    with pytest.raises(ValueError, match="unknown spec 'margin'"):
        qftedu.Problem(t1.plant, t1.frequencies, margin=1.2, max_frequency={"margin": 10.0})
    with pytest.raises(ValueError, match="no input_disturbance spec"):
        qftedu.Problem(t1.plant, t1.frequencies, margin=1.2, max_frequency={"input_disturbance": 10.0})
    with pytest.raises(ValueError, match="below every design frequency"):
        qftedu.Problem(t1.plant, t1.frequencies, margin=1.2, sensitivity=0.5, max_frequency={"sensitivity": 0.01})


def test_an_improper_weight_is_a_weight():
    """The toolbox's output-disturbance weight grows like ω: a weight is evaluated on the axis only."""
    w = np.array([0.1, 10.0, 1000.0])
    vals = qftedu.specs.weight_on(t1.output_disturbance, w)
    direct = np.abs(0.02 * ((1j * w) ** 3 + 64 * (1j * w) ** 2 + 748j * w + 2400) / ((1j * w) ** 2 + 14.4j * w + 169))
    assert np.allclose(vals, direct, rtol=1e-12)


def test_published_benchmark_controllers_as_validated():
    """The new published problems: the toolbox's strictly proper design meets its example 1 and the
    ACC benchmark's demo controller its margin (checked here by direct evaluation and roots)."""
    for name, K in (("toolbox example 1", t1.published_controller), ("ACC benchmark", None)):
        b = benchmarks([name])[0]
        K = b.published if K is None else K
        params = b.problem.plant.random(200, seed=5)
        assert _roots_stable(K, b.problem.plant, params)
        w = np.geomspace(1e-3, 1e3, 4000)
        for spec, ex in _direct_db(b.problem, K, None, params, w).items():
            assert ex <= 1e-3, (name, spec)


def test_the_benchmark_table_is_backed_by_its_designs():
    """benchmarks/design_set.json (the table `make bench` prints and chapter 08 shows) stores every
    design it reports: each K (and F) passes validation on its problem, again, by closed-loop roots
    of plants drawn with another seed and by direct evaluation over a dense grid; its gain and ratio
    are what the table says; and it is no larger than the published controller's wherever that
    controller itself passes validation."""
    import json
    from pathlib import Path

    table = json.loads((Path(__file__).resolve().parent.parent / "benchmarks" / "design_set.json").read_text())
    rows = {r["name"]: r for r in table["problems"]}
    assert set(rows) == {b.name for b in benchmarks()}
    for b in benchmarks():
        r = rows[b.name]
        assert r["k"] is not None, b.name
        K = control.tf(*r["K"])
        F = control.tf(*r["F"]) if r["F"] is not None else None
        assert r["k"] == pytest.approx(high_frequency_gain(K, b.problem.frequencies.max())[0], rel=1e-9)
        assert r["ratio"] == pytest.approx(r["k"] / b.published_high_frequency_gain, rel=1e-9)
        assert analysis.validate(b.problem, K, F, n_random=50, seed=7, check_stability=False).ok, b.name
        params = b.problem.plant.random(60, seed=8)
        assert _roots_stable(K, b.problem.plant, params), b.name
        w = np.geomspace(b.problem.frequencies.min() / 10, b.problem.frequencies.max() * 10, 1500)
        for spec, ex in _direct_db(b.problem, K, F, params, w).items():
            assert ex <= 0.01, (b.name, spec)
        assert r["ratio"] <= 1.0 or not analysis.validate(b.problem, b.published, n_random=50).ok, b.name


def test_chapter_08_shows_the_measured_benchmark_table():
    """Chapter 08's benchmark table is the one benchmarks/design_set.json holds, row for row."""
    import importlib.util
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("design_set", root / "benchmarks" / "design_set.py")
    design_set = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(design_set)
    expected = design_set.markdown(json.loads((root / "benchmarks" / "design_set.json").read_text()))
    nb = json.loads((root / "chapters" / "08-fixed-structure-controllers.ipynb").read_text())
    text = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")
    assert expected in text


def test_the_acc_benchmark_margin_alone_leaves_the_spring_undamped():
    """What chapter 08 says of the ACC benchmark's stored design: every closed loop is stable, but its
    least damping over the box is 10⁻⁷…3·10⁻⁶ (the toolbox's controller: 0.0025…0.02) — the margin
    spec alone does not ask for more."""
    import json
    from pathlib import Path

    table = json.loads((Path(__file__).resolve().parent.parent / "benchmarks" / "design_set.json").read_text())
    row = next(r for r in table["problems"] if r["name"] == "ACC benchmark")
    b = benchmarks(["ACC benchmark"])[0]
    ours, theirs = [], []
    for k in np.linspace(0.5, 2.0, 7):
        P = b.problem.plant.tf(k=k)
        for K, out in ((control.tf(*row["K"]), ours), (b.published, theirs)):
            L = K * P
            r = np.roots(np.polyadd(L.num[0][0], L.den[0][0]))
            assert np.all(r.real < 0)
            out.append(np.min(-r.real / np.abs(r)))
    assert 5e-8 < min(ours) and max(ours) < 5e-6
    assert 2e-3 < min(theirs) and max(theirs) < 3e-2


def test_the_published_zolotas_halikias_pid_fails_validation_at_any_scale_tried():
    """What chapter 08 says of the one ratio above 1: Zolotas and Halikias's PID misses the tracking
    spread between the design frequencies, by 0.37 dB as published and still at 1.3 times its gain."""
    b = benchmarks(["Zolotas-Halikias"])[0]
    rep = analysis.validate(b.problem, b.published, check_stability=False)
    assert 0.36 < rep.excess("tracking spread") < 0.38
    for scale in (1.05, 1.1, 1.2, 1.3):
        assert analysis.validate(b.problem, b.published * scale, check_stability=False).excess("tracking spread") > 0.005
