"""Time delays: the Nyquist criterion with an exact delay (stability.closed_loop_rhp_poles(L, delay)),
the delay margin, and DelayPlant. Truths: the closed-form stability limit of k·e^{-sτ}/s, closed-loop
roots of rational loops, closed-loop roots with a high-order Padé approximant where it is accurate,
and direct evaluation of e^{-jωτ}."""
import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import qftedu
from qftedu import analysis, bounds, stability
from qftedu.systems import phase_deg

s = control.tf("s")


def _pade(tau, n=14):
    num, den = control.pade(tau, n)
    return control.tf(num, den)


def _rhp_by_roots(L):
    return int(np.sum(control.feedback(L, 1).poles().real > 0))


@pytest.mark.parametrize("scale", [1.0, 1e6, 1e-6])
@given(k=st.floats(0.05, 50.0), ratio=st.floats(0.02, 3.0))
@settings(max_examples=60, deadline=None)
def test_integrator_with_delay_matches_closed_form(scale, k, ratio):
    """k e^{-sτ}/s is stable exactly when kτ < π/2; at kτ = π/2·ratio it has 2·⌈(ratio − 1)/4 + …⌉ RHP
    roots: its characteristic roots cross the axis at ω = k when kτ = π/2 + 2πm, two more each time."""
    if abs(ratio - 1.0) < 1e-3 or min(abs(ratio - (1 + 4 * m)) for m in range(3)) < 1e-3:
        return
    tau = ratio * np.pi / 2 / k
    L = (k * scale) / s
    expected = 2 * sum(1 for m in range(10) if ratio > 1 + 4 * m)
    assert stability.closed_loop_rhp_poles(L, tau / scale) == expected
    assert stability.is_stable(L, tau / scale) == (ratio < 1)


def _random_loop(draw_roots, gain):
    poles, zeros = draw_roots
    den = np.real(np.poly(poles))
    num = gain * np.real(np.poly(zeros)) if len(zeros) else np.array([gain])
    return control.tf(num, den)


def _value(lo, hi):
    """A root coordinate: two decimals, away from zero (a root at the origin is drawn as such)."""
    return st.floats(lo, hi).map(lambda x: round(x, 2)).filter(lambda x: abs(x) >= 0.05)


@st.composite
def loops(draw, max_poles=4):
    n = draw(st.integers(1, max_poles))
    poles = []
    while len(poles) < n:
        if n - len(poles) >= 2 and draw(st.booleans()):
            re, im = draw(_value(-5, 2)), draw(_value(0.1, 5))
            poles += [complex(re, im), complex(re, -im)]
        else:
            kind = draw(st.sampled_from(["real", "origin"]))
            poles.append(0.0 if kind == "origin" and poles.count(0.0) < 2 else draw(_value(-5, 2)))
    m = draw(st.integers(0, len(poles) - 1))
    zeros = [draw(_value(-5, 5)) for _ in range(m)]
    gain = round(draw(st.floats(0.1, 30)), 2) * draw(st.sampled_from([1, -1]))
    return _random_loop((np.array(poles, dtype=complex), np.array(zeros)), gain)


@given(L=loops())
@settings(max_examples=150, deadline=None)
def test_delay_rule_without_delay_matches_closed_loop_roots(L):
    """The interval-endpoint count with τ = 0 gives the closed-loop roots' count (random rational loops
    with RHP poles, integrators, complex pairs and either sign of gain)."""
    try:
        expected = stability.closed_loop_rhp_poles(L)       # refuses loops near the critical point
    except ValueError:
        return
    assert stability._delayed_rhp(L, 0.0) == expected == _rhp_by_roots(L)


