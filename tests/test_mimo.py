"""Multivariable QFT (qftedu.mimo) and the bilinear bound (qftedu.bounds.bilinear): the effective
plant and the Möbius coefficients against direct matrix algebra, the bound against brute force and
against the margin bound it generalises, and MIMO closed-loop poles against the roots of the
characteristic polynomial built by hand."""
import control
import numpy as np
import pytest

import qftedu
from qftedu import bounds, mimo
from qftedu.cases import horowitz


def d(s, a):
    return s ** 2 + 0.03 * a * s + 10


@pytest.fixture(scope="module")
def plant():
    return mimo.UncertainMIMOPlant(lambda s, a: [[a / d(s, a), (3 + 0.5 * a) / d(s, a)], [1 / d(s, a), 8 / d(s, a)]],
                                   nominal=dict(a=7.0), a=(6.0, 8.0))


@pytest.fixture
def loops(s):
    return [20 * (s + 1) / (s * (s / 50 + 1)), 10 * (s + 2) / (s * (s / 50 + 1))]


def test_response_and_tf_agree(plant):
    w = np.geomspace(0.1, 100, 9)
    R = plant.response(w, {"a": [6.5]})[:, 0]
    T = plant.tf(a=6.5)
    for i in range(2):
        for j in range(2):
            assert np.allclose(R[:, i, j], T[i, j](1j * w))


def test_effective_plant_against_matrix_algebra(plant, loops):
    w = np.geomspace(0.1, 100, 9)
    R = plant.response(w, plant.random(20, seed=1))
    g = np.stack([G(1j * w) for G in loops], -1)[:, None, :]
    pe = mimo.effective_plant(R, g, 1, [0])
    # loop 2 with loop 1 closed: y2/u2 from the closed-loop equations, solved directly
    for k in range(20):
        for n in range(w.size):
            P = R[n, k]
            # u1 = -g1 y1, y = P u  =>  y1 = (p11 u1 + p12 u2), solve for y2/u2
            M = np.array([[1 + g[n, 0, 0] * P[0, 0], 0], [g[n, 0, 0] * P[1, 0], 1]])
            y = np.linalg.solve(M, np.array([P[0, 1], P[1, 1]]))
            assert np.isclose(pe[n, k], y[1])
    assert np.allclose(mimo.effective_plant(R, g, 0, []), R[..., 0, 0])


@pytest.mark.parametrize("k,i,j", [(1, 0, 1), (1, 1, 0), (1, 1, 1), (0, 0, 0), (0, 1, 0)])
def test_mobius_coefficients_reproduce_the_closed_loop(plant, loops, k, i, j):
    w = np.geomspace(0.1, 100, 9)
    R = plant.response(w, plant.random(10, seed=2))
    g = np.stack([G(1j * w) for G in loops], -1)[:, None, :] * np.ones((1, 10, 1))
    A, B, C, D = mimo.mobius_coefficients(R, g, k, i, j)
    for scale in (0.3, 1.0, 7.0):        # any g_k, the other loop as given
        gk = g.copy()
        gk[..., k] *= scale
        T = mimo.closed_loop(R, gk)
        assert np.allclose((A + B * gk[..., k]) / (C + D * gk[..., k]), T[..., i, j])


def test_bilinear_bound_generalises_the_margin_bound():
    tpl = horowitz.plant.template(horowitz.frequencies, "edges", n=4)
    p, p0 = tpl.points, tpl.nominal_values
    bm = bounds.margin(tpl, 1.2)
    bb = bounds.bilinear(tpl.w, 0, p, 1, p, 1.2, p0)
    rng = np.random.default_rng(0)
    L = 10 ** (rng.uniform(-40, 40, (tpl.w.size, 4000)) / 20) * np.exp(1j * np.radians(rng.integers(-360, 1, (tpl.w.size, 4000))))
    assert np.array_equal(bm.satisfied(L), bb.satisfied(L))


def test_coupling_bound_against_brute_force(plant, loops):
    """Grid-phase loops the coupling bound calls met (or not) against |T12| evaluated directly for
    every plant of the family."""
    w = np.array([0.5, 2.0, 5.0])
    cb = mimo.coupling_bounds(plant, w, 1, {0: loops[0]}, 0, 1, 0.1, "grid", 9)
    params = {"a": np.concatenate([[7.0], np.linspace(6, 8, 9)])}
    R = plant.response(w, params)
    g1 = loops[0](1j * w)
    pe0 = mimo.effective_plant(R, np.stack([g1[:, None] * np.ones((1, 10)), np.zeros((3, 10))], -1), 1, [0])[:, 0]
    rng = np.random.default_rng(1)
    mags = rng.uniform(-40, 40, (3, 2000))
    ph = rng.integers(-360, 1, (3, 2000)).astype(float)
    L0 = 10 ** (mags / 20) * np.exp(1j * np.radians(ph))
    ok = cb.satisfied(L0)
    for n in range(3):
        g2 = L0[n] / pe0[n]
        g = np.stack([np.full((2000, 10), g1[n]), np.repeat(g2[:, None], 10, axis=1)], -1)
        T12 = mimo.closed_loop(np.broadcast_to(R[n], (2000, 10, 2, 2)), g)[..., 0, 1]
        assert np.array_equal(ok[n], np.all(np.abs(T12) <= 0.1 * (1 + 1e-9), axis=1))
    assert 0 < ok.mean() < 1


