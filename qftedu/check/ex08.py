"""Self-checks for exercises/08-fixed-structure-controllers.ipynb. Expected values come from the package.

The exercise uses the Zolotas–Halikias problem (:mod:`qftedu.cases.zolotas_halikias`) and the running example
(:mod:`qftedu.cases.horowitz`) with the margin imposed at 41 more frequencies, as in chapter 8.
"""
from functools import lru_cache

import control
import numpy as np

from .. import stability
from ..cases import horowitz, zolotas_halikias
from ..problem import Problem
from ..shaping import fixed as _fixed
from . import array, _fail, _ok, all_of, boolean, db, degrees, number, relative

#: Q1: the frequencies (rad/s) and phases (degrees) prescribed for the PID.
PHASE_W = (1.0, 10.0)
PHASE_DEG = (-10.0, 30.0)
#: Q2: a PID direction (k_p, k_i, k_d) and the bound frequency (rad/s) it is scaled against.
DIRECTION = (1.0, 0.02, 0.25)
SCALE_W = 30.0
#: Q5: the PID checked by brute force (the second published one) and the frequency of its tracking check.
BRUTE_PID = zolotas_halikias.published_pid_alt
BRUTE_W = 30.0


def draws():
    """Q5's plants: 2000 uniform random (k, a) in [1, 10]² (seed 3) and the box's four corners."""
    rng = np.random.default_rng(3)
    k = np.concatenate([rng.uniform(1, 10, 2000), [1.0, 1.0, 10.0, 10.0]])
    a = np.concatenate([rng.uniform(1, 10, 2000), [1.0, 10.0, 1.0, 10.0]])
    return k, a


def dense_frequencies():
    """Q5's frequency grid: 2000 points from 0.01 to 10⁴ rad/s."""
    return np.geomspace(1e-2, 1e4, 2000)


@lru_cache(maxsize=None)
def problem():
    """Q3's problem: the running example, margin 1.2 also at 41 frequencies from 0.05 to 1000 rad/s."""
    h = horowitz
    return Problem(h.plant, h.frequencies, margin=1.2, tracking=(h.tracking_upper, h.tracking_lower),
                   tracking_max_frequency=10, n=16, margin_frequencies=np.geomspace(0.05, 1000, 41))


def _pid_response(x, w):
    w = np.asarray(w, dtype=float)
    return x[0] + 1j * (x[2] * w - x[1] / w)


# ---- Q1 ------------------------------------------------------------------------------------------------
def _phase_matrix():
    w = np.asarray(PHASE_W)
    return np.column_stack([np.tan(np.radians(PHASE_DEG)), 1 / w, -w])


def phase_equations(A, x):
    """Q1: the 2×3 phase equations of a PID with −10° at 1 rad/s and 30° at 10 rad/s, and a null direction x."""
    out = []
    a, bad = array(A, (2, 3), "A")
    if bad is not None:
        out.append(bad)
    elif np.allclose(a, _phase_matrix(), rtol=1e-4, atol=1e-8):
        out.append(_ok("A"))
    else:
        out.append(_fail("A", "its rows are not [tan θ, 1/ω, −ω] for the two prescribed phases.",
                         "one row per frequency, in the order given (1 rad/s first); θ in radians inside tan."))
    v, bad = array(x, (3,), "x")
    if bad is not None:
        out.append(bad)
    elif not np.all(v > 0):
        out.append(_fail("x", "not every parameter is positive.",
                         "the null space is a line through 0: if k_p < 0, multiply x by −1."))
    else:
        ph = np.angle(_pid_response(v, PHASE_W), deg=True)
        if np.allclose(ph, PHASE_DEG, atol=0.01):
            out.append(_ok("x"))
        else:
            out.append(_fail("x", "the PID with these parameters does not have the prescribed phases.",
                             "x must solve A x = 0: the last row of Vᵀ in np.linalg.svd(A), or np.cross of the rows."))
    return all_of(*out)


# ---- Q2 ------------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _least_scale():
    """The least scale (dB) of DIRECTION against the bound at SCALE_W: (nearest-grid-phase reading, exact)."""
    B = zolotas_halikias.problem.bounds
    Bi = B.at(np.isclose(B.w, SCALE_W))
    L = _pid_response(DIRECTION, [SCALE_W]) * zolotas_halikias.problem.nominal_response([SCALE_W])
    grid = float(_fixed.scale_for_bounds_db(Bi, L[None, :])[0])
    ok = lambda d: bool(Bi.satisfied(L * 10 ** (d / 20)).all())  # noqa: E731
    lo, hi = grid - 1.0, grid + 1.0
    while hi - lo > 1e-5:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return grid, hi


