"""Chapter 07 widget: loop shaping by linear programming, with the LP's phase windows, its
realisability limit and its objective under the student's hands (thesis §5.1–5.3).

The LP (:class:`qftedu.shaping.LPModel`) is built once for a problem, with the U-contour added at
ten frequencies above the bounds as :func:`~qftedu.shaping.linear_program` does; the widget starts
from a converged :class:`~qftedu.shaping.LPDesign` (computed once and cached, or given) and then
solves one LP on every change: the windows are centred where the student puts them, the loop's
reference gains (which side of each band it is on) are the starting design's until **re-centre**
moves them, with the windows, to the current LP loop (one step of the sequential LP).

Left: the LP's controller gain curve |K| (dB) on its grid, beside the starting design's and, after
**realise**, the rational fit. Right: the Nichols chart with every bound in grey, the selected
frequency's bound in colour, its phase window (shaded) and the safe-side lines that stand for the
bound inside it (:func:`~qftedu.shaping.lp.linearise`), and the LP's nominal loop with a dot at
every bound frequency (green: met by the LP, red: needing slack).
"""
from __future__ import annotations

from functools import lru_cache

import ipywidgets as widgets
import numpy as np
from matplotlib.patches import Rectangle

from .. import stability
from ..nichols import nichols_coordinates
from ..shaping import lp
from ..shaping.realise import fit_minimum_phase
from ..systems import frequency_response
from . import _layout
from ._base import Widget, set_limits

__all__ = ["LPShaper", "lp_bounds"]

_GREEN, _RED = (0.2, 0.7, 0.3, 1.0), (0.85, 0.15, 0.15, 1.0)


def lp_bounds(problem, grid=None):
    """The bounds the LP of :func:`~qftedu.shaping.linear_program` works with: the problem's
    bounds and, when it has a U-contour, that contour at ten frequencies between 1.5× the highest
    bound frequency and the top of the grid ÷ 1.5."""
    return lp.with_u_contour(problem.bounds, problem.u_contour, grid)


@lru_cache(maxsize=4)
def _converged(problem):
    """The converged LP design of ``problem`` with :func:`linear_program`'s defaults (cached: it
    takes about ten seconds)."""
    return lp.linear_program(problem.bounds, problem.nominal, u_contour=problem.u_contour, full_output=True)


#: The readout's first line while a drag waits for the LP (see LPShaper.preview).
_SOLVING = "<i>the LP is solved when the slider rests…</i><br>"


