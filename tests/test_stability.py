"""Nyquist and Nichols-chart stability against the closed-loop roots (the independent truth)."""
import control
import numpy as np
import pytest

from qftedu import stability
from conftest import closed_loop_rhp


def routh_limit(den_coeffs, kmax=1e6):
    """Largest gain k keeping roots of den + k stable, found by bisection on the roots."""
    stable = lambda k: np.all(np.roots(np.polyadd(den_coeffs, [k])).real < 0)  # noqa: E731
    lo, hi = 1e-9, kmax
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def test_manual_examples(s):
    # toolbox manual, chapter 4: k/((s+1)(s+5)(s+10)) "stable below 1000"; Routh gives 990 exactly
    P1 = 1 / ((s + 1) * (s + 5) * (s + 10))
    assert routh_limit(np.poly([-1, -5, -10])) == pytest.approx(990, rel=1e-9)
    for k in (1, 100, 500, 989, 991, 1000, 3000):
        assert stability.is_stable(k * P1) == (k < 990), k
    c = stability.nichols_crossings(3000 * P1)
    assert float(c) == -1 and c.closed_loop_rhp_poles == 2 and len(c.crossings) == 1
    # k/(s(s+1)(s+10)) "stable below 100"; Routh gives 110
    P2 = 1 / (s * (s + 1) * (s + 10))
    for k in (1, 50, 100, 109, 111, 500):
        assert stability.is_stable(k * P2) == (k < 110), k


def test_critical_point_is_an_error(s):
    P1 = 1 / ((s + 1) * (s + 5) * (s + 10))
    with pytest.raises(ValueError, match="critical point"):
        stability.is_stable(990 * P1)
    with pytest.raises(ValueError, match="critical point"):
        stability.nichols_crossings(-1 / (s + 1) * 1.0)  # L(0) = -1
    with pytest.raises(ValueError, match="critical point"):
        stability.encirclements(990 * P1)
    with pytest.raises(ValueError, match="improper"):
        stability.is_stable(-(s + 2) / (s + 1))  # L(∞) = −1
    with pytest.raises(ValueError, match="improper"):
        stability.is_stable(s ** 2 / (s + 1))


def test_cancellation_on_axis_is_an_error(s):
    with pytest.raises(ValueError, match="cancels"):
        stability.is_stable(s / (s * (s + 1)))
    with pytest.raises(ValueError, match="cancels"):
        stability.is_stable((s ** 2 + 4) / ((s ** 2 + 4) * (s + 1) ** 2))


@pytest.mark.parametrize("make, P, N, Z", [
    (lambda s: 2 * (s + 2) / ((s - 1) * (s + 5)), 1, 0, 1),      # unstable pole, too little gain
    (lambda s: 5 * (s + 2) / ((s - 1) * (s + 5)), 1, 0.5, 0),    # starts on −180° above 0 dB
    (lambda s: -3 / (s + 1), 0, -0.5, 1),                        # negative gain
    (lambda s: -0.5 / (s + 1), 0, 0, 0),
    (lambda s: 0.5 * (1 - s) / (s * (s + 2)), 0, 0, 0),          # non-minimum phase
    (lambda s: 3 * (1 - s) / (s * (s + 2)), 0, -1, 2),
    (lambda s: 100 * (s + 1) ** 2 / (s ** 2 * (s + 10) * (s + 20)), 0, 0, 0),   # type 2
    (lambda s: 5 * (s + 0.5) ** 3 / (s ** 3 * (s + 10) ** 2), 0, -1, 2),        # type 3, low gain
    (lambda s: 50 * (s + 0.5) ** 3 / (s ** 3 * (s + 10) ** 2), 0, 0, 0),        # type 3, enough gain
    (lambda s: 10 / ((s ** 2 + 4) * (s + 1)), 0, -1, 2),        # imaginary-axis poles
    (lambda s: -2 * (s + 1) / (s + 3), 0, -0.5, 1),              # ends on the critical line
])
def test_cases(s, make, P, N, Z):
    L = make(s)
    c = stability.nichols_crossings(L)
    assert (c.open_loop_rhp_poles, float(c), c.closed_loop_rhp_poles) == (P, N, Z)
    assert closed_loop_rhp(L)[0] == Z
    assert stability.encirclements(L) == P - Z


