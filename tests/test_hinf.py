"""H∞ loop shaping: γ_min against the scalar Riccati equations solved by hand, the central controller's
achieved norm against a dense frequency sweep, closed-loop stability against the roots, Vinnicombe's
ν-gap guarantee on perturbed plants, and the time-scale invariance."""
import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qftedu import hinf

s = control.tf("s")


def _norm(G, K, w):
    """‖[I; K](I + GK)⁻¹[I, G]‖∞ on the grid w, by the singular values of the 2×2 matrix (not the SISO
    closed form the package uses)."""
    g, k = G(1j * w), K(1j * w)
    S = 1 / (1 + g * k)
    M = np.array([[S, S * g], [k * S, k * S * g]])
    return max(np.linalg.svd(M[:, :, i], compute_uv=False)[0] for i in range(w.size))


@given(a=st.floats(-3, 3), b=st.floats(0.1, 10))
@settings(max_examples=60, deadline=None)
def test_gamma_min_of_a_first_order_plant_by_hand(a, b):
    """G = b/(s + a): the scalar Riccati equations −2aX − X² + b² = 0 (realisation B = 1, C = b) and
    −2aZ − b²Z² + 1 = 0 give X = −a + √(a² + b²), Z = X/b², γ_min = √(1 + XZ)."""
    X = -a + np.sqrt(a * a + b * b)
    expected = np.sqrt(1 + X * X / b ** 2)
    assert hinf.loop_shaping(control.tf([b], [1, a])).gamma_min == pytest.approx(expected, rel=1e-9)


@st.composite
def plants(draw):
    n = draw(st.integers(1, 4))
    poles = []
    while len(poles) < n:
        if n - len(poles) >= 2 and draw(st.booleans()):
            re, im = round(draw(st.floats(-4, 1)), 2), round(draw(st.floats(0.2, 4)), 2)
            poles += [complex(re, im), complex(re, -im)]
        else:
            poles.append(draw(st.sampled_from([0.0, round(draw(st.floats(-4, 2)), 2)])))
    if poles.count(0.0) > 1:
        poles = [p if p != 0 or i == poles.index(0.0) else -1.0 for i, p in enumerate(poles)]
    m = draw(st.integers(0, n - 1))
    zeros = [round(draw(st.floats(-5, 5)), 2) or 0.5 for _ in range(m)]
    gain = round(draw(st.floats(0.2, 20)), 2)
    return control.tf(gain * np.real(np.poly(zeros)) if zeros else [gain], np.real(np.poly(poles)))


@given(G=plants(), kw=st.floats(0.5, 20), z=st.floats(0.1, 5), factor=st.sampled_from([1.05, 1.1, 1.5]))
@settings(max_examples=60, deadline=None)
def test_central_controller_achieves_gamma(G, kw, z, factor):
    """The controller of the shaped plant (K∞, K = W·K∞) stabilises it (closed-loop roots) and reaches
    γ_min ≤ ‖·‖∞ ≤ γ on a dense grid (its peak may sit between grid points, hence the small slack)."""
    W = kw * (s + z) / s
    try:
        d = hinf.loop_shaping(G, W, factor)
    except ValueError:
        return          # a shaped plant the Riccati equations refuse (a hidden axis mode)
    Kn = control.minreal(d.K / W, verbose=False)       # −K∞: the shaped loop's negative-feedback controller
    roots = control.feedback(Kn * d.shaped, 1).poles()
    assert np.max(roots.real) < 0
    assert np.max(control.feedback(d.K * G, 1).poles().real) < 0
    feats = np.abs(np.concatenate([d.shaped.poles(), d.shaped.zeros(), Kn.poles()]))
    feats = feats[feats > 0]
    w = np.geomspace(feats.min() / 1e3, feats.max() * 1e3, 6000)
    peak = _norm(d.shaped, Kn, w)
    assert d.gamma_min * (1 - 1e-6) <= peak <= d.gamma * (1 + 1e-6)
    assert hinf.stability_margin(d.shaped, Kn) == pytest.approx(1 / peak, rel=1e-3)


@pytest.mark.parametrize("scale", [1e6, 1e-6])
def test_time_scale_does_not_change_the_design(scale):
    """G(s/α), W(s/α): the same γ_min, and K(s/α)."""
    G, W = 2 / (s * (s + 1)), 5 * (s + 2) / s
    sa = s / scale
    d, da = hinf.loop_shaping(G, W), hinf.loop_shaping(2 / (sa * (sa + 1)), 5 * (sa + 2) / sa)
    assert da.gamma_min == pytest.approx(d.gamma_min, rel=1e-8)
    w = np.geomspace(0.01, 100, 50)
    np.testing.assert_allclose(da.K(1j * w * scale), d.K(1j * w), rtol=1e-6)


