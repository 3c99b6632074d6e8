"""Gaps in a bound, confirmed on a denser template (the sparse-template trap).

At one phase a bound may forbid two bands of |L0| with an allowed *gap* between them. When the
template is a finite sample of a continuous family, such a gap may exist only because the sample
is sparse: the plants between two neighbouring template points forbid the gap too. (The Terasoft
QFT toolbox's example 1 at ω = 5 rad/s, −235°: its 40 cases allow |L0| = 2.1 dB, max|T| = 1.192,
while 1,600 cases on the same box edges give 1.2208 > M = 1.2.)

:func:`confirm_gaps` finds every gap of a :class:`~qftedu.bounds.BoundSet` whose template came
from an :class:`~qftedu.UncertainPlant` (or given the plant) and recomputes the bound, at the phases
with gaps only, from denser samples of the family, level by level:

* the segments between neighbouring template points (in the normalised parameter box) are split
  where their ends lie more than SPACING apart on the Nichols chart (degrees and dB), down to
  SPACING/2, SPACING/4 at later levels: new plants go where the template is sparse (a fold, a
  corner where the phase turns fast), and only along segments that can reach a gap (for margin
  and sensitivity, whose forbidden region is the same for every point);
* points on the box's edges (the template's own method with a larger n) and uniform interior
  draws, twice as many at each level.

Per-point specs (margin, sensitivity, disturbance, effort) are unions over the plants, so the new
plants' bands are added to the old; the tracking spread couples pairs, so it is recomputed on the
whole refined template, by the bound's own constructor in both cases. A gap that closes was false.

Sampling alone never pins a gap's edges down: the plant that forbids the most sits between the
samples. So for per-point specs over a parameter box, once a phase's gaps hold still (within
``rtol`` of their width at two levels running, or after ``levels`` levels), they are *polished* by
local search over the box (compass search from the best samples): how high the bands below each gap
reach, how low those above start, and whether some plant forbids points inside it. The plants found
join the bound, and the gaps are asked again; a gap is *confirmed* when a round moves neither edge
by more than EDGE_TOL_DB. For tracking, a gap is confirmed when it held still at two complete levels
running (each edge then gives up as much as it last moved, to be safe). Any other gap is closed
(forbidden, conservative) and listed in the result's ``gap_check.unconfirmed`` (with a
:class:`GapWarning` if asked). A gap narrower than MIN_GAP_DB left by the refinement is closed
(forbidden) and listed in ``gap_check.narrow``: no loop can be placed in it reliably, and a comb of
such slivers between the near-point intervals of plants that barely forbid a phase (a template
edge just touching a contour) does not close by sampling. The bound constructors of :mod:`qftedu.bounds` call it on their
result when given ``confirm_gaps=True`` (otherwise they list the gaps in ``unconfirmed_gaps``);
without gaps it costs one pass over the bands.

Frequencies in rad/s, magnitudes in dB of |L0|, phases in degrees.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

__all__ = ["GapWarning", "GapCheck", "gaps_at", "confirm_gaps", "RTOL", "SPACING", "LEVELS", "POINTS", "MIN_GAP_DB"]

#: A gap is confirmed when neither edge moves by more than this fraction of its width between two
#: refinement levels.
RTOL = 0.02
#: Spacing (dB and degrees on the Nichols chart) of the first level's splits of the segments between
#: neighbouring template points (halved at the next two levels).
SPACING = 2.0
#: Splits of segments between template points at most, per level and frequency.
MAX_SPLITS = 4000
#: Refinement levels at most (each doubles the density of the new samples).
LEVELS = 4
#: New plants of the first refinement level at each frequency (box edges and interior: half as many;
#: segment splits: at least as many, more if the spacing needs them, up to MAX_SPLITS); doubled at
#: each further level.
POINTS = 200


#: Per-point specs: local searches started, per question about a gap, from the best plants sampled.
STARTS = 4
#: Per-point specs: points inside each gap asked, each polishing round, whether some plant forbids them.
PROBES = 3
#: Per-point specs: polishing rounds at most (each adds the plants found and asks again).
ROUNDS = 4
#: Per-point specs: a gap is confirmed when a polishing round moves neither edge by more than this (dB).
EDGE_TOL_DB = 1e-6
#: A refined gap narrower than this (dB) is closed (forbidden) and listed as narrow.
MIN_GAP_DB = 0.01
#: Per-point specs: the polishing ranks its starts from the (questions × candidates) table of answers
#: while it has at most this many cells, and by one sweep through the sorted intervals beyond.
TABLE_CELLS = 2 ** 16


class GapWarning(UserWarning):
    """A gap of a bound could not be confirmed within the refinement budget: it was closed."""


@dataclass
class GapCheck:
    """What :func:`confirm_gaps` did to a bound set (its attribute ``gap_check``).

    ``refined``: one entry per refined frequency, a dict with ``w`` (rad/s), ``phases`` (degrees,
    the grid phases that had gaps), ``points`` (plants of the densest template used there) and
    ``levels`` (refinement levels run). ``closed``, ``kept``, ``unconfirmed``, ``narrow``: gaps as
    tuples (w rad/s, phase degrees, lower edge dB, upper edge dB): closed by the refinement (false
    gaps, with their sparse-template edges), confirmed (refined edges), not confirmed within the
    budget (now forbidden; refined edges of the closed stretch), and narrower than MIN_GAP_DB after
    refinement (now forbidden).
    """
    refined: list = field(default_factory=list)
    closed: list = field(default_factory=list)
    kept: list = field(default_factory=list)
    unconfirmed: list = field(default_factory=list)
    narrow: list = field(default_factory=list)

    def __repr__(self):
        return (f"GapCheck({len(self.refined)} frequencies refined: {len(self.closed)} false gaps closed, "
                f"{len(self.kept)} confirmed, {len(self.unconfirmed)} unconfirmed and closed, "
                f"{len(self.narrow)} narrower than {MIN_GAP_DB:g} dB closed)")


def _row_gaps(lo, hi):
    """Gaps of band rows (k, n_bands): (row, lower edge, upper edge) arrays, the allowed stretches
    between a band's top and the next band's bottom (finite on both sides)."""
    lower, upper = hi[:, :-1], lo[:, 1:]
    with np.errstate(invalid="ignore"):
        r, j = np.nonzero(np.isfinite(lower) & np.isfinite(upper) & (upper > lower))
    return r, lower[r, j], upper[r, j]


def _close_narrow(lo, hi, check, w, phase):
    """One row's bands (1-D, dB) with its gaps narrower than MIN_GAP_DB closed, each listed in
    ``check.narrow`` (at frequency ``w`` rad/s, ``phase`` degrees)."""
    _, a, b = _row_gaps(lo[None, :], hi[None, :])
    thin = b - a < MIN_GAP_DB
    if not thin.any():
        return lo, hi
    check.narrow.extend((float(w), float(phase), float(x), float(y)) for x, y in zip(a[thin], b[thin]))
    return _merged(lo, hi, a[thin], b[thin])


def _merged(lo, hi, more_lo, more_hi):
    """One row's bands (lo, hi: 1-D, dB) with the intervals (more_lo, more_hi) added: the union, as
    1-D arrays of the bands that remain (no NaN)."""
    from .bounds import _union

    s, e = (v[0] for v in _union(np.r_[lo, np.ravel(more_lo)][None, :], np.r_[hi, np.ravel(more_hi)][None, :]))
    return s[~np.isnan(s)], e[~np.isnan(e)]


def gaps_at(bs, i: int):
    """The gaps of frequency index ``i`` of the bound set ``bs``: arrays (phase deg, lower edge dB,
    upper edge dB), one entry per allowed stretch of |L0| between two forbidden bands."""
    r, a, b = _row_gaps(bs.lo[i], bs.hi[i])
    return bs.phases[r], a, b


def _kinds():
    from . import bounds

    return {"margin": bounds.margin, "sensitivity": bounds.sensitivity,
            "input disturbance": bounds.input_disturbance, "control effort": bounds.control_effort,
            "tracking": bounds.tracking}


def _rebuild(bs, i, tpl, phases, options):
    """The bound of kind ``bs.kind`` with the spec of frequency ``i``, on template ``tpl`` (one
    frequency) at ``phases``: (lo, hi, bound set), by the bound's own constructor."""
    from .bounds import InfeasibleSpecError

    make = _kinds()[bs.kind]
    spec = np.atleast_1d(bs.spec)[i]
    args = (10 ** (spec / 20.0), 1.0) if bs.kind == "tracking" else (spec,)
    try:
        out = make(tpl, *args, phases=phases, confirm_gaps=False, **options)
    except InfeasibleSpecError:
        # every phase asked for is forbidden at every gain (the gaps closed): so say the bands
        inf = np.full((phases.size, 1), np.inf)
        return -inf, inf, None
    return out.lo[0], out.hi[0], out


