"""Build the course as a JupyterLite site (``make lite``): JupyterLab and a Python kernel (Pyodide,
CPython compiled to WebAssembly) running in the reader's browser, with nothing installed.

What the site holds (``lite/`` by default):

- ``files/``: the index, every chapter and the released exercises (solutions stubbed, hidden tests
  removed), generated from the repository's notebooks at build time: outputs cleared, the kernel
  ``python`` (Pyodide's), and a first cell ``%pip install qftedu`` (:data:`INSTALL_CELL`) added,
  which installs the package from the site itself. There is no second copy of a notebook to keep in step.
- ``pypi/``: the wheels that first cell installs: ``qftedu`` built from this checkout, and every
  pure-Python dependency of it that Pyodide does not ship (``control``, ``ipympl``, ``anywidget`` …),
  at the versions installed in this environment (the ones the tests ran), downloaded from PyPI by
  pip. The closure is checked here: every requirement of every wheel, markers evaluated for
  Pyodide, is met by a wheel of the site, a package of Pyodide's lock file, or the kernel, at a
  version its specifier allows; otherwise the build stops and names it. PyPI is never consulted
  from the browser (``disablePyPIFallback``).
- ``static/pyodide/``: Pyodide itself, when a local copy is found (``--pyodide DIR``, else
  ``$QFTEDU_PYODIDE``, else ``shared/pyodide-0.27.7`` beside the checkout or a folder above it).
  Each of its wheels and zips must match the sha256 recorded in its ``pyodide-lock.json``; the
  site's lock file lists only the packages the copy holds (the others would be fetched from the
  copy and fail), and a package whose dependencies are missing stops the build. Without a local
  copy (or with ``--cdn``) the site loads Pyodide 0.27.7 from its CDN (``cdn.jsdelivr.net``), so
  it needs the network.
- the federated extensions the widgets need: the Pyodide kernel, ipywidgets' manager, ipympl
  (``jupyter-matplotlib``) and ``anywidget``; no others from this environment.

The build tools (jupyterlite-core and the Pyodide kernel, pinned in :data:`JUPYTERLITE`) are
installed on first use into ``build/lite-tools``, not into the course's environment: there the
Pyodide kernel's JupyterLab extension would be loaded by ``make lab``'s JupyterLab too, and fail.

What does not work in the browser: the grader (``python -m qftedu.grading``: it runs each student's
notebook in a sandboxed subprocess), the lecture demos (Voila), and anything else that starts a
process or needs a server.

Usage: python tools/build_lite.py [--out lite] [--pyodide DIR | --cdn] [--serve PORT]
(``--serve``: after building, serve the site at http://127.0.0.1:PORT/ until Ctrl-C.)
"""
from __future__ import annotations

import argparse
import email.parser
import functools
import hashlib
import http.server
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
import zipfile
from importlib import metadata
from pathlib import Path

import nbformat
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import build_site  # noqa: E402  (the pages: the same chapters and released exercises as make html)

#: the JupyterLite build tools, known to work with Pyodide 0.27.7
JUPYTERLITE = ("jupyterlite-core==0.6.4", "jupyterlite-pyodide-kernel==0.6.1")
TOOLS = ROOT / "build" / "lite-tools"
PYODIDE_VERSION = "0.27.7"
CDN = f"https://cdn.jsdelivr.net/pyodide/v{PYODIDE_VERSION}/full/pyodide.js"
KERNEL_PLUGIN = "@jupyterlite/pyodide-kernel-extension:kernel"
#: the federated extensions the site carries (share/jupyter/labextensions/<name>: the first in the
#: build tools, the others in this environment)
EXTENSIONS = ("@jupyterlite/pyodide-kernel-extension", "@jupyter-widgets/jupyterlab-manager",
              "jupyter-matplotlib", "anywidget")
#: JupyterLab settings of the site: no news or update checks (the site must not call out), and every
#: cell kept in the page (a chapter's widgets stay live when scrolled past)
SETTINGS = {"@jupyterlab/apputils-extension:notification": {"fetchNews": "false", "checkForUpdates": False},
            "@jupyterlab/notebook-extension:tracker": {"windowingMode": "none"}}