@pytest.mark.parametrize("a", [6.0, 7.3, 8.0])
def test_closed_loop_poles_against_the_characteristic_polynomial(plant, loops, s, a):
    P = plant.tf(a=a)
    dd = np.array([1, 0.03 * a, 10.0])
    n11, n12, n21, n22 = [a], [3 + 0.5 * a], [1.0], [8.0]
    (n1, d1), (n2, d2) = [(G.num[0][0], G.den[0][0]) for G in loops]
    pm, pa = np.polymul, np.polyadd
    delta = pa(pm(n11, n22), -np.asarray(pm(n12, n21)))
    char = pa(pa(pm(pm(dd, dd), pm(d1, d2)), pm(dd, pa(pm(pm(n11, n1), d2), pm(pm(n22, n2), d1)))), pm(delta, pm(n1, n2)))
    expected = np.concatenate([np.roots(char), np.roots(dd), np.roots(dd)])   # two hidden copies of d's modes
    got = list(mimo.closed_loop_poles(P, loops))
    assert len(got) == expected.size
    for r in expected:          # match each root to the nearest unmatched eigenvalue
        k = int(np.argmin(np.abs(np.array(got) - r)))
        assert abs(got[k] - r) <= 1e-5 * max(1.0, abs(r)), (r, got[k])
        got.pop(k)
    assert mimo.is_stable(P, loops) == bool(np.all(np.roots(char).real < 0))


def test_diagonal_and_errors(s):
    Gd = mimo.diagonal(1 / (s + 1), 2 / (s + 3))
    assert Gd.noutputs == 2 and np.isclose(Gd[0, 0](0), 1) and np.isclose(Gd[1, 1](0), 2 / 3) and Gd[0, 1](0) == 0
    with pytest.raises(ValueError, match="square"):
        mimo.UncertainMIMOPlant(lambda s, a: [[1 / (s + a), 1 / (s + a)]], a=(1, 2))
    with pytest.raises(ValueError, match="p0"):
        bounds.bilinear([1.0], 0, 1, 1, 1, 1.2, [0.0])


def test_closed_loop_state_space_against_the_frequency_response(plant, loops, s):
    """The assembled r → y state space has the frequency response (I + PG)⁻¹PGF."""
    f = [1 / (s / 4 + 1), 2 / (s + 2)]
    P = plant.tf(a=6.8)
    sys = mimo.closed_loop_ss(P, loops, f)
    w = np.geomspace(0.05, 200, 25)
    R = plant.response(w, {"a": [6.8]})[:, 0]
    g = np.stack([G(1j * w) for G in loops], -1)
    ff = np.stack([F(1j * w) for F in f], -1)
    T = mimo.closed_loop(R, g, ff)
    H = np.array([sys.C @ np.linalg.solve(1j * wk * np.eye(sys.nstates) - sys.A, sys.B) + sys.D for wk in w])
    assert np.allclose(H, T, rtol=1e-7, atol=1e-10)


def test_validate_against_direct_evaluation(plant, loops, s):
    f = [1 / (s / 3 + 1), 1 / (s / 3 + 1)]
    w = np.geomspace(0.05, 50, 60)
    a = np.array([6.0, 7.0, 8.0])
    rep = mimo.validate(plant, loops, f, {"a": a}, w, tracking=([1.2 / (s + 1)] * 2, [0.5 / (s + 1)] * 2),
                        tracking_max_frequency=5, coupling_max=0.1, coupling_max_frequency=5, margin=1.3)
    worst12, worstM2, worstT1 = -np.inf, -np.inf, -np.inf
    for ak in a:
        for x in w:
            sj = 1j * x
            P = np.array([[ak, 3 + 0.5 * ak], [1, 8]]) / d(sj, ak)
            G = np.diag([complex(g(sj)) for g in loops])
            T = np.linalg.solve(np.eye(2) + P @ G, P @ G)
            if x <= 5:
                worst12 = max(worst12, abs(T[0, 1]) - 0.1)
                TF = abs(T[0, 0] * complex(f[0](sj)))
                worstT1 = max(worstT1, 20 * np.log10(TF / abs(1.2 / (sj + 1))), 20 * np.log10(abs(0.5 / (sj + 1)) / TF))
            p2 = P[1, 1] - P[1, 0] * G[0, 0] * P[0, 1] / (1 + G[0, 0] * P[0, 0])
            L2 = G[1, 1] * p2
            worstM2 = max(worstM2, abs(L2 / (1 + L2)) - 1.3)
    assert np.isclose(rep["coupling 12"], worst12) and np.isclose(rep["margin 2"], worstM2)
    assert np.isclose(rep["tracking 1"], worstT1)
    assert rep["stability"] == max(mimo.closed_loop_poles(plant.tf(a=ak), loops).real.max() for ak in a)


def test_effective_template_phases_are_followed_across_sparse_frequencies():
    """With a delay, the effective plant's phase falls by more than 180° between design frequencies a
    decade apart: the template's phases follow it (truth: the phase unwrapped on a dense grid)."""
    s = control.tf("s")
    delayed = mimo.UncertainMIMOPlant(
        lambda s, a: [[a * np.exp(-0.5 * s) / (s + 1), 0.3 / (s + 2)], [0.2 / (s + 3), 1 / (s + a)]], a=(1.0, 3.0))
    w = np.array([0.1, 1.0, 10.0, 30.0])
    closed = {1: 2.0 / (s + 1)}
    tpl = mimo.effective_template(delayed, w, 0, closed, "grid", 3)
    dense = np.unique(np.r_[np.geomspace(1e-3, 30.0, 20001), w])
    P, g = mimo._closed_responses(delayed, dense, tpl.params, closed)
    truth = np.degrees(np.unwrap(np.angle(mimo.effective_plant(P, g, 0, [1])), axis=0))
    at = np.searchsorted(dense, w)
    np.testing.assert_allclose(tpl.nominal_phase_deg, truth[at, 0], atol=1e-6)
    np.testing.assert_allclose(tpl.phase_deg, truth[at], atol=1e-6)
    assert tpl.nominal_phase_deg[-1] < -720.0
