"""Property tests of qftedu.bounds against brute force (Hypothesis; see tests/properties.py).

The independent truth is always the closed-loop quantity evaluated directly over the template's
plants (and, for the outline reduction, over a much denser sample of the same region), never the
bound's own output. A verdict is compared only where it is firm: where the truth is the same with
|L0| moved by ±EDGE_DB (0.01 dB) — a bound's edge is a set of measure zero, and rounding there is
not an error. Regression tests named after the reproductions (B3, B10, B11, C2) are at the end.
"""
import os

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from properties import FUZZ, counted
from qftedu import Template, bounds

EDGE_DB = 0.01
#: The expensive properties (templates of 400+ points, gain sweeps) run a fifth of the profile's
#: examples under ``make test``, and all of them under ``make fuzz``.
EXAMPLES = int(os.environ.get("QFTEDU_EXAMPLES", "200"))
EXPENSIVE = settings(max_examples=EXAMPLES if FUZZ else max(1, EXAMPLES // 5))
#: The Terasoft QFT toolbox demo's phase grid (0:−5:−30, −150:−5:−210, −320:−5:−360).
TOOLBOX_GRID = np.r_[np.arange(0, -31, -5), np.arange(-150, -211, -5), np.arange(-320, -361, -5)].astype(float)


# ----------------------------------------------------------------------------------------------
# generators


def cloud(rng, n, shape, span_deg, span_db):
    """Relative Nichols coordinates (degrees, dB) of n points: a uniform cloud, a line, a ring or
    several clusters (a template in pieces)."""
    if shape == "cloud":
        return rng.uniform(-0.5, 0.5, n) * span_deg, rng.uniform(-0.5, 0.5, n) * span_db
    if shape == "line":
        t = rng.uniform(-0.5, 0.5, n)
        return t * span_deg, t * span_db
    if shape == "ring":
        a = rng.uniform(0, 2 * np.pi, n)
        return 0.5 * span_deg * np.cos(a), 0.5 * span_db * np.sin(a)
    k = int(rng.integers(2, 5))                       # clusters
    centres = rng.uniform(-0.5, 0.5, (k, 2)) * [span_deg, span_db]
    which = rng.integers(0, k, n)
    return (centres[which, 0] + rng.normal(0, 0.03 * span_deg + 0.5, n),
            centres[which, 1] + rng.normal(0, 0.03 * span_db + 0.2, n))


def template_from(ph, db, p0_phase, p0_db, w=1.0):
    """A one-frequency Template of points at relative (phase, dB) from a nominal (column 0)."""
    ph, db = np.r_[0.0, ph], np.r_[0.0, db]
    pts = 10 ** ((p0_db + db) / 20) * np.exp(1j * np.radians(p0_phase + ph))
    return Template([w], pts[None, :], 0, None, [p0_phase], ph[None, :])


@st.composite
def point_templates(draw, n_min=2, n_max=120):
    """Random point templates (the template is exactly its points)."""
    seed = draw(st.integers(0, 2 ** 32 - 1))
    n = draw(st.integers(n_min, n_max))
    shape = draw(st.sampled_from(["cloud", "line", "ring", "clusters"]))
    span_deg = draw(st.floats(0.0, 300.0))
    span_db = draw(st.floats(0.0, 40.0))
    p0_phase = draw(st.floats(-360.0, 0.0))
    p0_db = draw(st.floats(-40.0, 40.0))
    rng = np.random.default_rng(seed)
    tpl = template_from(*cloud(rng, n, shape, span_deg, span_db), p0_phase, p0_db)
    tpl.recipe = f"point_templates: {dict(seed=seed, n=n, shape=shape, span_deg=span_deg, span_db=span_db, p0_phase=p0_phase, p0_db=p0_db)}"
    return tpl


def warped_box(u, v, geo):
    """A smooth one-to-one map of the unit square to relative Nichols coordinates (degrees, dB):
    the filled region a parameter box's template covers."""
    span_deg, span_db, shear, e1, e2, dx, dy = geo
    return (dx + span_deg * (u + e1 * v * v) + shear * v, dy + span_db * (v + e2 * u * u))


def box_samples(geo, n, per_side):
    """The box's n × n grid and ``per_side`` points along each side (its outline sampled densely)."""
    g = np.linspace(0, 1, n)
    U, V = np.meshgrid(g, g)
    e = np.linspace(0, 1, per_side)
    u = np.concatenate([U.ravel(), e, e, np.zeros_like(e), np.ones_like(e)])
    v = np.concatenate([V.ravel(), np.zeros_like(e), np.ones_like(e), e, e])
    return warped_box(u, v, geo)


@st.composite
def region_templates(draw):
    """A dense sample (401 to ~1,600 points: the outline-reduction path) of one or two filled
    regions, and a denser sample of the same regions (the truth: 4× the points inside, 2× on the
    outline). Returns (template, truth)."""
    pieces = draw(st.integers(1, 2))
    geos = []
    for k in range(pieces):
        geos.append((draw(st.floats(5.0, 120.0)), draw(st.floats(2.0, 30.0)), draw(st.floats(-20.0, 20.0)),
                     draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.3, 0.3)),
                     # a second piece well apart from the first (more than a few raster cells)
                     0.0 if k == 0 else draw(st.sampled_from([-1.0, 1.0])) * draw(st.floats(160.0, 200.0)),
                     0.0 if k == 0 else draw(st.floats(-20.0, 20.0))))
    n = draw(st.integers(15, 20))
    p0_phase = draw(st.floats(-360.0, 0.0))
    p0_db = draw(st.floats(-30.0, 30.0))
    coarse = [box_samples(g, n, 4 * n) for g in geos]
    dense = [box_samples(g, 2 * n, 8 * n) for g in geos]
    ph = np.concatenate([c[0] for c in coarse])
    db = np.concatenate([c[1] for c in coarse])
    # the nominal is the first corner of the first piece (its relative coordinates are 0)
    x0, y0 = warped_box(0.0, 0.0, geos[0])
    tpl = template_from(ph - x0, db - y0, p0_phase, p0_db)
    truth = template_from(np.concatenate([d[0] for d in dense]) - x0,
                          np.concatenate([d[1] for d in dense]) - y0, p0_phase, p0_db)
    return tpl, truth


