"""Drive a course widget in the browser with Playwright and compare it with the same widget in
the test's own process.

A widget's readout (``.qftedu-readout``, see :class:`qftedu.widgets._base.Widget`) is what its
kernel computed; :func:`text` reduces the readout HTML of the test's own copy of the widget to the
characters a browser shows, so the two can be compared exactly. :class:`Steps` applies the same
user actions to both: in the page (typing a value into a slider's readout, choosing an option,
pressing a button) and on the local widget (setting the control's value, clicking the button).
"""
from __future__ import annotations

import base64
import html
import io
import math
import re
import time

import numpy as np

#: Text a page shows while a widget has not rendered, or failed to.
BROKEN = ["Loading widget", "Error displaying widget", "Traceback", "Error rendering"]


def text(readout_html: str) -> str:
    """The visible characters of a readout's HTML, without whitespace (as :func:`page_text`)."""
    s = re.sub(r"<(br|/td|/tr|/p|/div|/li)\b[^>]*>", " ", readout_html)
    s = re.sub(r"<[^>]+>", "", s)
    return re.sub(r"\s+", "", html.unescape(s))


def page_text(locator) -> str:
    return re.sub(r"\s+", "", locator.inner_text())


def labelled(scope, kind: str, label: str):
    """The control of ipywidgets class ``widget-<kind>`` (slider, dropdown, text, ...) whose
    description is ``label``."""
    page = getattr(scope, "page", scope)     # a filter's inner locator is relative: start it at the page
    lab = page.locator("label.widget-label", has_text=re.compile(rf"^\s*{re.escape(label)}\s*$"))
    return scope.locator(f".widget-{kind}").filter(has=lab).first


def png(figure) -> np.ndarray:
    """The image an ipympl figure shows (its canvas, as the kernel drew it) as an RGB float array
    on white. Read from the canvas, not from a screenshot of the page: what lies over the figure
    or beside it (a toolbar shown under the mouse, a notification) does not count."""
    import matplotlib.image

    url = figure.locator("canvas").first.evaluate("c => c.toDataURL('image/png')")
    if url == "data:,":                             # a canvas of no size yet: nothing drawn
        return np.ones((0, 0, 3))
    rgba = matplotlib.image.imread(io.BytesIO(base64.b64decode(url.split(",", 1)[1])), format="png")
    if rgba.shape[-1] == 3:
        return rgba
    alpha = rgba[..., 3:]
    return rgba[..., :3] * alpha + (1 - alpha)     # an empty canvas is transparent: white


