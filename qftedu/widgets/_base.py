"""Common frame of the course's kernel widgets: controls + one matplotlib figure + a readout.

A widget holds its state as attributes, builds its figure once and changes it in ``update()``
through ``set_data``/``set_offsets``, then calls :meth:`Widget._redraw`. The figure is a plain
matplotlib figure rendered by Agg, shown in the browser by a :class:`~._view.FigureView` (placed
in :attr:`Widget.ui`) to which the kernel sends PNG frames. Before a view is on a page (plain
pytest, nbval, the static site's build) nothing is drawn: the figure is only updated, and
``savefig`` draws it whole.

Sliders whose value a widget sets itself (defaults, presets, fits) are continuous (``step=None``):
a browser snaps a slider's value to min + k·step when it shows it and sends the snapped value
back, so a value off that grid would change just by being displayed (the browser tests caught
this). Their readouts show the value rounded by ``readout_format``.

Drawing only what changes. A widget names the artists its ``update()`` changes
(:meth:`Widget._animate`); they are drawn over a cached image of the rest of the figure (blitting:
the chart, grids and bounds are rendered once, at each full draw), the unchanging text above them
is laid over as an image kept from that draw, and the changed pixels are sent at once as a frame.
A change of anything else (limits, titles, a bound) asks for a full draw (``_redraw(full=True)``).
Changing artists that change seldom (labels that move only with a range slider) can be named with a
``key`` (:meth:`Widget._animate`): they are drawn as an image remade only when the key changes. An axes
whose limits follow the data (:meth:`Widget._follow`) has its ticks, tick labels and grid drawn that
way, keyed by its limits, so that a change of its limits is not a full draw.

Coalescing. A drag sends a slider value per pointer move, faster than a figure can be drawn; each is
applied to the widget's state at once, but ``update()`` for values from the browser runs at most
once every :data:`FRAME_PERIOD` seconds (so the kernel never falls behind a drag), and the latest
values are always drawn. A value that comes to a widget at rest (no update for :data:`REST`
seconds) is drawn while its message is handled, the quickest answer to a first move; during a drag
the update runs after the message is handled, when the kernel has told the browser it is free (so
the browser sends the next value while this one is drawn), and no sooner than FRAME_PERIOD after the
last. Values set by code (a notebook cell, a test) update at once. A widget whose update takes
longer than a frame (the LP shaper solves an LP) sets :attr:`Widget.settle`: a slider's values from
the browser are shown at once by its cheap :meth:`Widget.preview`, and ``update()`` runs when the
drag has rested ``settle`` seconds.
"""
from __future__ import annotations

import asyncio
import html
import itertools
import struct
import time
import zlib

import ipywidgets as widgets
import matplotlib as mpl
import matplotlib.legend
import matplotlib.offsetbox
import matplotlib.text
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

#: Updates from the browser at most this often (s) during a drag: 25 frames a second.
FRAME_PERIOD = 0.04
#: A value from the browser this long (s) after the last update (a widget at rest) is drawn while
#: its message is handled; during a drag, after it (see Widget).
REST = 0.25


def png(rgba: np.ndarray, level: int = 1) -> bytes:
    """An RGBA image (h, w, 4) of uint8 as PNG bytes: no row filter, zlib level ``level``. Five
    times faster than Pillow's encoder on a figure's frames (mostly unchanged, zero pixels), which
    is what a widget's frame costs the kernel most."""
    h, w, _ = rgba.shape
    raw = np.empty((h, 4 * w + 1), dtype=np.uint8)
    raw[:, 0] = 0                                   # filter type 0 (none) for every row
    raw[:, 1:] = rgba.reshape(h, 4 * w)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), level)) + chunk(b"IEND", b""))


def nice_ceil(x: float) -> float:
    """The smallest of 1, 1.5, 2, 3, 5, 7.5 × 10ⁿ at or above x > 0: axis limits that move in
    steps, so that a drag redraws only the changing artists most of the time (see Widget)."""
    e = 10.0 ** np.floor(np.log10(x))
    return float(next(m * e for m in (1.0, 1.5, 2.0, 3.0, 5.0, 7.5, 10.0) if m * e >= x * (1 - 1e-12)))


