"""Specifications: margins, tracking envelopes B_U/B_L from step requirements, disturbance weights.

Thesis §4.1 (design specifications) and §4.4–4.5 (disturbance rejection). A spec weight ``W`` is
accepted as a number (linear magnitude), an array over the design frequencies, or a
``control.TransferFunction`` (|W(jω)| is used); :func:`weight_on` turns any of them into an array.
"""
from __future__ import annotations

import control
import numpy as np
from scipy.optimize import brentq

from . import _checks
from .nichols import gain_margin_db, phase_margin_deg
from .systems import as_siso, frequency_response

__all__ = [
    "weight_on", "margin_from_gain_margin", "margin_from_phase_margin", "margin_for",
    "gain_margin_db", "phase_margin_deg", "tracking_models", "allowed_spread_db", "sensitivity_weight",
]


def weight_on(W, w, name: str = "W") -> np.ndarray:
    """|W(jω)| at frequencies ``w`` (rad/s; finite, non-negative, any shape) as a positive array:
    W a number, array or TransferFunction (which may be improper: a weight is only evaluated on
    the frequency axis, and a disturbance spec such as the toolbox's 0.02(s³ + …)/(s² + …) grows
    without limit). Raises ``ValueError`` naming ``name`` and the frequency where |W| is not
    positive and finite."""
    w = _checks.frequencies(w, "w", positive=False, ndim=None, min_size=0)
    if isinstance(W, control.TransferFunction):
        vals = np.abs(frequency_response(as_siso(W, name, allow_improper=True), w))
    else:
        if isinstance(W, (str, bytes)) or np.iscomplexobj(W):
            raise TypeError(f"{name} must be a real linear magnitude, an array of them or a TransferFunction, got {W!r}")
        try:
            vals = np.asarray(W, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be a number, an array over the frequencies or a TransferFunction, "
                            f"got {type(W).__name__}") from None
        if vals.ndim == 0:
            vals = np.full(w.shape, float(vals))
        elif vals.shape != w.shape:
            raise ValueError(f"{name} has {vals.size} values but there are {w.size} design frequencies")
    bad = ~np.isfinite(vals) | (vals <= 0)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name} must be a positive linear magnitude; it is {vals.ravel()[i]} at "
                         f"ω = {np.ravel(w)[i]:g} rad/s")
    return vals


def margin_from_gain_margin(gm_db: float) -> float:
    """The M whose contour guarantees a gain margin of ``gm_db`` dB: 1/(10^(GM/20) − 1).
    ``gm_db`` must be positive and finite (an infinite margin has no M > 0)."""
    gm_db = _checks.real(gm_db, "gain margin gm_db (dB)", positive=True)
    return float(1.0 / (10 ** (gm_db / 20.0) - 1.0))


def margin_from_phase_margin(pm_deg: float) -> float:
    """The M whose contour guarantees a phase margin of ``pm_deg`` degrees: 1/(2 sin(PM/2)),
    0° < PM < 180°."""
    pm_deg = _checks.real(pm_deg, "phase margin pm_deg (degrees)")
    if not 0 < pm_deg < 180:
        raise ValueError(f"phase margin must be in (0°, 180°), got {pm_deg}")
    return float(1.0 / (2.0 * np.sin(np.radians(pm_deg) / 2.0)))


def margin_for(gm_db: float | None = None, pm_deg: float | None = None) -> float:
    """The largest M whose contour guarantees both margins (either may be omitted)."""
    Ms = []
    if gm_db is not None:
        Ms.append(margin_from_gain_margin(gm_db))
    if pm_deg is not None:
        Ms.append(margin_from_phase_margin(pm_deg))
    if not Ms:
        raise ValueError("give a gain margin (dB), a phase margin (degrees) or both")
    return min(Ms)


def _step_metrics(G, t):
    info = control.step_info(G, T=t)
    return info["Overshoot"], info["RiseTime"], info["SettlingTime"]