def least_scale(lam_db):
    """Q2: the least gain (dB) that takes DIRECTION's loop out of the bound at 30 rad/s."""
    name = "least scale"
    x, bad = number(lam_db, name)
    if bad is not None:
        return bad
    grid, exact = _least_scale()
    if min(abs(x - grid), abs(x - exact)) <= 0.05:
        return _ok(name)
    return _fail(name, "not within 0.05 dB of the least gain that clears the bound at 30 rad/s.",
                 "a gain moves L0 = C·P0 straight up: at its phase, put |L0| at the top of the forbidden band "
                 "(B.at(...) with fx.scale_for_bounds_db, or bisect on B.satisfied); the answer is in dB.")


# ---- Q3 ------------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _search():
    pb = problem()
    return _fixed.fixed_structure(pb.bounds, pb.nominal, "pid", u_contour=pb.u_contour)


def search(K, kd):
    """Q3: the least-k_d PID of the running example (``problem()``): its TransferFunction K and its k_d."""
    out = [relative(kd, _search().params["kd"], "k_d", 0.01,
                    "call fixed_structure(prob.bounds, prob.nominal, 'pid', u_contour=prob.u_contour) and read "
                    "result.params['kd'].")]
    name = "K"
    if not isinstance(K, control.TransferFunction):
        out.append(_fail(name, f"expected a control.TransferFunction (result.K), got {type(K).__name__}."))
        return all_of(*out)
    pb = problem()
    try:
        L0 = np.array([complex(K(1j * w)) for w in pb.bounds.w]) * pb.nominal_response(pb.bounds.w)
        met = bool(pb.bounds.satisfied(L0).all())
        stable = stability.is_stable(K * pb.nominal)
    except (ValueError, ZeroDivisionError) as err:
        out.append(_fail(name, f"could not evaluate the loop K·P0 ({err})."))
        return all_of(*out)
    num, den = np.trim_zeros(K.num[0][0], "f"), np.trim_zeros(K.den[0][0], "f")
    if len(num) != 3 or len(den) != 2 or abs(den[-1]) > 1e-12 * abs(den[0]):
        out.append(_fail(name, "is not a PID (k_d s² + k_p s + k_i)/s.", "pass result.K of the PID search."))
    elif not met:
        out.append(_fail(name, "does not meet every bound of the problem.", "pass result.K of the search."))
    elif not stable:
        out.append(_fail(name, "gives an unstable nominal closed loop.", "pass result.K of the search."))
    else:
        out.append(relative(num[0] / den[0], _search().params["kd"], "K's k_d", 0.01,
                            "the PID meets the bounds but is not the least-k_d one."))
    return all_of(*out)


# ---- Q4 ------------------------------------------------------------------------------------------------
def _limit_phase_deg(K, w=1e7):
    return float(np.degrees(np.angle(complex((K * zolotas_halikias.problem.nominal)(1j * w)))))


def pi_limit(limit_pi_deg, limit_pid_deg, pi_feasible):
    """Q4: the limit phases (deg) of PI·P0 and PID·P0 as ω → ∞, and whether a PI meets the Zolotas–Halikias
    bounds with the U-contour."""
    s = control.tf("s")
    return all_of(
        degrees(limit_pi_deg, _limit_phase_deg(13 + 0.2 / s), "PI loop's limit phase", 1.0,
                "for large ω, k_p + k_i/(jω) → k_p and P0 → 1/(jω)²: add their phases.", modulo_360=True),
        degrees(limit_pid_deg, _limit_phase_deg(13 + 0.2 / s + 3.5 * s), "PID loop's limit phase", 1.0,
                "for large ω the PID is about j k_d ω.", modulo_360=True),
        boolean(pi_feasible, False, "PI feasible",
                "run fixed_structure(..., 'pi', u_contour=pb.u_contour) and catch the ValueError."))


# ---- Q5 ------------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _brute_force():
    k, a = draws()
    kp, ki, kd = BRUTE_PID
    w = dense_frequencies()[:, None]
    L = (kp + ki / (1j * w) + kd * 1j * w) * k * a / (1j * w * (1j * w + a))
    max_T = float(np.abs(L / (1 + L)).max())
    s = 1j * BRUTE_W
    L30 = (kp + ki / s + kd * s) * k * a / (s * (s + a))
    T = 20 * np.log10(np.abs(L30 / (1 + L30)))
    zh = zolotas_halikias
    delta = 20 * np.log10(abs(complex(zh.tracking_upper(s))) / abs(complex(zh.tracking_lower(s))))
    return max_T, float(T.max() - T.min() - delta)


def brute_force(max_T, excess30_db):
    """Q5: max |T| of the second published PID over Q5's plants and frequencies, and its tracking spread at
    30 rad/s minus the allowed spread (dB)."""
    m, e = _brute_force()
    return all_of(relative(max_T, m, "max|T|", 0.002,
                           "T = L/(1+L) with L = C(jω)·k a/(jω(jω + a)) for every plant of draws() at every "
                           "frequency of dense_frequencies(): the largest |T| of all (linear, not dB)."),
                  db(excess30_db, e, "tracking excess at 30 rad/s", 0.005,
                     "max − min over the plants of 20·log10|T(j30)|, minus 20·log10(|T_U(j30)|/|T_L(j30)|)."))
