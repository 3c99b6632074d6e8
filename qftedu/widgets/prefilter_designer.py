"""Chapter 09 widget: shape the prefilter F inside the band the fixed controller leaves for it.

With K fixed, the family's closed-loop gains |T_p(jω)| lie in [T_min, T_max] (dB) at each frequency
(:func:`qftedu.prefilter.closed_loop_range_db`); every plant meets the tracking spec exactly when

    20log|B_L| − T_min  ≤  20log|F|  ≤  20log|B_U| − T_max.

The left view is a Bode magnitude plot of that band (shaded) and of |F| for the current prefilter;
the right view shows the family's |F·T_p| envelope against B_U and B_L. Both are cached on a dense
frequency grid, so a slider drag only re-evaluates F.
"""
from __future__ import annotations

import control
import ipywidgets as widgets
import numpy as np

from .. import prefilter as _prefilter
from ..specs import weight_on
from . import _layout
from ._base import Widget

__all__ = ["PrefilterDesigner"]


class PrefilterDesigner(Widget):
    """The allowed band for |F| and the prefilter F(s) = 1/(s/ω_f + 1) (order 1) or
    1/(s²/ω_n² + 2ζs/ω_n + 1) (order 2), with |F(0)| = 1.

    Controls: ``order`` (1 or 2), ``wn`` (ω_n or ω_f, rad/s), ``zeta`` (ζ, order 2 only) and the
    button ``fit_button`` (sets the sliders to :func:`qftedu.prefilter.fit` of the band).
    State after each update: ``F`` (TransferFunction), ``gain_db`` (20log|F| on ``w``),
    ``excess_db`` (how far |F| leaves the band on ``w``, dB; ≤ 0 inside), ``worst_db`` and
    ``worst_w`` (the largest excess and its frequency, rad/s), ``inside`` (bool) and
    ``design_excess_db`` (the excess at the design frequencies ``w_design``).
    """

    title = "Prefilter designer: |F| inside the band the controller leaves"

    def __init__(self, K=None, plant=None, upper=None, lower=None, w_max=None, w_design=None,
                 order=2, wn=3.0, zeta=0.7, n=16, n_w=240):
        from ..cases import horowitz

        self.K = horowitz.controller if K is None else K
        self.plant = horowitz.plant if plant is None else plant
        self.upper = horowitz.tracking_upper if upper is None else upper
        self.lower = horowitz.tracking_lower if lower is None else lower
        w_max = horowitz.tracking_max_frequency if w_max is None else float(w_max)
        wd = horowitz.frequencies if w_design is None else np.asarray(w_design, dtype=float)
        self.w_design = wd[wd <= w_max]
        self.w = np.unique(np.concatenate([np.geomspace(self.w_design.min() / 2, w_max, n_w), self.w_design]))
        self.w_plot = np.geomspace(self.w.min(), 10 * w_max, 2 * n_w)

        # everything that does not depend on F, computed once
        tpl = self.plant.template(self.w, "edges", n=n)
        self.t_min, self.t_max = _prefilter.closed_loop_range_db(tpl, self.K)
        self.up_db = 20 * np.log10(weight_on(self.upper, self.w, "upper"))
        self.lo_db = 20 * np.log10(weight_on(self.lower, self.w, "lower"))
        self.band_lo, self.band_hi = self.lo_db - self.t_min, self.up_db - self.t_max
        self.empty = self.band_lo > self.band_hi
        self._jw = 1j * self.w
        self._jw_plot = 1j * self.w_plot
        self._design_index = np.searchsorted(self.w, self.w_design)

        self.order = widgets.ToggleButtons(options=[1, 2], value=int(order), description="order",
                                           style={"button_width": "40px"})
        self.wn = widgets.FloatLogSlider(value=wn, base=10, min=-0.5, max=1.5, step=None,
                                         description="ω_n (rad/s)", readout_format=".3g",
                                         layout=_layout.slider())
        self.zeta = widgets.FloatSlider(value=zeta, min=0.2, max=3.0, step=None, description="ζ",
                                        readout_format=".3f", layout=_layout.slider())
        self.fit_button = widgets.Button(description="fit into the band", button_style="info")
        self.fit_button.on_click(lambda _: self.fit())
        self._hold = False

        axes = self._figure((9.6, 4.2), [["band", "closed"]])
        ax, ax2 = axes["band"], axes["closed"]
        ax.fill_between(self.w, self.band_lo, np.where(self.empty, self.band_lo, self.band_hi),
                        color="C2", alpha=0.25, lw=0, label="allowed band")
        ax.plot(self.w, self.band_lo, color="C2", lw=1)
        ax.plot(self.w, self.band_hi, color="C2", lw=1)
        nan = np.array([np.nan])
        self.f_line, = ax.plot(nan, nan, color="C0", lw=2, label="|F(jω)|")
        self.out_dots, = ax.plot(nan, nan, "o", color="C3", ms=4, label="outside the band")
        ax.axvline(w_max, color="0.6", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.set_xlim(self.w_plot[0], self.w_plot[-1])
        lo_lim = min(self.band_lo.min(), -25.0)
        ax.set_ylim(lo_lim - 3, max(self.band_hi.max(), 0.0) + 3)
        ax.set_xlabel("ω (rad/s)")
        ax.set_ylabel("dB")
        ax.set_title("band for |F| and the prefilter")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="lower left", fontsize=8)

        ax2.plot(self.w_plot, 20 * np.log10(weight_on(self.upper, self.w_plot, "upper")), "k--", lw=1.2,
                 label="B_U, B_L")
        ax2.plot(self.w_plot, 20 * np.log10(weight_on(self.lower, self.w_plot, "lower")), "k--", lw=1.2)
        self.ft_max, = ax2.plot(nan, nan, color="C0", lw=1.5, label="family |F·T| (max, min)")
        self.ft_min, = ax2.plot(nan, nan, color="C0", lw=1.5)
        ax2.axvline(w_max, color="0.6", lw=0.8, ls=":")
        ax2.set_xscale("log")
        ax2.set_xlim(self.w[0], w_max)
        ax2.set_ylim(lo_lim - 3, 6)
        ax2.set_xlabel("ω (rad/s)")
        ax2.set_title("closed loop of the family with F")
        ax2.grid(True, which="both", alpha=0.3)
        ax2.legend(loc="lower left", fontsize=8)
        self._animate(self.f_line, self.out_dots, self.ft_max, self.ft_min)
        self._finish([self.order, self.wn, self.zeta, self.fit_button],
                     watch=[self.order, self.wn, self.zeta])

    # --- the prefilter ---------------------------------------------------------------------------
    def _response(self, jw):
        wn = self.wn.value
        if self.order.value == 1:
            return 1 / (1 + jw / wn)
        return 1 / (1 + (jw / wn) ** 2 + 2 * self.zeta.value * jw / wn)

    @property
    def F(self):
        """The current prefilter as a TransferFunction (|F(0)| = 1)."""
        s = control.tf("s")
        wn = self.wn.value
        if self.order.value == 1:
            return 1 / (s / wn + 1)
        return 1 / (s ** 2 / wn ** 2 + 2 * self.zeta.value * s / wn + 1)

    def fit(self):
        """Set the sliders to the least-squares fit of the current order into the band (on the
        dense grid); if that order cannot stay in the band, the readout says where."""
        try:
            F = _prefilter.fit(self.w, (self.band_lo, self.band_hi), order=self.order.value)
        except ValueError as err:
            self.update()
            self.readout.value += f"<br><span style='color:#b42318'>fit: {err}</span>"
            return
        den = np.ravel(F.den[0][0]) / np.ravel(F.den[0][0])[-1]
        self._hold = True
        try:
            if self.order.value == 1:
                self.wn.value = float(1 / den[0])
            else:
                wn = float(1 / np.sqrt(den[0]))
                self.wn.value = wn
                self.zeta.value = float(den[1] * wn / 2)
        finally:
            self._hold = False
        self.update()

    # --- the views -------------------------------------------------------------------------------
    def update(self):
        if self._hold:
            return
        self.zeta.disabled = self.order.value == 1
        g = 20 * np.log10(np.abs(self._response(self._jw)))
        self.gain_db = g
        self.excess_db = np.maximum(g - self.band_hi, self.band_lo - g)
        i = int(np.argmax(self.excess_db))
        self.worst_db, self.worst_w = float(self.excess_db[i]), float(self.w[i])
        self.inside = bool(self.worst_db <= 1e-9)
        self.design_excess_db = self.excess_db[self._design_index]

        self.f_line.set_data(self.w_plot, 20 * np.log10(np.abs(self._response(self._jw_plot))))
        out = self.excess_db > 1e-9
        self.out_dots.set_data(self.w[out], g[out])
        self.ft_max.set_data(self.w, self.t_max + g)
        self.ft_min.set_data(self.w, self.t_min + g)

        name = (f"F = 1/(s/{self.wn.value:.3g} + 1)" if self.order.value == 1 else
                f"F = 1/(s²/{self.wn.value:.3g}² + 2·{self.zeta.value:.3f}·s/{self.wn.value:.3g} + 1)")
        rows = []
        for w, ex, k in zip(self.w_design, self.design_excess_db, self._design_index):
            if ex > 1e-9:
                side = "above B_U − T_max" if g[k] > self.band_hi[k] else "below B_L − T_min"
                rows.append(f"ω = {w:g}: <b>{ex:.2f} dB {side}</b>")
            else:
                rows.append(f"ω = {w:g}: in, {-ex:.2f} dB to spare")
        if self.empty.any():
            verdict = (f"<span style='color:#b42318'>the band is empty at {int(self.empty.sum())} grid "
                       f"frequencies (from {self.w[self.empty][0]:.3g} rad/s): reshape K, no F can help</span>")
        elif self.inside:
            verdict = (f"<span style='color:#1a7f37'>|F| inside the band at every frequency up to "
                       f"{self.w[-1]:g} rad/s</span> (closest {-self.worst_db:.2f} dB at {self.worst_w:.3g} rad/s)")
        else:
            verdict = (f"<span style='color:#b42318'>|F| leaves the band by up to {self.worst_db:.2f} dB "
                       f"at {self.worst_w:.3g} rad/s</span>")
        self.readout.value = f"{name}: {verdict}<br>" + "; ".join(rows)
        self._redraw()
