"""Rational SISO systems: validation, exact frequency response and continuous phase.

Every other module takes its loops through :func:`as_siso` so that bad input (a MIMO system, an
improper transfer function, a zero denominator) fails in one place, with one kind of message.

Units: frequencies in rad/s, magnitudes in dB where a name says ``_db``, phases in degrees.
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from . import _checks

__all__ = [
    "Rational", "as_siso", "frequency_response", "phase_deg", "default_frequencies", "closed_loop_poles",
    "minimum_phase_factor", "poly_roots", "snap_to_axis", "Factored", "factored", "w_plane", "z_plane",
]

#: Roots with |Re| ≤ AXIS_TOL·|root| are taken to lie on the imaginary axis. Relative to each root's
#: own modulus, so the same loop in other time units (s → s/a) is judged the same; it absorbs the
#: ~1e-8 relative scatter the root finder gives repeated imaginary roots such as (s² + 4)².
AXIS_TOL = 1e-7
#: Imaginary-axis roots whose frequencies agree within this relative distance are one repeated root.
AXIS_GROUP_TOL = 1e-6


def _horner(c: np.ndarray, x: np.ndarray):
    """(p(x), p'(x)) for the polynomial with coefficients ``c`` (highest first), in one pass."""
    p = np.full(x.shape, c[0], dtype=complex)
    dp = np.zeros(x.shape, dtype=complex)
    for a in c[1:]:
        dp = dp * x + p
        p = p * x + a
    return p, dp


def _trim(c: np.ndarray) -> tuple[np.ndarray, int]:
    """(c without leading and trailing zeros, the number of trailing zeros)."""
    nz = np.flatnonzero(c)
    if not nz.size:
        return c[:0], 0
    return c[nz[0]:nz[-1] + 1], len(c) - 1 - nz[-1]


def poly_roots(c) -> np.ndarray:
    """Roots of the real polynomial with coefficients ``c`` (highest power first), each simple root
    to near rounding *relative to its own modulus*, whatever the spread of the roots' scales.

    Exact zero roots are the trailing zero coefficients. The others are the eigenvalues of the
    companion matrix (``numpy.roots``: LAPACK balances it), then Newton steps on the polynomial,
    each kept only where it lowers the residual and moves the root by less than 1e-3 of the
    distance to its nearest neighbour: the members of a cluster or a repeated root are left as the
    eigenvalues give them (their mean is accurate; Newton steps would move them apart unevenly).
    A root much smaller than the others (a pole at 1e-12 rad/s beside poles at 1 rad/s) is found by
    the eigenvalues only to ~1e-16 of the largest; the Newton steps make it exact.
    """
    c = np.atleast_1d(np.asarray(c, dtype=float))
    if not np.all(np.isfinite(c)):
        raise ValueError(f"polynomial coefficients must be finite, got {c}")
    core, n_zero = _trim(c)
    if len(core) < 2:
        return np.zeros(n_zero, dtype=complex)
    r = np.roots(core).astype(complex)
    real = r.imag == 0
    if r.size > 1:
        gap = np.abs(r[:, None] - r[None, :])
        np.fill_diagonal(gap, np.inf)
        nearest = gap.min(axis=1)
    else:
        nearest = np.full(1, np.inf)
    with np.errstate(all="ignore"):
        p, dp = _horner(core, r)
        for _ in range(4):
            step = np.where(dp != 0, p / np.where(dp != 0, dp, 1), 0)
            step[real] = step[real].real
            new = r - step
            p_new, dp_new = _horner(core, new)
            ok = (np.abs(step) < 1e-3 * nearest) & (np.abs(p_new) < np.abs(p))
            if not ok.any():
                break
            r, p, dp = np.where(ok, new, r), np.where(ok, p_new, p), np.where(ok, dp_new, dp)
    return np.concatenate([r, np.zeros(n_zero, dtype=complex)])


def snap_to_axis(roots) -> np.ndarray:
    """Roots within ``AXIS_TOL`` (relative to their modulus) of the imaginary axis put on it, and
    the imaginary-axis roots whose frequencies agree within ``AXIS_GROUP_TOL`` (a repeated root
    that the root finder scattered) given their common mean, so they behave as one."""
    roots = np.asarray(roots, dtype=complex).copy()
    near = np.abs(roots.real) <= AXIS_TOL * np.abs(roots)
    roots[near] = 1j * roots[near].imag
    on = np.flatnonzero(near & (roots.imag != 0))
    if on.size > 1:
        order = on[np.argsort(roots[on].imag)]
        w = roots[order].imag
        breaks = np.flatnonzero(np.diff(w) > AXIS_GROUP_TOL * np.abs(w[1:])) + 1
        for g in np.split(order, breaks):
            roots[g] = 1j * np.mean(roots[g].imag)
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
        """Roots of the denominator (:func:`poly_roots`: accurate relative to each root)."""
        return poly_roots(self.den)

    def zeros(self) -> np.ndarray:
        return poly_roots(self.num) if not self.is_zero else np.array([], dtype=complex)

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


def w_plane(L) -> control.TransferFunction:
    """A discrete-time SISO loop L(z) (sampling period T = ``L.dt`` s; 1 when unspecified) in the
    bilinear w-plane: L̂(w) = L(z) at z = (1 + wT/2)/(1 − wT/2), a continuous-time rational function.

    The map takes the unit circle onto the imaginary axis (z = e^{jωT} to w = jν, ν = (2/T)·tan(ωT/2),
    rad/s: ν ≈ ω well below the Nyquist frequency π/T, ν → ∞ at it) and the inside of the circle
    onto the left half-plane, so L̂ has as many right-half-plane poles as L has poles outside the
    unit circle, and the unity-feedback loop around L̂ as many as the one around L: the continuous
    Nichols rule decides a discrete loop's stability. Raises ``ValueError`` for a loop that is not
    discrete, not SISO or improper, or has a pole at z = −1 (on the unit circle at the Nyquist
    frequency, where w is infinite).
    """
    if not isinstance(L, control.TransferFunction):
        raise TypeError(f"L must be a control.TransferFunction, got {type(L).__name__}")
    if L.dt in (0, None):
        raise ValueError("w_plane takes a discrete-time loop (dt > 0 or True), got a continuous-time one")
    if L.ninputs != 1 or L.noutputs != 1:
        raise ValueError(f"L must be SISO, got {L.noutputs} outputs x {L.ninputs} inputs")
    T = 1.0 if L.dt is True else float(L.dt)
    num, den = _strip(L.num[0][0]), _strip(L.den[0][0])
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den)) and np.any(den)):
        raise ValueError(f"L has non-finite coefficients or a zero denominator: num {num}, den {den}")
    if np.any(num) and num.size > den.size:
        raise ValueError(f"L is improper in z (numerator degree {num.size - 1} > denominator degree {den.size - 1}): "
                         "a causal discrete loop is proper")
    n = den.size - 1
    N, D = _bilinear(num, n, -1.0), _bilinear(den, n, -1.0)    # in u = wT/2
    if abs(D[0]) <= 1e-12 * np.abs(D).max():   # (z + 1) in the denominator: its u^n term cancels
        raise ValueError("L has a pole at z = −1 (on the unit circle at the Nyquist frequency π/T): its w-plane image "
                         "is improper, and its closed loop is on the edge of stability there")
    scale = (T / 2) ** np.arange(n, -1, -1.0)       # u^k = (T/2)^k w^k
    return control.tf(N * scale, D * scale)


