"""Fixed-structure PID design (Zolotas & Halikias; thesis §5.4): the running example's plant with a
tighter tracking corridor at six frequencies.

P(s) = k·a/(s(s + a)), k, a ∈ [1, 10]; robust margin |T| ≤ 1.2 at every frequency; tracking spread
within T_L = 8400/((s+3)(s+4)(s+10)(s+70)) and T_U = 0.6584(s+30)/(s² + 4s + 19.752) at
ω = 0.5, 1, 2, 10, 30, 60 rad/s. Published PIDs: 7.03 + 3.89 s + 0.1/s (called optimal, k_d = 3.89)
and 12.1 + 3.53 s + 0.38/s (on the bound at 30 rad/s).
"""
import control
import numpy as np

from ..problem import Problem
from .horowitz import plant  # noqa: F401  (the same uncertain plant)

_s = control.tf("s")

#: Design frequencies (tracking and margin), rad/s.
frequencies = np.array([0.5, 1.0, 2.0, 10.0, 30.0, 60.0])
#: Robust margin, linear.
margin = 1.2
#: Tracking models B_U, B_L.
tracking_upper = 0.6584 * (_s + 30) / (_s ** 2 + 4 * _s + 19.752)
tracking_lower = 8400 / ((_s + 3) * (_s + 4) * (_s + 10) * (_s + 70))
#: Extra frequencies where the margin alone is imposed, rad/s (41 points, 0.1 … 1000).
margin_frequencies = np.geomspace(0.1, 1000.0, 41)

#: The problem: 16 points on every edge of the box, margin bounds also between the design frequencies.
problem = Problem(plant, frequencies, margin=margin, tracking=(tracking_upper, tracking_lower), n=16,
                  margin_frequencies=margin_frequencies)

#: Published PIDs as (k_p, k_i, k_d): the one called optimal, and a second one.
published_pid = (7.03, 0.1, 3.89)
published_pid_alt = (12.1, 0.38, 3.53)


def pid(kp, ki, kd) -> control.TransferFunction:
    """The ideal PID k_p + k_i/s + k_d s as (k_d s² + k_p s + k_i)/s."""
    return control.tf([kd, kp, ki], [1.0, 0.0])
