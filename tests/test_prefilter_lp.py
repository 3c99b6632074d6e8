"""prefilter.linear_program: the prefilter by LP, checked by direct evaluation of |F(jω)| against the band and of
|F T_p| against the tracking corridor over a plant grid (the running example of chapters 05–09)."""
import control
import numpy as np
import pytest

from qftedu import prefilter
from qftedu.cases import horowitz
from qftedu.systems import frequency_response

W_TR = horowitz.frequencies[horowitz.frequencies <= horowitz.tracking_max_frequency]


@pytest.fixture(scope="module")
def band():
    tpl = horowitz.plant.template(W_TR, "edges", n=16)
    return prefilter.allowed_band_db(tpl, horowitz.controller, horowitz.tracking_upper, horowitz.tracking_lower)


@pytest.fixture(scope="module")
def design(band):
    return prefilter.linear_program(W_TR, band)


def db(x):
    return 20 * np.log10(np.abs(x))


def test_lp_prefilter_is_inside_the_band_by_direct_evaluation(band, design):
    F, info = design
    g = db(frequency_response(F, W_TR))
    assert np.all(g >= band[0] - 1e-9) and np.all(g <= band[1] + 1e-9)
    assert np.allclose(g, info["achieved_db"])
    assert abs(control.dcgain(F)) == pytest.approx(1.0, abs=1e-9)
    assert np.all(np.roots(np.ravel(F.den[0][0])).real < 0)              # stable
    num, den = np.trim_zeros(np.ravel(F.num[0][0]), "f"), np.trim_zeros(np.ravel(F.den[0][0]), "f")
    assert num.size < den.size                                           # strictly proper


def test_lp_curve_meets_its_constraints(band, design):
    _, info = design
    grid, g = info["grid"], info["g_db"]
    assert g[0] == pytest.approx(0.0, abs=1e-9)
    slope = np.diff(g) / np.diff(np.log10(grid))
    assert slope.min() >= -40 - 1e-6 and slope.max() <= 20 + 1e-6
    assert np.all(slope[grid[:-1] >= W_TR.max()] <= -20 + 1e-6)
    target = np.interp(np.log10(W_TR), np.log10(grid), g)
    assert np.allclose(target, info["target_db"])
    assert 0 <= info["c"] <= 1
    # the clearance: every target at least c half-widths inside the band
    half = (band[1] - band[0]) / 2
    assert np.all(target - band[0] >= info["c"] * half - 1e-6) and np.all(band[1] - target >= info["c"] * half - 1e-6)


def test_lp_prefilter_keeps_a_plant_grid_in_the_corridor(design):
    F, _ = design
    grid = horowitz.plant.template(W_TR, "grid", n=15)
    K = frequency_response(horowitz.controller, W_TR)[:, None]
    L = K * grid.points
    FT = db(frequency_response(F, W_TR))[:, None] + db(L / (1 + L))
    up = db(frequency_response(horowitz.tracking_upper, W_TR))[:, None]
    lo = db(frequency_response(horowitz.tracking_lower, W_TR))[:, None]
    assert np.all(FT <= up + 0.01) and np.all(FT >= lo - 0.01)   # the 16-per-edge band vs a 15×15 grid


def test_empty_band_and_impossible_slopes_name_the_frequency(band):
    lo, hi = band[0].copy(), band[1].copy()
    lo[3] = hi[3] + 1.0
    with pytest.raises(ValueError, match=r"empty at ω = 2 rad/s"):
        prefilter.linear_program(W_TR, (lo, hi))
    with pytest.raises(ValueError, match="relax the slope limits"):
        prefilter.linear_program(W_TR, band, slope_db=(-1.0, 1.0))      # the −20 dB/decade tail is steeper than −1
    with pytest.raises(ValueError, match="one value per design frequency"):
        prefilter.linear_program(W_TR, (band[0][:-1], band[1]))
