import control
import numpy as np
import pytest

from qftedu import nichols, specs


def test_margin_conversions_round_trip():
    for M in (1.1, 1.2, 1.5, 2.0):
        assert specs.margin_from_gain_margin(nichols.gain_margin_db(M)) == pytest.approx(M)
        assert specs.margin_from_phase_margin(nichols.phase_margin_deg(M)) == pytest.approx(M)
    M = specs.margin_for(gm_db=6.0, pm_deg=45.0)
    assert nichols.gain_margin_db(M) >= 6.0 - 1e-9 and nichols.phase_margin_deg(M) >= 45.0 - 1e-9
    with pytest.raises(ValueError, match="phase margin"):
        specs.margin_from_phase_margin(200)


def test_tracking_models_meet_the_step_requirements():
    B_U, B_L = specs.tracking_models(overshoot_pct=10.0, rise_time=0.5, settling_time=3.0)
    t = np.linspace(0, 20, 20001)
    up, lo = control.step_info(B_U, T=t), control.step_info(B_L, T=t)
    assert up["Overshoot"] == pytest.approx(10.0, abs=0.05)
    assert up["RiseTime"] == pytest.approx(0.5, rel=0.01)
    assert lo["SettlingTime"] == pytest.approx(3.0, rel=0.01) and lo["Overshoot"] < 1e-6
    assert control.dcgain(B_U) == pytest.approx(1) and control.dcgain(B_L) == pytest.approx(1)
    # the allowed spread is non-negative and widens with frequency
    w = np.geomspace(0.1, 100, 50)
    d = specs.allowed_spread_db(B_U, B_L, w)
    assert np.all(d >= 0) and d[-1] > 40 and np.all(np.diff(d[20:]) > 0)
    with pytest.raises(ValueError, match="rise_time < settling_time"):
        specs.tracking_models(10, 3.0, 1.0)


def test_weights():
    w = np.array([0.1, 1.0, 10.0])
    np.testing.assert_allclose(specs.weight_on(2.0, w), 2.0)
    W = specs.sensitivity_weight(-20, 6, 1.0)
    vals = specs.weight_on(W, np.array([1e-4, 1e4]))
    np.testing.assert_allclose(20 * np.log10(vals), [-20, 6], atol=0.01)
    with pytest.raises(ValueError, match="ω = 1"):
        specs.weight_on(np.array([1.0, -1.0, 1.0]), w)
    with pytest.raises(ValueError, match="3 design frequencies"):
        specs.weight_on(np.ones(2), w)
