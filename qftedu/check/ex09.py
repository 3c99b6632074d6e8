"""Self-checks for exercises/09-prefilter-and-validation.ipynb. Expected values come from the package."""
import control
import numpy as np

from .. import analysis, prefilter
from ..cases import horowitz
from ..systems import frequency_response
from . import _fail, _ok, all_of, boolean, db, relative

_s = control.tf("s")
#: The exercise's template: 16 points on every edge of the box, at the tracking design frequencies.
TRACKING_FREQUENCIES = horowitz.frequencies[horowitz.frequencies <= horowitz.tracking_max_frequency]
#: The published QFT toolbox controller of the running example (questions 4).
TOOLBOX_G = ((3.0787e6 * _s ** 2 + 3.5365e8 * _s + 3.8529e8)
             / (_s ** 3 + 1.5288e3 * _s ** 2 + 1.0636e6 * _s + 4.2810e7))
#: Tharewal's published controller G_A (question 5).
THAREWAL_GA = 3462219 * (_s + 3.85) / ((_s + 931.27) * (_s + 946.83))
#: The first-order prefilter of question 3.
FIRST_ORDER_F = 1 / (_s / 4 + 1)


def _template(w=None):
    return horowitz.plant.template(TRACKING_FREQUENCIES if w is None else np.atleast_1d(w), "edges", n=16)


def _band(K, w=None):
    return prefilter.allowed_band_db(_template(w), K, horowitz.tracking_upper, horowitz.tracking_lower)


def closed_loop_range(t_min, t_max):
    """Q1: T_min and T_max (dB) of the family at 2 rad/s with the course's controller."""
    lo, hi = prefilter.closed_loop_range_db(_template(2.0), horowitz.controller)
    hint = "T_p = L_p/(1 + L_p) with L_p = K·P_p for every plant of the template; take 20log10 of its magnitude."
    return all_of(db(t_min, float(lo[0]), "T_min", 0.02, hint), db(t_max, float(hi[0]), "T_max", 0.02, hint))


def band(f_lo, f_hi):
    """Q2: the band (dB) for |F| at 5 rad/s with the course's controller."""
    lo, hi = _band(horowitz.controller, 5.0)
    hint = "the lower edge uses B_L and T_min, the upper edge B_U and T_max (all in dB)."
    return all_of(db(f_lo, float(lo[0]), "F_lo", 0.02, hint), db(f_hi, float(hi[0]), "F_hi", 0.02, hint))


def first_order(inside, excess_db):
    """Q3: is F = 1/(s/4 + 1) inside the band at every tracking frequency, and its worst excess (dB)."""
    lo, hi = _band(horowitz.controller)
    g = 20 * np.log10(np.abs(frequency_response(FIRST_ORDER_F, TRACKING_FREQUENCIES)))
    worst = float(np.max(np.maximum(g - hi, lo - g)))
    return all_of(boolean(inside, worst <= 0, "inside", "compare 20log|F(jω)| with both edges at every frequency."),
                  db(excess_db, worst, "excess", 0.02,
                     "the excess at one frequency is max(g − F_hi, F_lo − g); take the largest over the frequencies."))


def fitted_prefilter(F):
    """Q4: a prefilter of order ≤ 2 with |F(0)| = 1 inside the band of the toolbox controller at the
    tracking frequencies."""
    name = "F"
    if not isinstance(F, control.TransferFunction):
        return _fail(name, f"expected a control.TransferFunction, got {type(F).__name__}.")
    if F.ninputs != 1 or F.noutputs != 1:
        return _fail(name, "expected a single-input single-output transfer function.")
    num, den = np.ravel(F.num[0][0]), np.ravel(F.den[0][0])
    den = np.trim_zeros(den, "f")
    if den.size - 1 > 2 or np.trim_zeros(num, "f").size > den.size:
        return _fail(name, "expected a proper prefilter of order 1 or 2.", "use prefilter.fit(w, band, order=2).")
    if np.any(np.roots(den).real >= 0):
        return _fail(name, "F must be stable (all poles in the left half-plane).")
    dc = relative(abs(control.dcgain(F)), 1.0, "|F(0)|", 1e-3, "a prefilter must keep the steady-state gain at 1.")
    if not dc:
        return dc
    lo, hi = _band(TOOLBOX_G)
    g = 20 * np.log10(np.abs(frequency_response(F, TRACKING_FREQUENCIES)))
    out = np.maximum(g - hi, lo - g)
    if np.all(out <= 1e-3):
        return _ok(name)
    i = int(np.argmax(out))
    return _fail(name, f"|F| leaves the band of the toolbox controller at ω = {TRACKING_FREQUENCIES[i]:g} rad/s.",
                 "build the band with the toolbox G, not the course's K, then fit into it.")


def tharewal_margin(excess_db, w):
    """Q5: the worst robust-margin excess (dB) of Tharewal's G_A in a validation, and its frequency (rad/s)."""
    rep = analysis.validate(horowitz.problem, THAREWAL_GA, n_random=50, check_stability=False)
    row = next(r for r in rep.rows if r[0] == "margin |T|")
    return all_of(db(excess_db, row[1], "margin excess", 0.01,
                     "read the 'margin |T|' row of analysis.validate's report (Report.excess)."),
                  relative(w, row[2], "frequency", 0.05, "the report gives the frequency of each worst excess."))
