"""Fixtures of the real-browser tests: Debian's Chromium driven by Playwright, the lecture demos
under Voila, chapters in JupyterLab, and an offline Chromium for the static site; each server on
127.0.0.1 and stopped after the session (also when a test fails or is interrupted).

Without /usr/bin/chromium the tests are skipped, unless ``QFTEDU_REQUIRE_BROWSER=1`` (set by
``.ci/run``, which installs Chromium), when they fail. Screenshots go to ``build/screenshots/``
(or ``$QFTEDU_SCREENSHOTS``) for review.
"""
from __future__ import annotations

import json
import os
import shutil
from contextlib import contextmanager
from pathlib import Path

import pytest

from qftedu.websocket import LAB_FLAG, VOILA_FLAG

from . import servers

ROOT = Path(__file__).resolve().parents[2]


#: On top of servers.CHROMIUM_FLAGS for :func:`offline_browser`: every host name but 127.0.0.1
#: fails to resolve, so a page that needs a CDN shows it as a failed request.
OFFLINE = ["--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1"]


@pytest.fixture(scope="session")
def playwright():
    """Playwright's sync API, one for the whole session (a second one cannot start while the first
    runs its event loop); skips, or fails under QFTEDU_REQUIRE_BROWSER, without /usr/bin/chromium."""
    if not Path(servers.CHROMIUM).exists():
        msg = f"{servers.CHROMIUM} is missing (apt-get install -y chromium)"
        if os.environ.get("QFTEDU_REQUIRE_BROWSER", "") not in ("", "0"):
            pytest.fail(msg + ", and QFTEDU_REQUIRE_BROWSER is set")
        pytest.skip(msg)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@contextmanager
def chromium(playwright, extra_flags=()):
    """Debian's Chromium, launched by Playwright with :data:`servers.CHROMIUM_FLAGS` and
    ``extra_flags``."""
    b = playwright.chromium.launch(executable_path=servers.CHROMIUM, args=servers.CHROMIUM_FLAGS + list(extra_flags))
    try:
        yield b
    finally:
        b.close()


@contextmanager
def new_page(browser):
    """A page in a fresh context (1600 x 1200), closed afterwards."""
    context = browser.new_context(viewport={"width": 1600, "height": 1200})
    pg = context.new_page()
    pg.set_default_timeout(30_000)
    try:
        yield pg
    finally:
        context.close()


@pytest.fixture(scope="session")
def browser(playwright):
    with chromium(playwright) as b:
        yield b


@pytest.fixture(scope="session")
def offline_browser(playwright):
    """Chromium that resolves no host but 127.0.0.1 (:data:`OFFLINE`): the static site's tests."""
    with chromium(playwright, OFFLINE) as b:
        yield b


@pytest.fixture
def page(browser):
    with new_page(browser) as pg:
        yield pg


@pytest.fixture(scope="session")
def shots() -> Path:
    d = Path(os.environ.get("QFTEDU_SCREENSHOTS", ROOT / "build" / "screenshots"))
    d.mkdir(parents=True, exist_ok=True)
    return d


@pytest.fixture(scope="session")
def voila(tmp_path_factory):
    """The base URL of Voila serving ``demos/`` (what ``make demo`` runs)."""
    port = servers.free_port()
    log = tmp_path_factory.mktemp("voila") / "voila.log"
    proc = servers.start([str(servers.BIN / "voila"), str(ROOT / "demos"), "--no-browser", f"--port={port}",
                          "--Voila.ip=127.0.0.1", "--show_tracebacks=True", VOILA_FLAG],
                         f"http://127.0.0.1:{port}/", log)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        servers.stop(proc)


@pytest.fixture(scope="session")
def lab(tmp_path_factory):
    """The base URL of JupyterLab over a copy of the chapters (so nothing is saved into the
    repository), with fresh settings: no news popup, every cell kept in the page."""
    tmp = tmp_path_factory.mktemp("lab")
    shutil.copytree(ROOT / "chapters", tmp / "chapters")
    settings = tmp / "settings"
    for name, value in {
        "@jupyterlab/apputils-extension/notification": {"fetchNews": "false", "checkForUpdates": False},
        "@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
    }.items():
        f = settings / (name + ".jupyterlab-settings")
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(json.dumps(value))
    port = servers.free_port()
    cmd = [str(servers.BIN / "jupyter-lab"), "--no-browser", f"--port={port}", "--ServerApp.ip=127.0.0.1",
           "--IdentityProvider.token=", "--ServerApp.password=", f"--ServerApp.root_dir={tmp}", LAB_FLAG]
    if os.geteuid() == 0:
        cmd.append("--allow-root")
    env = {"JUPYTERLAB_SETTINGS_DIR": str(settings), "JUPYTERLAB_WORKSPACES_DIR": str(tmp / "workspaces")}
    proc = servers.start(cmd, f"http://127.0.0.1:{port}/lab", tmp / "lab.log", env=env)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        servers.stop(proc)
