"""Wrong-answer tests for exercise 03's self-checks (qftedu.check.ex03): each question is fed plausible
wrong answers, which must fail without revealing the expected value, and the right answer in two forms.
The expected values are computed here independently of the check module (Routh limits, closed-loop roots
of the characteristic polynomial, closed forms)."""
import inspect

import numpy as np
import pytest

from qftedu.check import ex03
from wrong_answers import accepts, rejects, tolerance_edges


def _rhp(char):
    return int(np.sum(np.roots(char).real > 0))


# Q1: L = 10(s+1)/(s(s-1)); 1 + L = 0 <=> s^2 + 9 s + 10 = 0
P1 = 1
Z1 = _rhp(np.polyadd([1, -1, 0], [10, 10]))                 # 0
N1 = (P1 - Z1) / 2                                          # 0.5
# Q2: s^3 + 12 s^2 + 44 s + 48 + k: Routh 12*44 > 48 + k
K2 = 12 * 44 - 48                                           # 480
# Q3: 10/(s(s+2)(s+5)): phase -180 deg where w^2 = 10, |L| = 10/(w sqrt(w^2+4) sqrt(w^2+25)) = 1/7
W3 = np.sqrt(10.0)
GM3 = -20 * np.log10(10 / (W3 * np.sqrt(W3 ** 2 + 4) * np.sqrt(W3 ** 2 + 25)))   # 20 log 7 = 16.90 dB
# Q4: s^2 + (3 - k) s + 2k: stable for 0 < k < 3
K4 = 3.0
# Q5: arg (2 - 3j)/(2 + 3j)
PH5 = -2 * np.degrees(np.arctan(1.5))                       # -112.62 deg


def _char6(k):
    return np.polyadd(np.polymul([1, 0, 0, 0], [1, 40, 400]), k * np.array([1, 3, 3, 1]))


def _k_min():
    lo, hi = 1.0, 1000.0                                    # unstable at 1, stable at 1000
    assert _rhp(_char6(lo)) > 0 and _rhp(_char6(hi)) == 0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _rhp(_char6(mid)) == 0 else (mid, hi)
    return hi


K6 = _k_min()                                               # 55.44
Z6 = _rhp(_char6(K6 / 2))                                   # 2


def test_independent_truths():
    assert (P1, Z1, N1) == (1, 0, 0.5)
    assert _rhp([1, 12, 44, 48 + 0.999 * K2]) == 0 and _rhp([1, 12, 44, 48 + 1.001 * K2]) == 2
    assert abs(GM3 - 20 * np.log10(7)) < 1e-12
    assert _rhp([1, 3 - 0.999 * K4, 2 * 0.999 * K4]) == 0 and _rhp([1, 3 - 1.001 * K4, 2 * 1.001 * K4]) == 2
    assert 55 < K6 < 56 and Z6 == 2


def test_q1_count():
    accepts(ex03.count, P1, N1, Z1)
    accepts(ex03.count, np.int64(1), 1 / 2, 0.0)
    rejects(ex03.count, 1, 1.0, -1)                         # the arc forgotten: only the +1 crossing
    rejects(ex03.count, 1, -0.5, 2)                         # the crossing at 20 dB forgotten: only the arc
    rejects(ex03.count, 0, 0, 0)                            # the pole at s = +1 not counted
    rejects(ex03.count, 2, 1, 0)                            # the integrator counted as unstable
    rejects(ex03.count, 1, 0.5, 1)                          # Z = P, the count not used
    rejects(ex03.count, 1, -1.5, 4)                         # the crossing counted with the wrong sign


def test_q2_gain_limit():
    accepts(ex03.gain_limit, K2)
    accepts(ex03.gain_limit, np.float64(K2 * 1.002))
    hidden = (K2,)
    rejects(ex03.gain_limit, 20 * np.log10(K2), hidden=hidden, says="dB")
    rejects(ex03.gain_limit, 1 / K2, hidden=hidden, says="reciprocal")
    rejects(ex03.gain_limit, np.sqrt(44), hidden=hidden)                 # the frequency, not the gain
    rejects(ex03.gain_limit, 48.0, hidden=hidden)                        # L(0)^-1: the gain at w = 0
    rejects(ex03.gain_limit, K2 * 1.02, hidden=hidden, says="high")     # 4 tolerances high
    rejects(ex03.gain_limit, K2 * 0.98, hidden=hidden, says="low")


def test_q3_gain_margin():
    accepts(ex03.gain_margin, GM3, W3)
    accepts(ex03.gain_margin, float(round(GM3, 2)), np.float32(W3))
    hidden = (GM3, W3)
    rejects(ex03.gain_margin, -GM3, W3, hidden=hidden, says="sign")    # the loop gain at -180 deg, not the margin
    rejects(ex03.gain_margin, 7.0, W3, hidden=hidden, says="linear")
    rejects(ex03.gain_margin, GM3 / 2, W3, hidden=hidden, says="10·log10")
    rejects(ex03.gain_margin, GM3, W3 / (2 * np.pi), hidden=hidden, says="Hz")
    rejects(ex03.gain_margin, GM3, 10.0, hidden=hidden)                # w^2 for w
    rejects(ex03.gain_margin, 20 * np.log10(70 / 10), np.sqrt(7), hidden=hidden)  # a wrong crossover frequency
    rejects(ex03.gain_margin, GM3 + 0.2, W3, hidden=hidden)


