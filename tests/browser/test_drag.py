"""Real pointer drags on the loop shaper's slider handles (demo 05 under Voila, Chromium): after
every drag the handle, the number box, the element list, the readout and the figure agree, also
when a drag returns the handle to a place it had before (issue 16: the old echo filter ignored
such moves, leaving the figure at the old value while the handle showed the new one).

The handle's position is read from the page (noUiSlider's ``aria-valuetext``: the slider's own
value, the exponent of 10 on a log slider); the readout is compared with the same widget built in
this process and given the value the page's number box shows.
"""
from __future__ import annotations

import math

import pytest

from qftedu import shaping

from . import drag
from .test_demos import local_demo
from .widget_page import labelled, page_text, settled, text, wait_for

#: Drags (CSS pixels) of the gain's handle: back and forth over the same places, small and large.
MOVES = [14, -14, 14, -14, 6, 6, -12, 30, -30, 3, -3, 20]


@pytest.fixture
def shaper(voila, page):
    page.add_init_script(drag.FRAME_CLOCK)
    page.goto(f"{voila}/voila/render/05-loop-shaper.ipynb", timeout=180_000)
    page.locator(".qftedu-readout").first.wait_for(timeout=180_000)
    figure = page.locator(".qftedu-figure").first
    settled(figure, 60)
    return page, figure


def test_every_drag_moves_handle_box_list_readout_and_figure_together(shaper, shots):
    page, figure = shaper
    local = local_demo("05-loop-shaper")
    slider = labelled(page, "slider", "k")
    handle = drag.handle(slider)
    box = page.locator(".widget-text input").first
    readout = page.locator(".qftedu-readout").first
    before = float(handle.get_attribute("aria-valuetext"))
    try:
        for n, dx in enumerate(MOVES):
            frames = len(drag.clocks(page)[1])
            drag.drag(page, slider, dx, steps=3)
            drag.quiet(page, 0.5)
            exponent = float(handle.get_attribute("aria-valuetext"))
            k_handle = 10 ** exponent
            # the number box and the element list show the handle's value
            wait_for(lambda: math.isclose(float(box.input_value()), k_handle, rel_tol=1e-9), 10,
                     f"the number box to show k = {k_handle} after drag {n}")
            k = float(box.input_value())
            label = page.locator(".widget-dropdown select").nth(1).evaluate("s => s.options[s.selectedIndex].text")
            assert " ".join(label.split()) == f"1: {shaping.gain(k)}", (n, label)
            # the readout is what the kernel computes for that k
            local.texts[0].value = k
            wait_for(lambda: page_text(readout) == text(local.readout.value), 10, f"the readout after drag {n}")
            # the figure was redrawn when the value moved
            if exponent != before:
                assert len(drag.clocks(page)[1]) > frames, f"drag {n} moved k to {k:g} but the figure did not change"
            before = exponent
        # at rest, the figure is not redrawn (no loop of draws between kernel and browser)
        drag.quiet(page, 0.5)
        frames = len(drag.clocks(page)[1])
        page.wait_for_timeout(2000)
        assert len(drag.clocks(page)[1]) == frames, "the figure keeps being redrawn at rest"
        page.screenshot(path=shots / "drag-loop-shaper.png", full_page=True)
    except Exception:
        page.screenshot(path=shots / "drag-loop-shaper-failed.png", full_page=True)
        raise
