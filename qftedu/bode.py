"""Bode's gain–phase relation, discretised exactly for a piecewise-linear log-gain (thesis §5.2).

For a stable, minimum-phase G with A(u) = ln|G(jω)| and u = ln ω,

    arg G(jω0) = (1/π) ∫ (dA/du) · ln coth(|u − u0|/2) du.

If A is piecewise linear between grid points u_0 < … < u_N, with slopes k_j on each segment and
asymptotic slopes k_lo below u_0 and k_hi above u_N, the integral is exact:

    arg G(jω0) = (1/π)[k_lo(Φ(u_0 − u0) + π²/4) + Σ_j k_j(Φ(u_{j+1} − u0) − Φ(u_j − u0))
                       + k_hi(π²/4 − Φ(u_N − u0))],

    Φ(v) = ∫_0^v ln coth(|t|/2) dt = sign(v)·[π²/4 − (Li₂(e^{−|v|}) − Li₂(−e^{−|v|}))].

The phase is therefore a linear map of the grid's log-gains (:func:`phase_matrix`): that is what makes
loop shaping a linear program (chapter 7). Slopes are in dB/decade in the public functions (a pole
is −20 dB/decade); frequencies in rad/s; phases in degrees.
"""
from __future__ import annotations

import numpy as np
from scipy.special import spence

__all__ = ["phi", "phase_matrix", "phase_from_gain"]

_DB_TO_LN = np.log(10.0) / 20.0   # ln|G| per dB
_SLOPE = 20.0                     # dB/decade per unit of d ln|G| / d ln ω


def _li2(x):
    """The dilogarithm Li₂(x) for real x ≤ 1 (scipy's spence(z) is Li₂(1 − z))."""
    return spence(1.0 - np.asarray(x, dtype=float))


def phi(v):
    """Φ(v) = ∫_0^v ln coth(|t|/2) dt, exact (Φ(±∞) = ±π²/4)."""
    v = np.asarray(v, dtype=float)
    e = np.exp(-np.abs(v))
    return np.sign(v) * (np.pi ** 2 / 4 - (_li2(e) - _li2(-e)))


def _check_grid(w):
    w = np.asarray(w, dtype=float)
    if w.ndim != 1 or w.size < 2:
        raise ValueError("the gain grid needs at least two frequencies (rad/s)")
    if np.any(~np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("grid frequencies must be positive and finite (rad/s)")
    if np.any(np.diff(w) <= 0):
        i = int(np.argmax(np.diff(w) <= 0))
        raise ValueError(f"grid frequencies must increase strictly: ω[{i}] = {w[i]:g}, ω[{i + 1}] = {w[i + 1]:g}")
    return w


def phase_matrix(w, w_eval=None):
    """The linear map from log-gains to phases: ``(C, c_lo, c_hi)`` with

        phase_rad(w_eval) = C @ ln|G(jw)| + c_lo·k_lo + c_hi·k_hi,

    where k_lo and k_hi are the asymptotic slopes (in d ln|G| / d ln ω, i.e. dB/decade ÷ 20) below
    the first and above the last grid frequency. ``w``: the gain grid (rad/s, increasing);
    ``w_eval``: where the phase is wanted (default the grid itself). C has shape (len(w_eval), len(w)).
    """
    w = _check_grid(w)
    w_eval = w if w_eval is None else np.asarray(w_eval, dtype=float)
    u = np.log(w)
    u0 = np.log(w_eval)[:, None]
    P = phi(u[None, :] - u0)                       # Φ(u_j − u0), shape (m, N+1)
    du = np.diff(u)
    # Σ_j k_j (P_{j+1} − P_j) with k_j = (A_{j+1} − A_j)/du_j  →  coefficients of each A_i
    D = (P[:, 1:] - P[:, :-1]) / du[None, :]       # (m, N)
    C = np.zeros((w_eval.size, w.size))
    C[:, 1:] += D
    C[:, :-1] -= D
    c_lo = P[:, 0] + np.pi ** 2 / 4
    c_hi = np.pi ** 2 / 4 - P[:, -1]
    return C / np.pi, c_lo / np.pi, c_hi / np.pi


def phase_from_gain(w, gain_db, slope_lo_db=0.0, slope_hi_db=None, w_eval=None):
    """Phase (degrees) of the minimum-phase system whose gain is ``gain_db`` (dB) on the grid ``w``
    (rad/s), taken as piecewise linear in log-frequency between the grid points.

    ``slope_lo_db`` and ``slope_hi_db`` are the asymptotic slopes (dB/decade) below and above the
    grid (e.g. −20·type and −20·relative degree); ``None`` continues the first or last segment.
    ``w_eval``: where the phase is wanted (default the grid).
    """
    w = _check_grid(w)
    g = np.asarray(gain_db, dtype=float)
    if g.shape != w.shape:
        raise ValueError(f"gain_db must have one value per grid frequency ({w.size}), got shape {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ValueError("gain_db must be finite")
    A = g * _DB_TO_LN
    u = np.log(w)
    k_lo = (A[1] - A[0]) / (u[1] - u[0]) if slope_lo_db is None else slope_lo_db / _SLOPE
    k_hi = (A[-1] - A[-2]) / (u[-1] - u[-2]) if slope_hi_db is None else slope_hi_db / _SLOPE
    C, c_lo, c_hi = phase_matrix(w, w_eval)
    return np.degrees(C @ A + c_lo * k_lo + c_hi * k_hi)
