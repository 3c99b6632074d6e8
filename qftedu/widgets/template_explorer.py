"""Chapter 04 widget: the templates of an uncertain plant on the Nichols chart, with parameter-range
sliders and a frequency slider; the template at the chosen frequency is drawn with its convex hull,
on the chart and magnified beside it, and its extent is read out."""
from __future__ import annotations

import ipywidgets as widgets
import numpy as np
from scipy.spatial import ConvexHull

from .. import plotting
from ..systems import phase_deg
from ..cases import horowitz
from ..uncertainty import Template, UncertainPlant
from . import _layout
from ._base import Widget, set_limits, steady_limits

__all__ = ["TemplateExplorer"]


#: Largest number of grid plants drawn (the points per parameter are lowered to stay below it).
MAX_PLANTS = 4096
#: How the magnified view follows its template (:func:`~._base.steady_limits`; spans in degrees or
#: dB): an ω sweep across the slider moves its limits at 21 of 108 moves (37 with 0.4 and 0.15).
ZOOM = dict(fill=0.3, pad=0.3, min_span=1.0)


def _slider_limits(lo, hi):
    """Slider (min, max, step) around a parameter range: about half a span either side, kept
    positive for a positive range (a parameter that changes sign may put a pole or zero on the jω
    axis), with ``lo`` and ``hi`` exactly on the slider's grid so the starting range is exact."""
    span = (hi - lo) or max(abs(lo), 1.0)
    step = span / 100.0
    below = 50 if lo <= 0 else min(50, int(np.floor((lo - lo / 10.0) / step)))
    return lo - below * step, hi + 50 * step, step


def _hull_outline(x, y):
    """Closed outline (x, y) of the convex hull of the points, or the points' extent if degenerate."""
    xy = np.c_[x, y]
    try:
        v = ConvexHull(xy).vertices
    except Exception:  # collinear (e.g. a collapsed range) or fewer than 3 distinct points
        order = np.lexsort((y, x))
        v = order[[0, -1]]
    v = np.r_[v, v[:1]]
    return x[v], y[v]


