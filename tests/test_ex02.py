"""Wrong-answer tests for exercise 02's self-checks (qftedu.check.ex02): each question is fed plausible
wrong answers, which must fail without revealing the expected value, and the right answer in two forms.
The expected values are computed here independently of the check module (closed forms, brute-force grids)."""
import numpy as np
import pytest
from scipy.optimize import brentq

from qftedu.check import ex02
from wrong_answers import accepts, rejects, tolerance_edges

# --- independent truths -------------------------------------------------------------------------
M1 = 1.5
CENTRE, RADIUS = -M1 ** 2 / (M1 ** 2 - 1), M1 / (M1 ** 2 - 1)             # -1.8, 1.2
GM_13 = 20 * np.log10(1 + 1 / 1.3)                                        # 4.956 dB
PM_13 = 2 * np.degrees(np.arcsin(1 / (2 * 1.3)))                          # 45.24 deg
W = np.linspace(0.01, 3, 300001)


def _T(k):
    L = k / (1j * W * (1j * W + 1) * (1j * W + 2))
    return np.abs(L / (1 + L))


MP = _T(2).max()                                                          # 1.837
WP = W[_T(2).argmax()]                                                    # 0.8165 rad/s
K13 = brentq(lambda k: _T(k).max() - 1.3, 0.5, 5.5, xtol=1e-12)           # 1.3149
UNITY = 20 * np.log10(1 / (2 * np.cos(np.radians(30))))                   # -4.771 dB at -150 deg
TOP = 20 * np.log10(2.5 / 1.5)                                            # 4.437 dB
BOTTOM = 20 * np.log10(2.5 / 3.5)                                         # the lower crossing, -2.92 dB


def test_independent_truths_are_what_the_exercise_means():
    # the contour at -150 deg: a point of the line Re L = -1/2 with |T| = 1
    L = 10 ** (UNITY / 20) * np.exp(1j * np.radians(-150))
    assert abs(L.real + 0.5) < 1e-12 and abs(abs(L / (1 + L)) - 1) < 1e-12
    for mag in (TOP, BOTTOM):
        L = -10 ** (mag / 20)
        assert abs(abs(L / (1 + L)) - 2.5) < 1e-12
    x = 10 ** (10 / 20)
    assert x / (x - 1) < 2.5                                              # Q6b: below


def test_q1_m_circle():
    accepts(ex02.m_circle, CENTRE, RADIUS)
    accepts(ex02.m_circle, np.float64(CENTRE), np.float32(RADIUS))
    hidden = (CENTRE, RADIUS)
    rejects(ex02.m_circle, -CENTRE, RADIUS, hidden=hidden, says="sign")             # sign of the centre
    rejects(ex02.m_circle, -M1 / (M1 ** 2 - 1), M1 ** 2 / (M1 ** 2 - 1), hidden=hidden)  # centre and radius swapped
    rejects(ex02.m_circle, -1.2 ** 2 / (1.2 ** 2 - 1), 1.2 / (1.2 ** 2 - 1), hidden=hidden)  # the chapter's M = 1.2
    rejects(ex02.m_circle, -4 / 3, 2 / 3, hidden=hidden)                              # the chapter's M = 2
    rejects(ex02.m_circle, CENTRE * 1.005, RADIUS, hidden=hidden)                     # 5 tolerances off
    rejects(ex02.m_circle, CENTRE, RADIUS ** 2, hidden=hidden)                        # radius squared
    rejects(ex02.m_circle, "-1.8", RADIUS, hidden=hidden)


def test_q2_margins():
    accepts(ex02.margins, GM_13, PM_13)
    accepts(ex02.margins, float(round(GM_13, 3)), float(round(PM_13, 2)))
    hidden = (GM_13, PM_13)
    rejects(ex02.margins, 20 * np.log10(1 + 1 / 1.2), 2 * np.degrees(np.arcsin(1 / 2.4)), hidden=hidden)  # M = 1.2
    rejects(ex02.margins, 1 + 1 / 1.3, PM_13, hidden=hidden, says="linear")          # gain margin not in dB
    rejects(ex02.margins, GM_13, np.radians(PM_13), hidden=hidden, says="radians")
    rejects(ex02.margins, 10 * np.log10(1 + 1 / 1.3), PM_13, hidden=hidden, says="10·log10")
    rejects(ex02.margins, -GM_13, PM_13, hidden=hidden, says="sign")
    rejects(ex02.margins, GM_13, np.degrees(np.arcsin(1 / 2.6)), hidden=hidden)      # half the angle
    rejects(ex02.margins, GM_13 + 0.06, PM_13, hidden=hidden)                         # 3 tolerances off


def test_q3_peak():
    accepts(ex02.peak, MP, WP)
    accepts(ex02.peak, float(MP), np.array(WP))
    hidden = (MP, WP)
    rejects(ex02.peak, 20 * np.log10(MP), WP, hidden=hidden, says="dB")               # Mp in dB
    rejects(ex02.peak, MP, WP / (2 * np.pi), hidden=hidden, says="Hz")
    rejects(ex02.peak, 1.3603, 0.8055, hidden=hidden)                                  # the chapter's L1
    rejects(ex02.peak, MP, np.sqrt(2), hidden=hidden)                                  # the -180 deg frequency
    rejects(ex02.peak, _T(1).max(), W[_T(1).argmax()], hidden=hidden)                  # k = 1, not 2
    rejects(ex02.peak, MP * 1.02, WP, hidden=hidden)                                   # 4 tolerances high