#: the kernel the site's notebooks name
KERNELSPEC = {"name": "python", "display_name": "Python (Pyodide)", "language": "python"}
INSTALL_CELL = "# in the browser (JupyterLite): install the course's package, from this site\n%pip install qftedu"
#: the environment requirement markers are evaluated in: Pyodide 0.27 (CPython 3.12 on Emscripten)
PYODIDE_ENV = {"python_version": "3.12", "python_full_version": "3.12.7", "sys_platform": "emscripten",
               "platform_system": "Emscripten", "platform_machine": "wasm32", "os_name": "posix",
               "implementation_name": "cpython", "platform_python_implementation": "CPython", "extra": ""}


class LiteBuildError(RuntimeError):
    """The site cannot be built as asked: the message names the file, package or requirement."""


# ------------------------------------------------------------------------------------- Pyodide
def find_pyodide(explicit: str | None = None) -> Path | None:
    """The local Pyodide file set to serve: ``explicit``, else ``$QFTEDU_PYODIDE``, else the first
    ``shared/pyodide-<version>`` beside the checkout or beside a folder above it; None if there is
    none (the site then loads Pyodide from its CDN). A path given explicitly (argument or
    environment) that holds no ``pyodide.js`` is an error."""
    given = explicit or os.environ.get("QFTEDU_PYODIDE")
    if given:
        path = Path(given).resolve()
        if not (path / "pyodide.js").is_file():
            raise LiteBuildError(f"{path}: no pyodide.js here (a Pyodide {PYODIDE_VERSION} file set was asked for)")
        return path
    for folder in ROOT.parents:
        path = folder / "shared" / f"pyodide-{PYODIDE_VERSION}"
        if (path / "pyodide.js").is_file():
            return path
    return None


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def held_lock(pyodide: Path) -> dict:
    """The lock file of the local Pyodide set ``pyodide``, restricted to the packages whose file it
    holds, each checked against its recorded sha256. Raises if the version is not
    :data:`PYODIDE_VERSION`, a file's hash differs, or a held package depends on one not held."""
    lock = json.loads((pyodide / "pyodide-lock.json").read_text())
    version = lock.get("info", {}).get("version")
    if version != PYODIDE_VERSION:
        raise LiteBuildError(f"{pyodide}/pyodide-lock.json is Pyodide {version}, not {PYODIDE_VERSION}")
    held = {}
    for name, pkg in lock["packages"].items():
        f = pyodide / pkg["file_name"]
        if f.is_file():
            if _sha256(f) != pkg["sha256"]:
                raise LiteBuildError(f"{f}: sha256 differs from the one pyodide-lock.json records for {name}")
            held[name] = pkg
    names = {canonicalize_name(n) for n in held}
    for name, pkg in held.items():
        missing = [d for d in pkg.get("depends", []) if canonicalize_name(d) not in names]
        if missing:
            raise LiteBuildError(f"{pyodide}: the package {name} is held but its dependencies {missing} are not")
    return {**lock, "packages": held}


def lock_versions(lock: dict) -> dict:
    """{canonical name: Version} of the Python packages of a Pyodide lock file (not its shared
    libraries, such as openblas, whose versions are not Python's)."""
    return {canonicalize_name(n): Version(p["version"]) for n, p in lock["packages"].items()
            if p.get("package_type", "package") == "package"}


# ------------------------------------------------------------------------------------- wheels
def wheel_meta(whl: Path) -> tuple[str, Version, list]:
    """(canonical name, version, every requirement (a ``Requirement``, markers not evaluated)) of a wheel."""
    with zipfile.ZipFile(whl) as z:
        name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA") and n.count("/") == 1)
        msg = email.parser.Parser().parsestr(z.read(name).decode())
    return canonicalize_name(msg["Name"]), Version(msg["Version"]), [Requirement(r) for r in msg.get_all("Requires-Dist") or []]


def in_pyodide(reqs: list, extras=frozenset()) -> list:
    """Those of the requirements ``reqs`` that Pyodide installs for their package asked with
    ``extras``: markers evaluated in :data:`PYODIDE_ENV`, with ``extra`` each of them (or none)."""
    envs = [{**PYODIDE_ENV, "extra": e} for e in ("", *sorted(extras))]
    return [r for r in reqs if r.marker is None or any(r.marker.evaluate(env) for env in envs)]


def _pip(*args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True, text=True)
    if r.returncode:
        raise LiteBuildError(f"pip {' '.join(args)} failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")


