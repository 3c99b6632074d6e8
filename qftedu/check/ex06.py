"""Self-checks for exercises/06-manual-loop-shaping.ipynb. Expected values come from the package.

The exercise uses the running example (:mod:`qftedu.cases.horowitz`): its problem (templates, combined bounds,
U-contour) and the published controller G_A of Tharewal.
"""
from functools import lru_cache

import control
import numpy as np

from .. import shaping, stability
from ..cases import horowitz
from ..shaping import Element
from . import Result, all_of, db, integer, relative, _fail, _ok

_s = control.tf("s")
#: Tharewal's controller for the running example.
GA = 3462219 * (_s + 3.85) / ((_s + 931.27) * (_s + 946.83))
LEAD = dict(phase_deg=50.0, w_max=3.0)                                   # Q1
LACKING = [shaping.gain(2.0), shaping.real_zero(3.5), shaping.real_pole(800), shaping.real_pole(800)]  # Q2
LACKING_W = 2.0
DESIGN_W = np.array([0.5, 1.0, 2.0, 5.0, 10.0])                         # Q4
SHAPE = [shaping.real_zero(3.5), shaping.real_pole(800), shaping.real_pole(800)]  # Q5
TRAP = [shaping.gain(17.5), shaping.real_zero(6), shaping.real_pole(750), shaping.real_pole(750)]  # Q6
W_HF = np.geomspace(100, 1e5, 400)


def problem():
    """The running example's design problem."""
    return horowitz.problem


def loop(elements, w):
    """The nominal loop L0 = K·P0 at frequencies ``w`` (rad/s)."""
    return shaping.response(elements, w) * horowitz.problem.nominal_response(w)


def all_met(elements) -> bool:
    """Every bound of the running example met, the U-contour clear above 100 rad/s, nominal loop stable."""
    pb = horowitz.problem
    if not pb.bounds.satisfied(loop(elements, pb.frequencies)).all():
        return False
    if not pb.u_contour.satisfied(loop(elements, W_HF)[None, :]).all():
        return False
    return stability.is_stable(shaping.controller(elements) * pb.nominal)


def lead_network(alpha, z, p):
    """Q1: α and the corners z, p (rad/s) of the lead network giving 50° at 3 rad/s."""
    e = shaping.lead(**LEAD)
    z0, p0 = 1 / e.num[0], 1 / e.den[0]
    return all_of(relative(alpha, p0 / z0, "α", 1e-3, "α = (1 + sin φ)/(1 − sin φ), with φ in radians."),
                  relative(z, z0, "z", 1e-3, "the maximum phase is at the geometric mean √(z·p) of the corners."),
                  relative(p, p0, "p", 1e-3, "p = α·z."))


def _lacking():
    pb = horowitz.problem
    i = int(np.flatnonzero(pb.frequencies == LACKING_W)[0])
    return float(-pb.bounds.clearance_db(loop(LACKING, pb.frequencies))[i])


def gain_lacking(lacks_db):
    """Q2: how many dB of gain K = 2(1 + s/3.5)/(1 + s/800)² lacks at 2 rad/s."""
    return db(lacks_db, _lacking(), "gain lacking at 2 rad/s", 0.05,
              "read problem.bounds.clearance_db at 2 rad/s for L0 = K·P0 (negative = inside a band); "
              "the answer is a positive number of dB.")


def high_frequency(excess, k_inf, mag_db):
    """Q3: G_A's pole excess e, its high-frequency gain lim s^e G_A(s), and |G_A(j1000)| in dB."""
    num, den = GA.num[0][0], GA.den[0][0]
    e = len(den) - len(num)
    return all_of(integer(excess, e, "pole excess", "count poles minus zeros."),
                  relative(k_inf, num[0] / den[0], "K_inf", 1e-3, "for s → ∞ only the leading coefficients count."),
                  db(mag_db, float(20 * np.log10(abs(GA(1000j)))), "|G_A(j1000)|", 0.05,
                     "evaluate at s = 1000j, in dB."))


def design(elements):
    """Q4: a controller (list of shaping elements) meeting every bound at 0.5, 1, 2, 5, 10 rad/s with a stable
    nominal closed loop."""
    name = "design"
    try:
        elements = list(elements)
    except TypeError:
        return _fail(name, f"expected a list of shaping elements, got {type(elements).__name__}.")
    if not elements or not all(isinstance(e, Element) for e in elements):
        return _fail(name, "expected a non-empty list of shaping elements (gain(...), real_zero(...), ...).")
    pb = horowitz.problem
    mask = np.isin(pb.frequencies, DESIGN_W)
    met = pb.bounds.at(mask).satisfied(loop(elements, pb.frequencies[mask]))
    if not met.all():
        bad = ", ".join(f"{w:g}" for w in pb.frequencies[mask][~met])
        return _fail(name, f"the bounds at {bad} rad/s are not met.",
                     "more gain for the low frequencies, phase lead where the loop passes −180°.")
    K = shaping.controller(elements)
    if not stability.is_stable(K * pb.nominal):
        return _fail(name, "the nominal closed loop is unstable.", "look at where the loop passes the critical point.")
    return _ok(name)


@lru_cache(maxsize=None)
def _gain_window():
    k = np.arange(9.0, 14.0, 0.005)
    ok = np.array([all_met([shaping.gain(x)] + SHAPE) for x in k])
    return float(k[ok].min()), float(k[ok].max())


def gain_window(k_min, k_max):
    """Q5: the smallest and largest gain k for which k(1 + s/3.5)/(1 + s/800)² meets everything."""
    lo, hi = _gain_window()
    return all_of(relative(k_min, lo, "k_min", 0.01, "lower the gain until a tracking bound fails."),
                  relative(k_max, hi, "k_max", 0.01,
                           "raise the gain until the loop enters the U-contour (check every frequency above 100 rad/s)."))


def trap(maxT_edges, maxT_grid):
    """Q6: max |T| at 5 rad/s of the trap design over the 4-point edge template and a 40×40 grid."""
    L0 = shaping.response(TRAP, [5.0])[0]
    out = []
    for (method, n), ans, name in ((("edges", 4), maxT_edges, "max|T| over the edge template"),
                                   (("grid", 40), maxT_grid, "max|T| over the grid")):
        L = L0 * horowitz.plant.template([5.0], method, n=n).points[0]
        out.append(relative(ans, float(np.abs(L / (1 + L)).max()), name, 0.002,
                            f"plant.template([5.0], '{method}', n={n}); L = K(j5)·p for every point, T = L/(1+L)."))
    return all_of(*out)