GRIDS = {
    "default": bounds.PHASES,
    "decreasing": np.linspace(0.0, -360.0, 361),
    "window": np.linspace(-270.0, -90.0, 181),
    "toolbox": TOOLBOX_GRID,
    "shifted": np.linspace(0.0, 360.0, 73),
    "single": np.array([-180.0]),
}


@st.composite
def phase_grids(draw):
    """Phase grids (degrees): the default, decreasing, a window, the toolbox grid, shifted by 360°,
    a single phase, or random ones (uneven, unsorted, windows anywhere, repeats)."""
    kind = draw(st.sampled_from(list(GRIDS) + ["random", "random window"]))
    if kind in GRIDS:
        return GRIDS[kind]
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    if kind == "random":
        ph = np.round(rng.uniform(-720, 360, int(rng.integers(1, 60))), int(rng.integers(0, 3)))
    else:
        a = rng.uniform(-540, 180)
        ph = np.sort(a + rng.uniform(0, rng.uniform(1, 200), int(rng.integers(2, 60))))[::int(rng.choice([-1, 1]))]
    return ph


def loops(rng, phases, n, mag_db=(-30.0, 30.0)):
    """n nominal-loop values: half on grid phases (shifted by multiples of 360°), half at random
    phases; gains uniform in mag_db (dB)."""
    k = n // 2
    on = rng.choice(phases, k) + 360.0 * rng.integers(-1, 2, k)
    ph = np.concatenate([on, rng.uniform(-360, 0, n - k)])
    return 10 ** (rng.uniform(*mag_db, n) / 20) * np.exp(1j * np.radians(ph))


# ----------------------------------------------------------------------------------------------
# the truths: closed-loop quantities over a template's points


