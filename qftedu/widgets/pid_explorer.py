"""Chapter 08 widget: the feasible region of a PID in its parameter plane, frequency by frequency,
with the optimum of :func:`qftedu.shaping.fixed_structure` marked.

At a fixed derivative gain k_d (the asymptotic gain, the cost), the left view is the (k_p, k_i)
plane on log axes. For every bound frequency ω the PID's nominal loop
L0 = (k_p + j(k_d ω − k_i/ω))·P0(jω) is evaluated on an n × n grid of the plane at once, and each
point is looked up in that frequency's forbidden bands (:meth:`BoundSet.forbidden_at`, at the
nearest grid phase). The boundary of the set where one frequency's bound is met is drawn in that
frequency's colour; the set where every bound is met, the U-contour is respected above the bounds
and the nominal closed loop is stable is shaded green. Lower k_d and the green set shrinks to the
optimum's star; raise it and it grows. The right view is the current controller's nominal loop on
the Nichols chart with the bounds of the design frequencies and the U-contour.

Only a change of k_d recomputes the grid; moving (k_p, k_i) (sliders or a click in the plane)
re-evaluates one loop.
"""
from __future__ import annotations

import ipywidgets as widgets
import numpy as np
from matplotlib.colors import to_rgba
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullFormatter

from .. import plotting
from ..shaping import fixed as _fixed
from ..systems import as_siso, closed_loop_poles
from . import _layout
from ._base import Widget, same_number

__all__ = ["PIDExplorer"]

FEASIBLE_RGBA = (0.17, 0.63, 0.17, 0.40)
MARGIN_COLOR, U_COLOR, STABILITY_COLOR = "0.45", "k", "m"


