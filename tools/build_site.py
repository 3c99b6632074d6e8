"""Build the course as a static site (``make html``): every chapter and the released exercises
executed from a fresh kernel, with figures embedded, rendered to ``site/`` by nbconvert, with an
index page (the chapter map) and previous / index / next links on every page.

Offline: nbconvert's own template and styles, and a local copy of MathJax in ``site/mathjax``;
nothing is downloaded, to build or to read. Each widget is shown as a still: its first figure,
its readout and a note that it moves in JupyterLab (``tools/static_widgets.py``, loaded into every
kernel). A page whose execution raises, that would show a traceback, or that keeps a live widget
fails the build. Exercises are released first (solutions stubbed, hidden tests removed); their answer and
test cells are shown, not run, so that a reader sees the questions without a wall of
NotImplementedError.

Usage: python tools/build_site.py [--out site] [--pages chapters/02 exercises/06 ...]
(``--pages``: build only the pages whose name, ``chapters/NN-slug`` or ``exercises/NN-slug``,
starts with one of the given prefixes, and the index; the default is every page.)
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbconvert import HTMLExporter
from traitlets.config import Config

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
STATIC_WIDGETS = ROOT / "tools" / "static_widgets.py"
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"


def _links_to_html(text: str) -> str:
    """Markdown links to notebooks → links to their pages."""
    return re.sub(r"\(([^()\s]+?)\.ipynb(#[^()\s]*)?\)", lambda m: f"({m.group(1)}.html{m.group(2) or ''})", text)


def _nav(prev, up, nxt) -> str:
    parts = []
    parts.append(f"[← {prev[1]}]({prev[0]})" if prev else "")
    parts.append(f"[course index]({up})")
    parts.append(f"[{nxt[1]} →]({nxt[0]})" if nxt else "")
    return " · ".join(p for p in parts if p)


def _title(nb, fallback):
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            m = re.search(r"^#\s+(.+)$", cell.source, re.M)
            if m:
                return m.group(1).strip()
    return fallback


def _client(nb, home: Path, sockets: Path) -> NotebookClient:
    """A client that runs ``nb`` in ``home`` on a fresh kernel: IPC transport through sockets in
    the directory ``sockets`` (on this machine only, so the kernel has no reason to warn that
    its TCP traffic is unencrypted; an absolute path, as the kernel runs in ``home``), ipywidgets
    shown as stills (:mod:`static_widgets`), no widget state kept (the page has no widget manager)."""
    config = Config()
    config.KernelManager.transport = "ipc"
    config.KernelManager.ip = str(sockets.resolve() / "kernel")
    install = f"__import__('runpy').run_path({str(STATIC_WIDGETS)!r})['install']()"
    return NotebookClient(nb, timeout=900, kernel_name="python3", allow_errors=False, store_widget_state=False,
                          config=config, extra_arguments=[f"--IPKernelApp.exec_lines={install}"],
                          resources={"metadata": {"path": str(home)}})


def check_outputs(nb, name: str) -> None:
    """Raise if a cell of the executed ``nb`` shows a traceback or keeps a live widget (which a
    static page cannot draw)."""
    for i, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error" or "Traceback (most recent call last)" in str(out.get("text", "")):
                raise RuntimeError(f"{name}: cell {i} shows a traceback")
            if WIDGET_VIEW in out.get("data", {}):
                raise RuntimeError(f"{name}: cell {i} shows a live widget, which the static page cannot draw")


def _execute(nb, path: Path, sockets: Path, skip=lambda cell: False):
    """Execute ``nb`` (cells for which ``skip`` is true are shown, not run; the kernel's sockets
    in ``sockets``). Raises on any error."""
    run = nbformat.reads(nbformat.writes(nb), as_version=4)
    skipped = []
    for i, cell in enumerate(run.cells):
        if cell.cell_type == "code" and skip(cell):
            skipped.append((i, cell.source))
            cell.source = ""
    _client(run, path.parent, sockets).execute()
    for i, src in skipped:
        run.cells[i].source = src
        run.cells[i].outputs, run.cells[i].execution_count = [], None
    check_outputs(run, f"{path.parent.name}/{path.name}")
    return run


def _local_mathjax(out: Path):
    """Copy MathJax (from the jupyter-server-mathjax package) into the site, so that formulas are
    typeset without a network; returns its URL relative to the site root, or None (then the page
    loads MathJax from nbconvert's default CDN when viewed)."""
    try:
        import jupyter_server_mathjax
    except ImportError:
        return None
    src = Path(jupyter_server_mathjax.__file__).parent / "static"
    shutil.copytree(src, out / "mathjax")
    return "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe"   # the configs that package ships


def select(names: list, patterns=None) -> list:
    """The page names (``chapters/NN-slug``, ``exercises/NN-slug``) that start with one of
    ``patterns`` (all of them when ``patterns`` is None); a pattern matching no page is an error."""
    if patterns is None:
        return list(names)
    unmatched = [p for p in patterns if not any(n.startswith(p) for n in names)]
    if unmatched:
        raise SystemExit(f"--pages: no page matches {unmatched}; the pages are {names}")
    return [n for n in names if any(n.startswith(p) for p in patterns)]


def build(out: Path, patterns=None) -> list:
    os.environ["QFTEDU_BACKEND"] = "inline"     # figures as embedded PNGs
    os.environ.setdefault("MPLBACKEND", "Agg")
    from qftedu import grading

    if out.exists():
        shutil.rmtree(out)
    (out / "chapters").mkdir(parents=True)
    (out / "exercises").mkdir(parents=True)
    mathjax = _local_mathjax(out)

    def exporter_for(depth):
        ex = HTMLExporter(template_name="lab")
        if mathjax:
            ex.mathjax_url = "../" * depth + mathjax
        return ex

    exporter = exporter_for(1)
    sources = sorted((ROOT / "chapters").glob("[0-9][0-9]-*.ipynb")) + sorted((ROOT / "exercises").glob("[0-9][0-9]-*.ipynb"))
    chosen = set(select([f"{p.parent.name}/{p.stem}" for p in sources], patterns))
    sources = [p for p in sources if f"{p.parent.name}/{p.stem}" in chosen]
    chapters = [p for p in sources if p.parent.name == "chapters"]
    with tempfile.TemporaryDirectory() as tmp:
        released = grading.release([p for p in sources if p.parent.name == "exercises"], tmp)
        pages = [("chapters", p, p) for p in chapters] + [("exercises", p, ROOT / "exercises" / p.name) for p in released]
        written = []
        titles = {}
        notebooks = {}
        for kind, src, home in pages:
            nb = nbformat.read(src, as_version=4)
            titles[(kind, src.stem)] = _title(nb, src.stem)
            notebooks[(kind, src.stem)] = (nb, home)
        for kind in ("chapters", "exercises"):
            keys = [k for k in notebooks if k[0] == kind]
            for i, key in enumerate(keys):
                nb, home = notebooks[key]
                t0 = time.perf_counter()
                if kind == "exercises":
                    graded = lambda c: bool(c.metadata.get("nbgrader", {}).get("solution") or c.metadata.get("nbgrader", {}).get("grade"))
                    run = _execute(nb, home, Path(tmp), skip=graded)
                else:
                    run = _execute(nb, home, Path(tmp))
                prev = (f"{keys[i - 1][1]}.html", titles[keys[i - 1]]) if i else None
                nxt = (f"{keys[i + 1][1]}.html", titles[keys[i + 1]]) if i + 1 < len(keys) else None
                nav = _nav(prev, "../index.html", nxt)
                for cell in run.cells:
                    if cell.cell_type == "markdown":
                        cell.source = _links_to_html(cell.source).replace("(../exercises/", "(../exercises/")
                run.cells.insert(0, nbformat.v4.new_markdown_cell(nav))
                run.cells.append(nbformat.v4.new_markdown_cell(nav))
                body, _ = exporter.from_notebook_node(run, resources={"metadata": {"name": titles[key]}})
                page = out / kind / f"{key[1]}.html"
                page.write_text(body)
                written.append(page)
                print(f"{page.relative_to(out)}  ({time.perf_counter() - t0:.0f} s)", flush=True)
    index = nbformat.read(ROOT / "index.ipynb", as_version=4)
    for cell in index.cells:
        if cell.cell_type == "markdown":
            cell.source = _links_to_html(cell.source)
    body, _ = exporter_for(0).from_notebook_node(index, resources={"metadata": {"name": "qftedu"}})
    (out / "index.html").write_text(body)
    written.append(out / "index.html")
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "site"))
    ap.add_argument("--pages", nargs="+", metavar="PREFIX",
                    help="build only these pages (and the index): chapters/02, exercises/06-manual, ...")
    a = ap.parse_args(argv)
    out = Path(a.out)
    pages = build(out, a.pages)
    print(f"wrote {len(pages)} pages to {out}; serve with: python -m http.server -d {out} 8000")


if __name__ == "__main__":
    main()