def changed_fraction(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels that differ between two images (1 if the sizes differ or they are empty)."""
    if a.shape != b.shape or a.size == 0:
        return 1.0
    return float(np.mean(np.any(np.abs(a - b) > 1e-3, axis=-1)))


def settled(figure, timeout: float) -> np.ndarray:
    """Wait until the figure is drawn (over 2 % of its pixels not white) and two images of it half
    a second apart agree; returns the last."""
    shots = [png(figure)]
    seen = []

    def still():
        time.sleep(0.5)
        shots.append(png(figure))
        drawn = float(np.mean(np.any(shots[-1] < 0.95, axis=-1))) if shots[-1].size else 0.0
        change = changed_fraction(shots[-2], shots[-1])
        seen.append(f"{shots[-1].shape[1]}x{shots[-1].shape[0]} drawn {drawn:.3f} changed {change:.4f}")
        del shots[:-2]
        return drawn > 0.02 and change == 0.0

    try:
        wait_for(still, timeout, "the figure to be drawn and still")
    except AssertionError as e:
        raise AssertionError(f"{e}; the last images: " + "; ".join(seen[-6:])) from None
    return shots[-1]


def wait_for(predicate, timeout: float, what: str):
    """Poll ``predicate`` (returning a true value when done) until ``timeout`` seconds."""
    t0 = time.monotonic()
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.2)


def wait_readout(readout, expected: str, timeout: float, what: str):
    """Wait until the page's readout shows ``expected`` (as :func:`text` gives it)."""
    try:
        wait_for(lambda: page_text(readout) == expected, timeout, what)
    except AssertionError as e:
        raise AssertionError(f"{e}\n  expected {expected}\n  page     {page_text(readout)}") from None


class Steps:
    """The same user actions on a widget in the page (``scope``: a Playwright locator around it)
    and on the local widget ``local`` (the same class, built by the same code)."""

    def __init__(self, scope, local):
        self.scope, self.local = scope, local

    def type_slider(self, label: str, value, control):
        """Type ``value`` into the readout of the slider labelled ``label`` and press Enter.

        The page snaps a typed value to the slider's steps (for a log slider, steps of the
        exponent): give values on that grid, or the page and ``control`` will differ."""
        box = labelled(self.scope, "slider", label).locator(".widget-readout")
        box.click()
        box.press("Control+a")
        box.type(str(value))
        box.press("Enter")
        control.value = value

    def type_text(self, index: int, value, control, timeout: float = 30.0):
        """Type ``value`` into the ``index``-th number box (a FloatText) and press Enter, once the box
        shows the value the kernel gave it (an earlier action, such as choosing the element to edit,
        may still be on its way; typed before it arrives, the value would be overwritten)."""
        box = self.scope.locator(".widget-text input").nth(index)

        def synced():
            try:
                return math.isclose(float(box.input_value()), control.value, rel_tol=1e-9)
            except ValueError:
                return False

        wait_for(synced, timeout, f"the number box to show {control.value}")
        box.fill(str(value))
        box.press("Enter")
        control.value = value

    def choose(self, option: str, control, value=None):
        """Choose ``option`` (its visible label) in the dropdown that offers it; ``value``: the
        control's value for that option (default: the label itself). ipywidgets writes the
        labels' spaces as no-break spaces."""
        words = r"\s+".join(map(re.escape, option.split()))
        opt = self.scope.locator(".widget-dropdown option", has_text=re.compile(rf"^\s*{words}\s*$")).first
        opt.locator("xpath=..").select_option(label=opt.text_content())
        control.value = option if value is None else value

    def click(self, name: str, button):
        """Press the button showing ``name``."""
        self.scope.locator("button", has_text=re.compile(rf"^\s*{re.escape(name)}\s*$")).first.click()
        button.click()


def drive(page, scope, local, action, shot, timeout: float = 30.0):
    """The common course of a browser test of one widget: the page's first readout must equal the
    local widget's, the page must show no broken widget and its figure must be drawn whole (at the
    figure's aspect ratio); apply ``action`` (see :mod:`actions`) to both; the page's readout must
    then show what the local widget computes and its figure must change; run the action's own
    check. Screenshots ``<shot>-before.png`` and ``<shot>-after.png``, and
    ``<shot>-failed.png`` when a check fails."""
    try:
        readout = scope.locator(".qftedu-readout").first
        figure = scope.locator(".qftedu-figure").first
        figure.wait_for()
        wait_readout(readout, text(local.readout.value), timeout, "the first readout")
        scope.scroll_into_view_if_needed()
        before = settled(figure, timeout)
        (w, h), (w_in, h_in) = before.shape[1::-1], local.fig.get_size_inches()
        assert w >= 400 and abs(h - w * h_in / w_in) <= 1, f"the figure shows {w}x{h} pixels, not {w_in}x{h_in} in"
        shown = page.inner_text("body")
        assert not [b for b in BROKEN if b in shown], f"the page shows {[b for b in BROKEN if b in shown]}"
        page.screenshot(path=f"{shot}-before.png", full_page=True)

        check = action(Steps(scope, local), local)
        wait_readout(readout, text(local.readout.value), timeout, "the readout to show what the kernel computes")
        wait_for(lambda: changed_fraction(before, png(figure)) > 1e-3, timeout, "the figure to change")
        settled(figure, timeout)
        page.screenshot(path=f"{shot}-after.png", full_page=True)
        check(page_text(readout))
    except Exception:
        page.screenshot(path=f"{shot}-failed.png", full_page=True)
        raise
