"""Every lecture demo (``demos/``) under Voila in Chromium: the widgets render, a value typed into
a control reaches the kernel, and the readout and the figure change to what the kernel computes.

The reference for the readout is the same widget built in this process by the demo's own code
cell, given the same actions (:mod:`actions`, which also checks the numbers shown against direct
numpy evaluations).
"""
from __future__ import annotations

import re
from pathlib import Path

import nbformat
import numpy as np
import pytest

from .actions import ACTIONS
from .widget_page import drive, page_text, settled, wait_for

ROOT = Path(__file__).resolve().parents[2]
DEMOS = sorted(p.stem for p in (ROOT / "demos").glob("*.ipynb"))


def local_demo(name: str):
    """The demo's widget, built in this process by the demo notebook's own code cells (which set the
    lecture style and layout: undone afterwards, so that later tests see the notebook's)."""
    import matplotlib as mpl

    from qftedu.widgets import _layout

    nb = nbformat.read(ROOT / "demos" / f"{name}.ipynb", as_version=4)
    ns: dict = {}
    lecture = _layout.lecture()
    with mpl.rc_context():
        try:
            for cell in nb.cells:
                if cell.cell_type == "code":
                    exec(compile(cell.source, f"{name}.ipynb", "exec"), ns)
        finally:
            _layout.set_lecture(lecture)
    return ns["demo"]


def test_every_demo_has_a_browser_test():
    assert DEMOS and set(DEMOS) == set(ACTIONS)


def test_the_demo_index_lists_every_demo(voila, page, shots):
    """What `make demo` opens on: Voila's list of the demos."""
    page.goto(f"{voila}/", timeout=60_000)
    for name in DEMOS:
        page.get_by_text(f"{name}.ipynb").first.wait_for()
    page.screenshot(path=shots / "demo-index.png", full_page=True)


@pytest.mark.parametrize("name", DEMOS)
def test_demo_in_voila(name, voila, page, shots):
    page.goto(f"{voila}/voila/render/{name}.ipynb", timeout=180_000)
    page.locator(".qftedu-readout").first.wait_for(timeout=180_000)
    drive(page, page.locator("body"), local_demo(name), ACTIONS[name], shots / f"demo-{name}")


def test_a_click_in_the_pid_plane_moves_its_point(voila, page, shots):
    """The figure's view passes a pointer press to the kernel where it was pressed: a click on the
    PID explorer's (k_p, k_i) plane moves the controller there (the readout's k_p and k_i, against
    the plane's own axes in the same widget built here)."""
    local = local_demo("06-pid-explorer")
    ax = local.ax_plane
    kp, ki = (float(np.sqrt(lim[0] * lim[1])) for lim in (ax.get_xlim(), ax.get_ylim()))   # the middle (log axes)
    x, y = ax.transData.transform((kp, ki))
    scale = local.view.size[0] / local.fig.bbox.width                                      # figure pixels -> CSS
    page.goto(f"{voila}/voila/render/06-pid-explorer.ipynb", timeout=180_000)
    readout = page.locator(".qftedu-readout").first
    readout.wait_for(timeout=180_000)
    figure = page.locator(".qftedu-figure").first
    settled(figure, 60)
    box = figure.locator("canvas").first.bounding_box()
    page.mouse.click(box["x"] + x * scale, box["y"] + (local.fig.bbox.height - y) * scale)

    def moved():
        m = re.search(r"k_p=([\d.e+-]+),k_i=([\d.e+-]+)", page_text(readout))
        return m and abs(float(m.group(1)) / kp - 1) < 0.03 and abs(float(m.group(2)) / ki - 1) < 0.03

    wait_for(moved, 30, f"the readout to show k_p ≈ {kp:.4g}, k_i ≈ {ki:.4g}")
    page.screenshot(path=shots / "demo-06-pid-explorer-click.png", full_page=True)