class LPShaper(Widget):
    """Move the LP's phase windows or its objective; the optimal gain curve, its realisation and the
    Nichols chart follow.

    Parameters
    ----------
    problem : qftedu.Problem, optional
        Default: the Bryant–Halikias problem, :data:`qftedu.cases.bryant_halikias.problem`.
    design : LPDesign, optional
        A converged design of ``problem`` (from ``linear_program(..., full_output=True)`` with the
        default grid, type 0 and relative degree 1) whose loop centres the first windows; computed
        (about 10 s) and cached when not given.
    window_deg : the windows' starting width (degrees), each centred on the loop's phase: 20° is
        ±10°, as in :func:`~qftedu.shaping.linear_program` (its ``window_deg``).
    clearance : (dB, degrees) kept between the LP loop and the bounds (as in ``linear_program``).
    corner_decades : the starting realisability limit (slope changes of 20 dB/decade per so many
        decades).

    Controls: ``frequency`` (dropdown: the bound frequency whose window is edited), ``centre``
    (that window's centre, degrees), ``width`` (every window's width, degrees), ``corner``
    (``corner_decades``; rebuilds the LP's realisability rows), ``weight`` (λ: the objective becomes
    the high-frequency gain minus λ times the mean controller gain, in dB, below the lowest bound
    frequency: a reward for low-frequency gain), and the buttons ``recentre`` (windows and reference
    gains moved to the current LP loop), ``reset`` (back to the starting design) and
    ``realise_button`` (a rational minimum-phase K fitted to the LP's curve).

    State after each update: ``windows`` (requested, degrees, one row per bound frequency),
    ``solution`` (the :class:`~qftedu.shaping.LPSolution`), ``high_frequency_gain`` (linear),
    ``objective_db``, ``infeasible`` (indices of bound frequencies needing slack), ``lines`` (the
    selected bound's ``linearise`` output); after **realise**: ``fit``, ``K``, ``realised_met``
    (bools per bound frequency) and ``realised_stable``. A change of the LP clears the realisation.
    """

    title = "LP loop shaper: phase windows, realisability and objective → the optimal gain curve"
    #: An LP takes about 0.1-0.3 s: a drag shows the requested window at once (:meth:`preview`) and
    #: solves when the slider has rested this long (s).
    settle = 0.15

    def __init__(self, problem=None, design=None, window_deg: float = 20.0, clearance=(0.2, 3.0),
                 corner_decades: float = 0.3, slope_max_db: float = 40.0, max_order: int = 12):
        if problem is None:
            from ..cases import bryant_halikias

            problem = bryant_halikias.problem
        self.problem = problem
        self.design = _converged(problem) if design is None else design
        start = self.design.solution
        self.grid = np.asarray(start.grid, dtype=float)
        self.bounds = lp_bounds(problem)
        nw = self.bounds.w.size
        if start.loop_deg.shape != (nw,):
            raise ValueError(f"the design has {start.loop_deg.size} bound frequencies, the problem's LP has {nw}: "
                             "give a design of this problem made by linear_program with its default grid")
        self.top = float(problem.bounds.w.max())
        self.slope_max_db, self.max_order = float(slope_max_db), int(max_order)
        self.t, self.r = 0, 1
        self.offsets = np.full(nw, float(clearance[0]))
        self.dilation = np.full(nw, float(clearance[1]))
        self._start = (start.loop_deg.copy(), start.loop_db.copy())
        self.centres, self.m_ref = self._start[0].copy(), self._start[1].copy()
        self._models = {}
        self._key = None
        self.fit = self.K = None
        self.realised_met = self.realised_stable = None
        P0 = problem.nominal
        self._P0_grid_deg, self._P0_grid_db = nichols_coordinates(P0, self.grid)
        self._low = self.grid <= self.bounds.w.min()          # where the low-frequency reward acts
        self._w_dense = np.geomspace(self.grid[0], self.grid[-1], 1200)

        # what each bound frequency is
        design_w, margin_w = problem.frequencies, problem.margin_frequencies
        def kind(w):
            if np.any(np.isclose(design_w, w, rtol=1e-9)):
                return "design"
            if np.any(np.isclose(margin_w, w, rtol=1e-9)):
                return "margin"
            return "U-contour"
        self.kinds = [kind(w) for w in self.bounds.w]

        # controls
        first = int(np.argmin(np.abs(np.log(self.bounds.w / 61.58))))   # a design frequency with a floor in play
        self.frequency = widgets.Dropdown(options=[(f"{w:.4g} rad/s ({k})", i) for i, (w, k) in
                                                   enumerate(zip(self.bounds.w, self.kinds))],
                                          value=first, description="bound at", layout=_layout.fit())
        self.centre = widgets.FloatSlider(value=float(np.round(self.centres[first] * 2) / 2), min=-360.0, max=0.0,
                                          step=0.5, description="centre (°)", readout_format=".1f",
                                          layout=_layout.slider())
        self.width = widgets.FloatSlider(value=float(window_deg), min=2.0, max=80.0, step=1.0,
                                         description="width (°)", readout_format=".0f",
                                         layout=_layout.slider(),
                                         style={"description_width": "90px"})
        self.corner = widgets.FloatSlider(value=float(corner_decades), min=0.05, max=1.0, step=0.05,
                                          description="corner (dec)", readout_format=".2f",
                                          layout=_layout.slider(),
                                          style={"description_width": "90px"})
        self.weight = widgets.FloatSlider(value=0.0, min=0.0, max=3.0, step=0.05, description="LF reward λ",
                                          readout_format=".2f",
                                          layout=_layout.slider(), style={"description_width": "90px"})
        self.recentre = widgets.Button(description="re-centre", tooltip="windows and reference gains to the LP loop",
                                       layout=widgets.Layout(width="90px"))
        self.reset = widgets.Button(description="reset", layout=widgets.Layout(width="70px"))
        self.realise_button = widgets.Button(description="realise", button_style="info",
                                             tooltip="fit a rational minimum-phase K to the LP curve",
                                             layout=widgets.Layout(width="80px"))
        self.zoom = widgets.Checkbox(value=False, description="zoom on the window", indent=False,
                                     layout=_layout.fit())
        self._quiet = False
        self.frequency.observe(lambda c: self._select(), names="value")
        self.centre.observe(lambda c: self._move_centre(c["new"]), names="value")
        self.recentre.on_click(lambda b: self._recentre())
        self.reset.on_click(lambda b: self._reset())
        self.realise_button.on_click(lambda b: self.realise())

        # figure
        axes = self._figure((9.6, 4.6), [["bode", "nichols"]])
        self.ax_bode, self.ax_nichols = ax, an = axes["bode"], axes["nichols"]
        nan = np.array([np.nan])
        ax.semilogx(self.grid, start.gain_db, color="0.7", lw=3, label="starting LP curve")
        self.gain_line, = ax.semilogx(self.grid, start.gain_db, color="C0", lw=1.6, label="LP |K| now")
        self.fit_line, = ax.semilogx(nan, nan, color="C1", lw=1.3, ls="--", label="realised K")
        self.freq_line = ax.axvline(self.bounds.w[first], color="C3", lw=0.8, ls=":")
        ax.axvspan(self.grid[0], self.bounds.w.min(), color="0.92", zorder=0)
        ax.set(xlabel="ω (rad/s)", ylabel="|K(jω)| (dB)", title="controller gain",
               xlim=(self.grid[0], self.grid[-1]), ylim=(-80, 60))
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="lower left", fontsize=7)

        from .. import plotting

        plotting.nichols_chart(an, phase_range=(-360, 0), mag_range_db=(-60, 70), labels=False)
        ph, mg = [], []
        for i in range(nw):                      # every bound in one grey artist
            for e in self.bounds.edges(i, (-60.0, 70.0)):
                ph += [e[0], [np.nan]]
                mg += [e[1], [np.nan]]
        an.plot(np.concatenate(ph), np.concatenate(mg), color="0.82", lw=0.6, zorder=1)
        self.window_patch = Rectangle((0, 0), 0, 1, transform=an.get_xaxis_transform(), color="C1", alpha=0.18,
                                      lw=0, zorder=1)
        an.add_patch(self.window_patch)
        self.request_patch = Rectangle((0, 0), 0, 1, transform=an.get_xaxis_transform(), fill=False, ec="C1",
                                       ls=":", lw=1.0, zorder=1)
        an.add_patch(self.request_patch)
        self.bound_above, = an.plot(nan, nan, color="C3", lw=1.6, label="bound: stay above")
        self.bound_below, = an.plot(nan, nan, color="C3", lw=1.6, ls="--", label="stay below")
        self.floor_lines, = an.plot(nan, nan, color="k", lw=1.2, label="safe-side lines")
        self.ceiling_lines, = an.plot(nan, nan, color="k", lw=1.2, ls="--")
        self.loop_line, = an.plot(nan, nan, color="C0", lw=1.6, label="LP loop")
        self.fit_loop, = an.plot(nan, nan, color="C1", lw=1.2, ls="--")
        self.dots = an.scatter(np.zeros(nw), np.zeros(nw), s=14, zorder=6, edgecolors="none")
        self.selected_dot, = an.plot(nan, nan, "o", ms=9, mfc="none", mec="k", mew=1.4, zorder=7)
        an.set(xlim=(-360, -60), ylim=(-60, 70), xlabel="phase (deg)", ylabel="magnitude (dB)",
               title="nominal loop and the selected bound")
        an.legend(loc="lower left", fontsize=7)
        self._animate(self.gain_line, self.fit_line, self.freq_line, self.window_patch, self.request_patch,
                      self.bound_above, self.bound_below, self.floor_lines, self.ceiling_lines, self.loop_line,
                      self.fit_loop, self.dots, self.selected_dot)
        self._finish([widgets.HBox([self.frequency, self.centre, self.recentre, self.reset, self.realise_button],
                                   layout=_layout.row()),
                      widgets.HBox([self.width, self.corner, self.weight, self.zoom], layout=_layout.row())],
                     watch=[self.width, self.corner, self.weight, self.zoom])

    # ---- state changes -------------------------------------------------------------------------
    @property
    def selected(self) -> int:
        """Index of the bound frequency whose window the sliders edit."""
        return int(self.frequency.value)

    def _select(self):
        if self._quiet:
            return
        self._quiet = True
        self.centre.value = float(np.clip(np.round(self.centres[self.selected] * 2) / 2, -360.0, 0.0))
        self._quiet = False
        self.update()

    def _move_centre(self, value):
        if self._quiet:
            return
        self.centres[self.selected] = float(value)
        self._changed(self.centre)

    def preview(self):
        """During a drag: the requested window moves at once; the LP is solved when the slider rests."""
        a, b = self.windows[self.selected]
        self.request_patch.set_x(a)
        self.request_patch.set_width(b - a)
        if not self.readout.value.startswith(_SOLVING):
            self.readout.value = _SOLVING + self.readout.value
        self._redraw()

    def _recentre(self):
        self.centres, self.m_ref = self.solution.loop_deg.copy(), self.solution.loop_db.copy()
        self._select()

    def _reset(self):
        self.centres, self.m_ref = self._start[0].copy(), self._start[1].copy()
        self._select()

    def model(self, corner_decades=None) -> lp.LPModel:
        """The LP for ``corner_decades`` (default the slider's), built once per value."""
        cd = round(float(self.corner.value if corner_decades is None else corner_decades), 6)
        if cd not in self._models:
            self._models[cd] = lp.LPModel(self.bounds, self.problem.nominal, self.grid, self.t, self.r,
                                          self.slope_max_db, cd, tail_high=self.top)
        return self._models[cd]

    @property
    def weights(self):
        """The objective's weights on the grid's log-gains: the top of the grid (the high-frequency
        gain) minus λ × the mean gain below the lowest bound frequency (None when λ = 0)."""
        lam = float(self.weight.value)
        if lam == 0:
            return None
        c = np.zeros(self.grid.size)
        c[-1] = 1.0
        c[self._low] -= lam / self._low.sum()
        return c

    @property
    def windows(self) -> np.ndarray:
        h = 0.5 * float(self.width.value)      # the window is centred: ± half its width
        return np.stack([self.centres - h, self.centres + h], axis=1)

    # ---- the LP --------------------------------------------------------------------------------
    def _solve(self):
        windows, weights = self.windows, self.weights
        key = (windows.tobytes(), self.m_ref.tobytes(), round(float(self.corner.value), 6), float(self.weight.value))
        if key == self._key:
            return
        self.solution = self.model().solve(windows, self.m_ref, self.centres, self.offsets, weights,
                                           dilation_deg=self.dilation)
        self._key = key
        self.fit = self.K = None
        self.realised_met = self.realised_stable = None

    @property
    def high_frequency_gain(self) -> float:
        """The LP's objective as k in K(s) ≈ k/s (linear)."""
        return self.solution.high_frequency_gain

    @property
    def objective_db(self) -> float:
        return self.solution.objective_db

    @property
    def infeasible(self) -> np.ndarray:
        """Indices of the bound frequencies whose constraints needed slack."""
        return np.flatnonzero(self.solution.slack_db > 1e-6)

    def update(self):
        self._solve()
        sol, i = self.solution, self.selected
        self.gain_line.set_data(self.grid, sol.gain_db)
        self.loop_line.set_data(self._P0_grid_deg + sol.controller_phase_deg, self._P0_grid_db + sol.gain_db)
        self.dots.set_offsets(np.c_[sol.loop_deg, sol.loop_db])
        self.dots.set_facecolors(np.where((sol.slack_db > 1e-6)[:, None], [_RED], [_GREEN]))
        self.selected_dot.set_data([sol.loop_deg[i]], [sol.loop_db[i]])
        self.freq_line.set_xdata([self.bounds.w[i]] * 2)
        above, below = self.bounds.edges(i, (-60.0, 70.0))
        self.bound_above.set_data(*above)
        self.bound_below.set_data(*below)
        a, b = self.windows[i]
        self.request_patch.set_x(a)
        self.request_patch.set_width(b - a)
        p_lo, p_hi = sol.windows[i]
        self.window_patch.set_x(p_lo)
        self.window_patch.set_width(p_hi - p_lo)
        self.lines = lp.linearise(self.bounds, i, (a, b), self.m_ref[i], self.centres[i], self.offsets[i],
                                  self.dilation[i])
        for artist, k in ((self.floor_lines, 2), (self.ceiling_lines, 3)):
            xs, ys = [], []
            if self.lines is not None:
                x = np.array([self.lines[0], self.lines[1]])
                for slope, icpt in self.lines[k]:
                    xs += [x, [np.nan]]
                    ys += [slope * x + icpt, [np.nan]]
            artist.set_data(np.concatenate(xs) if xs else [np.nan], np.concatenate(ys) if ys else [np.nan])
        if self.zoom.value:
            x0 = 5 * np.floor((a - 25) / 5)
            xlim, ylim, ticks = (x0, b + 25), (sol.loop_db[i] - 20, sol.loop_db[i] + 20), np.arange(x0, b + 25, 10)
        else:
            xlim, ylim, ticks = (-360, -60), (-60, 70), np.arange(-360, -59, 45)
        set_limits(self.ax_nichols, xlim, ylim)
        if not np.array_equal(self.ax_nichols.get_xticks(), ticks):
            self.ax_nichols.set_xticks(ticks)
        self._draw_realisation()
        self._write_readout()
        self._redraw()

    # ---- realisation ---------------------------------------------------------------------------
    def realise(self):
        """Fit a rational, stable, minimum-phase K to the current LP curve, as
        :func:`~qftedu.shaping.linear_program` does (the grid, and ten times as heavily the bound
        frequencies, over a decade beyond the bounds), and check it against every bound."""
        sol, w = self.solution, self.bounds.w
        model = self.model()
        wf = np.concatenate([self.grid, w])
        order = np.argsort(wf)
        gf = np.concatenate([sol.gain_db, sol.loop_db - model.P_db])[order]
        pf = np.concatenate([sol.controller_phase_deg, sol.loop_deg - model.P_deg])[order]
        wt = np.concatenate([np.ones(self.grid.size), np.full(w.size, 10.0)])[order]
        self.fit = fit_minimum_phase(wf[order], gf, pf, self.r, self.t, max_order=self.max_order,
                                     fit_range=(w.min() / 10, self.top * 10), weights=wt)
        self.K = self.fit.K
        L = self.K * self.problem.nominal
        self.realised_met = self.bounds.satisfied(frequency_response(L, w))
        self.realised_stable = bool(stability.is_stable(L))
        self._draw_realisation()
        self._write_readout()
        self._redraw()

    def _draw_realisation(self):
        if self.K is None:
            nan = [np.nan]
            self.fit_line.set_data(nan, nan)
            self.fit_loop.set_data(nan, nan)
            return
        self.fit_line.set_data(self.grid, 20 * np.log10(np.abs(frequency_response(self.K, self.grid))))
        ph, mg = nichols_coordinates(self.K * self.problem.nominal, self._w_dense)
        self.fit_loop.set_data(ph, mg)

    @property
    def realised_high_frequency_gain(self):
        """lim s·K(s) of the realised K (None before **realise**)."""
        if self.K is None:
            return None
        num, den = self.K.num[0][0], self.K.den[0][0]
        return float(num[0] / den[0])

    # ---- readout -------------------------------------------------------------------------------
    def _write_readout(self):
        sol, i, w = self.solution, self.selected, self.bounds.w
        parts = [f"<b>objective</b>: high-frequency gain k = {self.high_frequency_gain:.4g} "
                 f"({self.objective_db:.2f} dB)"]
        if self.weight.value:
            parts[0] += (f"; mean gain below {w.min():g} rad/s {np.mean(sol.gain_db[self._low]):.1f} dB "
                         f"(rewarded with λ = {self.weight.value:g})")
        bad = self.infeasible
        if bad.size:
            worst = bad[np.argsort(-sol.slack_db[bad])]
            msgs = [f"bound at {w[j]:.3g} rad/s needs {sol.slack_db[j]:.2g} dB of slack" for j in worst[:4]]
            more = f" (and {bad.size - 4} more)" if bad.size > 4 else ""
            parts.append("<span style='color:crimson'><b>infeasible</b>: " + "; ".join(msgs) + more + "</span>")
        else:
            parts.append("<span style='color:green'>every linearised bound met (no slack)</span>")
        a, b = self.windows[i]
        p_lo, p_hi = sol.windows[i]
        cut = "" if (abs(p_lo - a) < 1 and abs(p_hi - b) < 1) else " (cut where the bound closes)"
        parts.append(f"window at {w[i]:.4g} rad/s: asked [{a:.1f}°, {b:.1f}°], used [{p_lo:.1f}°, {p_hi:.1f}°]{cut}; "
                     f"LP loop there {sol.loop_deg[i]:.1f}°, {sol.loop_db[i]:.1f} dB")
        if self.fit is None:
            parts.append("press <i>realise</i> to fit a rational K to this curve")
        else:
            met = int(self.realised_met.sum())
            colour = "green" if met == w.size and self.realised_stable else "crimson"
            parts.append(f"<span style='color:{colour}'>realised K: order {self.fit.order}, worst gain error "
                         f"{self.fit.max_error_db:.2f} dB ({self.fit.max_error_deg:.1f}°); meets {met} of {w.size} "
                         f"bounds; nominal closed loop {'stable' if self.realised_stable else 'UNSTABLE'}; "
                         f"K(s) → {self.realised_high_frequency_gain:.4g}/s</span>")
        self.readout.value = "<br>".join(parts)
