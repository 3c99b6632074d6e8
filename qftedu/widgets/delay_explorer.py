"""Chapter 12 widget: the limits of feedback. Drag the delay τ of chapter 12's family
k·a/(s(s + a))·e^{−sτ} (:func:`qftedu.cases.limits.delayed`) under a controller designed for τ = 0,
and see the bounds, the nominal and vertex loops moving left on the Nichols chart, the vertex plants'
step responses, the delay margin, how many closed loops are unstable, by how much the margin is
missed, and the best crossover this controller's shape still allows (its gain lowered)."""
from __future__ import annotations

import time

import control
import ipywidgets as widgets
import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from .. import _checks, plotting, stability
from ..cases import limits
from ..systems import as_siso, phase_deg
from . import _layout
from ._base import Widget

__all__ = ["DelayExplorer"]

PHASE_RANGE = (-360.0, 0.0)
MAG_RANGE = (-30.0, 50.0)
#: The loops drawn on the Nichols chart: 500 frequencies (rad/s) from 0.01 to 20 rad/s (the
#: strongest vertex loop is below −40 dB there) and the design frequencies.
LOOP_FREQUENCIES = (0.01, 20.0, 500)
#: The dense grid of the margin check and of the best gain: 700 frequencies (rad/s) from
#: 1/20 of the lowest design frequency to 100 times the highest, and the design frequencies.
DENSE_SPAN, DENSE_POINTS = (1 / 20, 100.0), 700
#: Points along each edge of the parameter box for the stability count (corners included).
EDGE_POINTS = 5
#: The step responses' span (s) and number of samples.
STEP_SECONDS, STEP_SAMPLES = 15.0, 301
#: The step axes' magnitude limits; an unstable response is drawn clipped to ±CLIP.
STEP_YLIM, CLIP = (-0.3, 2.3), 10.0
#: Colours of the four vertex plants (C0–C4 are the bounds' colours).
VERTEX_COLOURS = ("C5", "C6", "C8", "C9")


def dense_frequencies(design_frequencies) -> np.ndarray:
    """The dense grid (rad/s) of the margin check and the best gain: :data:`DENSE_POINTS`
    log-spaced frequencies over :data:`DENSE_SPAN` times the design frequencies' extremes, and the
    design frequencies themselves."""
    wd = np.asarray(design_frequencies, dtype=float)
    return np.unique(np.concatenate([np.geomspace(wd.min() * DENSE_SPAN[0], wd.max() * DENSE_SPAN[1],
                                                  DENSE_POINTS), wd]))


def _balanced_ss(num, den):
    """A balanced state-space realisation (A, B, C, D) of num/den (proper): B, C vectors, D a number."""
    A, B, C, D = scipy.signal.tf2ss(num, den)
    if A.size:
        A, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
        B, C = B / scale[:, None], C * scale[None, :]
    return A, B[:, 0] if B.size else np.zeros(0), C[0] if C.size else np.zeros(0), float(D[0, 0])


