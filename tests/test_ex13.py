"""Wrong-answer tests for exercise 13's self-checks (qftedu.check.ex13): each question is fed plausible
wrong answers, which must fail without revealing the expected value, and the right answer. The expected
values are computed here without the package's sampled-data code where a closed form or a brute force
exists (step invariance, tan, the roots in z, a direct evaluation at e^{jωT})."""
import control
import numpy as np
import pytest
from scipy.linalg import expm

from qftedu import sampled
from qftedu.analysis import samples
from qftedu.cases import horowitz
from qftedu.check import ex13
from wrong_answers import accepts, rejects, tolerance_edges

s = control.tf("s")


def _zoh_by_hand(T):
    """2/(s(s + 2)) behind a hold, from its partial fractions: P/s = 1/s² − 0.5/s + 0.5/(s + 2), so
    Z{P/s} = Tz/(z − 1)² − 0.5 z/(z − 1) + 0.5 z/(z − e^{−2T}), times (z − 1)/z."""
    a = np.exp(-2 * T)
    num = np.polyadd(np.polyadd(T * np.polymul([1, -a], [1.0]), -0.5 * np.polymul([1, -1], [1, -a])),
                     0.5 * np.polymul([1, -1], [1, -1]))
    return control.tf(num, np.polymul([1, -1], [1, -a]), T)


PZ1 = _zoh_by_hand(0.1)
LAG2 = -np.degrees(20 * 0.01 * 1.5)                     # exact for 1/s²: −ωT(d + 1/2)
NU3 = 2 / 0.01 * np.tan(150 * 0.01 / 2)
ZERO4 = 2 / 0.01


