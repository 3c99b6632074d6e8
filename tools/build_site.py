"""Build the course as a static site (``make html``): every chapter and the released exercises
executed from a fresh kernel, with figures embedded, rendered to ``site/`` by nbconvert, with an
index page (the chapter map), the course's table of contents beside every page and previous /
index / next links above and below it.

Offline: nbconvert's lab template and styles (``tools/site_templates/qftedu``: no require.js, no
widget manager), and a local copy of MathJax in ``site/mathjax``; nothing is downloaded, to build
or to read. Each widget is shown as a still: its first figure, its readout and a note that it
moves in JupyterLab (``tools/static_widgets.py``, loaded into every kernel). A page whose
execution raises, that would show a traceback, or that keeps a live widget fails the build.
Exercises are released first (solutions stubbed, hidden tests removed); their answer and test
cells are shown, not run, so that a reader sees the questions without a wall of
NotImplementedError.

Usage: python tools/build_site.py [--out site] [--pages chapters/02 exercises/06 ...]
(``--pages``: build only the pages whose name, ``chapters/NN-slug`` or ``exercises/NN-slug``,
starts with one of the given prefixes, and the index; the default is every page.)
"""
from __future__ import annotations

import argparse
import html
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbconvert import HTMLExporter
from traitlets.config import Config

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
TEMPLATES = ROOT / "tools" / "site_templates"
STATIC_WIDGETS = ROOT / "tools" / "static_widgets.py"
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
KINDS = {"chapters": "Chapters", "exercises": "Exercises"}


@dataclass
class Page:
    """One page of the site: ``name`` is ``chapters/NN-slug`` or ``exercises/NN-slug`` (its
    address without ``.html``); ``source`` the notebook to execute, in ``home`` (the directory
    it runs in)."""

    name: str
    title: str
    source: Path
    home: Path

    @property
    def kind(self) -> str:
        return self.name.split("/")[0]

    @property
    def href(self) -> str:
        return f"{self.name}.html"


def _links_to_html(text: str) -> str:
    """Markdown links to notebooks → links to their pages."""
    return re.sub(r"\(([^()\s]+?)\.ipynb(#[^()\s]*)?\)", lambda m: f"({m.group(1)}.html{m.group(2) or ''})", text)


def _title(nb, fallback: str) -> str:
    """The notebook's first level-1 heading, or ``fallback``."""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            m = re.search(r"^#\s+(.+)$", cell.source, re.M)
            if m:
                return m.group(1).strip()
    return fallback


def _name(path: Path) -> str:
    """The page name of a notebook: ``chapters/NN-slug`` or ``exercises/NN-slug``."""
    return f"{path.parent.name}/{path.stem}"


def select(names: list, patterns=None) -> list:
    """The page names (``chapters/NN-slug``, ``exercises/NN-slug``) that start with one of
    ``patterns`` (all of them when ``patterns`` is None); a pattern matching no page is an error."""
    if patterns is None:
        return list(names)
    unmatched = [p for p in patterns if not any(n.startswith(p) for n in names)]
    if unmatched:
        raise SystemExit(f"--pages: no page matches {unmatched}; the pages are {names}")
    return [n for n in names if any(n.startswith(p) for p in patterns)]


def collect(patterns, released_dir: Path) -> list:
    """The pages to build, chapters first, in course order; the chosen exercises are released
    (student versions) into ``released_dir`` and run from ``exercises/``."""
    from qftedu import grading

    sources = sorted((ROOT / "chapters").glob("[0-9][0-9]-*.ipynb")) + sorted((ROOT / "exercises").glob("[0-9][0-9]-*.ipynb"))
    chosen = set(select([_name(p) for p in sources], patterns))
    sources = [p for p in sources if _name(p) in chosen]
    released = {p.stem: p for p in grading.release([p for p in sources if p.parent.name == "exercises"], released_dir)}
    pages = []
    for src in sources:
        path = released[src.stem] if src.parent.name == "exercises" else src
        pages.append(Page(_name(src), _title(nbformat.read(path, as_version=4), src.stem), path, src.parent))
    return pages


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


def _execute(nb, home: Path, name: str, sockets: Path, skip=lambda cell: False):
    """Execute ``nb`` in ``home`` (cells for which ``skip`` is true are shown, not run; the
    kernel's sockets in ``sockets``). Raises on any error."""
    run = nbformat.reads(nbformat.writes(nb), as_version=4)
    skipped = []
    for i, cell in enumerate(run.cells):
        if cell.cell_type == "code" and skip(cell):
            skipped.append((i, cell.source))
            cell.source = ""
    _client(run, home, sockets).execute()
    for i, src in skipped:
        run.cells[i].source = src
        run.cells[i].outputs, run.cells[i].execution_count = [], None
    check_outputs(run, name)
    return run


