"""Chapter 13 widget: a continuous design run digitally. Drag the sampling period T and see the
sampled problem's bounds in the w-plane, the loops of the box's vertex plants among them, the hybrid
step responses (the continuous plants with the hold), and the margin the sampling lag takes away."""
from __future__ import annotations

import control
import ipywidgets as widgets
import numpy as np

from .. import nichols, plotting, sampled
from ..cases import horowitz
from . import _layout
from ._base import Widget

__all__ = ["SamplingExplorer"]

PHASE_RANGE = (-360.0, 0.0)
MAG_RANGE = (-30.0, 50.0)
#: The step responses' span (s) and the hybrid simulation's points between two samples.
STEP_SECONDS, SUBSTEPS = 1.5, 4


class SamplingExplorer(Widget):
    """The continuous design ``K``, ``F`` of ``problem`` (default: the running example's) run by a computer
    every T seconds, through a zero-order hold, ``delay`` samples late, each read in the w-plane
    (:func:`qftedu.sampled.controller`).

    Controls: ``period`` (T in ms, log slider) and ``delay`` (whole samples). State after each update:
    ``T`` (s), ``problem_w`` (the sampled problem, :func:`qftedu.sampled.w_problem`), ``report`` (its
    validation on the box's vertices, edges and 20 random plants, real frequencies), ``margin_excess_db``,
    ``unstable`` (how many of those closed loops are unstable) and ``lag_deg`` (the hold and delay's phase
    lag ωT(d + 1/2), degrees, at the highest crossover of the vertex loops).
    """

    title = "A continuous design run digitally: the sampling period against the margin"

    def __init__(self, problem=None, K=None, F=None, T_ms: float = 1.0, delay: int = 1):
        self.problem = horowitz.problem if problem is None else problem
        self.K = horowitz.controller if K is None else K
        self.F = (horowitz.prefilter if problem is None else None) if F is None else F
        self.period = widgets.FloatLogSlider(value=T_ms, base=10, min=-1.3, max=1.3, step=0.02, description="T (ms)",
                                             readout_format=".3g", continuous_update=False, layout=_layout.slider())
        self.delay = widgets.Dropdown(options=[("no delay", 0), ("1 sample", 1), ("2 samples", 2)], value=delay,
                                      description="delay", layout=_layout.fit())
        self._cache = {}
        plant = self.problem.plant
        self._vertices = plant.vertices()
        self._continuous = [plant.tf(**{k: float(v[j]) for k, v in self._vertices.items()})
                            for j in range(len(next(iter(self._vertices.values()))))]
        axes = self._figure(_layout.figsize((9.6, 4.4), (1880, 700)), [["nichols", "nichols", "step"]])
        ax, axs = axes["nichols"], axes["step"]
        plotting.nichols_chart(ax, phase_range=PHASE_RANGE, mag_range_db=MAG_RANGE, labels=False)
        ax.set_title("w-plane: the sampled bounds and the vertex loops", fontsize=9)
        nan = np.array([np.nan])
        n_w = self.problem.frequencies.size
        self.bound_lines = [(plotting.NicholsLine(ax, nan, nan, color=f"C{i % 10}", lw=1.4),
                             plotting.NicholsLine(ax, nan, nan, color=f"C{i % 10}", lw=1.4, ls="--")) for i in range(n_w)]
        self.loop_lines = [plotting.NicholsLine(ax, nan, nan, color="k", lw=1.0 + (j == 0), alpha=0.8)
                           for j in range(len(self._continuous))]
        self.marks = ax.scatter(np.full(n_w, np.nan), np.full(n_w, np.nan), s=26, c=[f"C{i % 10}" for i in range(n_w)],
                                zorder=7, label="nominal at the design frequencies")
        self.ax = ax
        t = np.linspace(0, STEP_SECONDS, 300)
        if self.problem.tracking is not None:
            for B in self.problem.tracking:
                axs.plot(t, control.step_response(B, T=t).outputs, "k--", lw=1)
        self.step_lines = [axs.plot(nan, nan, lw=1.2)[0] for _ in self._continuous]
        axs.set(xlabel="t (s)", xlim=(0, STEP_SECONDS), ylim=(-0.1, 1.6))
        axs.set_title("hybrid step responses (vertex plants)", fontsize=9)
        self.ax_step = axs
        self._animate(*[ln for pair in self.bound_lines for b in pair for ln in b.lines],
                      *[ln for lp in self.loop_lines for ln in lp.lines], self.marks, *self.step_lines)
        self._finish([self.period, self.delay])

    def _computed(self, T: float, d: int) -> dict:
        """Everything an update shows at (T, d), computed once: a revisited period is drawn at once."""
        key = (T, d)
        if key in self._cache:
            return self._cache[key]
        # the bounds shown: at the design frequencies (validation checks the margin up to π/T itself)
        wp = sampled.w_problem(self.problem, T, delay=d, margin_to_nyquist=False)
        B = wp.bounds
        edges = [B.edges(int(i), MAG_RANGE) for i in np.searchsorted(B.w, wp.frequencies)]
        Kz = sampled.controller(self.K, T)
        Fz = None if self.F is None else sampled.controller(self.F, T)
        K_w = self.K               # the w-plane controller: K(e^{jωT}) = K(jν)
        omega = np.geomspace(self.problem.frequencies.min() / 10, 0.999 * np.pi / T, 500)
        nu = sampled.w_frequency(omega, T)
        loops, crossover = [], 0.0
        for j in range(len(self._continuous)):
            p = {k: float(v[j]) for k, v in self._vertices.items()}
            ph, mag = nichols.nichols_coordinates(K_w * wp.plant.tf(**p), nu)
            loops.append((ph, mag))
            above = np.flatnonzero(mag >= 0)
            if above.size and above[-1] + 1 < omega.size:
                crossover = max(crossover, float(omega[above[-1]]))
        ph0, mag0 = nichols.nichols_coordinates(K_w * wp.nominal, wp.frequencies)   # the nominal at the design frequencies
        ref = sampled.step_reference(T, int(np.ceil(STEP_SECONDS / T)), Fz)
        steps = [sampled.hybrid_response(G, Kz, T, ref, delay=d, substeps=SUBSTEPS) for G in self._continuous]
        report = sampled.validate(wp, Kz, Fz, n_random=20, points=300)
        if len(self._cache) > 64:
            self._cache.clear()
        self._cache[key] = dict(problem_w=wp, edges=edges, loops=loops, marks=np.c_[ph0, mag0],
                                steps=steps, report=report, crossover=crossover)
        return self._cache[key]

    def update(self):
        T, d = self.period.value * 1e-3, int(self.delay.value)
        self.T = T
        c = self._computed(T, d)
        self.problem_w, self.report = c["problem_w"], c["report"]
        for (a, b), (above, below) in zip(c["edges"], self.bound_lines):
            above.set_data(*a)
            below.set_data(*b)
        for (ph, mag), line in zip(c["loops"], self.loop_lines):
            line.set_data(ph, mag)
        self.marks.set_offsets(c["marks"])
        for (t, y), line in zip(c["steps"], self.step_lines):
            line.set_data(t, np.clip(y, -10, 10))
        crossover = c["crossover"]
        self.margin_excess_db = self.report.excess("margin |T|") if self.problem.margin is not None else None
        self.unstable = len(self.report.unstable)
        self.lag_deg = float(np.degrees(crossover * T * (d + 0.5)))
        verdict = ("<b>every closed loop stable</b>" if not self.unstable
                   else f"<b>{self.unstable} of {self.report.n_plants} closed loops unstable</b>")
        margin = ""
        if self.margin_excess_db is not None:
            w_m = [r[2] for r in self.report.rows if r[0] == "margin |T|"][0]
            margin = (f"margin |T| ≤ {float(np.min(self.problem.margin)):g}: "
                      + (f"<b>missed by {self.margin_excess_db:.2f} dB</b> at {w_m:.0f} rad/s"
                         if self.margin_excess_db > self.report.tol_db else f"met ({-self.margin_excess_db:.2f} dB to spare)"))
        self.readout.value = (f"T = {T * 1e3:.3g} ms: Nyquist frequency {np.pi / T:.0f} rad/s. "
                              f"Highest vertex crossover {crossover:.0f} rad/s, where the hold and delay lag by "
                              f"ωT(d + ½) = {self.lag_deg:.1f}°. {margin}; {verdict} "
                              f"({self.report.n_plants} plants checked).")
        self._redraw()