def tracking_models(overshoot_pct: float, rise_time: float, settling_time: float,
                    zero_factor: float = 4.0, pole_factor: float = 5.0):
    """Tracking envelopes (B_U, B_L) from step-response requirements (thesis §4.1, Figs 4.1–4.4).

    Parameters
    ----------
    overshoot_pct : float
        Largest allowed overshoot of the step response, percent (> 0).
    rise_time : float
        Shortest allowed 10–90 % rise time, s: the upper model is the fastest response allowed.
    settling_time : float
        Longest allowed 2 % settling time, s: the lower model is the slowest response allowed.
    zero_factor, pole_factor : float
        The high-frequency widening: B_U gets a zero at ``zero_factor``·ζω_n and B_L an extra pole
        at ``pole_factor``·ω_l, so the allowed spread |B_U|/|B_L| keeps growing with frequency.

    Returns
    -------
    B_U, B_L : control.TransferFunction
        B_U(s) = (ω_n²/z)(s + z)/(s² + 2ζω_n s + ω_n²) with overshoot and rise time as asked;
        B_L(s) = ω_l² p/((s + ω_l)²(s + p)), critically damped, settling in ``settling_time``.
        Both have DC gain 1. B_U is fitted to the overshoot and the rise time only: its own
        settling time follows from them (check it with ``control.step_info``), so ask for a rise
        time short enough that the fastest allowed response also settles in time.
    """
    overshoot_pct = _checks.real(overshoot_pct, "overshoot_pct (percent)", positive=True)
    rise_time = _checks.real(rise_time, "rise_time (s)", positive=True)
    settling_time = _checks.real(settling_time, "settling_time (s)", positive=True)
    zero_factor = _checks.real(zero_factor, "zero_factor", positive=True)
    pole_factor = _checks.real(pole_factor, "pole_factor", positive=True)
    if not 0 < rise_time < settling_time:
        raise ValueError(f"need 0 < rise_time < settling_time (s), got {rise_time} and {settling_time}")
    s = control.tf("s")
    t = np.linspace(0, 60, 6001)

    def upper(zeta, wn=1.0):
        z = zero_factor * zeta * wn
        return (wn ** 2 / z) * (s + z) / (s ** 2 + 2 * zeta * wn * s + wn ** 2)

    lo_os = _step_metrics(upper(0.999), t)[0]
    if overshoot_pct <= lo_os:
        raise ValueError(f"overshoot {overshoot_pct}% is below the {lo_os:.2f}% that the upper model's zero "
                         "alone gives; lower zero_factor's effect by raising it")
    zeta = brentq(lambda z: _step_metrics(upper(z), t)[0] - overshoot_pct, 0.05, 0.999, xtol=1e-6)
    wn = _step_metrics(upper(zeta), t)[1] / rise_time  # rise time scales as 1/ω_n
    B_U = upper(zeta, wn)

    def lower(wl=1.0):
        p = pole_factor * wl
        return wl ** 2 * p / ((s + wl) ** 2 * (s + p))

    wl = _step_metrics(lower(), t)[2] / settling_time
    B_L = lower(wl)
    return B_U, B_L


def allowed_spread_db(upper, lower, w) -> np.ndarray:
    """δ(ω) = 20·log10|B_U(jω)| − 20·log10|B_L(jω)| in dB at frequencies ``w`` (rad/s; finite,
    non-negative); raises if B_U lies below B_L anywhere."""
    w = _checks.frequencies(w, "w", positive=False, ndim=None, min_size=0)
    d = 20 * np.log10(weight_on(upper, w, "upper") / weight_on(lower, w, "lower"))
    if np.any(d < 0):
        i = int(np.argmax(d < 0))
        raise ValueError(f"the tracking upper bound lies below the lower bound at ω = {w[i]:g} rad/s "
                         f"(by {-d[i]:.3g} dB)")
    return d


def sensitivity_weight(low_db: float, high_db: float, corner: float) -> control.TransferFunction:
    """A first-order disturbance-rejection weight: |W| = low_db dB at low frequency rising to
    high_db dB above ``corner`` rad/s (W(s) = h (s + ω_c l/h)/(s + ω_c), l and h linear).
    ``low_db`` and ``high_db`` finite (dB); ``corner`` positive and finite (rad/s)."""
    low_db = _checks.real(low_db, "low_db (dB)")
    high_db = _checks.real(high_db, "high_db (dB)")
    corner = _checks.real(corner, "corner (rad/s)", positive=True)
    lo, hi = 10 ** (low_db / 20), 10 ** (high_db / 20)
    s = control.tf("s")
    return hi * (s + corner * lo / hi) / (s + corner)