def random_loop(rng):
    nu = int(rng.integers(0, 4))
    poles = []
    for _ in range(int(rng.integers(1, 5))):
        if rng.random() < 0.3:
            wn, z = 10 ** rng.uniform(-1, 1.5), rng.uniform(-0.8, 0.9)
            poles += [complex(-z * wn, wn * np.sqrt(1 - z * z)), complex(-z * wn, -wn * np.sqrt(1 - z * z))]
        else:
            poles.append(rng.choice([-1, 1], p=[0.7, 0.3]) * 10 ** rng.uniform(-1, 1.5))
    if rng.random() < 0.1:
        w0 = 10 ** rng.uniform(-0.5, 1)
        poles += [1j * w0, -1j * w0]
    zeros = [rng.choice([-1, 1], p=[0.7, 0.3]) * 10 ** rng.uniform(-1, 1.5)
             for _ in range(int(rng.integers(0, len(poles) + nu + 1)))]
    k = rng.choice([-1, 1]) * 10 ** rng.uniform(-2, 3)
    den = np.real(np.poly(poles + [0] * nu))
    num = k * np.real(np.poly(zeros)) if zeros else np.array([k])
    return control.tf(num, den), nu


def test_random_loops_against_closed_loop_roots():
    """Hundreds of loops with integrators (type 0–3), RHP poles, NMP zeros, imaginary-axis poles,
    negative gains and biproper loops: Nichols rule, Nyquist winding and roots all agree."""
    rng = np.random.default_rng(2008)
    checked, types, unstable_ol, unstable_cl, halves = 0, set(), 0, 0, 0
    while checked < 600:
        L, nu = random_loop(rng)
        Z, margin = closed_loop_rhp(L)
        if margin < 1e-6:  # closed-loop pole on the axis: ambiguous truth
            continue
        c = stability.nichols_crossings(L)
        assert c.closed_loop_rhp_poles == Z, L
        assert stability.encirclements(L) == c.open_loop_rhp_poles - Z, L
        assert stability.is_stable(L) == (Z == 0)
        checked += 1
        types.add(nu)
        unstable_ol += c.open_loop_rhp_poles > 0
        unstable_cl += Z > 0
        halves += float(c) % 1 != 0
    assert types == {0, 1, 2, 3} and unstable_ol > 100 and unstable_cl > 100 and halves > 50


def test_gain_margins_against_roots(s):
    rng = np.random.default_rng(7)
    for _ in range(40):
        L, _ = random_loop(rng)
        try:
            if not stability.is_stable(L):
                continue
        except ValueError:
            continue
        up, down = stability.gain_margins_db(L)
        for db, sign in ((up, 1), (down, -1)):
            if np.isfinite(db):
                inside = L * 10 ** (sign * db * (1 - 1e-4) / 20)
                beyond = L * 10 ** (sign * db * (1 + 1e-4) / 20)
                assert closed_loop_rhp(inside)[0] == 0
                assert closed_loop_rhp(beyond)[0] > 0
    up, down = stability.gain_margins_db(500 / ((s + 1) * (s + 5) * (s + 10)))
    assert up == pytest.approx(20 * np.log10(990 / 500), abs=1e-9) and down == np.inf


def test_crossings_report_frequency_and_line(s):
    L = 3000 / ((s + 1) * (s + 5) * (s + 10))
    (c,) = stability.nichols_crossings(L).crossings
    assert c.omega == pytest.approx(np.sqrt(65), rel=1e-9)  # Im L(jω) = 0 at ω² = 65
    assert c.phase_deg == -180 and c.direction == -1 and c.where == "curve"
    assert c.mag_db == pytest.approx(20 * np.log10(3000 / 990), abs=1e-9)


def test_integrator_arcs(s):
    assert stability.infinite_gain_arcs(1 / s ** 2) == [(0.0, 0.0, -180.0)]
    assert stability.infinite_gain_arcs(-1 / s) == [(0.0, -180.0, -270.0)]
    arcs = stability.infinite_gain_arcs(1 / ((s ** 2 + 4) * (s + 1)))
    assert len(arcs) == 1 and arcs[0][0] == pytest.approx(2.0) and arcs[0][1] - arcs[0][2] == pytest.approx(180)


# ---- regressions of ../shared/reference/defects/repros.py (B1, B2, C1, B9, B10) -------------------

def _scaled(L, a):
    """L(s/a) (the same loop in another time unit)."""
    num, den = L.num[0][0], L.den[0][0]
    sc = lambda c: np.asarray(c, float) * float(a) ** (-np.arange(len(c) - 1, -1, -1.0))  # noqa: E731
    return control.tf(sc(num), sc(den))


@pytest.mark.parametrize("a", [1e-8, 1e-3, 1.0, 1e3, 1e8])
def test_b1_the_verdict_does_not_depend_on_the_time_unit(a):
    L = control.tf([58.348, 108.2382, -1104.1853, -1780.1669, 2176.1048, 3199.9329],
                   [1.0, 15.7657, 115.9759, 600.0364, 2282.1849, 5319.1512, 6288.3901, 2745.4219])
    La = _scaled(L, a)
    assert closed_loop_rhp(La)[0] == 2             # a closed-loop pole pair at 0.904·a ± …j
    assert not stability.is_stable(La)
    c = stability.nichols_crossings(La)
    assert (float(c), c.closed_loop_rhp_poles) == (-1.0, 2)
    assert c.crossings[0].omega == pytest.approx(2.910959904585533 * a, rel=1e-9)
    assert stability.encirclements(La) == -2


