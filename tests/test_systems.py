import control
import numpy as np
import pytest

from qftedu import systems


def test_rejects_bad_input(s):
    with pytest.raises(ValueError, match="improper"):
        systems.as_siso(s ** 2 / (s + 1))
    with pytest.raises(TypeError, match="TransferFunction"):
        systems.as_siso([1, 2])
    with pytest.raises(ValueError, match="SISO"):
        systems.as_siso(control.tf([[[1], [1]]], [[[1, 1], [1, 2]]]))
    with pytest.raises(ValueError, match="continuous-time"):
        systems.as_siso(control.tf([1], [1, 1], 0.1))
    with pytest.raises(ValueError, match="non-negative"):
        systems.frequency_response(1 / (s + 1), [-1.0])
    with pytest.raises(ValueError, match="pole on the imaginary axis"):
        systems.frequency_response(1 / (s ** 2 + 4), [2.0])


def test_frequency_response_matches_python_control(s):
    L = 3 * (s - 2) / (s * (s ** 2 + 0.4 * s + 9) * (s + 7))
    w = np.geomspace(1e-2, 1e3, 200)
    ref = np.array([complex(L(1j * wk)) for wk in w])
    np.testing.assert_allclose(systems.frequency_response(L, w), ref, rtol=1e-12)


@pytest.mark.parametrize("make, start", [
    (lambda s: 1 / (s + 1), 0.0),
    (lambda s: -2 / (s + 1), -180.0),
    (lambda s: 1 / (s * (s + 1)), -90.0),
    (lambda s: 5 / (s ** 3 * (s + 2)), -270.0),
    (lambda s: (1 - s) / ((s + 1) * (s - 3)), -180.0),
    (lambda s: s / (s + 1) ** 2, 90.0),
])
def test_phase_is_continuous_and_matches_the_angle(s, make, start):
    L = make(s)
    w = np.geomspace(1e-4, 1e4, 4000)
    ph = systems.phase_deg(L, w)
    assert ph[0] == pytest.approx(start, abs=0.1)
    assert np.max(np.abs(np.diff(ph))) < 5.0  # no jumps on a dense grid
    ang = np.angle(systems.frequency_response(L, w), deg=True)
    # same angle modulo 360
    np.testing.assert_allclose((ph - ang + 180) % 360 - 180, 0, atol=1e-8)


def test_phase_jumps_at_imaginary_axis_pole(s):
    L = 1 / ((s ** 2 + 4) * (s + 1))
    ph = systems.phase_deg(L, np.array([1.99, 2.01]))
    assert ph[1] - ph[0] == pytest.approx(-180.0, abs=2.0)


def test_closed_loop_poles_match_feedback(s):
    L = 20 * (s + 3) / (s * (s - 1) * (s + 8))
    ref = control.poles(control.feedback(L, 1))
    np.testing.assert_allclose(np.sort_complex(systems.closed_loop_poles(L)), np.sort_complex(ref), rtol=1e-9)


def test_minimum_phase_factor(s):
    L = 4 * (1 - s) * (s ** 2 - 2 * s + 5) / ((s - 3) * (s + 1) * (s ** 2 + s + 2))
    Lm, A = systems.minimum_phase_factor(L)
    w = np.geomspace(1e-2, 1e2, 300)
    np.testing.assert_allclose(np.abs(systems.frequency_response(A, w)), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.abs(systems.frequency_response(Lm, w)),
                               np.abs(systems.frequency_response(L, w)), rtol=1e-10)
    np.testing.assert_allclose(systems.frequency_response(Lm * A, w), systems.frequency_response(L, w), rtol=1e-10)
    assert np.all(control.poles(Lm).real < 0) and np.all(control.zeros(Lm).real < 0)
