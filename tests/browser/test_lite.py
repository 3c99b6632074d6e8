"""The course as a JupyterLite site (``make lite``, tools/build_lite.py) in Chromium that resolves no
host but 127.0.0.1: built here from this checkout, with Pyodide from the local verified copy, and
served on 127.0.0.1 by the build tool's own server.

- Chapter 02 runs top to bottom in the browser's Python; every golden cell shows what the chapter
  pins (the numbers CPython computed); its widget follows what this process computes for the same
  actions, and a real drag of a slider changes its figure.
- Exercise 02's self-checks, run in the browser on answers typed into its cells, say what the same
  check says here: ✘ with its hint for a plausible wrong answer, ✔ for the right one (computed from
  the closed form, not by the check).
- The first load (page to the end of the chapter's first cell) is timed and the bytes served are
  counted: ``build/screenshots/lite-load.json``.
"""
from __future__ import annotations

import json
import os
import re
import sys
import threading
import time
from pathlib import Path

import nbformat
import pytest

from qftedu.check import ex02
from qftedu.widgets import NicholsExplorer

from . import actions
from .conftest import new_page
from .drag import FRAME_CLOCK, drag, handle
from .test_lab import busy_cells, run_all
from .widget_page import BROKEN, changed_fraction, drive, labelled, png, settled, wait_for

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
import build_lite  # noqa: E402

CHAPTER = "chapters/02-nichols-chart"
EXERCISE = "exercises/02-nichols-chart"
IDLE = re.compile(r"\(Pyodide\) \| Idle")


class _Counting(build_lite.Handler):
    """The site's handler, counting the bytes of the files it sends and the paths it could not."""

    sent = 0
    missing: list = []

    def copyfile(self, source, outputfile):
        type(self).sent += os.fstat(source.fileno()).st_size
        super().copyfile(source, outputfile)

    def send_error(self, code, message=None, explain=None):
        type(self).missing.append((code, self.path))
        super().send_error(code, message, explain)


@pytest.fixture(scope="session")
def lite(tmp_path_factory, playwright):
    """The base URL of the site, built into a temporary folder and served on 127.0.0.1."""
    pyodide = build_lite.find_pyodide()
    if pyodide is None:       # as for Chromium: skipped, unless the run requires the browser tests (CI)
        msg = (f"no local Pyodide {build_lite.PYODIDE_VERSION} file set (shared/pyodide-{build_lite.PYODIDE_VERSION} "
               "beside the checkout or a folder above it, or $QFTEDU_PYODIDE): the offline test needs one")
        if os.environ.get("QFTEDU_REQUIRE_BROWSER", "") not in ("", "0"):
            pytest.fail(msg + ", and QFTEDU_REQUIRE_BROWSER is set")
        pytest.skip(msg)
    out = tmp_path_factory.mktemp("lite") / "site"
    summary = build_lite.build(out, pyodide)
    httpd = build_lite.server(out, handler=_Counting)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}", summary
    finally:
        httpd.shutdown()
        httpd.server_close()


def open_notebook(page, base: str, name: str):
    """Open ``name`` (``chapters/NN-slug``) in the site's JupyterLab; wait for the Pyodide kernel."""
    page.goto(f"{base}/lab/index.html?path={name}.ipynb", timeout=120_000)
    page.locator(".jp-Notebook .jp-Cell").first.wait_for(timeout=120_000)
    page.get_by_text(IDLE).first.wait_for(state="attached", timeout=240_000)


def prompt(cell) -> str:
    return cell.locator(".jp-InputPrompt").first.inner_text().strip()


def output_text(cell) -> str:
    return cell.locator(".jp-OutputArea").first.inner_text()


def _golden(nb) -> dict:
    """{index of the cell in the site's copy: the text the chapter pins} for the golden cells."""
    copy = build_lite.lite_notebook(nb)
    out = {}
    for i, cell in enumerate(copy.cells):
        if "nbval-check-output" in cell.metadata.get("tags", []):
            src = next(c for c in nb.cells if c.get("id") == cell.get("id"))
            out[i] = "".join(o.get("text", "") for o in src.outputs if o.get("output_type") == "stream").strip()
    return out


