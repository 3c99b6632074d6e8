"""TemplateExplorer (chapter 04) driven by its sliders in plain pytest, checked against a direct
evaluation of the model k·a/(jω(jω+a)) (exercise 04's self-checks: tests/test_ex04.py)."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from qftedu import UncertainPlant
from qftedu.widgets import TemplateExplorer


def direct(w, k, a):
    """Magnitude (dB) and phase (deg, continuous: −90° − atan(ω/a)) of k·a/(jω(jω+a))."""
    mag = 20 * np.log10(k * a / (w * np.sqrt(w ** 2 + a ** 2)))
    return -90.0 - np.degrees(np.arctan(w / a)), mag


def grid(box, n):
    k, a = np.meshgrid(np.linspace(*box["k"], n), np.linspace(*box["a"], n), indexing="ij")
    return k.ravel(), a.ravel()


def test_drawn_template_is_the_model_at_the_slider_values():
    e = TemplateExplorer()
    e.range_sliders["k"].value = (2.0, 5.0)
    e.range_sliders["a"].value = (1.5, 8.0)
    e.points.value = 7
    e.frequency.value = 2.0
    wk = e.frequency.value
    k, a = grid({"k": (2.0, 5.0), "a": (1.5, 8.0)}, 7)
    ph, mag = direct(wk, k, a)
    xy = e.points_chart.get_offsets()
    # column 0 is the nominal (k = a = 1 clipped into the box: k = 2, a = 1.5), then the grid
    ph0, mag0 = direct(wk, 2.0, 1.5)
    np.testing.assert_allclose(xy[0], [ph0, mag0], atol=1e-9)
    np.testing.assert_allclose(xy[1:, 0], ph, atol=1e-9)
    np.testing.assert_allclose(xy[1:, 1], mag, atol=1e-9)
    assert e.nominal_params == {"k": 2.0, "a": 1.5} and "clipped" in e.readout.value
    # spreads: magnitude grows with k and a, phase lag shrinks with a; extremes at the corners
    spread_db = direct(wk, 5.0, 8.0)[1] - direct(wk, 2.0, 1.5)[1]
    spread_deg = np.degrees(np.arctan(wk / 1.5) - np.arctan(wk / 8.0))
    assert e.mag_spread_db == pytest.approx(spread_db, abs=1e-9)
    assert e.phase_spread_deg == pytest.approx(spread_deg, abs=1e-9)
    assert f"{spread_deg:.2f}°" in e.readout.value and f"{spread_db:.2f} dB" in e.readout.value
    assert "7<sup>2</sup> = 49 grid plants" in e.readout.value


def test_hull_outline_encloses_the_points_and_matches_scipy():
    e = TemplateExplorer()
    e.frequency.value = 5.0
    x, y = e.hull_zoom.get_data()
    assert x[0] == x[-1] and y[0] == y[-1]  # closed
    k, a = grid({"k": (1.0, 10.0), "a": (1.0, 10.0)}, e.points.value)
    ph, mag = direct(e.frequency.value, np.r_[1.0, k], np.r_[1.0, a])
    hull = ConvexHull(np.c_[ph, mag])
    assert e.hull_vertices == len(hull.vertices)
    assert set(np.round(np.c_[x[:-1], y[:-1]], 6).view("f8,f8").ravel().tolist()) == \
        set(np.round(np.c_[ph, mag][hull.vertices], 6).view("f8,f8").ravel().tolist())
    # the chart copy (unshifted, the third of the five 360° copies) carries the same outline
    cx, cy = e.hull_chart.get_data()
    np.testing.assert_allclose(cx, x)
    np.testing.assert_allclose(cy, y)


def test_frequency_slider_moves_the_template_and_high_frequency_is_a_40_db_segment():
    e = TemplateExplorer()
    e.frequency.value = 300.0
    assert e.mag_spread_db == pytest.approx(40.0, abs=0.01)
    assert e.phase_spread_deg < 2.0
    assert e.frequency.value == pytest.approx(300.0, rel=0.02)
    e.frequency.value = 0.05  # low frequency: |P| ≈ k/ω, a 20 dB segment
    wk = e.frequency.value
    assert e.mag_spread_db == pytest.approx(direct(wk, 10, 10)[1] - direct(wk, 1, 1)[1], abs=1e-9)
    assert e.mag_spread_db == pytest.approx(20.0, abs=0.02)
    # the design-frequency outlines do not depend on the frequency slider
    before = e.design_outline.get_data()[1].copy()
    e.frequency.value = 3.0
    np.testing.assert_array_equal(e.design_outline.get_data()[1], before)
    # ... but do follow the ranges: a collapsed k range leaves one curve (a varies only)
    e.range_sliders["k"].value = (3.0, 3.0)
    k, a = grid({"k": (3.0, 3.0), "a": (1.0, 10.0)}, e.points.value)
    _, mag = direct(e.w[3], a=a, k=k)  # ω = 2, the fourth design frequency
    assert e.template.mag_db[3, 1:].max() == pytest.approx(mag.max())
    assert np.isfinite(e.phase_spread_deg)


def test_other_plant_and_grid_cap():
    plant = UncertainPlant(lambda s, k, a, b, c: k / ((s + a) * (s + b) * (s + c)),
                           k=(1, 2), a=(1, 2), b=(3, 4), c=(5, 6))
    e = TemplateExplorer(plant, w=[1.0, 10.0], frequency=1.0, points=40)
    assert set(e.range_sliders) == {"k", "a", "b", "c"}
    assert e.template.n - 1 <= 4096  # 40^4 grid points were capped
    assert e.nominal_params == {"k": 1.0, "a": 1.0, "b": 3.0, "c": 5.0}
    mag = e.mag_db
    assert mag[0] == pytest.approx(20 * np.log10(1 / abs((1j + 1) * (1j + 3) * (1j + 5))))


def test_range_sliders_start_on_the_plant_ranges():
    w = TemplateExplorer()
    for name, (lo, hi) in w.plant.ranges.items():
        assert w.range_sliders[name].value == pytest.approx((lo, hi), abs=1e-12)
