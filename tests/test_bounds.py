"""QFT bounds against brute force: every template point evaluated at each nominal-loop value."""
import control
import numpy as np
import pytest

from qftedu import Template, UncertainPlant, bounds, specs

s = control.tf("s")
W_DESIGN = np.array([0.1, 0.5, 1, 2, 5, 10, 15, 100])
T_U = 0.6584 * (s + 30) / (s ** 2 + 4 * s + 19.752)
T_L = 120 / ((s + 3) * (s + 4) * (s + 10))


def horowitz_template(n=4):
    plant = UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), k=(1, 10), a=(1, 10))
    return plant.template(W_DESIGN, "edges", n=n)


def acc_template():
    """ACC benchmark k/(s²(s² + 2k)): near 1–2 rad/s its template comes in pieces."""
    plant = UncertainPlant(lambda s, k: k / (s ** 2 * (s ** 2 + 2 * k)), nominal={"k": 1.0}, k=(0.5, 2.0))
    return plant.template(np.array([0.5, 1.2, 1.6, 3.0]), "grid", n=60)


def closed_loop(kind, L, p, p0, L0):
    return {"margin": np.abs(L / (1 + L)), "sensitivity": np.abs(1 / (1 + L)),
            "input disturbance": np.abs(p / (1 + L)), "control effort": np.abs(L0 / p0 / (1 + L))}[kind]


def brute(kind, tpl, i, L0, W):
    """Does L0 meet the spec for every template point? Direct evaluation, independent of bounds.py."""
    p = tpl.points[i][None, :]
    p0 = tpl.nominal_values[i]
    L = L0[:, None] * p / p0
    return np.all(closed_loop(kind, L, p, p0, L0[:, None]) <= W, axis=1)


def random_L0(rng, n, on_grid):
    ph = rng.uniform(-360, 0, n)
    if on_grid:
        ph = np.round(ph)
    return 10 ** (rng.uniform(-50, 60, n) / 20) * np.exp(1j * np.radians(ph))


def agree_away_from_edges(b, tpl, truth, rng, n=2000, edge_db=0.02, grids=(True, False)):
    """satisfied() equals the brute-force truth wherever the truth does not change within ±edge_db,
    for L0 at phases on the bound's grid and (by default) off it."""
    checked = 0
    for i in range(len(b.w)):
        for on_grid in grids:
            L0 = random_L0(rng, n, on_grid)
            t = truth(i, L0)
            firm = (t == truth(i, L0 * 10 ** (edge_db / 20))) & (t == truth(i, L0 * 10 ** (-edge_db / 20)))
            rows = np.ones((len(b.w), n), dtype=complex)
            rows[i] = L0
            got = b.satisfied(rows)[i]
            assert np.array_equal(got[firm], t[firm]), (b.kind, b.w[i], on_grid)
            checked += firm.sum()
    return checked


@pytest.mark.parametrize("kind, make, W", [
    ("margin", bounds.margin, 1.2),
    ("margin", bounds.margin, 0.9),
    ("sensitivity", bounds.sensitivity, 0.5),
    ("sensitivity", bounds.sensitivity, 2.0),
    ("input disturbance", bounds.input_disturbance, 0.05),
    ("control effort", bounds.control_effort, 3.0),
])
@pytest.mark.parametrize("which", ["horowitz", "acc"])
def test_point_bounds_against_brute_force(kind, make, W, which):
    tpl = horowitz_template() if which == "horowitz" else acc_template()
    b = make(tpl, W)
    rng = np.random.default_rng(1)
    assert agree_away_from_edges(b, tpl, lambda i, L0: brute(kind, tpl, i, L0, W), rng) > 10000


def test_acc_template_in_pieces_gives_several_bands():
    tpl = acc_template()
    b = bounds.margin(tpl, 1.2)
    i = int(np.flatnonzero(np.isclose(b.w, 1.6))[0])
    bands = np.sum(~np.isnan(b.lo[i]), axis=1)
    assert bands.max() >= 2  # several forbidden bands at one phase
    # the template really is in two pieces there: phases near 0° and near 180° relative
    rel = np.abs(tpl.relative_phase_deg[i])
    assert np.any(rel < 10) and np.any(rel > 170)


