"""The benchmark set of :func:`qftedu.design`: every problem of the course and published problems,
each with the controller its source designed by hand (``make bench`` compares the two).

Each :class:`Benchmark` holds the problem, the published (or the course's own manual) controller,
its relative degree (``design`` is asked for the same, so that the high-frequency gains k of
K ≈ k/s^r compare like with like) and where it comes from. :func:`benchmarks` builds them (the
MIMO loops' effective problems need the course's loop-1 controller).
"""
from __future__ import annotations

from dataclasses import dataclass

import control

from ..problem import Problem

__all__ = ["Benchmark", "benchmarks"]


@dataclass(frozen=True)
class Benchmark:
    """A design problem and the controller its source designed by hand."""

    name: str
    problem: Problem
    published: control.TransferFunction
    source: str
    relative_degree: int = 1
    #: Whether the source's design includes a prefilter: Bryant & Halikias and Zolotas & Halikias
    #: meet the tracking spread with K alone (their problem is the spread; a prefilter is a later step).
    prefilter: bool = True

    @property
    def published_high_frequency_gain(self) -> float:
        """The published K's high-frequency gain as :func:`qftedu.design` measures it: the peak of
        |K(jω)|·ω^r above the highest design frequency (its asymptote k for a monotone roll-off)."""
        from ..automatic import high_frequency_gain

        return high_frequency_gain(self.published, self.problem.frequencies.max())[0]


def benchmarks(names=None) -> list:
    """The benchmark problems (all, or those whose name is in ``names``)."""
    from . import acc_benchmark, bryant_halikias as bh, horowitz, hydraulic_actuator, mimo_2x2 as mimo
    from . import toolbox_example1, zolotas_halikias as zh

    tracking_bh = (bh.tracking_upper, bh.tracking_lower)
    out = [
        Benchmark("running example", horowitz.problem, horowitz.controller,
                  "the course's manual design (chapter 06), 11.25(1 + s/3.5)/(1 + s/800)²"),
        Benchmark("Zolotas-Halikias", zh.problem, zh.pid(*zh.published_pid),
                  "Zolotas & Halikias: the PID called optimal, 7.03 + 3.89s + 0.1/s", relative_degree=-1,
                  prefilter=False),
        Benchmark("Bryant-Halikias", bh.problem, bh.published_controller,
                  "Bryant & Halikias 1995, LP: 13721(s + 1.21)(s + 1)/((s + 0.599)(s² + 150s + 150²))", prefilter=False),
        Benchmark("Bryant-Halikias, 10x10 grid template",
                  Problem(horowitz.plant, bh.frequencies, margin=bh.margin, tracking=tracking_bh,
                          template_method="grid", n=10),
                  bh.published_controller, "as Bryant-Halikias; the template a 10 × 10 grid, no extra margin frequencies",
                  prefilter=False),
        Benchmark("Bryant-Halikias, no margin frequencies",
                  Problem(horowitz.plant, bh.frequencies, margin=bh.margin, tracking=tracking_bh, n=16),
                  bh.published_controller, "as Bryant-Halikias; the margin at the 23 frequencies only", prefilter=False),
        Benchmark("hydraulic actuator", hydraulic_actuator.problem, hydraulic_actuator.controller,
                  "the course's design (chapter 10): a PDD2 over s(1 + s/300)²"),
        Benchmark("MIMO loop 1 (p11)", Problem(mimo.p11, mimo.frequencies, margin=mimo.margin,
                                               sensitivity=mimo.sensitivity[0]),
                  mimo.controllers[0], "the course's loop-1 PID, rolled off (chapter 11)", relative_degree=0),
        Benchmark("MIMO loop 2 (p22,eff)", Problem(mimo.p22_effective(mimo.controllers[0]), mimo.frequencies,
                                                   margin=mimo.margin, sensitivity=mimo.sensitivity[1]),
                  mimo.controllers[1], "the course's loop-2 PID, rolled off (chapter 11)", relative_degree=0),
        Benchmark("toolbox example 1", toolbox_example1.problem, toolbox_example1.published_controller,
                  "Terasoft QFT toolbox, qftex1: 379(s/42 + 1)/(s²/247² + s/247 + 1)"),
        Benchmark("ACC benchmark", acc_benchmark.problem, acc_benchmark.published_controller,
                  "Terasoft QFT toolbox, qftex5: 0.032(10s + 1)/(4s² + 2s + 1)"),
    ]
    if names is not None:
        unknown = set(names) - {b.name for b in out}
        if unknown:
            raise ValueError(f"no benchmark called {sorted(unknown)}; they are {[b.name for b in out]}")
        out = [b for b in out if b.name in names]
    return out
