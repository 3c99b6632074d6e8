"""The Terasoft QFT toolbox's example 1 (``qftex1``, Borghesani, Chait & Yaniv): its plant, cases and problem.

P(s) = k/((s + a)(s + b)), k ∈ [1, 10], a ∈ [1, 5], b ∈ [20, 30]. The toolbox builds its template
from 40 cases: 10 points along each of four edges of the box (k = 10, b = 20 and k = 1, b = 30 with
a from 1 to 5; a = 5, b = 30 and a = 1, b = 20 with k from 1 to 10), the nominal being its case 21:
k = 1, a = 5, b = 30. Its specifications include the robust margin |L/(1+L)| ≤ 1.2.

The course uses it for the sparse-template trap (chapter 05): at ω = 5 rad/s and −235° the margin
bound of the 40 cases allows |L0| = 2.1 dB (max|T| = 1.192 over them), but 1,600 cases on the same
edges give max|T| = 1.2208.
"""
import numpy as np

from ..uncertainty import UncertainPlant

__all__ = ["plant", "margin", "cases", "template"]

#: The uncertain plant, nominal k = 1, a = 5, b = 30 (the toolbox's case 21).
plant = UncertainPlant(lambda s, k, a, b: k / ((s + a) * (s + b)), nominal=dict(k=1.0, a=5.0, b=30.0),
                       k=(1.0, 10.0), a=(1.0, 5.0), b=(20.0, 30.0))
#: Robust margin, linear: |T| ≤ 1.2.
margin = 1.2


def cases(per_edge: int = 10) -> dict:
    """The toolbox's cases: ``per_edge`` points along each of its four box edges, in its order
    (``per_edge=10``: its 40 cases, nominal first here). Returns parameter arrays k, a, b."""
    t = np.linspace(0.0, 1.0, per_edge)
    a, k = 1.0 + 4.0 * t, 1.0 + 9.0 * t
    full = lambda v: np.full(per_edge, v)  # noqa: E731
    out = {"k": np.concatenate([full(10.0), full(1.0), k, k]),
           "a": np.concatenate([a, a, full(5.0), full(1.0)]),
           "b": np.concatenate([full(20.0), full(30.0), full(30.0), full(20.0)])}
    return plant._with_nominal(out)


def template(w, per_edge: int = 10):
    """The template of the toolbox's cases at frequencies ``w`` (rad/s), nominal in column 0; it
    records the plant, so bounds computed from it confirm their gaps on denser templates."""
    return plant._template(np.atleast_1d(np.asarray(w, dtype=float)), cases(per_edge))


# ---- the toolbox's whole problem (its demo ``qftex1``): a benchmark of qftedu.design ----
import control  # noqa: E402

from ..problem import Problem  # noqa: E402

__all__ += ["frequencies", "output_disturbance", "input_disturbance", "problem", "published_controller",
            "published_high_frequency_gain", "published_proper_controller"]

_s = control.tf("s")
#: The toolbox's design frequencies, rad/s.
frequencies = np.array([0.1, 5.0, 10.0, 100.0])
#: Output disturbance rejection |Y/D| = |S| ≤ |W_2| for ω ≤ 10 rad/s (the toolbox's spec 2).
output_disturbance = 0.02 * (_s ** 3 + 64 * _s ** 2 + 748 * _s + 2400) / (_s ** 2 + 14.4 * _s + 169)
#: Input disturbance rejection |Y/V| = |P S| ≤ 0.01 for ω ≤ 50 rad/s (the toolbox's spec 3; its
#: bounds at 0.1, 5 and 10 rad/s).
input_disturbance = 0.01
#: The problem: the margin at the four frequencies, the disturbance specs where the toolbox imposes
#: them; templates from 10 points on every edge of the box (the toolbox used 10 on four of them).
problem = Problem(plant, frequencies, margin=margin, sensitivity=output_disturbance,
                  input_disturbance=input_disturbance, max_frequency={"sensitivity": 10.0, "input_disturbance": 50.0},
                  n=10)
#: The toolbox's strictly proper design G(s) = 379 (s/42 + 1)/(s²/247² + s/247 + 1).
published_controller = 379 * (_s / 42 + 1) / (_s ** 2 / 247 ** 2 + _s / 247 + 1)
#: Its high-frequency gain: G(s) ≈ k/s with k = 379·247²/42.
published_high_frequency_gain = 379 * 247 ** 2 / 42
#: The toolbox's proper alternative G(s) = 379 (s/42 + 1)/(s/165 + 1) (G(∞) = 379·165/42).
published_proper_controller = 379 * (_s / 42 + 1) / (_s / 165 + 1)
