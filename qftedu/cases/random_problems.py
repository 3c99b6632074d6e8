"""Random well-posed QFT problems, for testing :func:`qftedu.design` on problems it has never seen.

:func:`random_problem` draws a plant family (one of three forms, two or three uncertain parameters,
ranges of 1.5–4×, at a random time scale from 10⁻² to 10² rad/s), a known controller K₀ (a lead
with a roll-off, and an integrator for a type-0 plant, crossing over at the nominal plant's scale),
and specifications that K₀ meets with room: a robust margin 10 % above K₀'s worst |T| and a
tracking corridor at least 30 % (and 0.05 dB) wider than K₀'s spread of |T| over the family.
Draws where K₀ does not stabilise every sampled plant are redrawn, so every problem has a
solution.
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ..analysis import samples
from ..problem import Problem
from ..specs import allowed_spread_db
from ..systems import closed_loop_poles
from ..uncertainty import UncertainPlant

__all__ = ["RandomProblem", "random_problem"]

_s = control.tf("s")


@dataclass
class RandomProblem:
    """A random problem, the controller known to meet it, and how it was drawn."""

    problem: Problem
    known_controller: control.TransferFunction
    description: str
    seed: int


def _family(rng, scale):
    """(plant, name, type): one of three forms at the time scale ``scale`` (rad/s)."""
    form = int(rng.integers(3))
    lo = lambda: scale * 10 ** rng.uniform(-0.3, 0.3)   # noqa: E731
    ratio = lambda: rng.uniform(1.5, 4.0)                 # noqa: E731
    if form == 0:
        a0, k0, ra, rk = lo(), lo(), ratio(), ratio()
        plant = UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), nominal=dict(k=k0, a=a0),
                               k=(k0, k0 * rk), a=(a0, a0 * ra))
        return plant, f"k·a/(s(s + a)), k ∈ [{k0:.3g}, {k0 * rk:.3g}], a ∈ [{a0:.3g}, {a0 * ra:.3g}]", 1
    if form == 1:
        a0, b0, ra, rb, rk = lo(), 5 * lo(), ratio(), ratio(), ratio()
        k0 = a0 * b0 * 10 ** rng.uniform(0, 1)
        plant = UncertainPlant(lambda s, k, a, b: k / ((s + a) * (s + b)), nominal=dict(k=k0, a=a0, b=b0),
                               k=(k0, k0 * rk), a=(a0, a0 * ra), b=(b0, b0 * rb))
        return plant, (f"k/((s + a)(s + b)), k ∈ [{k0:.3g}, {k0 * rk:.3g}], a ∈ [{a0:.3g}, {a0 * ra:.3g}], "
                       f"b ∈ [{b0:.3g}, {b0 * rb:.3g}]"), 0
    w0, z0, rk, rw = lo(), rng.uniform(0.2, 0.4), ratio(), ratio() ** 0.5
    plant = UncertainPlant(lambda s, k, z, wn: k * wn ** 2 / (s * (s ** 2 + 2 * z * wn * s + wn ** 2)),
                           nominal=dict(k=scale, z=z0, wn=w0), k=(scale, scale * rk), z=(z0, 2 * z0),
                           wn=(w0, w0 * rw))
    return plant, (f"k·ωn²/(s(s² + 2ζωn s + ωn²)), k ∈ [{scale:.3g}, {scale * rk:.3g}], ζ ∈ [{z0:.2f}, {2 * z0:.2f}], "
                   f"ωn ∈ [{w0:.3g}, {w0 * rw:.3g}]"), 1


def random_problem(seed: int, max_tries: int = 50, time_scale: float = 1.0) -> RandomProblem:
    """A random well-posed problem (see the module), reproducible from ``seed``; ``time_scale``
    multiplies every frequency of the draw (s → s/time_scale: the same problem in other units)."""
    if not (np.isfinite(time_scale) and time_scale > 0):
        raise ValueError(f"time_scale must be a positive number, got {time_scale!r}")
    rng = np.random.default_rng(seed)
    for _ in range(max_tries):
        scale = time_scale * 10 ** rng.uniform(-2, 2)
        plant, text, plant_type = _family(rng, scale)
        P0 = plant.tf()
        # K0: crossing over where the family's slowest plant has unit loop gain with a lead of ~40°
        wc = scale * 10 ** rng.uniform(-0.3, 0.3) / 2
        lead = (1 + _s / (wc / 3)) / (1 + _s / (3 * wc)) / (1 + _s / (30 * wc))
        K0 = lead * ((_s + wc / 5) / _s if plant_type == 0 else 1)
        g = abs(complex((K0 * P0)(1j * wc)))
        K0 = K0 / g
        params = samples(plant, n_random=100, seed=seed)
        n = len(next(iter(params.values())))
        stable = all(np.all(closed_loop_poles(K0 * plant.tf(**{k: float(v[j]) for k, v in params.items()})).real < 0)
                     for j in range(n))
        if not stable:
            continue
        w_d = wc * np.array([0.05, 0.2, 0.5, 1.0, 2.0, 5.0, 20.0])
        w = np.geomspace(w_d.min() / 10, w_d.max() * 10, 600)
        L = (K0(1j * w))[:, None] * plant.response(w, params)
        T = np.abs(L / (1 + L))
        M0 = float(T.max())
        if M0 > 2.5:
            continue
        # the tracking corridor: B_U = 1/(1 + s/(10 w_t)), B_L = 1/(1 + s/w_l)², w_l the highest that
        # leaves 30 % (and 0.05 dB) more spread than K0's at every frequency up to w_t
        w_t = wc
        mask = w <= w_t
        spread = 20 * np.log10(T[mask].max(axis=1) / T[mask].min(axis=1))
        upper = 1 / (1 + _s / (10 * w_t))
        for w_l in w_t * np.geomspace(10, 1e-3, 200):
            lower = 1 / (1 + _s / w_l) ** 2
            allowed = allowed_spread_db(upper, lower, w[mask])
            if np.all(allowed >= 1.3 * spread + 0.05 * (w[mask] / w_t) ** 2):
                break
        else:
            continue
        problem = Problem(plant, w_d, margin=1.1 * M0, tracking=(upper, lower), tracking_max_frequency=w_t, n=6)
        return RandomProblem(problem, K0, f"{text}; margin {1.1 * M0:.3g}, corridor B_L = 1/(1 + s/{w_l:.3g})², "
                                          f"B_U = 1/(1 + s/{10 * w_t:.3g}), tracking up to {w_t:.3g} rad/s", seed)
    raise RuntimeError(f"no well-posed problem in {max_tries} draws from seed {seed}")