@given(L=loops(3), x=st.floats(0.05, 4.0))
@settings(max_examples=120, deadline=None)
def test_delay_rule_matches_pade_roots(L, x):
    """With a delay τ = x/ω_c (ω_c the highest gain crossover), the count agrees with the closed-loop
    roots of L times a 14th-order Padé approximant (within 1e-8° of e^{-jωτ} up to ωτ ≈ 6), on loops
    whose every |L| = 1 crossing lies below 1.5 ω_c."""
    lp = stability._loop(L)
    wc = stability._gain_crossings(lp) * lp.scale
    if not wc.size or lp.nu < 0:
        return
    tau = x / wc.max()
    try:
        Z = stability.closed_loop_rhp_poles(L, tau)
        rational_Z = stability.closed_loop_rhp_poles(L)
    except ValueError:
        return
    # skip loops within 2 % of changing their count (a delay margin near τ)
    for t in (0.98 * tau, 1.02 * tau):
        try:
            if stability.closed_loop_rhp_poles(L, t) != Z:
                return
        except ValueError:
            return
    assert Z == _rhp_by_roots(L * _pade(tau)), (L, tau, rational_Z)


@pytest.mark.parametrize("scale", [1.0, 1e6, 1e-6])
@given(L=loops(3))
@settings(max_examples=60, deadline=None)
def test_delay_margin_is_where_stability_is_lost(scale, L):
    """Stable at 0.99 of the delay margin, unstable at 1.01 of it (time scale s → s/a too)."""
    try:
        if not stability.is_stable(L):
            return
        dm = stability.delay_margin(L)
    except ValueError:
        return
    if not np.isfinite(dm) or dm == 0:
        return
    Ls = control.tf(np.ravel(L.num[0][0]), np.ravel(L.den[0][0]))
    # L(s/a): frequencies ×a, delays ÷a
    n, d = np.ravel(Ls.num[0][0]), np.ravel(Ls.den[0][0])
    La = control.tf(n / scale ** np.arange(len(n) - 1, -1, -1), d / scale ** np.arange(len(d) - 1, -1, -1))
    assert stability.delay_margin(La) == pytest.approx(dm / scale, rel=1e-9)
    assert stability.is_stable(La, 0.99 * dm / scale)
    try:
        assert not stability.is_stable(La, 1.01 * dm / scale)
    except ValueError:
        pass


def test_delay_margin_closed_forms():
    assert stability.delay_margin(4 / s) == pytest.approx(np.pi / 8, rel=1e-12)
    L = 10 / (s + 1)                    # crossover √99, phase margin π − atan √99
    wc = np.sqrt(99.0)
    assert stability.delay_margin(L) == pytest.approx((np.pi - np.arctan(wc)) / wc, rel=1e-12)
    assert stability.delay_margin(0.5 / (s + 1)) == np.inf


def test_first_order_loop_root_counts_match_pade():
    L = 10 / (s + 1)
    for tau, Z in ((0.01, 0), (0.1, 0), (0.2, 2), (1.0, 4)):
        assert stability.closed_loop_rhp_poles(L, tau) == Z == _rhp_by_roots(L * _pade(tau))


def test_delay_errors_name_the_problem():
    with pytest.raises(ValueError, match="non-negative"):
        stability.closed_loop_rhp_poles(1 / s, -0.1)
    with pytest.raises(ValueError, match="finite"):
        stability.is_stable(1 / s, float("nan"))
    with pytest.raises(TypeError, match="real number"):
        stability.is_stable(1 / s, "0.1")
    with pytest.raises(ValueError, match="neutral"):
        stability.closed_loop_rhp_poles(2 * (s + 1) / (s + 3), 0.1)
    with pytest.raises(ValueError, match="continuous-time"):
        stability.closed_loop_rhp_poles(control.tf([0.5], [1, -0.5], 0.1), 0.1)
    with pytest.raises(ValueError, match="critical point"):   # k/s at kτ = π/2 exactly
        stability.closed_loop_rhp_poles(1 / s, np.pi / 2)
    with pytest.raises(ValueError, match="unstable without delay"):
        stability.delay_margin(0.5 / (s - 1))


# ---- DelayPlant -----------------------------------------------------------------------------

def _family(tau=(0.05, 0.2), scale=1.0):
    return qftedu.DelayPlant(lambda s, k, a: k * a / (s * (s + a)), "tau", k=(1, 4), a=(scale, 3 * scale),
                             tau=(tau[0] / scale, tau[1] / scale), nominal=dict(k=1, a=scale, tau=tau[0] / scale))