def nice_limits(lo: float, hi: float, pad: float = 0.15, min_span: float = 0.0):
    """Limits around [lo, hi] with ``pad`` of its width each side, rounded out to multiples of a
    :func:`nice_ceil` step of a sixth of the padded width. The width counts as at least
    ``min_span`` (in the data's unit) and at least 10⁻⁹ of the data's magnitude: a flat line at
    10⁸ gets an axis, not two equal limits (all-zero data gets ±10⁻¹²)."""
    span = max(hi - lo, min_span, 1e-9 * max(abs(lo), abs(hi)), 1e-12)
    q = nice_ceil((1 + 2 * pad) * span / 6.0)
    return float(np.floor((lo - pad * span) / q) * q), float(np.ceil((hi + pad * span) / q) * q)

from . import _layout, _view
from ._view import FigureView


def steady_limits(current, lo: float, hi: float, fill: float = 0.4, **nice):
    """Axis limits for data spanning [lo, hi] that follow it in steps: the ``current`` limits while
    they hold the data and it fills at least ``fill`` of them (its width counted as at least
    ``min_span``, as :func:`nice_limits` counts it), else new :func:`nice_limits` (``nice``: its
    keyword arguments). A drag moving the data a little then redraws only what changes."""
    a, b = (float(v) for v in current)
    span = max(hi - lo, nice.get("min_span", 0.0))
    if a <= lo and hi <= b and span >= fill * (b - a):
        return a, b
    return nice_limits(lo, hi, **nice)


def set_limits(ax, xlim=None, ylim=None):
    """Set an axes' limits (data units) only where they differ from the present ones: setting equal
    limits still marks the figure changed, and a changed figure is drawn whole (see Widget). The
    figure is left as changed or unchanged as it was: a widget finds changed limits by comparing
    them (:meth:`Widget._static_state`), and an axes that follows its data (:meth:`Widget._follow`)
    is not drawn whole for them."""
    fig = ax.get_figure()
    was = (fig.stale, ax.stale) if fig is not None else None
    if xlim is not None and tuple(ax.get_xlim()) != tuple(float(v) for v in xlim):
        ax.set_xlim(*xlim)
    if ylim is not None and tuple(ax.get_ylim()) != tuple(float(v) for v in ylim):
        ax.set_ylim(*ylim)
    if was is not None:
        ax.stale = was[1]          # (True tells the figure too)
        fig.stale = was[0]


def set_text(text, value: str):
    """Set a Text artist's string (a title, an axis label) only if it differs (as :func:`set_limits`)."""
    if text.get_text() != value:
        text.set_text(value)


#: Artists slow to draw (text), kept as an image when they do not change (see Widget._restack).
_SLOW = (mpl.text.Text, mpl.legend.Legend, mpl.offsetbox.OffsetBox)


def _image_of(artists, renderer):
    """The artists drawn alone on a transparent canvas the size of ``renderer``'s, as the pixels
    they cover: (flat indices into the (rows × columns) image, their RGB (float32, (n, 3)), their
    opacity (float32 in [0, 1], (n, 1))), or None if they drew nothing."""
    from matplotlib.backends.backend_agg import RendererAgg

    if not artists:
        return None
    alone = RendererAgg(int(renderer.width), int(renderer.height), renderer.dpi)
    for a in artists:
        a.draw(alone)
    pixels = np.asarray(alone.buffer_rgba()).reshape(-1, 4)
    covered = np.flatnonzero(pixels[:, 3])
    if not covered.size:
        return None
    src = pixels[covered].astype(np.float32)
    return covered, src[:, :3], src[:, 3:] / 255.0


#: Two numbers within this relative distance are one value rounded differently (in its last place).
ROUNDING = 1e-12


def same_number(a: float, b: float) -> bool:
    """Whether ``a`` and ``b`` are one number up to rounding in the last places (:data:`ROUNDING`)."""
    return abs(a - b) <= ROUNDING * max(abs(a), abs(b))


def _rounding(change) -> bool:
    """Whether a control's new value is only the browser's rounding of the present one: a number
    from the browser within 10⁻¹² of it, relatively. A log slider shows its value as a power of
    its base and sends back what it shows, a few units in the last place away, as soon as its page
    opens (the PID explorer then recomputed its whole (k_p, k_i) plane for a k_d moved by 10⁻¹⁶:
    1.8 s before the first drag answered). No drag moves a slider that little."""
    owner, old, new = change["owner"], change["old"], change["new"]
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (old, new))
    return numbers and bool(getattr(owner, "_property_lock", None)) and same_number(old, new)


