"""Case study (thesis chapter 7): force control of an electro-hydraulic actuator in contact with an
environment — a *reconstruction*.

The thesis's own numbers are not available. This model follows the standard valve-controlled
cylinder (Merritt, *Hydraulic Control Systems*) and the force-control rig of Niksefat & Sepehri
(a single-rod cylinder driven by a servovalve, the contact a spring-damper), with values typical
of such rigs: they are representative, not the thesis's.

States x = (x_v, P1, P2, x, v): spool position (m), cap- and rod-side pressures (Pa), piston
position from first contact (m) and velocity (m/s). Input u: valve command (V). Output: the contact
force F = k_e x + b_e v (N).

* servovalve: τ ẋ_v = −x_v + K_v u;
* an underlapped four-way spool (underlap u_0, the valve's null leakage): each chamber is fed
  through an edge opening (u_0 + x_v)⁺ and drained through (u_0 − x_v)⁺,
  Q1 = C_d w [(u_0 + x_v)⁺ √(2(P_s − P1)/ρ) − (u_0 − x_v)⁺ √(2(P1 − P_r)/ρ)],
  Q2 = C_d w [(u_0 + x_v)⁺ √(2(P2 − P_r)/ρ) − (u_0 − x_v)⁺ √(2(P_s − P2)/ρ)]  (out of chamber 2),
  with sign-safe square roots;
* chambers with compressibility and cross-port leakage, V1 = V + A1(x − x0), V2 = V − A2(x − x0):
  (V1/β_e) Ṗ1 = Q1 − A1 v − C_l (P1 − P2),  (V2/β_e) Ṗ2 = −Q2 + A2 v + C_l (P1 − P2);
* load: m v̇ = A1 P1 − A2 P2 − b v − k_e x − b_e v.

At a steady contact force F0 the valve sits slightly open so that the chambers' flows balance the
leakage; linearising there gives flow gains K_q1, K_q2 and flow–pressure coefficients K_c1, K_c2
(the underlap's, the main source of hydraulic damping), and the force transfer function

    F/u = K_v/(τs + 1) · (k_e + b_e s) N_q(s) / [(m s² + (b + b_e) s + k_e) D(s) + s N_h(s)],

    a_i = V s/β_e + K_ci + C_l,  D = a1 a2 − C_l²,
    N_q = A1 K_q1 a2 + A2 K_q2 a1 − C_l (A1 K_q2 + A2 K_q1),  N_h = A1² a2 + A2² a1 − 2 A1 A2 C_l,

fifth order over second (derived in chapter 10 and checked there and in the tests against a
finite-difference Jacobian of the non-linear model). Units SI throughout (m, Pa, kg, s, N, V).
"""
from __future__ import annotations

import control
import numpy as np
from scipy.integrate import solve_ivp

from ..uncertainty import UncertainPlant

__all__ = ["PARAMETERS", "CONSTANTS", "nominal_parameters", "operating_point", "rhs", "jacobian",
           "linear_model", "force_tf", "plant", "simulate_nonlinear", "simulate_linear"]

#: The ten uncertain parameters: name → (nominal, (low, high), unit, meaning).
PARAMETERS = {
    "Ps": (10.3e6, (7e6, 14e6), "Pa", "supply pressure"),
    "beta": (689e6, (400e6, 1000e6), "Pa", "effective bulk modulus"),
    "Cdw": (0.0061, (0.00488, 0.00732), "m", "discharge coefficient × area gradient"),
    "Cl": (1e-13, (0.0, 5e-13), "m³/(s·Pa)", "cross-port leakage"),
    "m": (12.0, (10.0, 20.0), "kg", "moving mass"),
    "b": (250.0, (100.0, 500.0), "N·s/m", "viscous friction"),
    "ke": (40e3, (20e3, 200e3), "N/m", "environment stiffness"),
    "be": (50.0, (0.0, 200.0), "N·s/m", "environment damping"),
    "V": (1.0e-4, (0.5e-4, 1.5e-4), "m³", "trapped volume of each chamber at the operating position"),
    "tau": (3.5e-3, (2e-3, 5e-3), "s", "servovalve time constant"),
}

