"""The JupyterLite build's own checks (tools/build_lite.py), on small files made here: the site's
notebook copies, the verified Pyodide lock, and the closure of the wheels the browser installs.
(The site itself is built and run in Chromium by tests/browser/test_lite.py.)"""
from __future__ import annotations

import hashlib
import json
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import nbformat
import pytest
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import build_lite  # noqa: E402
from build_lite import LiteBuildError  # noqa: E402

NOTEBOOKS = [ROOT / "index.ipynb", *sorted((ROOT / "chapters").glob("[0-9][0-9]-*.ipynb")),
             *sorted((ROOT / "exercises").glob("[0-9][0-9]-*.ipynb"))]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_site_copy_of_each_notebook(path):
    """The copy is the notebook with the Pyodide kernel, no outputs, and one cell installing
    qftedu before its first code cell; every other cell is the source's, in order."""
    nb = nbformat.read(path, as_version=4)
    copy = build_lite.lite_notebook(nb)
    nbformat.validate(copy)
    assert copy.metadata.kernelspec == build_lite.KERNELSPEC
    assert not any(c.get("outputs") or c.get("execution_count") for c in copy.cells if c.cell_type == "code")
    installs = [i for i, c in enumerate(copy.cells) if c.source == build_lite.INSTALL_CELL]
    code = [i for i, c in enumerate(copy.cells) if c.cell_type == "code"]
    if any(c.cell_type == "code" for c in nb.cells):
        assert installs == code[:1]
        rest = copy.cells[:installs[0]] + copy.cells[installs[0] + 1:]
    else:
        assert installs == []
        rest = copy.cells
    assert [(c.cell_type, c.source, c.get("id")) for c in rest] == [(c.cell_type, c.source, c.get("id")) for c in nb.cells]
    assert len({c.get("id") for c in copy.cells}) == len(copy.cells)
    assert nb.metadata.kernelspec.name == "python3"          # the source is not changed


# ---------------------------------------------------------------------------- the Pyodide lock
def _pyodide_set(tmp_path: Path, packages: dict, version: str = build_lite.PYODIDE_VERSION) -> Path:
    """A fake Pyodide file set: ``packages`` = {name: (file content or None for no file, depends)}."""
    lock = {"info": {"version": version}, "packages": {}}
    for name, (content, depends) in packages.items():
        fname = f"{name}-1.0-py3-none-any.whl"
        data = (content or f"recorded {name}").encode()
        if content is not None:
            (tmp_path / fname).write_bytes(data)
        lock["packages"][name] = {"name": name, "version": "1.0", "file_name": fname, "depends": depends,
                                  "sha256": hashlib.sha256(f"recorded {name}".encode()).hexdigest(),
                                  "package_type": "package"}
    (tmp_path / "pyodide-lock.json").write_text(json.dumps(lock))
    (tmp_path / "pyodide.js").write_text("")
    return tmp_path


def test_held_lock_lists_only_the_files_held(tmp_path):
    d = _pyodide_set(tmp_path, {"a": ("recorded a", ["b"]), "b": ("recorded b", []), "c": (None, [])})
    held = build_lite.held_lock(d)
    assert set(held["packages"]) == {"a", "b"} and held["info"]["version"] == build_lite.PYODIDE_VERSION
    assert build_lite.lock_versions(held) == {"a": Version("1.0"), "b": Version("1.0")}


def test_held_lock_refuses_a_changed_file(tmp_path):
    d = _pyodide_set(tmp_path, {"a": ("recorded a", []), "b": ("tampered", [])})
    with pytest.raises(LiteBuildError, match=r"b-1\.0-py3-none-any\.whl: sha256 differs .* for b"):
        build_lite.held_lock(d)


def test_held_lock_refuses_a_package_without_its_dependencies(tmp_path):
    d = _pyodide_set(tmp_path, {"a": ("recorded a", ["B_"]), "b-": (None, [])})
    with pytest.raises(LiteBuildError, match=r"the package a is held but its dependencies \['B_'\] are not"):
        build_lite.held_lock(d)


def test_held_lock_refuses_another_version(tmp_path):
    d = _pyodide_set(tmp_path, {"a": ("recorded a", [])}, version="0.26.4")
    with pytest.raises(LiteBuildError, match=r"Pyodide 0\.26\.4, not 0\.27\.7"):
        build_lite.held_lock(d)


def test_find_pyodide_refuses_a_folder_without_pyodide(tmp_path, monkeypatch):
    monkeypatch.delenv("QFTEDU_PYODIDE", raising=False)
    with pytest.raises(LiteBuildError, match="no pyodide.js here"):
        build_lite.find_pyodide(str(tmp_path))
    monkeypatch.setenv("QFTEDU_PYODIDE", str(tmp_path))
    with pytest.raises(LiteBuildError, match="no pyodide.js here"):
        build_lite.find_pyodide()
    (tmp_path / "pyodide.js").write_text("")
    assert build_lite.find_pyodide() == tmp_path.resolve()


def test_the_shared_pyodide_set_holds_what_the_course_needs(monkeypatch):
    monkeypatch.delenv("QFTEDU_PYODIDE", raising=False)
    found = build_lite.find_pyodide()
    if found is None:
        pytest.skip("no shared Pyodide file set beside this checkout")
    held = build_lite.lock_versions(build_lite.held_lock(found))
    for name in ("numpy", "scipy", "matplotlib", "pillow", "ipython", "traitlets", "micropip"):
        assert name in held, name


