"""Gaps in bounds from sparse templates, confirmed on denser ones (qftedu.gaps).

Truth: brute force over a dense sampling of the parameter box (its edges, an interior grid and
random draws), max over the plants of the closed-loop quantity at the nominal loop L0 in question.
"""
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from properties import counted, examples
from qftedu import Template, UncertainPlant, bounds, gaps
from qftedu.cases import horowitz as hz
from qftedu.cases import toolbox_example1 as ex
from qftedu.gaps import GapCheck, GapWarning, confirm_gaps, gaps_at

W5 = np.array([5.0])


def _L0(mag_db, phase_deg):
    return 10 ** (mag_db / 20) * np.exp(1j * np.radians(phase_deg))


def _max_T(plant, w, params, L0, p0):
    P = plant.response([w], params)[0]
    L = L0 * P / p0
    return float(np.max(np.abs(L / (1 + L))))


def _dense(plant, n_edge=200, n_random=5000, n_grid=0, seed=11):
    parts = [plant.edges(n_edge), plant.random(n_random, seed=seed)] + ([plant.grid(n_grid)] if n_grid else [])
    return {k: np.concatenate([q[k] for q in parts]) for k in plant.names}


# ---- the toolbox's example 1 ------------------------------------------------------------------

def test_toolbox_example1_brute_force_numbers():
    """The issue's numbers: at ω = 5 rad/s, L0 = 2.1 dB ∠−235°, max|T| = 1.192 over the toolbox's
    40 cases (meets M = 1.2) but 1.2208 over 1,600 cases on the same four box edges."""
    p0 = ex.plant.response(W5, {})[0, 0]
    L0 = _L0(2.1, -235.0)
    assert _max_T(ex.plant, 5.0, ex.cases(10), L0, p0) == pytest.approx(1.1920, abs=5e-4)
    assert _max_T(ex.plant, 5.0, ex.cases(400), L0, p0) == pytest.approx(1.2208, abs=5e-4)
    assert len(ex.cases(10)["k"]) == 41       # the 40 cases and the nominal (their case 21) first
    assert ex.plant.response(W5, {})[0, 0] == pytest.approx(ex.plant.response(W5, {k: v[21] for k, v in ex.cases(10).items()})[0, 0])


def test_toolbox_example1_false_gap_is_closed():
    tpl = ex.template(W5)
    L0 = np.array([_L0(2.1, -235.0)])
    sparse = bounds.margin(tpl, ex.margin, confirm_gaps=False)
    assert sparse.satisfied(L0)[0]                   # the trap: the 40 cases allow it
    phases, lo, hi = gaps_at(sparse, 0)
    assert np.any((phases == -235.0) & (lo < 2.1) & (2.1 < hi))
    refined = bounds.margin(tpl, ex.margin, confirm_gaps=True)
    assert not refined.satisfied(L0)[0]
    assert isinstance(refined.gap_check, GapCheck)
    assert any(g[1] == -235.0 and g[2] < 2.1 < g[3] for g in refined.gap_check.closed)
    assert refined.gap_check.refined[0]["w"] == 5.0 and -235.0 in refined.gap_check.refined[0]["phases"]
    # and by brute force the refined verdict is right
    p0 = tpl.nominal_values[0]
    assert _max_T(ex.plant, 5.0, _dense(ex.plant), L0[0], p0) > ex.margin


def test_off_grid_phases_use_the_new_plants():
    """satisfied() evaluates off-grid phases directly: on the refined bound that includes the
    plants the refinement added."""
    tpl = ex.template(W5)
    L0 = np.array([_L0(2.1, -235.3)])
    assert bounds.margin(tpl, ex.margin, confirm_gaps=False).satisfied(L0)[0]
    assert not bounds.margin(tpl, ex.margin, confirm_gaps=True).satisfied(L0)[0]


