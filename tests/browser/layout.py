"""Measure how a page lays out a course widget: every visible control's box, whether its text is
cut, the length of every slider's track, the figure's box and the page's height.

:func:`measure` runs one script in the page and returns plain data; :func:`problems` turns it into
readable complaints against the limits a lecture screen needs (the tests assert there are none).
"""
from __future__ import annotations

import re

#: The shortest slider track a lecturer can drag with control (CSS pixels).
MIN_TRACK_PX = 300

_JS = r"""
() => {
  const vw = window.innerWidth, vh = window.innerHeight;
  const canvas = document.createElement('canvas');
  const ctx = canvas.getContext('2d');
  const textWidth = (el, s) => {
    const cs = getComputedStyle(el);
    ctx.font = `${cs.fontStyle} ${cs.fontWeight} ${cs.fontSize} ${cs.fontFamily}`;
    return ctx.measureText(s).width;
  };
  const shown = el => {
    const r = el.getBoundingClientRect();
    return r.width > 0 && r.height > 0 && getComputedStyle(el).visibility !== 'hidden';
  };
  const box = el => { const r = el.getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; };
  const nameOf = el => {
    const lab = el.querySelector(':scope > label.widget-label, :scope > .widget-label');
    const sel = el.querySelector('select');
    const t = (lab && lab.textContent.trim()) || (sel && sel.selectedOptions.length && sel.selectedOptions[0].text) || (sel && sel.options.length && sel.options[0].text)
      || el.textContent.trim() || el.getAttribute('title') || '';
    return t.slice(0, 60);
  };
  const cut = el => el.scrollWidth > el.clientWidth + 1;
  const out = {viewport: [vw, vh], controls: [], sliders: [], figures: [],
               page_height: Math.max(document.documentElement.scrollHeight, document.body.scrollHeight),
               page_width: Math.max(document.documentElement.scrollWidth, document.body.scrollWidth)};
  const kinds = ['slider', 'dropdown', 'button', 'text', 'toggle-buttons', 'checkbox', 'html', 'label',
                 'readout', 'inline-hbox'];
  const seen = new Set();
  for (const el of document.querySelectorAll(
      '.widget-slider, .widget-dropdown, button.jupyter-button, .widget-text, .widget-toggle-buttons, .widget-checkbox, .widget-html')) {
    if (seen.has(el) || !shown(el)) continue;
    seen.add(el);
    const kind = el.matches('button') ? 'button' : el.classList.contains('widget-slider') ? 'slider'
      : el.classList.contains('widget-dropdown') ? 'dropdown' : el.classList.contains('widget-text') ? 'text'
      : el.classList.contains('widget-toggle-buttons') ? 'toggle-buttons'
      : el.classList.contains('widget-checkbox') ? 'checkbox' : 'html';
    const c = {kind, name: nameOf(el), box: box(el), cut: []};
    for (const lab of el.querySelectorAll('.widget-label, .widget-readout')) {
      if (shown(lab) && cut(lab)) c.cut.push(`${lab.className.split(' ')[0]} "${lab.textContent.trim()}" needs ${lab.scrollWidth} px, has ${lab.clientWidth}`);
    }
    if (kind === 'button' && cut(el)) c.cut.push(`button "${el.textContent.trim()}" needs ${el.scrollWidth} px, has ${el.clientWidth}`);
    if (kind === 'text') {
      const inp = el.querySelector('input');
      if (inp) {
        const cs = getComputedStyle(inp);
        const room = inp.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight);
        // the value to 6 significant digits must show (the box shows a float's every digit, 17 of them)
        const shown = isNaN(Number(inp.value)) ? inp.value : String(Number(Number(inp.value).toPrecision(6)));
        const need = textWidth(inp, shown);
        if (need > room + 0.5) c.cut.push(`number box "${shown}" needs ${need.toFixed(0)} px, has ${room.toFixed(0)}`);
      }
    }
    if (kind === 'dropdown') {
      const sel = el.querySelector('select');
      const cs = getComputedStyle(sel);
      const room = sel.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight);
      c.options = [];
      for (const o of sel.options) {
        const need = textWidth(sel, o.text);
        c.options.push([o.text, Math.round(need)]);
        if (need > room + 0.5) c.cut.push(`option "${o.text}"${o.selected ? ' (shown)' : ''} needs ${need.toFixed(0)} px, has ${room.toFixed(0)}`);
      }
      c.select_box = box(sel);
      if (sel.selectedIndex < 0 || !sel.options[sel.selectedIndex].text.trim()) c.cut.push('shows no choice (blank)');
    }
    if (kind === 'html' && cut(el)) c.cut.push(`text "${el.textContent.trim().slice(0, 40)}…" overflows: ${el.scrollWidth} px in ${el.clientWidth}`);
    if (kind === 'slider') {
      const track = el.querySelector('.noUi-target, .slider');
      c.track = track ? box(track)[2] : 0;
      const ro = el.querySelector('.widget-readout');
      if (ro && shown(ro)) c.readout_box = box(ro);
      out.sliders.push({name: c.name, track: c.track});
    }
    out.controls.push(c);
  }
  for (const fig of document.querySelectorAll('.jupyter-matplotlib-figure, .qftedu-figure')) {
    if (!shown(fig)) continue;
    const cv = fig.querySelector('canvas');
    out.figures.push({box: box(fig), canvas: cv ? box(cv) : null});
  }
  out.scrolled = [];
  for (const el of document.querySelectorAll('*')) {
    const oy = getComputedStyle(el).overflowY;
    if ((oy === 'auto' || oy === 'scroll') && el.scrollHeight > el.clientHeight + 1)
      out.scrolled.push(`${el.tagName.toLowerCase()}${el.id ? '#' + el.id : ''}.${[...el.classList].join('.')} holds ${el.scrollHeight} px in ${el.clientHeight}`);
  }
  out.readouts = [...document.querySelectorAll('.qftedu-readout')].map(r => r.textContent);
  const w = document.querySelector('.qftedu-readout');
  const ui = w && w.closest('.widget-vbox');
  out.widget_box = ui ? box(ui) : null;
  return out;
}
"""