# ---------------------------------------------------------------------------- the wheels' closure
def _wheel(folder: Path, name: str, version: str, requires=()) -> Path:
    """A wheel holding only its metadata."""
    path = folder / f"{name}-{version}-py3-none-any.whl"
    meta = "".join([f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n",
                    *(f"Requires-Dist: {r}\n" for r in requires)])
    with zipfile.ZipFile(path, "w") as z:
        z.writestr(f"{name}-{version}.dist-info/METADATA", meta)
    return path


def _installed(versions):
    def version(name):
        try:
            return versions[name]
        except KeyError:
            raise metadata.PackageNotFoundError(name) from None
    return version


def test_resolve_follows_requirements_for_pyodide(tmp_path):
    first = _wheel(tmp_path, "qftedu", "0.1.0", ["numpy>=1.26", "Foo_Bar>=1", "winonly; sys_platform == 'win32'",
                                                 "docs; extra == 'docs'", "ipykernel>=6; python_version < '3.0'"])
    asked = []

    def fetch(name, version, why):
        asked.append((name, version, why))
        return _wheel(tmp_path, "foo-bar", version, ["numpy<3", "qftedu"])

    got = build_lite.resolve(first, {"numpy": Version("2.0.2")}, fetch, _installed({"Foo_Bar": "1.5"}))
    assert [p.name for p in got] == ["foo-bar-1.5-py3-none-any.whl", "qftedu-0.1.0-py3-none-any.whl"]
    assert asked == [("Foo_Bar", "1.5", "qftedu → foo-bar")]


@pytest.mark.parametrize("provided, installed, message", [
    ({"numpy": Version("1.25")}, {}, r"qftedu 0\.1\.0 requires numpy>=1\.26, but Pyodide or its kernel has numpy 1\.25"),
    ({}, {"numpy": "1.25"}, r"qftedu requires numpy>=1\.26, but 1\.25 is installed here"),
    ({}, {}, r"qftedu requires numpy>=1\.26: not installed here"),
])
def test_resolve_refuses_an_unmet_requirement(tmp_path, provided, installed, message):
    first = _wheel(tmp_path, "qftedu", "0.1.0", ["numpy>=1.26"])
    with pytest.raises(LiteBuildError, match=message):
        build_lite.resolve(first, provided, lambda *a: pytest.fail("nothing to fetch"), _installed(installed))


def test_resolve_checks_requirements_between_the_site_wheels(tmp_path):
    first = _wheel(tmp_path, "qftedu", "0.1.0", ["foo>=1", "bar"])
    wheels = {"foo": ("1.0", []), "bar": ("2.0", ["foo>=1.5"])}

    def fetch(name, version, why):
        return _wheel(tmp_path, name, version, wheels[name][1])

    with pytest.raises(LiteBuildError, match=r"bar 2\.0 requires foo>=1\.5, but this site has foo 1\.0"):
        build_lite.resolve(first, {}, fetch, _installed({k: v[0] for k, v in wheels.items()}))


def test_a_cdn_site_loads_pyodide_from_its_cdn(tmp_path, monkeypatch):
    """``--cdn``: no Pyodide in the site, its URL the CDN's of the same version; the wheels are
    checked against the full lock (so typing-extensions, which Pyodide ships, is not among them)."""
    monkeypatch.delenv("QFTEDU_PYODIDE", raising=False)
    found = build_lite.find_pyodide()
    if found is None:
        pytest.skip("no shared Pyodide file set beside this checkout (its lock file stands in for the CDN's)")
    summary = build_lite.build(tmp_path / "site", found, cdn=True)
    config = json.loads((tmp_path / "site" / "jupyter-lite.json").read_text())["jupyter-config-data"]
    kernel = config["litePluginSettings"][build_lite.KERNEL_PLUGIN]
    assert kernel["pyodideUrl"] == build_lite.CDN and f"v{build_lite.PYODIDE_VERSION}/" in build_lite.CDN
    assert kernel["disablePyPIFallback"] is True
    assert not (tmp_path / "site" / "static" / "pyodide").exists() and summary["pyodide"] == build_lite.CDN
    names = {w.split("-")[0] for w in summary["wheels"]}
    assert {"qftedu", "control", "ipympl", "anywidget"} <= names and "typing_extensions" not in names


def test_resolve_follows_the_extras_asked(tmp_path):
    """``foo[fast]`` brings what foo's extra ``fast`` needs, also when foo was first asked without it;
    an extra of a package Pyodide ships cannot be checked, and is refused."""
    first = _wheel(tmp_path, "qftedu", "0.1.0", ["foo", "bar"])
    wheels = {"foo": ["speedy; extra == 'fast'", "never; extra == 'other'"], "bar": ["foo[fast]"], "speedy": []}
    asked = []

    def fetch(name, version, why):
        asked.append(name)
        return _wheel(tmp_path, name, version, wheels[name])

    got = build_lite.resolve(first, {}, fetch, _installed({"foo": "1", "bar": "1", "speedy": "1"}))
    assert sorted(p.name.split("-")[0] for p in got) == ["bar", "foo", "qftedu", "speedy"]
    assert sorted(asked) == ["bar", "foo", "speedy"]
    first = _wheel(tmp_path, "qftedu", "0.1.0", ["numpy[typing]"])
    with pytest.raises(LiteBuildError, match=r"Pyodide ships numpy, but what its extras \['typing'\] need"):
        build_lite.resolve(first, {"numpy": Version("2.0.2")}, fetch, _installed({}))
