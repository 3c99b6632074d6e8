"""Validation of a finished design (plant family, K, F) against its specifications (thesis §4.7).

Bounds are built at a handful of design frequencies from a sampled template; a design is only done
when it holds between those frequencies and for plants that were not in the template. This module
checks, over a dense frequency grid and over the box's vertices, edges and random draws:

* tracking: B_L ≤ |F·T_p| ≤ B_U (or, without F, the spread of |T_p| against δ), for ω up to the
  tracking limit (and at most the highest design frequency: the spec is posed up to there);
* robust margin: |T_p| ≤ M;
* sensitivity |1/(1 + L_p)| ≤ W_s, input disturbance |P/(1 + L_p)| ≤ W_i and control effort
  |K/(1 + L_p)| ≤ W_u, when given (up to each one's ``Problem.max_frequency``);
* robust stability of every sampled plant, by the Nichols-chart rule and by closed-loop poles;

and reports the worst excess of each spec (dB; negative = met with that much to spare), with the
frequency and the parameters where it occurs. :func:`step_responses` gives the family's step
responses for comparison with the time-domain envelope.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from . import _checks, stability
from .specs import weight_on
from .systems import as_siso, closed_loop_poles, frequency_response

__all__ = ["Report", "validate", "dense_grid", "samples", "step_responses"]


def _on_grid(W, w, name):
    """A spec weight on the dense grid: a TransferFunction is evaluated; a number, or an array over
    the design frequencies (then its strictest value), is held constant."""
    if isinstance(W, control.TransferFunction):
        return weight_on(W, w, name)
    return np.full(w.shape, float(np.min(W)))


def samples(plant, n_random: int = 300, edge_points: int = 5, seed: int = 0) -> dict:
    """Parameter sets to validate on: the nominal, the box's vertices, points along its edges (for up
    to 6 parameters) and ``n_random`` uniform random draws (a Monte Carlo check beyond any grid).
    ``n_random`` ≥ 0 and ``edge_points`` ≥ 2 are integers."""
    n_random = _checks.integer(n_random, "n_random", minimum=0)
    edge_points = _checks.integer(edge_points, "edge_points", minimum=2)
    parts = [plant._with_nominal(plant.vertices())]
    if len(plant.names) <= 6:
        parts.append(plant.edges(edge_points))
    parts.append(plant.random(n_random, seed=seed))
    return {k: np.concatenate([p[k] for p in parts]) for k in plant.names}


@dataclass
class Report:
    """Worst excess per spec (dB; ≤ 0 means met) and the stability of every sampled plant."""

    rows: list = field(default_factory=list)   # (spec, worst excess dB, ω rad/s, params dict)
    n_plants: int = 0
    frequencies: np.ndarray = None
    delayed: bool = False                              # stability by the Nyquist criterion with the exact delay
    curves: dict = field(default_factory=dict)         # spec → worst excess over the plants at each ω (dB)
    unstable: list = field(default_factory=list)       # params of plants whose closed loop is unstable
    disagreements: list = field(default_factory=list)  # params where the Nichols rule and the poles differ
    # (a DelayPlant's stability is the Nyquist criterion with its exact delay: no poles to compare)

    #: Excesses up to this many dB count as met (rounded published coefficients land within it).
    tol_db: float = 1e-3

    @property
    def ok(self) -> bool:
        return all(r[1] <= self.tol_db for r in self.rows) and not self.unstable and not self.disagreements

    def excess(self, spec: str) -> float:
        """The worst excess (dB) of ``spec``."""
        for r in self.rows:
            if r[0] == spec:
                return r[1]
        raise KeyError(f"no spec {spec!r} in the report; it has {[r[0] for r in self.rows]}")

    def __str__(self):
        width = max([20] + [len(r[0]) for r in self.rows])
        lines = [f"{'spec':<{width}s} {'worst excess':>13s} {'at ω (rad/s)':>13s}  parameters"]
        for spec, ex, w, p in self.rows:
            par = ", ".join(f"{k}={v:.4g}" for k, v in p.items())
            lines.append(f"{spec:<{width}s} {ex:+10.3f} dB {w:13.4g}  {par}")
        lines.append(f"{self.n_plants} plants, {self.frequencies.size} frequencies: "
                     f"{len(self.unstable)} unstable closed loops; "
                     + ("stability by the Nyquist criterion with the exact delay" if self.delayed
                        else "Nichols rule and closed-loop poles agree" if not self.disagreements
                        else f"{len(self.disagreements)} DISAGREEMENTS between Nichols rule and poles"))
        lines.append(f"every spec met (to {self.tol_db:g} dB)" if self.ok else "NOT every spec met")
        return "\n".join(lines)

    __repr__ = __str__


def dense_grid(problem) -> np.ndarray:
    """The frequencies (rad/s) :func:`validate` checks by default: 400 from a tenth of the lowest
    design frequency to ten times the highest, log-spaced."""
    wd = problem.frequencies
    return np.geomspace(wd.min() / 10, wd.max() * 10, 400)


def validate(problem, K, F=None, w=None, n_random: int = 300, seed: int = 0, check_stability: bool = True) -> Report:
    """Check controller ``K`` (and prefilter ``F``) on ``problem`` (a :class:`qftedu.Problem`) over a
    dense frequency grid ``w`` (default: 400 points from a tenth of the lowest design frequency to
    ten times the highest) and the plants of :func:`samples`. Returns a :class:`Report`.
    A margin or sensitivity weight given as an array over the design frequencies is held at its
    strictest value between them; give a TransferFunction weight for a frequency-dependent check."""
    from .problem import Problem

    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a qftedu.Problem, got {type(problem).__name__}")
    Kr = as_siso(K, "K", allow_improper=True)  # an ideal PID is improper; K·P must not be
    if F is not None:
        as_siso(F, "F")
    plant = problem.plant
    w = dense_grid(problem) if w is None else _checks.frequencies(w, "w")
    params = samples(plant, n_random, seed=seed)
    n = len(next(iter(params.values())))
    P = plant.response(w, params)                       # (n_w, n)
    Kw = Kr(1j * w)[:, None]
    L = Kw * P
    T = L / (1 + L)
    Tdb = 20 * np.log10(np.abs(T))
    rep = Report(n_plants=n, frequencies=w)

    def worst(spec, excess, ww=w):
        i, j = np.unravel_index(np.nanargmax(excess), excess.shape)
        rep.rows.append((spec, float(excess[i, j]), float(ww[i]), {k: float(v[j]) for k, v in params.items()}))
        rep.curves[spec] = (ww, excess.max(axis=1))

    if problem.tracking is not None:
        upper, lower = problem.tracking
        mask = w <= problem.limit("tracking")
        up = 20 * np.log10(weight_on(upper, w[mask], "upper"))[:, None]
        lo = 20 * np.log10(weight_on(lower, w[mask], "lower"))[:, None]
        if F is not None:
            FT = Tdb[mask] + 20 * np.log10(np.abs(frequency_response(as_siso(F, "F"), w[mask])))[:, None]
            worst("tracking |F T|", np.maximum(FT - up, lo - FT), w[mask])
        else:
            spread = Tdb[mask].max(axis=1) - Tdb[mask].min(axis=1)
            ex = spread - (up - lo)[:, 0]
            i = int(np.argmax(ex))
            rep.rows.append(("tracking spread", float(ex[i]), float(w[mask][i]), {}))
            rep.curves["tracking spread"] = (w[mask], ex)
    if problem.margin is not None:
        worst("margin |T|", Tdb - 20 * np.log10(_on_grid(problem.margin, w, "M"))[:, None])
    for spec, label, num in (("sensitivity", "sensitivity |S|", 1.0), ("input_disturbance", "input disturbance |P S|", P),
                             ("control_effort", "control effort |K S|", Kw)):
        W = getattr(problem, spec)
        if W is None:
            continue
        ex = 20 * np.log10(np.abs(num / (1 + L)) / _on_grid(W, w, "W")[:, None])
        worst(label, np.where((w <= problem.limit(spec))[:, None], ex, -np.inf))
    if check_stability:
        rep.delayed = plant.delayed
        for j in range(n):
            p = {k: float(v[j]) for k, v in params.items()}
            Lp, tau = plant.loop(K, **p)
            by_rule = stability.closed_loop_rhp_poles(Lp, delay=tau)
            # a delayed loop is decided exactly, by the Nyquist criterion with its delay: no roots to compare
            by_poles = by_rule if plant.delayed else int(np.sum(closed_loop_poles(Lp).real > 0))
            if by_rule != by_poles:
                rep.disagreements.append(p)
            if by_poles:
                rep.unstable.append(p)
    return rep


def step_responses(problem, K, F=None, t=None, n_random: int = 40, seed: int = 0):
    """Step responses y(t) of F·T_p for the nominal, the vertices and ``n_random`` random plants.
    Returns ``(t, Y)`` with Y of shape (plants, len(t)); use it against the step responses of the
    tracking models B_U, B_L (the time-domain envelope). A :class:`~qftedu.DelayPlant` is simulated
    with its Padé approximation (:meth:`~qftedu.DelayPlant.tf`)."""
    if t is None:
        t = np.linspace(0, 5, 1001)
    else:
        t = _checks.finite_array(np.atleast_1d(t), "t (s)")
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0) or t[0] < 0:
            raise ValueError("t must be a 1-D array of at least two increasing, non-negative times (s)")
    n_random = _checks.integer(n_random, "n_random", minimum=0)
    plant = problem.plant
    params = {k: np.concatenate([plant._with_nominal(plant.vertices())[k], plant.random(n_random, seed)[k]])
              for k in plant.names}
    n = len(next(iter(params.values())))
    Fz = 1 if F is None else F
    Y = np.empty((n, t.size))
    for j in range(n):
        G = plant.tf(**{k: float(v[j]) for k, v in params.items()})
        Y[j] = control.step_response(Fz * control.feedback(K * G, 1), T=t).outputs
    return t, Y
