"""Self-checks for exercises/10-hydraulic-actuator.ipynb. Expected values come from the package."""
import functools

import numpy as np

from ..cases import hydraulic_actuator as ha
from . import _fail, _ok, all_of, boolean, db, number, relative

#: the margin-check grid of questions 4 and 5 (rad/s)
MARGIN_GRID = np.geomspace(0.5, 5000, 500)


def _natural_frequency():
    p, c = ha.nominal_parameters(), ha.CONSTANTS
    kh = p["beta"] * (c["A1"] ** 2 + c["A2"] ** 2) / p["V"]
    return float(np.sqrt((p["ke"] + kh) / p["m"]))


def natural_frequency(w_h):
    """Q1: the nominal hydraulic natural frequency √((k_e + k_h)/m), rad/s."""
    return relative(w_h, _natural_frequency(), "w_h", 0.01,
                    "k_h = β_e (A1² + A2²)/V with the nominal β_e and V; add k_e, divide by m, take the root.")


def dc_gain(gain):
    """Q2: the DC gain of the nominal linear model, N/V."""
    A, B, C, D = ha.linear_model()
    expected = float((-C @ np.linalg.solve(A, B) + D)[0, 0])
    return relative(gain, expected, "DC gain", 0.01, "the DC gain of ẋ = Ax + Bu, y = Cx is −C A⁻¹ B.")


def gain_spread(spread_db):
    """Q3: the spread of |P(j50)| (dB) over the 1024 vertices and the nominal."""
    m = 20 * np.log10(np.abs(ha.plant.template([50.0], "vertices").points[0]))
    return db(spread_db, float(m.max() - m.min()), "spread", 0.05,
              "take 20log10|P| at every vertex of the box (plant.template(..., 'vertices')), then max − min.")


@functools.lru_cache(maxsize=1)
def _vertex_responses():
    """P(jω) of the nominal and the 1024 vertices on MARGIN_GRID (computed once)."""
    return ha.plant.template(MARGIN_GRID, "vertices").points


def _peak(k, p):
    P = _vertex_responses()
    L = (k / (1 + 1j * MARGIN_GRID / p))[:, None] * P
    return float(np.abs(L / (1 + L)).max())


def margin_met(met, peak):
    """Q4: does K = 3e-3/(1 + s/100) keep |T| ≤ 1.2 on the vertices over MARGIN_GRID, and its max |T|."""
    pk = _peak(3e-3, 100.0)
    return all_of(boolean(met, pk <= 1.2, "met", "compare the largest |L/(1 + L)| over plants and frequencies with 1.2."),
                  relative(peak, pk, "peak", 0.01, "the peak is over every vertex and every frequency of MARGIN_GRID."))


def largest_gain(k):
    """Q5: the largest k (V/N) for which k/(1 + s/100) keeps |T| ≤ 1.2 on the vertices, to 2 %."""
    x, bad = number(k, "k")
    if bad is not None:
        return bad
    if x <= 0:
        return _fail("k", "expected a positive gain (V/N).")
    if _peak(x, 100.0) > 1.2:
        return _fail("k", "with this k the margin is violated somewhere.", "lower it (bisect on k).")
    if _peak(1.02 * x, 100.0) <= 1.2:
        return _fail("k", "the margin still holds 2 % above your k.", "raise it (bisect on k).")
    return _ok("k")