#: Fixed values: areas (m²), oil density (kg/m³), return pressure (Pa), valve gain (m/V),
#: spool underlap (m: the valve's null leakage) and the operating contact force (N).
CONSTANTS = dict(A1=1.14e-3, A2=0.633e-3, rho=870.0, Pr=0.0, Kv=5e-5, u0=2.5e-5, F0=2000.0)


def nominal_parameters() -> dict:
    """The ten parameters at their nominal values."""
    return {k: v[0] for k, v in PARAMETERS.items()}


def _sq(dp, rho):
    """Sign-safe orifice term sign(Δp)·√(2|Δp|/ρ) and its derivative 1/√(2ρ|Δp|)."""
    a = np.abs(dp)
    root = np.sqrt(2 * a / rho)
    with np.errstate(divide="ignore"):
        d = np.where(a > 0, 1.0 / np.sqrt(2 * rho * np.maximum(a, 1e-300)), np.inf)
    return np.sign(dp) * root, d


def _flows(xv, P1, P2, Ps, Cdw, c=CONSTANTS):
    """(Q1, Q2, K_q1, K_c1, K_q2, K_c2): flows into chamber 1 and out of chamber 2 (m³/s) and
    their partial derivatives: K_q = ∂Q/∂x_v, K_c1 = −∂Q1/∂P1, K_c2 = ∂Q2/∂P2."""
    rho, Pr, u0 = c["rho"], c["Pr"], c["u0"]
    os_, or_ = np.maximum(u0 + xv, 0.0), np.maximum(u0 - xv, 0.0)
    hs, hr = (u0 + xv > 0).astype(float), (u0 - xv > 0).astype(float)
    s1, d1 = _sq(Ps - P1, rho)
    r1, e1 = _sq(P1 - Pr, rho)
    s2, d2 = _sq(P2 - Pr, rho)
    r2, e2 = _sq(Ps - P2, rho)
    Q1 = Cdw * (os_ * s1 - or_ * r1)
    Q2 = Cdw * (os_ * s2 - or_ * r2)
    Kq1 = Cdw * (hs * s1 + hr * r1)
    Kc1 = Cdw * (os_ * d1 + or_ * e1)
    Kq2 = Cdw * (hs * s2 + hr * r2)
    Kc2 = Cdw * (os_ * d2 + or_ * e2)
    return Q1, Q2, Kq1, Kc1, Kq2, Kc2


def operating_point(F0=None, **params):
    """The steady state holding the contact force F0 (N; default ``CONSTANTS['F0']``):
    ``dict(xv, P1, P2, x, v, u)``. The valve sits where its flows balance the cross-port leakage
    and A1 P1 − A2 P2 = F0; found by Newton's method (vectorised over arrays of parameters)."""
    p = {**nominal_parameters(), **params}
    c = CONSTANTS
    F0 = c["F0"] if F0 is None else F0
    A1, A2 = c["A1"], c["A2"]
    Ps, Cdw, Cl = (np.asarray(p[k], dtype=float) for k in ("Ps", "Cdw", "Cl"))
    shape = np.broadcast(Ps, Cdw, Cl, np.asarray(F0, float)).shape
    xv = np.zeros(shape)
    P2 = np.broadcast_to((Ps * A1 - F0) / (A1 + A2), shape).copy()   # a first guess
    P1 = (F0 + A2 * P2) / A1
    for _ in range(60):
        Q1, Q2, Kq1, Kc1, Kq2, Kc2 = _flows(xv, P1, P2, Ps, Cdw)
        leak = Cl * (P1 - P2)
        # unknowns (xv, P2), with P1 = (F0 + A2 P2)/A1 on the force balance
        f1, f2 = Q1 - leak, Q2 - leak
        dP1 = A2 / A1
        J11, J12 = Kq1, -Kc1 * dP1 - Cl * (dP1 - 1)
        J21, J22 = Kq2, Kc2 - Cl * (dP1 - 1)
        det = J11 * J22 - J12 * J21
        dx = (f1 * J22 - f2 * J12) / det
        dp = (J11 * f2 - J21 * f1) / det
        xv, P2 = xv - dx, P2 - dp
        P1 = (F0 + A2 * P2) / A1
        if np.all(np.abs(dp) < 1e-6) and np.all(np.abs(dx) < 1e-15):
            break
    else:
        raise ValueError("no steady operating point found for these parameters (is F0 within A1·Ps?)")
    if np.any((P1 <= c["Pr"]) | (P1 >= Ps) | (P2 <= c["Pr"]) | (P2 >= Ps)):
        raise ValueError(f"F0 = {F0:g} N needs chamber pressures outside the return–supply range")
    ke = np.asarray(p["ke"], float)
    return dict(xv=xv, P1=P1, P2=P2, x=F0 / ke, v=np.zeros(shape), u=xv / c["Kv"])


