"""The browser's view of a course widget's figure: a ``<canvas>`` that shows the frames the kernel
draws (an anywidget, so it needs no JupyterLab extension of its own).

The kernel renders the figure with matplotlib's Agg and sends PNG frames as binary buffers of
custom messages: a whole frame, or the smallest rectangle holding the pixels changed since the last
frame (the rest transparent), which the view draws at its place over what it shows. The browser decodes each frame off its main thread
(``createImageBitmap``) and draws frames in the order they came. The view sends ``ready`` (with
the screen's device-pixel ratio) when it is on the page; the kernel then draws the figure whole
and sends it, so a view opened late (a second view, a reloaded page) shows the present figure.
Before any view is ready the kernel draws nothing.

Compared with an ipympl canvas, a frame costs the browser no PNG encoding (ipympl's front end
encodes its whole canvas as a data URL on every frame it receives, 36 ms in Chromium for a
960 × 560 figure on this machine), and the kernel no toolbar or state messages.
"""
from __future__ import annotations

import weakref

import anywidget
import traitlets

_OPEN: "weakref.WeakSet" = weakref.WeakSet()

_ESM = r"""
function render({ model, el }) {
  el.classList.add('qftedu-figure');
  const canvas = document.createElement('canvas');
  el.appendChild(canvas);
  const context = canvas.getContext('2d');
  const size = () => {
    const [w, h] = model.get('size');
    canvas.style.width = w + 'px';
    canvas.style.height = h + 'px';
    canvas.style.display = 'block';
  };
  size();
  model.on('change:size', size);
  let drawn = Promise.resolve();
  const frame = (msg, buffers) => {
    if (!msg || msg.type !== 'frame' || !buffers || !buffers.length) return;
    const data = buffers[0];
    const blob = new Blob([data.buffer ? data : new Uint8Array(data)], { type: 'image/png' });
    drawn = drawn.then(() => createImageBitmap(blob)).then((image) => {
      if (msg.whole) {
        canvas.width = image.width;       // (also clears it)
        canvas.height = image.height;
      }
      context.drawImage(image, msg.x || 0, msg.y || 0);
      image.close();
    }).catch((err) => console.error('qftedu figure frame', err));
  };
  model.on('msg:custom', frame);
  canvas.addEventListener('pointerdown', (e) => {
    const box = canvas.getBoundingClientRect();
    model.send({ type: 'press', x: e.clientX - box.left, y: e.clientY - box.top, button: e.button });
  });
  model.send({ type: 'ready', ratio: window.devicePixelRatio || 1 });
  return () => model.off('msg:custom', frame);
}
export default { render };
"""


class FigureView(anywidget.AnyWidget):
    """A canvas showing the frames of ``figure`` (a matplotlib Figure on an Agg canvas).
    ``size``: (width, height) in CSS pixels, the figure's size at its dpi when the view is made.
    ``on_ready(f)`` calls ``f(ratio)`` each time a view is on a page (``ratio``: that screen's
    device-pixel ratio); :meth:`show_frame` sends a PNG frame to every view. A pointer pressed on
    the canvas is a matplotlib ``button_press_event`` of the figure's canvas, where it was pressed."""

    _esm = _ESM
    _css = ".qftedu-figure { line-height: 0; }"
    size = traitlets.Tuple(traitlets.Float(), traitlets.Float(), default_value=(0.0, 0.0)).tag(sync=True)

    def __init__(self, figure, **kwargs):
        w, h = figure.get_size_inches() * figure.dpi
        super().__init__(size=(float(round(w)), float(round(h))), **kwargs)
        self.figure = figure
        _OPEN.add(self)
        self._ready = []
        self.ratio = None                 # the device-pixel ratio of the last view ready; None: no view yet
        self.on_msg(self._message)

    @staticmethod
    def open_views() -> list:
        """Every view not yet closed."""
        return [v for v in list(_OPEN) if v.comm is not None]

    def on_ready(self, callback):
        self._ready.append(callback)

    def _message(self, _, content, buffers):
        kind = content.get("type") if isinstance(content, dict) else None
        if kind == "ready":
            ratio = content.get("ratio", 1.0)
            self.ratio = float(ratio) if isinstance(ratio, (int, float)) and 0.5 <= ratio <= 4 else 1.0
            for callback in self._ready:
                callback(self.ratio)
        elif kind == "press":
            self.press(content.get("x"), content.get("y"), content.get("button", 0))

    def press(self, x, y, button: int = 0):
        """A pointer pressed at (x, y) CSS pixels from the canvas' top left (``button``: the DOM's
        0 = main), as matplotlib's ``button_press_event`` in the figure's pixels."""
        from matplotlib.backend_bases import MouseEvent

        if not all(isinstance(v, (int, float)) for v in (x, y, button)):
            return
        scale = self.figure.bbox.width / self.size[0]
        MouseEvent("button_press_event", self.figure.canvas, x * scale, self.figure.bbox.height - y * scale,
                   button=int(button) + 1)._process()

    def show_frame(self, png: bytes, whole: bool, x: int = 0, y: int = 0):
        """Send a PNG frame: ``whole``, or changed pixels (the rest transparent) to draw over the
        last frame with their top left at (x, y) pixels of the figure's image."""
        self.send({"type": "frame", "whole": bool(whole), "x": int(x), "y": int(y)}, buffers=[png])
        flush_iopub()


def flush_iopub(timeout: float = 0.05):
    """Wait (at most ``timeout`` s) until the kernel's IOPub thread has sent what was published:
    during a drag the next update would otherwise hold the interpreter while the frame waits to be
    sent (ipykernel sends from a thread of its own)."""
    import threading

    try:
        from ipykernel.kernelbase import Kernel
        thread = Kernel.instance().iopub_socket.io_thread if Kernel.initialized() else None
    except Exception:  # noqa: BLE001 - not in an ipykernel (plain Python, another kernel)
        return
    if thread is None or not thread.thread.is_alive():
        return
    done = threading.Event()
    thread.schedule(done.set)
    done.wait(timeout)
