"""Chapter 12's family: the limits a delay, a right-half-plane zero and an unstable pole put on a design.

The rational part is the running example's shape on a smaller box, P(s) = k·a/(s(s + a)), k ∈ [1, 4],
a ∈ [1, 3], nominal k = a = 1. Specifications: robust margin |T| ≤ 1.3 at every frequency and
disturbance rejection |S| ≤ 2s/(s + ω_b) (|S| ≈ 2ω/ω_b below ω_b: feedback must act up to about ω_b),
at the design frequencies 0.1–10 rad/s. Each limit is one more factor:

* :func:`delayed`: times e^{−sτ} (a :class:`~qftedu.DelayPlant`, a fixed or an uncertain delay);
* :func:`rhp_zero`: times the all-pass (z − s)/(z + s), a zero at s = +z;
* :func:`unstable`: the integrator 1/s replaced by an unstable pole 1/(s − p).
"""
import control
import numpy as np

from ..problem import Problem
from ..uncertainty import DelayPlant, UncertainPlant

_s = control.tf("s")

#: The box of the rational part and its nominal.
RANGES = dict(k=(1.0, 4.0), a=(1.0, 3.0))
NOMINAL = dict(k=1.0, a=1.0)
#: Design frequencies, rad/s.
frequencies = np.array([0.1, 0.3, 1.0, 3.0, 10.0])
#: Robust margin, linear: |T| ≤ 1.3.
margin = 1.3
#: The disturbance-rejection bandwidth ω_b (rad/s) of the sensitivity weight 2s/(s + ω_b).
BANDWIDTH = 1.0


def sensitivity_weight(bandwidth: float = BANDWIDTH) -> control.TransferFunction:
    """W_S(s) = 2s/(s + ω_b): |S(jω)| ≤ |W_S(jω)|, linear; ω_b in rad/s."""
    return 2 * _s / (_s + bandwidth)


def delayed(tau) -> DelayPlant:
    """k·a/(s(s + a))·e^{−sτ}: ``tau`` a fixed delay (s) or a range (lo, hi) of an uncertain one."""
    if np.ndim(tau) == 0:
        return DelayPlant(lambda s, k, a: k * a / (s * (s + a)), float(tau), nominal=NOMINAL, **RANGES)
    lo, hi = tau
    return DelayPlant(lambda s, k, a: k * a / (s * (s + a)), "tau", nominal=dict(NOMINAL, tau=lo), tau=(lo, hi),
                      **RANGES)


def rhp_zero(z: float) -> UncertainPlant:
    """k·a/(s(s + a))·(z − s)/(z + s): a right-half-plane zero at s = +z (rad/s), unit DC gain factor."""
    return UncertainPlant(lambda s, k, a: k * a * (z - s) / (s * (s + a) * (z + s)), nominal=NOMINAL, **RANGES)


def unstable(p: float) -> UncertainPlant:
    """k·a/((s − p)(s + a)): an unstable pole at s = +p (rad/s) instead of the integrator."""
    return UncertainPlant(lambda s, k, a: k * a / ((s - p) * (s + a)), nominal=NOMINAL, **RANGES)


def problem(plant, bandwidth: float = BANDWIDTH, **options) -> Problem:
    """The chapter's specifications on ``plant``: margin 1.3 and |S| ≤ 2s/(s + ω_b)."""
    return Problem(plant, frequencies, margin=margin, sensitivity=sensitivity_weight(bandwidth), **options)


#: ``qftedu.design(problem(delayed(0.0)), lp=False)``: a PDD2 with its roll-off at 6.16 rad/s,
#: validated on 325 plants (margin −0.020 dB, sensitivity −0.023 dB).
controller = control.tf([0.022592820111477983, 0.4080362829156746, 0.5030975895240836],
                 [0.004276274080232547, 0.07903721155930107, 0.4869410998035627, 1.0])

#: Designs by ``qftedu.design(problem(plant), lp=False)`` (60–140 s each on the course's machine, so
#: stored), by the limit's size: {τ (s) or z or p (rad/s): (the design's method, K)}. Chapter 12
#: validates each one again.
delay_designs = {
    0.0: ("PDD2, roll-off at 6.16 rad/s", controller),
    0.1: ("PDD2, roll-off pair at 8.24 rad/s",
          control.tf([0.028568871516747786, 0.2797606839636007, 0.5456807870740947],
              [0.00178998561472776, 0.02948467575538957, 0.24283605891790275, 1.0])),
    0.2: ("PDD2, roll-off pair at 14.7 rad/s",
          control.tf([0.02349932923598302, 0.27889599899848383, 0.5422198220371661],
              [0.00031639485655544626, 0.009286447450918733, 0.1362824086294246, 1.0])),
}
rhp_zero_designs = {
    10.0: ("PDD2, roll-off pair at 14.7 rad/s",
           control.tf([0.01826048112741636, 0.2819909704021014, 0.5378411689965765],
               [0.00031639485655544626, 0.009286447450918733, 0.1362824086294246, 1.0])),
}
unstable_designs = {
    0.5: ("PID, roll-off at 59.2 rad/s",
          control.tf([2.111975022729135, 3.190282345006902, 0.2517468416985882],
              [0.00028559184069000407, 0.03379892546753545, 1.0, 0.0])),
    2.0: ("PDD2·1/s, roll-off at 256 rad/s",
          control.tf([8.674843335621166, 11.382341116883484, 1.0032064804963277],
              [1.5244369870226111e-05, 0.007808807814314836, 1.0, 0.0])),
}
#: With a noise spec |K S| ≤ W_u (linear) besides the others, at τ = 0.2 s: {W_u: (method, K)}
#: (``qftedu.design(Problem(delayed(0.2), frequencies, margin, sensitivity_weight(), control_effort=W_u),
#: lp=False)``; with W_u = 2 it finds none).
effort_designs = {
    4.0: ("PDD2, roll-off at 14.7 rad/s",
          control.tf([0.04252572073030245, 0.3133665937285812, 0.5454303118190033],
              [0.0003163948565554462, 0.013929671176378097, 0.20442361294413688, 1.0])),
}
