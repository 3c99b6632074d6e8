"""Sizes of the widgets' controls and figures, for the two places they are shown.

- **A notebook cell** (JupyterLab on a laptop): a JupyterLab window 1400 pixels wide with the file
  browser open leaves an output area about 970 px wide, so a figure is at most
  :data:`NOTEBOOK_WIDTH_IN` inches wide at the course style's 100 dpi.
- **A lecture screen** (the demos under Voila, ``qftedu.setup(lecture=True)``): a projector of
  :data:`LECTURE_SCREEN` CSS pixels, the whole demo (heading, controls, readout, figure) on it without
  scrolling. A widget gives its lecture figure size in CSS pixels (:func:`figsize`), chosen so that the
  figure takes the height the rest leaves; the lecture stylesheet (``qftedu.LECTURE_CSS``) sets the
  CSS variables below to their lecture values.

Controls size themselves to the room they get instead of fixed pixel widths (which a larger lecture
font overflowed: a dropdown cut to "le", a slider with no track): sliders share the width of their
row (:func:`slider`), at least ``--qftedu-slider-min`` wide, so that their tracks stay long enough to
drag; dropdowns and buttons are as wide as their longest text (:func:`fit`). A readout
(:class:`Readout`) keeps each number on one line with its unit.
"""
from __future__ import annotations

import re

import ipywidgets as widgets
import matplotlib as mpl
import traitlets

#: The lecture screen the demos are laid out for (CSS pixels).
LECTURE_SCREEN = (1920, 1080)
#: The widest figure a notebook cell shows whole on a laptop (inches at the notebook's 100 dpi).
NOTEBOOK_WIDTH_IN = 9.6
#: The widest lecture figure: the screen less Voila's margins and the figure's frame (CSS pixels).
LECTURE_WIDTH_PX = 1880

_state = {"lecture": False}


def set_lecture(on: bool) -> None:
    """Lay widgets built from now on out for a lecture screen (``qftedu.setup`` calls this)."""
    _state["lecture"] = bool(on)


def lecture() -> bool:
    """Whether widgets are laid out for a lecture screen."""
    return _state["lecture"]


def pick(notebook, lecture_value):
    """``lecture_value`` on a lecture screen, else ``notebook`` (for example two mosaics)."""
    return lecture_value if lecture() else notebook


def figsize(notebook, lecture_px) -> tuple[float, float]:
    """A widget's figure size in inches: ``notebook`` (inches, at most :data:`NOTEBOOK_WIDTH_IN` wide)
    in a notebook; on a lecture screen ``lecture_px`` (width, height in CSS pixels) at the current
    ``figure.dpi``."""
    if not lecture():
        if notebook[0] > NOTEBOOK_WIDTH_IN + 1e-9:
            raise ValueError(f"a notebook figure {notebook[0]} in wide does not fit a laptop's cell "
                             f"({NOTEBOOK_WIDTH_IN} in)")
        return tuple(map(float, notebook))
    w, h = lecture_px
    if w > LECTURE_WIDTH_PX:
        raise ValueError(f"a lecture figure {w} px wide does not fit the screen ({LECTURE_WIDTH_PX} px)")
    dpi = mpl.rcParams["figure.dpi"]
    return (w / dpi, h / dpi)


def font(points: float) -> float:
    """A figure's small text (legends, annotations): ``points`` in a notebook, scaled with the lecture
    style's larger ``font.size`` on a lecture screen."""
    return points * (mpl.rcParams["font.size"] / 10.0 if lecture() else 1.0)


# ---- controls -------------------------------------------------------------------------------------
def row() -> widgets.Layout:
    """A row of controls that wraps onto the next line when they do not fit."""
    return widgets.Layout(flex_flow="row wrap", align_items="center", width="100%")


#: A slider's basis width (a CSS length): three to a lecture screen's row, two to a notebook cell's.
BASIS = "var(--qftedu-slider-basis, 440px)"
#: A wider basis: two sliders to a row on a lecture screen too (four sliders: two rows of two).
WIDE = "var(--qftedu-slider-basis-wide, 440px)"


def slider(basis: str = BASIS) -> widgets.Layout:
    """A slider that shares its row's width with the others, each at least ``--qftedu-slider-min``
    wide and ``basis`` wide before the row's remaining room is shared out."""
    return widgets.Layout(flex=f"1 1 {basis}", width="auto", min_width="var(--qftedu-slider-min, 400px)")


def group() -> widgets.Layout:
    """A box of a slider (:func:`in_group`) and its number box (:func:`number`), sized as a slider
    and a number box side by side. Give it the class ``qftedu-group``: on a lecture screen a group
    whose sliders are all hidden is then hidden too, leaving its room to the others."""
    return widgets.Layout(flex="1 1 calc(var(--qftedu-group-slider-min, 360px) + var(--qftedu-number-width, 100px))",
                          width="auto", overflow="visible", align_items="center")


def in_group() -> widgets.Layout:
    """A slider in a :func:`group` (its label and track, no readout: the number box is the readout):
    the room its number box leaves, at least ``--qftedu-group-slider-min``."""
    return widgets.Layout(flex="1 1 auto", width="auto", min_width="var(--qftedu-group-slider-min, 360px)")


def fit() -> widgets.Layout:
    """A dropdown or button as wide as its longest text (never wider than its row)."""
    return widgets.Layout(width="max-content", max_width="100%", flex="0 0 auto")


def number() -> widgets.Layout:
    """A number box wide enough for a value like 1.18007e+06."""
    return widgets.Layout(width="var(--qftedu-number-width, 100px)", flex="0 0 auto")


#: A slider label as wide as its text (parameter names differ in length: "k", "ω_max (rad/s)").
LABEL_FITS = {"description_width": "initial"}


# ---- readouts ------------------------------------------------------------------------------------
_UNITS = r"(?:dB|rad/s|deg|%|°|Hz|s\b|ms\b)"
_BIND = [
    (re.compile(r"(?<=[\d∞)])(?:</b>)? (?=" + _UNITS + ")"), lambda m: m.group(0)[:-1] + "\u00a0"),
    (re.compile(r"(?<=\S) = (?=[−+\-\d(<])"), lambda m: "\u00a0=\u00a0"),
    (re.compile(r"(?<=[\d)]) ([×·]) (?=[\d(])"), lambda m: f"\u00a0{m.group(1)}\u00a0"),
]


def keep_units(html: str) -> str:
    """``html`` with a no-break space between each number and its unit ("3.1 dB", "2 rad/s",
    "45 deg"), and around "=" before a number, so that a readout never breaks a line inside them."""
    for pattern, repl in _BIND:
        html = pattern.sub(repl, html)
    return html


class Readout(widgets.HTML):
    """An HTML readout whose page text keeps every number with its unit (:func:`keep_units`).

    Its ``value`` stays as the widget wrote it; only what is sent to the page is changed."""

    value = traitlets.Unicode(help="the readout's HTML").tag(sync=True, to_json=lambda v, w: keep_units(v))
