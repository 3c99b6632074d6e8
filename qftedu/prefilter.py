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

from . import _checks
from .specs import weight_on
from .systems import as_siso, frequency_response
from .uncertainty import Template

__all__ = ["closed_loop_range_db", "allowed_band_db", "fit"]


def _loops(tpl: Template, K):
    K = as_siso(K, "K", allow_improper=True)   # an ideal PID: its loops K·P are proper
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


def allowed_band_db(tpl: Template, K, upper, lower, slack_db: float = 0.0):
    """(F_lo, F_hi) in dB: the band in which 20log|F(jω)| must lie at each template frequency so that
    every plant's |F·T| stays between |B_L| (``lower``) and |B_U| (``upper``), widened by
    ``slack_db`` ≥ 0 on each side (a tolerance, e.g. that of :class:`~qftedu.analysis.Report`).

    Raises ``ValueError`` naming the frequency where the band is empty (the closed-loop spread with
    this K exceeds the allowed spread there: the controller, not the prefilter, must change)."""
    tmin, tmax = closed_loop_range_db(tpl, K)
    up = 20 * np.log10(weight_on(upper, tpl.w, "upper"))
    lo = 20 * np.log10(weight_on(lower, tpl.w, "lower"))
    slack_db = _checks.real(slack_db, "slack_db (dB)", nonnegative=True)
    f_lo, f_hi = lo - tmin - slack_db, up - tmax + slack_db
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


def _band(w, band_db):
    """Design frequencies (1-D, non-empty, positive, finite, rad/s) and a finite band (F_lo, F_hi)
    in dB with one value of each per frequency and F_lo ≤ F_hi, or a clear error."""
    w = _checks.frequencies(np.ravel(w) if np.ndim(w) > 1 else w, "w")
    try:
        f_lo, f_hi = band_db
    except (TypeError, ValueError):
        raise ValueError("band_db must be a pair (F_lo, F_hi) of arrays in dB") from None
    f_lo = _checks._as_float_array(f_lo, "F_lo").ravel()
    f_hi = _checks._as_float_array(f_hi, "F_hi").ravel()
    if not (w.shape == f_lo.shape == f_hi.shape):
        raise ValueError(f"w, F_lo and F_hi must have one value per design frequency: {w.size} frequencies, "
                         f"{f_lo.size} and {f_hi.size} band values")
    f_lo = _checks.finite_array(f_lo, "F_lo (dB)", where=w)
    f_hi = _checks.finite_array(f_hi, "F_hi (dB)", where=w)
    return w, f_lo, f_hi


