"""The self-checks of exercises/10-hydraulic-actuator.ipynb: right answers pass, wrong ones fail with a hint and
without the expected value; expected values against independent computation (closed-loop-free: the plant's own
poles, python-control's DC gain, random draws, a bisection on the margin)."""
import control
import numpy as np

from qftedu.cases import hydraulic_actuator as ha
from qftedu.check import ex10


def _hides(result, *values):
    for v in values:
        for digits in (2, 3):
            assert f"{v:.{digits}f}" not in result.message


def test_natural_frequency_against_the_plant_poles():
    r = np.roots(np.ravel(ha.plant.tf().den[0][0]))
    wr = float(np.abs(r[np.argmax(r.imag)]))       # the damped resonance: within 1 % of √((k_e + k_h)/m)
    assert ex10.natural_frequency(wr)
    bad = ex10.natural_frequency(wr * 1.1)
    assert not bad and "Hint" in bad.message
    _hides(bad, wr)
    assert not ex10.natural_frequency(wr / (2 * np.pi))        # Hz instead of rad/s


def test_dc_gain_against_python_control():
    g = float(control.dcgain(ha.plant.tf()))
    assert ex10.dc_gain(g)
    bad = ex10.dc_gain(g / ha.CONSTANTS["Kv"])
    assert not bad and "Hint" in bad.message
    assert "number" in ex10.dc_gain("big").message


def test_gain_spread_against_random_draws():
    m = 20 * np.log10(np.abs(ha.plant.template([50.0], "vertices").points[0]))
    sp = m.max() - m.min()
    rnd = 20 * np.log10(np.abs(ha.plant.template([50.0], "random", n=2000).points[0]))
    assert rnd.max() - rnd.min() <= sp + 0.01          # the extremes of the gain are at vertices
    assert ex10.gain_spread(sp)
    bad = ex10.gain_spread(sp - 3)
    assert not bad and "Hint" in bad.message
    _hides(bad, sp)


def test_margin_and_largest_gain_by_direct_evaluation():
    W = ex10.MARGIN_GRID
    P = np.stack([ha.plant.tf(**{k: float(v[j]) for k, v in ha.plant.vertices().items()}) (1j * W)
                  for j in range(0, 1024, 97)], axis=1)          # a few vertices, through python-control
    L = (3e-3 / (1 + 1j * W / 100))[:, None] * P
    assert np.abs(L / (1 + L)).max() <= ex10._peak(3e-3, 100.0) + 1e-9
    pk = ex10._peak(3e-3, 100.0)
    assert ex10.margin_met(pk <= 1.2, pk)
    bad = ex10.margin_met(not (pk <= 1.2), pk)
    assert not bad and "Hint" in bad.message
    # the largest gain: bisection here, independent of the check's own logic
    lo, hi = 1e-3, 1e-2
    for _ in range(25):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if ex10._peak(mid, 100.0) <= 1.2 else (lo, mid)
    assert ex10.largest_gain(lo) and ex10.largest_gain(0.995 * lo)
    too_small, too_big = ex10.largest_gain(0.5 * lo), ex10.largest_gain(1.1 * lo)
    assert not too_small and "raise" in too_small.message
    assert not too_big and "lower" in too_big.message
    _hides(too_small, lo * 1e3)
    assert not ex10.largest_gain(-1.0)
