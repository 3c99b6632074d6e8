"""Validation reports against direct evaluation and closed-loop roots."""
import control
import numpy as np
import pytest

from qftedu import analysis
from qftedu.cases import horowitz
from qftedu.systems import closed_loop_poles

s = control.tf("s")
G = (3.0787e6 * s ** 2 + 3.5365e8 * s + 3.8529e8) / (s ** 3 + 1.5288e3 * s ** 2 + 1.0636e6 * s + 4.2810e7)
F = 1 / (s ** 2 / 16 + 1.4 * s / 4 + 1)


def direct_max_T(K, w, params):
    out = -np.inf
    for j in range(len(params["k"])):
        Lp = K * horowitz.plant.tf(k=params["k"][j], a=params["a"][j])
        Lw = np.array([complex(Lp(1j * x)) for x in w])
        out = max(out, np.max(np.abs(Lw / (1 + Lw))))
    return out


def test_published_design_validates():
    rep = analysis.validate(horowitz.problem, G, F, n_random=100)
    assert rep.ok, str(rep)
    # the published F's rounded coefficients leave the lowest plant a hair under T_L near 0.1 rad/s
    assert 0 <= rep.excess("tracking |F T|") < 1e-3
    # the worst |T| agrees with a direct evaluation over the same plants and frequencies
    params = analysis.samples(horowitz.plant, 100)
    worst_T = direct_max_T(G, rep.frequencies, params)
    assert 20 * np.log10(worst_T / 1.2) == pytest.approx(rep.excess("margin |T|"), abs=1e-9)
    assert rep.excess("margin |T|") == pytest.approx(20 * np.log10(1.183 / 1.2), abs=0.01)  # problems.md


def test_a_weaker_design_is_caught_and_located():
    rep = analysis.validate(horowitz.problem, 0.05 * G, F, n_random=50)
    assert not rep.ok
    assert rep.excess("tracking |F T|") > 0.5
    _, ex, w, p = next(r for r in rep.rows if r[0] == "tracking |F T|")
    assert 0.01 <= w <= 10 and set(p) == {"k", "a"}


def test_unstable_plants_are_listed_and_agree_with_roots():
    K = 2000 / (s / 50 + 1) ** 3  # destabilises the high-gain plants
    rep = analysis.validate(horowitz.problem, K, n_random=30)
    assert rep.unstable and not rep.disagreements
    for p in rep.unstable:
        assert np.any(closed_loop_poles(K * horowitz.plant.tf(**p)).real > 0)


def test_step_responses_shape_and_final_value():
    t, Y = analysis.step_responses(horowitz.problem, G, F, t=np.linspace(0, 6, 601), n_random=5)
    assert Y.shape == (1 + 4 + 5, 601)
    np.testing.assert_allclose(Y[:, -1], 1.0, atol=0.02)


def test_disturbance_and_effort_specs_against_direct_evaluation():
    from qftedu import Problem
    pr = Problem(horowitz.plant, horowitz.frequencies, margin=1.2, sensitivity=2.0, input_disturbance=0.05,
                 control_effort=1e4)
    rep = analysis.validate(pr, horowitz.controller, n_random=20, check_stability=False)
    params = analysis.samples(horowitz.plant, 20)
    w = rep.frequencies
    P = horowitz.plant.response(w, params)
    Kw = np.array([complex(horowitz.controller(1j * x)) for x in w])[:, None]
    S = 1 / (1 + Kw * P)
    for spec, value, W in (("sensitivity |S|", S, 2.0), ("input disturbance |P S|", P * S, 0.05),
                           ("control effort |K S|", Kw * S, 1e4)):
        assert rep.excess(spec) == pytest.approx(20 * np.log10(np.abs(value).max() / W), abs=1e-9)


def test_an_ideal_pid_is_validated():
    """An ideal PID is improper; the loop K·P is not, and validation takes it."""
    K = (3.89 * s ** 2 + 7.03 * s + 0.1) / s
    rep = analysis.validate(horowitz.problem, K, n_random=10, check_stability=True)
    params = analysis.samples(horowitz.plant, 10)
    assert 20 * np.log10(direct_max_T(K, rep.frequencies, params) / 1.2) == pytest.approx(rep.excess("margin |T|"), abs=1e-9)
    assert not rep.unstable