def test_delay_plant_response_is_the_rational_part_times_the_exact_delay():
    pl = _family()
    w = np.geomspace(0.01, 300, 57)
    rng = np.random.default_rng(3)
    p = {"k": rng.uniform(1, 4, 9), "a": rng.uniform(1, 3, 9), "tau": rng.uniform(0.05, 0.2, 9)}
    direct = p["k"] * p["a"] / ((1j * w[:, None]) * (1j * w[:, None] + p["a"])) * np.exp(-1j * w[:, None] * p["tau"])
    np.testing.assert_allclose(pl.response(w, p), direct, rtol=1e-13)
    assert pl.names == ["k", "a", "tau"] and pl.delay(tau=0.1) == 0.1 and pl.delay() == 0.05


@pytest.mark.parametrize("scale", [1.0, 1e6, 1e-6])
def test_delay_plant_template_phase_is_exact(scale):
    """The nominal's phase in a template: arg of the rational part minus ωτ, continuous, against a
    dense np.unwrap of the direct response (steps far below 180°)."""
    pl = _family(scale=scale)
    w = np.array([0.1, 1.0, 10.0, 30.0, 100.0]) * scale
    tpl = pl.template(w, "grid", n=3)
    dense = np.geomspace(1e-4 * scale, w.max(), 200001)
    tau0 = pl.delay()
    ph = np.degrees(np.unwrap(np.angle(1 / (1j * dense * (1j * dense + scale)) * np.exp(-1j * dense * tau0))))
    ph += -90.0 - ph[0] + np.degrees(np.angle(1 / (1j * dense[0] * (1j * dense[0] + scale)) / (1 / (1j * dense[0] * scale))))
    expected = np.interp(w, dense, ph)
    np.testing.assert_allclose(tpl.nominal_phase_deg, expected, atol=1e-3)
    np.testing.assert_allclose(tpl.nominal_phase_deg, phase_deg(pl.rational_tf(), w) - np.degrees(w * tau0), atol=1e-9)


def test_delay_plant_pade_is_as_accurate_as_documented():
    pl = qftedu.DelayPlant(lambda s, k: k / (s + 1), 0.5, k=(1, 2))
    for n, x_max in ((4, 2.5), (6, 5.1), (8, 7.9), (10, 11.0), (12, 14.1)):
        pl.pade_order = n
        w = np.linspace(0.01, x_max / 0.5, 400)
        G = pl.tf(k=1.5)
        approx = G(1j * w)
        exact = pl.response(w, {"k": 1.5})[:, 0]
        assert np.max(np.abs(np.angle(approx / exact, deg=True))) < 0.01
        np.testing.assert_allclose(np.abs(approx), np.abs(exact), rtol=1e-12)


def test_delay_plant_errors():
    with pytest.raises(ValueError, match="argument of the rational model"):
        qftedu.DelayPlant(lambda s, k, tau: k / (s + 1), "tau", k=(1, 2), tau=(0, 1))
    with pytest.raises(ValueError, match="non-negative"):
        qftedu.DelayPlant(lambda s, k: k / (s + 1), "tau", k=(1, 2), tau=(-0.1, 1))
    with pytest.raises(ValueError, match="non-negative"):
        qftedu.DelayPlant(lambda s, k: k / (s + 1), -0.1, k=(1, 2))
    with pytest.raises(TypeError, match="parameter name or a number"):
        qftedu.DelayPlant(lambda s, k: k / (s + 1), [0.1], k=(1, 2))
    with pytest.raises(ValueError, match="right-half-plane poles changes"):
        qftedu.DelayPlant(lambda s, a: 1 / (s - a), "tau", a=(-1, 1), tau=(0, 0.1))
    with pytest.raises(ValueError, match="unknown parameter"):
        _family().rational_tf(b=1)


def test_u_contour_refuses_an_uncertain_delay_and_takes_a_fixed_one():
    with pytest.raises(ValueError, match="not a vertical segment"):
        bounds.u_contour(1.3, plant=_family())
    fixed = qftedu.DelayPlant(lambda s, k, a: k * a / (s * (s + a)), 0.1, k=(1, 4), a=(1, 3))
    u = bounds.u_contour(1.3, plant=fixed)
    assert u.delta_db == pytest.approx(20 * np.log10(12), abs=1e-6)     # k·a from 1 to 12


