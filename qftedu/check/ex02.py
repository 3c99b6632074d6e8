"""Self-checks for exercises/02-nichols-chart.ipynb. Expected values come from the package."""
import control
import numpy as np

from .. import nichols
from . import all_of, degrees, db, relative, sequence

_s = control.tf("s")
#: The exercise's loop shape: L(s) = k / (s (s + 1) (s + 2)).
LOOP = 1 / (_s * (_s + 1) * (_s + 2))


def m_circle(centre_x, radius):
    """Q1: centre (real part) and radius of the M-circle for M = 1.5."""
    c, r = nichols.m_circle(1.5)
    hint = "complete the square in (M²−1)(u²+v²) + 2M²u + M² = 0."
    return all_of(relative(centre_x, c.real, "centre", 1e-3, hint), relative(radius, r, "radius", 1e-3, hint))


def margins(gm_db, pm_deg):
    """Q2: gain margin (dB) and phase margin (degrees) guaranteed outside the M = 1.3 contour."""
    return all_of(db(gm_db, nichols.gain_margin_db(1.3), "gain margin", 0.02,
                     "the contour's lowest point is at −180°; where is it?"),
                  degrees(pm_deg, nichols.phase_margin_deg(1.3), "phase margin", 0.05,
                          "find where the contour crosses 0 dB."))


def peak(Mp, wp):
    """Q3: Mp (linear) and ω_p (rad/s) of the closed loop for k = 2."""
    M, w = nichols.closed_loop_peak(2 * LOOP)
    return all_of(relative(Mp, M, "Mp", 0.005, "Mp is a linear magnitude, not dB."),
                  relative(wp, w, "ω_p", 0.01, "evaluate |T(jω)| on a fine grid around its maximum."))


def gain_for_peak(k):
    """Q4: the largest k with Mp ≤ 1.3."""
    from scipy.optimize import brentq

    expected = brentq(lambda g: nichols.closed_loop_peak(g * LOOP)[0] - 1.3, 0.1, 5.9, xtol=1e-10)
    return relative(k, expected, "k", 0.01,
                    "Mp grows with k; bisect on k until the loop just touches the M = 1.3 contour.")


def asymptotes(phases_deg):
    """Q5: the two phases (degrees, in −360…0) of the asymptotes of the M = 1 contour."""
    items, bad = sequence(phases_deg, 2, "asymptotes")
    if bad is not None:
        return bad
    try:
        items = sorted(float(x) for x in items)
    except (TypeError, ValueError):
        return sequence(None, 2, "asymptotes")[1]
    hint = "on the line Re L = −1/2, where does |L| grow without bound?"
    return all_of(degrees(items[0], -270.0, "first asymptote", 0.1, hint),
                  degrees(items[1], -90.0, "second asymptote", 0.1, hint))


def top_of_contour(mag_db):
    """Q6: the open-loop magnitude (dB) where the M = 2 contour crosses −180° at its top."""
    p, m = nichols.m_contour(2.0)
    return db(mag_db, float(np.nanmax(m)), "magnitude", 0.02,
              "on the negative real axis L = −x; solve x/(x − 1) = M.")