def fit(w, band_db, order: int = 2):
    """A low-order prefilter with |F(0)| = 1 whose gain lies inside the band at every frequency.

    ``band_db`` = (F_lo, F_hi) from :func:`allowed_band_db` at frequencies ``w`` (rad/s).
    ``order`` 1 fits F = 1/(s/ω_f + 1), order 2 fits F = 1/(s²/ω_n² + 2ζs/ω_n + 1). The fit aims at
    the middle of the band in dB (scipy least squares from several starts), then is checked; raises ``ValueError``
    with the frequency if the band cannot be met by that order, is empty (F_lo > F_hi) somewhere,
    or holds NaN or infinite values; the frequencies must be positive and finite, one per band value.
    """
    w, f_lo, f_hi = _band(w, band_db)
    empty = f_lo > f_hi + 1e-12
    if empty.any():
        i = int(np.argmax(empty))
        raise ValueError(f"the band is empty at ω = {w[i]:g} rad/s (F_lo = {f_lo[i]:.4g} dB > F_hi = {f_hi[i]:.4g} dB): "
                         "the controller, not the prefilter, must change there")
    mid, half = 0.5 * (f_lo + f_hi), 0.5 * (f_hi - f_lo)
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order}")

    def model(x):
        if order == 1:
            return 1 / (1 + 1j * w / np.exp(x[0]))
        wn, zeta = np.exp(x[0]), np.exp(x[1])
        return 1 / (1 - (w / wn) ** 2 + 2j * zeta * w / wn)

    def resid(x):
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # a trial far off: inf, the fit backs off
            g = 20 * np.log10(np.abs(model(x)))
        return (g - mid) / np.maximum(half, 0.05)

    best = None
    for w0 in np.geomspace(w.min() / 10, w.max() * 10, 9):
        x0 = [np.log(w0)] if order == 1 else [np.log(w0), np.log(0.7)]
        r = least_squares(resid, x0)
        if best is None or r.cost < best.cost:
            best = r
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        g = 20 * np.log10(np.abs(model(best.x)))
    miss = np.maximum(f_lo - g, g - f_hi)  # dB outside the band (positive) at each frequency
    miss = np.where(np.isfinite(g), miss, np.inf)   # a fit run off to ω_n → 0 or ∞ meets nothing
    if np.any(np.abs(best.x) > 300):                 # (or has coefficients e^{±2x} beyond floating point)
        miss = np.full_like(miss, np.inf)
    if np.any(miss > 1e-9):
        i = int(np.argmax(miss))
        raise ValueError(f"an order-{order} prefilter cannot stay in the band: its best fit is {miss[i]:.4g} dB "
                         f"outside at ω = {w[i]:g} rad/s ({g[i]:.4f} dB, band {f_lo[i]:.4f} … {f_hi[i]:.4f} dB); "
                         f"try order={order + 1}")
    s = control.tf("s")
    if order == 1:
        return 1 / (s / np.exp(best.x[0]) + 1)
    return _second_order(np.exp(best.x[0]), np.exp(best.x[1]))


