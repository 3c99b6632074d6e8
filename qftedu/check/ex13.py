"""Self-checks for exercises/13-sampled-data-qft.ipynb. Expected values come from the package; messages
never show them."""
import control
import numpy as np

from .. import sampled, stability, systems
from ..cases import horowitz
from . import _fail, _ok, db, degrees, relative

_s = control.tf("s")
PLANT = 2 / (_s * (_s + 2))          # Q1, sampled every T1 s without delay
T1 = 0.1
T2, W2 = 0.01, 20.0                  # Q2: the lag of a hold and one sample of delay at W2 rad/s
T3, W3 = 0.01, 150.0                 # Q3: the w-plane frequency of W3 rad/s
T4 = 0.01                            # Q4: the w-plane zeros of an integrator behind a hold, one sample late
LOOP5 = 1 / (_s * (_s + 1))          # Q5: its ZOH equivalent at T5 with one sample of delay, times k
T5 = 0.5
T6 = 0.5e-3                          # Q6: the course's continuous design run digitally


def _values(G, w, T):
    z = np.exp(1j * np.asarray(w) * T)
    return np.polyval(np.ravel(G.num[0][0]), z) / np.polyval(np.ravel(G.den[0][0]), z)


def zoh_equivalent(Pz):
    """Q1: the ZOH equivalent P(z) of 2/(s(s + 2)) sampled every 0.1 s (no delay), a discrete
    TransferFunction; compared on 50 frequencies up to the Nyquist frequency (relative 1e-4)."""
    name = "P(z)"
    if not isinstance(Pz, control.TransferFunction):
        return _fail(name, f"expected a control.TransferFunction, got {type(Pz).__name__}.")
    if Pz.ninputs != 1 or Pz.noutputs != 1:
        return _fail(name, "expected a SISO transfer function.")
    if Pz.dt in (0, None):
        return _fail(name, "this is a continuous-time transfer function.",
                     "give the sampling period: control.tf(num, den, T) or a discretisation of the plant.")
    if Pz.dt is True or not np.isclose(float(Pz.dt), T1, rtol=1e-9):
        return _fail(name, f"its sampling period is {Pz.dt}, not the one asked for.")
    w = np.linspace(0.02, 0.98, 50) * np.pi / T1
    want = _values(sampled.zoh(PLANT, T1), w, T1)
    with np.errstate(all="ignore"):          # an answer with a pole on the circle gives inf: no match
        got = _values(Pz, w, T1)
        z = np.exp(1j * w * T1)
        slips = (
            (np.abs(got / want - 1), None),
            (np.abs(_values(control.sample_system(PLANT, T1, "tustin"), w, T1) / got - 1),
             ("this is the Tustin (bilinear) discretisation, not the plant seen through a hold.",
              "a zero-order hold makes the step response match at the samples: method 'zoh'.")),
            (np.abs(got / (want * z / (z - 1)) - 1), ("the factor (1 − z⁻¹) of the hold is missing: this is Z{P(s)/s}.", None)),
            (np.abs(got / (want / z) - 1), ("this has a sample of delay the question does not ask for.", None)),
        )
    for err, why in slips:
        if np.all(err < 1e-4):
            return _ok(name) if why is None else _fail(name, *why)
    return _fail(name, "its frequency response is not the plant's seen through a zero-order hold.",
                 "P(z) = (1 − z⁻¹)·Z{P(s)/s}: its step response equals P's at every sampling instant.")


def hold_and_delay_lag(lag_deg):
    """Q2: the phase (degrees) that a ZOH and one sample of computational delay add to 1/s² at 20 rad/s
    with T = 0.01 s: arg of P(z)/P(jω) at z = e^{jωT} (negative: a lag); within 0.05°."""
    Pz = sampled.zoh(1 / _s ** 2, T2, delay=1)
    want = float(np.degrees(np.angle(_values(Pz, [W2], T2)[0] / (1 / (1j * W2) ** 2))))
    return degrees(lag_deg, want, "phase", 0.05, "a held signal is half a sample late on average; the delay adds "
                   "a whole sample: ωT(d + 1/2) radians.")


def w_plane_frequency(nu):
    """Q3: the w-plane frequency ν (rad/s) of ω = 150 rad/s at T = 0.01 s; within 0.1 %."""
    want = float(np.ravel(sampled.w_frequency(W3, T3))[0])
    return relative(nu, want, "ν", 0.001, "ν = (2/T)·tan(ωT/2): the unit circle's point e^{jωT} in w.")


def w_plane_zero(zero):
    """Q4: where (rad/s, a real number) the w-plane image of 1/s behind a ZOH, with one sample of
    delay, at T = 0.01 s has its zeros (a double zero); within 0.1 %."""
    Pw = systems.w_plane(sampled.zoh(1 / _s, T4, delay=1))
    zs = np.real(systems.poly_roots(Pw.num[0][0]))
    return relative(zero, float(np.mean(zs)), "zero", 0.001,
                    "each zero of P(z) at z = ∞ (one from the hold's relative degree, one from the delay) maps to the "
                    "point w where z = (1 + wT/2)/(1 − wT/2) is infinite.")


def _k_max():
    Lw = systems.w_plane(sampled.zoh(LOOP5, T5, delay=1))
    return float(10 ** (stability.gain_margins_db(Lw)[0] / 20))


def largest_gain(k_max):
    """Q5: the largest k for which k·P(z), P(z) the ZOH equivalent of 1/(s(s + 1)) at T = 0.5 s with one
    sample of delay, is closed-loop stable; within 0.5 %."""
    return relative(k_max, _k_max(), "k_max", 0.005,
                    "the crossing functions take the loop's w-plane image (systems.w_plane): read the gain margin there.")


def _emulated_excess():
    wp = sampled.w_problem(horowitz.problem, T6, delay=1)
    rep = sampled.validate(wp, sampled.controller(horowitz.controller, T6), sampled.controller(horowitz.prefilter, T6),
                           n_random=100)
    return rep.excess("margin |T|")


def emulated_margin(excess_db):
    """Q6: by how many dB (positive: missed) the course's continuous design, run digitally at T = 0.5 ms
    with one sample of delay, misses the margin |T| ≤ 1.2 (sampled.validate, 100 random plants);
    within 0.05 dB."""
    return db(excess_db, _emulated_excess(), "margin excess", 0.05,
              "pose the problem in the w-plane (sampled.w_problem), turn K and F into K(z), F(z) "
              "(sampled.controller) and validate them.")


QUESTIONS = (zoh_equivalent, hold_and_delay_lag, w_plane_frequency, w_plane_zero, largest_gain, emulated_margin)
