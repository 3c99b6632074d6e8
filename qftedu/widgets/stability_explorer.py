"""Chapter 03 widget: Nyquist and Nichols side by side with the critical-line crossings counted,
and the closed-loop poles confirming the verdict."""
from __future__ import annotations

import control
import ipywidgets as widgets
import numpy as np

from .. import nichols, plotting, stability
from ..systems import as_siso, closed_loop_poles, default_frequencies, frequency_response
from . import _layout
from ._base import Widget, nice_ceil, set_limits

__all__ = ["StabilityExplorer", "PRESETS"]

_s = control.tf("s")
#: name → (loop at k = 1, a default gain k)
PRESETS = {
    "type 0: k/((s+1)(s+5)(s+10))": (1 / ((_s + 1) * (_s + 5) * (_s + 10)), 500.0),
    "type 1: k/(s(s+1)(s+10))": (1 / (_s * (_s + 1) * (_s + 10)), 50.0),
    "type 2: k(s+1)²/(s²(s+10)(s+20))": ((_s + 1) ** 2 / (_s ** 2 * (_s + 10) * (_s + 20)), 100.0),
    "type 3: k(s+0.5)³/(s³(s+10)²)": ((_s + 0.5) ** 3 / (_s ** 3 * (_s + 10) ** 2), 50.0),
    "unstable pole: k(s+2)/((s−1)(s+5))": ((_s + 2) / ((_s - 1) * (_s + 5)), 5.0),
    "non-minimum phase: k(1−s)/(s(s+2))": ((1 - _s) / (_s * (_s + 2)), 1.0),
    "negative gain: −k/((s+1)(s+2))": (-1 / ((_s + 1) * (_s + 2)), 1.0),
}

PHASE_RANGE = (-630.0, 90.0)
MAG_RANGE = (-40.0, 50.0)
NYQUIST_RADIUS = 2.0


