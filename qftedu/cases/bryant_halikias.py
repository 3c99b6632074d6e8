"""LP loop shaping (Bryant & Halikias 1995, over Horowitz & Sidi 1972; thesis §5.3): the running
example's plant with a tracking corridor at 23 frequencies.

P(s) = k·a/(s(s + a)), k, a ∈ [1, 10]; the tracking spread of |T| within that of
B_L = 1/(s + 1)² and B_U = 1.5/(s + 1.5) at 23 log-spaced frequencies from 0.01 to 428.1 rad/s; a
robust margin |T| ≤ 1.2 (the course's usual one: the source gives no figure for it) at the same
frequencies and, through the U-contour, above them. Published LP controller:
C(s) = 13721(s + 1.21)(s + 1)/((s + 0.599)(s² + 150s + 150²)), high-frequency gain 13721.
"""
import control
import numpy as np

from ..problem import Problem
from .horowitz import plant  # noqa: F401  (the same uncertain plant)

_s = control.tf("s")

#: The 23 bound frequencies, rad/s.
frequencies = np.geomspace(0.01, 428.1, 23)
#: Robust margin (linear).
margin = 1.2
#: Tracking models B_U, B_L: the allowed spread of |T| is 20 log|B_U/B_L| dB.
tracking_upper = 1.5 / (_s + 1.5)
tracking_lower = 1 / (_s + 1) ** 2
#: Extra frequencies where the margin alone is imposed, rad/s (between and beyond the 23).
margin_frequencies = np.geomspace(0.05, 2000.0, 41)
#: The problem (16 points on every edge of the box).
problem = Problem(plant, frequencies, margin=margin, tracking=(tracking_upper, tracking_lower), n=16,
                  margin_frequencies=margin_frequencies)
#: The published LP controller and its high-frequency gain (K(s) ≈ 13721/s).
published_controller = 13721 * (_s + 1.21) * (_s + 1) / ((_s + 0.599) * (_s ** 2 + 150 * _s + 150 ** 2))
published_high_frequency_gain = 13721.0
