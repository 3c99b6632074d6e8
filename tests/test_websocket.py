"""The flags that give the course's servers the websocket connection that sends at once
(qftedu/websocket.py) are read by the servers as that class. (That the servers' sockets then have
TCP_NODELAY set: tests/browser/test_websocket.py.)"""
from qftedu.websocket import LAB_FLAG, VOILA_FLAG, NoDelayConnection


def test_jupyter_server_reads_the_lab_flag():
    from jupyter_server.serverapp import ServerApp

    app = ServerApp()
    app.parse_command_line([LAB_FLAG])
    assert app.kernel_websocket_connection_class is NoDelayConnection


def test_voila_reads_its_flag():
    from voila.app import Voila

    app = Voila()
    app.parse_command_line([VOILA_FLAG])
    assert app.kernel_websocket_connection_class is NoDelayConnection


def test_the_makefile_gives_both_servers_the_connection():
    from pathlib import Path

    make = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    name = LAB_FLAG.split("=", 1)[1]
    assert f"NODELAY = kernel_websocket_connection_class={name}" in make
    assert "jupyter lab $(ROOT_FLAG) --ServerApp.$(NODELAY)" in make and "--Voila.$(NODELAY)" in make