def quantity(kind, tpl, L0):
    """The closed-loop quantity over the template for each L0, compared with the spec: margin
    |T|, sensitivity |S|, input disturbance |P S|, control effort |K S| (max over plants), tracking
    spread max 20log|T| − min 20log|T| (dB)."""
    p = tpl.points[0][None, :]
    p0 = tpl.nominal_values[0]
    L = L0[:, None] * p / p0
    if kind == "tracking":
        T = 20 * np.log10(np.abs(L / (1 + L)))
        return T.max(axis=1) - T.min(axis=1)
    return {"margin": lambda: np.abs(L / (1 + L)), "sensitivity": lambda: np.abs(1 / (1 + L)),
            "input disturbance": lambda: np.abs(p / (1 + L)),
            "control effort": lambda: np.abs(L0[:, None] / p0 / (1 + L))}[kind]().max(axis=1)


def truth(kind, tpl, L0, spec):
    return quantity(kind, tpl, L0) <= spec


def firm(verdict, L0):
    """The L0 whose verdict is the same with |L0| moved by ±EDGE_DB."""
    up, down = verdict(L0 * 10 ** (EDGE_DB / 20)), verdict(L0 * 10 ** (-EDGE_DB / 20))
    t = verdict(L0)
    return t, (t == up) & (t == down)


def assert_agrees(b, verdict, L0):
    t, ok = firm(verdict, L0)
    got = b.satisfied(L0[None, :])[0]
    bad = np.flatnonzero(ok & (got != t))
    assert bad.size == 0, (f"{b.kind}: {bad.size} of {ok.sum()} firm loops disagree with brute force, e.g. "
                           f"L0 = {L0[bad[0]]!r} (phase {np.angle(L0[bad[0]], deg=True):.6g}°, "
                           f"{20 * np.log10(abs(L0[bad[0]])):.4g} dB): satisfied {got[bad[0]]}, truth {t[bad[0]]}")


KINDS = ["margin", "sensitivity", "input disturbance", "control effort", "tracking"]


def make_bound(kind, tpl, x, phases):
    """The bound of ``kind`` with a spec scaled to the template (x in [0, 1] picks it), and the
    spec's value for the truth."""
    p0 = abs(tpl.nominal_values[0])
    if kind == "margin":
        spec = 1.02 + 3 * x if x > 0.15 else 0.4 + 3 * x           # M above and below 1
        return bounds.margin(tpl, spec, phases), spec
    if kind == "sensitivity":
        spec = 0.2 + 3 * x
        return bounds.sensitivity(tpl, spec, phases), spec
    if kind == "input disturbance":
        spec = p0 * 10 ** (2 * x - 1)                              # |P0|/10 … 10|P0|
        return bounds.input_disturbance(tpl, spec, phases), spec
    if kind == "control effort":
        spec = 10 ** (2 * x - 1) / p0                             # relative to 1/|P0|
        return bounds.control_effort(tpl, spec, phases), spec
    spec = 0.5 + 20 * x                                            # tracking δ, dB
    return bounds.tracking(tpl, 10 ** (spec / 20), 1.0, phases), spec


# ----------------------------------------------------------------------------------------------
# properties


@pytest.mark.property
@given(kind=st.sampled_from(KINDS), tpl=point_templates(), phases=phase_grids(), x=st.floats(0.0, 1.0),
       seed=st.integers(0, 2 ** 32 - 1))
@counted
def test_satisfied_is_brute_force_on_point_templates(kind, tpl, phases, x, seed):
    try:
        b, spec = make_bound(kind, tpl, x, phases)
    except bounds.InfeasibleSpecError:
        assume(False)
    L0 = loops(np.random.default_rng(seed), phases, 200)
    assert_agrees(b, lambda L: truth(kind, tpl, L, spec), L0)


@pytest.mark.property
@EXPENSIVE
@given(kind=st.sampled_from(KINDS), case=region_templates(), phases=phase_grids(), x=st.floats(0.0, 1.0),
       seed=st.integers(0, 2 ** 32 - 1))