def linear_program(w, band_db, grid=None, points_per_decade: int = 20, slope_db=(-40.0, 20.0),
                   tail_slope_db: float = -20.0, tail_from=None, relative_degree: int = 1,
                   max_order: int = 8, tol_db: float = 0.002, smoothing: float = 0.01):
    """The prefilter by linear programming (thesis §4.7, §7.5): its log-gain on a log-frequency grid.

    ``w`` (rad/s) and ``band_db`` = (F_lo, F_hi) (dB, from :func:`allowed_band_db`) give the band at the
    design frequencies. The variables are g_k = 20log|F(jω_k)| (dB) on ``grid`` (default
    ``points_per_decade`` points a decade from a decade below min(w) to two decades above max(w)).
    Constraints, all linear in g:

    * g(0) = 0 dB at the bottom of the grid (|F(0)| = 1: no steady-state error), taken to lie far
      below the band's roll-off;
    * F_lo(ω_i) + c·h_i ≤ g(ω_i) ≤ F_hi(ω_i) − c·h_i at every design frequency (g interpolated
      linearly in log ω; h_i the band's half-width, c ≥ 0 the common relative clearance);
    * slopes between grid points within ``slope_db`` = (steepest fall, steepest rise) dB/decade,
      so the gain curve is realisable by a low-order F;
    * above ``tail_from`` (default max(w)) a slope of at most ``tail_slope_db`` (−20·relative degree),
      so the realisation is proper and does not pass high-frequency noise.

    Objective: maximise c, the clearance to the band's edges as a fraction of each half-width (the
    curve keeps to the middle of the band, where it leaves the most room for the realisation error
    of the rational fit, and narrow bands are not sacrificed to wide ones); ties are broken towards
    the least high-frequency gain (a small weight on the sum of the tail's g) and a smooth curve
    (``smoothing`` times the summed absolute second differences, in dB: a smooth curve is realised
    accurately by a low order). Solved by
    ``scipy.optimize.linprog(method="highs")``. The curve is then realised by
    :func:`qftedu.shaping.realise.fit_minimum_phase` (the phase by Bode's gain–phase relation),
    normalised to |F(0)| = 1, its coefficients polished by least squares towards the LP's targets
    (the band may be a thousandth of a dB wide at low frequency), and checked against the band at
    the design frequencies.

    Returns ``(F, result)``: the TransferFunction and a dict with the grid, the LP gains ``g_db``,
    the clearance ``c``, the realised gains at ``w`` (``achieved_db``) and the LP's target gains there
    (``target_db``). Raises ``ValueError`` naming the frequencies where the band is empty, where the
    LP finds no curve, or where the realised F leaves the band.
    """
    from scipy.optimize import linprog

    from .bode import phase_from_gain
    from .shaping.realise import fit_minimum_phase

    w, f_lo, f_hi = _band(w, band_db)
    points_per_decade = _checks.integer(points_per_decade, "points_per_decade", minimum=2)
    relative_degree = _checks.integer(relative_degree, "relative_degree", minimum=0)
    empty = f_lo > f_hi + 1e-12
    if empty.any():
        raise ValueError(f"the band is empty at ω = {', '.join(f'{x:g}' for x in w[empty])} rad/s "
                         "(F_lo > F_hi): the controller, not the prefilter, must change there")
    if grid is None:
        lo_dec, hi_dec = np.log10(w.min()) - 1, np.log10(w.max()) + 2
        grid = np.logspace(lo_dec, hi_dec, int(round((hi_dec - lo_dec) * points_per_decade)) + 1)
    grid = _checks.frequencies(grid, "grid", min_size=3, increasing="strict")
    if grid.min() >= w.min() or grid.max() <= w.max():
        raise ValueError("the grid must extend below and above the design frequencies")
    n = grid.size
    lg = np.log10(grid)
    # interpolation rows: g(ω_i) = (1 − a) g_k + a g_{k+1}
    k = np.clip(np.searchsorted(lg, np.log10(w)) - 1, 0, n - 2)
    a = (np.log10(w) - lg[k]) / (lg[k + 1] - lg[k])
    Interp = np.zeros((w.size, n))
    Interp[np.arange(w.size), k] = 1 - a
    Interp[np.arange(w.size), k + 1] = a
    half = 0.5 * (f_hi - f_lo)
    # variables x = (g_0 … g_{n−1}, c); A_ub x ≤ b_ub
    rows, rhs = [], []
    rows.append(np.hstack([-Interp, half[:, None]]))            # −g(ω_i) + c h_i ≤ −F_lo
    rhs.append(-f_lo)
    rows.append(np.hstack([Interp, half[:, None]]))             # g(ω_i) + c h_i ≤ F_hi
    rhs.append(f_hi)
    D = (np.eye(n, k=1) - np.eye(n))[:-1] / np.diff(lg)[:, None]   # slope of each segment, dB/decade
    tail_from = w.max() if tail_from is None else float(tail_from)
    fall, rise = slope_db
    upper_slope = np.where(grid[:-1] >= tail_from, min(rise, tail_slope_db), rise)
    rows.append(np.hstack([D, np.zeros((n - 1, 1))]))           # slope ≤ rise (or the tail slope)
    rhs.append(upper_slope)
    rows.append(np.hstack([-D, np.zeros((n - 1, 1))]))          # slope ≥ fall
    rhs.append(-np.full(n - 1, fall))
    # curvature variables u_k ≥ |g_{k+1} − 2 g_k + g_{k−1}| (a smooth curve is realised by a low order)
    m2 = n - 2
    D2 = (np.eye(n, k=2) - 2 * np.eye(n, k=1) + np.eye(n))[:m2]
    A_ub = np.vstack([np.hstack([r, np.zeros((r.shape[0], m2))]) for r in rows]
                     + [np.hstack([D2, np.zeros((m2, 1)), -np.eye(m2)]), np.hstack([-D2, np.zeros((m2, 1)), -np.eye(m2)])])
    b_ub = np.concatenate(rhs + [np.zeros(2 * m2)])
    A_eq = np.zeros((1, n + 1 + m2))
    A_eq[0, 0] = 1.0                                            # g at the bottom of the grid = 0 dB
    tail = grid > tail_from
    cost = np.zeros(n + 1 + m2)
    cost[n] = -1.0
    cost[:n][tail] = 1e-4 / max(tail.sum(), 1)
    cost[n + 1:] = smoothing
    res = linprog(cost, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=[0.0],
                  bounds=[(None, None)] * n + [(None, 1.0)] + [(0, None)] * m2, method="highs")
    if res.status == 2:
        raise ValueError(f"no gain curve with slopes within {slope_db} dB/decade and a tail of at most "
                         f"{tail_slope_db} dB/decade above {tail_from:g} rad/s exists: relax the slope limits")
    if res.status != 0:
        raise ValueError(f"the prefilter LP failed: {res.message}")
    g, c = res.x[:n], float(res.x[n])
    target = Interp @ g
    if c < -1e-9:
        miss = np.maximum(f_lo - target, target - f_hi)
        bad = w[miss > 1e-9]
        raise ValueError(f"no gain curve within the slope limits {slope_db} dB/decade stays in the band: it "
                         f"is missed at ω = {', '.join(f'{x:g}' for x in bad)} rad/s; relax the slope limits")
    phase = phase_from_gain(grid, g, slope_lo_db=0.0, slope_hi_db=tail_slope_db)
    near = np.min(np.abs(np.log10(grid)[:, None] - np.log10(w)[None, :]), axis=1) < 0.6 / points_per_decade
    fitted = fit_minimum_phase(grid, g, phase, relative_degree=relative_degree, max_order=max_order, tol_db=tol_db,
                               weights=np.where(near, 30.0, 1.0))
    F = _polish(fitted.K / abs(control.dcgain(fitted.K)), grid, g, w, target, half)
    achieved = 20 * np.log10(np.abs(frequency_response(F, w)))
    miss = np.maximum(f_lo - achieved, achieved - f_hi)
    if np.any(miss > 1e-9):
        bad = w[miss > 1e-9]
        raise ValueError(f"the realised prefilter leaves the band at ω = {', '.join(f'{x:g}' for x in bad)} rad/s "
                         f"(by up to {miss.max():.3g} dB): lower tol_db or raise max_order")
    return F, dict(grid=grid, g_db=g, c=c, target_db=target, achieved_db=achieved, fit=fitted)


