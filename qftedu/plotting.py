"""Drawing helpers: the Nichols chart with its M/N grid, loops on it, and the Nyquist plane.

Every function draws on a matplotlib ``Axes`` it is given (or creates one) and returns the artists
it made, so widgets can update them in place with ``set_data`` instead of redrawing.
Phases are in degrees, magnitudes in dB, frequencies in rad/s.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from . import nichols
from .systems import as_siso, default_frequencies, frequency_response

__all__ = [
    "GRID_M_DB", "GRID_N_DEG", "nichols_chart", "NicholsLine", "plot_loop", "DesignPoints", "design_points", "nyquist_plane",
    "nyquist_data", "compress",
]

#: Closed-loop magnitudes (dB) of the chart's M-contours.
GRID_M_DB = (12, 6, 3, 1, 0.5, 0.25, 0, -1, -3, -6, -12, -20, -40)
#: Closed-loop phases (degrees) of the chart's N-contours (their mirror images are drawn too).
GRID_N_DEG = (-1, -5, -10, -20, -30, -45, -60, -90, -120, -150)

GRID_STYLE = dict(color="0.75", lw=0.6, zorder=0)
CRITICAL_STYLE = dict(marker="+", color="crimson", ms=12, mew=2, ls="none", zorder=5)


def _periods(phase_range):
    """Shifts k·360° that carry the base window −360°…0° over all of ``phase_range``."""
    lo, hi = phase_range
    return [360.0 * k for k in range(int(np.floor(lo / 360.0)) + 1, int(np.ceil(hi / 360.0)) + 1)]


def nichols_chart(ax=None, phase_range=(-360.0, 0.0), mag_range_db=(-30.0, 40.0),
                  m_db=GRID_M_DB, n_deg=GRID_N_DEG, labels=True):
    """Set up ``ax`` as a Nichols chart: M- and N-contours, critical points, axis labels.

    ``phase_range`` (degrees) may span several 360° periods; the grid and the critical points
    (−180° + k·360°, 0 dB) repeat every 360°. ``m_db`` lists the closed-loop magnitudes (dB) of
    the M-contours, ``n_deg`` the closed-loop phases (degrees) of the N-contours. Returns ``ax``.
    """
    if ax is None:
        ax = plt.figure().add_subplot()
    lo, hi = phase_range
    # one artist per family (NaN-separated), so a redraw of the chart costs two lines, not sixty
    mp, mm, np_, nm = [], [], [], []
    for shift in _periods(phase_range):
        for mdb in m_db:
            p, m = nichols.m_contour(10 ** (mdb / 20.0))
            mp += [p + shift, [np.nan]]
            mm += [m, [np.nan]]
            if labels and lo <= -180 + shift <= hi:
                j = np.nanargmax(p) if mdb > 0 else np.nanargmin(np.abs(p + 180 - 60))
                if np.isfinite(m[j]) and mag_range_db[0] < m[j] < mag_range_db[1]:
                    ax.annotate(f"{mdb:g} dB", (p[j] + shift, m[j]), fontsize=7, color="0.5",
                                annotation_clip=True)
        for n in n_deg:
            for nn in (n, -360.0 - n):
                p, m = nichols.n_contour(nn)
                np_ += [p + shift, [np.nan]]
                nm += [m, [np.nan]]
        crit = -180.0 + shift
        if lo <= crit <= hi:
            ax.plot([crit], [0.0], **CRITICAL_STYLE)
    if mp:
        ax.plot(np.concatenate(mp), np.concatenate(mm), **GRID_STYLE)
    if np_:
        ax.plot(np.concatenate(np_), np.concatenate(nm), ls=":", **GRID_STYLE)
    ax.set_xlim(lo, hi)
    ax.set_ylim(*mag_range_db)
    span = hi - lo
    step = 45 if span <= 400 else 90
    ax.set_xticks(np.arange(np.ceil(lo / step) * step, hi + 1e-9, step))
    ax.set_xlabel("open-loop phase (deg)")
    ax.set_ylabel("open-loop magnitude (dB)")
    return ax


class NicholsLine:
    """A curve on a Nichols chart drawn once per 360° period (copies at k·360°, k = −2…2), as one
    line whose copies are separated by NaN (one artist to draw, however many copies).

    ``set_data(phase_deg, mag_db)`` moves every copy, so a widget can update it in place;
    ``get_data()`` gives the unshifted curve. ``lines``: the artists (one Line2D).
    """

    def __init__(self, ax, phase_deg, mag_db, shifts=(-720, -360, 0, 360, 720), **style):
        self.shifts = tuple(float(sh) for sh in shifts)
        self._data = self._unshifted(phase_deg, mag_db)
        self.lines = ax.plot(*self._copies(), **style)

    @staticmethod
    def _unshifted(phase_deg, mag_db):
        phase, mag = np.broadcast_arrays(np.asarray(phase_deg, dtype=float).ravel(),
                                         np.asarray(mag_db, dtype=float).ravel())
        return phase.copy(), mag.copy()

    def _copies(self):
        phase, mag = self._data
        gap = np.array([np.nan])
        x = np.concatenate([part for sh in self.shifts for part in (phase + sh, gap)][:-1])
        y = np.concatenate([part for _ in self.shifts for part in (mag, gap)][:-1])
        return x, y

    def set_data(self, phase_deg, mag_db):
        self._data = self._unshifted(phase_deg, mag_db)
        self.lines[0].set_data(*self._copies())

    def get_data(self):
        """The unshifted curve: (phase in degrees, magnitude in dB)."""
        return self._data[0].copy(), self._data[1].copy()

    def set_visible(self, visible: bool):
        for line in self.lines:
            line.set_visible(visible)


def plot_loop(ax, L, w=None, markers=(), color="C0", label="L(jω)", **style):
    """Draw the open loop ``L`` on a Nichols chart, with dots and labels at ``markers`` (rad/s).

    Returns ``(curve, dots)``, both :class:`NicholsLine` objects that can be updated in place.
    """
    w = default_frequencies(L) if w is None else np.asarray(w, dtype=float)
    phase, mag = nichols.nichols_coordinates(L, w)
    curve = NicholsLine(ax, phase, mag, color=color, label=label, lw=2, **style)
    dots = None
    if len(markers):
        mp, mm = nichols.nichols_coordinates(L, np.asarray(markers, dtype=float))
        dots = NicholsLine(ax, mp, mm, color=color, marker="o", ls="none", ms=5)
        for wk, p, m in zip(markers, mp, mm):
            ax.annotate(f"{wk:.4g}", (p, m), textcoords="offset points", xytext=(4, 4),
                        fontsize=8, color=color)
    return curve, dots


class DesignPoints:
    """The nominal loop's points at the design frequencies, each in the colour of its own bound.

    Point ``i`` takes ``colors[i % len(colors)]`` (default ``f"C{i % 10}"``, the colour
    :meth:`qftedu.bounds.Bounds.plot` gives the bound of frequency ``i``), so a dot is read against
    its own bound. Whether the bound is met is shown by the marker, not the colour: a filled circle
    when met, a large cross when violated. :meth:`legend_handles` gives neutral (grey) legend
    entries for the two markers; :meth:`update` moves the points and switches their markers in place
    (two scatter artists, ``met_artist`` and ``violated_artist``, whose hidden points are NaN).
    """

    MET = dict(marker="o", s=42, edgecolors="k", linewidths=0.8, zorder=6)
    VIOLATED = dict(marker="X", s=110, edgecolors="k", linewidths=0.9, zorder=7)

    def __init__(self, ax, n: int, colors=None, labels=None, fontsize=7):
        self.n = int(n)
        self.colors = [colors[i % len(colors)] if colors else f"C{i % 10}" for i in range(self.n)]
        nan = np.full((self.n, 2), np.nan)
        self.met_artist = ax.scatter(nan[:, 0], nan[:, 1], c=self.colors, label="_nolegend_", **self.MET)
        self.violated_artist = ax.scatter(nan[:, 0], nan[:, 1], c=self.colors, label="_nolegend_", **self.VIOLATED)
        self.labels = [] if labels is None else [
            ax.annotate(f"{x:g}", (np.nan, np.nan), fontsize=fontsize, xytext=(5, 4), textcoords="offset points")
            for x in labels]
        self.met = np.zeros(self.n, dtype=bool)

    @property
    def artists(self):
        return [self.met_artist, self.violated_artist, *self.labels]

    def update(self, phase_deg, mag_db, met):
        """Move the points to (``phase_deg``, ``mag_db``) and mark each met (circle) or violated (cross)."""
        xy = np.c_[np.asarray(phase_deg, dtype=float), np.asarray(mag_db, dtype=float)]
        self.met = np.asarray(met, dtype=bool).reshape(self.n)
        hide = np.full_like(xy, np.nan)
        self.met_artist.set_offsets(np.where(self.met[:, None], xy, hide))
        self.violated_artist.set_offsets(np.where(self.met[:, None], hide, xy))
        for lab, (x, y) in zip(self.labels, xy):
            lab.xy = (x, y)

    @staticmethod
    def legend_handles(met="bound met", violated="bound violated"):
        """Grey proxy artists for a legend: the circle (met) and the cross (violated)."""
        from matplotlib.lines import Line2D

        return [Line2D([], [], ls="none", marker="o", ms=6, mfc="0.6", mec="k", label=met),
                Line2D([], [], ls="none", marker="X", ms=9, mfc="0.6", mec="k", label=violated)]


def design_points(ax, phase_deg, mag_db, met, colors=None, labels=None, **kw):
    """Draw a :class:`DesignPoints` at (``phase_deg``, ``mag_db``) with the verdicts ``met``; returns it."""
    dots = DesignPoints(ax, len(np.atleast_1d(met)), colors=colors, labels=labels, **kw)
    dots.update(phase_deg, mag_db, met)
    return dots


def compress(z, radius=None):
    """Map Nyquist-plane points so that |z| beyond ``radius`` is drawn on a log scale.

    Points with |z| ≤ radius are unchanged; beyond it the distance becomes
    radius·(1 + ln(|z|/radius)), keeping the direction. ``radius=None`` returns z unchanged.
    """
    z = np.asarray(z, dtype=complex)
    if radius is None:
        return z
    r = np.abs(z)
    scale = np.where(r > radius, radius * (1.0 + np.log(np.maximum(r, radius) / radius)) / np.maximum(r, 1e-300), 1.0)
    return z * scale


def nyquist_data(L, w=None, radius=None):
    """Nyquist curve of L for ω ≥ 0 (and its mirror for ω ≤ 0), optionally :func:`compress`-ed.

    Returns ``(positive, negative)`` complex arrays. Frequencies on imaginary-axis poles are
    skipped.
    """
    r = as_siso(L)
    w = default_frequencies(r) if w is None else np.asarray(w, dtype=float)
    d = np.polyval(r.den, 1j * w)
    w = w[np.abs(d) > 0]
    z = frequency_response(r, w)
    return compress(z, radius), compress(np.conj(z), radius)


def nyquist_plane(ax=None, lim=2.5, unit_circle=True):
    """Set up ``ax`` as a Nyquist plane centred near −1: equal aspect, axes, the critical point."""
    if ax is None:
        ax = plt.figure().add_subplot()
    ax.axhline(0, color="0.6", lw=0.8, zorder=0)
    ax.axvline(0, color="0.6", lw=0.8, zorder=0)
    if unit_circle:
        t = np.linspace(0, 2 * np.pi, 361)
        ax.plot(np.cos(t), np.sin(t), color="0.8", lw=0.6, zorder=0)
    ax.plot([-1.0], [0.0], **CRITICAL_STYLE)
    ax.set_xlim(-lim - 0.5, lim - 0.5)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Re L(jω)")
    ax.set_ylabel("Im L(jω)")
    return ax


def two_dof_diagram(ax=None):
    """Draw the two-degree-of-freedom QFT loop: prefilter F, controller K, uncertain plant G(p, s),
    with the reference r, output y, disturbances at the plant input (d_i) and output (d_o), and
    sensor noise n added to the measured output in the feedback path."""
    from matplotlib.patches import Circle, FancyBboxPatch

    if ax is None:
        ax = plt.figure(figsize=(8, 2.6)).add_subplot()
    ax.set_xlim(0, 10.6)
    ax.set_ylim(-1.9, 1.6)
    ax.axis("off")
    arrow = dict(arrowstyle="-|>", color="k", lw=1.2, shrinkA=0, shrinkB=0)

    def box(x, label):
        ax.add_patch(FancyBboxPatch((x - 0.55, -0.35), 1.1, 0.7, boxstyle="round,pad=0.05", fc="#eef4fb", ec="k"))
        ax.text(x, 0, label, ha="center", va="center", fontsize=12)

    def junction(x, signs, y=0.0):
        ax.add_patch(Circle((x, y), 0.16, fc="w", ec="k"))
        for txt, dx, dy in signs:
            ax.text(x + dx, y + dy, txt, fontsize=9)

    def link(x0, y0, x1, y1):
        ax.annotate("", (x1, y1), (x0, y0), arrowprops=arrow)

    ax.text(0.05, 0.12, "r", fontsize=12)
    link(0.0, 0, 0.95, 0)
    box(1.5, "F(s)")
    link(2.05, 0, 2.84, 0)
    junction(3.0, [("+", -0.35, 0.12), ("−", 0.05, -0.5)])
    link(3.16, 0, 3.95, 0)
    box(4.5, "K(s)")
    link(5.05, 0, 5.64, 0)
    junction(5.8, [("+", -0.35, 0.12), ("+", 0.05, 0.25)])
    ax.text(5.72, 1.25, "$d_i$", fontsize=11)
    link(5.8, 1.2, 5.8, 0.16)
    link(5.96, 0, 6.55, 0)
    box(7.3, "G(p, s)")
    ax.patches[-1].set_width(1.5)
    ax.patches[-1].set_x(6.55)
    link(8.05, 0, 8.64, 0)
    junction(8.8, [("+", -0.35, 0.12), ("+", 0.05, 0.25)])
    ax.text(8.72, 1.25, "$d_o$", fontsize=11)
    link(8.8, 1.2, 8.8, 0.16)
    link(8.96, 0, 10.3, 0)
    ax.text(10.3, 0.12, "y", fontsize=12)
    # feedback path: the sensor adds its noise n to y before the comparison with F r
    ax.plot([9.6, 9.6, 6.76], [0, -0.9, -0.9], color="k", lw=1.2)
    link(6.76, -0.9, 6.46, -0.9)
    junction(6.3, [("+", 0.2, 0.12), ("+", 0.1, -0.5)], y=-0.9)
    ax.text(6.22, -1.85, "$n$", fontsize=11)
    link(6.3, -1.6, 6.3, -1.06)
    ax.plot([6.14, 3.0], [-0.9, -0.9], color="k", lw=1.2)
    link(3.0, -0.9, 3.0, -0.16)
    return ax
