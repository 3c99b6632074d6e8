"""H∞ loop shaping (McFarlane and Glover), for comparing a QFT design with the H∞ method on one example.

The designer shapes the nominal plant with a weight, G_s = W·G (W a pre-compensator: integral action, the
crossover), and H∞ synthesis then makes the shaped loop robust to perturbations of G_s's normalised coprime
factors, G_s = M⁻¹N, perturbed to (M + Δ_M)⁻¹(N + Δ_N) with ‖[Δ_N Δ_M]‖∞ < ε. The largest ε any controller
achieves, ε_max = 1/γ_min, has a closed form from two Riccati equations (no γ-iteration):

    A'X + XA − XBB'X + C'C = 0,    AZ + ZA' − ZC'CZ + BB' = 0,    γ_min = √(1 + ρ(XZ)),

and so has a controller achieving any γ > γ_min (Glover and McFarlane 1989; Skogestad and Postlethwaite 2005,
§9.4). The loop is then stable for every plant within a ν-gap ε = 1/γ of the nominal (Vinnicombe 1993): a
**ball of unstructured uncertainty** around one plant, where QFT works on the family itself.

Everything here is SISO, continuous-time, with python-control TransferFunctions; the Riccati equations are
solved by scipy (no slycot).
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from scipy import linalg
from scipy.optimize import minimize_scalar

from . import _checks, stability
from .systems import as_siso, default_frequencies

__all__ = ["LoopShapingDesign", "loop_shaping", "stability_margin", "chordal_distance"]


@dataclass(frozen=True)
class LoopShapingDesign:
    """The result of :func:`loop_shaping`.

    ``K``: the controller for the negative-feedback loop L = K·G (TransferFunction), K = W·K∞;
    ``gamma_min``: the least achievable γ (ε_max = 1/γ_min); ``gamma``: the γ achieved by ``K``;
    ``shaped``: the shaped plant G_s = W·G.
    """

    K: control.TransferFunction
    gamma_min: float
    gamma: float
    shaped: control.TransferFunction

    @property
    def epsilon(self) -> float:
        """The robust stability margin 1/γ of the design (a ν-gap radius, between 0 and 1)."""
        return 1.0 / self.gamma


def _realisation(G, name):
    r = as_siso(G, name)
    if r.is_zero:
        raise ValueError(f"{name} is identically zero")
    if len(r.num) >= len(r.den):
        raise ValueError(f"{name} must be strictly proper (more poles than zeros): the formulas here take D = 0")
    ss = control.ss(control.tf(r.num, r.den))
    return (np.asarray(ss.A, float), np.asarray(ss.B, float), np.asarray(ss.C, float))


def _riccati(A, B, C, name):
    try:
        X = linalg.solve_continuous_are(A, B, C.T @ C, np.eye(1))
        Z = linalg.solve_continuous_are(A.T, C.T, B @ B.T, np.eye(1))
    except (linalg.LinAlgError, ValueError) as err:
        raise ValueError(f"the Riccati equations of {name} have no stabilising solution (a hidden mode on the "
                         f"imaginary axis? cancel it first): {err}") from None
    return X, Z


def loop_shaping(G, W=1.0, factor: float = 1.1) -> LoopShapingDesign:
    """McFarlane–Glover H∞ loop shaping of the plant ``G`` with the pre-compensator ``W``.

    G, W: SISO TransferFunctions (W may be a number), their product G_s = W·G strictly proper; ``factor``:
    γ = factor·γ_min (> 1; 1.1 is the usual choice: within 10 % of the optimum, and a better-conditioned
    controller than at the optimum). Returns a :class:`LoopShapingDesign` whose ``K`` = W·K∞ is for the
    negative-feedback loop K·G (order: W's plus G_s's).
    """
    factor = _checks.real(factor, "factor", lo=1.0)
    Wt = W if isinstance(W, control.TransferFunction) else control.tf([_checks.real(W, "W")], [1.0])
    if not np.all(np.isfinite(np.concatenate([np.ravel(Wt.num[0][0]), np.ravel(Wt.den[0][0])]))):
        raise ValueError("W has non-finite coefficients")
    as_siso(G, "G")
    Gs = Wt * G
    A, B, C = _realisation(Gs, "the shaped plant W·G")
    X, Z = _riccati(A, B, C, "the shaped plant W·G")
    rho = float(np.max(np.linalg.eigvals(X @ Z).real))
    gamma_min = float(np.sqrt(1.0 + rho))
    gamma = factor * gamma_min
    n = A.shape[0]
    Lt = ((1.0 - gamma ** 2) * np.eye(n) + X @ Z).T
    Ak = A - B @ B.T @ X + gamma ** 2 * np.linalg.solve(Lt, Z @ C.T @ C)
    Bk = gamma ** 2 * np.linalg.solve(Lt, Z @ C.T)
    Ck = B.T @ X
    K_inf = control.ss2tf(control.ss(Ak, Bk, Ck, np.zeros((1, 1))))    # positive feedback: u = K∞·y
    K = control.tf(-Wt * K_inf)
    return LoopShapingDesign(K, gamma_min, gamma, Gs)


def stability_margin(G, K, w=None) -> float:
    """b(G, K) = 1/‖[I; K](I + GK)⁻¹[I, G]‖∞ for the negative-feedback loop K·G (0 if it is unstable): the
    largest ν-gap (coprime-factor) perturbation of G that the loop tolerates. The norm is the peak, over
    the frequencies ``w`` (rad/s), of the largest singular value, ((1 + |G|²)(1 + |K|²))^½ / |1 + GK| for
    SISO, refined between the grid points either side of the largest (a bounded search in log ω). The
    default ``w``: 4000 points over the loop's own frequency range, six decades either side of its poles
    and zeros, and the points :func:`~qftedu.systems.default_frequencies` puts at each closed-loop pole's
    modulus, where a lightly damped closed loop peaks (in a band about 2ζ wide, which the coarse grid
    alone would miss)."""
    as_siso(K, "K")
    as_siso(G, "G")
    L = K * G
    if not stability.is_stable(L):
        return 0.0
    if w is None:
        poles = np.abs(np.concatenate([np.atleast_1d(control.tf(L).poles()), np.atleast_1d(control.tf(L).zeros())]))
        poles = poles[poles > 0]
        lo, hi = (poles.min(), poles.max()) if poles.size else (1.0, 1.0)
        w = np.union1d(np.geomspace(lo * 1e-6, hi * 1e6, 4000), default_frequencies(control.feedback(L, 1), 200))
    else:
        w = _checks.frequencies(w, "w", increasing="sort")

    def sigma(x):
        g, k = G(1j * x), K(1j * x)
        return np.sqrt((1 + np.abs(g) ** 2) * (1 + np.abs(k) ** 2)) / np.abs(1 + g * k)

    values = sigma(w)
    i = int(np.argmax(values))
    peak = values[i]
    lo, hi = np.log(w[max(i - 1, 0)]), np.log(w[min(i + 1, w.size - 1)])
    if hi > lo:
        res = minimize_scalar(lambda u: -sigma(np.exp(u)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
        peak = max(peak, -res.fun)
    return float(1.0 / peak)


def chordal_distance(P1, P2, w) -> float:
    """max over the frequencies ``w`` (rad/s) of |P1 − P2| / (√(1 + |P1|²)·√(1 + |P2|²)): the chordal
    distance of the two frequency responses on the Riemann sphere (between 0 and 1). It is a lower bound of
    their ν-gap (equal to it when Vinnicombe's winding-number condition holds), so a plant at a chordal
    distance above b(G, K) from the nominal is outside the ball that H∞ loop shaping guarantees.
    ``P1``, ``P2``: TransferFunctions or arrays of values at ``w``."""
    w = _checks.frequencies(w, "w")
    a = P1(1j * w) if isinstance(P1, control.TransferFunction) else np.asarray(P1, dtype=complex)
    b = P2(1j * w) if isinstance(P2, control.TransferFunction) else np.asarray(P2, dtype=complex)
    if a.shape != w.shape or b.shape != w.shape:
        raise ValueError(f"P1 and P2 must be TransferFunctions or arrays of {w.size} values, one per frequency")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("P1 or P2 is infinite or NaN at some frequency (a pole on the imaginary axis there?)")
    return float(np.max(np.abs(a - b) / np.sqrt((1 + np.abs(a) ** 2) * (1 + np.abs(b) ** 2))))