#: A number, an ordinary (breakable) space and a unit.
_SPLIT_UNIT = re.compile(r"\d (?:dB|rad/s|deg|%)")


def measure(page) -> dict:
    """The layout of every visible widget control and figure in ``page`` (see the module docstring)."""
    return page.evaluate(_JS)


def inside(b, vw, vh, tol=0.5) -> bool:
    x, y, w, h = b
    return x >= -tol and y >= -tol and x + w <= vw + tol and y + h <= vh + tol


def problems(m: dict, min_track: float = MIN_TRACK_PX) -> list[str]:
    """What is wrong with a measured layout for a lecture screen (an empty list: nothing)."""
    vw, vh = m["viewport"]
    out = []
    for c in m["controls"]:
        what = f"{c['kind']} {c['name']!r}"
        if not inside(c["box"], vw, vh):
            out.append(f"{what} lies outside the {vw}x{vh} viewport: box {[round(v) for v in c['box']]}")
        out += [f"{what}: {t}" for t in c["cut"]]
        if c["kind"] == "slider" and c["track"] < min_track:
            out.append(f"{what}: track {c['track']:.0f} px long, under {min_track} px")
    if not m["figures"]:
        out.append("no figure shown")
    for f in m["figures"]:
        if f["canvas"] is None or f["canvas"][2] < 1:
            out.append(f"figure not drawn: {f}")
        elif not inside(f["canvas"], vw, vh):
            out.append(f"figure outside the {vw}x{vh} viewport: box {[round(v) for v in f['canvas']]}")
    out += [f"a scrolled box: {t}" for t in m["scrolled"]]
    wb = m["widget_box"]
    if wb is None:
        out.append("no widget (no .qftedu-readout in a VBox) found")
    elif wb[1] + wb[3] > vh + 0.5:
        out.append(f"the widget ends at {wb[1] + wb[3]:.0f} px, below the {vh} px viewport")
    for text in m["readouts"]:
        for hit in _SPLIT_UNIT.finditer(text):
            out.append(f"the readout may break a line between a number and its unit: {hit.group(0)!r}")
    if m["page_height"] > vh or m["page_width"] > vw:
        out.append(f"the page needs scrolling: {m['page_width']}x{m['page_height']} in a {vw}x{vh} viewport")
    return out


def summary(m: dict) -> str:
    """One line: slider tracks, figure size, page height, number of problems."""
    tracks = ", ".join(f"{s['name']}={s['track']:.0f}" for s in m["sliders"])
    figs = ", ".join(f"{f['canvas'][2]:.0f}x{f['canvas'][3]:.0f}" for f in m["figures"] if f["canvas"])
    wb = m["widget_box"]
    bottom = f"{wb[1] + wb[3]:.0f}" if wb else "?"
    return (f"tracks [{tracks}] figure {figs} widget bottom {bottom} page {m['page_width']}x{m['page_height']} "
            f"problems {len(problems(m))}")