def z_plane(L, T) -> control.TransferFunction:
    """The inverse of :func:`w_plane`: a continuous-time SISO L̂(w), read as a w-plane function, as the
    discrete-time L(z) = L̂(w) at w = (2/T)(z − 1)/(z + 1), with sampling period ``T`` (s, positive).

    L(e^{jωT}) = L̂(jν), ν = (2/T)·tan(ωT/2), exactly (no pre-warping: the bilinear map is the design
    map, not an approximation of a continuous controller); a right-half-plane pole of L̂ becomes a pole
    outside the unit circle, and each unit of L̂'s relative degree a zero at z = −1. Raises
    ``ValueError`` for an improper L̂ (its image would have a pole at z = −1, at the Nyquist frequency).
    """
    r = as_siso(L)
    T = _checks.real(T, "T (sampling period, s)", positive=True)
    n = r.den.size - 1
    scale = (2 / T) ** np.arange(n, -1, -1.0)      # w^k = (2/T)^k u^k
    num = np.pad(r.num, (n + 1 - r.num.size, 0)) * scale
    N, D = _bilinear(num, n, 1.0), _bilinear(r.den * scale, n, 1.0)
    Lz = control.tf(N / D[0], D / D[0], T)
    # the expanded coefficients in z must still carry L: poles and zeros crowded near z = 1 (far below
    # the Nyquist frequency) are lost in them at high order
    nu = default_frequencies(r, 200)
    nu = nu[nu < 1e6 / T]
    z = (1 + 0.5j * nu * T) / (1 - 0.5j * nu * T)
    want = r(1j * nu)
    got = np.polyval(Lz.num[0][0], z) / np.polyval(Lz.den[0][0], z)
    err = np.abs(got - want) / np.maximum(np.abs(want), 1e-300)
    if np.any(err > 1e-5):       # (10⁻⁵, 10⁻⁴ dB: a tenth of the 10⁻³ dB that validation tolerates)
        i = int(np.argmax(err))
        raise ValueError(f"{r.name} (order {n}) cannot be held in expanded coefficients of z at T = {T:g} s: at "
                         f"ν = {nu[i]:.4g} rad/s they give it with a relative error of {err[i]:.2g} (its poles and zeros "
                         "crowd together in z: near z = 1, far below the Nyquist frequency, or near z = −1); use "
                         "qftedu.sampled.sections, lower its order or sample more slowly")
    return Lz


