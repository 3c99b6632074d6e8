"""The static site (``make html``) read offline in Chromium: a few pages built by
``tools/build_site.py --pages`` into a temporary directory, served by ``python -m http.server``
on 127.0.0.1, opened in a Chromium that resolves no other host.

Each page must load without a failed request (the browser's request log: no CDN, no 404) and
without leaving the machine; its formulas must be typeset by the local MathJax in the web font
it ships (no ``$`` left in the prose, the font files fetched); each widget cell (a code cell of the
notebook that calls ``.show()``) must show a still: a drawn figure, and the readout the same widget
shows when built in this process; the table of contents must list every page built (the files on
disk), mark the current one, and every link of it and of the previous / next links must answer.
The build log must hold nothing but the pages written.

Screenshots (``site-*.png``): the top of each page, and each widget cell.
"""
from __future__ import annotations

import base64
import io
import os
import re
import subprocess
import sys
from pathlib import Path
from urllib.parse import urljoin, urlparse

import nbformat
import numpy as np
import pytest

from . import servers
from .conftest import new_page
from .widget_page import BROKEN, page_text, text

ROOT = Path(__file__).resolve().parents[2]
#: index + two chapters with a widget (the Nichols explorer; the loop shaper, the most elaborate)
#: + an exercise: about a minute to build
BUILT = ["chapters/02-nichols-chart", "chapters/06-manual-loop-shaping", "exercises/02-nichols-chart"]
PAGES = ["index"] + BUILT
#: a page line of the build log, and its last line
LOG_LINE = re.compile(r"^((chapters|exercises)/[\w.-]+\.html  \(\d+ s\)|wrote \d+ pages to .+)$")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The directory of the built site and the build's (stdout, stderr)."""
    out = tmp_path_factory.mktemp("site") / "site"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    run = subprocess.run([sys.executable, str(ROOT / "tools" / "build_site.py"), "--out", str(out), "--pages", *BUILT],
                         capture_output=True, text=True, timeout=900, env=env, check=False)
    assert run.returncode == 0, f"the build failed:\n{run.stdout}\n{run.stderr[-5000:]}"
    return out, (run.stdout, run.stderr)


@pytest.fixture(scope="module")
def served(site, tmp_path_factory):
    """The base URL of ``python -m http.server`` serving the built site on 127.0.0.1."""
    out, _ = site
    port = servers.free_port()
    log = tmp_path_factory.mktemp("http") / "http.log"
    proc = servers.start([sys.executable, "-m", "http.server", "--bind", "127.0.0.1", "--directory", str(out), str(port)],
                         f"http://127.0.0.1:{port}/", log)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        servers.stop(proc)


def site_pages(out: Path) -> list:
    """The pages on disk, as site paths ('index.html', 'chapters/….html', …)."""
    return sorted(str(p.relative_to(out)) for p in out.glob("**/*.html") if p.parts[len(out.parts)] != "mathjax")


def path_of(url: str, base: str) -> str:
    """The site path of ``url`` (served under ``base``)."""
    assert url.startswith(base + "/"), f"{url} is not on the site"
    return urlparse(url).path.lstrip("/")


class Opened:
    """A page of the site opened offline, with what the browser logged while it loaded."""

    def __init__(self, name: str, page, base: str):
        self.name, self.page, self.base = name, page, base
        self.requested, self.failed, self.fonts = [], [], []


@pytest.fixture(scope="module", params=PAGES)
def opened(request, served, offline_browser):
    """Each page (one at a time, every test of it in turn) opened once, in a fresh context: the
    page is typeset by MathJax and the network idle. ``failed``: failed requests and responses
    with status >= 400 (``about:`` and ``data:`` URLs are not requests to a network, and MathJax
    probes font loading with a font at about:blank: not counted); ``requested``: every URL;
    ``fonts``: MathJax's font files fetched."""
    with new_page(offline_browser) as page:
        o = Opened(request.param, page, served)
        page.on("request", lambda r: o.requested.append(r.url))
        page.on("requestfailed", lambda r: r.url.startswith("http") and o.failed.append(f"{r.url}: {r.failure}"))
        page.on("response", lambda r: r.status >= 400 and o.failed.append(f"{r.url}: HTTP {r.status}"))
        page.on("response", lambda r: "/mathjax/fonts/" in r.url and r.ok and o.fonts.append(r.url))
        page.goto(f"{served}/{o.name}.html", wait_until="load")
        page.wait_for_function("window.MathJax && MathJax.Hub")
        page.evaluate("() => new Promise(done => MathJax.Hub.Queue(() => done(true)))")
        page.wait_for_load_state("networkidle")
        yield o


def notebook(name: str):
    """The notebook a page is made from (``index`` → index.ipynb)."""
    return nbformat.read(ROOT / f"{name}.ipynb", as_version=4)


def widget_cells(name: str) -> list:
    """Indices of the cells of the page's notebook that show a widget (``.show()``)."""
    return [i for i, c in enumerate(notebook(name).cells) if c.cell_type == "code" and ".show()" in c.source]


def local_widget(source: str):
    """The widget a cell shows, built in this process by the cell's own code (without its
    ``.show()``), from the names in :mod:`qftedu.widgets`."""
    from qftedu import widgets
    from qftedu.widgets._base import Widget

    ns = dict(vars(widgets))
    exec(re.sub(r"^\s*\w+\.show\(\)\s*$", "", source, flags=re.M), ns)
    return next(v for v in ns.values() if isinstance(v, Widget))


