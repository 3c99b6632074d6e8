"""The prefilter F of the two-degree-of-freedom loop (thesis §4.7, §6.11).

With the controller K fixed, feedback has already squeezed the family's closed-loop gains
|T_p(jω)| = |L_p/(1+L_p)| into a range [T_min, T_max] (dB) at each frequency. The prefilter
multiplies every plant's response by the same |F|, so the tracking spec
20log|B_L| ≤ 20log|F·T_p| ≤ 20log|B_U| holds for the whole family exactly when

    20log|B_L(jω)| − T_min(ω)  ≤  20log|F(jω)|  ≤  20log|B_U(jω)| − T_max(ω).

That band is non-empty wherever the tracking bounds were met (T_max − T_min ≤ δ). A low-order F
is then fitted into it. Frequencies in rad/s, gains in dB.
"""
from __future__ import annotations

import control
import numpy as np
from scipy.optimize import least_squares

from .specs import weight_on
from .systems import as_siso, frequency_response
from .uncertainty import Template

__all__ = ["closed_loop_range_db", "allowed_band_db", "fit"]


def _loops(tpl: Template, K):
    K = as_siso(K, "K")
    L0 = frequency_response(K, tpl.w) * tpl.nominal_values
    return L0[:, None] * tpl.points / tpl.nominal_values[:, None]


def closed_loop_range_db(tpl: Template, K):
    """(T_min, T_max): the smallest and largest 20log|L/(1+L)| over the template's plants at each
    of its frequencies, for the controller ``K`` (a TransferFunction)."""
    if not isinstance(tpl, Template):
        raise TypeError(f"expected a qftedu.Template, got {type(tpl).__name__}")
    L = _loops(tpl, K)
    T = 20 * np.log10(np.abs(L / (1 + L)))
    return T.min(axis=1), T.max(axis=1)


def allowed_band_db(tpl: Template, K, upper, lower):
    """(F_lo, F_hi) in dB: the band in which 20log|F(jω)| must lie at each template frequency so that
    every plant's |F·T| stays between |B_L| (``lower``) and |B_U| (``upper``).

    Raises ``ValueError`` naming the frequency where the band is empty (the closed-loop spread with
    this K exceeds the allowed spread there: the controller, not the prefilter, must change)."""
    tmin, tmax = closed_loop_range_db(tpl, K)
    up = 20 * np.log10(weight_on(upper, tpl.w, "upper"))
    lo = 20 * np.log10(weight_on(lower, tpl.w, "lower"))
    f_lo, f_hi = lo - tmin, up - tmax
    bad = f_lo > f_hi + 1e-12
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"no prefilter can meet the tracking spec at ω = {tpl.w[i]:g} rad/s: the closed-loop spread "
            f"{tmax[i] - tmin[i]:.3g} dB exceeds the allowed {up[i] - lo[i]:.3g} dB; reshape K there")
    return f_lo, f_hi


def _second_order(wn, zeta):
    s = control.tf("s")
    return 1 / (s ** 2 / wn ** 2 + 2 * zeta * s / wn + 1)


def fit(w, band_db, order: int = 2):
    """A low-order prefilter with |F(0)| = 1 whose gain lies inside the band at every frequency.

    ``band_db`` = (F_lo, F_hi) from :func:`allowed_band_db` at frequencies ``w`` (rad/s).
    ``order`` 1 fits F = 1/(s/ω_f + 1), order 2 fits F = 1/(s²/ω_n² + 2ζs/ω_n + 1). The fit aims at
    the middle of the band in dB (scipy least squares from several starts), then is checked; raises ``ValueError``
    with the frequency if the band cannot be met by that order.
    """
    w = np.asarray(w, dtype=float)
    f_lo, f_hi = (np.asarray(b, dtype=float) for b in band_db)
    mid, half = 0.5 * (f_lo + f_hi), 0.5 * (f_hi - f_lo)
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order}")

    def model(x):
        if order == 1:
            return 1 / (1 + 1j * w / np.exp(x[0]))
        wn, zeta = np.exp(x[0]), np.exp(x[1])
        return 1 / (1 - (w / wn) ** 2 + 2j * zeta * w / wn)

    def resid(x):
        g = 20 * np.log10(np.abs(model(x)))
        return (g - mid) / np.maximum(half, 0.05)

    best = None
    for w0 in np.geomspace(w.min() / 10, w.max() * 10, 9):
        x0 = [np.log(w0)] if order == 1 else [np.log(w0), np.log(0.7)]
        r = least_squares(resid, x0)
        if best is None or r.cost < best.cost:
            best = r
    g = 20 * np.log10(np.abs(model(best.x)))
    miss = np.maximum(f_lo - g, g - f_hi)  # dB outside the band (positive) at each frequency
    if np.any(miss > 1e-9):
        i = int(np.argmax(miss))
        raise ValueError(f"an order-{order} prefilter cannot stay in the band: its best fit is {miss[i]:.4g} dB "
                         f"outside at ω = {w[i]:g} rad/s ({g[i]:.4f} dB, band {f_lo[i]:.4f} … {f_hi[i]:.4f} dB); "
                         f"try order={order + 1}")
    s = control.tf("s")
    if order == 1:
        return 1 / (s / np.exp(best.x[0]) + 1)
    return _second_order(np.exp(best.x[0]), np.exp(best.x[1]))
