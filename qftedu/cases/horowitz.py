"""The course's running example: Horowitz's plant (D'Azzo & Houpis; QFT toolbox example 2).

P(s) = k·a/(s(s + a)), k ∈ [1, 10], a ∈ [1, 10], nominal k = a = 1. Specifications: robust margin
|L/(1+L)| ≤ 1.2 at every frequency; tracking T_L ≤ |F·L/(1+L)| ≤ T_U for ω ≤ 10 rad/s with
T_U(s) = 0.6584(s + 30)/(s² + 4s + 19.752) and T_L(s) = 120/((s + 3)(s + 4)(s + 10)).
"""
import control
import numpy as np

from .. import shaping
from ..problem import Problem
from ..uncertainty import UncertainPlant

_s = control.tf("s")

#: The uncertain plant.
plant = UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), nominal=dict(k=1.0, a=1.0),
                       k=(1.0, 10.0), a=(1.0, 10.0))
#: Design frequencies, rad/s.
frequencies = np.array([0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 100.0])
#: Robust margin, linear: |T| ≤ 1.2.
margin = 1.2
#: Tracking models B_U and B_L (DC gain 1 each).
tracking_upper = 0.6584 * (_s + 30) / (_s ** 2 + 4 * _s + 19.752)
tracking_lower = 120 / ((_s + 3) * (_s + 4) * (_s + 10))
#: Tracking is specified up to this frequency, rad/s.
tracking_max_frequency = 10.0


def template(method: str = "edges", n: int = 4):
    """The template at the design frequencies (default: n points on every edge of the box)."""
    return plant.template(frequencies, method, n=n)


#: The design problem: templates (16 points on every edge of the box: 4 points miss the worst
#: plant of some controllers at 5 rad/s, see chapter 06) and bounds, built on first use and cached.
problem = Problem(plant, frequencies, margin=margin, tracking=(tracking_upper, tracking_lower),
                  tracking_max_frequency=tracking_max_frequency, n=16)

#: The course's manual design (chapter 06): K(s) = 11.25 (1 + s/3.5)/(1 + s/800)², as shaping elements.
controller_elements = [shaping.gain(11.25), shaping.real_zero(3.5), shaping.real_pole(800.0), shaping.real_pole(800.0)]
#: The same controller as a TransferFunction.
controller = shaping.controller(controller_elements)
#: The course's prefilter, fitted into the allowed band with :func:`qftedu.prefilter.fit` (order 2)
#: and rounded: F(s) = 1/(s²/ω_f² + 2ζ_f s/ω_f + 1), ω_f = 5.582 rad/s, ζ_f = 1.105.
prefilter = 1 / (_s ** 2 / 5.582 ** 2 + 2 * 1.105 * _s / 5.582 + 1)
