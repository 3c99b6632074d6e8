"""Build a sandbox's file system and drop root (``python -I .../qftedu/grading/_jail.py SPEC``: a script
that imports nothing of ``qftedu``, so it starts in milliseconds).

Run by :func:`qftedu.grading.sandbox.command` as PID 1 of new PID, mount, network, IPC and UTS
namespaces made by ``unshare``, as root. ``SPEC`` (JSON) names the system folders and the other
paths to show read-only, the user to become and the program to run. The new root is a tmpfs that
holds only those paths (bind mounts, read-only, no set-uid), ``/proc`` of the new PID namespace, the
character devices a program needs, and an empty ``/tmp``; then the process changes root, becomes
``uid`` with no groups and no way to regain privileges, and runs the program (which stays PID 1).
"""
from __future__ import annotations

import ctypes
import json
import os
import sys

MS_RDONLY, MS_NOSUID, MS_NODEV, MS_NOEXEC, MS_REMOUNT, MS_BIND, MS_REC, MS_PRIVATE = 1, 2, 4, 8, 32, 4096, 16384, 1 << 18
PR_SET_NO_NEW_PRIVS = 38
_libc = ctypes.CDLL(None, use_errno=True)


def _mount(src, target, fstype, flags, data=None) -> None:
    if _libc.mount(src and src.encode(), target.encode(), fstype and fstype.encode(), ctypes.c_ulong(flags),
                   data and data.encode()) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"mount {src} on {target}: {os.strerror(err)}")


def _bind(src: str, target: str, read_only: bool = True) -> None:
    if os.path.isdir(src):
        os.makedirs(target, exist_ok=True)
    else:
        os.makedirs(os.path.dirname(target), exist_ok=True)
        open(target, "a").close()
    _mount(src, target, None, MS_BIND | MS_REC)
    if read_only:
        _mount(None, target, None, MS_REMOUNT | MS_BIND | MS_RDONLY | MS_NOSUID | MS_NODEV)


#: (audit arch, add_key, request_key, keyctl) by machine: the kernel's keyrings are per user, not
#: per namespace here, so two submissions could pass data through nobody's keyring
_KEY_SYSCALLS = {"x86_64": (0xC000003E, 248, 249, 250), "aarch64": (0xC00000B7, 217, 218, 219)}


def _no_keyrings() -> None:
    """A seccomp filter: add_key, request_key and keyctl (and x32 system calls) fail with EPERM."""
    import platform

    if platform.machine() not in _KEY_SYSCALLS:
        return
    arch, add_key, request_key, keyctl = _KEY_SYSCALLS[platform.machine()]

    class Filter(ctypes.Structure):
        _fields_ = [("code", ctypes.c_ushort), ("jt", ctypes.c_ubyte), ("jf", ctypes.c_ubyte), ("k", ctypes.c_uint)]

    class Prog(ctypes.Structure):
        _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.POINTER(Filter))]

    LD, JEQ, JGE, RET = 0x20, 0x15, 0x35, 0x06
    ALLOW, EPERM = 0x7FFF0000, 0x00050000 | 1
    prog = [(LD, 0, 0, 4), (JEQ, 0, 5, arch), (LD, 0, 0, 0), (JGE, 4, 0, 0x40000000),
            (JEQ, 3, 0, add_key), (JEQ, 2, 0, request_key), (JEQ, 1, 0, keyctl), (RET, 0, 0, ALLOW), (RET, 0, 0, EPERM)]
    filters = (Filter * len(prog))(*[Filter(*f) for f in prog])
    fprog = Prog(len(prog), filters)
    if _libc.prctl(22, 2, ctypes.byref(fprog), 0, 0) != 0:     # PR_SET_SECCOMP, SECCOMP_MODE_FILTER
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_SECCOMP)")


def _cgroup(spec: dict) -> None:
    """Join the control groups the grader named (``spec["cgroup"]``: its name, a memory limit in bytes
    for the whole sandbox and a number of processes), cgroup v2 or v1, so that a submission's
    processes together cannot take more; no cgroup file system, no limits beyond the rlimits."""
    cg = spec.get("cgroup")
    if not cg:
        return
    pid = str(os.getpid())
    v2 = "/sys/fs/cgroup/cgroup.controllers"
    if os.path.exists(v2):
        path = os.path.join("/sys/fs/cgroup", cg["name"])
        os.makedirs(path, exist_ok=True)
        for f, v in (("memory.max", cg["memory"]), ("memory.swap.max", 0), ("pids.max", cg["pids"])):
            try:
                with open(os.path.join(path, f), "w") as fh:
                    fh.write(str(v))
            except OSError:
                pass
        with open(os.path.join(path, "cgroup.procs"), "w") as fh:
            fh.write(pid)
        return
    for controller, files in (("memory", (("memory.limit_in_bytes", cg["memory"]),)), ("pids", (("pids.max", cg["pids"]),))):
        base = os.path.join("/sys/fs/cgroup", controller)
        if not os.path.isdir(base):
            continue
        path = os.path.join(base, cg["name"])
        os.makedirs(path, exist_ok=True)
        for f, v in files:
            with open(os.path.join(path, f), "w") as fh:
                fh.write(str(v))
        with open(os.path.join(path, "cgroup.procs"), "w") as fh:
            fh.write(pid)


def main(spec: dict) -> None:
    _mount(None, "/", None, MS_REC | MS_PRIVATE)          # nothing done here leaks to the host
    try:
        _cgroup(spec)
    except OSError:
        pass            # (a read-only cgroup file system: the rlimits alone hold)
    root = spec["root"]                                   # an empty folder the grader made
    _mount("tmpfs", root, "tmpfs", MS_NOSUID | MS_NODEV, "mode=0755")
    for s in spec["system"]:
        if os.path.islink(s):
            os.symlink(os.readlink(s), root + s)
        else:
            _bind(s, root + s)
    for p in spec["paths"]:
        _bind(p, root + p)
    os.makedirs(root + "/proc")
    _bind("/proc", root + "/proc", read_only=False)
    for dev in ("null", "zero", "full", "random", "urandom"):
        _bind("/dev/" + dev, root + "/dev/" + dev, read_only=False)
    os.symlink("/proc/self/fd", root + "/dev/fd")
    uid = int(spec["uid"])
    for tmp, size in (("/tmp", spec["tmp_size"]), ("/var/tmp", 16 * 2 ** 20), ("/dev/shm", 64 * 2 ** 20)):
        os.makedirs(root + tmp, exist_ok=True)
        _mount("tmpfs", root + tmp, "tmpfs", MS_NOSUID | MS_NODEV, f"mode=0700,uid={uid},gid={uid},size={int(size)}")
    os.chroot(root)
    os.chdir("/tmp")
    os.setgroups([])
    os.setgid(uid)
    os.setuid(uid)               # from root to nobody: every capability is gone
    if _libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS)")
    _no_keyrings()
    os.execve(spec["argv"][0], spec["argv"], {k: v for k, v in os.environ.items()})


if __name__ == "__main__":
    main(json.loads(sys.argv[1]))