def test_weights_as_arrays_and_transfer_functions():
    tpl = horowitz_template()
    W_tf = specs.sensitivity_weight(-20, 6, 2.0)
    W_arr = specs.weight_on(W_tf, tpl.w)
    a, b = bounds.sensitivity(tpl, W_tf), bounds.sensitivity(tpl, W_arr)
    for i in range(len(tpl.w)):
        np.testing.assert_array_equal(np.isnan(a.lo[i]), np.isnan(b.lo[i]))
    rng = np.random.default_rng(3)
    assert agree_away_from_edges(a, tpl, lambda i, L0: brute("sensitivity", tpl, i, L0, W_arr[i]), rng) > 5000


def spread_truth(tpl, delta):
    def truth(i, L0):
        L = L0[:, None] * tpl.points[i][None, :] / tpl.nominal_values[i]
        T = 20 * np.log10(np.abs(L / (1 + L)))
        return T.max(axis=1) - T.min(axis=1) <= delta[i]
    return truth


def test_tracking_against_brute_force():
    tpl = horowitz_template().at(W_DESIGN <= 10)
    b = bounds.tracking(tpl, T_U, T_L)
    delta = specs.allowed_spread_db(T_U, T_L, tpl.w)
    np.testing.assert_allclose(delta[1:], [0.26, 1.03, 3.72, 10.55, 9.76], atol=0.005)  # the reference spreads
    rng = np.random.default_rng(5)
    assert agree_away_from_edges(b, tpl, spread_truth(tpl, delta), rng) > 10000


def test_tracking_on_a_large_template_uses_the_outline():
    plant = UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), k=(1, 10), a=(1, 10))
    tpl = plant.template([1.0, 2.0, 5.0], "random", n=2000)
    b = bounds.tracking(tpl, T_U, T_L)
    delta = specs.allowed_spread_db(T_U, T_L, tpl.w)
    rng = np.random.default_rng(6)
    # the outline reduction is exact up to its raster: compare away from edges by 0.1 dB
    assert agree_away_from_edges(b, tpl, spread_truth(tpl, delta), rng, n=1500, edge_db=0.1, grids=(True,)) > 3000


def test_bisection_agrees_with_exact_where_single_valued():
    tpl = horowitz_template().at(W_DESIGN <= 10)
    exact = bounds.tracking(tpl, T_U, T_L)
    bis = bounds.tracking_bisection(tpl, T_U, T_L)
    for i in range(len(tpl.w)):
        single = np.sum(~np.isnan(exact.lo[i]), axis=1) == 1
        diff = np.abs(exact.stay_above_db(i)[single] - bis[i][single])
        assert single.mean() > 0.85 and np.nanmax(diff) < 0.01


def test_u_contour_is_the_stretched_m_contour():
    plant = UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), k=(1, 10), a=(1, 10))
    u = bounds.u_contour(1.2, plant=plant)
    assert u.delta_db == pytest.approx(40.0, abs=1e-3)
    j = int(np.flatnonzero(u.phases == -180)[0])
    assert u.hi[0][j, 0] == pytest.approx(15.563, abs=1e-3)        # top of the 1.2 M-contour
    assert u.lo[0][j, 0] == pytest.approx(-5.265 - 40.0, abs=0.01)  # bottom stretched by 40 dB
    u2 = bounds.u_contour(1.2, delta_db=40.0)
    np.testing.assert_allclose(u2.hi[0], u.hi[0], atol=1e-6)


def test_combine_is_the_intersection_of_specs():
    tpl = horowitz_template()
    m = bounds.margin(tpl, 1.2)
    t = bounds.tracking(tpl.at(W_DESIGN <= 10), T_U, T_L)
    c = bounds.combine(m, t)
    np.testing.assert_array_equal(c.w, W_DESIGN)
    rng = np.random.default_rng(9)
    L0 = np.stack([random_L0(rng, 500, False) for _ in W_DESIGN])
    got = c.satisfied(L0)
    want = m.satisfied(L0)
    want[W_DESIGN <= 10] &= t.satisfied(L0[W_DESIGN <= 10])
    np.testing.assert_array_equal(got, want)