def _frozen(key):
    """A key (numbers, arrays, strings, nested in tuples or lists) as a value that compares equal
    exactly when the key is the same: numbers by their bits (NaN equal to NaN), arrays by shape and
    bytes."""
    if isinstance(key, (tuple, list)):
        return tuple(_frozen(k) for k in key)
    if isinstance(key, np.ndarray):
        return ("array", key.dtype.str, key.shape, np.ascontiguousarray(key).tobytes())
    if isinstance(key, (int, float, np.number)) and not isinstance(key, bool):
        return np.float64(key).tobytes()
    return key


def _lay_over(renderer, covered, rgb, alpha):
    """Lay an image of artists (:func:`_image_of`: straight alpha, as Agg keeps it) over the
    renderer's pixels: the "over" operator, as drawing the artists there would blend them (to
    within one level of rounding at partly covered pixels)."""
    buf = np.asarray(renderer.buffer_rgba()).reshape(-1, 4)
    dst = buf[covered].astype(np.float32)
    da = dst[:, 3:] / 255.0
    out_a = alpha + da * (1.0 - alpha)
    out = np.empty_like(dst)
    out[:, :3] = (rgb * alpha + dst[:, :3] * (da * (1.0 - alpha))) / np.maximum(out_a, 1e-12)
    out[:, 3:] = 255.0 * out_a
    buf[covered] = np.rint(out).astype(np.uint8)


