"""Closed-loop stability from the open loop: the Nyquist criterion and its Nichols-chart form.

Thesis section 3.2. For a loop L with P open-loop poles in the right half-plane, the unity-feedback
closed loop has Z = P − (counter-clockwise encirclements of −1) right-half-plane poles. On the
Nichols chart the point −1 becomes the critical points (−180° + k·360°, 0 dB), and encirclements
become signed crossings of the *critical lines* φ = −180° + k·360° above 0 dB:

* trace L(jω) for ω from 0 to ∞; if L has ν poles at s = 0, first trace an arc at +∞ dB from
  arg K0 (0° for a positive low-frequency gain K0, −180° for a negative one) down to arg K0 − ν·90°;
  each pole pair ±jω0 on the imaginary axis adds, at ω0, an arc at +∞ dB of −180° per multiplicity
  (the Nyquist contour is indented to the right of such poles, so they are not counted in P);
* count +1 for every crossing of a critical line above 0 dB made with the phase increasing (left to
  right), −1 with the phase decreasing, and ±1/2 where the curve starts or ends on a critical line
  above 0 dB (signed by the direction in which it leaves or arrives);
* the net count N gives Z = P − 2N closed-loop right-half-plane poles.

The crossing frequencies are computed exactly, as the positive real roots of the polynomial
Im(N(jω)·D(−jω)) for L = N/D, so no frequency grid can miss one.

Every function takes a ``control.TransferFunction`` and raises ``ValueError`` for a loop that passes
through the critical point (the closed loop then has a pole on the imaginary axis, which no count can
classify), and for a pole-zero cancellation on the imaginary axis.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .systems import Rational, as_siso, frequency_response, phase_deg, snap_to_axis

__all__ = [
    "Crossing", "CrossingCount", "critical_line_crossings", "nichols_crossings",
    "open_loop_rhp_poles", "closed_loop_rhp_poles", "is_stable", "encirclements", "gain_margins_db",
    "infinite_gain_arcs",
]

#: |1 + L| below this (at a frequency where L is real) means the loop passes through −1.
CRITICAL_TOL = 1e-9
#: Phases within this many degrees of a critical line count as on it (arc ends, starts, ends).
LINE_TOL_DEG = 1e-7


@dataclass(frozen=True)
class Crossing:
    """One event on a critical line φ = −180° + k·360° of the Nichols chart.

    omega: frequency in rad/s (0 for the start and the integrator arc, ``inf`` for the end);
    phase_deg: the critical line; mag_db: open-loop magnitude (``inf`` on an arc at infinite gain);
    direction: +1 (phase increasing), −1 (decreasing), ±1/2 (starting or ending on the line);
    where: "curve", "start", "end" or "arc".
    """

    omega: float
    phase_deg: float
    mag_db: float
    direction: float
    where: str


class CrossingCount(float):
    """The net signed count N of critical-line crossings above 0 dB (a float: N may be ±1/2).

    Attributes: ``crossings`` (the individual :class:`Crossing` events above 0 dB),
    ``open_loop_rhp_poles`` (P) and ``closed_loop_rhp_poles`` (Z = P − 2N).
    """

    crossings: tuple
    open_loop_rhp_poles: int

    def __new__(cls, crossings, P):
        self = super().__new__(cls, sum(c.direction for c in crossings))
        self.crossings = tuple(crossings)
        self.open_loop_rhp_poles = int(P)
        return self

    @property
    def closed_loop_rhp_poles(self) -> int:
        return int(round(self.open_loop_rhp_poles - 2 * float(self)))

    def __repr__(self):
        return (f"CrossingCount(N={float(self):g}, P={self.open_loop_rhp_poles}, "
                f"Z={self.closed_loop_rhp_poles}, {len(self.crossings)} crossings)")


# ----------------------------------------------------------------------------------------------
# structure of the loop


@dataclass(frozen=True)
class _Loop:
    r: Rational
    P: int                   # open-loop RHP poles
    nu: int                  # net poles at the origin (negative: zeros)
    c0: float                # L(s) ≈ c0·s^(−nu) near the origin
    axis_poles: tuple        # ((ω0 > 0, multiplicity), ...)


def _group(values: np.ndarray, rtol=1e-6):
    """Group nearly equal positive numbers: [(mean, count), ...] in increasing order."""
    out = []
    for v in np.sort(values):
        if out and abs(v - out[-1][0]) <= rtol * max(1.0, v):
            m, k = out[-1]
            out[-1] = ((m * k + v) / (k + 1), k + 1)
        else:
            out.append((float(v), 1))
    return out


def _loop(L) -> _Loop:
    r = as_siso(L)
    if r.is_zero:
        poles = snap_to_axis(r.poles())
        return _Loop(r, int(np.sum(poles.real > 0)), 0, 0.0, ())
    tz_num = len(r.num) - len(np.trim_zeros(r.num, "b"))
    tz_den = len(r.den) - len(np.trim_zeros(r.den, "b"))
    if tz_num and tz_den:
        raise ValueError(
            f"{r.name} cancels a pole and a zero at s = 0: the closed loop keeps that mode on the "
            "imaginary axis; cancel them explicitly (control.minreal) if that is what you mean"
        )
    num = np.trim_zeros(r.num, "b")
    den = np.trim_zeros(r.den, "b")
    poles = snap_to_axis(np.roots(den))
    zeros = snap_to_axis(np.roots(num))
    on_axis = poles[(poles.real == 0) & (poles.imag > 0)].imag
    axis_poles = tuple(_group(on_axis))
    for w0, _ in axis_poles:
        if zeros.size and np.min(np.abs(zeros - 1j * w0)) <= 1e-6 * max(1.0, w0):
            raise ValueError(
                f"{r.name} cancels a pole and a zero on the imaginary axis at s = ±{w0:.6g}j: the "
                "closed loop keeps that mode; cancel them explicitly if that is what you mean"
            )
    c0 = float(num[-1] / den[-1])
    return _Loop(r, int(np.sum(poles.real > 0)), tz_den - tz_num, c0, axis_poles)


def infinite_gain_arcs(L):
    """The arcs at +∞ dB of the Nichols-chart trace: ``[(omega, phase_from, phase_to), ...]``.

    One for ν poles at the origin (ω = 0, from arg K0 to arg K0 − ν·90°) and one for each
    imaginary-axis pole pair ±jω0 (−180° per multiplicity). Phases in degrees.
    """
    return _arcs(_loop(L))


def _arcs(lp: _Loop):
    arcs = []
    if lp.nu > 0:
        a0 = 0.0 if lp.c0 > 0 else -180.0
        arcs.append((0.0, a0, a0 - 90.0 * lp.nu))
    for w0, mult in lp.axis_poles:
        mid = float(phase_deg(lp.r, np.array([w0]))[0])
        arcs.append((w0, mid + 90.0 * mult, mid - 90.0 * mult))
    return arcs


def open_loop_rhp_poles(L) -> int:
    """P: the number of poles of L with positive real part (imaginary-axis poles not counted)."""
    return _loop(L).P


def _poly_jw(c: np.ndarray) -> np.ndarray:
    """Coefficients (in ω, highest first) of the polynomial p(jω) for p with coefficients c."""
    n = len(c) - 1
    return c * (1j ** np.arange(n, -1, -1))


def _real_positive_roots(p: np.ndarray) -> np.ndarray:
    p = np.trim_zeros(np.real_if_close(p), "b")  # drop factors ω (the root ω = 0 is handled apart)
    p = np.trim_zeros(p, "f")
    if len(p) < 2:
        return np.zeros(0)
    rts = np.roots(p)
    keep = (np.abs(rts.imag) <= 1e-7 * np.maximum(1.0, np.abs(rts))) & (rts.real > 0)
    rts = rts[keep].real
    # polish by Newton's method on the polynomial
    dp = np.polyder(p)
    for _ in range(3):
        d = np.polyval(dp, rts)
        step = np.where(d != 0, np.polyval(p, rts) / np.where(d != 0, d, 1), 0.0)
        rts = rts - step
    return np.array([g for g, _ in _group(rts, 1e-9)])


def _line_index(phase: float):
    """k with phase ≈ −180 + 360k (within LINE_TOL_DEG), or None."""
    k = round((phase + 180.0) / 360.0)
    return k if abs(phase - (-180.0 + 360.0 * k)) <= LINE_TOL_DEG else None


def _arc(phase_from: float, phase_to: float, omega: float):
    """Crossings of an arc at +∞ dB sweeping the phase down from phase_from to phase_to."""
    events = []
    kmin = int(np.ceil((phase_to + 180.0 - LINE_TOL_DEG) / 360.0))
    kmax = int(np.floor((phase_from + 180.0 + LINE_TOL_DEG) / 360.0))
    for k in range(kmin, kmax + 1):
        line = -180.0 + 360.0 * k
        at_end = abs(line - phase_from) <= LINE_TOL_DEG or abs(line - phase_to) <= LINE_TOL_DEG
        events.append(Crossing(omega, line, np.inf, -0.5 if at_end else -1.0, "arc"))
    return events


def critical_line_crossings(L):
    """Every event of the frequency response on a critical line φ = −180° + k·360°, at any gain.

    Returns a list of :class:`Crossing` sorted by frequency, with the integrator and
    imaginary-axis-pole arcs included. Events above 0 dB decide stability
    (:func:`nichols_crossings`); those below 0 dB give the gain margin (:func:`gain_margins_db`).
    Raises ``ValueError`` if the loop passes through the critical point.
    """
    lp = _loop(L)
    r = lp.r
    if r.is_zero:
        return []
    Linf = r.at_infinity()
    if abs(1.0 + Linf) <= CRITICAL_TOL:
        raise ValueError(f"{r.name}(∞) = −1: the closed loop L/(1+L) is improper")

    # q(ω) = Im N(jω)·conj D(jω): L(jω) is real exactly where q vanishes
    prod = np.polymul(_poly_jw(r.num), np.conj(_poly_jw(r.den)))
    q = prod.imag
    scale = np.max(np.abs(prod))
    q = np.where(np.abs(q) <= 1e-14 * scale, 0.0, q)
    q_identically_zero = not np.any(q)
    poles_w = [w0 for w0, _ in lp.axis_poles]
    roots = [] if q_identically_zero else list(_real_positive_roots(q))
    roots = [w for w in roots if all(abs(w - p) > 1e-6 * max(1.0, p) for p in poles_w)]
    if q_identically_zero:
        # L(jω) is real at every frequency: it meets −1 exactly where Re L(jω) = −1
        re = prod.real + np.real(np.polymul(_poly_jw(r.den), np.conj(_poly_jw(r.den))))
        hits = _real_positive_roots(re)
        if hits.size or (lp.nu == 0 and abs(1 + lp.c0) <= CRITICAL_TOL):
            w = float(hits[0]) if hits.size else 0.0
            raise ValueError(f"{r.name} passes through the critical point −1 at ω = {w:.6g} rad/s")
    events_w = sorted([(w, "root", 0) for w in roots] + [(w, "pole", m) for w, m in lp.axis_poles])

    # sign of q on each interval between events (index i: before event i; last: after all)
    cuts = [w for w, _, _ in events_w]
    if cuts:
        probes = [cuts[0] / 2.0] + [np.sqrt(a * b) for a, b in zip(cuts[:-1], cuts[1:])] + [cuts[-1] * 2.0]
    else:
        probes = [1.0]
    sgn = [0.0 if q_identically_zero else float(np.sign(np.polyval(q, w))) for w in probes]

    out = []
    # start: integrator arc, or L(0) on a line
    start_phase = float(phase_deg(r, np.array([0.0]))[0]) if lp.nu <= 0 else None
    arcs = _arcs(lp)
    if lp.nu > 0:
        _, a0, a1 = arcs.pop(0)
        out += _arc(a0, a1, 0.0)
        if _line_index(a1) is not None and sgn[0]:
            out.append(Crossing(0.0, a1, np.inf, -sgn[0] / 2.0, "start"))
    elif lp.nu == 0:
        if abs(1.0 + lp.c0) <= CRITICAL_TOL:
            raise ValueError(f"{r.name}(0) = −1: the loop starts on the critical point")
        if lp.c0 < 0 and sgn[0]:
            out.append(Crossing(0.0, start_phase, 20 * np.log10(abs(lp.c0)), -sgn[0] / 2.0, "start"))

    for i, (w, kind, mult) in enumerate(events_w):
        before, after = sgn[i], sgn[i + 1]
        if kind == "root":
            val = complex(r(1j * w))
            if abs(1.0 + val) <= CRITICAL_TOL * max(1.0, abs(val)):
                raise ValueError(f"{r.name} passes through the critical point −1 at ω = {w:.6g} rad/s")
            if val.real < 0 and before != after:
                ph = float(phase_deg(r, np.array([w]))[0])
                k = round((ph + 180.0) / 360.0)
                out.append(Crossing(w, -180.0 + 360.0 * k, 20 * np.log10(abs(val)),
                                    (before - after) / 2.0, "curve"))
        else:  # imaginary-axis pole: arrive, arc at +∞ dB, leave
            _, ph_in, ph_out = arcs.pop(0)
            if _line_index(ph_in) is not None and before:
                out.append(Crossing(w, ph_in, np.inf, before / 2.0, "end"))
            out += _arc(ph_in, ph_out, w)
            if _line_index(ph_out) is not None and after:
                out.append(Crossing(w, ph_out, np.inf, -after / 2.0, "start"))

    # end: L(∞) on a critical line
    if Linf < 0 and sgn[-1]:
        big = 1e3 * max([1.0] + cuts + [abs(p) for p in r.poles()] + [abs(z) for z in r.zeros()])
        ph = float(phase_deg(r, np.array([big]))[0])
        k = round((ph + 180.0) / 360.0)
        out.append(Crossing(np.inf, -180.0 + 360.0 * k, 20 * np.log10(abs(Linf)), sgn[-1] / 2.0, "end"))
    return out


def nichols_crossings(L) -> CrossingCount:
    """Net signed crossings N of the critical lines above 0 dB (see the module docstring).

    Returns a :class:`CrossingCount`: a float equal to N, carrying the individual crossings, P and
    Z = P − 2N.
    """
    events = critical_line_crossings(L)
    above = [c for c in events if c.mag_db > 0]
    return CrossingCount(above, open_loop_rhp_poles(L))


def closed_loop_rhp_poles(L) -> int:
    """Z = P − 2N: closed-loop right-half-plane poles of L/(1+L), from the Nichols crossings."""
    return nichols_crossings(L).closed_loop_rhp_poles


def is_stable(L) -> bool:
    """True if the unity-feedback closed loop L/(1+L) has no right-half-plane pole (Nichols rule).

    A loop through the critical point (a closed-loop pole on the imaginary axis) raises ValueError.
    """
    return closed_loop_rhp_poles(L) == 0


def gain_margins_db(L) -> tuple[float, float]:
    """(increase, decrease): how many dB the loop gain can rise or fall before the closed-loop
    pole count changes, read from the critical-line crossings (the classic gain margin is the
    first; the second is finite only for conditionally stable loops). ``inf`` when unlimited."""
    events = [c for c in critical_line_crossings(L) if c.where != "arc" and np.isfinite(c.mag_db)]
    up = [-c.mag_db for c in events if c.mag_db < 0]
    down = [c.mag_db for c in events if c.mag_db > 0]
    return (min(up) if up else np.inf, min(down) if down else np.inf)


# ----------------------------------------------------------------------------------------------
# Nyquist: winding number of 1 + L along the indented Nyquist contour


def encirclements(L, max_refinements: int = 60) -> int:
    """Net counter-clockwise encirclements of −1 by the Nyquist plot of L (the whole contour).

    The Nyquist contour runs up the imaginary axis from −jR to +jR, with small semicircles to the
    right of every imaginary-axis pole (so these are not inside it), and closes through the right
    half-plane on a semicircle of radius R beyond every pole and zero. The winding number of 1 + L
    along its image is computed by adaptive sampling until successive points differ by less than
    10° in arg(1 + L). By the argument principle the result equals P − Z.
    """
    lp = _loop(L)
    r = lp.r
    if r.is_zero:
        return 0
    Linf = r.at_infinity()
    if abs(1.0 + Linf) <= CRITICAL_TOL:
        raise ValueError(f"{r.name}(∞) = −1: the closed loop L/(1+L) is improper")
    feats = np.abs(np.concatenate([r.poles(), r.zeros()]))
    feats = feats[feats > 0]
    R = 1e4 * max(1.0, feats.max() if feats.size else 1.0)
    ws = 1e-2 * min(1.0, feats.min() if feats.size else 1.0)  # below every feature
    axis = [0.0] if lp.nu > 0 else []
    for w0, _ in lp.axis_poles:
        axis += [w0, -w0]
    axis = sorted(axis)
    gaps = np.diff(np.concatenate([[-R], axis, [R]]))
    eps = 1e-6 * min([1.0] + list(gaps))

    # pieces of the contour as (s(u), u0, u1): straight pieces use ω = ws·sinh(u), which samples
    # evenly in log|ω| above ws; semicircles use the angle.
    def straight(a, b):
        return (lambda u: 1j * ws * np.sinh(u), np.arcsinh(a / ws), np.arcsinh(b / ws))

    pieces = []
    start = -R
    for p in axis:
        pieces.append(straight(start, p - eps))
        pieces.append((lambda u, p=p: 1j * p + eps * np.exp(1j * u), -np.pi / 2, np.pi / 2))
        start = p + eps
    pieces.append(straight(start, R))
    pieces.append((lambda u: R * np.exp(1j * u), np.pi / 2, -np.pi / 2))  # clockwise through the RHP

    total = 0.0
    for piece, u0, u1 in pieces:
        u = np.linspace(u0, u1, 401)
        for attempt in range(max_refinements + 1):
            F = 1.0 + r(piece(u))
            d = np.angle(F[1:] / F[:-1])
            bad = np.abs(d) > np.radians(10.0)
            if not bad.any():
                break
            if attempt == max_refinements:
                s_bad = piece(0.5 * (u[:-1] + u[1:])[bad])[0]
                raise ValueError(
                    f"{r.name} passes through (or within rounding of) the critical point −1 near "
                    f"ω = {s_bad.imag:.6g} rad/s"
                )
            u = np.sort(np.concatenate([u, 0.5 * (u[:-1] + u[1:])[bad]]))
        if np.any(np.abs(F) <= CRITICAL_TOL):
            s_bad = piece(u)[np.argmin(np.abs(F))]
            raise ValueError(f"{r.name} passes through the critical point −1 at ω = {s_bad.imag:.6g} rad/s")
        total += d.sum()
    n = total / (2 * np.pi)
    if abs(n - round(n)) > 1e-3:
        raise ValueError(f"the winding number of 1 + {r.name} did not converge (got {n:.4f})")
    return int(round(n))
