"""The ACC benchmark (Wie & Bernstein, ACC 1990) as the Terasoft QFT toolbox poses it in its demo
``qftex5`` (Chait): two unit masses joined by an uncertain spring, force on the first, position of
the second measured (non-collocated).

P(s) = k/(m₁s²(m₂s² + (1 + m₂/m₁)k)) = k/(s²(s² + 2k)),  m₁ = m₂ = 1,  k ∈ [0.5, 2]:
a double integrator and an undamped resonance at √(2k) ∈ [1, 2] rad/s on the jω axis. Near the
resonance the template is not one connected set (its plants pass through infinite gain and jump
180° in phase): bounds there are computed from the points of each piece.

The toolbox's specification is robust stability with a robust margin |L/(1+L)| ≤ 2.25, at the
frequencies 0.01, 0.1, 0.9, 0.99, 1.01, 1.5, 2.01, 20 rad/s; its 100 plants are k on a uniform grid.
The demo's controller G(s) = 0.032 (10s + 1)/(s²/0.5² + s/0.5 + 1).
"""
import control
import numpy as np

from ..problem import Problem
from ..uncertainty import UncertainPlant

__all__ = ["plant", "frequencies", "margin", "problem", "published_controller", "published_high_frequency_gain"]

_s = control.tf("s")

#: The uncertain plant; nominal k = 0.5 (the toolbox's first case).
plant = UncertainPlant(lambda s, k: k / (s ** 2 * (s ** 2 + 2 * k)), nominal=dict(k=0.5), k=(0.5, 2.0))
#: The toolbox's design frequencies, rad/s (three of them around the resonances).
frequencies = np.array([0.01, 0.1, 0.9, 0.99, 1.01, 1.5, 2.01, 20.0])
#: Robust margin |T| ≤ 2.25 (linear).
margin = 2.25
#: The problem: 100 plants, k on a uniform grid, as the toolbox.
problem = Problem(plant, frequencies, margin=margin, template_method="grid", n=100)
#: The demo's controller G(s) = 0.032 (10s + 1)/(4s² + 2s + 1).
published_controller = 0.032 * (10 * _s + 1) / (_s ** 2 / 0.25 + _s / 0.5 + 1)
#: Its high-frequency gain: G(s) ≈ k/s, k = 0.32/4.
published_high_frequency_gain = 0.32 / 4