@pytest.mark.parametrize("scale", [1.0, 1e6, 1e-6])
def test_validate_decides_delay_loops_by_the_exact_rule(scale):
    """analysis.validate's unstable plants are those whose Padé-approximated closed loop has RHP
    roots (a delay where the 14th-order approximant is accurate at every crossover), s → s/a too."""
    pl = _family(tau=(0.05, 0.6), scale=scale)
    K = control.tf([2.0 * scale], [1.0 / scale, 1.0])       # crossovers up to ≈ 4 a rad/s
    pr = qftedu.Problem(pl, np.array([0.1, 1.0, 3.0]) * scale, margin=1.3)
    rep = analysis.validate(pr, K, n_random=30)
    params = analysis.samples(pl, 30)
    unstable = 0
    for j in range(len(params["k"])):
        p = {k: float(v[j]) for k, v in params.items()}
        unstable += _rhp_by_roots(K * pl.rational_tf(**p) * _pade(p["tau"])) > 0
    assert 0 < len(rep.unstable) == unstable < len(params["k"])
    assert rep.delayed and "exact delay" in str(rep)


@pytest.mark.parametrize("scale", [1.0, 1e6, 1e-6])
@given(L=loops(3))
@settings(max_examples=60, deadline=None)
def test_gain_crossovers_are_where_the_magnitude_is_one(scale, L):
    """|L(jω_c)| = 1 at every reported crossover (direct evaluation), and a dense grid finds a sign
    change of |L| − 1 near each one and nowhere else."""
    n, d = np.ravel(L.num[0][0]), np.ravel(L.den[0][0])
    La = control.tf(n / scale ** np.arange(len(n) - 1, -1, -1), d / scale ** np.arange(len(d) - 1, -1, -1))
    wc = stability.gain_crossovers(La)
    mag = lambda w: np.abs(np.polyval(np.ravel(La.num[0][0]), 1j * w) / np.polyval(np.ravel(La.den[0][0]), 1j * w))
    np.testing.assert_allclose(mag(wc), 1.0, rtol=1e-6)
    grid = np.geomspace(1e-4, 1e4, 20001) * scale
    with np.errstate(all="ignore"):
        sign = np.sign(np.log(mag(grid)))
    changes = grid[1:][(sign[1:] != sign[:-1]) & np.isfinite(sign[1:]) & np.isfinite(sign[:-1])]
    for c in changes:      # every sign change on the grid is a reported crossover (within a grid step)
        assert np.min(np.abs(np.log(wc / c))) < 2e-3


@pytest.mark.parametrize("scale", [1.0, 1e6, 1e-6])
def test_every_plant_gives_its_loop_and_nominal_response(scale):
    """The one interface validate and Problem use: a rational plant's loop is (K·P, 0) and its nominal
    response P0(jω); a delay plant's is (K·R, τ) and R0(jω)·e^{−jωτ}, exactly (not its Padé tf). Truths:
    the models evaluated directly at s = jω."""
    w = np.geomspace(0.01, 100, 37) * scale
    model = lambda s, k, a: k * a / (s * (s + a / scale) * scale)     # noqa: E731  (time scale s → s·scale)
    rational = qftedu.UncertainPlant(model, k=(1, 4), a=(1, 3))
    delayed = qftedu.DelayPlant(model, 0.3 / scale, k=(1, 4), a=(1, 3))
    K = control.tf([2.0], [1.0])
    k0, a0 = rational.nominal["k"], rational.nominal["a"]
    assert not rational.delayed and delayed.delayed
    L, tau = rational.loop(K, k=4.0)
    assert tau == 0.0 and np.allclose(L(1j * w), 2 * model(1j * w, 4.0, a0), rtol=1e-9)
    L, tau = delayed.loop(K, k=4.0)
    assert tau == 0.3 / scale and np.allclose(L(1j * w), 2 * model(1j * w, 4.0, a0), rtol=1e-9)
    assert np.allclose(rational.nominal_response(w), model(1j * w, k0, a0), rtol=1e-9)
    exact = model(1j * w, k0, a0) * np.exp(-1j * w * 0.3 / scale)
    assert np.allclose(delayed.nominal_response(w), exact, rtol=1e-12)
    assert np.allclose(qftedu.Problem(delayed, [1.0 * scale], margin=1.3).nominal_response(w), exact, rtol=1e-12)
