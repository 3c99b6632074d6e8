"""Rational SISO systems: validation, exact frequency response and continuous phase.

Every other module takes its loops through :func:`as_siso` so that bad input (a MIMO system, an
improper transfer function, a zero denominator) fails in one place, with one kind of message.

Units: frequencies in rad/s, magnitudes in dB where a name says ``_db``, phases in degrees.
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

__all__ = [
    "Rational", "as_siso", "frequency_response", "phase_deg", "default_frequencies", "closed_loop_poles",
    "minimum_phase_factor",
]

#: Roots with |Re| below this (relative to max(1, |root|)) are taken to lie on the imaginary axis.
#: It absorbs the ~1e-8 scatter numpy's root finder gives repeated imaginary roots such as (s²+4)².
AXIS_TOL = 1e-7


def snap_to_axis(roots) -> np.ndarray:
    """Roots with the real parts of those within ``AXIS_TOL`` of the imaginary axis set to zero."""
    roots = np.asarray(roots, dtype=complex).copy()
    near = np.abs(roots.real) <= AXIS_TOL * np.maximum(1.0, np.abs(roots))
    roots[near] = 1j * roots[near].imag
    return roots


@dataclass(frozen=True)
class Rational:
    """A SISO transfer function as numerator and denominator coefficients (highest power first).

    Leading zeros are stripped and the denominator is made monic, so ``num`` and ``den`` are the
    exact polynomials of the loop. ``name`` is used in error messages.
    """

    num: np.ndarray
    den: np.ndarray
    name: str = "L"

    @property
    def is_zero(self) -> bool:
        return not np.any(self.num)

    def poles(self) -> np.ndarray:
        return np.roots(self.den)

    def zeros(self) -> np.ndarray:
        return np.roots(self.num) if not self.is_zero else np.array([], dtype=complex)

    def __call__(self, s):
        """Value at complex ``s`` (scalar or array), by exact polynomial evaluation."""
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def at_infinity(self) -> float:
        """L(∞): zero for a strictly proper loop, the ratio of leading coefficients otherwise."""
        if self.is_zero or len(self.num) < len(self.den):
            return 0.0
        return float(self.num[0] / self.den[0])


def _strip(c: np.ndarray) -> np.ndarray:
    c = np.atleast_1d(np.asarray(c, dtype=float))
    nz = np.flatnonzero(c)
    return c[nz[0]:] if nz.size else np.zeros(1)


def as_siso(L, name: str = "L", allow_improper: bool = False) -> Rational:
    """Check that ``L`` is a proper SISO ``control.TransferFunction`` and return its polynomials.

    Raises ``TypeError`` for something that is not a transfer function and ``ValueError`` naming
    the problem for a MIMO, discrete-time, improper or zero-denominator system.
    """
    if isinstance(L, Rational):
        return L
    if not isinstance(L, control.TransferFunction):
        raise TypeError(f"{name} must be a control.TransferFunction, got {type(L).__name__}")
    if L.ninputs != 1 or L.noutputs != 1:
        raise ValueError(f"{name} must be SISO, got {L.noutputs} outputs x {L.ninputs} inputs")
    if L.dt not in (0, None):
        raise ValueError(f"{name} must be a continuous-time system (dt = 0), got dt = {L.dt}")
    num = _strip(L.num[0][0])
    den = _strip(L.den[0][0])
    if not np.all(np.isfinite(num)) or not np.all(np.isfinite(den)):
        raise ValueError(f"{name} has non-finite coefficients: num {num}, den {den}")
    if not np.any(den):
        raise ValueError(f"{name} has a zero denominator")
    if np.any(num) and len(num) > len(den) and not allow_improper:
        raise ValueError(
            f"{name} is improper: numerator degree {len(num) - 1} exceeds denominator degree "
            f"{len(den) - 1}; add roll-off poles so that L(jω) stays finite as ω → ∞"
        )
    lead = den[0]
    return Rational(num / lead, den / lead, name)


def frequency_response(L, w) -> np.ndarray:
    """Complex values L(jω) at frequencies ``w`` (rad/s, any shape), vectorised.

    Raises ``ValueError`` if a frequency is negative or not finite, or falls on a pole of L.
    """
    r = as_siso(L)
    w = np.asarray(w, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        bad = w[~np.isfinite(w) | (w < 0)].ravel()[0]
        raise ValueError(f"frequencies must be finite and non-negative (rad/s), got {bad}")
    s = 1j * w
    d = np.polyval(r.den, s)
    if np.any(d == 0):
        raise ValueError(f"{r.name} has a pole on the imaginary axis at ω = {w[d == 0].ravel()[0]:g} rad/s")
    return np.polyval(r.num, s) / d


def _factor_angles(roots: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Sum over roots r of the continuous angle (degrees) of jω − r, relative to its value at ω = 0⁺.

    Left-half-plane roots use the branch (−90°, 90°), right-half-plane roots (90°, 270°), so that
    each factor's angle is continuous in ω ≥ 0; roots on the imaginary axis jump by ±180° where ω
    passes them (the loop passes through zero or infinity there).
    """
    if roots.size == 0:
        return np.zeros_like(w)
    x = 1j * w[:, None] - roots[None, :]
    x0 = -roots[None, :] + 1e-300j  # ω = 0⁺; only the angle matters
    ang = np.angle(x, deg=True)
    ang0 = np.angle(x0, deg=True)
    rhp = roots.real > 0
    ang[:, rhp] %= 360.0
    ang0[:, rhp] %= 360.0
    # Roots on the imaginary axis: below the root the factor j(ω − ω0) has angle −90°.
    on_axis = roots.real == 0
    ang0[:, on_axis] = np.where(roots.imag[on_axis] > 0, -90.0, 90.0)
    return np.sum(ang - ang0, axis=1)