@pytest.mark.parametrize("with_params", [True, False])
def test_template_built_by_hand_given_the_plant(with_params):
    """A template built by hand (no plant recorded): left alone by the constructor, refined by
    confirm_gaps given the plant, with its cases' parameters (refined between neighbouring cases)
    or without (the box only; new plants' phases by the plant's own phase following)."""
    t = ex.template(W5)
    raw = Template(t.w, t.points, t.nominal, params=ex.cases(10) if with_params else None)
    L0 = np.array([_L0(2.1, -235.0)])
    alone = bounds.margin(raw, ex.margin, confirm_gaps=True)
    assert not hasattr(alone, "gap_check") and alone.satisfied(L0)[0]
    assert not confirm_gaps(alone, ex.plant).satisfied(L0)[0]


def test_opt_out_and_templates_without_plant_are_unchanged():
    tpl = ex.template(W5)
    off = bounds.margin(tpl, ex.margin, confirm_gaps=False)
    raw = bounds.margin(Template(tpl.w, tpl.points, tpl.nominal), ex.margin, confirm_gaps=True)
    for b in (off, raw):
        assert not hasattr(b, "gap_check")
    np.testing.assert_array_equal(off.lo[0], raw.lo[0])
    np.testing.assert_array_equal(off.hi[0], raw.hi[0])
    assert confirm_gaps(raw, None) is raw            # no plant recorded on a hand-made template
    # a bound without gaps comes back as it is
    one = bounds.margin(hz.plant.template([100.0], "vertices"), 1.2, confirm_gaps=False)
    one.lo[0] = one.lo[0][:, :1]
    one.hi[0] = one.hi[0][:, :1]
    assert confirm_gaps(one, hz.plant) is one


# ---- a family with a real gap -----------------------------------------------------------------

#: A folded family: the delay grows towards both ends of the gain range, so at phases near the fold
#: the template has two prongs 20 dB apart joined far away in phase, and the margin bound (M = 2)
#: has a genuine allowed gap between the prongs' bands.
FOLD = UncertainPlant(lambda s, k, tau: k * np.exp(-4 * tau * (np.log10(k) - 0.5) ** 2 * s) / s,
                      nominal=dict(k=3.0, tau=0.0), k=(1.0, 10.0), tau=(0.0, np.radians(150.0)))


def test_real_gap_is_kept_and_true():
    tpl = FOLD.template([1.0], "grid", n=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GapWarning)
        b = bounds.margin(tpl, 2.0, confirm_gaps=True)
    phases, lo, hi = gaps_at(b, 0)
    assert len(b.gap_check.kept) > 50 and phases.size > 50
    P = FOLD.response([1.0], _dense(FOLD, 300, 20000, 60))[0]
    p0 = tpl.nominal_values[0]
    for ph, a, c in zip(phases, lo, hi):
        for m in ([a + 0.01, 0.5 * (a + c), c - 0.01] if c - a > 0.02 else [0.5 * (a + c)]):
            L = _L0(m, ph) * P / p0
            assert np.max(np.abs(L / (1 + L))) <= 2.0 * (1 + 1e-9), (ph, a, c, m)


def test_unconfirmed_gaps_are_closed_and_flagged(monkeypatch):
    """With one polishing round no gap can be confirmed (a round must leave the edges where the
    previous one put them): the gaps that stay open are closed, forbidden, with a warning."""
    import qftedu.gaps

    monkeypatch.setattr(qftedu.gaps, "ROUNDS", 1)
    tpl = FOLD.template([1.0], "grid", n=5)
    with pytest.warns(GapWarning, match="not confirmed"):
        b = bounds.margin(tpl, 2.0, confirm_gaps=False)
        b = confirm_gaps(b, levels=1, warn=True, max_points=400)
    assert b.gap_check.unconfirmed
    for w, ph, a, c in b.gap_check.unconfirmed:
        assert not b.satisfied(np.array([_L0(0.5 * (a + c), ph)]))[0]
    kept = {(ph, a, c) for w, ph, a, c in b.gap_check.kept}
    assert {tuple(g) for g in zip(*gaps_at(b, 0))} == kept