def rhs(t, state, u, params, x0):
    """The non-linear model's state derivative at ``state`` = (x_v, P1, P2, x, v) for the valve
    command u (V); ``x0`` the operating position (m), where both chambers hold the volume V."""
    c = CONSTANTS
    xv, P1, P2, x, v = state
    p = params
    Q1, Q2, *_ = _flows(xv, P1, P2, p["Ps"], p["Cdw"])
    V1 = p["V"] + c["A1"] * (x - x0)
    V2 = p["V"] - c["A2"] * (x - x0)
    leak = p["Cl"] * (P1 - P2)
    force = p["ke"] * x + p["be"] * v if x > 0 else 0.0     # contact only while pushing
    return np.array([
        (-xv + c["Kv"] * u) / p["tau"],
        p["beta"] / V1 * (Q1 - c["A1"] * v - leak),
        p["beta"] / V2 * (-Q2 + c["A2"] * v + leak),
        v,
        (c["A1"] * P1 - c["A2"] * P2 - p["b"] * v - force) / p["m"],
    ])


def linear_model(F0=None, **params):
    """The linearisation at the operating point, derived: (A, B, C, D) of δẋ = A δx + B δu,
    δF = C δx, state (x_v, P1, P2, x, v), input u (V), output the contact force (N)."""
    p = {**nominal_parameters(), **params}
    c = CONSTANTS
    op = operating_point(F0, **p)
    _, _, Kq1, Kc1, Kq2, Kc2 = (float(np.asarray(a)) for a in _flows(op["xv"], op["P1"], op["P2"], p["Ps"], p["Cdw"]))
    A1, A2, V, beta, Cl = c["A1"], c["A2"], p["V"], p["beta"], p["Cl"]
    k = beta / V
    A = np.array([
        [-1 / p["tau"], 0, 0, 0, 0],
        [k * Kq1, -k * (Kc1 + Cl), k * Cl, 0, -k * A1],
        [-k * Kq2, k * Cl, -k * (Kc2 + Cl), 0, k * A2],
        [0, 0, 0, 0, 1],
        [0, A1 / p["m"], -A2 / p["m"], -p["ke"] / p["m"], -(p["b"] + p["be"]) / p["m"]],
    ])
    B = np.array([[c["Kv"] / p["tau"]], [0], [0], [0], [0]])
    C = np.array([[0, 0, 0, p["ke"], p["be"]]])
    return A, B, C, np.zeros((1, 1))