def _low_frequency_form(r: Rational) -> tuple[float, int]:
    """(c, m) with L(s) ≈ c·s^m as s → 0: c real and non-zero, m = (zeros − poles) at the origin."""
    zn = len(r.num) - len(np.trim_zeros(r.num, "b"))
    zd = len(r.den) - len(np.trim_zeros(r.den, "b"))
    c = np.trim_zeros(r.num, "b")[-1] / np.trim_zeros(r.den, "b")[-1]
    return float(c), zn - zd


def phase_deg(L, w) -> np.ndarray:
    """Continuous phase of L(jω) in degrees, for increasing frequencies ``w`` (rad/s, 1-D).

    The phase at ω → 0⁺ is arg(c) + 90°·m for L(s) ≈ c·s^m near the origin, with arg(c) = 0° for
    c > 0 and −180° for c < 0 (the Nichols-chart convention), so an integrator starts at −90°.
    Each pole and zero then adds its own continuous angle, which makes the result exact and free
    of the 360° jumps that ``numpy.unwrap`` of sampled data can get wrong.
    """
    r = as_siso(L)
    w = np.asarray(w, dtype=float)
    if r.is_zero:
        raise ValueError(f"{r.name} is identically zero: it has no phase")
    c, m = _low_frequency_form(r)
    start = (0.0 if c > 0 else -180.0) + 90.0 * m
    zeros = snap_to_axis(np.roots(np.trim_zeros(r.num, "b")))
    poles = snap_to_axis(np.roots(np.trim_zeros(r.den, "b")))
    return start + _factor_angles(zeros, w) - _factor_angles(poles, w)


def default_frequencies(L, n: int = 500, decades_beyond: float = 2.0) -> np.ndarray:
    """Log-spaced frequencies (rad/s) covering every pole and zero of L, ``decades_beyond`` more
    on each side, plus extra points at each pole and zero modulus so resonances are resolved."""
    r = as_siso(L)
    mags = np.abs(np.concatenate([r.poles(), r.zeros()]))
    mags = mags[mags > 0]
    lo, hi = (mags.min(), mags.max()) if mags.size else (1.0, 1.0)
    base = np.logspace(np.log10(lo) - decades_beyond, np.log10(hi) + decades_beyond, n)
    near = (mags[:, None] * np.logspace(-0.05, 0.05, 21)[None, :]).ravel()
    return np.unique(np.concatenate([base, near]))


def closed_loop_poles(L) -> np.ndarray:
    """Poles of the unity-feedback closed loop L/(1+L): the roots of D + N for L = N/D.

    The direct way to judge stability when the model is known; the course uses it to confirm what
    the Nyquist and Nichols criteria conclude from the frequency response alone.
    """
    r = as_siso(L)
    return np.roots(np.polyadd(r.num, r.den))


def minimum_phase_factor(L):
    """Split ``L = Lm · A``: Lm stable and minimum-phase with the same gain, A all-pass.

    Every right-half-plane zero z and pole p of L is mirrored into the left half-plane in Lm
    (z → −z̄, p → −p̄); A collects the factors (z − s)/(z̄ + s) (value 1 at s = 0) and
    (s + p̄)/(s − p) (value −1 at s = 0 for a real p), each of magnitude 1 at every s = jω.
    So |Lm(jω)| = |L(jω)| while arg L = arg Lm + arg A: the phase of an unstable or
    non-minimum-phase loop is that of a minimum-phase one, shifted by arg A(jω).
    Returns ``(Lm, A)`` as ``control.TransferFunction``.
    """
    r = as_siso(L)
    if r.is_zero:
        raise ValueError(f"{r.name} is identically zero")
    zeros = np.roots(r.num)
    poles = np.roots(r.den)
    rz, rp = zeros[zeros.real > 0], poles[poles.real > 0]
    mz = np.concatenate([zeros[zeros.real <= 0], -np.conj(rz)])
    mp = np.concatenate([poles[poles.real <= 0], -np.conj(rp)])
    # (s − z) = −(z − s): each right-half-plane zero moves a factor −1 from A into Lm
    gain = r.num[0] * (-1) ** len(rz)
    Lm = control.tf(gain * np.real(np.poly(mz)), np.real(np.poly(mp)))
    A = control.tf((-1) ** len(rz) * np.real(np.poly(np.concatenate([rz, -np.conj(rp)]))),
                   np.real(np.poly(np.concatenate([-np.conj(rz), rp]))))
    return Lm, A