# ---- tracking and the running example -----------------------------------------------------------

def test_tracking_gaps_checked_by_brute_force():
    """Tracking bounds have gaps too (Horowitz's plant at 5 and 10 rad/s, 16 points an edge): every
    gap the refined bound keeps meets the spread by brute force; the false ones are closed."""
    w = np.array([5.0, 10.0])
    tpl = hz.plant.template(w, "edges", n=16)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GapWarning)
        b = bounds.tracking(tpl, hz.tracking_upper, hz.tracking_lower, confirm_gaps=True)
    assert b.gap_check.closed
    dense = _dense(hz.plant, 100, 3000, 30)
    for i in range(w.size):
        P = hz.plant.response(w[i:i + 1], dense)[0]
        p0 = tpl.nominal_values[i]
        for ph, a, c in zip(*gaps_at(b, i)):
            for m in ([a + 0.01, 0.5 * (a + c), c - 0.01] if c - a > 0.02 else [0.5 * (a + c)]):
                L = _L0(m, ph) * P / p0
                T = 20 * np.log10(np.abs(L / (1 + L)))
                assert T.max() - T.min() <= b.spec[i] + 1e-6, (w[i], ph, a, c, m)


def test_bound_sets_of_some_frequencies():
    """confirm_gaps on BoundSet.at(...) refines the right frequencies of the template."""
    tpl = ex.template([1.0, 5.0])
    b = confirm_gaps(bounds.margin(tpl, ex.margin, confirm_gaps=False).at(1))
    assert b.w.tolist() == [5.0] and not b.satisfied(np.array([_L0(2.1, -235.0)]))[0]


def test_horowitz_margin_gaps_were_false():
    b = bounds.margin(hz.problem.template, hz.margin, confirm_gaps=True)
    assert all(gaps_at(b, i)[0].size == 0 for i in range(len(b)))
    assert len(b.gap_check.closed) > 0 and not b.gap_check.unconfirmed


# ---- the property -----------------------------------------------------------------------------

@pytest.mark.property
@given(k0=st.floats(0.5, 5.0), rk=st.floats(1.2, 6.0), a0=st.floats(0.5, 5.0), ra=st.floats(1.2, 6.0),
       delay_deg=st.floats(0.0, 60.0), w_rel=st.floats(0.3, 3.0), M=st.floats(1.1, 1.8),
       method=st.sampled_from(["edges", "grid", "random", "vertices"]), n=st.integers(2, 4))
@counted
def test_kept_gaps_hold_for_the_dense_family(k0, rk, a0, ra, delay_deg, w_rel, M, method, n):
    """On random families k·e^(−τs)/(s(s + a)) with sparse templates, every |L0| inside a gap that
    the refined margin bound keeps (beyond 0.01 dB of its edges) meets |T| ≤ M for a dense
    brute-force family."""
    w = w_rel * a0
    plant = UncertainPlant(lambda s, k, a, tau: k * np.exp(-tau * s) / (s * (s + a)),
                           k=(k0, k0 * rk), a=(a0, a0 * ra), tau=(0.0, np.radians(delay_deg) / w))
    tpl = plant.template([w], method, n=n if method != "random" else 4 * n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GapWarning)
        b = bounds.margin(tpl, M, confirm_gaps=True)
    phases, lo, hi = gaps_at(b, 0)
    if not phases.size:
        return
    P = plant.response([w], _dense(plant, 60, 2000, 12))[0]
    p0 = tpl.nominal_values[0]
    for ph, a, c in zip(phases, lo, hi):
        for m in ([a + 0.01, 0.5 * (a + c), c - 0.01] if c - a > 0.02 else [0.5 * (a + c)]):
            L = _L0(m, ph) * P / p0
            assert np.max(np.abs(L / (1 + L))) <= M * (1 + 1e-9), (ph, a, c, m)