def test_site_holds_the_course(lite):
    """Every chapter and exercise is in the site, as the Pyodide kernel's notebook that installs
    qftedu first, and the wheels cover qftedu's requirements (the build checks the closure)."""
    base, summary = lite
    sources = sorted((ROOT / "chapters").glob("[0-9][0-9]-*.ipynb")) + sorted((ROOT / "exercises").glob("[0-9][0-9]-*.ipynb"))
    assert summary["notebooks"] == len(sources) + 1            # and the index
    assert any(w.startswith("qftedu-") for w in summary["wheels"])
    import urllib.request

    with urllib.request.urlopen(f"{base}/jupyter-lite.json") as r:
        config = json.loads(r.read())["jupyter-config-data"]
    kernel = config["litePluginSettings"][build_lite.KERNEL_PLUGIN]
    assert kernel["disablePyPIFallback"] is True and kernel["pyodideUrl"].startswith("./static/pyodide/")
    for src in sources:
        with urllib.request.urlopen(f"{base}/files/{src.parent.name}/{src.name}") as r:
            nb = nbformat.reads(r.read().decode(), as_version=4)
        assert nb.metadata.kernelspec.name == "python", src.name
        first = next(c for c in nb.cells if c.cell_type == "code")
        assert first.source == build_lite.INSTALL_CELL, src.name
        assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), src.name
        if src.parent.name == "exercises":
            assert "### BEGIN SOLUTION" not in nbformat.writes(nb), src.name


def test_chapter_02_offline(lite, offline_browser, shots):
    base, summary = lite
    _Counting.sent, _Counting.missing = 0, []
    with new_page(offline_browser) as page:
        failed = []
        page.on("requestfailed", lambda r: failed.append(r.url))
        page.add_init_script(FRAME_CLOCK)
        t0 = time.monotonic()
        open_notebook(page, base, CHAPTER)
        t_idle = time.monotonic() - t0
        run_all(page)
        cells = page.locator(".jp-Notebook .jp-Cell")
        nb = nbformat.read(ROOT / f"{CHAPTER}.ipynb", as_version=4)
        copy = build_lite.lite_notebook(nb)
        first_course_cell = [i for i, c in enumerate(copy.cells) if c.cell_type == "code"][1]
        wait_for(lambda: re.fullmatch(r"\[\d+\]:", prompt(cells.nth(first_course_cell))), 300, "the chapter's first cell to run")
        t_first = time.monotonic() - t0
        scope = page.locator(".jp-OutputArea-output").filter(has=page.locator(".qftedu-readout")).first
        scope.wait_for(timeout=300_000)
        wait_for(lambda: busy_cells(page) == 0, 600, "every cell to finish")
        t_all = time.monotonic() - t0
        page.screenshot(path=str(shots / "lite-02-ran.png"), full_page=True)
        errors = page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.error']")
        assert errors.count() == 0, errors.first.inner_text()[:2000]
        assert cells.count() == len(copy.cells)
        for i, expected in _golden(nb).items():
            assert output_text(cells.nth(i)).strip() == expected, f"golden cell {i} of {CHAPTER}"
        sent_at_load = _Counting.sent

        # the widget: typed values give what this process computes; then a real drag moves the figure
        drive(page, scope, NicholsExplorer(), actions.nichols_chart, shots / "lite-02")
        figure = scope.locator(".qftedu-figure").first
        slider = labelled(scope, "slider", "gain k")
        before = settled(figure, 30)
        handle(slider).scroll_into_view_if_needed()
        drag(page, slider, 60.0, steps=6)
        wait_for(lambda: changed_fraction(before, png(figure)) > 1e-3, 60, "the figure to change after the drag")
        page.screenshot(path=str(shots / "lite-02-dragged.png"), full_page=True)
        shown = page.inner_text("body")
        assert not [b for b in BROKEN if b in shown], shown[:500]
        assert not failed, f"requests failed offline: {failed[:10]}"
        assert not _Counting.missing, f"the site lacks {_Counting.missing[:10]}"
    load = {"seconds_to_kernel_idle": round(t_idle, 1), "seconds_to_first_cell": round(t_first, 1),
            "seconds_to_whole_chapter": round(t_all, 1), "megabytes_served_first_load": round(sent_at_load / 1e6, 1),
            "site_megabytes": round(summary["bytes"] / 1e6, 1)}
    (shots / "lite-load.json").write_text(json.dumps(load, indent=1))
    print(f"\nJupyterLite first load of {CHAPTER}: {load}")