def test_errors_name_the_problem():
    tpl = horowitz_template()
    with pytest.raises(ValueError, match="below the lower bound at ω = "):
        bounds.tracking(tpl.at(W_DESIGN <= 10), T_L * 0.5, T_L)
    with pytest.raises(ValueError, match="positive linear magnitude"):
        bounds.margin(tpl, -1.2)
    with pytest.raises(ValueError, match="one row per design frequency"):
        bounds.margin(tpl, 1.2).satisfied(np.ones(3))
    with pytest.raises(bounds.InfeasibleSpecError, match="ω = "):
        bounds.sensitivity(tpl, 1e-12)  # |S| ≤ −240 dB needs more than 200 dB of loop gain


def test_large_templates_are_reduced_exactly():
    """A 3000-point template: margin and sensitivity from the outline plus the critical fill agree
    with brute force over all 3000 points, including where the template covers −1."""
    plant = UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), k=(1, 10), a=(1, 10))
    tpl = plant.template([0.5, 2.0, 10.0], "random", n=3000)
    rng = np.random.default_rng(11)
    for kind, make, W in [("margin", bounds.margin, 1.2), ("sensitivity", bounds.sensitivity, 0.7)]:
        b = make(tpl, W)
        truth = lambda i, L0: brute(kind, tpl, i, L0, W)  # noqa: E731
        assert agree_away_from_edges(b, tpl, truth, rng, n=3000, edge_db=0.1, grids=(True,)) > 6000


@pytest.mark.parametrize("kind, make, W", [("input disturbance", bounds.input_disturbance, 0.05),
                                            ("control effort", bounds.control_effort, 0.8)])
def test_disturbance_bounds_of_large_templates_are_reduced_exactly(kind, make, W):
    """A 3000-point template: input-disturbance and control-effort bounds from the outline plus
    the critical fill agree with brute force over 5,400 other plants of the same box (plants off
    the template), at random loops on and off the phase grid."""
    plant = UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), k=(1, 10), a=(1, 10))
    w = [0.5, 2.0, 10.0]
    # the template: random plants and the box's outline (the filled region's edge, sampled densely)
    rand, edges = plant.template(w, "random", n=2400), plant.template(w, "edges", n=150)
    tpl = Template(rand.w, np.hstack([rand.points, edges.points]), 0)
    assert tpl.n > 400 and all(len(c) < tpl.n for c in tpl.boundary_indices())   # the reduced path
    other, fine = plant.template(w, "random", n=3000, seed=7), plant.template(w, "edges", n=600)
    dense = Template(other.w, np.hstack([other.points, fine.points]), 0)
    b = make(tpl, W)
    rng = np.random.default_rng(13)
    truth = lambda i, L0: brute(kind, dense, i, L0, W)  # noqa: E731
    assert agree_away_from_edges(b, tpl, truth, rng, n=600, edge_db=0.1) > 1000


def test_critical_fill_for_a_template_around_the_critical_point():
    """A disk template (multiplicative uncertainty 0.9) around P0: where the disk covers −1 only
    interior points reach it, so the outline reduction needs the critical fill."""
    from qftedu import DiskUncertainty
    tpl = DiskUncertainty(1 / (s + 1), 0.9).template([1.0], n=120, rings=10)
    b = bounds.margin(tpl, 1.2, max_points=100)  # force the outline reduction
    rng = np.random.default_rng(12)
    assert agree_away_from_edges(b, tpl, lambda i, L0: brute("margin", tpl, i, L0, 1.2), rng, n=4000) > 5000


def test_bound_set_at_selects_frequencies():
    tpl = horowitz_template()
    m = bounds.margin(tpl, 1.2)
    sub = m.at([2, 7])
    np.testing.assert_array_equal(sub.w, W_DESIGN[[2, 7]])
    rng = np.random.default_rng(4)
    L0 = np.stack([random_L0(rng, 300, False), random_L0(rng, 300, True)])
    full = np.ones((len(W_DESIGN), 300), dtype=complex)
    full[[2, 7]] = L0
    np.testing.assert_array_equal(sub.satisfied(L0), m.satisfied(full)[[2, 7]])