class TemplateExplorer(Widget):
    """Templates of an uncertain plant: move the parameter ranges and the frequency, watch the
    template move and change shape on the Nichols chart.

    Parameters
    ----------
    plant : UncertainPlant, optional
        Default: the running example (:mod:`qftedu.cases.horowitz`).
    w : array of design frequencies (rad/s), drawn faintly; default the running example's.
    frequency : float, the starting frequency of the frequency slider (rad/s).
    points : int, grid points per parameter.

    Controls: ``range_sliders`` (a dict name → ``FloatRangeSlider``), ``frequency`` (log slider,
    rad/s) and ``points`` (grid points per parameter). State after each update: ``template`` (the
    :class:`~qftedu.Template` at the design frequencies followed by the chosen one, last row),
    ``phase_deg``, ``mag_db`` (the chosen frequency's points, degrees and dB), ``nominal_params``,
    ``phase_spread_deg`` and ``mag_spread_db``.
    """

    title = "Uncertainty templates on the Nichols chart"

    def __init__(self, plant: UncertainPlant | None = None, w=horowitz.frequencies, frequency=2.0, points=15):
        self.plant = horowitz.plant if plant is None else plant
        if not self.plant.names:
            raise ValueError("the plant has no uncertain parameter: give it at least one range")
        self.w = np.atleast_1d(np.asarray(w, dtype=float))
        lo_w, hi_w = np.log10(self.w.min()), np.log10(self.w.max())
        self.range_sliders = {}
        for name, (lo, hi) in self.plant.ranges.items():
            smin, smax, step = _slider_limits(lo, hi)
            self.range_sliders[name] = widgets.FloatRangeSlider(
                value=(lo, hi), min=smin, max=smax, step=step, description=name,
                readout_format=".3g", continuous_update=True, layout=_layout.slider(_layout.WIDE))
        self.frequency = widgets.FloatLogSlider(
            value=frequency, base=10, min=np.floor(lo_w) - 0.5, max=np.ceil(hi_w) + 0.5, step=None,
            description="ω (rad/s)", readout_format=".3g", layout=_layout.slider(_layout.WIDE))
        self.points = widgets.IntSlider(value=points, min=2, max=40, description="points/param",
                                        layout=_layout.slider(_layout.WIDE), style=_layout.LABEL_FITS)

        # the nominal's continuous phase on a dense frequency grid (computed once)
        self._w_dense = np.geomspace(10 ** self.frequency.min, 10 ** self.frequency.max, 400)
        self._phase_cache = {}
        self._design = None          # (the design rows' phases and magnitudes, their hull outlines)

        axes = self._figure(_layout.figsize((9.6, 4.6), (1880, 740)), [["chart", "chart", "zoom"]])
        self.ax_chart, self.ax_zoom = axes["chart"], axes["zoom"]
        phase_lim, mag_lim = self._chart_limits()
        plotting.nichols_chart(self.ax_chart, phase_range=phase_lim, mag_range_db=mag_lim, labels=False)
        self.ax_chart.set_title("templates at the design frequencies (grey) and at ω (colour)", fontsize=9)
        nan = np.array([np.nan])
        self.nominal_line = plotting.NicholsLine(self.ax_chart, nan, nan, color="C2", lw=1.2, ls="--",
                                                 label="nominal P₀(jω)")
        self.design_outline = plotting.NicholsLine(self.ax_chart, nan, nan, color="0.55", lw=1,
                                                   label="design-frequency hulls")
        self.design_labels = [self.ax_chart.annotate(f"{wk:g}", (np.nan, np.nan), fontsize=7, color="0.4",
                                                     xytext=(3, 3), textcoords="offset points")
                              for wk in self.w]
        self.points_chart = self.ax_chart.scatter([], [], s=6, color="C0", zorder=4, label="template at ω")
        self.hull_chart = plotting.NicholsLine(self.ax_chart, nan, nan, color="C3", lw=1.5)
        self.nominal_dot = plotting.NicholsLine(self.ax_chart, nan, nan, color="k", marker="o", ms=5,
                                                ls="none")
        self.ax_chart.legend(loc="lower right", fontsize=7)

        ax = self.ax_zoom
        ax.set_title("template at ω, magnified", fontsize=9)
        ax.set_xlabel("phase (deg)")
        ax.set_ylabel("magnitude (dB)")
        ax.grid(True, color="0.9", lw=0.6)
        self.points_zoom = ax.scatter([], [], s=8, color="C0", zorder=3)
        self.hull_zoom, = ax.plot(nan, nan, color="C3", lw=1.5, label="convex hull")
        self.nominal_zoom, = ax.plot(nan, nan, "ko", ms=5, label="nominal", zorder=5)
        ax.legend(loc="upper right", fontsize=7)
        self._animate(*self.nominal_line.lines, *self.design_outline.lines, self.points_chart,
                      *self.hull_chart.lines, *self.nominal_dot.lines, self.points_zoom, self.hull_zoom,
                      self.nominal_zoom)
        # the labels move only with the parameter ranges; the magnified view's axes follow its template
        self._animate(*self.design_labels, key=lambda: [label.xy for label in self.design_labels])
        self._follow(self.ax_zoom)
        self._finish([*self.range_sliders.values(), self.frequency, self.points])

    # ---- helpers ----------------------------------------------------------------------------
    def _box(self):
        return {name: tuple(float(v) for v in sl.value) for name, sl in self.range_sliders.items()}

    def _grid(self, box, n):
        p = len(box)
        n = int(max(2, min(n, np.floor(MAX_PLANTS ** (1.0 / p) + 1e-9))))
        axes = [np.linspace(lo, hi, n) for lo, hi in box.values()]
        mesh = np.meshgrid(*axes, indexing="ij")
        return {k: m.ravel() for k, m in zip(box, mesh)}, n

    def _nominal_phase(self, nominal):
        """Continuous phase (deg) of the nominal plant on the dense grid (cached per nominal)."""
        key = tuple(sorted(nominal.items()))
        if key not in self._phase_cache:
            resp = self.plant.response(self._w_dense, {k: np.array([v]) for k, v in nominal.items()})[:, 0]
            try:
                phase = phase_deg(self.plant.tf(**nominal), self._w_dense)
            except ValueError:  # not rational (a delay): unwrap along the dense grid
                phase = np.degrees(np.unwrap(np.angle(resp)))
            if len(self._phase_cache) > 64:
                self._phase_cache.clear()
            self._phase_cache[key] = (resp, phase)
        return self._phase_cache[key]

    def _chart_limits(self):
        """Phase and magnitude ranges that hold the design-frequency templates of the plant's box."""
        grid, _ = self._grid(self.plant.ranges, 6)
        pts = self.plant.response(self.w, self.plant._with_nominal(grid))
        _, phase0 = self._nominal_phase(self.plant.nominal)
        ph0 = np.interp(np.log(self.w), np.log(self._w_dense), phase0)
        rel = np.angle(pts / pts[:, :1], deg=True)
        ph = ph0[:, None] + rel
        mag = 20 * np.log10(np.abs(pts))
        plo = 45 * np.floor(ph.min() / 45) - 45
        phi = 45 * np.ceil(ph.max() / 45) + 45
        return (plo, phi), (10 * np.floor(mag.min() / 10) - 10, 10 * np.ceil(mag.max() / 10) + 10)

    # ---- update -----------------------------------------------------------------------------
    def update(self):
        box = self._box()
        nominal = dict(self.plant.nominal)
        for name, (lo, hi) in box.items():
            nominal[name] = float(np.clip(nominal[name], lo, hi))
        self.nominal_params = nominal
        grid, n = self._grid(box, self.points.value)
        params = {k: np.concatenate([[nominal[k]], v]) for k, v in grid.items()}
        wk = float(self.frequency.value)
        w_all = np.r_[self.w, wk]
        resp0, phase0 = self._nominal_phase(nominal)
        # the nominal's continuous phase at each frequency: the exact angle, on the branch nearest
        # to the interpolated continuous phase
        try:
            pts = self.plant.response(w_all, params)
            ang0 = np.angle(pts[:, 0], deg=True)
            approx = np.interp(np.log(w_all), np.log(self._w_dense), phase0)
            ph0 = ang0 + 360.0 * np.round((approx - ang0) / 360.0)
            self.template = Template(w_all, pts, 0, params, ph0)
        except ValueError as err:  # a plant with a pole or zero on the jω axis at one frequency
            self.template = None
            self.readout.value = f"<b>{err}</b>"
            self._redraw()
            return
        tpl = self.template
        phase, mag = tpl.phase_deg, tpl.mag_db

        self.nominal_line.set_data(phase0, 20 * np.log10(np.abs(resp0)))
        # grey: hull outlines of the design-frequency templates (the same while only ω moves)
        design = (phase[:-1], mag[:-1])
        if self._design is None or not all(np.array_equal(a, b) for a, b in zip(design, self._design[0])):
            ox, oy = [], []
            for i in range(self.w.size):
                x, y = _hull_outline(phase[i], mag[i])
                ox += [x, [np.nan]]
                oy += [y, [np.nan]]
            self._design = (tuple(a.copy() for a in design), np.concatenate(ox), np.concatenate(oy))
            self.design_outline.set_data(self._design[1], self._design[2])
        for i in range(self.w.size):
            self.design_labels[i].xy = (phase[i, 0], mag[i, 0])

        # colour: the chosen frequency (last row)
        x, y = phase[-1], mag[-1]
        self.phase_deg, self.mag_db = x, y
        self.points_chart.set_offsets(np.c_[x, y])
        hx, hy = _hull_outline(x, y)
        self.hull_chart.set_data(hx, hy)
        self.nominal_dot.set_data([x[0]], [y[0]])
        self.points_zoom.set_offsets(np.c_[x, y])
        self.hull_zoom.set_data(hx, hy)
        self.nominal_zoom.set_data([x[0]], [y[0]])
        # the magnified view follows the template in steps: it moves when the template leaves it or
        # fills less than 30 % of it, to limits with 30 % of room each side
        set_limits(self.ax_zoom, steady_limits(self.ax_zoom.get_xlim(), x.min(), x.max(), **ZOOM),   # degrees
                   steady_limits(self.ax_zoom.get_ylim(), y.min(), y.max(), **ZOOM))                # dB

        self.phase_spread_deg = float(np.ptp(x))
        self.mag_spread_db = float(np.ptp(y))
        self.hull_vertices = len(hx) - 1
        nom = ", ".join(f"{k} = {v:.3g}" for k, v in nominal.items() if k in box)
        moved = [k for k in box if nominal[k] != self.plant.nominal[k]]
        note = (f" (nominal {', '.join(moved)} clipped into the range)" if moved else "")
        self.readout.value = (
            f"ω = {wk:.3g} rad/s: phase spread <b>{self.phase_spread_deg:.2f}°</b> "
            f"(from {x.min():.1f}° to {x.max():.1f}°), magnitude spread <b>{self.mag_spread_db:.2f} dB</b> "
            f"(from {y.min():.2f} to {y.max():.2f} dB).<br>"
            f"{n}<sup>{len(box)}</sup> = {n ** len(box)} grid plants; the convex hull has "
            f"{self.hull_vertices} vertices. Nominal {nom}{note}: {y[0]:.2f} dB at {x[0]:.1f}°.")
        self._redraw()