@counted
def test_outline_reduction_is_brute_force_on_filled_regions(kind, case, phases, x, seed):
    """Templates of 401+ points (the outline plus critical-fill path) sampling filled regions; the
    truth is a denser sample of the same regions. Compared where the truth is settled: firm
    (±0.01 dB) over both samples, and the same over both (elsewhere the template's own sampling
    decides, not the bound). "Satisfied" must then be the truth; "forbidden" against the truth only
    where the raster of the critical fill overhangs the region: the critical point within one
    raster cell (degrees, dB) of the template placed at L0 (exact up to the outline raster)."""
    tpl, dense = case
    assert tpl.n > 400
    try:
        b, spec = make_bound(kind, tpl, x, phases)
    except bounds.InfeasibleSpecError:
        assume(False)
    L0 = loops(np.random.default_rng(seed), phases, 100)
    t, ok = firm(lambda L: truth(kind, dense, L, spec), L0)
    t_own, ok_own = firm(lambda L: truth(kind, tpl, L, spec), L0)
    settled = ok & ok_own & (t == t_own)
    got = b.satisfied(L0[None, :])[0]
    missed = np.flatnonzero(settled & got & ~t)
    assert missed.size == 0, (f"{b.kind}: satisfied at L0 = {L0[missed[0]]!r} "
                              f"(phase {np.angle(L0[missed[0]], deg=True):.6g}°), brute force says not")
    _, xe, ye, _, _ = tpl.raster(0)
    cell_deg, cell_db = np.diff(xe).max(), np.diff(ye).max()
    for k in np.flatnonzero(settled & ~got & t):
        L = L0[k] * tpl.points[0] / tpl.nominal_values[0]
        d_deg = np.abs(np.mod(np.angle(L, deg=True), 360.0) - 180.0)
        near = (d_deg <= 1.5 * cell_deg) & (np.abs(20 * np.log10(np.abs(L))) <= 1.5 * cell_db)
        assert near.any(), (f"{b.kind}: forbidden at L0 = {L0[k]!r} (phase {np.angle(L0[k], deg=True):.6g}°), "
                            "brute force says met, and no critical fill is near")


@pytest.mark.property
@given(tpl=point_templates(2, 30), phases=phase_grids(), W=st.floats(0.3, 3.0), seed=st.integers(0, 2 ** 32 - 1))
@counted
def test_bilinear_is_brute_force(tpl, phases, W, seed):
    """|(A + B·G)/(C + D·G)| ≤ W with random complex coefficients per member."""
    rng = np.random.default_rng(seed)
    n = tpl.n
    A, B, C, D = (rng.normal(size=(1, n)) + 1j * rng.normal(size=(1, n)) for _ in range(4))
    p0 = tpl.nominal_values
    try:
        b = bounds.bilinear([1.0], A, B, C, D, W, p0, phases)
    except bounds.InfeasibleSpecError:
        assume(False)

    def verdict(L0):
        G = L0[:, None] / p0[0]
        return np.all(np.abs(A + B * G) <= W * np.abs(C + D * G), axis=1)

    assert_agrees(b, verdict, loops(rng, phases, 150))


@pytest.mark.property
@given(M=st.floats(1.02, 3.0), delta=st.floats(0.0, 60.0), phases=phase_grids(), seed=st.integers(0, 2 ** 32 - 1))
@counted
def test_u_contour_is_brute_force_over_its_segment(M, delta, phases, seed):
    """The U-contour against |T| over the vertical segment of its template (its points every
    0.1 dB), at any phase grid."""
    u = bounds.u_contour(M, delta_db=delta, phases=phases)
    seg = u.template
    L0 = loops(np.random.default_rng(seed), phases, 150, (-80.0, 40.0))
    assert_agrees(u, lambda L: truth("margin", seg, L, M), L0)


@pytest.mark.property
@given(tpl=point_templates(2, 80), phases=phase_grids(), x=st.floats(0.0, 1.0), y=st.floats(0.0, 1.0),
       kinds=st.lists(st.sampled_from(KINDS), min_size=2, max_size=3), order=st.integers(0, 2 ** 32 - 1),
       seed=st.integers(0, 2 ** 32 - 1))