def test_clearance_says_how_far_to_move():
    tpl = horowitz_template()
    b = bounds.combine(bounds.margin(tpl, 1.2), bounds.tracking(tpl.at(W_DESIGN <= 10), T_U, T_L))
    rng = np.random.default_rng(21)
    L0 = np.stack([random_L0(rng, 400, True) for _ in W_DESIGN])
    c = b.clearance_db(L0)
    sat = b.satisfied(L0)
    np.testing.assert_array_equal(c > 0, sat | (c == 0))
    # inside a band: moving by |c| + 0.01 dB up or down gets out; by |c| − 0.01 dB in both does not
    i, k = np.nonzero((c < -0.05) & np.isfinite(c))
    a = np.where(np.isfinite(c), np.abs(c), 0.0)
    out = b.satisfied(L0 * 10 ** ((a + 0.01) / 20)) | b.satisfied(L0 * 10 ** (-(a + 0.01) / 20))
    still = ~b.satisfied(L0 * 10 ** ((a - 0.01) / 20)) & ~b.satisfied(L0 * 10 ** (-(a - 0.01) / 20))
    assert len(i) > 100 and out[i, k].all() and still[i, k].all()


def test_union_of_intervals_against_merging_one_row_at_a_time():
    rng = np.random.default_rng(30)
    for _ in range(300):
        rows, m = rng.integers(1, 12), rng.integers(1, 15)
        lo = np.round(rng.normal(0, 3, (rows, m)))
        hi = lo + np.round(rng.uniform(0, 4, (rows, m)))        # touching and zero-width intervals too
        lo[rng.random((rows, m)) < 0.1] = -np.inf
        hi[rng.random((rows, m)) < 0.1] = np.inf
        absent = rng.random((rows, m)) < rng.random()
        lo[absent] = hi[absent] = np.nan
        starts, ends = bounds._union(lo, hi)
        for r in range(rows):
            merged = []
            for a, b in sorted((a, b) for a, b in zip(lo[r], hi[r]) if not np.isnan(a)):
                if merged and a <= merged[-1][1]:
                    merged[-1][1] = max(merged[-1][1], b)
                else:
                    merged.append([a, b])
            k = len(merged)
            assert starts.shape[1] >= max(k, 1)
            np.testing.assert_array_equal(starts[r, :k], [a for a, _ in merged])
            np.testing.assert_array_equal(ends[r, :k], [b for _, b in merged])
            assert np.isnan(starts[r, k:]).all() and np.isnan(ends[r, k:]).all()


def test_extremal_pairs_give_the_spread_of_a_dense_gain_sweep():
    """At every phase and every gain of a dense sweep, the largest ratio |T_a|/|T_b| over the
    envelope pairs (a, b) is the spread max|T|/min|T| over the whole template (ties within rounding)."""
    rng = np.random.default_rng(31)
    phases = np.concatenate([np.linspace(-360, 0, 41), -180 + np.linspace(-5, 5, 21)])
    base = np.exp(rng.normal(0, 0.5, 40) + 1j * rng.normal(0, 0.5, 40))
    ratios = [horowitz_template(16).points[i] / horowitz_template(16).nominal_values[i] for i in (2, 4)]
    ratios += [np.exp(rng.normal(0, 1, 150) + 1j * rng.normal(0, 1, 150)),
               np.concatenate([base, base * (1 + 1e-15 * rng.normal(size=40)), np.conj(base)]),  # near-ties
               10 ** np.linspace(-1, 1, 60) + 0j,                                                # a vertical line
               np.exp(0.3 * np.exp(1j * np.linspace(0, 2 * np.pi, 80, endpoint=False)))]        # a ring
    gains = 10 ** (np.arange(-60.0, 60.0, 0.05) / 20)
    for ratio in ratios:
        ratio = np.unique(ratio)
        r, a, b = bounds._extremal_pairs(np.abs(ratio), np.angle(ratio), phases)
        assert np.bincount(r).max() <= 2 * ratio.size + 2   # at most about n pairs a phase, not n²
        for k in range(phases.size):
            L = gains[:, None] * np.exp(1j * np.radians(phases[k])) * ratio[None, :]
            T = np.abs(L / (1 + L))
            want = T.max(axis=1) / T.min(axis=1)
            got = np.max(T[:, a[r == k]] / T[:, b[r == k]], axis=1)
            np.testing.assert_allclose(got, want, rtol=1e-9)


def test_near_critical_phase_finds_the_entries_within_the_window():
    rng = np.random.default_rng(32)
    phi = np.radians(np.linspace(-720, 360, 271))
    for spread, hw in [(0.3, 0.9), (4.0, 0.2), (12.0, 1.5), (1.0, 3.0)]:
        theta = rng.normal(0, spread, 300)
        r, j = bounds._near_critical_phase(phi, theta, hw)
        got = np.zeros((phi.size, theta.size), dtype=bool)
        got[r, j] = True
        assert r.size == got.sum()                                  # no entry twice
        d = np.abs(np.mod(phi[:, None] + theta[None, :], 2 * np.pi) - np.pi)   # from −180°
        assert got[d < hw - 1e-12].all() and not got[d > hw + 1e-12].any()