def _polish(F, grid, g, w, target, half):
    """Refine the realisation's coefficients by least squares (|F(0)| = 1 kept exactly): its gain at the
    design frequencies towards the LP's targets, in units of the band's half-width (the bands at low
    frequency may be a thousandth of a dB wide, finer than a vector fit's accuracy), and on the grid
    towards the LP curve (weight 1/dB). Keeps the fit unless the refinement stays stable and is better."""
    num = np.trim_zeros(np.ravel(np.asarray(F.num[0][0], float)), "f")
    den = np.trim_zeros(np.ravel(np.asarray(F.den[0][0], float)), "f")
    num, den = num / den[-1], den / den[-1]
    nn = num.size

    def build(x):
        b = np.concatenate([x[:nn - 1], [1.0]])          # N(0) = D(0) = 1
        a = np.concatenate([x[nn - 1:], [1.0]])
        return b, a

    def resid(x):
        b, a = build(x)
        gw = 20 * np.log10(np.abs(np.polyval(b, 1j * w) / np.polyval(a, 1j * w)))
        gg = 20 * np.log10(np.abs(np.polyval(b, 1j * grid) / np.polyval(a, 1j * grid)))
        return np.concatenate([(gw - target) / np.maximum(half, 1e-5), 0.3 * (gg - g)])

    x0 = np.concatenate([num[:-1] / num[-1], den[:-1]])
    r = least_squares(resid, x0, x_scale="jac", max_nfev=2000)
    b, a = build(r.x)
    if np.all(np.roots(a).real < 0) and np.all(np.roots(b).real < 0) and r.cost < 0.5 * np.sum(resid(x0) ** 2):
        return control.tf(b, a)
    return control.tf(num / num[-1], den)


__all__ += ["linear_program"]
