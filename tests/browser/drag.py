"""Real pointer drags on a widget's slider handles in Chromium, and the time from each pointer event
to the next changed frame of the widget's figure.

Every frame a figure shows is timed in the page: an init script (:data:`FRAME_CLOCK`) wraps the
canvas' ``drawImage`` and the ``load`` of images, and stamps the animation frame after each (the
frame on screen). A pointer event's time is stamped by a capturing listener on the document. So
latency is measured where a student sees it: from the pointer event to the changed picture, not
inside the kernel.
"""
from __future__ import annotations

import statistics
import time

#: Page-side clocks: ``window.__qftedu.pointer`` (times of pointer events, ms) and
#: ``window.__qftedu.frames`` (times of the animation frames after a figure's image was drawn, ms).
FRAME_CLOCK = """
(() => {
  const q = window.__qftedu = {pointer: [], frames: []};
  const stamp = () => requestAnimationFrame(() => q.frames.push(performance.now()));
  for (const type of ['pointerdown', 'pointermove', 'pointerup'])
    document.addEventListener(type, () => q.pointer.push(performance.now()), true);
  const draw = CanvasRenderingContext2D.prototype.drawImage;
  CanvasRenderingContext2D.prototype.drawImage = function (src, ...rest) {
    // a widget's view draws each frame it receives onto its canvas
    if (this.canvas.isConnected && this.canvas.closest('.qftedu-figure')) stamp();
    return draw.call(this, src, ...rest);
  };
})();
"""


def handle(slider):
    """The handle of a noUiSlider (an ipywidgets slider) as a locator."""
    return slider.locator(".noUi-handle").first


def track_box(slider) -> dict:
    return slider.locator(".noUi-target").first.bounding_box()


def clocks(page) -> tuple[list, list]:
    c = page.evaluate("() => [window.__qftedu.pointer.slice(), window.__qftedu.frames.slice()]")
    return c[0], c[1]


def drag(page, slider, dx: float, steps: int = 4, hold: float = 0.0):
    """Press the slider's handle, move it ``dx`` CSS pixels in ``steps`` pointer moves (``hold``
    seconds apart) and release it. Returns the page time (ms) of the first move."""
    box = handle(slider).bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    n0 = len(clocks(page)[0])
    for k in range(1, steps + 1):
        page.mouse.move(x + dx * k / steps, y)
        if hold:
            time.sleep(hold)
    page.mouse.up()
    return clocks(page)[0][n0]


def first_frame_after(page, t_ms: float, timeout: float = 10.0):
    """The time (ms) of the first figure frame after page time ``t_ms``, waiting up to ``timeout`` s
    (None if none came)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        later = [f for f in clocks(page)[1] if f > t_ms]
        if later:
            return min(later)
        time.sleep(0.01)
    return None


def quiet(page, seconds: float = 0.4, timeout: float = 15.0):
    """Wait until no figure frame came for ``seconds`` (the widget has caught up)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        frames = clocks(page)[1]
        now = page.evaluate("() => performance.now()")
        if not frames or now - frames[-1] > 1e3 * seconds:
            return
        time.sleep(0.05)


def drag_latencies(page, slider, n: int = 20, dx: float = 12.0):
    """Latency (ms) of ``n`` small drags of the slider's handle, alternately right and left, each
    from the first pointer move to the first changed frame after it; the widget is let catch up
    between drags."""
    out = []
    for k in range(n):
        quiet(page)
        t = drag(page, slider, dx if k % 2 == 0 else -dx, steps=2)
        f = first_frame_after(page, t)
        out.append(float("inf") if f is None else f - t)
    quiet(page)
    return out


def redraws_per_second(page, slider, seconds: float = 3.0, width: float | None = None):
    """Frames a second the figure shows during a continuous drag of ``seconds`` across ``width``
    CSS pixels of the track (default: 60 % of it), one pointer move per animation frame (60 Hz), and
    the time (s) the figure takes after the release to show its last frame."""
    box = handle(slider).bounding_box()
    track = track_box(slider)
    width = width or 0.6 * track["width"]
    x0, y = track["x"] + 0.2 * track["width"], box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] / 2, y)
    page.mouse.down()
    page.mouse.move(x0, y)
    quiet(page)
    t_start = page.evaluate("() => performance.now()")
    moves = int(seconds * 60)
    t0 = time.monotonic()
    for k in range(moves):
        # back and forth over the width, so the value keeps changing
        phase = (k / moves * 2) % 2
        frac = phase if phase <= 1 else 2 - phase
        page.mouse.move(x0 + width * frac, y)
        lag = t0 + (k + 1) / 60 - time.monotonic()
        if lag > 0:
            time.sleep(lag)
    t_end = page.evaluate("() => performance.now()")
    page.mouse.up()
    quiet(page, 0.6)
    frames = clocks(page)[1]
    during = [f for f in frames if t_start < f <= t_end]
    after = [f for f in frames if f > t_end]
    return len(during) / ((t_end - t_start) / 1e3), ((after[-1] - t_end) / 1e3 if after else 0.0)


def summary(latencies) -> dict:
    finite = [x for x in latencies if x != float("inf")]
    return {"median_ms": statistics.median(latencies), "max_ms": max(latencies),
            "missed": len(latencies) - len(finite)}