@pytest.mark.parametrize("spec, W", [(bounds.margin, 1.2), (bounds.margin, 1.02), (bounds.sensitivity, 1.5)])
def test_point_bounds_from_the_entries_near_the_critical_phase_are_those_of_all_entries(spec, W, monkeypatch):
    tpl = horowitz_template(16)
    wide = UncertainPlant(lambda s, c: 1 / ((s / c) ** 2 + 0.1 * s / c + 1) ** 2, nominal=dict(c=2),
                          c=(0.5, 2)).template([0.8, 1.5, 2.5], "grid", n=300)   # phases over 360°
    for t in (tpl, wide):
        fast = spec(t, W)
        monkeypatch.setattr(bounds, "_forbidden_half_width", lambda a, b, c: np.pi)
        every = spec(t, W)
        monkeypatch.undo()
        for x, y in zip(fast.lo + fast.hi, every.lo + every.hi):
            np.testing.assert_array_equal(x, y)


def test_critical_fill_of_a_piece_beyond_180_degrees_of_relative_phase():
    """A template in two pieces, the second at relative phases 200°…260° (continuous phase, as
    UncertainPlant.template gives), far larger than the M-contour: where it covers −1, the reduced
    bound (outline plus critical fill) forbids it, as brute force over the sample does."""
    g = np.linspace(0, 1, 40)
    U, V = (a.ravel() for a in np.meshgrid(g, g))
    ph = np.concatenate([20 * U, 200 + 150 * U])
    db = np.concatenate([10 * V, -20 + 40 * V])
    ph[0] = db[0] = 0.0
    pts = 10 ** (db / 20) * np.exp(1j * np.radians(ph))
    tpl = Template([1.0], pts[None, :], 0, None, [-90.0], ph[None, :])
    b = bounds.margin(tpl, 1.2, max_points=100)
    # L0 puts the second piece's centre (275°, 0 dB) on −1: arg L0 = −180° − 275° = −455° ≡ −95°
    L0 = np.array([np.exp(1j * np.radians(-95.0))])
    Lp = L0[:, None] * pts[None, :]
    assert np.abs(Lp / (1 + Lp)).max() > 1.2 and not b.satisfied(L0)[0]
    rng = np.random.default_rng(14)
    assert agree_away_from_edges(b, tpl, lambda i, L0: brute("margin", tpl, i, L0, 1.2), rng, n=3000,
                                 edge_db=0.1, grids=(True,)) > 2000


def test_bands_off_grid_are_the_bands_computed_fresh(monkeypatch):
    """The off-grid band cache (BoundSet._bands_off_grid) answers what a fresh computation at those
    phases gives: for repeated, unsorted and duplicate phases, at every frequency, across a cache
    that fills and is cleared, and on a bound set that never cached anything."""
    from qftedu.cases import horowitz

    tpl = horowitz.plant.template(horowitz.frequencies, "edges", n=6)
    cached = bounds.margin(tpl, 1.2)
    fresh = bounds.margin(tpl, 1.2)
    monkeypatch.setattr(bounds, "_OFF_GRID_CACHE", 25)        # cleared several times below
    rng = np.random.default_rng(7)
    for _ in range(12):
        i = int(rng.integers(tpl.w.size))
        ph = rng.uniform(-360.0, 0.0, int(rng.integers(1, 9)))
        ph = np.r_[ph, ph[:2]]                                   # duplicates, out of order
        lo, hi = cached._bands_off_grid(i, ph)
        want_lo, want_hi = fresh._bands(i, ph)
        want = bounds._padded(list(want_lo), list(want_hi))
        k = max(lo.shape[1], want[0].shape[1])
        pad = lambda a: np.pad(a, ((0, 0), (0, k - a.shape[1])), constant_values=np.nan)  # noqa: E731
        assert np.array_equal(pad(lo), pad(want[0]), equal_nan=True)
        assert np.array_equal(pad(hi), pad(want[1]), equal_nan=True)
        assert len(cached.__dict__["_off_grid"]) <= 25 + ph.size