def test_nu_gap_guarantee_on_perturbed_plants():
    """Plants near the nominal (shaped chordal distance below 0.98 b, b the design's stability margin) are
    all stabilised, by their closed-loop roots, as Vinnicombe's theorem says of plants within a ν-gap b
    (for these, which share the nominal's poles' signs and differ little, the ν-gap is the chordal distance)."""
    G, W = 1 / (s * (s + 1)), 3 * (s + 1) / s
    d = hinf.loop_shaping(G, W)
    Kn = control.minreal(d.K / W, verbose=False)
    b = hinf.stability_margin(d.shaped, Kn)
    rng = np.random.default_rng(5)
    w = np.geomspace(1e-4, 1e4, 8000)
    inside = 0
    for _ in range(300):
        k, a = rng.uniform(0.3, 3), rng.uniform(0.2, 5)
        P = k / (s * (s + a))
        if hinf.chordal_distance(W * G, W * P, w) < 0.98 * b:
            inside += 1
            assert np.max(control.feedback(d.K * P, 1).poles().real) < 0, (k, a)
    assert inside > 30


def _margin_by_brute_force(G, K):
    """1/‖·‖∞ over a dense global grid and, around every closed-loop resonance p (roots of the closed
    loop), 200,001 points across ±30|Re p| of Im p: a peak of width 2|Re p| cannot slip between them."""
    ws = [np.geomspace(1e-10, 1e10, 200_001)]
    for p in control.feedback(K * G, 1).poles():
        if p.imag > 0:
            ws.append(np.linspace(p.imag - 30 * abs(p.real), p.imag + 30 * abs(p.real), 200_001))
    w = np.concatenate(ws)
    w = w[w > 0]
    g, k = G(1j * w), K(1j * w)
    return 1 / np.max(np.sqrt((1 + abs(g) ** 2) * (1 + abs(k) ** 2)) / abs(1 + g * k))


@pytest.mark.property
@given(zeta=st.floats(-6, -0.3), w0=st.floats(-6, 6), k=st.floats(0.05, 5), zero=st.floats(0, 4))
@settings(max_examples=40, deadline=None)
def test_stability_margin_of_a_lightly_damped_loop(zeta, w0, k, zero):
    """G = ω0²/(s² + 2ζω0 s + ω0²) · (s + a)/a, K = k > 0 (stable for every draw: the closed loop is
    s² + (2ζω0 + kω0²/a)s + (1 + k)ω0²), with ζ down to 10⁻⁶, ω0 from 10⁻⁶ to 10⁶ rad/s and a = ω0·10^zero:
    b equals the brute-force margin. (A coarse grid alone misses a resonance's peak, of relative width
    about 2ζ, and over-estimates b: 134 times its value at ζ = 10⁻⁵.)"""
    zeta, w0 = 10.0 ** zeta, 10.0 ** w0
    a = w0 * 10.0 ** zero
    G = control.tf([w0 ** 2 / a, w0 ** 2], [1, 2 * zeta * w0, w0 ** 2])
    K = control.tf([k], [1])
    assert hinf.stability_margin(G, K) == pytest.approx(_margin_by_brute_force(G, K), rel=1e-6)


def test_chordal_distance_against_the_formula():
    w = np.geomspace(0.01, 100, 300)
    P1, P2 = 1 / (s + 1), 4 / (s + 2)
    a, b = P1(1j * w), P2(1j * w)
    direct = np.max(np.abs(a - b) / np.sqrt((1 + abs(a) ** 2) * (1 + abs(b) ** 2)))
    assert hinf.chordal_distance(P1, P2, w) == pytest.approx(direct, rel=1e-14)
    assert hinf.chordal_distance(P2, P1, w) == hinf.chordal_distance(P1, P2, w)
    assert hinf.chordal_distance(P1, -P1 * 1e6, w) <= 1.0
    assert hinf.chordal_distance(P1, P1, w) == 0.0


def test_errors_name_the_problem():
    with pytest.raises(ValueError, match="strictly proper"):
        hinf.loop_shaping(1 / (s + 1), (s + 1) / (s + 3) * (s + 2))
    with pytest.raises(ValueError, match="greater than 1"):
        hinf.loop_shaping(1 / (s + 1), 1.0, factor=1.0)
    with pytest.raises(ValueError, match="finite"):
        hinf.loop_shaping(1 / (s + 1), float("nan"))
    with pytest.raises(ValueError, match="values, one per frequency"):
        hinf.chordal_distance(np.ones(3), 1 / (s + 1), [1.0, 2.0])
    with pytest.raises(ValueError, match="infinite or NaN"):
        hinf.chordal_distance(np.array([np.inf, 1.0]), np.ones(2), [0.5, 1.0])
    assert hinf.stability_margin(1 / (s - 1), control.tf([0.5], [1])) == 0.0     # unstable loop