class StabilityExplorer(Widget):
    """Pick a loop and a gain; see its crossings counted on the Nichols chart and the verdict
    Z = P − 2N confirmed by the closed-loop poles.

    Controls: ``preset`` (a Dropdown over :data:`PRESETS`) and ``gain`` (k > 0, log slider).
    State after each update: ``count`` (the :class:`~qftedu.stability.CrossingCount`, or None if
    the loop passes through −1), ``poles`` (closed-loop poles) and ``Z_roots`` (their RHP count).
    """

    title = "Stability on the Nyquist plane and the Nichols chart"

    def __init__(self, preset=None):
        names = list(PRESETS)
        self.preset = widgets.Dropdown(options=names, value=preset or names[0], description="loop",
                                       layout=_layout.fit())
        self.gain = widgets.FloatLogSlider(value=PRESETS[self.preset.value][1], base=10, min=-2, max=4,
                                           step=None, description="gain k", readout_format=".4g", layout=_layout.slider())
        # on a lecture screen the Nichols chart on the right, full height: the 2 × 2 grid would not fit;
        # its height leaves room for the readout's table of up to two crossings
        axes = self._figure(_layout.figsize((9.6, 7.6), (1880, 730)),
                            _layout.pick([["nyquist", "poles"], ["nichols", "nichols"]],
                                         [["nyquist", "nichols", "nichols"], ["poles", "nichols", "nichols"]]))
        ax_nq, ax_n, ax_s = axes["nyquist"], axes["nichols"], axes["poles"]
        plotting.nyquist_plane(ax_nq, lim=2.5)
        ax_nq.set_title(f"Nyquist (|L| > {NYQUIST_RADIUS:g} compressed)", fontsize=9)
        plotting.nichols_chart(ax_n, phase_range=PHASE_RANGE, mag_range_db=MAG_RANGE, labels=False)
        ax_n.set_title("Nichols chart: critical lines in red", fontsize=9)
        for k in range(-1, 1):
            ax_n.plot([-180 + 360 * k] * 2, [0, MAG_RANGE[1]], color="crimson", lw=2.5, alpha=0.35, zorder=1)
        nan = np.array([np.nan])
        self.nq_pos, = ax_nq.plot(nan, nan, color="C0", lw=2, label="ω > 0")
        self.nq_neg, = ax_nq.plot(nan, nan, color="C0", lw=1, ls="--", label="ω < 0")
        ax_nq.legend(loc="upper left", fontsize=8)
        self.loop_line = plotting.NicholsLine(ax_n, nan, nan, color="C0", lw=2)
        self.arc_line = plotting.NicholsLine(ax_n, nan, nan, color="C0", lw=2, ls=(0, (2, 2)))
        self.plus = ax_n.scatter([], [], marker=">", s=90, color="C2", zorder=6, label="+ crossing")
        self.minus = ax_n.scatter([], [], marker="<", s=90, color="C3", zorder=6, label="− crossing")
        ax_n.legend(loc="lower left", fontsize=8)
        ax_s.axhline(0, color="0.6", lw=0.8)
        ax_s.axvline(0, color="0.6", lw=0.8)
        self.ol_poles = ax_s.scatter([], [], marker="o", facecolors="none", edgecolors="0.4", label="open loop")
        self.cl_poles = ax_s.scatter([], [], marker="x", s=60, color="C3", label="closed loop")
        ax_s.set_title("s-plane: poles", fontsize=9)
        ax_s.set_xlabel("Re s")
        ax_s.set_ylabel("Im s")
        ax_s.legend(loc="upper left", fontsize=8)
        self.ax_s = ax_s
        self.preset.observe(lambda change: self._new_preset(), names="value")
        self._new_preset(update=False)
        self._animate(self.nq_pos, self.nq_neg, *self.loop_line.lines, *self.arc_line.lines, self.plus, self.minus,
                      self.ol_poles, self.cl_poles)
        self._finish([self.preset, self.gain])

    def _new_preset(self, update=True):
        base, k = PRESETS[self.preset.value]
        self.base = base
        self.w = default_frequencies(base, 800)
        self.base_resp = frequency_response(base, self.w)
        self.base_phase, self.base_mag = nichols.nichols_coordinates(base, self.w)
        if update:
            if self.gain.value == k:
                self.update()
            else:
                self.gain.value = k  # triggers update()

    @property
    def loop(self):
        """The current loop k·L as a TransferFunction."""
        return self.gain.value * self.base

    def update(self):
        k = self.gain.value
        L = self.loop
        z = k * self.base_resp
        pos, neg = plotting.compress(z, NYQUIST_RADIUS), plotting.compress(np.conj(z), NYQUIST_RADIUS)
        self.nq_pos.set_data(pos.real, pos.imag)
        self.nq_neg.set_data(neg.real, neg.imag)
        self.loop_line.set_data(self.base_phase, self.base_mag + 20 * np.log10(k))
        top = MAG_RANGE[1] - 2.0
        arcs = stability.infinite_gain_arcs(L)
        ap = np.concatenate([np.r_[np.linspace(a, b, 50), np.nan] for _, a, b in arcs]) if arcs else [np.nan]
        self.arc_line.set_data(ap, np.full(len(ap), top))

        self.poles = closed_loop_poles(L)
        self.Z_roots = int(np.sum(self.poles.real > 0))
        P = stability.open_loop_rhp_poles(L)
        try:
            self.count = stability.nichols_crossings(L)
        except ValueError as err:
            self.count = None
            verdict = f"<b>{err}</b>"   # the loop through −1, or too close to it to decide
            cross = []
        else:
            cross = self.count.crossings
            Z = self.count.closed_loop_rhp_poles
            agree = "✔ agrees" if Z == self.Z_roots else "✘ DISAGREES"
            verdict = (f"N = {float(self.count):g} &nbsp;⇒&nbsp; Z = P − 2N = {P} − 2·({float(self.count):g}) = "
                       f"<b>{Z}</b>: closed loop <b>{'stable' if Z == 0 else 'unstable'}</b>. "
                       f"The closed-loop poles have {self.Z_roots} in the RHP: {agree}.")
        self._mark(cross, top)
        ol = as_siso(L).poles()
        self.ol_poles.set_offsets(np.c_[ol.real, ol.imag])
        self.cl_poles.set_offsets(np.c_[self.poles.real, self.poles.imag])
        allp = np.concatenate([ol, self.poles])
        reach, now = 1.2 * max(1.0, np.max(np.abs(allp))), self.ax_s.get_xlim()[1]
        lim = now if 0.4 * now <= reach <= now else nice_ceil(reach)   # (steady while the poles fit well)
        set_limits(self.ax_s, (-lim, lim), (-lim, lim))
        rows = "".join(
            f"<tr><td>{c.where}</td><td>{c.omega:.4g}</td><td>{c.phase_deg:.0f}°</td>"
            f"<td>{'∞' if np.isinf(c.mag_db) else f'{c.mag_db:.2f}'}</td><td>{c.direction:+g}</td></tr>"
            for c in cross)
        table = ("<table><tr><th>where</th><th>ω (rad/s)</th><th>line</th><th>|L| (dB)</th>"
                 f"<th>count</th></tr>{rows}</table>") if cross else "no crossings of a critical line above 0 dB"
        self.readout.value = (f"P = {P} open-loop pole{'s' * (P != 1)} in the right half-plane. {verdict}"
                              f"<br>{table}")
        self._redraw()

    def _mark(self, crossings, top):
        for artist, sign in ((self.plus, 1), (self.minus, -1)):
            pts = [(c.phase_deg, min(c.mag_db, top)) for c in crossings if np.sign(c.direction) == sign]
            artist.set_offsets(np.array(pts).reshape(-1, 2))
            artist.set_sizes([90 if abs(c.direction) == 1 else 45 for c in crossings
                              if np.sign(c.direction) == sign] or [90])
