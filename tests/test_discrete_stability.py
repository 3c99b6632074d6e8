"""Discrete-time loops: the bilinear w-plane (systems.w_plane) and the Nichols rule deciding a
sampled loop's stability, against the roots of its closed-loop characteristic polynomial in z."""
import control
import numpy as np
import pytest

from qftedu import stability, systems


def _random_loop(rng, T):
    """A random proper L(z): poles and zeros inside and outside the unit circle, a random gain."""
    n = int(rng.integers(1, 5))
    m = int(rng.integers(0, n + 1))

    def roots(k):
        out = []
        while len(out) < k:
            r = rng.uniform(0.1, 1.6) * np.exp(1j * rng.uniform(0, np.pi))
            if len(out) + 2 <= k and rng.random() < 0.5:
                out += [r, np.conj(r)]
            else:
                out.append(rng.uniform(-1.6, 1.6))
        return np.real(np.poly(out)) if out else np.array([1.0])
    return control.tf(10 ** rng.uniform(-1.5, 1.0) * roots(m) * rng.choice([-1, 1]), roots(n), T)


@pytest.mark.parametrize("T", [1.0, 1e-6, 1e6, True])
def test_discrete_stability_against_closed_loop_roots(T):
    """On 400 random discrete loops: is_stable, closed_loop_rhp_poles and open_loop_rhp_poles agree
    with the moduli of the closed- and open-loop roots in z (loops within 10⁻⁶ of the unit circle are
    left out: neither answer is decidable there in double precision)."""
    rng = np.random.default_rng(11)
    checked = stable = 0
    while checked < 400:
        L = _random_loop(rng, T)
        num, den = L.num[0][0], L.den[0][0]
        cl = np.abs(np.roots(np.polyadd(num, den)))
        ol = np.abs(np.roots(den))
        if np.any(np.abs(cl - 1) < 1e-6) or np.any(np.abs(ol - 1) < 1e-6) or np.any(np.abs(np.roots(den) + 1) < 1e-3):
            continue
        try:
            Z = stability.closed_loop_rhp_poles(L)
        except stability.UndecidedLoopError:
            continue
        assert Z == int(np.sum(cl > 1)), (num, den)
        assert stability.is_stable(L) == (Z == 0)
        assert stability.open_loop_rhp_poles(L) == int(np.sum(ol > 1))
        checked += 1
        stable += Z == 0
    assert 60 < stable < 340


def test_w_plane_maps_the_unit_circle_onto_the_imaginary_axis():
    """L̂(jν) = L(e^{jωT}) with ν = (2/T)·tan(ωT/2), up to the Nyquist frequency."""
    T = 0.05
    L = control.tf([0.3, -0.1, 0.02], [1.0, -1.1, 0.6, -0.1], T)
    Lw = systems.w_plane(L)
    assert Lw.dt == 0
    w = np.linspace(0.01, 0.999 * np.pi / T, 300)
    nu = 2 / T * np.tan(w * T / 2)
    assert np.allclose(Lw(1j * nu), L(np.exp(1j * w * T)), rtol=1e-9, atol=0)


def test_w_plane_errors_name_the_problem():
    with pytest.raises(ValueError, match="continuous-time"):
        systems.w_plane(control.tf([1], [1, 1]))
    with pytest.raises(ValueError, match="z = −1"):
        stability.is_stable(control.tf([1], [1, 1], 0.1))          # a pole at z = −1
    with pytest.raises(ValueError, match="improper"):
        systems.w_plane(control.tf([1, 0, 0], [1, 0.5], 0.1))
    with pytest.raises(TypeError):
        systems.w_plane([1, 2])
    with pytest.raises(ValueError, match="continuous-time"):     # the crossings take continuous loops only
        stability.nichols_crossings(control.tf([1], [1, 0.5], 0.1))
