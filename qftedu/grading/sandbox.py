"""Where students' code runs: a sandbox with no network, no other process, and no file of the course.

:func:`command` gives the command that starts :mod:`qftedu.grading._student` in one of three kinds:

``unshare``
    for root (the default there): ``unshare`` (util-linux) makes new PID, mount, network, IPC and
    UTS namespaces, and :mod:`qftedu.grading._jail` builds a file system that holds only the
    system's folders (``/usr``, ``/etc``, the libraries), Python and its packages and the ``qftedu``
    package, all read-only, and an empty ``/tmp`` of its own; then it becomes the user ``nobody``.
``bwrap``
    bubblewrap (the Debian package ``bubblewrap``), for any user (the default when not root): the same
    namespaces and file system, in a user namespace, without capabilities. As root it runs as
    ``nobody`` inside its user namespace.
``none``
    no sandbox (no bubblewrap, not root, or not Linux): the code runs as you, with your files; each
    submission still runs in its own process and hands over only plain data, but it can read what
    you can read and outlive its grading. :func:`choose` warns.

In every kind the grader keeps the time, and a submission's processes are killed when it is done.
"""
from __future__ import annotations

import os
import shutil
import sys
import warnings
from pathlib import Path

__all__ = ["KINDS", "available", "choose", "command", "python", "read_only_paths", "NoSandboxWarning"]

KINDS = ("bwrap", "unshare", "none")
NOBODY = 65534
_SYSTEM = ("/usr", "/etc", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32", "/opt")
ENV = {"HOME": "/tmp/home", "MPLCONFIGDIR": "/tmp/mpl", "IPYTHONDIR": "/tmp/ipython", "MPLBACKEND": "Agg",
       "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1",
       "PYTHONHASHSEED": "0", "LANG": "C.UTF-8", "PATH": "/usr/local/bin:/usr/bin:/bin", "QFTEDU_FAST": "0"}


class NoSandboxWarning(UserWarning):
    """Students' code runs without a sandbox."""


def _is_root() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0


def available() -> list:
    """The sandbox kinds this machine can run, best first (``none`` always)."""
    kinds = []
    if sys.platform.startswith("linux"):
        if _is_root() and shutil.which("unshare") and shutil.which("setpriv"):
            kinds.append("unshare")
        if shutil.which("bwrap"):
            kinds.append("bwrap")
    return kinds + ["none"]


def choose(kind: str = "auto") -> str:
    """``kind``, checked, or the best available for ``"auto"``; warns when it is ``none``."""
    have = available()
    if kind == "auto":
        kind = have[0]
    elif kind not in KINDS:
        raise ValueError(f"sandbox {kind!r}: choose one of auto, {', '.join(KINDS)}")
    elif kind not in have:
        raise ValueError(f"sandbox {kind!r} is not available here (available: {', '.join(have)}): "
                         + ("install bubblewrap (Debian: apt install bubblewrap)" if kind == "bwrap" else "it needs root on Linux"))
    if kind == "none":
        warnings.warn("qftedu.grading: no sandbox (bubblewrap is not installed and this is not root on Linux): students' "
                      "code runs as you and can read your files, use the network and outlive its grading. "
                      "Install bubblewrap (Debian: apt install bubblewrap) to grade in a sandbox.",
                      NoSandboxWarning, stacklevel=2)
    return kind


def read_only_paths() -> list:
    """What a sandbox must see, read-only, besides the system: Python, its packages, ``qftedu``."""
    import qftedu

    paths = {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.dirname(os.path.realpath(sys.executable))}
    paths |= {str(Path(p).resolve()) for p in qftedu.__path__}
    for p in sys.path:
        if p and os.path.isdir(p) and ("site-packages" in p or "dist-packages" in p or p.startswith(sys.base_prefix)):
            paths.add(p)
    out = []
    for p in sorted(paths, key=len):    # drop what a listed or system folder already holds
        if not any(p == q or p.startswith(q.rstrip("/") + "/") for q in out + [s for s in _SYSTEM if os.path.isdir(s)]):
            out.append(p)
    return out


def python(module: str) -> list:
    """argv that runs ``module`` of this ``qftedu`` in isolated mode (no current folder or user site
    on the import path, no PYTHON* variables), importing ``qftedu`` from where this one comes from."""
    import qftedu

    parent = str(Path(qftedu.__path__[0]).resolve().parent)
    boot = "import runpy, sys; sys.path.insert(0, sys.argv.pop(1)); runpy.run_module(sys.argv.pop(1), run_name='__main__')"
    return [sys.executable, "-I", "-c", boot, parent, module]


def _python() -> list:
    return python("qftedu.grading._student")


def cgroup_paths(name: str) -> list:
    """The control-group folders :mod:`qftedu.grading._jail` makes for a sandbox called ``name``."""
    if os.path.exists("/sys/fs/cgroup/cgroup.controllers"):
        return [os.path.join("/sys/fs/cgroup", name)]
    return [os.path.join("/sys/fs/cgroup", c, name) for c in ("memory", "pids")]


def command(kind: str, root: str = None, cgroup: dict = None) -> tuple:
    """(argv, env) that start the student program in a sandbox of ``kind``; ``unshare`` needs
    ``root``, an empty folder to mount the sandbox's file system on (the caller removes it), and
    takes ``cgroup`` ({"name", "memory" (bytes), "pids"}): limits for all its processes together."""
    env = dict(ENV)
    if kind == "none":
        return _python(), {**os.environ, **{k: v for k, v in ENV.items() if k not in ("HOME", "PATH", "MPLCONFIGDIR", "IPYTHONDIR")}}
    if kind == "bwrap":
        argv = ["bwrap", "--unshare-all", "--die-with-parent", "--new-session", "--as-pid-1", "--clearenv"]
        for s in _SYSTEM:
            if os.path.islink(s):
                argv += ["--symlink", os.readlink(s), s]
            elif os.path.isdir(s):
                argv += ["--ro-bind", s, s]
        for p in read_only_paths():
            argv += ["--ro-bind", p, p]
        argv += ["--proc", "/proc", "--dev", "/dev", "--size", str(256 * 2 ** 20), "--tmpfs", "/tmp",
                 "--tmpfs", "/var/tmp", "--chdir", "/tmp"]
        for k, v in env.items():
            argv += ["--setenv", k, v]
        if _is_root():
            argv += ["--unshare-user", "--uid", str(NOBODY), "--gid", str(NOBODY), "--cap-drop", "ALL"]
        return [*argv, "--", *_python()], env
    if kind == "unshare":
        import json

        spec = json.dumps({"system": [s for s in _SYSTEM if os.path.exists(s)], "paths": read_only_paths(),
                           "uid": NOBODY, "argv": _python(), "tmp_size": 256 * 2 ** 20, "root": root,
                           "cgroup": cgroup})
        argv = ["setpriv", "--pdeathsig", "KILL", "--", "unshare", "--pid", "--fork", "--kill-child", "--mount-proc",
                "--net", "--mount", "--ipc", "--uts", "--", sys.executable, "-I", str(Path(__file__).with_name("_jail.py")), spec]
        return argv, env
    raise ValueError(f"sandbox {kind!r}: choose one of {', '.join(KINDS)}")
