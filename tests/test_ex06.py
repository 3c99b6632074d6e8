"""The self-checks of exercises/06-manual-loop-shaping.ipynb: right answers pass, wrong ones fail with a
hint and without the expected value; expected values checked against independent evaluation."""
import numpy as np

from qftedu.cases import horowitz
from qftedu.check import ex06
from qftedu.shaping import gain, real_pole, real_zero
from qftedu.systems import closed_loop_poles


def _hides(result, *values):
    for v in values:
        for digits in (2, 3):
            assert f"{v:.{digits}f}" not in result.message


def test_lead_network():
    phi = np.radians(50)
    alpha = (1 + np.sin(phi)) / (1 - np.sin(phi))
    z, p = 3 / np.sqrt(alpha), 3 * np.sqrt(alpha)
    assert ex06.lead_network(alpha, z, p)
    r = ex06.lead_network(alpha, 3 / alpha, 3 * alpha)  # corners without the square root
    assert not r and "z" in r.message and "Hint" in r.message
    _hides(r, z, p)
    assert not ex06.lead_network("7.5", z, p)


def test_gain_lacking_against_direct_evaluation():
    lacks = ex06._lacking()
    assert lacks > 0 and ex06.gain_lacking(lacks)
    assert not ex06.gain_lacking(-lacks)
    tpl = horowitz.problem.template
    i = 3  # 2 rad/s
    from qftedu import specs
    delta = specs.allowed_spread_db(horowitz.tracking_upper, horowitz.tracking_lower, [2.0])[0]
    for g, ok in ((lacks + 0.06, True), (lacks - 0.06, False)):
        K = [gain(2 * 10 ** (g / 20)), real_zero(3.5), real_pole(800), real_pole(800)]
        L = ex06.loop(K, [2.0])[0] * tpl.points[i] / tpl.nominal_values[i]
        T = np.abs(L / (1 + L))
        spread = 20 * np.log10(T.max()) - 20 * np.log10(T.min())
        assert (T.max() <= 1.2 and spread <= delta) == ok
    _hides(ex06.gain_lacking(lacks + 1), lacks)


def test_high_frequency():
    assert ex06.high_frequency(1, 3462219, 20 * np.log10(abs(ex06.GA(1000j))))
    assert abs(20 * np.log10(abs(ex06.GA(1000j))) - 20 * np.log10(3462219 * abs(1000j + 3.85) / (abs(1000j + 931.27) * abs(1000j + 946.83)))) < 1e-9
    r = ex06.high_frequency(2, 3462219, 65.3)
    assert not r and "pole excess" in r.message
    assert not ex06.high_frequency(1, 15.1, 65.3)


def test_design():
    good = [gain(11.25), real_zero(3.5), real_pole(800), real_pole(800)]
    assert ex06.design(good)
    r = ex06.design([gain(11.25)])
    assert not r and "2, 5, 10" in r.message
    assert not ex06.design([gain(-11.25), real_zero(3.5)])
    assert not ex06.design("K") and not ex06.design([1, 2])
    # independent check of the accepted design: closed-loop roots of the corner plants
    from qftedu.shaping import controller
    for k in (1, 10):
        for a in (1, 10):
            assert closed_loop_poles(controller(good) * horowitz.plant.tf(k=k, a=a)).real.max() < 0


def test_gain_window():
    lo, hi = ex06._gain_window()
    assert 10.5 < lo < 11.2 < 11.25 < hi < 12.0
    assert ex06.all_met([gain(lo)] + ex06.SHAPE) and not ex06.all_met([gain(lo * 0.99)] + ex06.SHAPE)
    assert not ex06.all_met([gain(hi * 1.01)] + ex06.SHAPE)
    assert ex06.gain_window(lo, hi)
    r = ex06.gain_window(lo, 14.0)
    assert not r and "k_max" in r.message and "k_min" not in r.message
    _hides(r, hi)


def test_trap():
    K5 = complex(ex06.shaping.controller(ex06.TRAP)(5j))
    T = [abs(K5 * k * a / (5j * (5j + a)) / (1 + K5 * k * a / (5j * (5j + a))))
         for k in np.linspace(1, 10, 40) for a in np.linspace(1, 10, 40)]
    T4 = [abs(K5 * k * a / (5j * (5j + a)) / (1 + K5 * k * a / (5j * (5j + a))))
          for k in (1, 4, 7, 10) for a in (1, 4, 7, 10)]
    assert max(T) > 1.2 > max(T4)
    assert ex06.trap(max(T4), max(T))
    assert not ex06.trap(max(T), max(T4))