@counted
def test_combined_is_every_spec_at_once(tpl, phases, x, y, kinds, order, seed):
    """combine() of several specs (each on the same grid, some given in another order or shifted by
    360°) is met exactly where every spec is."""
    rng = np.random.default_rng(order)
    parts, specs = [], []
    try:
        for k, kind in enumerate(kinds):
            grid = phases if k == 0 else rng.permutation(phases) + 360.0 * rng.integers(-1, 2, phases.size)
            b, spec = make_bound(kind, tpl, x if k % 2 else y, grid)
            parts.append(b)
            specs.append(spec)
    except bounds.InfeasibleSpecError:
        assume(False)
    c = bounds.combine(*parts)

    def verdict(L0):
        return np.all([truth(kind, tpl, L0, spec) for kind, spec in zip(kinds, specs)], axis=0)

    assert_agrees(c, verdict, loops(np.random.default_rng(seed), phases, 150))


def track_template(seed, n, span_deg, span_db, shape, p0_phase, p0_db):
    """The reproductions' generator (track_search.py): n points, nominal first."""
    rng = np.random.default_rng(seed)
    if shape == "uniform":
        ph, db = rng.uniform(-0.5, 0.5, n) * span_deg, rng.uniform(-0.5, 0.5, n) * span_db
    elif shape == "line":
        t = rng.uniform(0, 1, n)
        ph, db = (t - 0.5) * span_deg, (t - 0.5) * span_db
    else:
        a = rng.uniform(0, 2 * np.pi, n)
        ph, db = 0.5 * span_deg * np.cos(a), 0.5 * span_db * np.sin(a)
    ph[0] = db[0] = 0.0
    pts = 10 ** ((p0_db + db) / 20) * np.exp(1j * np.radians(p0_phase + ph))
    return Template([1.0], pts[None, :], 0, None, [p0_phase], ph[None, :])


NEAR_CRITICAL = np.arange(-190.0, -169.0)


@pytest.mark.property
@given(seed=st.integers(0, 10 ** 6), n=st.integers(40, 120), span_deg=st.floats(0.0, 200.0),
       span_db=st.floats(0.0, 30.0), shape=st.sampled_from(["uniform", "line", "ring"]),
       p0_phase=st.floats(-270.0, -20.0), p0_db=st.floats(-40.0, 40.0), delta=st.floats(0.5, 20.0),
       at=st.integers(0, 2 ** 32 - 1))
@counted
def test_tracking_near_the_critical_point_is_brute_force(seed, n, span_deg, span_db, shape, p0_phase, p0_db,
                                                         delta, at):
    """Loops at grid phases within ±10° of −180° and gains near 0 dB for |L|, where the points
    owning the largest and smallest |T| change fastest (B11)."""
    tpl = track_template(seed, n, span_deg, span_db, shape, p0_phase, p0_db)
    try:
        b = bounds.tracking(tpl, 10 ** (delta / 20), 1.0, NEAR_CRITICAL)
    except bounds.InfeasibleSpecError:
        assume(False)
    rng = np.random.default_rng(at)
    k = 400
    # |L| of some template point within ±10 dB of 1, at a grid phase near −180°
    ratio = tpl.points[0] / tpl.nominal_values[0]
    j = rng.integers(0, tpl.n, k)
    mag = -20 * np.log10(np.abs(ratio[j])) + rng.uniform(-10, 10, k)
    L0 = 10 ** (mag / 20) * np.exp(1j * np.radians(rng.choice(NEAR_CRITICAL, k)))
    assert_agrees(b, lambda L: truth("tracking", tpl, L, delta), L0)


def unchanged_within(verdict, L0, reach_db, step_db=0.01):
    """Whether the truth at each L0 stays the same for every gain within ±reach_db (dB, each its
    own reach) along its phase, swept in step_db steps."""
    out = np.ones(L0.size, dtype=bool)
    t0 = verdict(L0)
    for k in range(L0.size):
        d = np.arange(step_db, reach_db[k], step_db) if np.isfinite(reach_db[k]) else np.arange(step_db, 60.0, 0.05)
        moved = L0[k] * 10 ** (np.concatenate([d, -d]) / 20)
        out[k] = np.all(verdict(moved) == t0[k]) if d.size else True
    return out


