"""Every lecture demo (``demos/``) under Voila in Chromium: the widgets render, a value typed into
a control reaches the kernel, and the readout and the figure change to what the kernel computes.

The reference for the readout is the same widget built in this process by the demo's own code
cell, given the same actions (:mod:`actions`, which also checks the numbers shown against direct
numpy evaluations).
"""
from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

from .actions import ACTIONS
from .widget_page import drive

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
