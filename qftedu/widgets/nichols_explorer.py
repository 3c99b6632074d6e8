"""Chapter 02 widget: an M-circle and an N-circle in the Nyquist plane beside their Nichols contours,
with a loop whose gain is a slider and whose closed-loop peak is read off the chart."""
from __future__ import annotations

import control
import ipywidgets as widgets
import numpy as np

from .. import nichols, plotting
from ..systems import frequency_response
from . import _layout
from ._base import Widget

__all__ = ["NicholsExplorer"]


class NicholsExplorer(Widget):
    """M/N circles ↔ M/N contours, and Mp, ω_p and bandwidth of the loop k·L1(s).

    Controls: ``M_db`` (closed-loop magnitude of the highlighted M-circle, dB), ``N_deg``
    (closed-loop phase of the N-circle, degrees) and ``gain`` (k, linear). State after each update:
    ``M`` (linear), ``Mp``, ``wp`` (rad/s) and ``bw`` (rad/s), or ``None`` when the closed loop is
    unstable.
    """

    title = "M- and N-circles on the Nyquist plane and the Nichols chart"

    def __init__(self, loop=None, gain=1.0, M_db=1.58, N_deg=-45.0):
        s = control.tf("s")
        self.base = 5 / (s * (s + 1) * (s + 5)) if loop is None else loop
        self.w = np.geomspace(1e-2, 1e2, 600)
        self.base_resp = frequency_response(self.base, self.w)
        self.base_phase, self.base_mag = nichols.nichols_coordinates(self.base, self.w)

        self.M_db = widgets.FloatSlider(value=M_db, min=-12, max=12, step=0.01, description="M (dB)",
                                        continuous_update=True, readout_format=".2f", layout=_layout.slider())
        self.N_deg = widgets.FloatSlider(value=N_deg, min=-175, max=-5, step=1, description="N (deg)",
                                        layout=_layout.slider())
        self.gain = widgets.FloatLogSlider(value=gain, base=10, min=-1, max=1, step=None,
                                           description="gain k", readout_format=".3g", layout=_layout.slider())

        axes = self._figure(_layout.figsize((9.6, 4.4), (1880, 700)), [["nyquist", "nichols", "nichols"]])
        ax_nq, ax_n = axes["nyquist"], axes["nichols"]
        plotting.nyquist_plane(ax_nq, lim=2.5)
        ax_nq.set_title("Nyquist plane")
        plotting.nichols_chart(ax_n, mag_range_db=(-30, 30))
        ax_n.set_title("Nichols chart")
        nan = np.array([np.nan])
        self.m_circle_line, = ax_nq.plot(nan, nan, color="C3", lw=2, label="M-circle")
        self.n_circle_line, = ax_nq.plot(nan, nan, color="C2", lw=2, ls="--", label="N-circle")
        self.nyquist_line, = ax_nq.plot(nan, nan, color="C0", lw=2, label="k·L₁(jω)")
        ax_nq.legend(loc="upper left", fontsize=8)
        self.m_contour = plotting.NicholsLine(ax_n, nan, nan, color="C3", lw=2, label="M-contour")
        self.n_contour = plotting.NicholsLine(ax_n, nan, nan, color="C2", lw=2, ls="--", label="N-contour")
        self.loop_line = plotting.NicholsLine(ax_n, nan, nan, color="C0", lw=2, label="k·L₁(jω)")
        self.peak_contour = plotting.NicholsLine(ax_n, nan, nan, color="C1", lw=1, ls=":", label="Mp contour")
        self.peak_dot = plotting.NicholsLine(ax_n, nan, nan, color="C1", marker="o", ls="none")
        ax_n.legend(loc="upper left", fontsize=8)
        self._animate(self.m_circle_line, self.n_circle_line, self.nyquist_line,
                      *(line for c in (self.m_contour, self.n_contour, self.loop_line, self.peak_contour, self.peak_dot)
                        for line in c.lines))
        self._finish([self.M_db, self.N_deg, self.gain])

    @property
    def loop(self):
        """The current loop k·L1 as a TransferFunction."""
        return self.gain.value * self.base

    def update(self):
        self.M = 10 ** (self.M_db.value / 20.0)
        t = np.linspace(0, 2 * np.pi, 361)
        if abs(self.M - 1.0) < 1e-12:
            self.m_circle_line.set_data([-0.5, -0.5], [-50, 50])
            m_text = "M = 1: the line Re L = −1/2"
        else:
            c, r = nichols.m_circle(self.M)
            self.m_circle_line.set_data(c.real + r * np.cos(t), r * np.sin(t))
            m_text = f"M = {self.M:.3g} ({self.M_db.value:+.2f} dB): centre {c.real:.3f}, radius {r:.3f}"
        cn, rn = nichols.n_circle(self.N_deg.value)
        self.n_circle_line.set_data(cn.real + rn * np.cos(t), cn.imag + rn * np.sin(t))
        self.m_contour.set_data(*nichols.m_contour(self.M))
        self.n_contour.set_data(*nichols.n_contour(self.N_deg.value))

        k = self.gain.value
        z = k * self.base_resp
        self.nyquist_line.set_data(z.real, z.imag)
        self.loop_line.set_data(self.base_phase, self.base_mag + 20 * np.log10(k))
        try:
            self.Mp, self.wp = nichols.closed_loop_peak(self.loop)
            self.bw = nichols.bandwidth(self.loop)
        except ValueError:
            self.Mp = self.wp = self.bw = None
        if self.Mp is None:
            self.peak_contour.set_data([np.nan], [np.nan])
            self.peak_dot.set_data([np.nan], [np.nan])
            loop_text = f"k = {k:.3g}: the closed loop is <b>unstable</b>, so there is no peak to read"
        else:
            self.peak_contour.set_data(*nichols.m_contour(self.Mp))
            at_end = self.wp == 0 or np.isinf(self.wp)   # the loop's point there is off the chart
            self.peak_dot.set_data(*([np.nan], [np.nan]) if at_end
                                   else nichols.nichols_coordinates(self.loop, [self.wp]))
            where = (", no resonance (the largest gain is at ω = 0)" if self.wp == 0 else " approached as ω → ∞"
                     if at_end else f" at ω<sub>p</sub> = {self.wp:.3f} rad/s")
            loop_text = (f"k = {k:.3g}: Mp = {self.Mp:.3f} ({20 * np.log10(self.Mp):.2f} dB){where}; "
                         f"bandwidth {self.bw:.3f} rad/s")
        self.readout.value = (f"{m_text}<br>N = {self.N_deg.value:.0f}°: centre (−0.5, {cn.imag:.3f}), "
                              f"radius {rn:.3f}<br>{loop_text}")
        self._redraw()