class Widget:
    """Base class: subclasses build ``self.controls`` and the axes, then call ``self._finish()``."""

    title = ""
    #: None, or the rest (s) a slider drag must make before :meth:`update` runs for values from the
    #: browser, which :meth:`preview` shows meanwhile (for an update slower than a frame).
    settle = None

    def _figure(self, figsize, mosaic):
        """A figure (``figsize`` in inches, at ``figure.dpi``) with axes laid out by
        ``subplot_mosaic(mosaic)``, and the view that shows it; returns the axes dict.

        9.6 inches wide at most, so the figure fits a notebook cell on a laptop screen."""
        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        axes = fig.subplot_mosaic(mosaic)
        self._dynamic, self._layer, self._background, self._static = [], [], None, None
        self._keys, self._following = {}, set()
        self._segments, self._images, self._last_frame = [], {}, None
        self._last_update, self._timer = -1e9, None
        self._dpi = fig.dpi
        fig.canvas.mpl_connect("draw_event", self._on_full_draw)
        self.fig = fig
        self.view = FigureView(fig)
        self.view.on_ready(self._view_ready)
        return axes

    @property
    def _blits(self) -> bool:
        """Whether a view is on a page (then every change is drawn and sent)."""
        return self.view.ratio is not None

    def _view_ready(self, ratio: float):
        """A view is on a page: the figure at its screen's pixel density, drawn whole and sent."""
        if self.fig.dpi != self._dpi * ratio:
            self.fig.set_dpi(self._dpi * ratio)
        self._last_frame = None
        self._redraw(full=True)

    def _animate(self, *artists, key=None):
        """Name artists that :meth:`update` changes: they are drawn over a cached image of the rest
        of the figure (see :meth:`_restack`). With ``key`` (a function of no arguments), they are
        drawn as an image, remade only when ``key()`` differs from its value when the image was made:
        ``key()`` must change whenever anything they show changes."""
        self._dynamic += artists
        if key is not None:
            for a in artists:
                self._keys[id(a)] = key

    def _follow(self, ax):
        """The limits of axes ``ax`` follow the data: the ticks, tick labels and grid of each of its
        axes are drawn as an image remade when that axis' limits change (:meth:`_animate` keyed by
        them: the x axis' grid lines span the axes' height whatever its y limits), and a change of
        its limits is not a full draw."""
        self._following.add(id(ax))
        self._animate(ax.xaxis, key=lambda: tuple(ax.get_xlim()))
        self._animate(ax.yaxis, key=lambda: tuple(ax.get_ylim()))

    def _restack(self):
        """The artists drawn at every frame, in matplotlib's drawing order: per axes, the changing
        ones and every artist drawn after the first of them (a legend, markers, labels, the axes'
        frames above a curve), so that each frame stacks them as a whole draw does; tick marks and
        labels excepted (drawn under curves, unless a changing artist lies below them). They form
        ``self._segments``, runs of artists each drawn at every frame or, for a run of unchanging
        artists holding text (legends, labels: slow to draw), kept as an image made at each full
        draw and laid over the frame in its place (:meth:`_draw_layer`). A run of changing artists
        named with a ``key`` (:meth:`_animate`) is kept as an image too, remade when the key changes.
        All of them are animated: the cached background holds the rest.

        A segment is (artists, how): how is ``"draw"`` (drawn at every frame), ``"kept"`` (an image
        made at each full draw) or a key function (an image remade when its value changes)."""
        if not self._blits:
            return
        dynamic = {id(a) for a in self._dynamic}
        for a in self._layer:
            a.set_animated(False)
        layer, segments = [], []

        def how(a):
            return self._keys.get(id(a), "draw") if id(a) in dynamic else None

        for ax in sorted(self.fig.axes, key=lambda a: a.get_zorder()):
            ticks = {id(ax.xaxis), id(ax.yaxis)} - dynamic
            order = sorted((a for a in ax.get_children() if a is not ax.patch), key=lambda a: a.get_zorder())
            first = next((k for k, a in enumerate(order) if id(a) in dynamic), None)
            if first is None:
                continue
            run = [a for a in order[first:] if id(a) not in ticks]
            layer += run
            for kind, part in itertools.groupby(run, key=how):
                part = list(part)
                if kind is None:
                    kind = "kept" if any(isinstance(a, _SLOW) for a in part) else "draw"
                segments.append((part, kind))
        for a in layer:
            a.set_animated(True)
        self._layer, self._segments, self._images = layer, segments, {}

    def _on_full_draw(self, event):
        """After every full draw: keep the image of the static figure (and what it showed), then
        draw the changing artists on it (a full draw leaves animated artists out). Not for a
        ``savefig``, which draws animated artists itself, on a renderer of its own."""
        if self.fig.canvas.is_saving():
            return
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        self._static = self._static_state()
        renderer = self.fig.canvas.get_renderer()
        self._images = {k: (None, _image_of(part, renderer)) for k, (part, how) in enumerate(self._segments)
                        if how == "kept"}
        self._draw_layer()

    def _draw_layer(self):
        """Draw the layer over the background, segment by segment: the artists, or the image kept
        of them (none yet before the first full draw: then the artists). Drawing a legend marks its
        parts, and so the figure, as changed; the figure is then marked unchanged again, or
        IPython's post-execute hook (run after every widget message) would ask the browser for a
        full draw, whose layer would ask again, for ever."""
        renderer = self.fig.canvas.get_renderer()
        for k, (part, how) in enumerate(self._segments):
            if callable(how):
                key = _frozen(how())
                if k not in self._images or self._images[k][0] != key:
                    self._images[k] = (key, _image_of(part, renderer))
            if how != "draw" and k in self._images:
                if self._images[k][1] is not None:
                    _lay_over(renderer, *self._images[k][1])
            else:
                for a in part:
                    self.fig.draw_artist(a)
        self.fig.stale = False

    def _static_state(self):
        """What the cached background shows besides artists' data: every axes' limits, place,
        titles and labels, and which artists it holds (an artist added or removed, such as new
        contours, changes it); animated artists left out."""
        state = [self.fig.get_size_inches().tolist(), self.fig.dpi]
        for ax in self.fig.axes:
            texts = [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
            limits = () if id(ax) in self._following else (ax.get_xlim(), ax.get_ylim())
            state += [limits, ax.get_position().bounds,
                      [t.get_text() for t in texts if not t.get_animated()],
                      [id(a) for a in ax.get_children() if not a.get_animated()]]
        return state

    def _finish(self, controls, watch=None):
        """Lay out ``controls`` (a list of widgets), the readout and the figure; every control in
        ``watch`` (default: all of them) calls :meth:`update` when its value changes."""
        self.controls = controls
        self.readout = _layout.Readout().add_class("qftedu-readout")
        parts = [widgets.HTML(f"<b>{self.title}</b>").add_class("qftedu-title")] if self.title else []
        parts += [widgets.HBox(controls, layout=_layout.row()).add_class("qftedu-controls"), self.readout]
        parts.append(self.view)
        self.ui = widgets.VBox(parts).add_class("qftedu-widget")
        for c in controls if watch is None else watch:
            if hasattr(c, "value"):
                c.observe(lambda change: None if _rounding(change) else self._changed(change["owner"]),
                          names="value")
        self.fig.tight_layout()
        self._restack()
        self.update()

    def show(self):
        """Display the widget in the notebook."""
        from IPython.display import display

        display(self.ui)

    def _ipython_display_(self):
        self.show()

    def update(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def preview(self):  # pragma: no cover - for widgets with `settle`
        """Show at once, cheaply, what a slider's new value from the browser changes, until the
        update (see :attr:`settle`)."""
        raise NotImplementedError

    def _changed(self, control=None):
        """A control changed: :meth:`update` now, or, for a value from the browser within REST of
        the last update (a drag), from the event loop once this message is handled and at least
        FRAME_PERIOD after the last update (with the latest values)."""
        from_browser = bool(getattr(control, "_property_lock", None))
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            loop = None
        if self.settle is not None and from_browser and loop is not None and getattr(control, "continuous_update", False):
            self.preview()
            if self._timer is not None:
                self._timer.cancel()
            self._timer = loop.call_later(self.settle, self._late_update)
            return
        since = time.monotonic() - self._last_update
        if not from_browser or loop is None or (since >= REST and self._timer is None):
            self._run_update()
        elif self._timer is None:
            self._timer = loop.call_later(max(FRAME_PERIOD - since, 0.0), self._late_update)

    def _run_update(self):
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        self._last_update = time.monotonic()
        self.update()

    def _late_update(self):
        """The coalesced update, run by the event loop: an error is shown in the readout (there is
        no caller to raise it to). The kernel's messages so far (the idle status that lets the
        browser send the next value) are sent first."""
        self._timer = None
        _view.flush_iopub()
        try:
            self._run_update()
        except Exception as err:  # noqa: BLE001
            self.readout.value = f"<b>{html.escape(f'{type(err).__name__}: {err}')}</b>"

    def _redraw(self, full: bool = False):
        """Show the figure's changes: the changing artists over the cached background (blitting),
        or, when ``full`` or anything else changed (:meth:`_static_state`), the whole figure; in
        both cases the frame is sent at once. Nothing is drawn before a view is on a page."""
        if not self._blits:
            return
        canvas = self.fig.canvas
        if full or self._background is None or self.fig.stale or self._static_state() != self._static:
            # (a change of an artist outside the layer marks the figure stale; animated ones do not)
            self._restack()        # (artists may have come or gone)
            canvas.draw()          # renders, and keeps the new background (_on_full_draw)
        else:
            canvas.restore_region(self._background)
            self._draw_layer()
        self._send_frame()

    def _send_frame(self):
        """Send the view the pixels changed since the last frame: the smallest rectangle holding
        them, its unchanged pixels transparent, drawn at its place over what the view shows; or the
        whole image when there is no last frame, its size changed or the rectangle has pixels not
        wholly opaque (a diff frame is drawn over the last, so it can only replace opaque pixels).
        Nothing when no pixel changed."""
        pixels = np.asarray(self.fig.canvas.buffer_rgba())
        buff = pixels.view(np.uint32)[:, :, 0]
        last = self._last_frame
        whole = last is None or last.shape != buff.shape
        if not whole:
            changed = buff != last
            rows = np.flatnonzero(changed.any(axis=1))
            if not rows.size:
                return
            r0, r1 = int(rows[0]), int(rows[-1]) + 1
            cols = np.flatnonzero(changed[r0:r1].any(axis=0))
            box = (slice(r0, r1), slice(int(cols[0]), int(cols[-1]) + 1))
            whole = bool((pixels[box][..., 3] != 255).any())
        if whole:
            out, row, col = buff, 0, 0
            self._last_frame = buff.copy()
        else:
            row, col = box[0].start, box[1].start
            out = np.where(changed[box], buff[box], 0)
            last[box] = buff[box]
        frame = png(np.ascontiguousarray(out).view(np.uint8).reshape((*out.shape, 4)))
        self.view.show_frame(frame, whole, col, row)
