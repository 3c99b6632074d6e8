"""Widget callback logic, driven by setting control values in plain pytest (no browser)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from properties import counted, examples

from qftedu import nichols, stability
from qftedu.systems import closed_loop_poles
from qftedu.widgets import PRESETS, NicholsExplorer, StabilityExplorer


def test_nichols_explorer_follows_its_sliders():
    w = NicholsExplorer()
    w.M_db.value = 6.0
    M = 10 ** (6 / 20)
    c, r = nichols.m_circle(M)
    x, y = w.m_circle_line.get_data()
    np.testing.assert_allclose(np.hypot(x - c.real, y), r)
    p, m = w.m_contour.get_data()
    np.testing.assert_allclose(p, nichols.m_contour(M)[0])
    w.N_deg.value = -60
    x, y = w.n_circle_line.get_data()
    cn, rn = nichols.n_circle(-60)
    np.testing.assert_allclose(np.hypot(x - cn.real, y - cn.imag), rn)
    # gain: the loop moves up by 20·log10(k) and the peak readout is what the package computes
    w.gain.value = 2.0
    Mp, wp = nichols.closed_loop_peak(w.loop)
    assert w.Mp == pytest.approx(Mp) and w.wp == pytest.approx(wp)
    assert f"Mp = {Mp:.3f}" in w.readout.value
    _, mag = w.loop_line.get_data()
    np.testing.assert_allclose(mag, w.base_mag + 20 * np.log10(2.0))
    w.M_db.value = 0.0
    assert "Re L = −1/2" in w.readout.value
    w.gain.value = 8.0  # beyond the stability limit k = 6
    assert w.Mp is None and "unstable" in w.readout.value


@pytest.mark.parametrize("name", list(PRESETS))
def test_stability_explorer_verdict_matches_roots(name):
    w = StabilityExplorer(preset=name)
    for k in (0.05, 1.0, 30.0, 700.0, 5000.0):
        w.gain.value = k
        Z = int(np.sum(closed_loop_poles(w.loop).real > 0))
        assert w.Z_roots == Z
        if w.count is not None:
            assert w.count.closed_loop_rhp_poles == Z
            assert ("✔ agrees" in w.readout.value)
            plus = w.plus.get_offsets()
            assert len(plus) == sum(c.direction > 0 for c in w.count.crossings)


def test_stability_explorer_preset_switch_sets_default_gain():
    w = StabilityExplorer()
    name = "type 1: k/(s(s+1)(s+10))"
    w.preset.value = name
    assert w.gain.value == pytest.approx(PRESETS[name][1])
    assert stability.is_stable(w.loop) and "stable" in w.readout.value
    w.gain.value = 200.0
    assert "unstable" in w.readout.value and w.Z_roots == 2


def test_nichols_explorer_without_a_resonance():
    """At a low gain the closed loop of k·5/(s(s+1)(s+5)) has no resonance: its largest gain is 1,
    at ω = 0, where the loop is off the chart, so no peak dot is drawn."""
    ex = NicholsExplorer(gain=0.1)
    w = np.geomspace(1e-4, 1e2, 200_001)
    L = 0.1 * 5 / (1j * w * (1j * w + 1) * (1j * w + 5))
    assert np.max(np.abs(L / (1 + L))) <= 1 + 1e-9
    assert ex.Mp == pytest.approx(1.0) and ex.wp == 0
    assert "no resonance" in ex.readout.value
    assert all(np.all(np.isnan(line.get_xdata())) for line in ex.peak_dot.lines)


def test_lecture_setup_enlarges_figures_and_text():
    import matplotlib as mpl

    import qftedu

    with mpl.rc_context():
        qftedu.setup(lecture=True)
        for key, value in qftedu.LECTURE_STYLE.items():
            assert mpl.rcParams[key] == value
        assert mpl.rcParams["font.size"] > qftedu.STYLE["font.size"]
    assert "qftedu-title" in qftedu.LECTURE_CSS    # the demo's heading replaces the widget's title


def test_a_widget_figure_view_opens_with_the_figure_size():
    """A widget's view is sized, in CSS pixels, as its figure at the figure's dpi, from its first
    state (the browser lays the page out before the first frame arrives)."""
    w = NicholsExplorer()
    size = w.view.get_state()["size"]
    np.testing.assert_allclose(size, w.fig.get_size_inches() * w.fig.dpi, atol=0.5)
    assert min(size) > 300


@pytest.mark.property
@settings(max_examples=examples(300))
@given(x=st.floats(1e-300, 1e300), lo=st.floats(-1e6, 1e6), width=st.floats(0.0, 1e6),
       scale=st.sampled_from([1e-6, 1e-3, 1.0, 1e3, 1e6]))
@counted
def test_nice_limits_contain_the_data_in_nice_steps(x, lo, width, scale):
    """nice_ceil(x) is the smallest 1, 1.5, 2, 3, 5, 7.5 × 10ⁿ at or above x (so at most 5/3 x), and
    nice_limits contains [lo, hi] with its padding, on multiples of a nice step, at every scale."""
    from qftedu.widgets._base import nice_ceil, nice_limits

    y = nice_ceil(x)
    mant = y / 10.0 ** np.floor(np.log10(y) + 1e-12)
    assert y >= x * (1 - 1e-12) and y <= x * 5 / 3 * (1 + 1e-9)
    assert any(abs(mant - m) < 1e-9 for m in (1.0, 1.5, 2.0, 3.0, 5.0, 7.5))
    lo, hi = lo * scale, (lo + width) * scale
    a, b = nice_limits(lo, hi)
    span = max(hi - lo, 1e-9 * max(abs(lo), abs(hi)), 1e-12)
    assert a < b and a <= lo - 0.15 * span * (1 - 1e-9) and b >= hi + 0.15 * span * (1 - 1e-9)
    q = nice_ceil(1.3 * span / 6.0)
    assert b - a <= 1.3 * span + 2 * q * (1 + 1e-9)
    for edge in (a, b):
        assert abs(edge / q - round(edge / q)) < 1e-6 * max(1.0, abs(edge / q))


def test_steady_limits_keep_still_while_the_data_fits_them():
    """steady_limits keeps the present limits while they hold the data and it fills 40 % of them,
    and otherwise gives nice_limits, which hold it."""
    from qftedu.widgets._base import nice_limits, steady_limits

    assert steady_limits((0.0, 10.0), 2.0, 7.0) == (0.0, 10.0)
    assert steady_limits((0.0, 10.0), 2.0, 11.0) == nice_limits(2.0, 11.0)        # out of them
    assert steady_limits((0.0, 10.0), 4.0, 5.0) == nice_limits(4.0, 5.0)          # fills 10 % of them
    assert steady_limits((0.0, 10.0), 4.0, 5.0, min_span=5.0) == (0.0, 10.0)      # counted as 5 wide
    lo, hi = steady_limits((0.0, 1.0), -3.0, 40.0)
    assert lo <= -3.0 and 40.0 <= hi