def jacobian(F0=None, h=None, **params):
    """Central finite-difference Jacobians (∂f/∂x, ∂f/∂u) of the non-linear model at the operating
    point (an independent check of :func:`linear_model`)."""
    p = {**nominal_parameters(), **params}
    op = operating_point(F0, **p)
    x0 = np.array([float(op[k]) for k in ("xv", "P1", "P2", "x", "v")])
    u0 = float(op["u"])
    scale = np.array([1e-7, 1e2, 1e2, 1e-7, 1e-5]) if h is None else np.asarray(h, float)
    f = lambda x, u: rhs(0.0, x, u, p, x0[3])
    J = np.zeros((5, 5))
    for i in range(5):
        d = np.zeros(5)
        d[i] = scale[i]
        J[:, i] = (f(x0 + d, u0) - f(x0 - d, u0)) / (2 * scale[i])
    Bu = (f(x0, u0 + 1e-4) - f(x0, u0 - 1e-4)) / 2e-4
    return J, Bu[:, None]


def force_tf(s, Ps, beta, Cdw, Cl, m, b, ke, be, V, tau):
    """The linearised force transfer function F/u (N/V) in closed form, for numpy arrays of s and
    parameters (broadcasting) or for s = control.tf('s'): the model of :data:`plant`."""
    c = CONSTANTS
    A1, A2 = c["A1"], c["A2"]
    op = operating_point(None, Ps=Ps, Cdw=Cdw, Cl=Cl, ke=ke)
    _, _, Kq1, Kc1, Kq2, Kc2 = _flows(op["xv"], op["P1"], op["P2"], Ps, Cdw)
    if isinstance(s, control.TransferFunction):
        Kq1, Kc1, Kq2, Kc2 = (float(np.asarray(v)) for v in (Kq1, Kc1, Kq2, Kc2))
    a1 = V * s / beta + Kc1 + Cl
    a2 = V * s / beta + Kc2 + Cl
    D = a1 * a2 - Cl ** 2
    Nq = A1 * Kq1 * a2 + A2 * Kq2 * a1 - Cl * (A1 * Kq2 + A2 * Kq1)
    Nh = A1 ** 2 * a2 + A2 ** 2 * a1 - 2 * A1 * A2 * Cl
    return c["Kv"] * (ke + be * s) * Nq / ((tau * s + 1) * ((m * s ** 2 + (b + be) * s + ke) * D + s * Nh))


#: The uncertain plant: the ten parameters over their ranges (nominal as in :data:`PARAMETERS`).
plant = UncertainPlant(force_tf, nominal=nominal_parameters(), **{k: v[1] for k, v in PARAMETERS.items()})


def simulate_nonlinear(u, t, F0=None, method: str = "LSODA", rtol: float = 1e-8, **params):
    """The non-linear model from its operating point (contact force F0) for the valve command
    ``u(t)`` (V; a callable, added to the operating command), at the times ``t`` (s).
    Returns ``(t, F, states)``: the contact force (N) and the states (5, len(t)). Stiff-aware:
    ``method`` is any implicit or switching scipy method (LSODA, BDF, Radau)."""
    p = {**nominal_parameters(), **params}
    op = operating_point(F0, **p)
    x0 = np.array([float(op[k]) for k in ("xv", "P1", "P2", "x", "v")])
    u_op = float(op["u"])
    t = np.asarray(t, dtype=float)
    sol = solve_ivp(lambda tt, x: rhs(tt, x, u_op + u(tt), p, x0[3]), (t[0], t[-1]), x0, t_eval=t,
                    method=method, rtol=rtol, atol=np.array([1e-12, 1e-1, 1e-1, 1e-12, 1e-9]),
                    max_step=(t[-1] - t[0]) / 200)
    if not sol.success:
        raise RuntimeError(f"the non-linear simulation failed: {sol.message}")
    xs = sol.y
    F = np.where(xs[3] > 0, p["ke"] * xs[3] + p["be"] * xs[4], 0.0)
    return sol.t, F, xs


def simulate_linear(u, t, F0=None, **params):
    """The linear model's force response (N, about the operating force) to the command ``u(t)``
    (V, about the operating command) at the times ``t``: for comparison with the non-linear one."""
    A, B, C, D = linear_model(F0, **params)
    t = np.asarray(t, dtype=float)
    resp = control.forced_response(control.ss(A, B, C, D), T=t, U=np.array([u(tt) for tt in t]))
    return resp.time, resp.outputs
