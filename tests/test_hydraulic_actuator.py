"""The hydraulic-actuator model (qftedu.cases.hydraulic_actuator): the derived linearisation
against a finite-difference Jacobian of the non-linear model and against its small-step responses,
the closed-form transfer function against the state-space model, and the operating point against
its defining equations."""
import control
import numpy as np
import pytest

from qftedu.cases import hydraulic_actuator as hy


def _params(j):
    return {k: float(v[j]) for k, v in hy.plant.random(8, seed=4).items()}


@pytest.mark.parametrize("j", range(4))
def test_operating_point_balances_flows_and_force(j):
    p = _params(j)
    op = hy.operating_point(**p)
    c = hy.CONSTANTS
    x0 = np.array([float(op[k]) for k in ("xv", "P1", "P2", "x", "v")])
    f = hy.rhs(0.0, x0, float(op["u"]), {**hy.nominal_parameters(), **p}, x0[3])
    assert np.allclose(f, 0, atol=1e-6)          # a steady state of the non-linear model
    assert np.isclose(c["A1"] * op["P1"] - c["A2"] * op["P2"], c["F0"])
    assert np.isclose(p["ke"] * op["x"], c["F0"])


@pytest.mark.parametrize("j", range(4))
def test_linearisation_against_finite_differences(j):
    p = _params(j)
    A, B, C, D = hy.linear_model(**p)
    J, Bu = hy.jacobian(**p)
    assert np.allclose(A, J, rtol=1e-5, atol=1e-6 * np.abs(A).max())
    assert np.allclose(B, Bu, rtol=1e-6)


@pytest.mark.parametrize("j", range(4))
def test_closed_form_transfer_function_equals_the_state_space_model(j):
    p = _params(j)
    A, B, C, D = hy.linear_model(**p)
    w = np.geomspace(0.01, 1e5, 50)
    G_ss = np.array([(C @ np.linalg.solve(1j * wk * np.eye(5) - A, B))[0, 0] for wk in w])
    assert np.allclose(hy.plant.response(w, {k: [v] for k, v in p.items()})[:, 0], G_ss, rtol=1e-9)
    assert np.allclose(hy.plant.tf(**p)(1j * w), G_ss, rtol=1e-8)


def test_plant_is_fifth_order_over_second_with_the_hydraulic_resonance():
    G = hy.plant.tf()
    assert len(G.den[0][0]) == 6 and len(G.num[0][0]) == 3
    r = np.roots(G.den[0][0])
    res = r[np.abs(r.imag) > 1]
    wn, zeta = np.abs(res[0]), -res[0].real / np.abs(res[0])
    assert 900 < wn < 1100 and 0.01 < zeta < 0.1
    assert np.all(r.real < 0)                      # leakage and K_c turn the integrator into a slow pole


@pytest.mark.parametrize("j", [0, 1])
def test_small_steps_non_linear_against_linear(j):
    p = _params(j)
    t = np.linspace(0, 0.3, 601)
    u = lambda tt: 0.01 * (tt > 0.01)
    _, F, _ = hy.simulate_nonlinear(u, t, **p)
    _, Fl = hy.simulate_linear(u, t, **p)
    assert np.max(np.abs((F - F[0]) - Fl)) <= 0.01 * np.max(np.abs(Fl))


def test_operating_point_errors():
    with pytest.raises(ValueError, match="F0|pressures"):
        hy.operating_point(F0=1e6)
