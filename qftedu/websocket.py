"""The kernel's websocket as the course's servers serve it (``make lab``, ``make demo``).

Jupyter's server writes the kernel's messages to the browser over a websocket on which Nagle's
algorithm is on (Tornado's default). A widget's messages are small and come in bursts (a busy
status, an echo of the slider's value, an idle status, the figure's frame): with Nagle's algorithm
a small write waits until the browser acknowledges the last one, and a browser acknowledges late
(Linux delays an acknowledgement up to 40 ms). Measured in Chromium on this machine: during a
slider drag the idle status that lets the browser send the next value arrived 40–45 ms after the
kernel had sent it, which held the Nichols explorer to 18 frames a second with the kernel idle a
third of the time; with the delay off, 24.

:class:`NoDelayConnection` is Jupyter's connection with ``TCP_NODELAY`` set on the websocket. The
servers take it by configuration: :data:`LAB_FLAG` for JupyterLab (any ``jupyter_server``
application), :data:`VOILA_FLAG` for Voila.
"""
from __future__ import annotations

from jupyter_server.services.kernels.connection.channels import ZMQChannelsWebsocketConnection

__all__ = ["NoDelayConnection", "LAB_FLAG", "VOILA_FLAG"]


class NoDelayConnection(ZMQChannelsWebsocketConnection):
    """A kernel's websocket connection that sends each message at once (``TCP_NODELAY``)."""

    def connect(self):
        self.websocket_handler.set_nodelay(True)
        return super().connect()


_NAME = f"{__name__}.NoDelayConnection"
#: The command-line flag that gives a Jupyter server (JupyterLab) this connection.
LAB_FLAG = f"--ServerApp.kernel_websocket_connection_class={_NAME}"
#: The command-line flag that gives Voila this connection.
VOILA_FLAG = f"--Voila.kernel_websocket_connection_class={_NAME}"