def test_gaps_are_flagged_when_not_confirmed():
    """Off by default, gap confirmation still flags every gap: listed on the bound set and in its repr;
    confirmed, none is left unconfirmed."""
    tpl = ex.template(W5)
    b = bounds.margin(tpl, ex.margin)
    phases, lo, hi = gaps_at(b, 0)
    assert len(b.unconfirmed_gaps) == phases.size > 0
    assert any(g[1] == -235.0 and g[2] < 2.1 < g[3] for g in b.unconfirmed_gaps)   # L0 = 2.1 dB sits in one
    assert "unconfirmed gaps" in repr(b)
    c = bounds.margin(tpl, ex.margin, confirm_gaps=True)
    assert c.unconfirmed_gaps == [] and "unconfirmed" not in repr(c)


def test_slivers_are_listed_as_narrow_not_as_false_gaps():
    """A folded family whose template edge just touches the contour at one phase (make fuzz's
    example): the polishing leaves thousands of 0.0004-dB slivers there; they are closed and listed
    as narrow, none as unconfirmed, and the sparse gap they came from is not called false."""
    plant = _folded(9.038267378794034, 0.5, 0.5, 163.12746608257123, 65.22967837586843, 6.522967837586843)
    tpl = plant.template([65.22967837586843], "edges", n=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GapWarning)
        b = bounds.margin(tpl, 2.0, phases=np.arange(0.0, 360.0, 2.0), confirm_gaps=True)
    g = b.gap_check
    thin = [x for x in g.narrow if x[1] == 150.0]
    assert len(thin) > 100 and all(0 < hi - lo < gaps.MIN_GAP_DB for _, _, lo, hi in thin)
    assert not g.unconfirmed
    assert not [c for c in g.closed if c[1] == 150.0 and any(c[2] <= a and b <= c[3] for _, _, a, b in thin)]
    assert not [a for a in gaps_at(b, 0)[0] if a == 150.0]            # no gap left there


def _folded(k1, decades, centre, lag_deg, w, a):
    """k·e^(−τ·d(k)·s)/(s(s/a + 1)), k over ``decades`` from k1, τ up to a phase lag of ``lag_deg``
    at ω = w where d(k) = 1: the delay grows away from a gain near the middle of the range, so the
    template folds and its bounds have real gaps between the prongs' bands."""
    lk1 = np.log10(k1)
    return UncertainPlant(
        lambda s, k, tau: k * np.exp(-tau * ((np.log10(k) - lk1) / decades - centre) ** 2 * s) / (s * (s / a + 1)),
        nominal=dict(k=k1 * 10 ** (decades / 2), tau=0.0), k=(k1, k1 * 10 ** decades),
        tau=(0.0, 4 * np.radians(lag_deg) / w))


@pytest.mark.property
@settings(max_examples=examples(12), deadline=None)
@given(k1=st.floats(0.1, 10.0), decades=st.floats(0.5, 1.5), centre=st.floats(0.3, 0.7),
       lag_deg=st.floats(60.0, 200.0), w=st.floats(1e-2, 1e2), a_rel=st.floats(0.1, 10.0),
       kind=st.sampled_from(["margin", "sensitivity"]), spec=st.floats(1.2, 2.5),
       method=st.sampled_from(["edges", "grid", "random"]), n=st.integers(3, 5),
       start=st.floats(-360.0, 0.0), step=st.sampled_from([2.0, 5.0, 7.5]))