def _k_max5():
    Pz = sampled.zoh(1 / (s * (s + 1)), 0.5, delay=1)
    lo, hi = 0.01, 100.0

    def stable(k):
        L = k * Pz
        return bool(np.all(np.abs(np.roots(np.polyadd(L.num[0][0], L.den[0][0]))) < 1))
    assert stable(lo) and not stable(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


K5 = _k_max5()


def _excess6():
    """Worst |T| over the validation's plants, directly in z, on 600 real frequencies up to 0.999 π/T."""
    T = ex13.T6
    sp = sampled.SampledPlant(horowitz.plant, T, delay=1)
    omega = np.geomspace(0.01, 0.999 * np.pi / T, 600)
    z = np.exp(1j * omega * T)
    Kz = sampled.controller(horowitz.controller, T)
    Kv = np.polyval(Kz.num[0][0], z) / np.polyval(Kz.den[0][0], z)
    params = samples(horowitz.plant, 100)
    worst = -np.inf
    for j in range(len(params["k"])):
        Pz = sp.discrete(k=params["k"][j], a=params["a"][j])
        L = Kv * np.polyval(Pz.num[0][0], z) / np.polyval(Pz.den[0][0], z)
        worst = max(worst, float(np.max(20 * np.log10(np.abs(L / (1 + L))))))
    return worst - 20 * np.log10(1.2)


def test_independent_truths():
    k = np.arange(30)
    y = control.forced_response(PZ1, T=k * 0.1, U=np.ones(30)).outputs
    A = np.array([[0.0, 1.0], [0.0, -2.0]])
    M = expm(np.block([[A, np.array([[0.0], [2.0]])], [np.zeros((1, 3))]]) * 0.1)
    x, ref = np.r_[0.0, 0.0, 1.0], []
    for _ in range(30):
        ref.append(x[0])
        x = M @ x
    assert np.allclose(y, ref, atol=1e-12)
    assert 1.45 < K5 < 1.55
    assert abs(NU3 - 186.319) < 1e-3


def test_q1_zoh_equivalent():
    accepts(ex13.zoh_equivalent, PZ1)
    accepts(ex13.zoh_equivalent, control.sample_system(2 / (s * (s + 2)), 0.1, "zoh"))
    rejects(ex13.zoh_equivalent, control.sample_system(2 / (s * (s + 2)), 0.1, "tustin"), says="Tustin")
    z = control.tf([1, 0], [1], 0.1)
    rejects(ex13.zoh_equivalent, PZ1 * z / (z - 1), says="(1 − z⁻¹)")
    rejects(ex13.zoh_equivalent, PZ1 / z, says="delay")
    rejects(ex13.zoh_equivalent, 2 / (s * (s + 2)), says="continuous")
    rejects(ex13.zoh_equivalent, control.sample_system(2 / (s * (s + 2)), 0.05, "zoh"), says="sampling period")
    rejects(ex13.zoh_equivalent, control.sample_system(2 / (s * (s + 2)), 0.1, "matched"))
    rejects(ex13.zoh_equivalent, 0.5)


def test_q2_lag():
    accepts(ex13.hold_and_delay_lag, LAG2)
    hidden = (LAG2,)
    rejects(ex13.hold_and_delay_lag, -LAG2, hidden=hidden)                       # the sign
    rejects(ex13.hold_and_delay_lag, np.radians(LAG2), hidden=hidden)            # radians
    rejects(ex13.hold_and_delay_lag, -np.degrees(20 * 0.01), hidden=hidden)      # the delay alone
    rejects(ex13.hold_and_delay_lag, -np.degrees(20 * 0.01 / 2), hidden=hidden)  # the hold alone
    tolerance_edges(ex13.hold_and_delay_lag, (LAG2,), 0, 0.05, "abs")


def test_q3_w_frequency():
    accepts(ex13.w_plane_frequency, NU3)
    hidden = (NU3,)
    rejects(ex13.w_plane_frequency, 150.0, hidden=hidden)                                # ν = ω
    rejects(ex13.w_plane_frequency, 2 / 0.01 * np.arctan(150 * 0.01 / 2), hidden=hidden)  # the inverse map
    rejects(ex13.w_plane_frequency, 2 / 0.01 * np.tan(150 * 0.01), hidden=hidden)        # tan(ωT)
    rejects(ex13.w_plane_frequency, NU3 / (2 * np.pi), hidden=hidden)                    # Hz
    tolerance_edges(ex13.w_plane_frequency, (NU3,), 0, 0.001, "rel")


def test_q4_w_zero():
    accepts(ex13.w_plane_zero, ZERO4)
    hidden = (ZERO4,)
    rejects(ex13.w_plane_zero, -ZERO4, hidden=hidden)          # the left half-plane
    rejects(ex13.w_plane_zero, 1 / 0.01, hidden=hidden)        # 1/T
    rejects(ex13.w_plane_zero, 0.01 / 2, hidden=hidden)        # T/2
    rejects(ex13.w_plane_zero, np.pi / 0.01, hidden=hidden)    # the Nyquist frequency


def test_q5_largest_gain():
    accepts(ex13.largest_gain, K5)
    hidden = (K5,)
    Pz0 = sampled.zoh(1 / (s * (s + 1)), 0.5, delay=0)        # the delay forgotten: a larger gain
    rejects(ex13.largest_gain, 2 * K5, hidden=hidden)
    rejects(ex13.largest_gain, 20 * np.log10(K5), hidden=hidden)
    rejects(ex13.largest_gain, 1 / K5, hidden=hidden)
    lo, hi = 0.01, 100.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        L = mid * Pz0
        ok = np.all(np.abs(np.roots(np.polyadd(L.num[0][0], L.den[0][0]))) < 1)
        lo, hi = (mid, hi) if ok else (lo, mid)
    rejects(ex13.largest_gain, lo, hidden=hidden)
    tolerance_edges(ex13.largest_gain, (K5,), 0, 0.005, "rel")


@pytest.fixture(scope="module")
def excess6():
    return _excess6()


def test_q6_emulated_margin(excess6):
    accepts(ex13.emulated_margin, excess6)
    hidden = (excess6,)
    rejects(ex13.emulated_margin, -excess6, hidden=hidden)                # the sign
    rejects(ex13.emulated_margin, 0.0, hidden=hidden)                     # the continuous design's margin
    rejects(ex13.emulated_margin, 10 ** (excess6 / 20), hidden=hidden)    # linear
    rejects(ex13.emulated_margin, excess6 + 20 * np.log10(1.2), hidden=hidden)   # |T| itself, not the excess
    tolerance_edges(ex13.emulated_margin, (excess6,), 0, 0.05, "abs")