def test_q4_gain_for_peak():
    accepts(ex02.gain_for_peak, K13)
    accepts(ex02.gain_for_peak, np.float64(round(K13, 3)))
    hidden = (K13,)
    rejects(ex02.gain_for_peak, 6.0, hidden=hidden)                                    # the stability limit
    rejects(ex02.gain_for_peak, brentq(lambda k: _T(k).max() - 1.2, 0.5, 5.5), hidden=hidden)  # Mp = 1.2
    rejects(ex02.gain_for_peak, 20 * np.log10(K13), hidden=hidden)                     # k in dB
    rejects(ex02.gain_for_peak, K13 * 1.03, hidden=hidden, says="high")                # 3 tolerances high
    rejects(ex02.gain_for_peak, K13 * 0.97, hidden=hidden, says="low")


def test_q5_unity_contour():
    accepts(ex02.unity_contour, UNITY)
    accepts(ex02.unity_contour, np.float32(UNITY))
    hidden = (UNITY,)
    rejects(ex02.unity_contour, -UNITY, hidden=hidden, says="sign")
    rejects(ex02.unity_contour, 10 ** (UNITY / 20), hidden=hidden, says="linear")
    rejects(ex02.unity_contour, UNITY / 2, hidden=hidden, says="10·log10")
    rejects(ex02.unity_contour, 20 * np.log10(0.5), hidden=hidden)                     # forgot the cosine
    rejects(ex02.unity_contour, 20 * np.log10(1 / (2 * np.cos(np.radians(45)))), hidden=hidden)  # at -135 deg
    rejects(ex02.unity_contour, 20 * np.log10(1 / (2 * np.sin(np.radians(30)))), hidden=hidden)  # sin for cos
    rejects(ex02.unity_contour, UNITY + 0.06, hidden=hidden)
    rejects(ex02.unity_contour, [-270, -90], hidden=hidden)                            # the old question's answer


def test_q6_top_of_contour():
    accepts(ex02.top_of_contour, TOP)
    accepts(ex02.top_of_contour, float(np.round(TOP, 3)))
    hidden = (TOP,)
    rejects(ex02.top_of_contour, BOTTOM, hidden=hidden)                                # the lower crossing
    rejects(ex02.top_of_contour, 10 ** (TOP / 20), hidden=hidden, says="linear")
    rejects(ex02.top_of_contour, TOP / 2, hidden=hidden, says="10·log10")
    rejects(ex02.top_of_contour, 20 * np.log10(2), hidden=hidden)                     # M = 2's top (the old question)
    rejects(ex02.top_of_contour, 20 * np.log10(2.5), hidden=hidden)                   # 20 log M
    rejects(ex02.top_of_contour, -TOP, hidden=hidden, says="sign")
    rejects(ex02.top_of_contour, TOP + 0.05, hidden=hidden)


def test_q6b_above_top():
    accepts(ex02.above_top, "below")
    accepts(ex02.above_top, "  Below ")
    rejects(ex02.above_top, "above", hidden=("below",))
    rejects(ex02.above_top, "equal", hidden=("below",))
    rejects(ex02.above_top, "cannot tell", hidden=("below",))
    r = rejects(ex02.above_top, "lower")                                               # not an option: lists them
    assert "'below'" in r.message and "expected one of" in r.message
    rejects(ex02.above_top, 1.46)


@pytest.mark.parametrize("q", ex02.QUESTIONS, ids=lambda f: f.__name__)
def test_every_question_answers_a_non_number(q):
    import inspect

    n = len(inspect.signature(q).parameters)
    assert not q(*([None] * n))


def test_q3b_peak_reading():
    accepts(ex02.peak_reading, "a")
    accepts(ex02.peak_reading, "A ")
    rejects(ex02.peak_reading, "b")
    rejects(ex02.peak_reading, "c")
    rejects(ex02.peak_reading, "d")
    rejects(ex02.peak_reading, "tangent")                                              # not an option


@pytest.mark.parametrize("check, args, i, tol, kind", [
    (ex02.m_circle, (CENTRE, RADIUS), 0, 1e-3, "rel"),
    (ex02.m_circle, (CENTRE, RADIUS), 1, 1e-3, "rel"),
    (ex02.margins, (GM_13, PM_13), 0, 0.02, "abs"),
    (ex02.margins, (GM_13, PM_13), 1, 0.05, "abs"),
    (ex02.peak, (MP, WP), 0, 0.005, "rel"),
    (ex02.peak, (MP, WP), 1, 0.01, "rel"),
    (ex02.gain_for_peak, (K13,), 0, 0.01, "rel"),
    (ex02.unity_contour, (UNITY,), 0, 0.02, "abs"),
    (ex02.top_of_contour, (TOP,), 0, 0.02, "abs"),
], ids=lambda v: getattr(v, "__name__", None))
def test_the_edge_of_each_tolerance(check, args, i, tol, kind):
    """0.8 of the tolerance passes on either side, 1.2 of it fails: the window is where the docstring says."""
    tolerance_edges(check, args, i, tol, kind)
