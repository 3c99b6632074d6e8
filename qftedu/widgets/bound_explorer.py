"""Chapter 05 widget: build a QFT bound point by point. Move the nominal loop L0 along the Nichols
chart, watch the template follow it, and read the closed-loop spread (tracking) or the largest |T|
(robust margin) over the template against the spec; the bound of the chosen frequency is drawn, with
its edges at the current phase marked, and a side panel shows the spec along the current phase."""
from __future__ import annotations

import ipywidgets as widgets
import numpy as np

from .. import bounds, plotting
from ..specs import allowed_spread_db
from ..cases import horowitz
from . import _layout
from ._base import Widget, set_limits, set_text

__all__ = ["BoundExplorer"]

PHASE_RANGE = (-360.0, 0.0)
MAG_RANGE = (-40.0, 60.0)
#: |L0| (dB) of the side panel's scan along the current phase.
SCAN_DB = np.linspace(-40.0, 60.0, 501)


def _db(x):
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(x)


class BoundExplorer(Widget):
    """Place the nominal loop L0 at (phase, magnitude); see the template there, the spec's value over
    the template, and the bound of that frequency.

    Parameters
    ----------
    template : Template, optional
        The plant template (default: the running example's edge template, :mod:`qftedu.cases.horowitz`).
    M : float
        Robust margin |T| ≤ M (linear), at every frequency.
    upper, lower : TransferFunction, optional
        Tracking models B_U, B_L; tracking is specified at the frequencies ≤ ``tracking_w_max``.

    Controls: ``frequency`` (Dropdown over the design frequencies, rad/s), ``spec`` ("tracking" or
    "margin"), ``phase`` (arg L0, degrees) and ``mag`` (|L0|, dB). State after each update:
    ``L`` (the loops of every template point, complex), ``spread_db`` (max − min of 20·log10|T| over
    the template, dB), ``max_T_db`` (largest 20·log10|T|, dB), ``limit_db`` (δ(ω) or 20·log10 M),
    ``excess_db`` (the spec's value minus its limit: ≤ 0 meets, > 0 violates), ``band_edges``
    (the bound's forbidden bands of |L0| at the current phase, dB) and ``forbidden`` (whether L0
    lies inside one, from the bound). Bounds are computed once, in the constructor.
    """

    title = "Building a bound: the template at the nominal point, and the spec over it"

    def __init__(self, template=None, M=1.2, upper=None, lower=None, tracking_w_max=None,
                 frequency=None, spec="tracking", phase=-180.0, mag=10.0):
        if template is None:
            template = horowitz.template()
            upper = horowitz.tracking_upper if upper is None else upper
            lower = horowitz.tracking_lower if lower is None else lower
            tracking_w_max = horowitz.tracking_max_frequency if tracking_w_max is None else tracking_w_max
        self.tpl = template
        self.M = float(M)
        self.margin_bounds = bounds.margin(template, self.M)
        self.has_tracking = upper is not None and lower is not None
        self.tracking_bounds, self.delta_db = None, {}
        if self.has_tracking:
            wmax = np.inf if tracking_w_max is None else tracking_w_max
            idx = np.flatnonzero(template.w <= wmax * (1 + 1e-12))
            if idx.size:
                sub = template.at(idx)
                self.tracking_bounds = bounds.tracking(sub, upper, lower)
                self.delta_db = dict(zip(sub.w.tolist(), allowed_spread_db(upper, lower, sub.w).tolist()))
        # per frequency: loop ratios p/p0 and the bound lines, cached
        self._ratio = template.points / template.nominal_values[:, None]
        self._ratio_db = _db(np.abs(self._ratio))
        self._ratio_deg = np.degrees(np.angle(self._ratio))
        self._lines = {}

        options = [(f"{w:g} rad/s", float(w)) for w in template.w]
        w0 = float(template.w[0] if frequency is None else frequency)
        self.frequency = widgets.Dropdown(options=options, value=w0, description="ω",
                                          layout=_layout.fit())
        specs = (["tracking"] if self.tracking_bounds is not None else []) + ["margin"]
        self.spec = widgets.ToggleButtons(options=specs, value=spec if spec in specs else specs[0],
                                          style={"button_width": "auto"}, layout=_layout.fit())
        self.phase = widgets.FloatSlider(value=phase, min=PHASE_RANGE[0], max=PHASE_RANGE[1], step=1.0,
                                         description="∠L0 (deg)", readout_format=".0f",
                                         layout=_layout.slider())
        self.mag = widgets.FloatSlider(value=mag, min=MAG_RANGE[0], max=MAG_RANGE[1], step=0.1,
                                       description="|L0| (dB)", readout_format=".1f",
                                       layout=_layout.slider())

        axes = self._figure(_layout.figsize((9.6, 4.6), (1880, 750)), [["nichols", "nichols", "scan"]])
        ax, axs = axes["nichols"], axes["scan"]
        plotting.nichols_chart(ax, phase_range=PHASE_RANGE, mag_range_db=MAG_RANGE, labels=False)
        nan = np.array([np.nan])
        self.above_line = plotting.NicholsLine(ax, nan, nan, color="C3", lw=1.8, label="bound: stay above")
        self.below_line = plotting.NicholsLine(ax, nan, nan, color="C3", lw=1.8, ls="--", label="bound: stay below")
        self.cut_line, = ax.plot(nan, nan, color="C3", lw=6, alpha=0.25, solid_capstyle="butt",
                                 label="forbidden at this phase")
        self.edge_dots = ax.scatter([], [], marker="D", s=30, color="C3", zorder=6)
        self.tpl_dots = ax.scatter([], [], s=14, color="C0", zorder=7, label="template")
        self.nominal_dot, = ax.plot(nan, nan, "o", color="k", ms=7, zorder=8, label="L0 (nominal)")
        ax.legend(loc="lower left", fontsize=7)
        self.ax = ax
        self.scan_line, = axs.plot(SCAN_DB, np.full(SCAN_DB.size, np.nan), color="C0", lw=1.6)
        self.limit_line = axs.axhline(0.0, color="C3", lw=1.2, ls="--")
        self.scan_dot, = axs.plot(nan, nan, "o", color="k", ms=6)
        self.scan_bad, = axs.plot(nan, nan, color="C3", lw=6, alpha=0.25, solid_capstyle="butt")
        axs.set_xlabel("|L0| along this phase (dB)")
        axs.set_xlim(*MAG_RANGE)
        axs.title.set_fontsize(9)
        self.ax_scan = axs
        self._animate(*self.above_line.lines, *self.below_line.lines, self.cut_line, self.edge_dots, self.tpl_dots,
                      self.nominal_dot, self.scan_line, self.limit_line, self.scan_dot, self.scan_bad, axs.title)
        self._finish([self.frequency, self.spec, self.phase, self.mag])

    # ---- helpers ------------------------------------------------------------------------------
    @property
    def bound_set(self):
        """The BoundSet of the current spec (None: no tracking spec at this frequency)."""
        if self.spec.value == "margin":
            return self.margin_bounds
        return self.tracking_bounds if self.frequency.value in self.delta_db else None

    def _index(self, bs):
        return int(np.flatnonzero(np.isclose(bs.w, self.frequency.value))[0])

    def _bound_lines(self, bs, i):
        key = (bs.kind, i)
        if key not in self._lines:
            self._lines[key] = bs.edges(i, (-np.inf, np.inf))
        return self._lines[key]

    def _spec_values(self, L):
        """(spread dB, max|T| dB) of loops L over the last axis."""
        T = _db(np.abs(L / (1 + L)))
        return T.max(axis=-1) - T.min(axis=-1), T.max(axis=-1)

    # ---- update ------------------------------------------------------------------------------
    def update(self):
        w = self.frequency.value
        i = int(np.flatnonzero(np.isclose(self.tpl.w, w))[0])
        phi, mag = self.phase.value, self.mag.value
        tracking = self.spec.value == "tracking"
        L0 = 10 ** (mag / 20.0) * np.exp(1j * np.radians(phi))
        self.L = L0 * self._ratio[i]
        spread, top = self._spec_values(self.L)
        self.spread_db, self.max_T_db = float(spread), float(top)

        # the template at the nominal point (shifted copies so it shows across the −360° edge)
        tp = phi + self._ratio_deg[i]
        tm = mag + self._ratio_db[i]
        self.tpl_dots.set_offsets(np.c_[np.concatenate([tp, tp + 360, tp - 360]), np.tile(tm, 3)])
        self.nominal_dot.set_data([phi], [mag])

        # the scan along the current phase
        Ls = 10 ** (SCAN_DB[:, None] / 20.0) * np.exp(1j * np.radians(phi)) * self._ratio[i][None, :]
        s_spread, s_top = self._spec_values(Ls)
        bs = self.bound_set
        if bs is None:
            self.limit_db = None
            self.excess_db = None
            self.band_edges = []
            self.forbidden = False
            for line in (self.above_line, self.below_line):
                line.set_data([np.nan], [np.nan])
            self.cut_line.set_data([np.nan], [np.nan])
            self.edge_dots.set_offsets(np.empty((0, 2)))
            self.scan_line.set_ydata(s_spread)
            self.scan_bad.set_data([np.nan], [np.nan])
            self.scan_dot.set_data([mag], [self.spread_db])
            self.limit_line.set_ydata([np.nan, np.nan])
            set_limits(self.ax_scan, ylim=(0, 20))
            set_text(self.ax_scan.yaxis.label, "closed-loop spread (dB)")
            self.ax_scan.title.set_text("no tracking spec here")
            self.readout.value = (f"ω = {w:g} rad/s has no tracking specification (only up to "
                                  f"{max(self.delta_db):g} rad/s): choose <i>margin</i> or a lower frequency. "
                                  f"Spread over the template at L0 = ({phi:.0f}°, {mag:.1f} dB): "
                                  f"{self.spread_db:.2f} dB; largest |T|: {self.max_T_db:.2f} dB.")
            self._redraw()
            return
        j_b = self._index(bs)
        if tracking:
            self.limit_db = float(self.delta_db[w])
            value, name, lim_name = self.spread_db, "closed-loop spread", f"δ = {self.limit_db:.2f} dB"
            scan = s_spread
            set_text(self.ax_scan.yaxis.label, "closed-loop spread (dB)")
            ylim = (0.0, max(4.0 * self.limit_db, 6.0))
        else:
            self.limit_db = float(_db(self.M))
            value, name, lim_name = self.max_T_db, "largest |T|", f"20·log₁₀M = {self.limit_db:.2f} dB"
            scan = s_top
            set_text(self.ax_scan.yaxis.label, "largest |T| over the template (dB)")
            ylim = (-20.0, 20.0)
        self.excess_db = float(value - self.limit_db)
        self.scan_line.set_ydata(scan)
        bad = np.where(scan > self.limit_db, np.clip(scan, *ylim), np.nan)
        self.scan_bad.set_data(SCAN_DB, bad)
        self.scan_dot.set_data([mag], [np.clip(value, *ylim)])
        self.limit_line.set_ydata([self.limit_db, self.limit_db])
        set_limits(self.ax_scan, ylim=ylim)
        self.ax_scan.title.set_text(f"{self.spec.value} at ∠L0 = {phi:.0f}°")   # (animated)

        # the bound of this frequency, and its edges at the current phase
        (pa, ma), (pb, mb) = self._bound_lines(bs, j_b)
        self.above_line.set_data(pa, ma)
        self.below_line.set_data(pb, mb)
        lo, hi = (v[0] for v in bs.bands_at(j_b, phi))     # the very phase, on the grid or not
        keep = ~np.isnan(lo)
        self.band_edges = [(float(a), float(b)) for a, b in zip(lo[keep], hi[keep])]
        self.forbidden = bool(bs.forbidden_at(j_b, phi, mag))
        segs_m = np.concatenate([[max(a, MAG_RANGE[0] - 10), min(b, MAG_RANGE[1] + 10), np.nan]
                                 for a, b in self.band_edges]) if self.band_edges else np.array([np.nan])
        self.cut_line.set_data(np.full(segs_m.size, phi), segs_m)
        edges = [e for band in self.band_edges for e in band if np.isfinite(e)]
        self.edge_dots.set_offsets(np.c_[np.full(len(edges), phi), edges] if edges else np.empty((0, 2)))

        verdict = (f"<b style='color:#1a7f37'>meets</b> the spec by {-self.excess_db:.2f} dB"
                   if self.excess_db <= 0 else
                   f"<b style='color:#b42318'>violates</b> the spec by {self.excess_db:.2f} dB")
        if self.band_edges:
            bands = " ∪ ".join(f"({'−∞' if np.isneginf(a) else f'{a:.2f}'}, {'+∞' if np.isposinf(b) else f'{b:.2f}'})"
                               for a, b in self.band_edges)
            bound_text = f"forbidden |L0| at {phi:.0f}°: {bands} dB"
        else:
            bound_text = f"no gain is forbidden at {phi:.0f}°"
        self.readout.value = (f"ω = {w:g} rad/s, L0 at ({phi:.0f}°, {mag:.1f} dB): {name} over the "
                              f"{self.tpl.n} template points {value:.2f} dB, limit {lim_name}: {verdict}."
                              f"<br>Bound: {bound_text}; L0 is {'inside' if self.forbidden else 'outside'} "
                              "the forbidden region.")
        self._redraw()