def test_b2_poles_near_the_origin(s):
    # a pole at +1e-12: P = 1, and the closed loop s² + (1 − 1e-12)s + 1 − 1e-12 is stable
    L = 1 / ((s + 1) * (s - 1e-12))
    assert stability.open_loop_rhp_poles(L) == 1 and stability.is_stable(L)
    # a pole at −7.8e-144 (the constant term 4.5e-141): closed-loop poles 0.213 ± 9.727j
    L = control.tf([5.011872336273, 72.803650018562, 261.326422296484],
                   [1.0, 6.481184919410422, 89.46507290570362, 579.8396813304003, 4.509536119320385e-141])
    assert not stability.is_stable(L) and stability.closed_loop_rhp_poles(L) == 2
    L0 = control.tf(L.num[0][0], [1.0, 6.481184919410422, 89.46507290570362, 579.8396813304003, 0.0])
    assert not stability.is_stable(L0)


@pytest.mark.parametrize("make, Z", [
    (lambda s: -0.49 / s ** 2, 1),           # closed-loop poles ±0.7
    (lambda s: 0.5 / (s ** 2 + 1) ** 2, 2),   # ±0.335 ± 1.055j
    (lambda s: -4 / (s ** 2 + 1), 1),         # runs along the critical line above 0 dB: ±√3
    (lambda s: 4 / (s ** 2 * (s ** 2 + 1)), 2),
    (lambda s: -0.5 * (s ** 2 + 4) / (s ** 2 + 1), 1),
])
def test_c1_loops_real_at_every_frequency(s, make, Z):
    L = make(s)
    assert closed_loop_rhp(L)[0] == Z
    assert stability.closed_loop_rhp_poles(L) == Z and not stability.is_stable(L)
    assert stability.encirclements(L) == -Z
    stability.gain_margins_db(L)              # no broadcast error


@pytest.mark.parametrize("make", [lambda s: 1 / s ** 2, lambda s: 1 / (s ** 2 + 1)])
def test_c1_real_loops_through_the_critical_point_are_an_error(s, make):
    with pytest.raises(ValueError, match="critical point"):
        stability.is_stable(make(s))
    with pytest.raises(ValueError, match="critical point"):
        stability.gain_margins_db(make(s))


def test_b9_no_closed_loop_is_an_error(s):
    from qftedu import systems
    with pytest.raises(ValueError, match="identically zero"):
        systems.closed_loop_poles(control.tf(-1, 1))
    with pytest.raises(ValueError, match="improper"):
        systems.closed_loop_poles(-(s + 2) / (s + 1))


def test_b10_phase_at_bad_frequencies_is_an_error(s):
    from qftedu import systems
    for w in ([1.0, np.nan], [-1.0], [np.inf]):
        with pytest.raises(ValueError, match="non-negative and finite"):
            systems.phase_deg(1 / (s + 1), w)


def test_a_count_the_roots_contradict_is_an_error_not_an_answer(s, monkeypatch):
    """The safety net: if the crossing count and the closed-loop roots disagree, no answer is given."""
    monkeypatch.setattr(stability, "_closed_loop_rhp", lambda lp: 7)
    with pytest.raises(ValueError, match="too close to marginal"):
        stability.is_stable(1 / (s + 1))


def test_nearly_repeated_poles_by_the_axis_the_roots_decide(s):
    """Two pole pairs at nearly the same frequency, 1e-7 of it off the imaginary axis, and a pole at
    1e-11 (found by make fuzz): double precision cannot tell P, so the count and the roots disagree;
    the closed-loop roots are well conditioned and decide. Checked against the roots at 50 digits."""
    import mpmath

    k = 1.1219908049602794
    den = [1.0, 1.9173017373972976e-09, 2.262988865187066e-05, 2.080352693650674e-14, 1.280279650989872e-10,
           -1.0077497280856961e-20]
    L = control.tf([k], den)
    with pytest.raises(stability.UndecidedLoopError):
        stability.nichols_crossings(L)
    with mpmath.workdps(50):
        roots = mpmath.polyroots([mpmath.mpf(c) for c in np.polyadd(den, [k])], maxsteps=500, extraprec=300)
        truth = all(mpmath.re(r) < 0 for r in roots)
    assert stability.is_stable(L) == truth
    # with a P that is certain, a disagreement is still an error (the safety net)
    assert not stability._uncertain_real_parts([1.0, 1.0]).any()