def test_q4_nmp_limit():
    accepts(ex03.nmp_limit, K4)
    accepts(ex03.nmp_limit, 3)
    hidden = (K4,)
    rejects(ex03.nmp_limit, np.inf, hidden=hidden)                      # the minimum-phase twin: stable for all k
    rejects(ex03.nmp_limit, 1.5, hidden=hidden)                         # k = 3/2 from 2k = 3
    rejects(ex03.nmp_limit, 6.0, hidden=hidden)                         # w^2 at the crossing, taken as k
    rejects(ex03.nmp_limit, 20 * np.log10(K4), hidden=hidden, says="dB")
    rejects(ex03.nmp_limit, 1 / K4, hidden=hidden, says="reciprocal")
    rejects(ex03.nmp_limit, K4 * 1.02, hidden=hidden)


def test_q5_allpass_phase():
    accepts(ex03.allpass_phase, PH5)
    accepts(ex03.allpass_phase, PH5 + 360.0)                           # the same angle
    accepts(ex03.allpass_phase, np.float32(round(PH5, 2)))
    hidden = (PH5, PH5 + 360)
    rejects(ex03.allpass_phase, -PH5, hidden=hidden)                    # sign
    rejects(ex03.allpass_phase, np.radians(PH5), hidden=hidden, says="radians")
    rejects(ex03.allpass_phase, PH5 / 2, hidden=hidden)                 # one factor only
    rejects(ex03.allpass_phase, -90.0, hidden=hidden)                   # at w = 2 (the old question)
    rejects(ex03.allpass_phase, 0.0, hidden=hidden)                     # |A| = 1 taken for zero phase
    rejects(ex03.allpass_phase, -2 * np.degrees(np.arctan(3.0)), hidden=hidden)   # atan(w) for atan(w/2)
    rejects(ex03.allpass_phase, PH5 + 0.3, hidden=hidden)


def test_q6_minimum_gain():
    accepts(ex03.minimum_gain, K6)
    accepts(ex03.minimum_gain, float(round(K6, 1)))
    hidden = (K6,)
    rejects(ex03.minimum_gain, 20 * np.log10(K6), hidden=hidden, says="dB")
    rejects(ex03.minimum_gain, K6 * 1.05, hidden=hidden, says="high")
    rejects(ex03.minimum_gain, K6 * 0.95, hidden=hidden, says="low")
    rejects(ex03.minimum_gain, 1 / K6, hidden=hidden)
    rejects(ex03.minimum_gain, 0.0, hidden=hidden)                      # "stable for every k > 0"
    rejects(ex03.minimum_gain, 2 * K6, hidden=hidden)


def test_q6b_why_unstable():
    accepts(ex03.why_unstable, Z6, "a")
    accepts(ex03.why_unstable, 2.0, " A ")
    rejects(ex03.why_unstable, Z6, "b")
    rejects(ex03.why_unstable, Z6, "c")
    rejects(ex03.why_unstable, Z6, "d")
    rejects(ex03.why_unstable, 1, "a")                                  # one pole: Z = P - N
    rejects(ex03.why_unstable, 0, "a")
    rejects(ex03.why_unstable, Z6, "the positive crossing drops below 0 dB")   # not an option


@pytest.mark.parametrize("q", ex03.QUESTIONS, ids=lambda f: f.__name__)
def test_every_question_answers_a_non_number(q):
    n = len(inspect.signature(q).parameters)
    assert not q(*([None] * n))


def test_q4b_nmp_reason():
    accepts(ex03.nmp_reason, "a")
    accepts(ex03.nmp_reason, " a")
    rejects(ex03.nmp_reason, "b")
    rejects(ex03.nmp_reason, "c")
    rejects(ex03.nmp_reason, "d")
    rejects(ex03.nmp_reason, 1)                                          # not a string


@pytest.mark.parametrize("check, args, i, tol, kind", [
    (ex03.gain_limit, (K2,), 0, 0.005, "rel"),
    (ex03.gain_margin, (GM3, W3), 0, 0.05, "abs"),
    (ex03.gain_margin, (GM3, W3), 1, 0.005, "rel"),
    (ex03.nmp_limit, (K4,), 0, 0.005, "rel"),
    (ex03.allpass_phase, (PH5,), 0, 0.1, "abs"),
    (ex03.minimum_gain, (K6,), 0, 0.01, "rel"),
], ids=lambda v: getattr(v, "__name__", None))
def test_the_edge_of_each_tolerance(check, args, i, tol, kind):
    """0.8 of the tolerance passes on either side, 1.2 of it fails: the window is where the docstring says."""
    tolerance_edges(check, args, i, tol, kind)