@pytest.mark.property
@EXPENSIVE
@given(kind=st.sampled_from(KINDS), tpl=point_templates(2, 40), phases=phase_grids(), x=st.floats(0.0, 1.0),
       seed=st.integers(0, 2 ** 32 - 1), on_grid=st.booleans())
@counted
def test_clearance_is_the_distance_to_the_truth_changing(kind, tpl, phases, x, seed, on_grid):
    """clearance_db's sign agrees with satisfied, and |clearance| is the distance in dB along the
    loop's phase to where the brute-force verdict changes: the truth changes just beyond it (on one
    side, within 1e-9 to 1e-6 dB) and nowhere nearer (a sweep of 0.01 dB steps). At grid phases (stored bands) and off them
    (bands computed at the loop's phase)."""
    try:
        b, spec = make_bound(kind, tpl, x, phases)
    except bounds.InfeasibleSpecError:
        assume(False)
    rng = np.random.default_rng(seed)
    L0 = loops(rng, phases, 6)
    if on_grid:
        L0 = np.abs(L0) * np.exp(1j * np.radians(rng.choice(phases, L0.size)))
    c = b.clearance_db(L0[None, :])[0]
    sat = b.satisfied(L0[None, :])[0]
    verdict = lambda L: truth(kind, tpl, L, spec)  # noqa: E731
    t, ok = firm(verdict, L0)
    assert np.array_equal((c > 0)[ok], sat[ok]) and np.array_equal(sat[ok], t[ok])
    a = np.abs(c)
    edge = ok & np.isfinite(a)
    # just beyond the edge, at steps from 1e-9 to 1e-6 dB: a band can be as thin as 2e-7 dB (a plant
    # whose forbidden region only touches the loop's phase; make fuzz found one), so a single step of
    # 1e-6 dB may jump over it
    flips = np.zeros(edge.sum(), dtype=bool)
    for step in (1e-9, 1e-8, 1e-7, 1e-6):
        beyond = 10 ** ((a[edge] + step * np.maximum(1.0, a[edge])) / 20)
        flips |= (verdict(L0[edge] * beyond) != t[edge]) | (verdict(L0[edge] / beyond) != t[edge])
    assert flips.all(), (c[edge], L0[edge])
    assert unchanged_within(verdict, L0[ok], np.maximum(a[ok] - 1e-6, 0.0)).all()


# ----------------------------------------------------------------------------------------------
# regression tests named after the reproductions (/work/shared/reference/defects/repros.py)


def test_B3_custom_phase_grids_read_the_phase_asked():
    tpl = Template([1.0], [[1.0 + 0j]])
    L0 = np.array([-0.9 + 0j])                         # |T| = 9 > M = 1.2
    rng = np.random.default_rng(1)
    for ph in (np.linspace(-360, 0, 361), np.linspace(0, -360, 361), np.linspace(-270, -90, 181), TOOLBOX_GRID,
               np.array([-240.0, -235.0, -230.0])):
        b = bounds.margin(tpl, 1.2, phases=ph)
        assert not b.satisfied(L0)[0], ph
        L = 10 ** (rng.uniform(-10, 20, 3000) / 20) * np.exp(1j * np.radians(rng.choice(ph, 3000)))
        assert_agrees(b, lambda L: truth("margin", tpl, L, 1.2), L)
    # a loop at −235° on [−240, −235, −230] is read at −235°, not at −230°
    b = bounds.margin(tpl, 1.2, phases=[-240.0, -235.0, -230.0])
    m = np.linspace(-10, 20, 3001)
    at = [10 ** (m / 20) * np.exp(1j * np.radians(ph)) for ph in (-235.0, -230.0)]
    differ = truth("margin", tpl, at[0], 1.2) != truth("margin", tpl, at[1], 1.2)
    assert differ.sum() > 100
    np.testing.assert_array_equal(b.satisfied(at[0][differ][None, :])[0], truth("margin", tpl, at[0][differ], 1.2))
    np.testing.assert_array_equal(b.forbidden_at(0, -235.0, m[differ]), ~truth("margin", tpl, at[0][differ], 1.2))