def download_pure(name: str, version: str, dest: Path, why: str) -> Path:
    """The pure-Python wheel (py3-none-any) of ``name==version`` from the package index, into
    ``dest``; ``why``: the chain of requirements that needs it (for the error)."""
    before = set(dest.glob("*.whl"))
    try:
        _pip("download", "--quiet", "--no-deps", "--only-binary=:all:", "--platform", "any",
             "--python-version", "3.12", "--implementation", "py", "--abi", "none",
             "--dest", str(dest), f"{name}=={version}")
    except LiteBuildError as e:
        raise LiteBuildError(f"{name} {version} ({why}) has no pure-Python "
                             f"wheel to download, and Pyodide does not ship it: {e}") from None
    new = set(dest.glob("*.whl")) - before
    found = [w for w in new | before if wheel_meta(w)[:2] == (canonicalize_name(name), Version(version))]
    if not found:
        raise LiteBuildError(f"pip downloaded no wheel of {name} {version}")
    return found[0]


def resolve(first: Path, provided: dict, fetch, installed=metadata.version) -> list[Path]:
    """The wheels a browser needs to install the wheel ``first``: it and, recursively, every
    requirement (:func:`in_pyodide`, with the extras asked of each) not in ``provided`` ({canonical
    name: Version}: what Pyodide and its kernel ship), each at the version ``installed(name)``
    gives (the one tested here), got by ``fetch(name, version, why)`` → the wheel's path (``why``:
    the chain of requirements, for its errors). Every requirement must be met by the version the
    site or ``provided`` has; otherwise :class:`LiteBuildError` names the package and the requirement."""
    site: dict = {}                                 # name → (version, wheel)
    asked: dict = {}                                # name → the extras asked of it
    first_name = wheel_meta(first)[0]
    chain = {first_name: first_name}                # name → how the first wheel comes to need it
    todo = [first]
    while todo:
        whl = todo.pop()
        name, version, reqs = wheel_meta(whl)
        site[name] = (version, whl)
        for req in in_pyodide(reqs, asked.get(name, frozenset())):
            dep = canonicalize_name(req.name)
            if dep in site or dep in provided:
                have = site[dep][0] if dep in site else provided[dep]
                if not req.specifier.contains(have, prereleases=True):
                    where = "this site" if dep in site else "Pyodide or its kernel"
                    raise LiteBuildError(f"{name} {version} requires {req}, but {where} has {dep} {have}")
                if dep not in site and req.extras:
                    raise LiteBuildError(f"{name} requires {req}: Pyodide ships {dep}, but what its extras "
                                         f"{sorted(req.extras)} need cannot be checked here")
                if dep in site and not set(req.extras) <= asked.get(dep, frozenset()):
                    asked[dep] = asked.get(dep, frozenset()) | set(req.extras)
                    todo.append(site[dep][1])          # again, for what the new extras need
                continue
            try:
                version_here = installed(req.name)
            except metadata.PackageNotFoundError:
                raise LiteBuildError(f"{name} requires {req}: not installed here, so no tested version to ship") from None
            if not req.specifier.contains(version_here, prereleases=True):
                raise LiteBuildError(f"{name} requires {req}, but {version_here} is installed here")
            chain[dep] = f"{chain[name]} → {dep}"
            asked[dep] = frozenset(req.extras)
            site[dep] = (Version(version_here), fetch(req.name, version_here, chain[dep]))
            todo.append(site[dep][1])
    return sorted(w for _, w in site.values())


def wheels(pypi: Path, provided: dict) -> list[Path]:
    """Write into ``pypi`` the wheel of qftedu built from this checkout and the wheels it needs in
    the browser (:func:`resolve`, downloading pure-Python wheels from the package index). Returns them."""
    pypi.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        _pip("wheel", "--quiet", "--no-deps", "--wheel-dir", tmp, str(ROOT))
        (qftedu_whl,) = Path(tmp).glob("qftedu-*.whl")
        shutil.copy2(qftedu_whl, pypi / qftedu_whl.name)
    return resolve(pypi / qftedu_whl.name, provided, lambda name, version, why: download_pure(name, version, pypi, why))