def _neighbour_pairs(X, k: int, limit: int, rng):
    """Pairs (j, m), j < m, of each row of X (normalised parameters, (n, p)) with its ``k`` nearest
    distinct rows: the segments between neighbouring template points. At most ``limit`` rows are
    paired (a random selection of them) to bound the cost."""
    from scipy.spatial import cKDTree

    n = len(X)
    if n < 2:
        return np.zeros((0, 2), dtype=int)
    src = np.arange(n) if n <= limit else np.sort(rng.choice(n, size=limit, replace=False))
    k = min(k, n - 1)
    d, near = cKDTree(X).query(X[src], k=min(n, k + 4))   # a few spare for repeated points
    d, near = d[:, 1:], near[:, 1:]
    fine = (d > 1e-12) & np.isfinite(d)
    rank = np.cumsum(fine, axis=1)
    fine &= rank <= k
    pairs = np.sort(np.stack([np.broadcast_to(src[:, None], near.shape)[fine], near[fine]], axis=1), axis=1)
    return np.unique(pairs, axis=0)


def _box_params(plant, sampling, level, budget, rng):
    """The parameter samples of refinement ``level`` (1, 2, ...) shared by every frequency, about
    ``budget`` plants: points on the box's edges, at the template's own edge density (its method's
    n) times 2^level, and uniform interior draws."""
    p = len(plant.names)
    lo = np.array([plant.ranges[k][0] for k in plant.names])
    span = np.array([np.ptp(plant.ranges[k]) for k in plant.names])
    method, n = (sampling or (None, None))[:2]
    base = (n - 1) if method in ("edges", "grid") and n and n > 1 else 8
    per_edge = base * 2 ** level + 1
    n_edges = p * 2 ** (p - 1)
    if method == "grid" and per_edge ** p <= budget // 2:
        parts = [plant.grid(per_edge)]
    elif per_edge * n_edges <= budget // 2:
        parts = [plant.edges(per_edge)]
    else:  # too many edges: points on a random selection of them
        per_edge = min(per_edge, max(3, budget // 16))
        m = max(1, budget // (2 * per_edge))
        axis = rng.integers(p, size=m)
        X = np.repeat((rng.random((m, p)) < 0.5).astype(float), per_edge, axis=0)
        X[np.arange(X.shape[0]), np.repeat(axis, per_edge)] = np.tile(np.linspace(0.0, 1.0, per_edge), m)
        parts = [{k: lo[j] + span[j] * X[:, j] for j, k in enumerate(plant.names)}]
    used = len(parts[0][plant.names[0]])
    parts.append(plant.random(max(budget - used, budget // 4), seed=int(rng.integers(2 ** 31))))
    return {k: np.concatenate([q[k] for q in parts]) for k in plant.names}


def _relevant_pairs(tpl, i, pairs, gaps, zone):
    """Which segments (``pairs`` of template columns) can reach a gap at frequency ``i``: a
    template point (θ, m) (relative phase, degrees; relative gain, dB) forbids part of the gap
    (φ, a, b) only if (φ + θ, [a, b] + m) meets the spec's forbidden region for the loop, whose
    phase arc and gain range ``zone`` = (centre, half-width, g_lo, g_hi) come from the nominal
    alone (exact for margin and sensitivity, whose forbidden region is the same for every point).
    A segment's box in (θ, m), widened by half its size and SPACING each way, is tested."""
    x, y = tpl.relative_phase_deg[i], tpl.mag_db[i] - tpl.mag_db[i, tpl.nominal]
    xa, xb, ya, yb = x[pairs[:, 0]], x[pairs[:, 1]], y[pairs[:, 0]], y[pairs[:, 1]]
    dx, dy = 0.5 * np.abs(xb - xa) + SPACING, 0.5 * np.abs(yb - ya) + SPACING
    t1, t2 = np.minimum(xa, xb) - dx, np.maximum(xa, xb) + dx
    m1, m2 = np.minimum(ya, yb) - dy, np.maximum(ya, yb) + dy
    centre, half, g_lo, g_hi = zone
    out = np.zeros(len(pairs), dtype=bool)
    for phi, a, b in zip(*gaps):
        # the arcs [φ + t1, φ + t2] and [centre − half, centre + half] (mod 360°) meet
        start = centre - half
        meet = (np.mod(start - (phi + t1), 360.0) <= t2 - t1) | (np.mod(phi + t1 - start, 360.0) <= 2 * half)
        out |= meet & (m1 + a < g_hi) & (m2 + b > g_lo)
    return out


def _zone(lo, hi, phases):
    """The phase arc (centre, half-width, degrees) and gain range (dB) of the bands ``lo``, ``hi``
    (n_phi, k) over the grid ``phases``: the forbidden region of one point, as a box."""
    some = np.any(~np.isnan(lo), axis=1)
    if not some.any():
        return None
    s = np.sort(np.mod(phases[some], 360.0))
    if s.size == 1:
        centre, half = s[0], 1.0
    else:
        gaps_ = np.diff(np.r_[s, s[0] + 360.0])        # the largest empty arc is the complement
        j = int(np.argmax(gaps_))
        first, last = s[(j + 1) % s.size], s[j]
        span = np.mod(last - first, 360.0)
        centre, half = first + 0.5 * span, 0.5 * span + 1.0
    with np.errstate(invalid="ignore"):
        return centre, half, float(np.nanmin(lo)), float(np.nanmax(hi))


class _Segments:
    """The segments between neighbouring template points (``pairs`` of rows of ``X0``, normalised
    parameters) at frequency index ``i``, split adaptively: :meth:`refine` halves, round after
    round, every segment whose two ends lie more than h apart on the Nichols chart (degrees and dB
    relative to the nominal), so that new plants go where the template is sparse (a fold of the
    template, a corner where the phase turns fast), not evenly in parameter space."""

    def __init__(self, plant, tpl, i, X0, pairs):
        self.plant, self.w, self.p0 = plant, tpl.w[i:i + 1], tpl.nominal_values[i]
        self.lo = np.array([plant.ranges[k][0] for k in plant.names])
        self.span = np.array([np.ptp(plant.ranges[k]) for k in plant.names])
        x, y = tpl.relative_phase_deg[i], tpl.mag_db[i] - tpl.mag_db[i, tpl.nominal]
        self.A, self.B = X0[pairs[:, 0]], X0[pairs[:, 1]]
        self.za = np.c_[x[pairs[:, 0]], y[pairs[:, 0]]]
        self.zb = np.c_[x[pairs[:, 1]], y[pairs[:, 1]]]

    def refine(self, h: float, budget: int):
        """Split until no segment is longer than ``h`` or ``budget`` new plants were added (then
        ``complete`` is False). Returns their values, continuous relative phases (degrees) and
        normalised parameters (n, p)."""
        P_all, rel_all, X_all, used = [], [], [], 0
        self.complete = True
        if len(self.A):  # as many splits as the spacing needs, within MAX_SPLITS
            d = np.hypot(*(self.zb - self.za).T)
            budget = int(np.clip(np.sum(np.ceil(d / h) - 1) * 1.5, budget, max(budget, MAX_SPLITS)))
        while len(self.A):
            d = np.hypot(*(self.zb - self.za).T)
            long = np.flatnonzero(d > h)
            if not long.size:
                break
            if used >= budget:
                self.complete = False
                break
            long = long[np.argsort(-d[long])[:budget - used]]
            mid = 0.5 * (self.A[long] + self.B[long])
            P = self.plant.response(self.w, {k: self.lo[j] + self.span[j] * mid[:, j]
                                             for j, k in enumerate(self.plant.names)})[0]
            good = np.isfinite(P) & (P != 0)
            long, mid, P = long[good], mid[good], P[good]
            if not long.size:
                break
            ref = 0.5 * (self.za[long, 0] + self.zb[long, 0])
            principal = np.angle(P / self.p0, deg=True)
            zm = np.c_[principal + 360.0 * np.rint((ref - principal) / 360.0), 20 * np.log10(np.abs(P / self.p0))]
            # each split segment becomes (a, mid) in place and (mid, b) appended
            self.A, self.B = np.vstack([self.A, mid]), np.vstack([self.B, self.B[long]])
            self.za, self.zb = np.vstack([self.za, zm]), np.vstack([self.zb, self.zb[long]])
            self.B[long], self.zb[long] = mid, zm
            P_all.append(P)
            rel_all.append(zm[:, 0])
            X_all.append(mid)
            used += P.size
        if not P_all:
            return np.zeros(0, dtype=complex), np.zeros(0), np.zeros((0, self.A.shape[1]))
        return np.concatenate(P_all), np.concatenate(rel_all), np.vstack(X_all)


class _Samples:
    """The new plants of each refinement level at each frequency index of template ``tpl``: the
    box samples (:func:`_box_params`, drawn once a level for every frequency) and the adaptive
    splits of that frequency's segments between neighbouring template points (:class:`_Segments`),
    with their values and continuous phases relative to the nominal (degrees).

    The box samples' phases follow the nearest template point in the normalised parameter box when
    the template's parameters are known (``X0``), else the plant's own phase following from low
    frequency."""

    def __init__(self, plant, tpl, sampling, X0, pairs, points, rng):
        self.plant, self.tpl = plant, tpl
        self.sampling, self.X0, self.pairs, self.points, self.rng = sampling, X0, pairs, points, rng
        self._box, self._values, self._segments, self.complete = {}, {}, {}, {}
        self._tree = None

    def level(self, k, i, relevant=None):
        """(P, rel, X): the plants new at level ``k`` at frequency index ``i``, their values and
        continuous phases relative to the nominal (degrees), arrays (n,), and their normalised
        parameters (n, p); ``relevant``: which of the pairs to refine there (default all)."""
        plant, tpl = self.plant, self.tpl
        budget = self.points * 2 ** (k - 1)
        if k not in self._box:
            self._box[k] = _box_params(plant, self.sampling, k, budget // 2, self.rng)
        if (k, i) not in self._values:
            new = self._box[k]
            w = tpl.w[i:i + 1]
            P = plant.response(w, new)[0]
            good = np.isfinite(P) & (P != 0)
            p0 = tpl.nominal_values[i]
            principal = np.angle(P / p0, deg=True)
            if self.X0 is not None:
                if self._tree is None:
                    from scipy.spatial import cKDTree

                    self._tree = cKDTree(self.X0)
                ref = tpl.relative_phase_deg[i, self._tree.query(_normalised(plant, new))[1]]
            else:
                ref = plant._relative_phase(w, new)[0] + np.angle(plant.response(w, {})[0, 0] / p0, deg=True)
            rel = principal + 360.0 * np.rint((ref - principal) / 360.0)
            P, rel, X = P[good], rel[good], _normalised(plant, new)[good]
            if self.pairs is not None and len(self.pairs):
                if i not in self._segments:
                    pairs = self.pairs if relevant is None else self.pairs[relevant]
                    self._segments[i] = _Segments(plant, tpl, i, self.X0, pairs) if len(pairs) else None
                if self._segments[i] is not None:
                    Ps, rs, Xs = self._segments[i].refine(SPACING / 2 ** min(k - 1, 2), budget)
                    P, rel, X = np.r_[P, Ps], np.r_[rel, rs], np.vstack([X, Xs])
            seg = self._segments.get(i)
            self.complete[(k, i)] = seg is None or seg.complete
            self._values[(k, i)] = (P, rel, X)
        return self._values[(k, i)]


def _box_anchor(plant, tpl, rng):
    """For a template whose points' parameters are unknown: a template of its nominal and the box's
    corners (random ones beyond 8 parameters) with their continuous phases relative to that
    nominal, and their normalised parameters, to refine from (the box's edges join the corners)."""
    from .uncertainty import Template

    V = plant.vertices() if len(plant.names) <= 8 else plant.random(256, seed=int(rng.integers(2 ** 31)))
    if len(plant.names) > 8:
        V = {k: np.where(v > np.mean(plant.ranges[k]), *plant.ranges[k][::-1]) for k, v in V.items()}
    P = plant.response(tpl.w, V)
    p0 = tpl.nominal_values[:, None]
    offset = np.angle(plant.response(tpl.w, {}) / p0, deg=True)
    rel = plant._relative_phase(tpl.w, V) + offset
    anchor = Template(tpl.w, np.hstack([p0, P]), 0, None, tpl.nominal_phase_deg, np.hstack([np.zeros_like(offset), rel]))
    X = np.vstack([_normalised(plant, {k: [plant.nominal[k]] for k in plant.names}), _normalised(plant, V)])
    return anchor, X


def _template_params(plant, tpl):
    """The template's parameter samples normalised to the box (n, p), or None if not known."""
    if not tpl.params or set(tpl.params) != set(plant.names) or not plant.names:
        return None
    if any(np.shape(tpl.params[k]) != (tpl.n,) for k in plant.names):
        return None
    return _normalised(plant, tpl.params)


def _normalised(plant, params):
    """Parameter samples (dict of arrays) as rows normalised to the box, (n, p)."""
    lo = np.array([plant.ranges[k][0] for k in plant.names])
    span = np.array([np.ptp(plant.ranges[k]) or 1.0 for k in plant.names])
    return (np.column_stack([np.asarray(params[k], dtype=float) for k in plant.names]) - lo) / span


def _converged(prev, new, rtol):
    """Per new gap (rows r, edges a, b): whether it lies in a gap of ``prev`` with both edges within
    rtol·width of that gap's, and how far its lower and upper edges moved from that gap's (dB, ≥ 0;
    inf where no gap of ``prev`` holds it). prev, new = (r, a, b) arrays."""
    pr, pa, pb = prev
    nr, na, nb = new
    ok = np.zeros(nr.size, dtype=bool)
    move = np.full((nr.size, 2), np.inf)
    for g in range(nr.size):
        tol = rtol * (nb[g] - na[g])
        holds = np.flatnonzero((pr == nr[g]) & (pa <= na[g] + 1e-9) & (pb >= nb[g] - 1e-9))
        if holds.size:
            h = holds[0]
            move[g] = max(na[g] - pa[h], 0.0), max(pb[h] - nb[g], 0.0)
            ok[g] = move[g].max() <= tol
    return ok, move


def confirm_gaps(bs, plant=None, levels: int = LEVELS, rtol: float = RTOL, points: int = POINTS,
                 seed: int = 0, warn: bool = False, **options):
    """The bound set ``bs`` with every gap confirmed on denser templates of ``plant``.

    ``plant``: the :class:`~qftedu.UncertainPlant` the bound's template samples (default: the one
    recorded on the template by :meth:`~qftedu.UncertainPlant.template`); without one, or without
    gaps, ``bs`` is returned unchanged. For templates built by hand give the plant: the template's
    points are kept and the family's are added. ``levels``: refinements at most; ``rtol``: how
    little (a fraction of its width) a gap's edges may move between two levels to be confirmed;
    ``points``: new plants of the first level (doubled each level); ``seed``: of the random
    draws; ``warn``: issue a :class:`GapWarning` when a gap could not be confirmed (it is closed
    and listed in ``gap_check.unconfirmed`` either way); ``options``: the bound constructor's own
    (``max_points``, ``scan_step_db``).

    Returns a new BoundSet with the refined bands at the phases that had gaps (false gaps closed,
    unconfirmed ones closed too: forbidden, conservative), its exact off-grid evaluation extended
    to the new plants at the phases whose nearest grid phase was refined (elsewhere the bands are
    the template's, and so is the evaluation), and ``gap_check`` (a :class:`GapCheck`) saying what
    was done.
    """
    from .bounds import BoundSet, _check_feasible

    tpl = bs.template
    plant = plant if plant is not None else getattr(tpl, "plant", None)
    if plant is None or tpl is None or bs.kind not in _kinds():
        return bs
    if tpl.w.shape != bs.w.shape or not np.allclose(tpl.w, bs.w, rtol=1e-9):   # e.g. BoundSet.at
        idx = [np.flatnonzero(np.isclose(tpl.w, w, rtol=1e-9)) for w in bs.w]
        if any(not k.size for k in idx):
            return bs
        tpl = tpl.at(np.array([k[0] for k in idx]))
    # the cheap check: the phases with two or more bands
    rows = [np.flatnonzero(np.count_nonzero(~np.isnan(lo), axis=1) >= 2) if lo.shape[1] > 1
            else np.zeros(0, dtype=int) for lo in bs.lo]
    rows = [r if r.size and _row_gaps(bs.lo[i][r], bs.hi[i][r])[0].size else r[:0] for i, r in enumerate(rows)]
    f = [i for i, r in enumerate(rows) if r.size]
    if not f:
        return bs
    options = {k: v for k, v in options.items() if v is not None}
    sampling = getattr(tpl, "sampling", None) if plant is getattr(tpl, "plant", None) else None
    X0 = _template_params(plant, tpl)
    rng = np.random.default_rng(seed)
    anchor = tpl
    if X0 is None and plant.names:   # points of unknown parameters: refine along the box's edges
        anchor, X0 = _box_anchor(plant, tpl, rng)
    pairs = None if X0 is None else _neighbour_pairs(X0, 2 * len(plant.names), 2 * points, rng)
    samples = _Samples(plant, anchor, sampling, X0, pairs, points, rng)
    check = GapCheck()
    lo_all, hi_all, extra = list(bs.lo), list(bs.hi), {}
    for i in f:
        r = rows[i]
        out_lo, out_hi, extra[i], n, level = _refine_frequency(bs, tpl, i, r, samples, levels, rtol, options, check)
        k = max(bs.lo[i].shape[1], max(len(a) for a in out_lo))
        lo_i = np.full((bs.phases.size, k), np.nan)
        hi_i = np.full((bs.phases.size, k), np.nan)
        lo_i[:, :bs.lo[i].shape[1]], hi_i[:, :bs.hi[i].shape[1]] = bs.lo[i], bs.hi[i]
        for j, (a, b) in enumerate(zip(out_lo, out_hi)):
            lo_i[r[j]], hi_i[r[j]] = np.nan, np.nan
            lo_i[r[j], :len(a)], hi_i[r[j], :len(b)] = a, b
        used = np.any(~np.isnan(lo_i), axis=0)
        used[0] = True
        lo_all[i], hi_all[i] = lo_i[:, used], hi_i[:, used]
        check.refined.append({"w": float(bs.w[i]), "phases": bs.phases[r].copy(), "points": n, "levels": level})
    parent = bs

    def direct(i, L0):
        # exact over the template, and near the refined phases (nearest grid phase) over the new
        # plants too: elsewhere the bands are the template's own, and direct evaluation agrees
        ok = parent._direct(i, L0)
        near = np.isin(parent.grid_index(np.angle(L0, deg=True), nearest=True), rows[i]) if extra.get(i) else None
        if near is not None and near.any():
            for b in extra[i]:
                ok[near] &= b._direct(0, L0[near])
        return ok

    _check_feasible(bs.kind, bs.w, lo_all, hi_all)
    out = BoundSet(bs.kind, bs.w, bs.phases, lo_all, hi_all, direct, tpl, bs.spec)
    out.gap_check = check
    if check.unconfirmed and warn:
        w0, ph0, a0, b0 = check.unconfirmed[0]
        warnings.warn(
            f"{bs.kind} bound: {len(check.unconfirmed)} gap(s) not confirmed after {levels} refinements "
            f"of the template (the first at ω = {w0:g} rad/s, phase {ph0:g}°, |L0| {a0:.2f} to {b0:.2f} dB): "
            "closed (forbidden) to be safe; see .gap_check", GapWarning, stacklevel=3)
    return out


def _climb(f, X, h0: float = 1 / 16, h_min: float = 1e-8, iters: int = 600):
    """Local maxima of ``f`` by compass search from each row of X (the unit box, (n, p)):
    ``f(Y, rows)`` gives the values (NaN as −inf) of points Y (m, p) for the searches ``rows``
    (m,), each search keeping its own objective. The best of the steps ±h along each axis is taken
    if it improves (the next step then twice as long, up to h0), else h is halved, until h < h_min.
    Returns the rows reached and their values."""
    X = np.clip(np.array(X, dtype=float), 0.0, 1.0)
    n, p = X.shape

    def g(Y, rows):
        v = f(Y, rows)
        return np.where(np.isnan(v), -np.inf, v)

    fx = g(X, np.arange(n))
    h = np.full(n, h0)
    E = np.vstack([np.eye(p), -np.eye(p)])
    for _ in range(iters):
        a = np.flatnonzero(h >= h_min)
        if not a.size:
            break
        T = np.clip(X[a, None, :] + h[a, None, None] * E[None], 0.0, 1.0)
        ft = g(T.reshape(-1, p), np.repeat(a, 2 * p)).reshape(a.size, 2 * p)
        j = np.argmax(ft, axis=1)
        best = ft[np.arange(a.size), j]
        up = best > fx[a]
        X[a[up]], fx[a[up]] = T[up, j[up]], best[up]
        h[a[up]] = np.minimum(2.0 * h[a[up]], h0)
        h[a[~up]] *= 0.5
    return X, fx


#: The questions a local search asks of a plant's forbidden intervals [lo, hi] (dB, (n, 2)) about a
#: value v (dB): how high a band starting at or below v reaches (a gap's lower edge), how low (as
#: minus its start) a band reaching at or above v starts (the upper edge), and how deep inside a
#: band v lies (> 0: v forbidden).
#: Arrays broadcast: lo, hi (..., 2) and v (..., 1) give (...).
_QUESTIONS = (
    lambda lo, hi, v: np.max(np.where(lo <= v, hi, -np.inf), axis=-1),
    lambda lo, hi, v: np.max(np.where(hi >= v, -lo, -np.inf), axis=-1),
    lambda lo, hi, v: np.max(np.where(np.isnan(lo), -np.inf, np.minimum(v - lo, hi - v)), axis=-1),
)


def _prefix_top(key, order_by, owner, k: int, at):
    """For prefixes of the entries sorted by ``order_by``, the first ``at[j]`` entries for each j: the
    indices (into the unsorted entries) of the entries with the ``k`` largest ``key`` among them, one
    per ``owner`` (its best), −1 where fewer; (len(at), k). One sweep through the sorted entries,
    stopping at the longest prefix asked for."""
    order = np.argsort(order_by, kind="stable")
    keys, owners = key[order].tolist(), owner[order].tolist()
    at = np.asarray(at, dtype=int)
    best = np.full((at.size, k), -1)
    asked = np.argsort(at, kind="stable")
    stops, p = at[asked].tolist(), 0
    vals, own, idx = [], [], []           # the top so far, by descending key
    for m in range(len(keys) + 1):
        while p < len(stops) and stops[p] == m:
            best[asked[p], :len(idx)] = idx
            p += 1
        if p == len(stops) or m == len(keys):
            break
        v, o = keys[m], owners[m]
        if o in own:
            j = own.index(o)
            if v <= vals[j]:
                continue
            del vals[j], own[j], idx[j]
        elif len(vals) == k and v <= vals[-1]:
            continue
        j = 0
        while j < len(vals) and vals[j] >= v:
            j += 1
        vals.insert(j, v), own.insert(j, o), idx.insert(j, m)
        del vals[k:], own[k:], idx[k:]
    return np.where(best >= 0, order[np.maximum(best, 0)], -1)


def _best_starts(kind: int, lo, hi, values):
    """The candidates (rows of lo, hi: (c, 2) intervals, dB, NaN where absent) to start the local
    searches of question ``kind`` (see :data:`_QUESTIONS`) from, for each value (dB): the STARTS
    with the best answers. Up to TABLE_CELLS (values × candidates), straight from the table of
    answers; beyond, without it: kind 0 ranks the intervals that start at or below v by their top,
    kind 1 those that reach v or above by their bottom (both exact); kind 2 (how deep inside a band
    v lies; v sits in a gap of these very intervals, so every interval lies below or above it) takes
    the best of both rankings by its own score. Returns (indices (q, STARTS), whether each is a real
    candidate)."""
    values = np.asarray(values, dtype=float)
    flat_lo, flat_hi = lo.ravel(), hi.ravel()
    real = np.flatnonzero(~np.isnan(flat_lo) & ~np.isnan(flat_hi))
    if not real.size:
        return np.zeros((values.size, STARTS), dtype=int), np.zeros((values.size, STARTS), dtype=bool)
    if values.size * lo.shape[0] <= TABLE_CELLS:
        absent = np.isnan(lo) | np.isnan(hi)
        table = _QUESTIONS[kind](np.where(absent, np.nan, lo)[None], np.where(absent, np.nan, hi)[None],
                                 values[:, None, None])
        top = np.argsort(-np.where(np.isnan(table), -np.inf, table), axis=1, kind="stable")[:, :STARTS]
        fine = np.take_along_axis(table, top, axis=1) > -np.inf      # (NaN compares False)
        pad = STARTS - top.shape[1]
        return np.pad(top, ((0, 0), (0, pad))), np.pad(fine, ((0, 0), (0, pad)))
    L, H, owner = flat_lo[real], flat_hi[real], real // lo.shape[1]
    picks = []
    if kind in (0, 2):   # entries with L <= v: a prefix of the order by L; the largest H among them
        picks.append(_prefix_top(H, L, owner, STARTS, np.searchsorted(np.sort(L), values, side="right")))
    if kind in (1, 2):   # entries with H >= v: a prefix of the order by -H; the largest -L among them
        picks.append(_prefix_top(-L, -H, owner, STARTS, np.searchsorted(np.sort(-H), -values, side="right")))
    top = np.concatenate(picks, axis=1)
    if kind == 2 and top.size:   # the best STARTS of both rankings by the depth score itself, once each
        e = np.where(top >= 0, top, 0)
        score = np.where(top >= 0, np.minimum(values[:, None] - L[e], H[e] - values[:, None]), -np.inf)
        top = np.take_along_axis(top, np.argsort(-score, axis=1, kind="stable"), axis=1)
        who = np.where(top >= 0, owner[np.where(top >= 0, top, 0)], -1)
        again = np.zeros(top.shape, dtype=bool)
        for c in range(1, top.shape[1]):
            again[:, c] = np.any(who[:, :c] == who[:, c:c + 1], axis=1)
        top = np.where(again, -1, top)
        top = np.take_along_axis(top, np.argsort(top < 0, axis=1, kind="stable"), axis=1)[:, :STARTS]
    fine = top >= 0
    return np.where(fine, real[np.where(fine, top, 0)] // lo.shape[1], 0), fine


class _PointFamily:
    """The forbidden intervals of |L0| (dB) that the plants of the family (normalised parameters X)
    put at given nominal phases, for a per-point spec at frequency ``w`` (rad/s)."""

    def __init__(self, bs, i, plant, p0):
        self.kind, self.W, self.plant, self.p0 = bs.kind, float(np.atleast_1d(bs.spec)[i]), plant, p0
        self.w = bs.w[i:i + 1]
        self.lo = np.array([plant.ranges[k][0] for k in plant.names])
        self.span = np.array([np.ptp(plant.ranges[k]) for k in plant.names])

    def values(self, X):
        X = np.atleast_2d(X)
        return self.plant.response(self.w, {k: self.lo[j] + self.span[j] * X[:, j]
                                            for j, k in enumerate(self.plant.names)})[0]

    def intervals(self, P, phase_deg):
        """(lo, hi) (..., 2): the intervals of plants of values P at phases (degrees; P and phases
        broadcast together to (...)), NaN where absent (also for a plant undefined there)."""
        from .bounds import _point_intervals

        P, phase_deg = np.broadcast_arrays(P, phase_deg)
        good = np.isfinite(P) & (P != 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            l1, h1, l2, h2 = _point_intervals(self.kind, self.W, np.where(good, P, 1.0), self.p0, phase_deg)
        lo, hi = np.stack([l1, l2], axis=-1), np.stack([h1, h2], axis=-1)
        lo[~good], hi[~good] = np.nan, np.nan
        return lo, hi


def _polish(family, phases, rows, Xc):
    """Polish the gaps of rows of a per-point spec's bands (nominal phases ``phases``, degrees;
    ``rows``: (s, e) band arrays, dB) by local searches over the parameter box from the best of the
    candidate plants (normalised parameters Xc): how high the bands below each gap reach, how low
    those above start, and whether any plant forbids points inside it. The plants found are added
    and the rows asked again, until a round moves no edge of a row by more than EDGE_TOL_DB (the
    row's gaps are confirmed) or ROUNDS ran (not confirmed). All rows' searches run together.
    Returns (rows, found (normalised parameters (m, p)), confirmed (bool per row))."""

    phases = np.asarray(phases, dtype=float)
    rows, n = list(rows), len(rows)
    sure, open_ = np.zeros(n, dtype=bool), np.ones(n, dtype=bool)
    def banded(X, P):   # per row: the candidates with a band at its phase, and their intervals
        lo, hi = family.intervals(P[None, :], phases[:, None])
        some = ~np.all(np.isnan(lo), axis=2)
        return [(X[m], a[m], b[m]) for m, a, b in zip(some, lo, hi)]

    cand = banded(Xc, family.values(Xc))
    found = []
    for _ in range(ROUNDS):
        gaps, q = {}, []     # q: (row, question, value)
        for r in np.flatnonzero(open_):
            s, e = rows[r]
            _, ga, gb = _row_gaps(s[None, :], e[None, :])
            if not ga.size:
                open_[r], sure[r] = False, True
                continue
            gaps[r] = (ga, gb)
            q += [(r, 0, a) for a in ga] + [(r, 1, b) for b in gb]
            q += [(r, 2, m) for a, b in zip(ga, gb) for m in np.linspace(a, b, PROBES + 2)[1:-1]]
        if not q:
            break
        q_row = np.array([r for r, _, _ in q])
        q_kind = np.array([k for _, k, _ in q])
        q_val = np.array([v for _, _, v in q], dtype=float)
        starts, owner = [], []
        for r in gaps:   # each question's best candidates, a row's questions of a kind at once
            for k in range(3):
                j = np.flatnonzero((q_row == r) & (q_kind == k))
                Xr, lo_r, hi_r = cand[r]
                top, fine = _best_starts(k, lo_r, hi_r, q_val[j])
                starts.append(Xr[top[fine]])
                owner.append(np.broadcast_to(j[:, None], top.shape)[fine])
        owner = np.concatenate(owner)

        def f(Y, searches):
            j = owner[searches]
            lo, hi = family.intervals(family.values(Y), phases[q_row[j]])
            out = np.full(len(Y), -np.inf)
            for k in range(3):
                m = q_kind[j] == k
                if m.any():
                    out[m] = _QUESTIONS[k](lo[m], hi[m], q_val[j][m][:, None])
            return out

        Xs, fs = _climb(f, np.vstack(starts)) if owner.size else (np.zeros((0, Xc.shape[1])), np.zeros(0))
        keep = np.isfinite(fs)
        new, new_row = Xs[keep], q_row[owner[keep]]
        found.append(new)
        Pn = family.values(new)
        for r, (ga, gb) in gaps.items():
            mine = new_row == r
            nlo, nhi = family.intervals(Pn[mine], np.full(np.count_nonzero(mine), phases[r]))
            s, e = rows[r]
            s2, e2 = _merged(s, e, nlo, nhi)
            _, na, nb = _row_gaps(s2[None, :], e2[None, :])
            rows[r] = (s2, e2)
            if na.size == ga.size and np.all(np.abs(na - ga) <= EDGE_TOL_DB) and np.all(np.abs(nb - gb) <= EDGE_TOL_DB):
                open_[r], sure[r] = False, True
        # every row's candidates gain the plants found (for any row)
        cand = [tuple(np.vstack([c, m]) for c, m in zip(old, more)) for old, more in zip(cand, banded(new, Pn))]
        if not open_.any():
            break
    return rows, (np.vstack(found) if found else Xc[:0]), sure


def _refine_frequency(bs, tpl, i, r, samples, levels, rtol, options, check):
    """Refine frequency ``i`` of bound set ``bs`` (template ``tpl``) at its rows (phases) ``r`` with gaps. Returns the rows' new bands
    (lists of arrays), the bound sets whose exact evaluation the result adds, the number of plants
    used and the levels run; records the gaps in ``check``.

    Per-point specs (margin, sensitivity, disturbance, effort) are unions over the plants, so each
    level adds the bands of its new plants alone to the rows' bands; the tracking spread couples
    every pair of plants, so it is recomputed on the whole refined template."""
    from .bounds import _padded, _union
    from .uncertainty import Template

    w, ph = float(bs.w[i]), bs.phases[r]
    per_point = bs.kind != "tracking"
    opts = dict(options)
    if per_point and "max_points" in opts:
        opts["max_points"] = np.iinfo(np.int64).max    # the new plants alone: no outline reduction
    orig = _row_gaps(bs.lo[i][r], bs.hi[i][r])         # rows index r
    out_lo, out_hi = list(bs.lo[i][r]), list(bs.hi[i][r])
    prev, active = orig, np.unique(orig[0])
    cur_lo, cur_hi = bs.lo[i][r][active], bs.hi[i][r][active]
    streak = np.zeros(active.size, dtype=int)   # levels running at which a row's gaps held still
    relevant = None
    if bs.kind in ("margin", "sensitivity") and samples.pairs is not None and len(samples.pairs):
        one = Template(tpl.w[i:i + 1], tpl.nominal_values[i:i + 1][None, :], 0, None, tpl.nominal_phase_deg[i:i + 1])
        zlo, zhi, _ = _rebuild(bs, i, one, bs.phases, opts)
        zone = _zone(zlo, zhi, bs.phases)
        if zone is not None and np.isfinite(zone[2]) and np.isfinite(zone[3]):
            relevant = _relevant_pairs(samples.tpl, i, samples.pairs, (ph[orig[0]], orig[1], orig[2]), zone)
    pts, rel = tpl.points[i], tpl.relative_phase_deg[i]
    extra, n, level = [], tpl.n, 0
    # per-point specs over a parameter box: the gaps are polished by local search from the samples
    family = (_PointFamily(bs, i, samples.plant, tpl.nominal_values[i])
              if per_point and samples.X0 is not None and samples.plant.names else None)
    cand, found = [samples.X0] if family is not None else [], []
    for level in range(1, levels + 1):
        P, R, X = samples.level(level, i, relevant)
        n += P.size
        cand.append(X)
        if per_point:   # the nominal (already counted) and the new plants
            t = Template(tpl.w[i:i + 1], np.r_[tpl.nominal_values[i], P][None, :], 0, None,
                         tpl.nominal_phase_deg[i:i + 1], np.r_[0.0, R][None, :])
            lo, hi, b = _rebuild(bs, i, t, ph[active], opts)
            lo, hi = _union(np.hstack([cur_lo, lo]), np.hstack([cur_hi, hi]))
            extra.append(b)
        else:
            pts, rel = np.r_[pts, P], np.r_[rel, R]
            t = Template(tpl.w[i:i + 1], pts[None, :], tpl.nominal, None, tpl.nominal_phase_deg[i:i + 1], rel[None, :])
            lo, hi, b = _rebuild(bs, i, t, ph[active], opts)
            extra = [b]
        extra = [b for b in extra if b is not None]
        cur = _row_gaps(lo, hi)                          # rows index active
        ok, move = _converged((np.searchsorted(active, prev[0]), prev[1], prev[2]), cur, rtol)
        # a row is done when its gaps closed, or held still (within rtol) at two levels running:
        # one level that happens to add no plant near a gap must not confirm it
        still = np.ones(active.size, dtype=bool)
        still[cur[0][~ok]] = False
        # (a level counts only if it split every segment down to its spacing within the budget)
        streak = np.where(still, streak + 1, 0) if samples.complete[(level, i)] else np.where(still, streak, 0)
        has_gap = np.zeros(active.size, dtype=bool)
        has_gap[cur[0]] = True
        final = level == levels
        moving = has_gap & (streak < 2) & (not final)
        if family is not None:   # the rows done with sampling: polished, all together
            ks = np.flatnonzero(~moving)
            polished, fx, sure = _polish(family, ph[active[ks]], [
                _close_narrow(lo[k][~np.isnan(lo[k])], hi[k][~np.isnan(hi[k])], check, w, ph[active[k]])
                for k in ks], np.vstack(cand))
            found.append(fx)
            for k, (s, e), ok_k in zip(ks, polished, sure):
                # (the plants a polishing finds in a false gap may leave a dust of slivers there)
                s, e = _close_narrow(s, e, check, w, ph[active[k]])
                _, ga, gb = _row_gaps(s[None, :], e[None, :])
                if not ok_k:   # closed, to be safe
                    s, e = _merged(s, e, ga, gb)
                (check.kept if ok_k else check.unconfirmed).extend(
                    (w, float(ph[active[k]]), float(a), float(b)) for a, b in zip(ga, gb))
                out_lo[active[k]], out_hi[active[k]] = s, e
        for k in range(active.size):
            if moving[k] or family is not None:
                continue
            g = cur[0] == k
            bad = g & (~ok | (streak[k] < 2))           # not held still at two levels running
            good = g & ~bad
            # a confirmed gap gives up, at each edge, as much as that edge moved at the last level
            # (the sampling error left is about that or less); an unconfirmed one is closed
            a = np.r_[cur[1][bad], cur[1][good], cur[2][good] - move[good, 1]]
            b = np.r_[cur[2][bad], cur[1][good] + move[good, 0], cur[2][good]]
            s, e = _close_narrow(*_merged(lo[k], hi[k], a, b), check, w, ph[active[k]])
            kept = _row_gaps(s[None, :], e[None, :])
            check.kept.extend((w, float(ph[active[k]]), float(a), float(b)) for a, b in zip(kept[1], kept[2]))
            thin = cur[2][bad] - cur[1][bad] < MIN_GAP_DB
            check.narrow.extend(
                (w, float(ph[active[k]]), float(a), float(b)) for a, b in zip(cur[1][bad][thin], cur[2][bad][thin]))
            check.unconfirmed.extend((w, float(ph[active[k]]), float(a), float(b))
                                     for a, b in zip(cur[1][bad][~thin], cur[2][bad][~thin]))
            out_lo[active[k]], out_hi[active[k]] = s, e
        if not moving.any():
            break
        sel = moving[cur[0]]
        prev = (active[cur[0][sel]], cur[1][sel], cur[2][sel])
        active, cur_lo, cur_hi, streak = active[moving], lo[moving], hi[moving], streak[moving]
    if found and sum(len(x) for x in found):   # the plants the polishing found, for the exact evaluation
        Pf = family.values(np.vstack(found))
        Pf = Pf[np.isfinite(Pf) & (Pf != 0)]
        t = Template(tpl.w[i:i + 1], np.r_[tpl.nominal_values[i], Pf][None, :], 0, None,
                     tpl.nominal_phase_deg[i:i + 1], np.r_[0.0, np.angle(Pf / tpl.nominal_values[i], deg=True)][None, :])
        b = _rebuild(bs, i, t, ph, opts)[2]
        extra += [b] if b is not None else []
    # the sparse template's gaps with no refined gap inside were false
    fin = _row_gaps(*_padded(out_lo, out_hi))
    # (nor were those whose refined gaps were closed unconfirmed, or as narrow)
    shut_at: dict = {}
    for wu, p, ua, ub in check.unconfirmed + check.narrow:
        if wu == w:
            shut_at.setdefault(p, []).append((ua, ub))
    for j, a, b in zip(*orig):
        inside = np.any((fin[0] == j) & (fin[1] >= a - 1e-9) & (fin[2] <= b + 1e-9))
        shut = any(a - 1e-9 <= ua and ub <= b + 1e-9 for ua, ub in shut_at.get(ph[j], ()))
        if not inside and not shut:
            check.closed.append((w, float(ph[j]), float(a), float(b)))
    return out_lo, out_hi, extra, n, level

