"""Common frame of the course's kernel widgets: controls + one matplotlib figure + a readout.

A widget holds its state as attributes, builds its figure once and changes it in ``update()``
through ``set_data``/``set_offsets`` and ``canvas.draw_idle()``. With the ipympl backend the
figure's canvas is itself a widget and is placed in :attr:`Widget.ui`; with any other backend
(plain pytest) the figure still exists and is updated, it is just not shown.

Sliders whose value a widget sets itself (defaults, presets, fits) are continuous (``step=None``):
a browser snaps a slider's value to min + k·step when it shows it and sends the snapped value
back, so a value off that grid would change just by being displayed (the browser tests caught
this). Their readouts show the value rounded by ``readout_format``.

An ipympl canvas is opened with its size in pixels (:func:`_sized_canvas`). ipympl gives a new
canvas the size (0, 0) and sends the real one only when the browser reports it is ready; the
browser's handler of that change draws the figure's last image first, and when that image failed
to load (seen in JupyterLab under load after *Run All*: "drawImage ... in the 'broken' state") it
throws before the figure is resized, so the figure stays blank. Opened with its size, the figure is
drawn at that size from the start and the later message changes nothing.
"""
from __future__ import annotations

import sys
from contextlib import contextmanager

import ipywidgets as widgets
import matplotlib as mpl
import matplotlib.pyplot as plt

from . import _layout


@contextmanager
def _sized_canvas(figsize):
    """Within this context, an ipympl canvas is created with the size of a ``figsize`` (inches)
    figure at ``figure.dpi``, in CSS pixels, instead of (0, 0). Does nothing unless the ipympl
    backend is loaded (importing it would select it)."""
    backend = sys.modules.get("ipympl.backend_nbagg")
    if backend is None:
        yield
        return
    trait = backend.Canvas.class_traits()["_size"]
    before = trait.default_value
    dpi = mpl.rcParams["figure.dpi"]
    trait.default_value = (figsize[0] * dpi, figsize[1] * dpi)
    try:
        yield
    finally:
        trait.default_value = before


class Widget:
    """Base class: subclasses build ``self.controls`` and the axes, then call ``self._finish()``."""

    title = ""

    def _figure(self, figsize, mosaic):
        """A figure with axes laid out by ``plt.subplot_mosaic(mosaic)``; returns the axes dict.

        9.6 inches wide at most, so the figure fits a notebook cell on a laptop screen."""
        with plt.ioff(), _sized_canvas(figsize):
            fig, axes = plt.subplot_mosaic(mosaic, figsize=figsize)
        canvas = fig.canvas
        if isinstance(canvas, widgets.DOMWidget):
            canvas.header_visible = False
            canvas.toolbar_position = "left"
            canvas.resizable = False
        self.fig = fig
        return axes

    def _finish(self, controls, watch=None):
        """Lay out ``controls`` (a list of widgets), the readout and the figure; every control in
        ``watch`` (default: all of them) calls :meth:`update` when its value changes."""
        self.controls = controls
        self.readout = _layout.Readout().add_class("qftedu-readout")
        parts = [widgets.HTML(f"<b>{self.title}</b>").add_class("qftedu-title")] if self.title else []
        parts += [widgets.HBox(controls, layout=_layout.row()).add_class("qftedu-controls"), self.readout]
        if isinstance(self.fig.canvas, widgets.DOMWidget):
            parts.append(self.fig.canvas)
        self.ui = widgets.VBox(parts).add_class("qftedu-widget")
        for c in controls if watch is None else watch:
            if hasattr(c, "value"):
                c.observe(lambda change: self.update(), names="value")
        self.fig.tight_layout()
        self.update()

    def show(self):
        """Display the widget in the notebook."""
        from IPython.display import display

        display(self.ui)

    def _ipython_display_(self):
        self.show()

    def update(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def _redraw(self):
        self.fig.canvas.draw_idle()