def kernel_provided(extension: Path) -> dict:
    """{canonical name: Version} of the wheels the Pyodide kernel's extension (its folder) brings:
    piplite, its ipykernel and widgetsnbextension shims …"""
    out = {}
    for whl in (extension / "static" / "pypi").glob("*.whl"):
        name, version, _ = wheel_meta(whl)
        out[name] = max(version, out.get(name, version))
    return out


# ------------------------------------------------------------------------------------- notebooks
def lite_notebook(nb) -> nbformat.NotebookNode:
    """The site's copy of a course notebook: outputs cleared, the Pyodide kernel, and (if it has
    code) a first cell installing qftedu from the site."""
    out = nbformat.reads(nbformat.writes(nb), as_version=4)
    for cell in out.cells:
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
    out.metadata["kernelspec"] = dict(KERNELSPEC)
    out.metadata.get("language_info", {}).pop("version", None)
    if any(c.cell_type == "code" for c in out.cells):
        cell = nbformat.v4.new_code_cell(INSTALL_CELL, metadata={"tags": ["lite-install"]})
        cell.id = "lite-install"
        first_code = next(i for i, c in enumerate(out.cells) if c.cell_type == "code")
        out.cells.insert(first_code, cell)
    return out


def notebooks(files: Path) -> list[Path]:
    """Write the site's copies of the index, the chapters and the released exercises into ``files``."""
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        pages = build_site.collect(None, Path(tmp))
        for src, name in [(ROOT / "index.ipynb", "index")] + [(p.source, p.name) for p in pages]:
            path = files / f"{name}.ipynb"
            path.parent.mkdir(parents=True, exist_ok=True)
            nbformat.write(lite_notebook(nbformat.read(src, as_version=4)), path)
            written.append(path)
    return written


# ------------------------------------------------------------------------------------- the site
def lite_tools() -> Path:
    """The folder of the JupyterLite build tools (:data:`JUPYTERLITE`), installed there by pip the
    first time (and again when the pins change)."""
    stamp = TOOLS / ".installed"
    if stamp.is_file() and stamp.read_text() == " ".join(JUPYTERLITE):
        return TOOLS
    if TOOLS.exists():
        shutil.rmtree(TOOLS)
    _pip("install", "--quiet", "--target", str(TOOLS), *JUPYTERLITE)
    stamp.write_text(" ".join(JUPYTERLITE))
    return TOOLS


def _labextension(name: str, tools: Path) -> Path:
    """The installed federated extension ``name``: in the build tools, else in this environment."""
    for root in (tools, Path(sys.prefix)):
        path = root / "share" / "jupyter" / "labextensions" / name
        if (path / "package.json").is_file():
            return path
    raise LiteBuildError(f"the JupyterLab extension {name} is installed neither in {tools} nor in {sys.prefix}")


def cdn_lock(pyodide: Path | None) -> dict:
    """Pyodide's full lock file, to check the wheels against when the site loads Pyodide from its
    CDN: the local copy's, else the CDN's own."""
    if pyodide is not None:
        return json.loads((pyodide / "pyodide-lock.json").read_text())
    url = CDN.rsplit("/", 1)[0] + "/pyodide-lock.json"
    try:
        with urllib.request.urlopen(url, timeout=60) as r:
            return json.loads(r.read())
    except OSError as e:
        raise LiteBuildError(f"{url}: {e} (no local Pyodide {PYODIDE_VERSION} either: give --pyodide DIR)") from None


