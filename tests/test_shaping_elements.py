"""Shaping elements against their closed forms."""
import control
import numpy as np
import pytest

from qftedu import shaping


@pytest.mark.parametrize("phi, wm", [(10, 0.5), (45, 2.0), (70, 30.0)])
def test_lead_and_lag_peak_where_asked(phi, wm):
    w = np.geomspace(wm / 1e3, wm * 1e3, 200001)
    for el, sign in ((shaping.lead(phi, wm), 1), (shaping.lag(phi, wm), -1)):
        ph = np.degrees(np.angle(el.response(w)))
        i = np.argmax(sign * ph)
        assert sign * ph[i] == pytest.approx(phi, abs=1e-6)
        assert w[i] == pytest.approx(wm, rel=1e-3)
        alpha = (1 + np.sin(np.radians(phi))) / (1 - np.sin(np.radians(phi)))
        assert abs(el.response([wm])[0]) == pytest.approx(alpha ** (sign * 0.5), rel=1e-9)
        assert abs(el.response([0.0])[0]) == pytest.approx(1.0)


def test_poles_zeros_and_pairs():
    w = np.array([0.0, 3.0, 1e6])
    np.testing.assert_allclose(np.abs(shaping.real_pole(3.0).response(w)), [1, 1 / np.sqrt(2), 3e-6], rtol=1e-6)
    assert np.degrees(np.angle(shaping.real_zero(3.0).response([3.0])))[0] == pytest.approx(45)
    assert np.degrees(np.angle(shaping.real_zero(3.0, rhp=True).response([3.0])))[0] == pytest.approx(-45)
    cp = shaping.complex_pole(5.0, 0.1)
    assert abs(cp.response([5.0])[0]) == pytest.approx(1 / (2 * 0.1))
    assert np.degrees(np.angle(cp.response([5.0])))[0] == pytest.approx(-90)
    cz = shaping.complex_zero(5.0, 0.1)
    np.testing.assert_allclose(cz.response(w[:2]) * cp.response(w[:2]), 1.0)
    n = shaping.notch(10.0, 20.0, 0.5)
    assert 20 * np.log10(abs(n.response([10.0])[0])) == pytest.approx(-20.0)
    assert abs(n.response([1e-3])[0]) == pytest.approx(1.0, abs=1e-6)
    assert shaping.integrator(2).response([2.0])[0] == pytest.approx(-0.25)


def test_elements_are_stable_and_minimum_phase_unless_asked():
    els = [shaping.lead(40, 3), shaping.lag(30, 0.2), shaping.real_pole(4), shaping.real_zero(0.5),
           shaping.complex_pole(8, 0.3), shaping.complex_zero(2, 0.05), shaping.notch(6, 12)]
    for e in els:
        G = e.tf()
        assert np.all(control.poles(G).real < 0) and np.all(control.zeros(G).real < 0), e
    assert control.zeros(shaping.real_zero(1, rhp=True).tf())[0].real > 0
    assert np.all(control.poles(shaping.complex_pole(1, 0.2, rhp=True).tf()).real > 0)


def test_controller_is_the_product():
    s = control.tf("s")
    els = [shaping.gain(20), shaping.integrator(), shaping.lead(50, 4), shaping.complex_pole(30, 0.5)]
    K = shaping.controller(els)
    w = np.geomspace(0.01, 1000, 50)
    direct = np.array([complex(K(1j * x)) for x in w])
    np.testing.assert_allclose(shaping.response(els, w), direct, rtol=1e-10)
    assert isinstance(K, control.TransferFunction)


def test_bad_parameters_name_the_problem():
    with pytest.raises(ValueError, match="lead: one network gives less than 90"):
        shaping.lead(95, 1)
    with pytest.raises(ValueError, match="real_pole: w must be positive"):
        shaping.real_pole(-2)
    with pytest.raises(ValueError, match="zeta must be positive"):
        shaping.complex_pole(3, 0)
    with pytest.raises(ValueError, match="gain: k must be finite and non-zero"):
        shaping.gain(0)
    with pytest.raises(TypeError, match="shaping elements"):
        shaping.controller([1.0])
