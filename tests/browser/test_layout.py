"""Every lecture demo fits the projector it is shown on: 1920 × 1080 CSS pixels under Voila.

For each demo, as it opens and after the steps a lecturer takes (:data:`STEPS`): every control lies
inside the screen and shows its whole text (labels, slider readouts, number boxes, every option of
every dropdown), every slider's track is at least :data:`layout.MIN_TRACK_PX` long (so that a drag of
a few pixels moves a parameter by a little, not across its range), the figure is drawn and lies
inside the screen, the readout keeps each number with its unit, and nothing needs scrolling. See
:mod:`layout` for the measurements. Screenshots: ``layout-<demo>[-<step>].png``.
"""
from __future__ import annotations

import re
import time

import pytest

from . import layout
from .test_demos import DEMOS
from .widget_page import page_text, settled, wait_for

SCREEN = {"width": 1920, "height": 1080}


def _choose(option: str):
    """Choose ``option`` (its visible label; ipywidgets writes its spaces as no-break spaces) in the
    dropdown that offers it."""
    def step(page):
        words = r"\s+".join(map(re.escape, option.split()))
        opt = page.locator(".widget-dropdown option", has_text=re.compile(rf"^\s*{words}\s*$")).first
        opt.locator("xpath=..").select_option(label=opt.text_content())
    return step


def _click(name: str):
    def step(page):
        page.locator("button", has_text=re.compile(rf"^\s*{re.escape(name)}\s*$")).first.click()
    return step


#: demo → (name, steps, what they change: "readout" or only "controls"), after which the layout is
#: measured again: the states with the most controls or the longest readout a lecturer is likely to
#: show (type 2: the readout's table of crossings at its longest, two rows).
STEPS = {
    "02-stability": [("type2", [_choose("type 2: k(s+1)²/(s²(s+10)(s+20))")], "readout")],
    "04-bounds": [("margin", [_click("margin")], "readout")],
    "05-loop-shaper": [("lead", [_choose("lead"), _click("add")], "readout")],
    "06-pid-explorer": [("published", [_choose("published 7.03 + 3.89 s + 0.1/s")], "readout")],
    "07-actuator": [("gain", [_choose("1: gain(k=0.003412)")], "controls")],
}


def _check(page, shot):
    settled(page.locator(".qftedu-figure").first, 60)
    m = _steady(page)
    page.screenshot(path=shot)
    found = layout.problems(m)
    assert not found, f"{layout.summary(m)}\n  " + "\n  ".join(found)
    return m


def _steady(page, differ_from=None, timeout=60.0):
    """The page's layout once two measurements half a second apart agree (and, with
    ``differ_from``, differ from that earlier one: the step has reached the page)."""
    last = [layout.measure(page)]

    def still():
        time.sleep(0.5)
        last.append(layout.measure(page))
        del last[:-2]
        return last[0] == last[1] and (differ_from is None or last[1] != differ_from)

    wait_for(still, timeout, "the page to show the step and settle")
    return last[1]


@pytest.mark.parametrize("name", DEMOS)
def test_demo_fits_a_lecture_screen(name, voila, page, shots):
    page.set_viewport_size(SCREEN)
    page.goto(f"{voila}/voila/render/{name}.ipynb", timeout=180_000)
    page.locator(".qftedu-readout").first.wait_for(timeout=180_000)
    m = _check(page, shots / f"layout-{name}.png")
    readout = page.locator(".qftedu-readout").first
    for tag, steps, changes in STEPS.get(name, []):
        before = page_text(readout)
        for step in steps:
            step(page)
        if changes == "readout":      # the kernel has computed the new state
            wait_for(lambda: page_text(readout) != before, 120, f"the readout to change after {tag}")
        _steady(page, differ_from=m)
        m = _check(page, shots / f"layout-{name}-{tag}.png")


def test_every_demo_is_measured_after_its_steps():
    assert set(STEPS) <= set(DEMOS)
