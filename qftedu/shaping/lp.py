"""Loop shaping by linear programming (thesis §5.1–5.3; Bryant & Halikias 1995; Chait, Chen &
Hollot 1999).

The unknowns are the controller's log-gains g_j (dB) on a log-spaced frequency grid. Everything the
loop needs is linear in them:

* the nominal loop's gain at a bound frequency ω_i: m_i = 20 log|P0(jω_i)| + (interpolated g)_i;
* its phase: φ_i = arg P0(jω_i) + (Bode map of g)_i — the controller is minimum phase, and the exact
  discretisation of Bode's gain–phase integral (:mod:`qftedu.bode`) makes its phase a linear map of
  the grid's log-gains; the plant's phase, right-half-plane zeros and all, is a constant;
* realisability: slopes between grid points within ±``slope_max_db`` dB/decade, slope changes no
  faster than 20 dB/decade per ``corner_decades`` (a corner of a low-order rational function), the
  controller's type (slope −20·type) a decade below the lowest bound frequency and its relative
  degree (slope −20·r) above the highest, so that the objective, the gain k of K(s) ≈ k/s^r there,
  is the high-frequency gain of the realised controller.

The bounds are not convex on the Nichols chart, so each is linearised on a *phase window*: within
[φ_a, φ_b] the edge the loop must stay above (or below) is replaced by a straight line lying on the
safe side of it (a majorant of the edge), and φ_i is held inside the window. The objective is the
high-frequency gain (the gain at the top of the grid, where the slope is fixed). The LP is solved by
HiGHS (``scipy.optimize.linprog``) with an elastic slack on every bound constraint, so an infeasible
spec is reported with the frequencies that need the slack.

:func:`linear_program` repeats this as a sequential LP: the windows are re-centred on the solution
until no phase sits on the edge of the window it asked for (an edge where
the window was cut, because the bound closes there, is a true limit); the optimal gain
curve is then realised as a rational minimum-phase K (:func:`~qftedu.shaping.realise.fit_minimum_phase`),
K is checked exactly against every bound and for closed-loop stability by the Nichols rule, and where
the realisation misses a bound, that constraint is tightened by the miss and the LP solved again.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
from scipy.optimize import linprog

from .. import _checks, stability
from ..bode import phase_matrix
from ..bounds import InfeasibleSpecError, combine
from ..systems import as_siso, frequency_response, phase_deg
from .fixed import u_contour_at
from .realise import fit_minimum_phase

__all__ = ["linear_program", "solve_lp", "LPModel", "LPSolution", "LPDesign", "linearise", "default_grid",
           "with_u_contour", "LoopNotFoundError", "gain_envelope_db", "proved_infeasible"]

_LN = np.log(10.0) / 20.0


def _check_grid(grid, bounds):
    """The LP's log-gain grid (rad/s, default :func:`default_grid`): 1-D, at least three points,
    positive, finite, strictly increasing."""
    return default_grid(bounds) if grid is None else _checks.frequencies(grid, "grid", min_size=3, increasing="strict")


def with_u_contour(bounds, u_contour, grid=None):
    """The bounds the LP works with: ``bounds`` and, if ``u_contour`` is given, that contour at ten
    frequencies from 1.5× the highest bound frequency to the top of the grid ÷ 1.5 (``grid``, rad/s,
    default :func:`default_grid` of ``bounds``)."""
    if u_contour is None:
        return bounds
    top = bounds.w.max()
    g_top = _check_grid(grid, bounds)[-1]
    return combine(bounds, u_contour_at(u_contour, np.geomspace(top * 1.5, g_top / 1.5, 10)))


def default_grid(bounds, n: int = 200, decades: float = 2.0) -> np.ndarray:
    """``n`` log-spaced frequencies (rad/s) from ``decades`` below the lowest bound frequency to
    ``decades`` above the highest (``n`` an integer ≥ 3, ``decades`` ≥ 0 and finite)."""
    n = _checks.integer(n, "n", minimum=3)
    decades = _checks.real(decades, "decades", nonnegative=True)
    return np.geomspace(bounds.w.min() / 10 ** decades, bounds.w.max() * 10 ** decades, n)


def _interp_rows(grid, w):
    """Rows E with (E @ g) = g linearly interpolated in log-frequency at ``w``."""
    u, uw = np.log(grid), np.log(w)
    E = np.zeros((w.size, grid.size))
    j = np.clip(np.searchsorted(u, uw) - 1, 0, grid.size - 2)
    t = (uw - u[j]) / (u[j + 1] - u[j])
    E[np.arange(w.size), j] = 1 - t
    E[np.arange(w.size), j + 1] = t
    return E


def linearise(bounds, i: int, window, m_ref: float, phi_ref: float, offset_db: float = 0.0,
              dilation_deg: float = 0.0):
    """The linear constraints of bound ``i`` on the phase window ``window`` = (φ_a, φ_b) degrees,
    for a loop near (φ_ref, m_ref).

    At each grid phase of the window, every forbidden band whose middle lies below m_ref must be
    passed above and every other band passed below; that gives a floor F(φ) and a ceiling C(φ),
    raised and lowered by ``offset_db`` and widened in phase by ``dilation_deg`` (F(φ) becomes the
    highest floor within ±dilation of φ: room for the realisation's errors). The window is cut to
    the run of phases around φ_ref where F(φ) < C(φ), and F and C are replaced by straight lines on
    their safe side: chords of a few pieces of the window, each moved to clear its piece (their
    maximum lies above the floor everywhere on the window).
    Returns ``(phase_lo, phase_hi, floor_lines, ceiling_lines)``: the loop must lie above every
    floor line and below every ceiling line, each ``(slope dB/deg, intercept dB)``; ``None``
    overall if no phase of the window is feasible.
    """
    a, b = window
    step = bounds.phases[1] - bounds.phases[0]
    pad = max(1, int(np.ceil(dilation_deg / step)))   # at least a grid step: the loop is between grid phases
    psi = np.arange(np.ceil(a / step) * step, b + 1e-9, step)
    if psi.size == 0:
        psi = np.array([phi_ref])
    wide = np.concatenate([psi[0] - step * np.arange(pad, 0, -1), psi, psi[-1] + step * np.arange(1, pad + 1)])
    idx = bounds.grid_index(wide, nearest=True)
    lo, hi = bounds.lo[i][idx], bounds.hi[i][idx]
    valid = ~np.isnan(lo)
    # a loop inside a band at φ_ref leaves it by the nearer edge (upwards from a band reaching zero
    # gain): that edge stands for the loop when the bands are sorted into below and above
    j0 = bounds.grid_index(phi_ref, nearest=True)
    lo0, hi0 = bounds.lo[i][j0], bounds.hi[i][j0]
    with np.errstate(invalid="ignore"):
        inside = (lo0 < m_ref) & (m_ref < hi0)
    m_eff = m_ref
    if inside.any():
        b0 = int(np.argmax(inside))
        up = np.isneginf(lo0[b0]) or (np.isfinite(hi0[b0]) and hi0[b0] - m_ref <= m_ref - lo0[b0])
        m_eff = hi0[b0] + 1e-6 if up else lo0[b0] - 1e-6
    with np.errstate(invalid="ignore"):
        below = valid & ((lo + hi) / 2 < m_eff) | (valid & np.isneginf(lo) & np.isfinite(hi))
        below &= ~np.isposinf(hi)
        above = valid & ~below
        floor = np.where(below, hi, -np.inf).max(axis=1)
        ceil = np.where(above, lo, np.inf).min(axis=1)
        # the loop may not slide sideways into a band with two finite edges (around the critical
        # point): it would have to jump over it, and the loop between frequencies with it
        blocked = np.any(valid & np.isfinite(lo) & np.isfinite(hi) & (lo < m_eff) & (m_eff < hi), axis=1)
    if pad:
        view = np.lib.stride_tricks.sliding_window_view
        floor, ceil = view(floor, 2 * pad + 1).max(axis=1), view(ceil, 2 * pad + 1).min(axis=1)
        blocked = view(blocked, 2 * pad + 1).any(axis=1)
    floor, ceil = floor + offset_db, ceil - offset_db
    idx = idx[pad:idx.size - pad]
    ok = (floor < ceil) & ~blocked
    if not ok.any():
        return None
    # the run of feasible phases around φ_ref
    k = int(np.argmin(np.abs(psi - phi_ref) + np.where(ok, 0, 1e6)))
    s = e = k
    while s > 0 and ok[s - 1]:
        s -= 1
    while e < psi.size - 1 and ok[e + 1]:
        e += 1
    psi, floor, ceil = psi[s:e + 1], floor[s:e + 1], ceil[s:e + 1]

    def lines(y, sign):
        """Straight lines whose max (floor) or min (ceiling) lies on the safe side of y: the chord
        of each of 1, 2, 4 or 8 pieces, moved to clear that piece; the set that hugs y closest."""
        fin = np.isfinite(y)
        if not fin.any():
            return []
        x, yy = psi[fin], sign * y[fin]          # work with floors: ceilings are −(−y)
        if x.size == 1:
            return [(0.0, float(y[fin][0]))]
        best, best_gap = None, np.inf
        for pieces in (1, 2, 4, 8):
            cuts = np.unique(np.linspace(0, x.size - 1, pieces + 1).round().astype(int))
            found = []
            for c0, c1 in zip(cuts[:-1], cuts[1:]):
                xs, ys = x[c0:c1 + 1], yy[c0:c1 + 1]
                slope = (ys[-1] - ys[0]) / (xs[-1] - xs[0]) if xs.size > 1 else 0.0
                found.append((slope, float((ys - slope * xs).max())))
            env = np.max([s_ * x + c_ for s_, c_ in found], axis=0)
            gap = float(np.sum(env - yy))
            if gap < best_gap - 1e-9:
                best, best_gap = found, gap
            if x.size <= pieces + 1:
                break
        return [(sign * s_, sign * c_) for s_, c_ in best]

    lo_edge = psi[0] if s > 0 or psi[0] > a else a
    hi_edge = psi[-1] if e < idx.size - 1 or psi[-1] < b else b
    return float(lo_edge), float(hi_edge), lines(floor, +1), lines(ceil, -1)


@dataclass
class LPSolution:
    """One LP: the controller's gain ``gain_db`` on ``grid`` (rad/s), and at the bound frequencies
    the nominal loop's gain ``loop_db`` and phase ``loop_deg``, the windows used, the slack each
    bound needed (dB; zero when met) and the objective (the high-frequency gain, dB)."""

    grid: np.ndarray
    gain_db: np.ndarray
    loop_db: np.ndarray
    loop_deg: np.ndarray
    windows: np.ndarray
    slack_db: np.ndarray
    objective_db: float
    controller_phase_deg: np.ndarray = None

    @property
    def high_frequency_gain(self) -> float:
        """k in K(s) ≈ k/s^r above the grid (linear)."""
        return float(10 ** (self.objective_db / 20))


class LPModel:
    """The LP of one design problem: everything that does not depend on the phase windows (the Bode
    map, the plant's response, the realisability rows) is built once; :meth:`solve` then takes
    windows, the loop's reference point and the clearances, and returns an :class:`LPSolution`.

    Parameters as for :func:`linear_program`; ``tail_low``/``tail_high`` (rad/s) are where the
    type and relative-degree slopes begin (default a decade below the lowest bound frequency, and
    the highest bound frequency). With ``peak_from`` (rad/s) the objective is the peak of
    |K(jω)|·ω^r over the grid from there up, not the asymptote k (see ``objective`` of
    :func:`linear_program`).
    """

    def __init__(self, bounds, nominal, grid, integrators, relative_degree, slope_max_db, corner_decades,
                 tail_low=None, tail_high=None, peak_from=None):
        self.bounds, self.grid = bounds, _check_grid(grid, bounds)
        self.peak_from = peak_from
        self.t = _checks.integer(integrators, "integrators")
        self.r = _checks.integer(relative_degree, "relative_degree")
        slope_max_db = _checks.real(slope_max_db, "slope_max_db (dB/decade)")
        corner_decades = _checks.real(corner_decades, "corner_decades", finite=False)
        if self.t < 0 or self.r < self.t:
            raise ValueError(f"need 0 ≤ integrators ≤ relative_degree, got {integrators} and {relative_degree}")
        if slope_max_db < 20 * max(self.t, self.r):
            raise ValueError(f"slope_max_db = {slope_max_db:g} dB/decade cannot reach the tails' slopes "
                             f"(−{20 * self.t} and −{20 * self.r} dB/decade)")
        if not corner_decades > 0:
            raise ValueError(f"corner_decades must be positive, got {corner_decades}")
        w, n = bounds.w, self.grid.size
        if w.min() <= self.grid[0] or w.max() >= self.grid[-1]:
            raise ValueError(f"the grid [{self.grid[0]:g}, {self.grid[-1]:g}] rad/s must extend beyond the bound "
                             f"frequencies [{w.min():g}, {w.max():g}] rad/s")
        self.E = _interp_rows(self.grid, w)
        C, c_lo, c_hi = phase_matrix(self.grid, w)
        self.Cdeg = np.degrees(C) * _LN                     # phase (deg) per dB of gain
        self.phase0 = np.degrees(c_lo * (-self.t) + c_hi * (-self.r))
        Cg, cg_lo, cg_hi = phase_matrix(self.grid)
        self.Cgrid = np.degrees(Cg) * _LN
        self.phase0_grid = np.degrees(cg_lo * (-self.t) + cg_hi * (-self.r))
        self.P_db = 20 * np.log10(np.abs(frequency_response(nominal, w)))
        self.P_deg = phase_deg(nominal, w)
        # realisability rows: slopes (dB/decade) and slope changes
        dl = np.diff(np.log10(self.grid))
        D1 = (np.eye(n, k=1)[:-1] - np.eye(n)[:-1]) / dl[:, None]        # (n−1, n) slopes
        D2 = D1[1:] - D1[:-1]                                            # (n−2, n) slope changes
        kappa = 20.0 * dl[1:] / corner_decades
        A, b = [D1, -D1, D2, -D2], [np.full(n - 1, slope_max_db)] * 2 + [kappa, kappa]
        A_eq, b_eq = [], []
        lo_tail = w.min() / 10 if tail_low is None else tail_low
        hi_tail = w.max() if tail_high is None else tail_high
        for j in range(n - 1):
            if self.grid[j + 1] <= lo_tail:
                A_eq.append(D1[j]); b_eq.append(-20.0 * self.t)
            elif self.grid[j] >= hi_tail:
                A_eq.append(D1[j]); b_eq.append(-20.0 * self.r)
        self.A_real, self.b_real = np.vstack(A), np.concatenate(b)
        self.D2 = D2
        self.A_eq = np.array(A_eq).reshape(-1, n)
        self.b_eq = np.array(b_eq, dtype=float)
        self.hf_offset = 20.0 * self.r * np.log10(self.grid[-1])

    def loop(self, g):
        return self.P_db + self.E @ g, self.P_deg + self.Cdeg @ g + self.phase0

    def solve(self, windows, m_ref, phi_ref, offsets_db, weights=None, slack_cost=1e4,
              smoothing=1e-3, dilation_deg=None) -> LPSolution:
        n, nw = self.grid.size, self.bounds.w.size
        # variables: g (n), bound slack (nw, dB) ≥ 0, window slack (nw, degrees) ≥ 0, and
        # t ≥ |slope change| (n − 2, dB/decade): a small cost on Σt keeps the curve's corners few
        rows, rhs = [], []
        used = np.array(windows, dtype=float)
        for i in range(nw):
            lin = linearise(self.bounds, i, windows[i], m_ref[i], phi_ref[i], offsets_db[i],
                            0.0 if dilation_deg is None else dilation_deg[i])
            if lin is None:
                lin = (windows[i][0], windows[i][1], None, None)
            p_lo, p_hi, fl, ce = lin
            used[i] = (p_lo, p_hi)
            e_m = np.concatenate([self.E[i], np.zeros(2 * nw + n - 2)])
            e_p = np.concatenate([self.Cdeg[i], np.zeros(2 * nw + n - 2)])
            const_m, const_p = self.P_db[i], self.P_deg[i] + self.phase0[i]
            sl = np.zeros(n + 2 * nw + n - 2)
            sl[n + i] = 1.0
            sw = np.zeros(n + 2 * nw + n - 2)
            sw[n + nw + i] = 1.0
            # phase window: p_lo ≤ φ ≤ p_hi (elastic: the tails may not let φ into the window)
            rows += [e_p - sw, -e_p - sw]
            rhs += [p_hi - const_p, const_p - p_lo]
            for al, be in fl or []:    # m ≥ α φ + β  →  α φ − m − slack ≤ −β
                rows.append(al * e_p - e_m - sl)
                rhs.append(-be - al * const_p + const_m)
            for al, be in ce or []:    # m ≤ α φ + β  →  m − α φ − slack ≤ β
                rows.append(e_m - al * e_p - sl)
                rhs.append(be + al * const_p - const_m)
        nv = n + 2 * nw + n - 2
        Z = lambda r, k: np.zeros((r, k))
        I2 = np.eye(n - 2)
        A_ub = np.vstack([np.vstack(rows),
                          np.hstack([self.A_real, Z(self.A_real.shape[0], nv - n)]),
                          np.hstack([self.D2, Z(n - 2, 2 * nw), -I2]),
                          np.hstack([-self.D2, Z(n - 2, 2 * nw), -I2])])
        b_ub = np.concatenate([rhs, self.b_real, np.zeros(2 * (n - 2))])
        A_eq = np.hstack([self.A_eq, Z(self.A_eq.shape[0], nv - n)]) if self.A_eq.size else None
        c = np.zeros(nv)
        if weights is None:
            c[n - 1] = 1.0
        else:
            c[:n] = np.asarray(weights, dtype=float)
        c[n:n + 2 * nw] = slack_cost
        c[n + 2 * nw:] = smoothing
        bnds = [(-400.0, 400.0)] * n + [(0.0, None)] * (nv - n)
        peak = self.peak_from is not None and weights is None
        if peak:   # minimise z ≥ g_j + 20 r log10 ω_j (the peak of |K|·ω^r) over the grid from peak_from up
            above = self.grid >= self.peak_from
            P = np.zeros((int(above.sum()), nv + 1))
            P[np.arange(P.shape[0]), np.flatnonzero(above)] = 1.0
            P[:, -1] = -1.0
            A_ub = np.vstack([np.hstack([A_ub, np.zeros((A_ub.shape[0], 1))]), P])
            b_ub = np.concatenate([b_ub, -20.0 * self.r * np.log10(self.grid[above])])
            A_eq = None if A_eq is None else np.hstack([A_eq, np.zeros((A_eq.shape[0], 1))])
            c = np.append(c, 1.0)
            c[n - 1] = 0.0
            bnds.append((None, None))
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=self.b_eq if A_eq is not None else None,
                      bounds=bnds, method="highs")
        if res.status != 0:   # with elastic bounds and windows only the realisability rows can conflict
            raise ValueError(f"the LP has no solution even with slack on every bound: {res.message}; "
                             "check the grid, the slope limits and the tails")
        g, slack = res.x[:n], res.x[n:n + nw] + res.x[n + nw:n + 2 * nw] / 10   # degrees count a tenth
        m, phi = self.loop(g)
        objective = float(res.x[-1]) if peak else float(g[-1] + self.hf_offset)
        return LPSolution(self.grid, g, m, phi, used, slack, objective,
                          self.Cgrid @ g + self.phase0_grid)


def solve_lp(bounds, nominal, windows, grid=None, m_ref=None, integrators: int = 0, relative_degree: int = 1,
             slope_max_db: float = 40.0, corner_decades: float = 0.3, weights=None, offsets_db=None) -> LPSolution:
    """One LP with the given phase windows (degrees, one (φ_a, φ_b) per bound frequency): the
    building block of :func:`linear_program`, and what the chapter's widget solves on every drag.
    ``m_ref`` (dB) tells which side of each band the loop is on (default: above every band whose
    middle is below 0 dB)."""
    grid = _check_grid(grid, bounds)
    model = LPModel(bounds, nominal, grid, integrators, relative_degree, slope_max_db, corner_decades)
    nw = bounds.w.size
    windows = _checks.finite_array(windows, "windows (degrees)", shape=(nw, 2))
    m_ref = np.zeros(nw) if m_ref is None else _checks.finite_array(np.broadcast_to(m_ref, (nw,)), "m_ref (dB)")
    offsets = (np.zeros(nw) if offsets_db is None
               else _checks.finite_array(np.broadcast_to(offsets_db, (nw,)), "offsets_db (dB)"))
    return model.solve(windows, m_ref, windows.mean(axis=1), offsets, weights)


@dataclass
class LPDesign:
    """The outcome of :func:`linear_program`: the realised controller ``K``, the final LP solution,
    the rational fit, the number of LP solves, the history of objectives (dB), the start it came
    from and what the starts before it ran into."""

    K: control.TransferFunction
    solution: LPSolution
    fit: object
    iterations: int
    history: list = field(default_factory=list)
    start: str = ""                                   # the start that led to it
    failures: list = field(default_factory=list)      # what the starts tried before it ran into

    @property
    def high_frequency_gain(self) -> float:
        """k in K(s) ≈ k/s^r: the realised controller's asymptotic gain (linear)."""
        num, den = self.K.num[0][0], self.K.den[0][0]
        return float(num[0] / den[0])


class LoopNotFoundError(ValueError):
    """No start of :func:`linear_program` found a loop meeting the bounds, and the bounds are not
    proved infeasible: another start, wider windows or other realisability limits may succeed."""


def _starts(bounds, P0, u_contour, relative_degree, top, initial):
    """The loops :func:`linear_program` starts from, in order, as (name, thunk → controller):
    ``initial`` if given; the fixed-structure PID optimum (chapter 08) with roll-off poles a decade
    above the highest bound frequency, for the controller's relative degree; constant gains whose
    loop crosses 0 dB at the middle, the lowest and the highest bound frequency (their phases are
    the plant's, so their windows lie elsewhere on the chart)."""
    from .fixed import fixed_structure

    def pid():
        K = fixed_structure(bounds, P0, "pid", u_contour=u_contour).K
        return K * control.tf([1.0], [1.0 / (10 * top), 1.0]) ** (relative_degree + 1)

    def gain_at(w0):
        return lambda: control.tf([1.0 / abs(frequency_response(P0, [w0])[0])], [1.0])

    out = [] if initial is None else [("the given initial controller", lambda: initial)]
    out.append(("the PID optimum", pid))
    w_lo, w_hi = bounds.w.min(), bounds.w.max()
    for name, w0 in (("middle", np.sqrt(w_lo * w_hi)), ("lowest", w_lo), ("highest", w_hi)):
        out.append((f"a constant gain crossing at the {name} bound frequency ({w0:.4g} rad/s)", gain_at(w0)))
    return out


def gain_envelope_db(bounds, i: int):
    """(floor, ceiling), dB: at frequency ``i`` every loop gain allowed at *any* phase lies in
    [floor, ceiling]. The floor is the lowest, over the grid phases, of the top of the band that reaches
    down to zero gain (−∞ where some phase has none); the ceiling the highest bottom of a band that
    reaches up to infinite gain (+∞ where some phase has none). Each is widened by the largest step
    of its curve between neighbouring grid phases, for the phases between them."""
    lo, hi = bounds.lo[i], bounds.hi[i]
    with np.errstate(invalid="ignore"):
        f = np.where(np.isneginf(lo), hi, -np.inf).max(axis=1, initial=-np.inf)
        c = np.where(np.isposinf(hi), lo, np.inf).min(axis=1, initial=np.inf)

    def step(y):
        fin = np.isfinite(y[1:]) & np.isfinite(y[:-1])
        return float(np.abs(np.diff(y))[fin].max()) if fin.any() else 0.0

    floor = -np.inf if np.isneginf(f).any() else float(f.min()) - step(f)
    ceiling = np.inf if np.isposinf(c).any() else float(c.max()) + step(c)
    return floor, ceiling


def proved_infeasible(model, tol_db: float = 1e-6):
    """Whether no loop within the LP's realisability limits (slopes, corners, tails) can meet the
    bounds of ``model`` (an :class:`LPModel`) at any phases: the gain-only relaxation, where each
    bound frequency keeps only its :func:`gain_envelope_db`, is solved with elastic slack. Returns
    ``None`` if the relaxation is feasible (nothing proved), else ``(frequencies rad/s, slack dB)``
    of the bound frequencies whose envelope cannot be reached."""
    b, n, nw = model.bounds, model.grid.size, model.bounds.w.size
    env = np.array([gain_envelope_db(b, i) for i in range(nw)])
    rows, rhs, cols = [], [], []
    for i in range(nw):
        for sign, edge in ((-1.0, env[i, 0]), (1.0, env[i, 1])):
            if np.isfinite(edge):     # m_i ≥ floor: −E g − s ≤ P − floor;  m_i ≤ ceiling: E g − s ≤ ceiling − P
                rows.append(np.concatenate([sign * model.E[i], -np.eye(nw)[i]]))
                rhs.append(sign * (edge - model.P_db[i]))
    if not rows:
        return None
    A_real = np.hstack([model.A_real, np.zeros((model.A_real.shape[0], nw))])
    A_eq = np.hstack([model.A_eq, np.zeros((model.A_eq.shape[0], nw))]) if model.A_eq.size else None
    c = np.concatenate([np.zeros(n), np.ones(nw)])
    res = linprog(c, A_ub=np.vstack([np.vstack(rows), A_real]), b_ub=np.concatenate([rhs, model.b_real]),
                  A_eq=A_eq, b_eq=model.b_eq if A_eq is not None else None,
                  bounds=[(-400.0, 400.0)] * n + [(0.0, None)] * nw, method="highs")
    if res.status != 0:
        raise ValueError(f"the gain-only relaxation failed: {res.message}")
    slack = res.x[n:]
    bad = slack > tol_db
    return (b.w[bad], slack[bad]) if bad.any() else None


def _sequential_lp(model, m_ref, phi_ref, half, offsets, dilation, weights, max_iterations, history):
    """Sequential LP: solve on windows around the current loop and move the loop (and its windows)
    to the solution, until no phase sits on a window's edge and the loop has stopped moving (less
    than 0.5°). Returns the best solution that met every linearised bound (or the last one, whose
    slack says where the spec fails) and the number of LP solves."""
    best, sol = None, None
    for k in range(max_iterations):
        sol = model.solve(np.stack([phi_ref - half, phi_ref + half], axis=1), m_ref, phi_ref, offsets, weights,
                          dilation_deg=dilation)
        history.append(sol.objective_db)
        feasible = not (sol.slack_db > 1e-6).any()
        if feasible and (best is None or sol.objective_db < best.objective_db):
            best = sol
        # a phase on the edge of the window it asked for wants to go further; an edge where the
        # window was cut (the bound closes there) is a true limit
        edge = (np.abs(sol.loop_deg - (phi_ref - half)) < 0.25) | (np.abs(sol.loop_deg - (phi_ref + half)) < 0.25)
        moved = np.max(np.abs(sol.loop_deg - phi_ref))
        m_ref, phi_ref = sol.loop_db, sol.loop_deg
        if feasible and not edge.any() and moved < 0.5:
            break
    return (best if best is not None else sol), k + 1


def _listed(w, most: int = 6) -> str:
    """Frequencies (rad/s) for a message: the first ``most``, then how many more."""
    w = np.asarray(w, dtype=float)
    head = ", ".join(f"{x:.4g}" for x in w[:most])
    return head + (f" and {w.size - most} more" if w.size > most else "")


class _StartFailed(Exception):
    """One start of :func:`linear_program` failed (the message says how)."""


def _shape_from(model, bounds, P0, initial, half, clearance, weights, max_iterations, max_order, integrators,
                relative_degree, history):
    """The sequential LP and its realisation from the loop of ``initial``: the :class:`LPDesign`, or
    :class:`_StartFailed` saying where the bounds needed slack or the realisation missed."""
    w, grid = bounds.w, model.grid
    L_init = initial * P0
    m_ref = 20 * np.log10(np.abs(frequency_response(L_init, w)))
    phi_ref = phase_deg(L_init, w)
    offsets, dilation = np.full(w.size, float(clearance[0])), np.full(w.size, float(clearance[1]))
    solves = 0
    for _ in range(6):     # realisation rounds
        try:
            sol, n_solves = _sequential_lp(model, m_ref, phi_ref, half.copy(), offsets, dilation, weights,
                                           max_iterations, history)
        except ValueError as err:     # HiGHS gave up on one LP of the sequence
            raise _StartFailed(str(err)) from None
        solves += n_solves
        infeasible = sol.slack_db > 1e-6
        if infeasible.any():
            raise _StartFailed("the LP needed slack at " + _listed(w[infeasible])
                               + f" rad/s (up to {sol.slack_db[infeasible].max():.2g} dB)")
        # fit the grid and, ten times as heavily, the bound frequencies (where the loop meets the bounds)
        on_w = np.isin(grid, w)   # a grid point at a bound frequency: keep the bound frequency's row
        wf = np.concatenate([grid[~on_w], w])
        order = np.argsort(wf)
        gf = np.concatenate([sol.gain_db[~on_w], sol.loop_db - model.P_db])[order]
        pf = np.concatenate([sol.controller_phase_deg[~on_w], sol.loop_deg - model.P_deg])[order]
        wt = np.concatenate([np.ones(int((~on_w).sum())), np.full(w.size, 10.0)])[order]
        fit = fit_minimum_phase(wf[order], gf, pf, relative_degree, integrators, max_order=max_order,
                                fit_range=(w.min() / 10, grid[-1]), weights=wt)
        K = fit.K
        L0 = frequency_response(K * P0, w)
        ok = bounds.satisfied(L0)
        if ok.all():
            return LPDesign(K, sol, fit, solves, history)
        # where the realisation misses, leave it room: the miss in dB, and its phase error
        miss = -np.minimum(bounds.clearance_db(L0), 0)
        phase_err = np.abs(((phase_deg(K * P0, w) - sol.loop_deg + 180) % 360) - 180)
        offsets = np.where(ok, offsets, offsets + np.minimum(np.maximum(miss, 0.05), 1.0))
        dilation = np.where(ok, dilation, np.maximum(dilation + 1.0, 1.5 * phase_err))
        m_ref, phi_ref = sol.loop_db, sol.loop_deg
    raise _StartFailed("the realised controller still missed the bounds at " + _listed(w[~ok])
                       + " rad/s after five rounds of tightening (raise max_order or corner_decades)")


def linear_program(bounds, nominal, grid=None, integrators: int = 0, relative_degree: int = 1,
                   u_contour=None, slope_max_db: float = 40.0, corner_decades: float = 0.3,
                   window_deg: float = 20.0, initial=None, weights=None, max_iterations: int = 60,
                   max_order: int = 12, clearance=(0.2, 3.0), restarts: int = 5, all_starts: bool = False,
                   tail_from=None, objective: str = "asymptote", peak_from=None, full_output: bool = False):
    """A controller by LP loop shaping: the least high-frequency gain meeting every bound.

    Parameters
    ----------
    bounds : BoundSet at the bound frequencies (e.g. ``Problem.bounds``).
    nominal : the nominal plant P0 (TransferFunction; its phase is taken exactly, so right-half-plane
        zeros and poles are allowed — but the LP does not count encirclements: every result is
        checked by the Nichols rule, and a start whose loop is unstable counts as failed).
    grid : the log-gain grid (rad/s); default 200 points from 100× below to 100× above the bounds.
    integrators, relative_degree : the controller's type and its poles minus zeros.
    u_contour : the U-contour (``Problem.u_contour``), imposed at 10 frequencies between the highest
        bound frequency and the top of the grid.
    slope_max_db, corner_decades : realisability: |slope| ≤ slope_max_db dB/decade, and the slope
        changes by at most 20 dB/decade per ``corner_decades`` decades.
    window_deg : initial width of the phase windows (degrees), centred on the starting loop.
    initial : a controller (TransferFunction) whose loop centres the first windows. It is tried
        first; then the other starts (see ``restarts``).
    weights : objective weights on the grid's log-gains (default: the gain at the top of the grid).
    max_order : the highest order of the rational realisation.
    clearance : (dB, degrees) by which the LP keeps the loop clear of the bounds, room for the
        realisation's errors; where the realised K still misses a bound, its clearance grows.
    restarts : how many starting loops to try, in order: ``initial`` if given, the fixed-structure
        PID optimum of :func:`~qftedu.shaping.fixed_structure` (rolled off a decade above the
        bounds), and constant gains crossing 0 dB at the middle, lowest and highest bound frequency.
        The sequential LP is local: a start whose windows lie on the wrong side of a bound, or whose
        loop ends unstable, fails where another succeeds.
    all_starts : try every start and return the least high-frequency gain (default: the first
        start that succeeds).
    tail_from : the frequency (rad/s) above which the controller's slope is its relative degree's
        (default: the highest bound frequency). Raise it where the family's loops cross over above
        the bounds (a large template at high frequency): the controller may then keep its phase
        lead up there, under the U-contour. It must lie below the top of the grid.
    objective : ``"asymptote"`` minimises k in K ≈ k/s^r (Bryant & Halikias's objective, the gain
        at the top of the grid); ``"peak"`` minimises the largest |K(jω)|·ω^r above the highest
        bound frequency (or above ``peak_from``, rad/s), which is k for a curve that rolls off
        monotonically but also counts a hump the asymptote does not see (the gain sensor noise
        meets above the bandwidth).
    full_output : return an :class:`LPDesign` instead of K alone.

    Returns the controller K (a TransferFunction), or an :class:`LPDesign`.
    When no start succeeds, raises :class:`~qftedu.bounds.InfeasibleSpecError` if the bounds are
    *proved* infeasible — no loop within the realisability limits reaches the gains the bounds
    leave at any phase (:func:`proved_infeasible`) — naming those frequencies; otherwise
    :class:`LoopNotFoundError`, saying what each start ran into.
    """
    P0 = nominal
    as_siso(P0, "nominal")
    top = bounds.w.max()      # above it the controller's slope is its relative degree's
    bounds_in = bounds
    window_deg = _checks.real(window_deg, "window_deg (degrees)", positive=True)
    max_iterations = _checks.integer(max_iterations, "max_iterations", minimum=1)
    max_order = _checks.integer(max_order, "max_order", minimum=1)
    restarts = _checks.integer(restarts, "restarts", minimum=1)
    try:
        c_db, c_deg = clearance
    except (TypeError, ValueError):
        raise ValueError(f"clearance must be a pair (dB, degrees), got {clearance!r}") from None
    clearance = (_checks.real(c_db, "clearance dB", nonnegative=True), _checks.real(c_deg, "clearance degrees", nonnegative=True))
    bounds = with_u_contour(bounds, u_contour, grid)
    grid = _check_grid(grid, bounds)
    if tail_from is not None:
        top = _checks.real(tail_from, "tail_from (rad/s)", positive=True)
        if top >= grid[-1]:
            raise ValueError(f"tail_from = {top:g} rad/s must lie below the top of the grid ({grid[-1]:g} rad/s)")
    if objective not in ("asymptote", "peak"):
        raise ValueError(f"objective must be 'asymptote' or 'peak', got {objective!r}")
    model = LPModel(bounds, P0, grid, integrators, relative_degree, slope_max_db, corner_decades, tail_high=top,
                    peak_from=None if objective != "peak" else (
                        top if peak_from is None else _checks.real(peak_from, "peak_from (rad/s)", positive=True)))
    half = np.full(bounds.w.size, window_deg / 2)
    found, failures, history, solves = [], [], [], 0
    for name, make in _starts(bounds_in, P0, u_contour, relative_degree, top, initial)[:restarts]:
        try:
            K0 = make()
        except ValueError as err:
            failures.append(f"{name}: none ({err})")
            continue
        try:
            d = _shape_from(model, bounds, P0, K0, half, clearance, weights, max_iterations, max_order,
                            integrators, relative_degree, history)
        except _StartFailed as err:
            failures.append(f"from {name}, {err}")
            continue
        solves += d.iterations
        try:
            stable = stability.is_stable(d.K * P0)
        except ValueError as err:    # e.g. a loop through the critical point: no design either
            failures.append(f"from {name}, the nominal loop's stability is undecided ({err})")
            continue
        if not stable:
            failures.append(f"from {name}, the controller met every bound but its nominal closed loop is unstable "
                            "(the LP shapes gain and phase, not encirclements)")
            continue
        d.start = name
        found.append(d)
        if not all_starts:
            break
    if found:
        best = min(found, key=lambda d: d.solution.objective_db)
        best.iterations, best.history, best.failures = len(history), history, failures
        return best if full_output else best.K
    limits = f"slope ≤ {slope_max_db:g} dB/decade, corners over {corner_decades:g} decades"
    proof = proved_infeasible(model)
    if proof is not None:
        w_bad, slack = proof
        raise InfeasibleSpecError(
            "the bounds cannot be met at " + _listed(w_bad) + " rad/s by any loop within the "
            f"realisability limits ({limits}): even at its best phases the loop would need {slack.max():.2g} dB more "
            "(proved by the gain-only relaxation)")
    tried = "; ".join(failures)
    raise LoopNotFoundError(
        f"no loop found from {len(failures)} start{'s' if len(failures) > 1 else ''} ({limits}); the bounds are "
        f"not proved infeasible. {tried[:1].upper() + tried[1:]}. Try another `initial` controller, sharper corners "
        "(a smaller `corner_decades`) or a larger `max_order`")
