"""Automatic QFT design in one call: from a :class:`~qftedu.Problem` to a validated two-degree-of-
freedom design (controller K and, when tracking is specified, prefilter F), with a report.

:func:`design` makes the choices a designer makes by hand (chapters 06–09), and says which and why:

* **the specs where validation checks them**: every spec at 6 frequencies a decade from a tenth
  of the lowest design frequency to the highest, besides the design frequencies; the margin also
  between and above them, and the U-contour beyond; each spec 0.02 dB tighter than asked (room for
  the plants and frequencies between the samples);
* **the controller's type** (integrators) from the specs (:func:`needed_integrators`): a tracking
  corridor that closes at 0 dB as ω → 0 needs a type-1 loop; a sensitivity weight with zeros at
  the origin needs that many integrators in the loop, an input-disturbance weight with zeros at the
  origin that many in K; the plant's own integrators count towards the loop's;
* **a roll-off**: K strictly proper by default (relative degree 1), the roll-off poles at 1.5, 2.5,
  4, 6.5 and 10 times the family's highest crossover (of the PID optimum without roll-off), real or
  (two or more of them) as a pair of damping 0.5, then refined around the cheapest of each;
* **candidates**: the fixed-structure optima of chapter 08 (PD, PID, PDD2, lead-lag with searched
  poles), each with its roll-off and integrators folded into the plant the search sees, then LP
  loop shaping (chapter 07) from the cheapest of them that meets the specs (and from its other
  starts), with corners over 0.3 and over 0.15 decade;
* **the cost**: the high-frequency gain as sensor noise meets it, the peak of |K(jω)|·ω^r above the
  highest design frequency (:func:`high_frequency_gain`; the asymptote k of K ≈ k/s^r for a
  controller that rolls off monotonically);
* **validation, not trust**: every candidate is checked by :func:`~qftedu.analysis.validate` on a
  dense frequency grid and on the box's vertices, edges and random draws, with closed-loop
  stability by the Nichols rule and by roots. Where cheaper candidates miss a spec between the
  design frequencies, those frequencies are added to the design problem and those candidates alone
  are designed again (up to ``rounds`` rounds in all; a candidate that passed stays valid).

The design returned has the least high-frequency gain among the candidates that passed
validation, with its prefilter (chapter 09) when the problem has a tracking spec, the prefilter
validated with it. Nothing that fails validation is returned: if no candidate passes,
:class:`DesignError` names the specs and frequencies that bind and what was tried.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import control
import numpy as np

from . import _checks, prefilter as _prefilter
from .analysis import Report, dense_grid, samples, validate
from .problem import Problem
from .shaping.elements import complex_pole, controller, integrator, real_pole
from .shaping.fixed import fixed_structure
from .shaping.lp import linear_program
from .systems import as_siso, frequency_response

__all__ = ["design", "Design", "Candidate", "DesignError", "needed_integrators", "high_frequency_gain"]



class DesignError(ValueError):
    """No candidate design passed validation; the message names the binding specs and frequencies."""


def _origin_order(c) -> int:
    """How many trailing coefficients of the polynomial ``c`` (highest power first) are zero: its
    roots at s = 0."""
    c = np.trim_zeros(np.ravel(np.asarray(c, dtype=float)), "f")
    scale = np.abs(c).max() if c.size else 0.0
    k = 0
    while k < c.size - 1 and abs(c[-1 - k]) <= 1e-12 * scale:
        k += 1
    return k


def _zeros_at_origin(W) -> int:
    """Zeros minus poles of a weight at s = 0 (0 for a number or an array)."""
    if not isinstance(W, control.TransferFunction):
        return 0
    return _origin_order(W.num[0][0]) - _origin_order(W.den[0][0])


def needed_integrators(problem: Problem) -> tuple[int, list]:
    """The controller's integrators the specs call for, and the reasons (a list of sentences).

    The loop needs type 1 where the tracking corridor closes at 0 dB as ω → 0 (|B_U(0)| = |B_L(0)|:
    every plant's |T(0)| must be exactly 1) and type z where the sensitivity weight has z zeros at
    the origin (|S| → 0 like ω^z); the controller itself needs z integrators where the
    input-disturbance weight has z zeros at the origin (|P S| → 1/|K| at low frequency). The plant's
    own poles at the origin count towards the loop's type.
    """
    P0 = as_siso(problem.nominal, "nominal plant")
    plant_type = _origin_order(P0.den) - _origin_order(P0.num)
    loop_type, controller_type, why = 0, 0, []
    if problem.tracking is not None:
        up, lo = (abs(complex(frequency_response(B, [1e-9 * problem.frequencies.min()])[0])) for B in problem.tracking)
        if abs(20 * np.log10(up / lo)) < 1e-3:
            loop_type = 1
            why.append("the tracking corridor closes at 0 dB as ω → 0 (|B_U(0)| = |B_L(0)|): the loop needs type 1")
    z = _zeros_at_origin(problem.sensitivity)
    if z > loop_type:
        loop_type = z
        why.append(f"the sensitivity weight has {z} zero(s) at the origin: the loop needs type {z}")
    z = _zeros_at_origin(problem.input_disturbance)
    if z > 0:
        controller_type = z
        why.append(f"the input-disturbance weight has {z} zero(s) at the origin: K needs {z} integrator(s)")
    n = max(loop_type - max(plant_type, 0), controller_type, 0)
    if plant_type > 0 and loop_type:
        why.append(f"the plant has {plant_type} pole(s) at the origin, which count towards the loop's type")
    why.append(f"so K has {n} integrator(s)" if why else "no spec calls for integral action: K has none")
    return n, why


def high_frequency_gain(K, above=None) -> tuple[float, int]:
    """(k, r): K's high-frequency gain and relative degree r (poles minus zeros; r < 0 improper).

    Without ``above``, k = |lim s^r K(s)|, the asymptote K ≈ k/s^r. With ``above`` (rad/s), k is the
    largest |K(jω)|·ω^r for ω ≥ ``above`` (a dense grid over eight decades, and the asymptote): what
    sensor noise above the bounds' frequencies meets. The two agree for a controller that rolls off
    monotonically above ``above``; the second also sees a hump, such as a PDD2 whose k_d2 is
    nearly zero (a tiny asymptote reached only far above a large k_d·s gain)."""
    Kr = as_siso(K, "K", allow_improper=True)
    num, den = Kr.num, Kr.den
    r = int(den.size - num.size)
    k = abs(float(num[0] / den[0]))
    if above is not None:
        w = np.geomspace(above, above * 1e8, 1601)
        k = max(k, float(np.max(np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)) * w ** r)))
    return k, r


@dataclass
class Candidate:
    """One design tried: its ``name``, the controller ``K`` (None if the method found none), its
    high-frequency gain, its validation report, the seconds it took, and what went wrong."""

    name: str
    K: control.TransferFunction = None
    high_frequency_gain: float = np.nan
    report: Report = None
    seconds: float = 0.0
    error: str = ""
    stable: bool = False      # whether the report includes every plant's closed-loop stability

    @property
    def ok(self) -> bool:
        return self.K is not None and self.report is not None and self.report.ok

    def verdict(self) -> str:
        if self.K is None:
            return f"none: {self.error}"
        if self.report is None:
            return self.error or "not validated"
        if self.report.ok:
            word = "validated" if self.stable else "met every spec (stability not checked: a cheaper candidate won)"
            return word + (f", but {self.error}" if self.error else "")
        bad = [f"{spec} {ex:+.3g} dB at {w:.4g} rad/s" for spec, ex, w, _ in self.report.rows if ex > self.report.tol_db]
        if self.report.unstable:
            bad.append(f"{len(self.report.unstable)} unstable closed loops")
        return "fails " + "; ".join(bad)


@dataclass
class Design:
    """The outcome of :func:`design`: controller ``K``, prefilter ``F`` (None without tracking),
    the validation ``report`` of the pair on the original problem, the winning ``method``, its
    high-frequency gain k = lim s^r K(s) and relative degree r, the ``choices`` made (name → what
    and why), every candidate tried (each round's), the design problem finally used (with the
    frequencies validation added), the number of rounds and the seconds taken."""

    K: control.TransferFunction
    F: control.TransferFunction
    report: Report
    method: str
    high_frequency_gain: float
    relative_degree: int
    choices: dict
    candidates: list = field(default_factory=list)
    design_problem: Problem = None
    rounds: int = 1
    seconds: float = 0.0

    def table(self) -> str:
        """The candidates: method, high-frequency gain, seconds, verdict."""
        lines = [f"{'round':>5s}  {'candidate':<44s} {'HF gain':>11s} {'s':>6s}  verdict"]
        for rnd, c in self.candidates:
            k = f"{c.high_frequency_gain:11.5g}" if np.isfinite(c.high_frequency_gain) else f"{'—':>11s}"
            lines.append(f"{rnd:5d}  {c.name:<44s} {k} {c.seconds:6.1f}  {c.verdict()}")
        return "\n".join(lines)

    def __str__(self):
        head = [f"design by {self.method}: high-frequency gain {self.high_frequency_gain:.5g} (the peak of "
                f"|K(jω)|·ω^{self.relative_degree} above the design frequencies), {self.rounds} round(s), {self.seconds:.1f} s"]
        head += [f"  {name}: {text}" for name, text in self.choices.items()]
        return "\n".join(head + ["", self.table(), "", str(self.report)])

    __repr__ = __str__


class _Progress:
    """A progress bar (ipywidgets) shown in a notebook once a run has taken more than ``after``
    seconds; silent elsewhere (scripts, tests, and a notebook rendered as a static page with
    ``QFTEDU_BACKEND`` set). ``step(text)`` advances it."""

    def __init__(self, total: int, enabled, after: float = 1.5):
        self.total, self.done, self.t0, self.after, self.bar = max(total, 1), 0, time.perf_counter(), after, None
        if enabled is None:
            try:
                from IPython import get_ipython

                ip = get_ipython()
                enabled = (ip is not None and getattr(ip, "kernel", None) is not None
                           and os.environ.get("QFTEDU_BACKEND", "widget") == "widget")   # not on a static page
            except ImportError:   # pragma: no cover - IPython is a dependency
                enabled = False
        self.enabled = bool(enabled)

    def step(self, text: str):
        self.done += 1
        if not self.enabled:
            return
        if self.bar is None and time.perf_counter() - self.t0 > self.after:
            import ipywidgets as widgets
            from IPython.display import display

            self.bar = widgets.IntProgress(min=0, max=self.total, description="design")
            self.label = widgets.Label()
            display(widgets.HBox([self.bar, self.label]))
        if self.bar is not None:
            self.total = max(self.total, self.done)
            self.bar.max, self.bar.value, self.label.value = self.total, self.done, text


def _tightened(W, room_db):
    """A spec weight (number, array or TransferFunction) lowered by ``room_db`` dB."""
    g = 10 ** (-room_db / 20)
    return None if W is None else (W * g if isinstance(W, control.TransferFunction) else np.asarray(W, float) * g)


def _design_problem(problem: Problem, performance_w, margin_w, n, room_db) -> Problem:
    """``problem`` as the design sees it: every spec ``room_db`` dB tighter (the margin and the
    weights lowered, the tracking corridor's floor raised wherever it is wider than 4·room_db), with
    more design frequencies:
    ``performance_w`` (rad/s) for every spec and ``margin_w`` for the margin alone; templates with
    ``n`` points. A weight given as an array over the design frequencies cannot be extended: then
    only margin frequencies are added."""
    arrays = any(isinstance(W, (np.ndarray, list, tuple)) and np.ndim(W) > 0
                 for W in (problem.margin, problem.sensitivity, problem.input_disturbance, problem.control_effort))
    w = problem.frequencies if arrays else np.union1d(problem.frequencies, performance_w)
    mf = np.union1d(problem.margin_frequencies, margin_w) if problem.margin is not None else None
    if mf is not None:
        mf = mf[~np.isin(mf, w)]
    tracking = None
    if problem.tracking is not None:
        # B_L raised by room_db where the corridor is wider than 4·room_db: by a lead 1 → 10^(room/20)
        # whose corner is there (a corridor that closes at 0 dB stays closed at ω → 0, and open above)
        from .specs import allowed_spread_db

        wt = np.geomspace(problem.frequencies.min() / 100, problem.frequencies.max(), 200)
        wide = wt[allowed_spread_db(*problem.tracking, wt) >= 4 * room_db]
        w_a = wide[0] if wide.size else wt[-1]
        c = 10 ** (room_db / 20)
        tracking = (problem.tracking[0], problem.tracking[1] * control.tf([c / w_a, 1.0], [1 / w_a, 1.0]))
    return Problem(problem.plant, w, margin=_tightened(problem.margin, room_db), tracking=tracking,
                   tracking_max_frequency=problem.limit("tracking"),
                   sensitivity=_tightened(problem.sensitivity, room_db),
                   input_disturbance=_tightened(problem.input_disturbance, room_db),
                   control_effort=_tightened(problem.control_effort, room_db),
                   template_method=problem.template_method, n=n,
                   margin_frequencies=mf if mf is not None and mf.size else None,
                   max_frequency=problem.max_frequency or None)


def _crossover(K, plant, w_lo, w_hi) -> float:
    """The highest frequency (rad/s) where the loop of any vertex plant (or the nominal) crosses
    |K P| = 1, on a dense grid: the family's highest crossover, above which the roll-off belongs.
    The geometric middle of [w_lo, w_hi] if no loop crosses there."""
    w = np.geomspace(w_lo / 100, w_hi * 1e4, 2000)
    P = plant.response(w, plant._with_nominal(plant.vertices()))
    Kr = as_siso(K, "K", allow_improper=True)
    m = np.abs((np.polyval(Kr.num, 1j * w) / np.polyval(Kr.den, 1j * w))[:, None] * P).max(axis=1)
    above = np.flatnonzero(m >= 1)
    return float(w[above[-1]]) if above.size and above[-1] < w.size - 1 else float(np.sqrt(w_lo * w_hi))


#: Each fixed structure's integrators and relative degree (poles minus zeros) as in chapter 08.
_STRUCTURES = {"pd": (0, -1), "pid": (1, -1), "pdd2": (0, -2), "lead-lag": (0, 0)}
_LABELS = {"pd": "PD", "pid": "PID", "pdd2": "PDD2", "lead-lag": "lead-lag"}
#: The roll-off frequencies tried, over the family's highest crossover, and the shapes: real poles,
#: or (with two or more roll-off poles) a pole pair of damping 0.5, the shape of the published
#: Bryant–Halikias and toolbox controllers (less phase lag below it for the same attenuation above).
_ROLL_STEPS = (1.5, 2.5, 4.0, 6.5, 10.0)
_ROLL_DAMPINGS = (None, 0.5)


def _roll_off(n: int, wr: float, zeta=None) -> list:
    """n roll-off poles at ``wr`` (rad/s), as shaping elements: real poles 1/(1 + s/wr), or with
    ``zeta`` a pair 1/(s²/wr² + 2ζ s/wr + 1) and the other n − 2 real."""
    if zeta is not None and n >= 2:
        return [complex_pole(wr, zeta)] + [real_pole(wr)] * (n - 2)
    return [real_pole(wr)] * n


def _roll_poles(structure: str, t: int, r: int) -> int:
    """How many roll-off poles give ``structure`` with at least ``t`` integrators relative degree ``r``."""
    i_c, r_c = _STRUCTURES[structure]
    return r - r_c - max(t - i_c, 0)


def _fixed_candidate(B, P0, u, structure, t, r, roll, zeta=None, **options):
    """The fixed-structure optimum K = C·G of ``structure`` C with the factor G = 1/s^e · (roll-off
    poles at ``roll`` rad/s, :func:`_roll_off`) that gives K at least ``t`` integrators and relative
    degree ``r``, G folded into the plant the search sees (so the rolled-off K itself meets the bounds)."""
    e = max(t - _STRUCTURES[structure][0], 0)
    n = _roll_poles(structure, t, r)
    if n < 0:
        raise ValueError(f"a {structure} with {t} integrator(s) cannot have relative degree {r}")
    G = controller(_roll_off(n, roll, zeta) + ([integrator(e)] if e else []))
    return fixed_structure(B, P0 * G, structure, u_contour=u, **options).K * G


def _fixed_recipes(structures, t, r, wcs) -> dict:
    """The fixed-structure candidates to try: name → (structure, roll-off rad/s, ζ, options, group);
    ``group`` gathers the roll-off frequencies of one structure and shape (refined later)."""
    out = {}
    for st in structures:
        n = _roll_poles(st, t, r)
        for wc in wcs:
            if st == "lead-lag":   # its two poles searched at 1, 3 and 10 times the crossover
                out[f"lead-lag, poles at {wc:.3g}·(1, 3, 10) rad/s"] = (st, 10 * wc, None, dict(
                    poles=[(q * wc, q * wc) for q in (1.0, 3.0, 10.0)]), None)
            elif n == 0:   # no roll-off poles (an ideal PID): one search
                out.setdefault(_LABELS[st], (st, 1.0, None, {}, None))
            else:
                for zeta in _ROLL_DAMPINGS if n >= 2 else (None,):
                    for q in _ROLL_STEPS:   # the roll-off trades phase lag at crossover against k
                        out[_roll_name(st, q * wc, zeta)] = (st, q * wc, zeta, {}, (st, zeta, wc))
    return out


def _roll_name(st, wr, zeta) -> str:
    shape = "roll-off" if zeta is None else f"roll-off pair (ζ = {zeta:g})"
    return f"{_LABELS[st]}, {shape} at {wr:.3g} rad/s"


def _fit_prefilter(problem: Problem, K, n_random: int, seed: int):
    """A prefilter for K: the band every sampled plant allows (the plants and dense frequencies
    :func:`~qftedu.analysis.validate` checks, up to the tracking limit; widened by half the
    report's tolerance, where the corridor closes), filled by an order-2, then order-1 fit, then
    the prefilter LP (chapter 09)."""
    w = dense_grid(problem)
    w = w[w <= problem.limit("tracking")]
    tpl = problem.plant._template(w, samples(problem.plant, n_random, seed=seed))
    band = _prefilter.allowed_band_db(tpl, K, *problem.tracking, slack_db=Report.tol_db / 2)
    errors = []
    for order in (2, 1):
        try:
            return _prefilter.fit(w, band, order=order)
        except ValueError as err:
            errors.append(str(err))
    try:
        return _prefilter.linear_program(w, band)[0]
    except ValueError as err:
        errors.append(str(err))
    raise ValueError("no prefilter fits the band: " + "; ".join(errors))


def _failing_frequencies(reports, dp: Problem, most: int = 4):
    """Frequencies (rad/s) to add to the design problem: for each report's failing spec, the
    highest local maxima of its excess over the dense grid, split into (every spec, margin only)."""
    perf, marg = [], []
    for rep in reports:
        for spec, ex, _, _ in rep.rows:
            if ex <= rep.tol_db or spec not in rep.curves:
                continue
            w, e = rep.curves[spec]
            peak = np.flatnonzero((e > rep.tol_db) & (e >= np.r_[-np.inf, e[:-1]]) & (e >= np.r_[e[1:], -np.inf]))
            peak = peak[np.argsort(e[peak])[::-1][:most]]
            (marg if spec.startswith("margin") else perf).extend(w[peak])
    known = np.concatenate([dp.frequencies, dp.margin_frequencies])

    def new(x):
        x = np.unique(np.asarray(x, dtype=float))
        return x[[not np.any(np.abs(np.log(v / known)) < 0.005) for v in x]] if x.size else x
    return new(perf), new(marg)


def design(problem: Problem, integrators=None, relative_degree: int = 1, structures=("pd", "pid", "pdd2", "lead-lag"),
           lp: bool = True, lp_starts: int = 3, prefilter: bool = True, margin_frequencies=None, rounds: int = 5,
           per_decade: int = 6, room_db: float = 0.02, n_random: int = 300, seed: int = 0, progress=None) -> Design:
    """A validated 2-DOF design for ``problem``: K (and F when tracking is specified), in one call.

    Parameters
    ----------
    problem : the :class:`~qftedu.Problem` (plant family, design frequencies, specs).
    integrators : K's integrators (default: what the specs call for, :func:`needed_integrators`).
    relative_degree : K's poles minus zeros (default 1: K ≈ k/s above its bandwidth). −1 allows an
        ideal PID (then only the fixed structures apply).
    structures : the fixed structures tried (``"pd"``, ``"pid"``, ``"pdd2"``, ``"lead-lag"``; chapter 08).
    lp : also LP loop shaping (chapter 07), started from the best fixed-structure design and from
        ``lp_starts`` starts in all (:func:`~qftedu.shaping.linear_program`).
    prefilter : fit a prefilter when the problem has a tracking spec (chapter 09).
    margin_frequencies : where the margin is imposed besides the design frequencies (rad/s); default:
        the problem's own, or, if it has none, 8 a decade between its lowest and highest design frequency.
        The U-contour is imposed above the highest.
    rounds : at most this many design rounds; after each, the frequencies where the candidates
        cheaper than the best validated one missed a spec are added to the design problem, and
        those candidates designed again.
    per_decade : every spec is imposed at this many frequencies a decade, from a tenth of the lowest
        design frequency to the highest (validation checks them all in between), besides the design
        frequencies.
    room_db : the design problem's specs are this much tighter than the problem's (dB), so that
        the plants and frequencies between the samples have room.
    n_random, seed : the random plants of the validation (besides the vertices and edges).
    progress : show a progress bar (default: in a notebook, once the run passes 1.5 s).

    Returns a :class:`Design`. Raises :class:`DesignError` if no candidate passes validation.
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a qftedu.Problem, got {type(problem).__name__}")
    t_start = time.perf_counter()
    rounds = _checks.integer(rounds, "rounds", minimum=1)
    per_decade = _checks.integer(per_decade, "per_decade", minimum=1)
    room_db = _checks.real(room_db, "room_db (dB)", nonnegative=True)
    lp_starts = _checks.integer(lp_starts, "lp_starts", minimum=1)
    r = _checks.integer(relative_degree, "relative_degree", minimum=-2)
    for st in structures:
        if st not in _STRUCTURES:
            raise ValueError(f"unknown structure {st!r}; use some of {list(_STRUCTURES)}")
    choices = {}
    if integrators is None:
        t, why = needed_integrators(problem)
        choices["integrators"] = "; ".join(why)
    else:
        t = _checks.integer(integrators, "integrators", minimum=0)
        choices["integrators"] = f"{t}, as given"
    if r < t - 2:
        raise ValueError(f"relative_degree = {r} is below what any structure with {t} integrator(s) allows")
    choices["relative degree"] = (f"{r}: K ≈ k/s^{r} above its bandwidth" + (" (strictly proper: sensor noise is not "
                                  "amplified without limit)" if r >= 1 else " (as asked: K is not strictly proper)"))
    wd = problem.frequencies
    if problem.margin is None:
        mw = np.zeros(0)
    elif margin_frequencies is not None:
        mw = _checks.frequencies(np.ravel(margin_frequencies), "margin_frequencies")
    elif problem.margin_frequencies.size:
        mw = np.zeros(0)
    else:
        decades = np.log10(wd.max() / wd.min())
        mw = np.geomspace(wd.min(), wd.max(), max(int(np.ceil(8 * decades)) + 1, 2))[1:-1]
    if problem.margin is not None:
        choices["margin"] = (f"imposed at the {wd.size} design frequencies, at {mw.size + problem.margin_frequencies.size} "
                             f"more between them and, through the U-contour, above {wd.max():.4g} rad/s")
    use_lp = lp and 0 <= t <= r
    if lp and not use_lp:
        choices["LP"] = f"not used: it needs 0 ≤ integrators ≤ relative degree (here {t} and {r})"
    progress = _Progress(len(structures) * len(_ROLL_STEPS) * len(_ROLL_DAMPINGS) + 2 * rounds, progress)
    # validation checks every spec on a dense grid from a tenth of the lowest design frequency: the
    # design imposes them between the design frequencies and down to there too
    decades = np.log10(wd.max() / wd.min()) + 1
    perf_w = np.geomspace(wd.min() / 10, wd.max(), int(np.ceil(per_decade * decades)) + 1)
    choices["frequencies"] = (f"every spec also at {perf_w.size} frequencies from {perf_w[0]:.3g} to {perf_w[-1]:.3g} "
                              f"rad/s ({per_decade} a decade, where validation checks them), {room_db:g} dB tighter "
                              "than asked (room for the plants and frequencies between the samples)")
    tried, n, failures, best = [], problem.n, [], None
    latest = {}            # each candidate's most recent design (name → Candidate)
    recipes, redo = {}, None
    lp_runs = [(f"LP loop shaping, corners over {c:g} decade", c, wdeg) for c, wdeg in ((0.3, 20.0), (0.15, 10.0))]

    def screen(c, stability=False):
        """Validate c (first without, then with the closed-loop stability of every plant)."""
        if c.K is None:
            return
        try:
            c.report = validate(problem, c.K, n_random=n_random, seed=seed, check_stability=stability)
            c.stable = stability
        except ValueError as err:   # e.g. a loop through the critical point
            c.report, c.error = None, f"validation: {err}"

    def by_gain(cands):
        return sorted((c for c in cands if c.K is not None), key=lambda c: c.high_frequency_gain)

    for rnd in range(1, rounds + 1):
        dp = _design_problem(problem, perf_w, mw, n, room_db)
        B, P0, u = dp.bounds, dp.nominal, dp.u_contour

        def attempt(name, make):
            t0 = time.perf_counter()
            c = Candidate(name)
            try:
                c.K = make()
            except (ValueError, np.linalg.LinAlgError) as err:
                c.error = str(err).split("\n")[0][:300]
            c.seconds = time.perf_counter() - t0
            if c.K is not None:
                k, rk = high_frequency_gain(c.K, wd.max())
                c.high_frequency_gain = k
                if rk != r:
                    c.error, c.K = f"relative degree {rk}, not {r}", None
            latest[name] = c
            tried.append((rnd, c))
            progress.step(name)
            return c

        def fixed(name):
            st, wr, zeta, options, _ = recipes[name]
            return attempt(name, lambda: _fixed_candidate(B, P0, u, st, t, r, wr, zeta, **options))

        if rnd == 1:
            try:   # the family's highest crossover, with the PID optimum without roll-off (for a biproper plant,
                # such as a sampled one in the w-plane, with the one pole far above that keeps K·P proper):
                # where the roll-off goes
                P0r = as_siso(P0, "nominal plant")
                lift = max(0, 1 - (P0r.den.size - P0r.num.size))
                G = controller(_roll_off(lift, 100 * wd.max())) if lift else 1
                wcs = [_crossover(fixed_structure(B, P0 * G, "pid", u_contour=u).K * G, problem.plant, wd.min(), wd.max())]
            except ValueError:   # none meets the bounds: try crossovers across the design frequencies
                wcs = list(np.geomspace(wd.min(), wd.max() / 10, 3)) if wd.max() > 10 * wd.min() else [wd.min()]
            progress.step("crossover")
            recipes = _fixed_recipes(structures, t, r, wcs)
            for name in list(recipes):
                fixed(name)
            # each structure and roll-off shape: its roll-off frequency refined around its cheapest
            groups = {}
            for name, (st, wr, zeta, options, group) in recipes.items():
                if group is not None and latest[name].K is not None:
                    groups.setdefault(group, []).append((latest[name].high_frequency_gain, wr))
            for (st, zeta, wc), found in groups.items():
                wr = min(found)[1]
                for f in (wr / np.sqrt(1.6), wr * np.sqrt(1.6)):
                    recipes[_roll_name(st, f, zeta)] = (st, f, zeta, {}, None)
                    fixed(_roll_name(st, f, zeta))
        else:
            for name in redo:
                if name in recipes:
                    fixed(name)
        if use_lp and (rnd == 1 or any(name in redo for name, _, _ in lp_runs)):
            # started from the cheapest fixed-structure design that meets the specs (screened in
            # order of gain), or from the LP's own previous loop
            init = None
            for c in by_gain(latest[name] for name in recipes):
                if c.report is None and not c.error:
                    screen(c)
                if c.ok:
                    init = c.K
                    break
            if init is None and by_gain(latest[name] for name in recipes):
                init = by_gain(latest[name] for name in recipes)[0].K
            for name, corners, window in lp_runs:
                if rnd > 1 and name not in redo:
                    continue
                start = latest[name].K if rnd > 1 else init
                # the controller's slope is free up to a few times the family's highest crossover
                tail = max(B.w.max(), 3 * (_crossover(start, problem.plant, wd.min(), wd.max()) if start is not None
                                           else wcs[-1]))
                grid = np.geomspace(B.w.min() / 100, tail * 100, 240)
                attempt(name, lambda: linear_program(B, P0, grid=grid, integrators=t, relative_degree=r, u_contour=u,
                                                     initial=start, restarts=lp_starts, tail_from=tail,
                                                     corner_decades=corners, window_deg=window, objective="peak",
                                                     peak_from=wd.max()))
        # in order of gain: screened, then validated with every plant's stability and a prefilter
        for c in by_gain(latest.values()):
            if best is not None and c.high_frequency_gain >= best.high_frequency_gain:
                break
            if c.error or (c.report is not None and not c.ok):
                continue
            if c.report is None:
                screen(c)
            if not c.ok or c.error:
                continue
            screen(c, stability=True)
            if not c.ok:
                continue
            F = None
            if prefilter and problem.tracking is not None:
                try:
                    F = _fit_prefilter(problem, c.K, n_random, seed)
                except ValueError as err:
                    c.error = str(err)
                    continue
            try:
                rep = validate(problem, c.K, F, n_random=n_random, seed=seed)
            except ValueError as err:
                c.error = f"its prefilter: {err}"
                continue
            if not rep.ok:
                c.error = "with its prefilter it " + Candidate(c.name, c.K, report=rep).verdict()
                continue
            choices["method"] = (f"{c.name} (round {rnd}): the least high-frequency gain among the candidates "
                                 "that passed validation")
            best = Design(c.K, F, rep, c.name, c.high_frequency_gain, r, dict(choices), tried, dp, rnd, 0.0)
            break
        # another round for the cheaper candidates that missed a spec (between the design
        # frequencies): those frequencies added, only they designed again
        cheaper = [c for c in latest.values() if c.report is not None and not c.ok
                   and any(ex > c.report.tol_db for _, ex, _, _ in c.report.rows)
                   and (best is None or c.high_frequency_gain < best.high_frequency_gain)]
        if not cheaper or rnd == rounds:
            break
        redo = {c.name for c in cheaper}
        new_perf, new_marg = _failing_frequencies([c.report for c in cheaper], dp)
        if new_perf.size or new_marg.size:
            perf_w, mw = np.union1d(perf_w, new_perf), np.union1d(mw, new_marg)
            failures.append(f"round {rnd}: added {new_perf.size + new_marg.size} frequencies where validation failed")
        elif dp.template_method in ("edges", "grid", "random", "boundary"):
            n *= 2
            failures.append(f"round {rnd}: failures at the design frequencies themselves: templates of {n} points")
        else:
            break
    if best is not None:
        progress.step("done")
        best.candidates, best.rounds, best.seconds = tried, rnd, time.perf_counter() - t_start
        return best
    lines = [f"no design for this problem passed validation after {rnd} round(s) ({time.perf_counter() - t_start:.0f} s)."]
    binding = {}
    for _, c in tried:
        if c.report is not None:
            for spec, ex, w, _ in c.report.rows:
                if ex > c.report.tol_db:
                    binding.setdefault(spec, []).append(w)
    if binding:
        lines.append("Binding: " + "; ".join(f"{spec} near {', '.join(f'{x:.4g}' for x in sorted(set(np.round(ws, 6)))[:5])} rad/s"
                                             for spec, ws in binding.items()))
    lines.append("Tried: " + " | ".join(f"round {rnd} {c.name}: {c.verdict()}" for rnd, c in tried))
    lines += failures
    raise DesignError("\n".join(lines))
