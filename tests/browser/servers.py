"""Start and stop the servers the browser tests drive (Voila, JupyterLab), and launch Chromium.

Every server runs in its own process group on 127.0.0.1 at a free port. :func:`stop` ends the
server and every process it started (its kernels included, which jupyter_client puts in sessions
of their own), first with SIGTERM, then SIGKILL: the fixtures call it in a ``finally``, so a
failing or interrupted test leaves nothing running.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
#: Chromium's flags on this kind of machine: headless, as root, no network beyond localhost.
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
BIN = Path(sys.executable).parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _children(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc), deepest last."""
    parent = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def start(cmd: list[str], url: str, log: Path, env: dict | None = None, cwd=None, timeout: float = 90.0):
    """Start ``cmd`` in a new process group, logging to ``log``; wait until ``url`` answers."""
    env = {**os.environ, **(env or {})}
    env.pop("MPLBACKEND", None)      # the kernels choose ipympl themselves (qftedu.setup)
    fh = open(log, "w")
    proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, cwd=cwd, start_new_session=True)
    proc._log = fh
    t0 = time.monotonic()
    while True:
        if proc.poll() is not None:
            stop(proc)
            raise RuntimeError(f"{cmd[0]} exited with {proc.returncode} before serving; log:\n{log.read_text()[-3000:]}")
        try:
            urllib.request.urlopen(url, timeout=2).close()
            return proc
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            if time.monotonic() - t0 > timeout:
                stop(proc)
                raise RuntimeError(f"{url} did not answer within {timeout:g} s; log:\n{log.read_text()[-3000:]}")
            time.sleep(0.3)


def stop(proc, grace: float = 10.0) -> None:
    """Stop a server started by :func:`start` and all its descendants (kernels included)."""
    kids = _children(proc.pid)
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        try:
            proc.wait(grace)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(grace)
    for k in kids:                    # kernels live in sessions of their own
        try:
            os.kill(k, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc._log.close()
