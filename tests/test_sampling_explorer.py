"""The sampling explorer (chapter 13) in plain pytest: its loops, verdicts and readout against a direct
evaluation of K(z)P(z) at e^{jωT}, the closed-loop roots in z and the discrete closed loop in state space."""
import control
import numpy as np
import pytest

from qftedu import sampled
from qftedu.analysis import samples
from qftedu.cases import horowitz
from qftedu.widgets import SamplingExplorer


@pytest.fixture(scope="module")
def explorer():
    return SamplingExplorer(T_ms=1.0)


def _direct(T, d, params):
    """Worst |T| excess (dB) on 300 real frequencies up to 0.999 π/T and the unstable count, in z."""
    sp = sampled.SampledPlant(horowitz.plant, T, delay=d)
    Kz = sampled.controller(horowitz.controller, T)
    omega = np.geomspace(horowitz.frequencies.min() / 10, 0.999 * np.pi / T, 300)
    z = np.exp(1j * omega * T)
    Kv = np.polyval(Kz.num[0][0], z) / np.polyval(Kz.den[0][0], z)
    worst, unstable = -np.inf, 0
    for j in range(len(params["k"])):
        Pz = sp.discrete(k=float(params["k"][j]), a=float(params["a"][j]))
        L = Kv * np.polyval(Pz.num[0][0], z) / np.polyval(Pz.den[0][0], z)
        worst = max(worst, float(np.max(20 * np.log10(np.abs(L / (1 + L))))))
        Lz = Kz * Pz
        unstable += bool(np.any(np.abs(np.roots(np.polyadd(Lz.num[0][0], Lz.den[0][0]))) > 1))
    return worst - 20 * np.log10(1.2), unstable


@pytest.mark.parametrize("T_ms, d", [(1.0, 1), (0.25, 1), (10.0, 1), (2.0, 0), (2.0, 2)])
def test_verdicts_match_a_direct_evaluation_in_z(explorer, T_ms, d):
    explorer.delay.value = d
    explorer.period.value = T_ms
    T = explorer.T
    assert T == pytest.approx(T_ms * 1e-3, rel=0.03)         # (the slider's step rounds T)
    worst, unstable = _direct(T, d, samples(horowitz.plant, 20))
    assert explorer.margin_excess_db == pytest.approx(worst, abs=1e-6 * max(1.0, abs(worst)))
    assert explorer.unstable == unstable
    text = explorer.readout.value
    assert f"missed by {worst:.2f} dB" in text
    assert ("every closed loop stable" in text) == (unstable == 0)
    assert f"{np.pi / T:.0f} rad/s" in text


def test_loops_are_the_vertex_loops_at_e_jwt(explorer):
    explorer.delay.value = 1
    explorer.period.value = 0.5
    T = explorer.T
    Kz = sampled.controller(horowitz.controller, T)
    sp = sampled.SampledPlant(horowitz.plant, T, delay=1)
    v = horowitz.plant.vertices()
    omega = np.geomspace(horowitz.frequencies.min() / 10, 0.999 * np.pi / T, 500)
    z = np.exp(1j * omega * T)
    for j, line in enumerate(explorer.loop_lines):
        Pz = sp.discrete(k=float(v["k"][j]), a=float(v["a"][j]))
        L = np.polyval(Kz.num[0][0], z) / np.polyval(Kz.den[0][0], z) * np.polyval(Pz.num[0][0], z) / np.polyval(Pz.den[0][0], z)
        ph, mag = line.get_data()
        assert np.allclose(mag, 20 * np.log10(np.abs(L)), atol=1e-6)
        assert np.allclose(np.exp(1j * np.radians(ph)), L / np.abs(L), atol=1e-6)


def test_step_lines_are_the_discrete_closed_loop_at_the_samples(explorer):
    explorer.delay.value = 1
    explorer.period.value = 1.0
    T = explorer.T
    Kz, Fz = sampled.controller(horowitz.controller, T), sampled.controller(horowitz.prefilter, T)
    v = horowitz.plant.vertices()
    for j, line in enumerate(explorer.step_lines):
        G = horowitz.plant.tf(k=float(v["k"][j]), a=float(v["a"][j]))
        t, y = line.get_data()
        ts = t[::4]
        cl = control.ss(Fz) * control.feedback(control.ss(Kz) * control.ss(sampled.zoh(G, T, 1)), 1)
        yd = control.forced_response(cl, T=np.arange(ts.size) * T, U=np.ones(ts.size)).outputs
        assert np.allclose(y[::4], yd, atol=1e-8)
        assert abs(y[-1] - 1) < 0.1                      # (the slowest plant still above 1 at 1.5 s)


def test_the_lag_readout_is_the_hold_and_delay_at_the_crossover(explorer):
    for d in (0, 1, 2):
        explorer.delay.value = d
        explorer.period.value = 1.0
        T = explorer.T
        sp = sampled.SampledPlant(horowitz.plant, T, delay=d)
        Kz = sampled.controller(horowitz.controller, T)
        omega = np.geomspace(horowitz.frequencies.min() / 10, 0.999 * np.pi / T, 500)
        z = np.exp(1j * omega * T)
        v = horowitz.plant.vertices()
        wc = 0.0
        for j in range(4):
            Pz = sp.discrete(k=float(v["k"][j]), a=float(v["a"][j]))
            m = np.abs(np.polyval(Kz.num[0][0], z) / np.polyval(Kz.den[0][0], z) * np.polyval(Pz.num[0][0], z)
                       / np.polyval(Pz.den[0][0], z))
            above = np.flatnonzero(m >= 1)
            wc = max(wc, omega[above[-1]])
        assert explorer.lag_deg == pytest.approx(np.degrees(wc * T * (d + 0.5)), rel=1e-9)
        assert f"{explorer.lag_deg:.1f}°" in explorer.readout.value