def test_B3_toolbox_grid_agrees_with_direct_evaluation():
    plant_pts = np.exp(np.random.default_rng(3).normal(0, 0.3, 40) + 1j * np.random.default_rng(4).normal(0, 0.4, 40))
    tpl = Template([1.0], plant_pts[None, :])
    b = bounds.margin(tpl, 1.2, phases=TOOLBOX_GRID)
    rng = np.random.default_rng(0)
    ph = rng.choice(TOOLBOX_GRID, 2000)
    L0 = 10 ** (rng.uniform(-20, 20, 2000) / 20) * np.exp(1j * np.radians(ph))
    assert_agrees(b, lambda L: truth("margin", tpl, L, 1.2), L0)


def test_B3_a_phase_between_grid_phases_is_never_read_at_a_neighbour():
    tpl = Template([1.0], [[1.0 + 0j]])
    b = bounds.margin(tpl, 1.2, phases=[-240.0, -235.0, -230.0])
    assert b.grid_index(-235.0) == 1 and b.grid_index(125.0) == 1 and b.grid_index(-595.0) == 1
    with pytest.raises(ValueError, match="not on the bound's phase grid"):
        b.grid_index(-233.0)
    assert b.grid_index(-233.0, nearest=True) == 1
    # off the grid: forbidden_at and clearance answer at the very phase
    m = np.linspace(-10, 20, 301)
    for ph in (-233.0, -180.0, -100.0):
        L0 = 10 ** (m / 20) * np.exp(1j * np.radians(ph))
        want = ~truth("margin", tpl, L0, 1.2)
        firm_ = (want == ~truth("margin", tpl, L0 * 10 ** (EDGE_DB / 20), 1.2)) & (
            want == ~truth("margin", tpl, L0 * 10 ** (-EDGE_DB / 20), 1.2))
        np.testing.assert_array_equal(b.forbidden_at(0, ph, m)[firm_], want[firm_])
        c = b.clearance_db(L0[None, :])[0]
        np.testing.assert_array_equal((c > 0)[firm_], ~want[firm_])


def test_B3_single_phase_empty_and_invalid_grids():
    tpl = Template([1.0, 2.0], [[1.0 + 0j, 2.0 + 0.5j], [0.5j, 0.3 + 0.4j]])
    b = bounds.margin(tpl, 1.2, phases=[-180.0])
    L0 = np.array([[-0.9 + 0j, 0.5 + 0.5j], [-1.1 + 0j, 3.0 + 0j]])
    want = np.stack([truth("margin", tpl.at(i), L0[i], 1.2) for i in range(2)])
    np.testing.assert_array_equal(b.satisfied(L0), want)
    for bad, msg in (([], "non-empty"), ([np.nan, -180.0], "finite"), ([-180.0, np.inf], "finite"),
                     ([[-180.0]], "1-D")):
        with pytest.raises(ValueError, match=msg):
            bounds.margin(tpl, 1.2, phases=bad)
    # repeated phases (modulo 360° too) are allowed: equal phases have equal bands
    r = bounds.margin(tpl, 1.2, phases=[-180.0, -180.0, 180.0, -90.0])
    for i in range(2):
        np.testing.assert_array_equal(r.lo[i][0], r.lo[i][1])
        np.testing.assert_allclose(r.lo[i][0], r.lo[i][2], rtol=1e-12)


def test_B3_combine_grids_equal_modulo_360_in_another_order():
    rng = np.random.default_rng(5)
    tpl = Template([1.0], np.exp(rng.normal(0, 0.3, (1, 30)) + 1j * rng.normal(0, 0.5, (1, 30))))
    a = bounds.margin(tpl, 1.2)
    perm = rng.permutation(bounds.PHASES.size)
    s = bounds.sensitivity(tpl, 2.0, phases=bounds.PHASES[perm] + 360.0)
    c = bounds.combine(a, s)
    L0 = loops(rng, bounds.PHASES, 2000)
    assert_agrees(c, lambda L: truth("margin", tpl, L, 1.2) & truth("sensitivity", tpl, L, 2.0), L0)
    with pytest.raises(ValueError, match="different phase grids"):
        bounds.combine(a, bounds.margin(tpl, 1.2, phases=TOOLBOX_GRID))