def _graded(cell) -> bool:
    """An exercise's answer or test cell (nbgrader metadata): shown, not run."""
    meta = cell.metadata.get("nbgrader", {})
    return bool(meta.get("solution") or meta.get("grade"))


def toc_html(pages: list, current: str | None, root: str) -> str:
    """The course's table of contents: the index, then each kind of page (chapters, exercises)
    as a list of titles, with the ``current`` page's link marked ``aria-current="page"``
    (``current`` None: the index). ``root``: the path from the page to the site's root."""
    def link(href, title, here, cls=""):
        mark = ' aria-current="page"' if here else ""
        return f'<a href="{root}{href}"{mark}{cls}>{html.escape(title)}</a>'

    parts = ['<nav class="qftedu-toc" aria-label="Course contents">',
             link("index.html", "qftedu — course index", current is None, ' class="qftedu-home"')]
    for kind, heading in KINDS.items():
        items = [f"<li>{link(p.href, p.title, p.name == current)}</li>" for p in pages if p.kind == kind]
        if items:
            parts += [f"<h2>{heading}</h2>", "<ol>", *items, "</ol>"]
    return "\n".join(parts + ["</nav>"])


def nav_html(pages: list, current: str | None, root: str) -> str:
    """Previous / course index / next links: the neighbours of ``current`` among the pages of its
    kind (``current`` None, the index: the first chapter is next)."""
    if current is None:
        kin, i = [p for p in pages if p.kind == "chapters"], -1
    else:
        kin = [p for p in pages if p.kind == current.split("/")[0]]
        i = [p.name for p in kin].index(current)
    prev = kin[i - 1] if i > 0 else None
    nxt = kin[i + 1] if i + 1 < len(kin) else None
    cells = [f'<a rel="prev" href="{root}{prev.href}">← {html.escape(prev.title)}</a>' if prev else "<span></span>",
             f'<a href="{root}index.html">course index</a>' if current is not None else "<span></span>",
             f'<a rel="next" href="{root}{nxt.href}">{html.escape(nxt.title)} →</a>' if nxt else "<span></span>"]
    return '<nav class="qftedu-pagenav" aria-label="Previous and next">' + "".join(cells) + "</nav>"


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


def render(nb, title: str, pages: list, current: str | None, mathjax) -> str:
    """The HTML page of the executed notebook ``nb``: markdown links to notebooks turned into
    links to pages, the table of contents and the previous / next links around it."""
    root = "" if current is None else "../"
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            cell.source = _links_to_html(cell.source)
    exporter = HTMLExporter(template_name="qftedu", extra_template_basedirs=[str(TEMPLATES)])
    if mathjax:
        exporter.mathjax_url = root + mathjax
    chrome = {"toc": toc_html(pages, current, root), "nav": nav_html(pages, current, root)}
    body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": title}, "qftedu": chrome})
    return body


def build(out: Path, patterns=None) -> list:
    """Build the site into ``out`` (emptied first): the pages chosen by ``patterns`` (see
    :func:`select`) and the index. Returns the paths written."""
    os.environ["QFTEDU_BACKEND"] = "inline"     # figures as embedded PNGs
    os.environ.setdefault("MPLBACKEND", "Agg")
    if out.exists():
        shutil.rmtree(out)
    for kind in KINDS:
        (out / kind).mkdir(parents=True)
    mathjax = _local_mathjax(out)
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        pages = collect(patterns, Path(tmp))
        for page in pages:
            t0 = time.perf_counter()
            nb = nbformat.read(page.source, as_version=4)
            run = _execute(nb, page.home, page.name, Path(tmp), skip=_graded if page.kind == "exercises" else lambda c: False)
            path = out / page.href
            path.write_text(render(run, page.title, pages, page.name, mathjax))
            written.append(path)
            print(f"{page.href}  ({time.perf_counter() - t0:.0f} s)", flush=True)
    index = nbformat.read(ROOT / "index.ipynb", as_version=4)
    (out / "index.html").write_text(render(index, "qftedu", pages, None, mathjax))
    written.append(out / "index.html")
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "site"))
    ap.add_argument("--pages", nargs="+", metavar="PREFIX",
                    help="build only these pages (and the index): chapters/02, exercises/06-manual, ...")
    a = ap.parse_args(argv)
    out = Path(a.out)
    t0 = time.perf_counter()
    pages = build(out, a.pages)
    print(f"wrote {len(pages)} pages to {out} in {time.perf_counter() - t0:.0f} s; "
          f"serve with: python3 -m http.server -d {out} 8000")


if __name__ == "__main__":
    main()
