"""The course's widgets as stills, for the static site: run inside each kernel the build starts.

A page of the static site has no kernel and loads nothing from a network, so a live widget (an
``application/vnd.jupyter.widget-view+json`` output, drawn by a widget manager from a CDN) would
show nothing. :func:`install` registers, in the kernel's IPython, a display printer for every
ipywidget: when a chapter shows a course widget (``explorer.show()`` displays ``explorer.ui``),
the cell gets, instead of the live view,

- an HTML output: the widget's title, its readout (``.qftedu-readout``, the numbers it shows when
  it opens) and a note that the controls move in JupyterLab (``make lab``);
- the widget's figure as it first appears, displayed as every other figure of the page is (an
  inline PNG).

An ipywidget that belongs to no course widget cannot be shown on a static page: displaying one
raises, so the cell shows a traceback and the build fails.

The build loads this file with IPython's ``exec_lines`` (see ``tools/build_site.py``); it needs
nothing but IPython, ipywidgets and qftedu.
"""
from __future__ import annotations

import gc
import html

#: The line under a still: where the widget moves.
NOTE = ("A still of this widget as it first appears. Its controls move the figure when the chapter "
        "runs in JupyterLab (<code>make lab</code>).")


def course_widget(view):
    """The course widget (a :class:`qftedu.widgets._base.Widget`) whose ``ui`` is ``view``, or
    None. Course widgets keep no registry of their instances: the garbage collector's list of
    live objects is searched (a page shows a handful of widgets; a search takes milliseconds)."""
    from qftedu.widgets._base import Widget

    return next((o for o in gc.get_objects() if isinstance(o, Widget) and getattr(o, "ui", None) is view), None)


def still_html(widget) -> str:
    """The HTML shown above a widget's still: its title, its readout and :data:`NOTE`."""
    title = f'<b class="qftedu-title">{html.escape(widget.title)}</b>' if widget.title else ""
    return (f'<div class="qftedu-still">{title}<div class="qftedu-readout">{widget.readout.value}</div>'
            f'<p class="qftedu-still-note">{NOTE}</p></div>')


def show_still(view) -> None:
    """Display the still of the course widget whose ``ui`` is ``view`` (the printer :func:`install`
    registers for ipywidgets)."""
    from IPython.display import HTML, display

    widget = course_widget(view)
    if widget is None:
        raise ValueError(f"a {type(view).__name__} widget that belongs to no course widget: "
                         "the static site cannot show it (no kernel, no widget manager)")
    display(HTML(still_html(widget)))
    display(widget.fig)


def install() -> None:
    """Show every ipywidget displayed in this IPython as a still (:func:`show_still`)."""
    import ipywidgets
    from IPython import get_ipython

    get_ipython().display_formatter.ipython_display_formatter.for_type(ipywidgets.Widget, show_still)
