"""Chapters 02 and 06 in JupyterLab in Chromium: run every cell from the Run menu, then drive the
chapter's widget as a reader would; its readout and figure must follow what the kernel computes
(the reference: the same widget built in this process, given the same actions)."""
from __future__ import annotations

import re

import pytest

from . import actions
from qftedu.widgets import LoopShaper, NicholsExplorer
from .widget_page import drive, wait_for

#: chapter → (its widget, as the chapter builds it; the reader's actions)
CHAPTERS = {
    "02-nichols-chart": (NicholsExplorer, actions.nichols_chart),
    "06-manual-loop-shaping": (LoopShaper, actions.loop_shaper),
}


def run_all(page):
    """Run → Run All Cells, as a reader does."""
    page.locator(".lm-MenuBar-itemLabel", has_text=re.compile(r"^Run$")).click()
    page.locator(".lm-Menu-itemLabel", has_text=re.compile(r"^Run All Cells$")).click()


def busy_cells(page) -> int:
    return page.locator(".jp-InputPrompt", has_text="[*]").count()


@pytest.mark.parametrize("chapter", list(CHAPTERS))
def test_chapter_in_jupyterlab(chapter, lab, page, shots):
    make, action = CHAPTERS[chapter]
    # ?reset: a fresh workspace, so only this chapter is open (Run All runs the active notebook)
    page.goto(f"{lab}/lab/tree/chapters/{chapter}.ipynb?reset", timeout=120_000)
    page.locator(".jp-Notebook .jp-Cell").first.wait_for(timeout=120_000)
    # the kernel has started and is idle (the status bar says so) before the cells are run
    page.get_by_text(re.compile(r"\(ipykernel\) \| Idle")).first.wait_for(timeout=120_000)
    run_all(page)
    scope = page.locator(".jp-OutputArea-output").filter(has=page.locator(".qftedu-readout")).first
    scope.wait_for(timeout=300_000)
    wait_for(lambda: busy_cells(page) == 0, 300, "every cell to finish")
    drive(page, scope, make(), action, shots / f"lab-{chapter}")