def _bilinear(c: np.ndarray, n: int, root: float) -> np.ndarray:
    """Σ_k c_k x^k of degree ≤ n (highest first) under a bilinear substitution, cleared of its
    denominator: Σ_k c_k (x − root)^k (x + root)^(n − k) · (−1 if root < 0 else 1)^(n − k).
    root = −1: z = (1 + u)/(1 − u) times (1 − u)^n; root = +1: u = (z − 1)/(z + 1) times (z + 1)^n."""
    c = np.pad(c, (n + 1 - c.size, 0))
    sign = -1.0 if root < 0 else 1.0
    out = np.zeros(n + 1)
    for i, ck in enumerate(c):          # c[i] multiplies x^(n − i)
        k = n - i
        out = np.polyadd(out, ck * sign ** (n - k) * np.poly(np.r_[np.full(k, root), np.full(n - k, -root)]))
    return out


def frequency_response(L, w) -> np.ndarray:
    """Complex values L(jω) at frequencies ``w`` (rad/s, any shape), vectorised.

    Raises ``ValueError`` if a frequency is negative or not finite, or falls on a pole of L.
    """
    r = as_siso(L)
    w = _checks.frequencies(w, "frequencies", positive=False, ndim=None)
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


@dataclass(frozen=True)
class Factored:
    """A loop in factored form, L(s) = gain · s^m · Π(s − z) / Π(s − p), for evaluation with an
    accuracy relative to |L| at every frequency (no cancellation between polynomial terms).

    ``zeros``, ``poles``: the roots away from the origin (:func:`poly_roots`, then
    :func:`snap_to_axis`); ``m``: zeros minus poles at the origin; ``gain``: the ratio of the
    leading coefficients; ``c0``: the low-frequency coefficient, L(s) ≈ c0·s^m as s → 0.
    """

    gain: float
    m: int
    zeros: np.ndarray
    poles: np.ndarray
    c0: float

    def __call__(self, w) -> np.ndarray:
        """L(jω) at frequencies ``w`` (rad/s, 1-D)."""
        return self.at(1j * np.asarray(w, dtype=float))

    def at(self, s, center: complex = 0.0) -> np.ndarray:
        """L(center + s) at complex offsets ``s`` (1-D) from ``center``; each factor is formed as
        (center − root) + s, so that close to a root at ``center`` the offset is exact."""
        s = np.asarray(s, dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore"):
            return (self.gain * (center + s) ** self.m
                    * np.prod((center - self.zeros)[None, :] + s[:, None], axis=1)
                    / np.prod((center - self.poles)[None, :] + s[:, None], axis=1))

    def rescaled(self, e: int) -> "Factored":
        """The same loop in frequency σ = s/2^e (exact): L(2^e·σ)."""
        n = self.zeros.size + max(self.m, 0) - self.poles.size - max(-self.m, 0)
        return Factored(float(np.ldexp(self.gain, e * n)), self.m, np.ldexp(self.zeros.real, -e) + 1j * np.ldexp(self.zeros.imag, -e),
                        np.ldexp(self.poles.real, -e) + 1j * np.ldexp(self.poles.imag, -e), float(np.ldexp(self.c0, e * self.m)))

    def phase_deg(self, w) -> np.ndarray:
        """Continuous phase (degrees) at ``w`` (rad/s, 1-D): see :func:`phase_deg`."""
        w = np.asarray(w, dtype=float)
        start = (0.0 if self.c0 > 0 else -180.0) + 90.0 * self.m
        return start + _factor_angles(self.zeros, w) - _factor_angles(self.poles, w)


def factored(L) -> Factored:
    """The :class:`Factored` form of a (nonzero) loop ``L``."""
    r = as_siso(L)
    if r.is_zero:
        raise ValueError(f"{r.name} is identically zero")
    num, tz_num = _trim(r.num)
    den, tz_den = _trim(r.den)
    return Factored(float(r.num[0] / r.den[0]), tz_num - tz_den, snap_to_axis(poly_roots(num)),
                    snap_to_axis(poly_roots(den)), float(num[-1] / den[-1]))


def phase_deg(L, w) -> np.ndarray:
    """Continuous phase of L(jω) in degrees, at frequencies ``w`` (rad/s, 1-D, finite, ≥ 0).

    The phase at ω → 0⁺ is arg(c) + 90°·m for L(s) ≈ c·s^m near the origin, with arg(c) = 0° for
    c > 0 and −180° for c < 0 (the Nichols-chart convention), so an integrator starts at −90°.
    Each pole and zero then adds its own continuous angle, which makes the result exact and free
    of the 360° jumps that ``numpy.unwrap`` of sampled data can get wrong.
    """
    r = as_siso(L)
    if r.is_zero:
        raise ValueError(f"{r.name} is identically zero: it has no phase")
    w = _checks.frequencies(w, "frequencies", positive=False, ndim=None)
    return factored(r).phase_deg(w.ravel()).reshape(w.shape)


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
    Raises ``ValueError`` where no proper closed loop exists: 1 + L ≡ 0 (L = −1), or L(∞) = −1
    (within 1e-9), where L/(1 + L) is improper and has a pole at infinity.
    """
    r = as_siso(L)
    char = np.polyadd(r.num, r.den)
    if not np.any(char):
        raise ValueError(f"1 + {r.name} is identically zero: no closed loop exists")
    if abs(1.0 + r.at_infinity()) <= 1e-9:
        raise ValueError(f"{r.name}(∞) = −1: the closed loop {r.name}/(1+{r.name}) is improper "
                         "(it has a pole at infinity)")
    return poly_roots(char)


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