@counted
def test_kept_gaps_of_folded_families_hold(k1, decades, centre, lag_deg, w, a_rel, kind, spec, method, n,
                                           start, step):
    """On random folded families (real gaps, over four decades of frequency) and phase grids,
    every |L0| inside a gap that the refined margin or sensitivity bound keeps meets the spec for
    a dense brute-force family, 0.01 dB inside its edges; and no gap is left unconfirmed unless it
    is marginal: the brute-force family's worst |T| (|S|) inside it within 0.01 dB of the spec (a
    template edge tangent to the contour there, where no sampling decides its edges)."""
    plant = _folded(k1, decades, centre, lag_deg, w, a_rel * w)
    tpl = plant.template([w], method, n=n if method != "random" else 4 * n)
    phases = start + np.arange(0.0, 360.0, step)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GapWarning)
        b = getattr(bounds, kind)(tpl, spec, phases=phases, confirm_gaps=True)
    P = plant.response([w], _dense(plant, 100, 4000, 30))[0]
    p0 = tpl.nominal_values[0]

    def worst(m, ph):   # the family's largest |T| (margin) or |S| (sensitivity) at L0 = (ph, m)
        L = _L0(m, ph) * P / p0
        return (np.abs(L / (1 + L)) if kind == "margin" else np.abs(1 / (1 + L))).max()

    for _, ph, a, c in getattr(b, "gap_check", GapCheck()).unconfirmed:   # (no gap_check: no gap)
        excess_db = [20 * np.log10(worst(m, ph) / spec) for m in (a, 0.5 * (a + c), c)]
        assert max(map(abs, excess_db)) < 0.01, ("unconfirmed", ph, a, c, excess_db)
    for ph, a, c in zip(*gaps_at(b, 0)):
        for m in ([a + 0.01, 0.5 * (a + c), c - 0.01] if c - a > 0.02 else [0.5 * (a + c)]):
            assert worst(m, ph) <= spec * (1 + 1e-9), (ph, a, c, m)


# ---- the ranking of local-search starts, against the (values × candidates) table ------------

@st.composite
def _intervals(draw):
    """(lo, hi): (c, 2) forbidden intervals (dB) of c candidate plants, NaN where a plant has fewer
    than two; ties and touching intervals allowed (values on a coarse grid)."""
    c = draw(st.integers(0, 12))
    cell = st.one_of(st.none(), st.tuples(st.integers(-20, 20), st.integers(0, 8)))
    lo, hi = np.full((c, 2), np.nan), np.full((c, 2), np.nan)
    for i in range(c):
        for j in range(2):
            iv = draw(cell)
            if iv is not None:
                lo[i, j], hi[i, j] = iv[0] / 2, (iv[0] + iv[1]) / 2
    return lo, hi


@pytest.mark.property
@settings(max_examples=examples(300), deadline=None)
@given(_intervals(), st.integers(0, 2), st.lists(st.integers(-24, 24), min_size=1, max_size=6),
       st.sampled_from([0, gaps.TABLE_CELLS]))
@counted
def test_best_starts_are_the_best_of_the_table(iv, kind, values, table_cells):
    """gaps._best_starts picks, for each value, candidates whose answers to the question are the
    STARTS best of the whole table (one per candidate; NaN slots and empty tables included), both
    from the table itself and (TABLE_CELLS = 0) by its sweep through the sorted intervals. Kind 2
    asks about values in a gap of every interval (its precondition), so they are drawn outside."""
    from qftedu.gaps import _QUESTIONS, STARTS, _best_starts
    lo, hi = iv
    v = np.array(values, dtype=float) / 2 + 0.25
    if kind == 2:
        v = v[~np.any((lo <= v[:, None, None]) & (v[:, None, None] <= hi), axis=(1, 2))]
        if not v.size:
            return
    default, gaps.TABLE_CELLS = gaps.TABLE_CELLS, table_cells
    try:
        top, fine = _best_starts(kind, lo, hi, v)
    finally:
        gaps.TABLE_CELLS = default
    assert top.shape == fine.shape == (v.size, STARTS)
    for q in range(v.size):
        table = _QUESTIONS[kind](lo, hi, np.full((lo.shape[0], 1), v[q])) if lo.size else np.zeros(0)
        best = np.sort(table[np.isfinite(table)])[::-1][:STARTS]
        got = table[top[q][fine[q]]]
        assert len(set(top[q][fine[q]].tolist())) == fine[q].sum()       # one start per candidate
        np.testing.assert_array_equal(np.sort(got)[::-1], best)