def closed_loop_step(L, delay: float, pade_order: int, t) -> np.ndarray:
    """The unity-feedback step response y(t) of L·e^{−s·delay} at uniform times ``t`` (s, from 0),
    the delay replaced by its [n/n] Padé approximant (``pade_order`` n, :func:`control.pade`).

    L (strictly proper) and the approximant are realised apart (balanced; the approximant in the
    time scaled by the delay), and joined in state space: the product of their polynomials spans 16
    orders of magnitude for τ = 0.1 s, 24 for τ = 0.01 s. The response
    of the closed loop A, B, C is Σ γᵢβᵢ(e^{λᵢt} − 1)/λᵢ over its eigenvalues λᵢ (A is invertible:
    the closed loop has no pole at 0), or, for an ill-conditioned eigenbasis, the exact
    zero-order-hold recursion (a step is constant between samples)."""
    r = as_siso(L, "L")
    A1, B1, C1, _ = _balanced_ss(r.num, r.den)
    if delay > 0:            # the approximant of e^{-σ} in σ = s·delay: x' = (A x + B u)/delay
        pn, pd = control.pade(1.0, pade_order)
        A2, B2, C2, D2 = _balanced_ss(np.asarray(pn, dtype=float), np.asarray(pd, dtype=float))
        A2, B2 = A2 / delay, B2 / delay
    else:
        A2, B2, C2, D2 = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 1.0
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = A1 - D2 * np.outer(B1, C1)
    A[:n1, n1:] = -np.outer(B1, C2)
    A[n1:, :n1] = np.outer(B2, C1)
    A[n1:, n1:] = A2
    B = np.concatenate([B1, np.zeros(n2)])
    C = np.concatenate([D2 * C1, C2])
    t = np.asarray(t, dtype=float)
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8 and np.min(np.abs(lam)) > 1e-12:
        beta, gamma = np.linalg.solve(V, B), C @ V
        with np.errstate(over="ignore", invalid="ignore"):
            y = (np.expm1(np.outer(t, lam)) / lam) @ (gamma * beta)
        return y.real
    h, n = t[1] - t[0], A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A * h, B * h
    E = scipy.linalg.expm(M)
    Ad, Bd = E[:n, :n], E[:n, n]
    x, y = np.zeros(n), np.empty(t.size)
    for k in range(t.size):
        y[k] = C @ x
        x = Ad @ x + Bd
    return y


def _response(tf, w) -> np.ndarray:
    """tf(jω) at frequencies ``w`` (rad/s) by polynomial evaluation."""
    jw = 1j * np.asarray(w, dtype=float)
    return np.polyval(tf.num[0][0], jw) / np.polyval(tf.den[0][0], jw)


def first_violating_gain(z, M: float) -> float:
    """The smallest gain factor g > 0 at which some loop value g·z (complex array, any shape) reaches
    the M-circle |gz/(1 + gz)| = M (M > 1, linear); ``inf`` if none ever does.

    |gz| ≤ M|1 + gz| ⇔ g²|z|²(M² − 1) + 2M²g·Re z + M² ≥ 0: a quadratic in g, positive at g = 0,
    negative between its roots when they are real and positive (Re z < 0); the smaller root is
    2M²/(−2M²Re z + √disc) (the form without cancellation)."""
    z = np.asarray(z, dtype=complex).ravel()
    a, b, c = np.abs(z) ** 2 * (M * M - 1.0), 2.0 * M * M * z.real, M * M
    disc = b * b - 4.0 * a * c
    hit = (disc > 0) & (b < 0)
    if not hit.any():
        return np.inf
    return float(np.min(2.0 * c / (-b[hit] + np.sqrt(disc[hit]))))