def test_B11_tracking_near_the_critical_point():
    tpl = track_template(15440, 94, 10.764203760444534, 6.6107961831783415, "uniform", -226.02352472874242,
                         24.96756053246189)
    delta = 18.5052274615276
    b = bounds.tracking(tpl, 10 ** (delta / 20), 1.0)
    L0 = 10 ** (0.5 / 20) * np.exp(1j * np.radians(176.0))
    assert quantity("tracking", tpl, np.array([L0]))[0] > 34.0          # brute force: 34.6 dB > 18.5 dB
    assert not b.satisfied(np.array([L0]))[0]
    assert not b.satisfied(np.array([L0 * np.exp(1j * np.radians(0.3))]))[0]   # off the grid


def test_C2_bound_cases_raise_clear_errors():
    from qftedu import UncertainPlant
    tp4 = UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), k=(1, 10), a=(1, 10)).template([0.5, 1, 2, 5], "edges", n=4)
    b = bounds.margin(tp4, 1.2, phases=np.array([-180.0]))
    L0 = np.full(4, -0.5 + 0.1j)
    want = np.array([truth("margin", tp4.at(i), L0[i:i + 1], 1.2)[0] for i in range(4)])
    np.testing.assert_array_equal(b.satisfied(L0), want)
    with pytest.raises(ValueError, match="phase grid must be a non-empty"):
        bounds.margin(tp4, 1.2, phases=np.array([]))
    with pytest.raises(TypeError, match="combine takes BoundSets; argument 0 is a int"):
        bounds.combine(1)
    with pytest.raises(TypeError, match="argument 1 is a str"):
        bounds.combine(b, "margin")
    with pytest.raises(ValueError, match="at least one"):
        bounds.combine()


def test_B10_bilinear_refuses_invalid_frequencies_and_weights():
    for w, msg in (([np.nan], "nan"), ([-1.0], "-1"), ([0.0], "0"), ([], "at least 1 frequency")):
        with pytest.raises(ValueError, match=f"frequencies.*{msg}"):
            bounds.bilinear(w, 0, 1, 1, 1, 1.2, np.ones(len(w)))
    with pytest.raises(ValueError, match="W must be a positive"):
        bounds.bilinear([1.0], 0, 1, 1, 1, np.nan, [1.0])
    with pytest.raises(ValueError, match="p0 must be finite"):
        bounds.bilinear([1.0, 2.0], 0, 1, 1, 1, 1.2, [1.0, np.nan])
    with pytest.raises(ValueError, match="coefficient B is not finite at ω = 2"):
        bounds.bilinear([1.0, 2.0], 0, [1.0, np.inf], 1, 1, 1.2, [1.0, 1.0])
    with pytest.raises(ValueError, match="coefficient A must have one row per frequency"):
        bounds.bilinear([1.0, 2.0], np.ones((3, 2)), 1, 1, 1, 1.2, [1.0, 1.0])


def test_weights_and_steps_that_are_not_numbers_name_the_problem():
    tpl = Template([1.0, 2.0], [[1.0 + 0j, 2.0 + 0.5j], [0.5j, 0.3 + 0.4j]])
    for fn in (bounds.margin, bounds.sensitivity, bounds.input_disturbance, bounds.control_effort):
        with pytest.raises(ValueError, match="positive linear magnitude.*ω = 2"):
            fn(tpl, np.array([1.2, np.nan]))
    with pytest.raises(ValueError, match="positive linear magnitude"):
        bounds.tracking(tpl, np.nan, 1.0)
    with pytest.raises(ValueError, match="step_db"):
        bounds.u_contour(1.2, delta_db=10.0, step_db=0.0)
    with pytest.raises(ValueError, match="delta_db"):
        bounds.u_contour(1.2, delta_db=np.nan)