#: run in the site's console: import every module of qftedu; print which fail, and why
IMPORT_ALL = """
import importlib, json, pkgutil, qftedu
failed = {}
for m in pkgutil.walk_packages(qftedu.__path__, "qftedu."):
    if not m.name.endswith("__main__"):
        try:
            importlib.import_module(m.name)
        except Exception as e:
            failed[m.name] = f"{type(e).__name__}: {e}"
print("IMPORTS" + "=" + json.dumps(failed, sort_keys=True) + "=" * 3 + "DONE")
"""


def test_every_module_imports_in_the_browser(lite, offline_browser):
    """In the browser every module of qftedu imports but those that need a process or a server,
    as the README says: the grader (nbformat, subprocesses) and the kernels' websocket (Jupyter
    Server). The rest of the package (every widget and self-check) is there."""
    from urllib.parse import quote

    base, _ = lite
    with new_page(offline_browser) as page:
        page.goto(f"{base}/repl/index.html?kernel=python&code={quote('%pip install qftedu')}&code={quote(IMPORT_ALL)}",
                  timeout=120_000)
        page.get_by_text("===DONE").last.wait_for(state="attached", timeout=300_000)
        shown = page.inner_text("body")
    m = re.search(r"IMPORTS=(\{.*?\})===DONE", shown, re.S)
    assert m, shown[-2000:]
    failed = json.loads(m.group(1))
    assert set(failed) - {"qftedu.websocket"} == {n for n in failed if n.startswith("qftedu.grading")}, failed
    assert "qftedu.websocket" in failed and "jupyter_server" in failed["qftedu.websocket"], failed
    assert "nbformat" in failed["qftedu.grading"], failed


def _type_cell(page, cell, source: str):
    """Replace the source of ``cell`` with ``source`` (as a reader types it) and leave edit mode."""
    editor = cell.locator(".cm-content").first
    editor.click()
    page.keyboard.press("Control+a")
    page.keyboard.press("Delete")
    page.keyboard.insert_text(source)
    page.keyboard.press("Escape")


def _run_cells(page, cells, *indices):
    """Run the cells ``indices`` one after the other (select, Ctrl+Enter), each to its end."""
    for i in indices:
        cell = cells.nth(i)
        cell.locator(".jp-InputPrompt").first.click()
        before = prompt(cell)
        page.keyboard.press("Control+Enter")
        wait_for(lambda: re.fullmatch(r"\[\d+\]:", prompt(cell)) and prompt(cell) != before, 120, f"cell {i} to run")


def test_exercise_02_self_checks_offline(lite, offline_browser, shots):
    """Question 1 (the M = 1.5 circle) answered wrong (the centre's sign) then right, in the browser."""
    base, _ = lite
    M = 1.5
    right = (-M**2 / (M**2 - 1), M / (M**2 - 1))          # the closed form: centre −M²/(M²−1), radius M/(M²−1)
    wrong = (-right[0], right[1])
    copy = build_lite.lite_notebook(nbformat.read(ROOT / f"{EXERCISE}.ipynb", as_version=4))
    ids = [c.metadata.get("nbgrader", {}).get("grade_id") for c in copy.cells]
    setup, answer, test = ids.index("setup"), ids.index("q1"), ids.index("q1_test")
    with new_page(offline_browser) as page:
        open_notebook(page, base, EXERCISE)
        cells = page.locator(".jp-Notebook .jp-Cell")
        _run_cells(page, cells, *[i for i in range(setup + 1) if copy.cells[i].cell_type == "code"])
        try:
            for (centre_x, radius), expected in [(wrong, ex02.m_circle(*wrong)), (right, ex02.m_circle(*right))]:
                _type_cell(page, cells.nth(answer), f"centre_x, radius = {centre_x!r}, {radius!r}")
                _run_cells(page, cells, answer, test)
                shown = output_text(cells.nth(test))
                assert expected.message in shown, f"the self-check shows {shown!r}, not {expected.message!r}"
                assert bool(expected) == ("AssertionError" not in shown)
            assert ex02.m_circle(*right) and not ex02.m_circle(*wrong)
        finally:
            page.screenshot(path=str(shots / "lite-ex02.png"), full_page=True)