class DelayExplorer(Widget):
    """The limits of feedback (chapter 12): chapter 12's family P(s) = k·a/(s(s + a))·e^{−sτ}, k ∈ [1, 4],
    a ∈ [1, 3] (:func:`qftedu.cases.limits.delayed`), under a fixed controller ``K`` (default
    :data:`qftedu.cases.limits.controller`, designed for τ = 0), as the delay τ grows.

    Parameters
    ----------
    tau : float
        The delay shown first (s), 0 ≤ tau ≤ tau_max.
    K : control.TransferFunction, optional
        The controller (proper, continuous-time).
    tau_max, step : float
        The slider's range 0…tau_max and step (s).

    Control: ``delay`` (τ in s). Views: the Nichols chart with the bounds of
    ``limits.problem(limits.delayed(τ))`` at its design frequencies (the same for every τ, below), the
    nominal loop K·P0(jω)e^{−jωτ} (thick; exact delay, continuous phase) with its points at the design frequencies (a cross where
    the bound is violated), and the four vertex loops (thin); and the vertex plants' closed-loop step
    responses, simulated with the [8/8] Padé approximant of the delay (the plant's :meth:`~qftedu.DelayPlant.tf`;
    accurate in phase to 0.01° for ωτ ≤ 7.9, ω ≤ 13 rad/s at τ = 0.6 s, above every crossover here).
    Step responses, not |T(jω)|: their update costs 1 ms per plant (:func:`closed_loop_step`), and they
    show the design breaking (growing oscillation) where |T| of an unstable loop means nothing.

    Exact (no Padé): everything else. The bounds of a fixed delay do not change with τ: each plant's
    ratio to the nominal, P/P0 = R/R0, has no delay in it, and the bounds on L0 = K·P0 are made of
    that ratio alone; only the loop moves, by −ωτ. So they are computed once, for τ = 0.

    Fixed: ``w`` (the drawn loops' frequencies, rad/s), ``w_dense`` (:func:`dense_frequencies`), ``M`` (1.3).
    Fixed too: ``bounds`` (the bound set of ``limits.problem(limits.delayed(0))``, that of every τ).
    State after each update: ``tau`` (s);
    ``met`` and ``clearance_db`` (the nominal loop against the bounds, per design frequency, dB);
    ``delay_margin`` (s, of the nominal loop K·R0, :func:`qftedu.stability.delay_margin`; 0 if it is
    unstable without delay); ``plants`` (the parameter sets checked for stability: the 4 vertices, then
    the other points of :data:`EDGE_POINTS` along each edge of the box), ``plant_delay_margins`` (s, each),
    ``box_delay_margin`` (s, their least) and ``box_delay_margin_at`` (its parameters); ``stable``
    (bool per plant at τ, exact: τ below a plant's delay margin is stable by its definition, otherwise
    :func:`qftedu.stability.closed_loop_rhp_poles` with ``delay=τ``; a loop through −1 counts as
    unstable), ``unstable`` (how many are not stable), ``unstable_vertices`` (of the first 4);
    ``margin_excess_db`` (max over the vertex plants and the dense grid of 20·log10|T| − 20·log10 1.3,
    dB; > 0: missed) at ``margin_frequency`` (rad/s); ``best_gain`` (the largest g such that for every
    0 < g' ≤ g every vertex loop g'·K·R·e^{−sτ} is stable and has |T| ≤ 1.3 on the dense grid:
    the first g at which |T| reaches 1.3 is exact per frequency (:func:`first_violating_gain`), and the
    vertex loops are checked stable there (bisection on g with the exact rule if not)), ``best_gain_db``,
    ``best_crossover`` (rad/s: the highest ω with |g·K·R0(jω)| = 1 at that gain, None if none) and
    ``crossover`` (rad/s, the same at g = 1: the delay does not move it); ``steps`` (t, y per vertex);
    ``compute_seconds`` (what computing τ took, perf_counter; 0 for a τ drawn from the cache).
    """

    title = "The limits of feedback: a delay against a design made without it"

    def __init__(self, tau: float = 0.1, K=None, tau_max: float = 0.6, step: float = 0.01):
        tau_max = _checks.real(tau_max, "tau_max (s)", positive=True)
        step = _checks.real(step, "step (s)", positive=True)
        if step > tau_max:
            raise ValueError(f"step = {step:g} s is larger than the slider's range 0…{tau_max:g} s")
        tau = _checks.real(tau, "tau (s)", nonnegative=True)
        if tau > tau_max:
            raise ValueError(f"tau = {tau:g} s lies beyond the slider's range 0…{tau_max:g} s (raise tau_max)")
        self.K = limits.controller if K is None else K
        as_siso(self.K, "K")                              # a proper, continuous-time SISO TransferFunction
        self.delay = widgets.FloatSlider(value=tau, min=0.0, max=tau_max, step=step, description="τ (s)",
                                         readout_format=".2f", layout=_layout.slider())
        self._cache = {}
        self.M = float(limits.margin)
        base = limits.delayed(0.0)
        wd = limits.frequencies
        self.frequencies = wd
        self.w = np.unique(np.concatenate([np.geomspace(*LOOP_FREQUENCIES), wd]))
        self.w_dense = dense_frequencies(wd)
        self._design = np.searchsorted(self.w, wd)
        # the plants: the vertices, then the edges' other points; each one's rational loop K·R, once
        V, E = base.vertices(), base.edges(EDGE_POINTS)
        names = base.names
        sets = [tuple(float(V[k][j]) for k in names) for j in range(V[names[0]].size)]
        for j in range(E[names[0]].size):
            p = tuple(float(E[k][j]) for k in names)
            if not any(np.allclose(p, q, rtol=1e-12, atol=0) for q in sets):
                sets.append(p)
        self.n_vertices = V[names[0]].size
        self.plants = [dict(zip(names, p)) for p in sets]
        self._loops = [self.K * base.rational_tf(**p) for p in self.plants]
        self._loop0 = self.K * base.rational_tf()
        self.plant_delay_margins = np.array([self._margin(L) for L in self._loops])
        i = int(np.argmin(self.plant_delay_margins))
        self.box_delay_margin, self.box_delay_margin_at = float(self.plant_delay_margins[i]), self.plants[i]
        self.delay_margin = self._margin(self._loop0)
        # τ-free parts of the loops: rational responses (dense grid) and phases (the drawing grid)
        nv = self.n_vertices
        self._R_dense = np.stack([_response(L, self.w_dense) for L in self._loops[:nv]], axis=1)
        self._R0_dense = _response(self._loop0, self.w_dense)
        self._phase0 = phase_deg(self._loop0, self.w)
        self._mag0 = 20 * np.log10(np.abs(_response(self._loop0, self.w)))
        self._phases = [phase_deg(L, self.w) for L in self._loops[:nv]]
        self._mags = [20 * np.log10(np.abs(_response(L, self.w))) for L in self._loops[:nv]]
        self._L0_design = _response(self._loop0, wd)
        self._pade_order = base.pade_order
        self.crossover = self._crossover(1.0)
        self._t = np.linspace(0.0, STEP_SECONDS, STEP_SAMPLES)

        axes = self._figure(_layout.figsize((9.6, 4.6), (1880, 700)), [["nichols", "nichols", "step"]])
        ax, axs = axes["nichols"], axes["step"]
        plotting.nichols_chart(ax, phase_range=PHASE_RANGE, mag_range_db=MAG_RANGE, labels=False)
        ax.set_title("Nichols chart: the bounds, the nominal loop (thick) and the vertex loops", fontsize=9)
        self.bounds = limits.problem(base).bounds                       # every τ's (see the docstring)
        self.bound_lines = self.bounds.plot(ax, lw=1.2, mag_range_db=MAG_RANGE)
        # copies of the loops every 360° up to the phase they reach at tau_max (the window is −360°…0°)
        lowest = min(np.min(ph) for ph in [self._phase0, *self._phases]) - np.degrees(self.w[-1] * tau_max)
        shifts = tuple(360.0 * k for k in range(0, int(np.ceil(-lowest / 360.0)) + 1))
        nan = np.array([np.nan])
        self.vertex_lines = [plotting.NicholsLine(ax, nan, nan, shifts=shifts, color=c, lw=0.9, alpha=0.9)
                             for c in VERTEX_COLOURS[:nv]]
        self.loop_line = plotting.NicholsLine(ax, nan, nan, shifts=shifts, color="k", lw=2.0,
                                              label="nominal L0 = K·P0")
        self.dots = plotting.DesignPoints(ax, wd.size, labels=wd, fontsize=_layout.font(7))
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(handles=handles + self.dots.legend_handles(), loc="upper left", fontsize=_layout.font(6), ncol=3)
        self.ax = ax
        axs.axhline(1.0, color="0.5", lw=0.8, ls=":")
        self.step_lines = [axs.plot(nan, nan, color=c, lw=1.2, label=", ".join(f"{k} = {v:g}" for k, v in p.items()))[0]
                           for c, p in zip(VERTEX_COLOURS, self.plants[:nv])]
        axs.set(xlabel="t (s)", xlim=(0, STEP_SECONDS), ylim=STEP_YLIM)
        axs.set_title("closed-loop steps, vertex plants (Padé 8)", fontsize=9)
        axs.legend(loc="lower right", fontsize=_layout.font(6))
        self.ax_step = axs
        self._animate(*[ln for lp in self.vertex_lines for ln in lp.lines], *self.loop_line.lines,
                      *self.dots.artists, *self.step_lines)
        self._finish([self.delay])

    # ---- what does not change with τ ---------------------------------------------------------
    @staticmethod
    def _margin(L) -> float:
        """The delay margin (s) of the rational loop L; 0 if it is unstable without delay."""
        try:
            return float(stability.delay_margin(L))
        except ValueError:
            if not stability.is_stable(L):
                return 0.0
            raise

    def _crossover(self, g: float):
        """The highest ω (rad/s) with |g·K·R0(jω)| = 1 (the delay does not change it), refined between
        dense-grid points by root finding on the exact magnitude; None if |g·L0| never crosses 1."""
        log_mag = lambda w: np.log(g * np.abs(_response(self._loop0, np.atleast_1d(w))[0]))  # noqa: E731
        m = np.log(g * np.abs(self._R0_dense))
        cross = np.flatnonzero(np.sign(m[:-1]) * np.sign(m[1:]) <= 0)
        if not cross.size:
            return None
        i = int(cross[-1])
        a, b = self.w_dense[i], self.w_dense[i + 1]
        if m[i] == 0:
            return float(a)
        return float(scipy.optimize.brentq(log_mag, a, b, xtol=1e-12 * b))

    # ---- one delay ---------------------------------------------------------------------------
    def _computed(self, tau: float) -> dict:
        """Everything an update shows at τ, computed once: a revisited τ is drawn from the cache."""
        key = round(float(tau), 9)
        if key not in self._cache:
            if len(self._cache) > 128:
                self._cache.clear()
            self._cache[key] = self._compute(key)
        return self._cache[key]

    def _stable(self, j: int, tau: float) -> bool:
        """Whether plant j's closed loop with delay τ is stable: below its delay margin by definition,
        else by the exact rule (a loop through −1 is not stable)."""
        if tau < self.plant_delay_margins[j]:
            return True
        try:
            return stability.closed_loop_rhp_poles(self._loops[j], delay=tau) == 0
        except ValueError:
            return False

    def _vertices_stable(self, g: float, tau: float) -> bool:
        try:
            return all(stability.is_stable(g * L, delay=tau) for L in self._loops[:self.n_vertices])
        except ValueError:                                 # a loop through −1
            return False

    def _best_gain(self, tau: float, L_dense) -> float:
        """The largest gain factor keeping every vertex loop stable with |T| ≤ M on the dense grid."""
        g = first_violating_gain(L_dense, self.M)
        if not np.isfinite(g):
            return np.inf
        if self._vertices_stable(g, tau):
            return g
        lo, hi = 0.0, g                                    # the grid missed an instability: bisection
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self._vertices_stable(mid, tau) else (lo, mid)
            if hi - lo <= 1e-9 * hi:
                break
        return lo

    def _compute(self, tau: float) -> dict:
        start = time.perf_counter()
        B = self.bounds
        rot = np.exp(-1j * self.w_dense * tau)
        L_dense = self._R_dense * rot[:, None]
        T_db = 20 * np.log10(np.abs(L_dense / (1 + L_dense)))
        i, j = np.unravel_index(int(np.argmax(T_db)), T_db.shape)
        L0d = self._L0_design * np.exp(-1j * self.frequencies * tau)
        lag = np.degrees(self.w * tau)
        stable = np.array([self._stable(k, tau) for k in range(len(self.plants))])
        g = self._best_gain(tau, L_dense)
        steps = [closed_loop_step(L, tau, self._pade_order, self._t) for L in self._loops[:self.n_vertices]]
        out = dict(met=B.satisfied(L0d), clearance_db=B.clearance_db(L0d),
                   loop=(self._phase0 - lag, self._mag0),
                   vertex_loops=[(ph - lag, mag) for ph, mag in zip(self._phases, self._mags)],
                   stable=stable, margin_excess_db=float(T_db[i, j] - 20 * np.log10(self.M)),
                   margin_frequency=float(self.w_dense[i]), best_gain=g,
                   best_crossover=self._crossover(g) if np.isfinite(g) and g > 0 else None, steps=steps)
        out["compute_seconds"] = time.perf_counter() - start
        return out

    def update(self):
        tau = round(float(self.delay.value), 9)
        fresh = tau not in self._cache
        c = self._computed(tau)
        self.tau = tau
        self.compute_seconds = c["compute_seconds"] if fresh else 0.0
        self.loop_line.set_data(*c["loop"])
        for line, (ph, mag) in zip(self.vertex_lines, c["vertex_loops"]):
            line.set_data(ph, mag)
        self.met, self.clearance_db = c["met"], c["clearance_db"]
        ph, mag = c["loop"]
        self.dots.update(np.mod(ph[self._design] + 360.0, 360.0) - 360.0, mag[self._design], self.met)
        self.steps = [(self._t, y) for y in c["steps"]]
        for line, y in zip(self.step_lines, c["steps"]):
            line.set_data(self._t, np.clip(y, -CLIP, CLIP))
        self.stable = c["stable"]
        self.unstable = int(np.count_nonzero(~self.stable))
        self.unstable_vertices = int(np.count_nonzero(~self.stable[:self.n_vertices]))
        self.margin_excess_db, self.margin_frequency = c["margin_excess_db"], c["margin_frequency"]
        self.best_gain = c["best_gain"]
        self.best_gain_db = float(20 * np.log10(self.best_gain)) if self.best_gain > 0 else -np.inf
        self.best_crossover = c["best_crossover"]
        self.readout.value = self._text()
        self._redraw()

    # ---- the readout -------------------------------------------------------------------------
    @staticmethod
    def _params(p) -> str:
        return ", ".join(f"{k} = {v:g}" for k, v in p.items())

    def _text(self) -> str:
        tau, n = self.tau, len(self.plants)
        if self.delay_margin > 0:
            dm = (f"delay margin of the nominal loop K·P0: {self.delay_margin:.3f} s"
                  + (f" (τ is {100 * tau / self.delay_margin:.0f} % of it)" if np.isfinite(self.delay_margin) else ""))
        else:
            dm = "the nominal loop is <b>unstable without delay</b>"
        box = (f"of the box: <b>{self.box_delay_margin:.3f} s</b> at {self._params(self.box_delay_margin_at)}"
               if self.box_delay_margin > 0 else "some plant of the box is unstable without delay")
        if self.unstable:
            bad = [self._params(p) for p, ok in zip(self.plants[:self.n_vertices], self.stable) if not ok]
            verdict = (f"<b style='color:crimson'>{self.unstable} of {n} closed loops unstable</b>"
                       + (f" (vertices: {'; '.join(bad)})" if bad else ""))
        else:
            verdict = f"<span style='color:green'>all {n} closed loops stable</span>"
        e = self.margin_excess_db
        margin = (f"<b style='color:crimson'>missed by {e:.2f} dB</b> at {self.margin_frequency:.3g} rad/s"
                  if e > 0 else f"met ({-e:.2f} dB to spare)")
        if self.unstable_vertices:
            margin += " (an unstable loop's |T| means nothing)"
        wd = self.frequencies
        bad = [f"{w:g} rad/s by {-c:.2f} dB" if np.isfinite(c) else f"{w:g} rad/s"
               for w, ok, c in zip(wd, self.met, self.clearance_db) if not ok]
        bounds = (f"<span style='color:green'>nominal loop meets all {wd.size} bounds</span>" if not bad else
                  f"<b style='color:crimson'>bounds violated</b> at {', '.join(bad)}")
        g = self.best_gain
        if not np.isfinite(g):
            best = "any gain on K keeps every vertex loop stable with |T| ≤ 1.3"
        elif g <= 0:
            best = "no gain on K makes every vertex loop stable"
        else:
            now = f"{self.crossover:.3g} rad/s" if self.crossover else "none"
            cross = f"{self.best_crossover:.3g} rad/s" if self.best_crossover else "none"
            best = (f"<b>best achievable crossover</b> for this controller shape: K × {g:.3g} "
                    f"({self.best_gain_db:+.1f} dB) keeps every vertex loop stable with |T| ≤ {self.M:g}; "
                    f"the nominal crossover is then <b>{cross}</b> (at K × 1: {now})")
        return (f"τ = {tau:.2f} s: {dm}; {box}.<br>{verdict}; margin |T| ≤ {self.M:g} over the vertex plants "
                f"({self.w_dense.size} frequencies): {margin}; {bounds}.<br>{best}.")
