"""The kernels' websockets of the course's servers send each message at once (qftedu/websocket.py).

Truth: the server's own socket, read from outside it. The test opens a kernel's websocket on the
JupyterLab server the browser tests start (with ``LAB_FLAG``, as ``make lab`` does), finds the
server's end of that TCP connection in /proc, takes a copy of that socket (``pidfd_getfd``, Linux
5.6 and later, as root) and reads its ``TCP_NODELAY``; and, against Nagle's algorithm, that no
status message of a burst waits for the client's delayed acknowledgement (about 40 ms)."""
from __future__ import annotations

import asyncio
import ctypes
import json
import os
import socket
import time
import urllib.request
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

PIDFD_GETFD = 438          # the syscall's number (the same on x86-64 and arm64)


def _post(url: str) -> dict:
    # jupyter_server checks a POST's _xsrf cookie against its X-XSRFToken header
    req = urllib.request.Request(url, data=b"{}", method="POST",
                                 headers={"Content-Type": "application/json", "Cookie": "_xsrf=qftedu",
                                          "X-XSRFToken": "qftedu"})
    with urllib.request.urlopen(req) as r:
        return json.load(r)


def _server_socket(server_port: int, client_port: int) -> socket.socket:
    """A copy of the server's socket of the TCP connection 127.0.0.1:client_port → :server_port."""
    inode = None
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            f = line.split()
            local, remote = f[1].rsplit(":", 1)[1], f[2].rsplit(":", 1)[1]
            if int(local, 16) == server_port and int(remote, 16) == client_port:
                inode = f[9]
    assert inode, f"no server end of the connection from port {client_port} to {server_port}"
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            fds = list((proc / "fd").iterdir())
        except OSError:
            continue
        for fd in fds:
            try:
                if os.readlink(fd) == f"socket:[{inode}]":
                    pidfd = os.pidfd_open(int(proc.name))
                    try:
                        copy = ctypes.CDLL(None, use_errno=True).syscall(PIDFD_GETFD, pidfd, int(fd.name), 0)
                    finally:
                        os.close(pidfd)
                    if copy < 0:
                        pytest.skip(f"pidfd_getfd refused: {os.strerror(ctypes.get_errno())}")
                    return socket.socket(fileno=copy)
            except OSError:
                continue
    raise AssertionError(f"no process holds socket inode {inode}")


def test_kernel_websockets_send_at_once(lab):
    from tornado.websocket import websocket_connect

    port = int(lab.rsplit(":", 1)[1])
    kernel = _post(f"{lab}/api/kernels")["id"]

    async def run():
        ws = await websocket_connect(f"ws://127.0.0.1:{port}/api/kernels/{kernel}/channels")
        client_port = ws.protocol.stream.socket.getsockname()[1]
        server = _server_socket(port, client_port)
        try:
            nodelay = server.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)
        finally:
            server.close()
        gaps, session = [], uuid.uuid4().hex
        for _ in range(20):
            mid = uuid.uuid4().hex
            await ws.write_message(json.dumps({
                "header": {"msg_id": mid, "msg_type": "kernel_info_request", "session": session,
                           "username": "", "version": "5.3", "date": ""},
                "parent_header": {}, "metadata": {}, "content": {}, "channel": "shell", "buffers": []}))
            seen = {}
            while "idle" not in seen:
                m = json.loads(await ws.read_message())
                if m.get("msg_type") == "status" and m["parent_header"].get("msg_id") == mid:
                    seen[m["content"]["execution_state"]] = time.perf_counter()
            gaps.append(seen["idle"] - seen["busy"])
            await asyncio.sleep(0.05)
        ws.close()
        return nodelay, gaps

    try:
        # in a thread of its own: under the browser tests the main thread already runs Playwright's loop
        with ThreadPoolExecutor(1) as pool:
            nodelay, gaps = pool.submit(lambda: asyncio.run(run())).result()
    finally:
        req = urllib.request.Request(f"{lab}/api/kernels/{kernel}", method="DELETE",
                                     headers={"Cookie": "_xsrf=qftedu", "X-XSRFToken": "qftedu"})
        urllib.request.urlopen(req).close()
    assert nodelay, "the server's end of the kernel's websocket has Nagle's algorithm on"
    # with it on, 2 of 12 idle statuses here came 41-44 ms after their busy status (else 0.5-3 ms);
    # two late ones are let pass (a loaded machine)
    assert sorted(gaps)[-3] < 0.035, f"idle came {sorted(gaps)[-3] * 1e3:.0f} ms after busy at 3 of 20 requests"
