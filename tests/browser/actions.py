"""The user's actions on each lecture demo's widget, with an independent check of the number its
readout shows after them (shared by the Voila and JupyterLab tests).

Each action function takes a :class:`widget_page.Steps` and the local widget, applies the actions
to both, and returns ``check(page_text)``: where the readout states a number, it is compared with
a direct numpy evaluation that does not go through the widget.
"""
from __future__ import annotations

import re

import numpy as np
import pytest


def number(pattern: str, page_txt: str) -> float:
    m = re.search(pattern, page_txt)
    assert m, f"{pattern!r} not found in the readout {page_txt!r}"
    return float(m.group(1).replace("−", "-"))


def nichols_chart(steps, w):
    steps.type_slider("N (deg)", -60, w.N_deg)
    steps.type_slider("gain k", 0.1, w.gain)

    def check(txt):
        # the N-circle of arg T = N: centre −1/2 + j/(2 tan N), radius 1/(2|sin N|)
        n = np.radians(-60)
        assert number(r"centre\(−0.5,(-?[\d.]+)\)", txt) == pytest.approx(1 / (2 * np.tan(n)), abs=6e-4)
        assert number(r"N=-60°:.*?radius([\d.]+)", txt) == pytest.approx(1 / (2 * abs(np.sin(n))), abs=6e-4)
        om = np.geomspace(1e-3, 1e2, 400_001)
        Lj = 0.1 * 5 / (1j * om * (1j * om + 1) * (1j * om + 5))
        assert number(r"Mp=([\d.]+)", txt) == pytest.approx(np.max(np.abs(Lj / (1 + Lj))), abs=6e-4)
    return check


def stability(steps, w):
    steps.type_slider("gain k", 1000, w.gain)     # above k = 990, where (s+1)(s+5)(s+10) + k loses stability

    def check(txt):
        rhp = int(np.sum(np.roots(np.poly([-1, -5, -10]) + [0, 0, 0, 1000]).real > 0))
        assert rhp == 2 and f"closed-looppoleshave{rhp}intheRHP" in txt and "unstable" in txt
    return check


def templates(steps, w):
    steps.type_slider("ω (rad/s)", 10, w.frequency)

    def check(txt):
        k, a = np.meshgrid(np.linspace(1, 10, 15), np.linspace(1, 10, 15))
        P = k * a / (10j * (10j + a))
        spread = 20 * np.log10(np.abs(P).max() / np.abs(P).min())
        assert number(r"magnitudespread([\d.]+)dB", txt) == pytest.approx(spread, abs=0.006)
    return check


def bounds(steps, w):
    steps.choose("1 rad/s", w.frequency, 1.0)
    steps.type_slider("∠L0 (deg)", -150, w.phase)

    def check(txt):
        i = int(np.argmin(np.abs(w.tpl.w - 1.0)))
        L = 10 ** (w.mag.value / 20) * np.exp(1j * np.radians(-150)) * w.tpl.points[i] / w.tpl.nominal_values[i]
        T = 20 * np.log10(np.abs(L / (1 + L)))
        value = T.max() - T.min() if w.spec.value == "tracking" else T.max()
        assert number(r"templatepoints(-?[\d.]+)dB", txt) == pytest.approx(value, abs=0.006)
    return check


def _max_T(w):
    """max |T| over the loop shaper's template plants at its frequencies, by direct evaluation of
    K(jω)·P(jω) from the elements' own formulas."""
    s_ = 1j * w.w
    K = np.ones_like(s_)
    for e in w.elements:
        K = K * np.polyval(e.num, s_) / np.polyval(e.den, s_)
    L = K[:, None] * w.problem.plant.response(w.w, w.problem.template.params)
    return np.max(np.abs(L / (1 + L)))


def loop_shaper(steps, w):
    steps.type_text(0, 300, w.texts[0])        # the gain k of element 1
    steps.choose("lead", w.kind)
    steps.click("add", w.add)

    def check(txt):
        assert number(r"frequencies=([\d.]+)at", txt) == pytest.approx(_max_T(w), rel=1e-3)
    return check


def pid_explorer(steps, w):
    steps.choose("published 12.1 + 3.53 s + 0.38/s", w.go_to)

    def check(txt):
        assert "k_p=12.1,k_i=0.38,k_d=3.53" in txt
    return check


def actuator(steps, w):
    steps.choose("1: gain(k=0.003412)", w.selected, 0)
    steps.type_text(0, 0.005, w.texts[0])

    def check(txt):
        assert number(r"frequencies=([\d.]+)at", txt) == pytest.approx(_max_T(w), rel=1e-3)
    return check


ACTIONS = {"01-nichols-chart": nichols_chart, "02-stability": stability, "03-templates": templates,
           "04-bounds": bounds, "05-loop-shaper": loop_shaper, "06-pid-explorer": pid_explorer,
           "07-actuator": actuator}