class PIDExplorer(Widget):
    """The (k_p, k_i) plane of a PID k_p + k_i/s + k_d s at a fixed k_d, with where each bound is met.

    Parameters
    ----------
    problem : qftedu.Problem, optional
        Default: the Zolotas–Halikias problem, :data:`qftedu.cases.zolotas_halikias.problem` (bounds at
        its six design frequencies and the margin at 41 more).
    result : FixedStructureResult, optional
        The PID optimum to mark (default: :func:`~qftedu.shaping.fixed_structure` of ``problem``'s
        bounds with its U-contour, the phases prescribed at the lowest, middle and highest design
        frequency, or at ``phase_frequencies``).
    kd, kp, ki : starting controller (default: the optimum's k_p and k_i, and 1.1 × its k_d, so that
        the feasible set is visible).
    presets : dict name → (k_p, k_i, k_d), offered in the ``go_to`` dropdown (the optimum is always
        there).
    n : the grid is n × n points of the plane.
    kp_range, ki_range : the plane's extent (default: the optimum's k_p over × and ÷ 5, its k_i × and
        ÷ 100).

    Controls: ``kd`` (log slider), ``kp``, ``ki`` (log sliders; a click in the plane sets both),
    ``show_group`` (Dropdown: ``"all"`` for every boundary, or one group — a design frequency (its index
    into ``problem.frequencies``), ``"margin"`` (the margin-only frequencies together),
    ``"u-contour"``, ``"stability"`` — whose violated part is then shaded), ``go_to`` (presets).
    State after each update: ``K`` (TransferFunction), ``L0`` (the nominal loop at the bound
    frequencies), ``met`` (exact :meth:`BoundSet.satisfied` per bound frequency), ``clearance_db``
    (per bound frequency, dB), ``u_contour_ok``, ``stable`` (nominal closed loop), ``feasible`` (all
    of them), ``violations`` (list of (ω rad/s, dB by which the bound is violated)); and of the grid at
    the current k_d: ``met_grid`` (bound frequencies × n × n, bool, nearest grid phase),
    ``u_grid``, ``stable_grid`` and ``feasible_grid`` (n × n).
    """

    title = "PID explorer: where each bound is met in the (k_p, k_i) plane, at a fixed k_d"

    def __init__(self, problem=None, result=None, kd=None, kp=None, ki=None, presets=None, n=80,
                 kp_range=None, ki_range=None, phase_frequencies=None):
        if problem is None:
            from ..cases import zolotas_halikias

            problem = zolotas_halikias.problem
        self.problem = problem
        self.bounds = problem.bounds
        self.u = problem.u_contour
        wd = problem.frequencies
        if result is None:
            if phase_frequencies is None:
                phase_frequencies = wd[np.unique(np.linspace(0, wd.size - 1, 3).round().astype(int))]
            result = _fixed.fixed_structure(self.bounds, problem.nominal, "pid", u_contour=self.u,
                                            phase_frequencies=phase_frequencies)
        if result.structure.name != "pid":
            raise ValueError(f"PIDExplorer needs a PID result, got a {result.structure.name}")
        self.result = result
        self.optimum = dict(result.params)
        kp0, ki0, kd0 = self.optimum["kp"], self.optimum["ki"], self.optimum["kd"]
        kp_range = (kp0 / 5, kp0 * 5) if kp_range is None else tuple(map(float, kp_range))
        ki_range = (ki0 / 100, ki0 * 100) if ki_range is None else tuple(map(float, ki_range))
        if not (0 < kp_range[0] < kp_range[1] and 0 < ki_range[0] < ki_range[1]):
            raise ValueError(f"kp_range and ki_range must be increasing positive pairs, got {kp_range}, {ki_range}")
        self.n = int(n)

        # what never changes: the grid, the plant at the bound (and U-contour) frequencies, the groups
        self.kp_grid = np.geomspace(*kp_range, self.n)
        self.ki_grid = np.geomspace(*ki_range, self.n)
        KP, KI = np.meshgrid(self.kp_grid, self.ki_grid)       # rows: k_i, columns: k_p
        self._kp_flat, self._ki_flat = KP.ravel(), KI.ravel()
        self.w = self.bounds.w
        top = self.w.max()
        self.w_u = np.geomspace(2 * top, 1e6 * top, 31) if self.u is not None else np.zeros(0)
        self._u_bounds = _fixed.u_contour_at(self.u, self.w_u) if self.u is not None else None
        w_all = np.concatenate([self.w, self.w_u])
        self._w_all = w_all
        self._P0_all = problem.nominal_response(w_all)
        self._P0r = as_siso(problem.nominal, "nominal")
        self.design = np.array([np.any(np.isclose(x, wd, rtol=1e-9)) for x in self.w])
        self._design_index = np.flatnonzero(self.design)          # bound rows of the design frequencies
        wd = self.w[self._design_index]                           # the design frequencies that have bounds
        self.w_dense = np.unique(np.concatenate([np.geomspace(self.w.min() / 10, top * 1e3, 600), self.w]))
        self._P0_dense = problem.nominal_response(self.w_dense)
        self._dense_u = self.w_dense > top
        self._grid_kd = None
        self._shown = None
        self._contours = []
        self._hold = False
        self.presets = {"optimum": (kp0, ki0, kd0)}
        self.presets.update(presets or {})

        # controls
        kd = 1.1 * kd0 if kd is None else float(kd)
        kp = kp0 if kp is None else float(kp)
        ki = ki0 if ki is None else float(ki)
        self.kd = widgets.FloatLogSlider(value=kd, base=10, min=np.log10(kd0 / 4), max=np.log10(kd0 * 4),
                                         step=None, description="k_d", readout_format=".4g", layout=_layout.slider())
        self.kp = widgets.FloatLogSlider(value=kp, base=10, min=np.log10(kp_range[0]), max=np.log10(kp_range[1]),
                                         step=None, description="k_p", readout_format=".4g", layout=_layout.slider())
        self.ki = widgets.FloatLogSlider(value=ki, base=10, min=np.log10(ki_range[0]), max=np.log10(ki_range[1]),
                                         step=None, description="k_i", readout_format=".4g", layout=_layout.slider())
        groups = [("all", "all")] + [(f"{wd[j]:g} rad/s", int(j)) for j in range(wd.size)]
        if (~self.design).any():
            groups.append((f"margin at {int((~self.design).sum())} more ω", "margin"))
        if self.u is not None:
            groups.append(("U-contour", "u-contour"))
        groups.append(("nominal stability", "stability"))
        self.show_group = widgets.Dropdown(options=groups, value="all", description="show",
                                           layout=_layout.fit())
        self.go_to = widgets.Dropdown(options=[("go to …", None)] + [(k, k) for k in self.presets],
                                      index=0, layout=_layout.fit())     # value None, showing "go to …"
        self.go_to.observe(lambda c: self._go_to(c["new"]), names="value")

        # figure
        axes = self._figure(_layout.figsize((9.6, 4.6), (1880, 710)), [["plane", "chart"]])
        ax, ax2 = self.ax_plane, self.ax_chart = axes["plane"], axes["chart"]
        kp_e, ki_e = _edges(self.kp_grid), _edges(self.ki_grid)
        self.shade = ax.pcolormesh(kp_e, ki_e, np.zeros((self.n, self.n, 4)), shading="flat", zorder=0)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(kp_e[0], kp_e[-1])
        ax.set_ylim(ki_e[0], ki_e[-1])
        ax.set_xlabel("k_p")
        ax.set_ylabel("k_i")
        self.star, = ax.plot([kp0], [ki0], marker="*", ms=14, color="gold", mec="k", ls="none", zorder=8)
        self.point, = ax.plot([kp], [ki], marker="o", ms=13, mfc="none", mew=2.2, ls="none", zorder=7)
        handles = [Patch(color=FEASIBLE_RGBA, label="every bound met")]
        handles += [Line2D([], [], color=self._color(j), lw=1.5, label=f"{wd[j]:g} rad/s") for j in range(wd.size)]
        if (~self.design).any():
            handles.append(Line2D([], [], color=MARGIN_COLOR, ls="--", lw=1.2, label="margin between"))
        if self.u is not None:
            handles.append(Line2D([], [], color=U_COLOR, ls=":", lw=1.4, label="U-contour"))
        handles.append(Line2D([], [], color=STABILITY_COLOR, ls="-.", lw=1.2, label="stability"))
        handles.append(Line2D([], [], marker="*", ms=11, color="gold", mec="k", ls="none",
                              label=f"optimum (k_d = {kd0:.4g})"))
        handles.append(Line2D([], [], marker="o", ms=9, mfc="none", mew=2, mec="tab:green", ls="none",
                              label="current (red: infeasible)"))
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.15), fontsize=7, ncol=4,
                  handlelength=1.6, columnspacing=1.0)
        for axis, grid in ((ax.xaxis, self.kp_grid), (ax.yaxis, self.ki_grid)):
            axis.set_major_locator(FixedLocator(_ticks(grid[0], grid[-1])))
            axis.set_major_formatter(FormatStrFormatter("%g"))
            axis.set_minor_formatter(NullFormatter())
        self.plane_title = ax.set_title("k_d\n", fontsize=9)      # two lines, for the layout

        plotting.nichols_chart(ax2, phase_range=(-270.0, -45.0), mag_range_db=(-40.0, 50.0), labels=False)
        self.bounds.at(self.design).plot(ax2, lw=1.0, label=False)
        if self.u is not None:
            self.u.plot(ax2, colors=["k"], label=False, lw=1.2)
        ph, mg = self._nichols(self._loop(self.w_dense, self._P0_dense, kp0, ki0, kd0))
        plotting.NicholsLine(ax2, ph, mg, color="0.6", lw=1.2, label="optimum")
        nan = np.array([np.nan])
        self.loop_line = plotting.NicholsLine(ax2, nan, nan, color="C0", lw=2.0, label="current")
        n_extra = int((~self.design).sum())
        self.extra_dots = ax2.scatter(np.zeros(n_extra), np.zeros(n_extra), s=10, zorder=5, lw=0)
        self.dots = ax2.scatter(np.zeros(wd.size), np.zeros(wd.size), s=36, zorder=6, edgecolors="k")
        self.dot_labels = [ax2.annotate(f"{x:g}", (0, 0), fontsize=7, xytext=(4, 3), textcoords="offset points")
                           for x in wd]
        ax2.legend(loc="lower right", fontsize=7)
        ax2.set_title("nominal loop K·P0; dots: design frequencies,\nsmall dots: margin-only frequencies (red: violated)",
                      fontsize=9)
        self.fig.canvas.mpl_connect("button_press_event", self._on_click)
        self._animate(self.point, *self.loop_line.lines, self.extra_dots, self.dots, *self.dot_labels)
        self._finish([self.kd, self.kp, self.ki, self.show_group, self.go_to],
                     watch=[self.kd, self.kp, self.ki, self.show_group])

    # ---- helpers -------------------------------------------------------------------------------
    @staticmethod
    def _color(j):
        return f"C{j % 10}"

    @staticmethod
    def _loop(w, P0w, kp, ki, kd):
        """L0 = (k_p + j(k_d ω − k_i/ω))·P0(jω); kp, ki broadcast against w (rows)."""
        w = np.asarray(w, dtype=float)
        return (kp + 1j * (kd * w - ki / w)) * P0w

    @staticmethod
    def _nichols(L):
        ph = np.degrees(np.unwrap(np.angle(L)))
        ph -= 360.0 * np.ceil(ph[0] / 360.0)        # start in (−360°, 0°]
        return ph, 20 * np.log10(np.abs(L))

    @property
    def clearance_db(self) -> np.ndarray:
        """The current loop's :meth:`~qftedu.bounds.BoundSet.clearance_db` at every bound frequency
        (dB), computed when first read after an update."""
        if self._clearance is None:
            self._clearance = self.bounds.clearance_db(self.L0)
        return self._clearance

    @property
    def K(self):
        """The current PID as a TransferFunction (k_d s² + k_p s + k_i)/s."""
        return _fixed.structure("pid").tf([self.kp.value, self.ki.value, self.kd.value])

    def _go_to(self, name):
        if name is None:
            return
        kp, ki, kd = self.presets[name]
        self._hold = True
        try:
            self.kd.value = float(np.clip(kd, 10 ** self.kd.min, 10 ** self.kd.max))
            self.kp.value = float(np.clip(kp, 10 ** self.kp.min, 10 ** self.kp.max))
            self.ki.value = float(np.clip(ki, 10 ** self.ki.min, 10 ** self.ki.max))
            self.go_to.value = None      # back to "go to …": a value None propagates as no selection,
            self.go_to.index = 0         # so the index is set after it
        finally:
            self._hold = False
        self.update()

    def _on_click(self, event):
        if event.inaxes is not self.ax_plane or event.xdata is None or event.ydata is None:
            return
        self._hold = True
        try:
            self.kp.value = float(np.clip(event.xdata, 10 ** self.kp.min, 10 ** self.kp.max))
            self.ki.value = float(np.clip(event.ydata, 10 ** self.ki.min, 10 ** self.ki.max))
        finally:
            self._hold = False
        self.update()

    # ---- the grid at one k_d ---------------------------------------------------------------------
    def _compute_grid(self, kd):
        """Every bound, the U-contour and nominal stability on the n × n grid at this k_d."""
        L = self._loop(self._w_all[:, None], self._P0_all[:, None], self._kp_flat[None, :],
                       self._ki_flat[None, :], kd)
        ph = np.angle(L, deg=True)
        mag = 20 * np.log10(np.abs(L))
        nb = self.w.size
        shape = (self.n, self.n)
        self.met_grid = np.stack([~self.bounds.forbidden_at(i, ph[i], mag[i]) for i in range(nb)]).reshape(nb, *shape)
        if self._u_bounds is not None:
            u_bad = np.zeros(self._kp_flat.size, dtype=bool)
            for i in range(self.w_u.size):
                u_bad |= self._u_bounds.forbidden_at(i, ph[nb + i], mag[nb + i])
            self.u_grid = ~u_bad.reshape(shape)
        else:
            self.u_grid = np.ones(shape, dtype=bool)
        X = np.stack([self._kp_flat, self._ki_flat, np.full(self._kp_flat.size, kd)], axis=1)
        self.stable_grid = _fixed.stable_parameters(_fixed.structure("pid"), X, self._P0r).reshape(shape)
        self.feasible_grid = self.met_grid.all(axis=0) & self.u_grid & self.stable_grid
        self._grid_kd = kd
        self._shown = None

    def _group_ok(self, group):
        if group == "margin":
            return self.met_grid[~self.design].all(axis=0)
        if group == "u-contour":
            return self.u_grid
        if group == "stability":
            return self.stable_grid
        return self.met_grid[self._design_index[group]]

    def _group_style(self, group):
        if group == "margin":
            return dict(colors=[MARGIN_COLOR], linestyles="--", linewidths=1.2)
        if group == "u-contour":
            return dict(colors=[U_COLOR], linestyles=":", linewidths=1.4)
        if group == "stability":
            return dict(colors=[STABILITY_COLOR], linestyles="-.", linewidths=1.2)
        return dict(colors=[self._color(group)], linestyles="-", linewidths=1.5)

    def _draw_grid(self):
        """Shading and boundary lines of the plane (on a k_d or ``show_group`` change only)."""
        for cs in self._contours:
            cs.remove()
        self._contours = []
        show = self.show_group.value
        rgba = np.zeros((self.n, self.n, 4))
        groups = (list(range(self._design_index.size))
                  + (["margin"] if (~self.design).any() else []) + (["u-contour"] if self.u is not None else [])
                  + ["stability"]) if show == "all" else [show]
        for g in groups:
            ok = self._group_ok(g)
            if show != "all":
                c = to_rgba(self._group_style(g)["colors"][0], 0.28)
                rgba[~ok] = c
            if ok.any() and (~ok).any():
                self._contours.append(self.ax_plane.contour(self.kp_grid, self.ki_grid, ok.astype(float),
                                                            levels=[0.5], zorder=3, **self._group_style(g)))
        rgba[self.feasible_grid] = FEASIBLE_RGBA
        self.shade.set_array(rgba)
        count = int(self.feasible_grid.sum())
        text = (f"k_d = {self._grid_kd:.4g}: {count} of {self.n * self.n} grid points meet everything" if count else
                f"k_d = {self._grid_kd:.4g}: no grid point meets everything")
        if show == "all":
            text += "\neach line: the edge of the set where one bound is met"
        else:
            ok = self._group_ok(show)
            name = dict((v, k) for k, v in self.show_group.options)[show]
            text += (f"\n{name}: met on the whole plane" if ok.all() else
                     f"\n{name}: violated on {100 * (1 - ok.mean()):.0f} % of the plane (shaded)")
        self.plane_title.set_text(text)
        self._shown = show

    # ---- the current controller ------------------------------------------------------------------
    def update(self):
        if self._hold:
            return
        kp, ki, kd = self.kp.value, self.ki.value, self.kd.value
        # a new k_d means a new plane; a k_d the browser rounded in its last place (a log slider's
        # value sent back as a power of ten when its page opens) is the same k_d
        new_kd = self._grid_kd is None or not same_number(kd, self._grid_kd)
        plane = new_kd or self._shown != self.show_group.value   # the shaded plane changes
        if new_kd:
            self._compute_grid(kd)
        if self._shown != self.show_group.value:
            self._draw_grid()
        self.point.set_data([kp], [ki])
        L0 = self.L0 = self._loop(self.w, self._P0_all[: self.w.size], kp, ki, kd)
        self.met = self.bounds.satisfied(L0)
        self._clearance = None
        L_dense = self._loop(self.w_dense, self._P0_dense, kp, ki, kd)
        if self.u is not None:
            L_u = self._loop(self.w_u, self._P0_all[self.w.size:], kp, ki, kd)
            self.u_contour_ok = bool(self.u.satisfied(np.concatenate([L_u, L_dense[self._dense_u]])[None, :]).all())
        else:
            self.u_contour_ok = True
        self.stable = bool(np.all(closed_loop_poles(self.K * self.problem.nominal).real < 0))
        self.feasible = bool(self.met.all() and self.u_contour_ok and self.stable)
        # by how much each violated bound is violated (the clearances of the violated rows only:
        # a clearance off the phase grid computes the bands at that phase, about 1 ms a frequency)
        bad = ~self.met
        depth = self.bounds.at(bad).clearance_db(L0[bad]) if bad.any() else np.zeros(0)
        self.violations = [(float(w), float(max(-c, 0.0))) for w, c in zip(self.w[bad], depth)]
        self.violations.sort(key=lambda v: -v[1])

        ph, mg = self._nichols(L_dense)
        self.loop_line.set_data(ph, mg)
        k = np.searchsorted(self.w_dense, self.w[self._design_index])
        pd = np.mod(ph[k] + 360.0, 360.0) - 360.0
        self.dots.set_offsets(np.c_[pd, mg[k]])
        met_d = self.met[self._design_index]
        self.dots.set_facecolors(np.where(met_d[:, None], [[0.2, 0.7, 0.3, 1]], [[0.85, 0.15, 0.15, 1]]))
        for lab, x, y in zip(self.dot_labels, pd, mg[k]):
            lab.xy = (x, y)
        k = np.searchsorted(self.w_dense, self.w[~self.design])
        self.extra_dots.set_offsets(np.c_[np.mod(ph[k] + 360.0, 360.0) - 360.0, mg[k]])
        self.extra_dots.set_facecolors(np.where(self.met[~self.design][:, None], [[0.55, 0.55, 0.55, 1]],
                                                [[0.85, 0.15, 0.15, 1]]))
        self.point.set_markeredgecolor("tab:green" if self.feasible else "tab:red")
        self.readout.value = self._readout(kp, ki, kd)
        self._redraw(full=plane)

    def _readout(self, kp, ki, kd):
        kd0 = self.optimum["kd"]
        head = (f"k_p = {kp:.4g}, k_i = {ki:.4g}, <b>k_d = {kd:.4g}</b> (the asymptotic gain; "
                f"optimum {kd0:.4g}, {100 * (kd / kd0 - 1):+.1f} %)")
        ok, bad = "color:#1a7f37", "color:#b42318"
        parts = [f"<span style='{ok if self.stable else bad}'>nominal closed loop "
                 f"{'stable' if self.stable else 'unstable'}</span>"]
        if not self.violations:
            parts.append(f"<span style='{ok}'>every bound met ({self.w.size} frequencies)</span>")
        else:
            texts = []
            for w, by in self.violations[:4]:
                kind = "bound" if self.design[np.argmin(np.abs(self.w - w))] else "margin bound"
                amount = f"{by:.2f} dB" if by >= 0.005 else "< 0.01 dB"
                texts.append(f"{kind} at {w:.3g} rad/s violated by {amount}")
            more = len(self.violations) - 4
            parts.append(f"<span style='{bad}'>" + "; ".join(texts) + (f"; {more} more" if more > 0 else "") + "</span>")
        if self.u is not None:
            parts.append(f"<span style='{ok if self.u_contour_ok else bad}'>U-contour "
                         f"{'clear' if self.u_contour_ok else 'entered'} above {self.w.max():g} rad/s</span>")
        verdict = ("<b style='color:#1a7f37'>feasible</b>" if self.feasible else "<b style='color:#b42318'>infeasible</b>")
        return f"{head}: {verdict}<br>" + " · ".join(parts)


def _edges(centres):
    """Cell edges (log-midpoints) around log-spaced centres."""
    c = np.log10(centres)
    mid = (c[1:] + c[:-1]) / 2
    return 10 ** np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _ticks(lo, hi):
    """Ticks at 1, 2, 5 × 10^k between lo and hi (positive), for a log axis; only the powers of ten
    if that gives more than seven."""
    decades = 10.0 ** np.arange(np.floor(np.log10(lo)), np.ceil(np.log10(hi)) + 1)
    for mantissas in ((1, 2, 5), (1, 3), (1,)):
        t = np.sort(np.concatenate([m * decades for m in mantissas]))
        t = t[(t >= lo) & (t <= hi)]
        if t.size <= 7:
            return t
    return t