def drawn_fraction(img) -> tuple:
    """(width, height, fraction of pixels not white) of the PNG an <img> shows (its data URL)."""
    import matplotlib.image

    src = img.get_attribute("src")
    assert src.startswith("data:image/png;base64,"), f"the still is not an embedded PNG: {src[:60]}"
    rgb = matplotlib.image.imread(io.BytesIO(base64.b64decode(src.split(",", 1)[1])), format="png")[..., :3]
    return rgb.shape[1], rgb.shape[0], float(np.mean(np.any(rgb < 0.95, axis=-1)))


def test_build_log_holds_only_the_pages(site):
    stdout, stderr = site[1]
    assert stderr == ""
    assert stdout and all(LOG_LINE.match(line) for line in stdout.splitlines()), stdout


def test_the_pages_show_widgets():
    assert [n for n in BUILT if widget_cells(n)], "no page built here shows a widget"


def test_page_reads_offline(opened, shots):
    page = opened.page
    page.screenshot(path=shots / f"site-{opened.name.replace('/', '-')}.png")
    assert opened.failed == []
    assert [u for u in opened.requested if u.startswith("http") and not u.startswith(opened.base + "/")] == []
    assert page.locator('script[type="application/vnd.jupyter.widget-view+json"]').count() == 0
    shown = page.inner_text("body")
    assert not [b for b in BROKEN if b in shown]
    assert page.locator('a[href*=".ipynb"]').count() == 0, "a link to a notebook, not to its page"


def test_formulas_typeset_in_the_local_font(opened):
    page = opened.page
    has_math = any("$" in c.source for c in notebook(opened.name).cells if c.cell_type == "markdown")
    if has_math:
        assert page.locator('script[type^="math/tex"]').count() > 0, "no formula typeset"
        assert opened.fonts and all("/STIX-Web/" in u for u in opened.fonts), opened.fonts
    assert page.locator(".MathJax_Error, .merror").count() == 0
    prose = page.evaluate("""() => [...document.querySelectorAll('.jp-MarkdownOutput')].map(el => {
        const c = el.cloneNode(true);
        c.querySelectorAll('code, pre, script').forEach(n => n.remove());
        return c.textContent; }).join('\\n')""")
    left = re.findall(r"\$[^$]{0,40}", prose)
    assert not left, f"formulas left untypeset: {left[:5]}"
    # every font the page declares, used here or not (a letter this page lacks, such as a
    # calligraphic one, would fetch its font only on another page): its first source answers
    declared = page.evaluate("""() => [...document.styleSheets].flatMap(sheet => [...sheet.cssRules])
        .filter(rule => rule instanceof CSSFontFaceRule)
        .map(rule => (rule.style.getPropertyValue('src').match(/url\\("([^"]+)"\\)/) || [])[1])
        .filter(url => url && url.startsWith('http'))""")
    missing = [u for u in sorted(set(declared)) if page.request.get(u).status != 200]
    assert not missing, f"fonts declared but absent: {missing}"


def test_every_widget_shows_its_first_figure(opened, shots):
    page, name = opened.page, opened.name
    cells = page.locator("main > .jp-Cell")
    nb = notebook(name)
    assert cells.count() == len(nb.cells)
    for i in widget_cells(name):
        cell = cells.nth(i)
        cell.scroll_into_view_if_needed()
        cell.screenshot(path=shots / f"site-{name.replace('/', '-')}-widget-{i}.png")
        imgs = cell.locator(".jp-OutputArea-output img")
        assert imgs.count() == 1, f"cell {i}: {imgs.count()} images"
        w, h, drawn = drawn_fraction(imgs.first)
        assert w >= 400 and drawn > 0.02, f"cell {i}: a {w}x{h} image, {drawn:.3f} of it drawn"
        assert imgs.first.evaluate("img => img.complete && img.naturalWidth > 0 && img.getBoundingClientRect().width >= 400")
        local = local_widget(nb.cells[i].source)
        try:
            assert page_text(cell.locator(".qftedu-readout")) == text(local.readout.value)
        finally:
            import matplotlib.pyplot as plt
            plt.close(local.fig)
        assert "make lab" in cell.inner_text()


def test_contents_and_neighbours_lead_to_pages(opened, site):
    out, _ = site
    page, name, served = opened.page, opened.name, opened.base
    on_disk = site_pages(out)
    toc = page.locator(".qftedu-toc a")
    hrefs = [urljoin(page.url, toc.nth(i).get_attribute("href")) for i in range(toc.count())]
    assert sorted(path_of(u, served) for u in hrefs) == on_disk
    current = page.locator('.qftedu-toc a[aria-current="page"]')
    assert current.count() == 1 and path_of(urljoin(page.url, current.get_attribute("href")), served) == f"{name}.html"

    navs = page.locator(".qftedu-pagenav")
    assert navs.count() == 2, "previous / next above and below the page"
    kind = name.split("/")[0] if "/" in name else "chapters"
    kin = [p for p in on_disk if p.startswith(kind + "/")]
    at = kin.index(f"{name}.html") if name != "index" else -1
    expected = {"prev": kin[at - 1] if at > 0 else None, "next": kin[at + 1] if at + 1 < len(kin) else None}
    for rel, want in expected.items():
        links = navs.first.locator(f'a[rel="{rel}"]')
        got = path_of(urljoin(page.url, links.get_attribute("href")), served) if links.count() else None
        assert got == want, f"{rel}: {got}, not {want}"

    links = page.locator(".qftedu-toc a, .qftedu-pagenav a")
    for url in {urljoin(page.url, links.nth(i).get_attribute("href")) for i in range(links.count())}:
        assert page.request.get(url).status == 200, url