def build(out: Path, pyodide: Path | None, cdn: bool = False) -> dict:
    """Build the site into ``out`` (emptied first). ``pyodide``: the local Pyodide file set (see
    :func:`find_pyodide`), served from the site unless ``cdn`` or None, when the site loads
    Pyodide from its CDN. Returns a summary: notebooks, wheels, where Pyodide comes from, bytes."""
    tools = lite_tools()
    extensions = {ext: _labextension(ext, tools) for ext in EXTENSIONS}
    local = pyodide is not None and not cdn
    with tempfile.TemporaryDirectory() as tmp:
        lite = Path(tmp)
        written = notebooks(lite / "files")
        settings = {"disablePyPIFallback": True}
        if local:
            lock = held_lock(pyodide)
            dest = lite / "static" / "pyodide"
            dest.mkdir(parents=True)
            for f in sorted(pyodide.iterdir()):
                if f.is_file() and f.name not in ("pyodide-lock.json", "verify.py", "README.md"):
                    shutil.copy2(f, dest / f.name)
            (dest / "pyodide-lock.json").write_text(json.dumps(lock))
        else:
            lock = cdn_lock(pyodide)
            settings["pyodideUrl"] = CDN
        whls = wheels(lite / "pypi", {**lock_versions(lock), **kernel_provided(extensions[EXTENSIONS[0]])})
        for ext, path in extensions.items():
            shutil.copytree(path, lite / "labextensions" / ext)
        (lite / "jupyter-lite.json").write_text(json.dumps({
            "jupyter-lite-schema-version": 0,
            "jupyter-config-data": {"appName": "qftedu", "litePluginSettings": {KERNEL_PLUGIN: settings}}}))
        (lite / "overrides.json").write_text(json.dumps(SETTINGS))     # found there by the build
        (lite / "jupyter_lite_config.json").write_text(json.dumps({
            "LiteBuildConfig": {"ignore_sys_prefix": ["federated_extensions"], "no_sourcemaps": True},
            "FederatedExtensionAddon": {"extra_labextensions_path": [str(lite / "labextensions")]}}))
        if out.exists():
            shutil.rmtree(out)
        r = subprocess.run([sys.executable, "-c", "from jupyterlite_core.app import main; main()", "build",
                            "--lite-dir", str(lite), "--output-dir", str(out.resolve())], cwd=lite, capture_output=True,
                           text=True, env={**os.environ, "PYTHONPATH": str(tools)})
        if r.returncode:
            raise LiteBuildError(f"jupyter lite build failed:\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}")
    if (out / "lab" / "favicon.ico").is_file():          # what a browser asks every site for
        shutil.copy2(out / "lab" / "favicon.ico", out / "favicon.ico")
    size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    return {"notebooks": len(written), "wheels": [w.name for w in whls],
            "pyodide": str(pyodide) if local else CDN, "bytes": size}


class Handler(http.server.SimpleHTTPRequestHandler):
    """Static files with the types a JupyterLite site needs (WebAssembly, ES modules), never cached."""

    extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map,
                      ".wasm": "application/wasm", ".mjs": "text/javascript", ".js": "text/javascript",
                      ".json": "application/json", ".whl": "application/octet-stream"}

    def end_headers(self):
        self.send_header("Cache-Control", "no-store")
        super().end_headers()

    def log_message(self, *args):
        pass


def server(root: Path, port: int = 0, handler=Handler) -> http.server.ThreadingHTTPServer:
    """A static HTTP server of ``root`` on 127.0.0.1:``port`` (0: a free port) with ``handler`` (a
    :class:`Handler`), not yet serving (call ``serve_forever``, in a thread if need be;
    ``server_address[1]`` is the port)."""
    return http.server.ThreadingHTTPServer(("127.0.0.1", port), functools.partial(handler, directory=str(root)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "lite"))
    ap.add_argument("--pyodide", metavar="DIR", help=f"a local Pyodide {PYODIDE_VERSION} file set to serve")
    ap.add_argument("--cdn", action="store_true", help="load Pyodide from its CDN, even if a local copy is found")
    ap.add_argument("--serve", type=int, metavar="PORT", help="then serve the site on 127.0.0.1:PORT")
    a = ap.parse_args(argv)
    out = Path(a.out)
    t0 = time.perf_counter()
    try:
        pyodide = find_pyodide(a.pyodide)
        summary = build(out, pyodide, cdn=a.cdn)
    except LiteBuildError as e:
        raise SystemExit(f"make lite: {e}")
    print(f"wrote {out}: {summary['notebooks']} notebooks, {len(summary['wheels'])} wheels, "
          f"{summary['bytes'] / 1e6:.0f} MB, Pyodide from {summary['pyodide']}, in {time.perf_counter() - t0:.0f} s")
    if pyodide is None and not a.cdn:
        print(f"(no local Pyodide {PYODIDE_VERSION} found: the site loads it from {CDN}, so it needs the network)")
    if a.serve is not None:
        httpd = server(out, a.serve)
        print(f"serving http://127.0.0.1:{httpd.server_address[1]}/lab/index.html?path=index.ipynb  (Ctrl-C stops)")
        try:
            httpd.serve_forever()
        except KeyboardInterrupt:
            pass
        finally:
            httpd.server_close()


if __name__ == "__main__":
    main()
