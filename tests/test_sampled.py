"""Sampled-data QFT (qftedu.sampled): the ZOH equivalents against the step invariance and the
aliasing sum, the w-plane family against direct evaluation in z, the bilinear maps both ways, the
validation of a digital loop against a direct evaluation at e^{jωT} and the roots in z, and the
hybrid simulation (continuous plant, ZOH, digital controller) against the discrete closed loop."""
import control
import numpy as np
import pytest

import qftedu
from qftedu import sampled, stability, systems
from qftedu.cases import horowitz


def _random_plant(rng, scale=1.0):
    """A random strictly proper continuous G(s/scale): 1–4 poles (some at the origin, some in the
    right half-plane, some complex), fewer zeros."""
    n = int(rng.integers(1, 5))
    m = int(rng.integers(0, n))
    poles = []
    while len(poles) < n:
        kind = rng.random()
        if kind < 0.2:
            poles.append(0.0)
        elif kind < 0.5 and len(poles) + 2 <= n:
            r = 10 ** rng.uniform(-1, 1)
            th = rng.uniform(0.55, 0.95) * np.pi
            poles += [r * np.exp(1j * th), r * np.exp(-1j * th)]
        else:
            poles.append(rng.choice([-1, 1], p=[0.8, 0.2]) * 10 ** rng.uniform(-1, 1))
    zeros = [rng.choice([-1, 1]) * 10 ** rng.uniform(-1, 1) for _ in range(m)]
    num = np.real(np.poly(np.array(zeros) * scale)) if m else np.ones(1)
    den = np.real(np.poly(np.array(poles) * scale))
    return control.tf(10 ** rng.uniform(-1, 1) * scale ** (n - m) * num, den)


def _step_at_samples(G, T, k):
    """The continuous step response of G at t = 0, T, …, (k − 1)T, by the matrix exponential of the
    augmented state (x, u): no ZOH formula involved. G is realised in σ = sT (time in samples), so
    that the realisation is as well conditioned at every time scale."""
    num, den = G.num[0][0], G.den[0][0]
    n = den.size - 1
    num = np.pad(num, (n + 1 - num.size, 0)) * T ** -np.arange(n, -1, -1.0)
    den = den * T ** -np.arange(n, -1, -1.0)
    ss = control.ss(control.tf(num / den[0], den / den[0]))
    T = 1.0
    A, B, C = np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C)
    n = A.shape[0]
    from scipy.linalg import expm
    M = expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * T)
    x, out = np.r_[np.zeros(n), 1.0], []
    for _ in range(k):
        out.append((C @ x[:n]).item())
        x = M @ x
    return np.array(out)


@pytest.mark.parametrize("scale", [1.0, 1e6, 1e-6])
def test_zoh_is_step_invariant_and_maps_poles_to_exp_pT(scale):
    """On 60 random plants at three time scales (s → s/scale, T → T/scale): the ZOH equivalent's step
    response equals the continuous one at every sampling instant, relative to the response's size,
    and its poles are e^{pT}."""
    rng = np.random.default_rng(3)
    for _ in range(60):
        G = _random_plant(rng, scale)
        T = 10 ** rng.uniform(-2, -0.5) / scale
        d = int(rng.integers(0, 3))
        Gz = sampled.zoh(G, T, delay=d)
        assert Gz.dt == T
        k = 30
        y = control.forced_response(Gz, T=np.arange(k) * T, U=np.ones(k)).outputs
        ref = np.r_[np.zeros(d), _step_at_samples(G, T, k - d)]
        assert np.allclose(y, ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max()), (G, T, d)
        poles = np.exp(systems.poly_roots(G.den[0][0]) * T)
        pz = np.roots(Gz.den[0][0])
        pz = pz[np.abs(pz) > 1e-12]                       # the delay's poles at z = 0
        assert np.allclose(np.sort_complex(pz), np.sort_complex(poles), rtol=1e-5, atol=1e-6)


def test_zoh_frequency_response_against_the_aliasing_sum():
    """P_ZOH(e^{jωT}) = Σ_k P(jω_k)·(1 − e^{−jω_kT})/(jω_kT), ω_k = ω + 2πk/T (the sampled spectrum of
    the held input), summed over |k| ≤ 20000 for plants of relative degree 2 or more."""
    T = 0.1
    s = control.tf("s")
    for G in (5 / (s * (s + 1)), (s + 3) / ((s + 1) * (s ** 2 + 0.4 * s + 4) * (s + 2)), 2 / ((s - 0.5) * (s + 4))):
        w = np.array([0.05, 0.7, 3.0, 12.0, 0.95 * np.pi / T])
        k = np.arange(-20000, 20001)
        wk = w[:, None] + 2 * np.pi * k[None, :] / T
        r = systems.as_siso(G)
        terms = r(1j * wk) * (1 - np.exp(-1j * wk * T)) / (1j * wk * T)
        truth = terms.sum(axis=1)
        Gz = sampled.zoh(G, T)
        z = np.exp(1j * w * T)
        got = np.polyval(Gz.num[0][0], z) / np.polyval(Gz.den[0][0], z)
        assert np.allclose(got, truth, rtol=1e-6)


def test_sampled_plant_response_equals_its_discrete_plant_at_e_jwt():
    """SampledPlant.response at ν equals P(z) of .discrete() at z = e^{jωT}, ω = (2/T)·atan(νT/2),
    and its w-plane TransferFunction .tf() equals both."""
    T = 0.02
    sp = sampled.SampledPlant(horowitz.plant, T, delay=1)
    omega = np.geomspace(0.01, 0.99 * np.pi / T, 200)
    nu = sampled.w_frequency(omega, T)
    params = horowitz.plant.random(20, seed=4)
    R = sp.response(nu, params)
    for j in range(20):
        p = {k: float(v[j]) for k, v in params.items()}
        Pz = sp.discrete(**p)
        z = np.exp(1j * omega * T)
        direct = np.polyval(Pz.num[0][0], z) / np.polyval(Pz.den[0][0], z)
        assert np.allclose(R[:, j], direct, rtol=1e-9)
        assert np.allclose(systems.frequency_response(sp.tf(**p), nu), direct, rtol=1e-7)
        cont = horowitz.plant.tf(**p)
        assert np.allclose(Pz.den[0][0], sampled.zoh(cont, T, 1).den[0][0])


@pytest.mark.parametrize("c", [1.0, 1e6, 1e-6])
def test_sampled_plant_keeps_integrators_on_the_axis_and_counts_unstable_poles(c):
    """At three time scales (s → s/c, T → T/c): a family with an integrator has no right-half-plane
    pole in the w-plane anywhere in its box (rounding would put the integrator's image at w = ±10⁻¹⁷,
    half of them unstable); one with an unstable pole has exactly one, as many as its ZOH equivalent
    has outside the unit circle; and the ZOH equivalents do not depend on the time scale."""
    integ = qftedu.UncertainPlant(lambda s, k, a: k * a / ((s / c) * (s / c + a)), k=(1.0, 10.0), a=(1.0, 10.0))
    unstable = qftedu.UncertainPlant(lambda s, k, a: k / ((s / c - a) * (s / c + 5)), k=(1.0, 4.0), a=(0.5, 2.0))
    sp = sampled.SampledPlant(integ, 0.01 / c, delay=1)
    su = sampled.SampledPlant(unstable, 0.05 / c, delay=0)
    ref = sampled.SampledPlant(qftedu.UncertainPlant(lambda s, k, a: k * a / (s * (s + a)), k=(1.0, 10.0), a=(1.0, 10.0)),
                               0.01, delay=1)
    params = integ.random(30, seed=5)
    for j in range(30):
        p = {k: float(v[j]) for k, v in params.items()}
        assert stability.open_loop_rhp_poles(sp.tf(**p)) == 0
        assert np.allclose(sp.discrete(**p).num[0][0], ref.discrete(**p).num[0][0], rtol=1e-9)
        assert np.allclose(sp.discrete(**p).den[0][0], ref.discrete(**p).den[0][0], rtol=1e-12)
    for j in range(4):
        q = {k: float(v[j]) for k, v in unstable.vertices().items()}
        assert stability.open_loop_rhp_poles(su.tf(**q)) == 1
        assert int(np.sum(np.abs(np.roots(su.discrete(**q).den[0][0])) > 1)) == 1


@pytest.mark.parametrize("T", [1.0, 1e-6, 1e6])
def test_z_plane_inverts_w_plane(T):
    """z_plane(w_plane(L), T) = L for random discrete loops, and K(e^{jωT}) = K̂(jν) for random
    w-plane controllers, at three sampling periods."""
    rng = np.random.default_rng(8)
    for _ in range(100):
        n = int(rng.integers(1, 5))
        den = np.real(np.poly(rng.uniform(0.1, 1.4, n) * np.exp(1j * rng.uniform(0, np.pi, n))))
        den = np.real(np.poly(np.roots(den)))
        num = rng.normal(size=int(rng.integers(1, n + 2)))
        L = control.tf(num, den, T)
        if np.any(np.abs(np.roots(den) + 1) < 1e-2):
            continue
        back = systems.z_plane(systems.w_plane(L), T)
        z = np.exp(1j * np.linspace(0.01, 3.1, 50))
        a = np.polyval(L.num[0][0], z) / np.polyval(L.den[0][0], z)
        b = np.polyval(back.num[0][0], z) / np.polyval(back.den[0][0], z)
        assert np.allclose(a, b, rtol=1e-8, atol=1e-10 * np.abs(a).max())
        assert back.dt == T
    s = control.tf("s")
    Ks = 3 * (s * T / 2 + 1) / ((s * T / 40 + 1) * (s * T / 90 + 1))     # corners at 2/T, 40/T, 90/T rad/s
    Kz = systems.z_plane(Ks, T)
    w = np.linspace(0.01, 3.1, 60) / T
    nu = 2 / T * np.tan(w * T / 2)
    z = np.exp(1j * w * T)
    assert np.allclose(np.polyval(Kz.num[0][0], z) / np.polyval(Kz.den[0][0], z),
                       systems.frequency_response(Ks, nu), rtol=1e-9)
    with pytest.raises(ValueError, match="improper"):
        systems.z_plane(s + 1, T)


def test_frequency_maps_and_their_errors():
    T = 0.05
    w = np.r_[0.0, np.geomspace(1e-3, 0.999 * np.pi / T, 50)]
    assert np.allclose(sampled.real_frequency(sampled.w_frequency(w, T), T), w, rtol=1e-12)
    assert np.atleast_1d(sampled.w_frequency(1e-3, T))[0] == pytest.approx(1e-3, rel=1e-6)
    with pytest.raises(ValueError, match="Nyquist frequency"):
        sampled.w_frequency([1.0, 70.0], T)
    with pytest.raises(ValueError, match="non-negative"):
        sampled.w_frequency([-1.0], T)
    with pytest.raises(ValueError, match="positive"):
        sampled.nyquist_frequency(0.0)


def test_w_problem_errors_name_the_problem():
    s = control.tf("s")
    p = qftedu.Problem(horowitz.plant, [0.5, 5.0], margin=1.2, sensitivity=2 * s / (s + 1))
    with pytest.raises(ValueError, match="sensitivity is a continuous-time"):
        sampled.w_problem(p, 0.01)
    with pytest.raises(ValueError, match="Nyquist"):
        sampled.w_problem(qftedu.Problem(horowitz.plant, [0.5, 50.0], margin=1.2), 0.1)
    delayed = qftedu.UncertainPlant(lambda s, k: k * np.exp(-0.1 * s) / (s + 1), k=(1.0, 2.0))
    with pytest.raises(ValueError, match="rational"):
        sampled.SampledPlant(delayed, 0.01)
    with pytest.raises(ValueError, match="delay"):
        sampled.SampledPlant(horowitz.plant, 0.01, delay=-1)
    ok = sampled.w_problem(p, 0.01, sensitivity=sampled.zoh(2 * s / (s + 1), 0.01))
    assert isinstance(ok.plant, sampled.SampledPlant)
    assert np.allclose(ok.bound_sets["sensitivity"].w, sampled.w_frequency([0.5, 5.0], 0.01))
    with pytest.raises(ValueError, match="sampled every"):
        sampled.w_problem(p, 0.01, sensitivity=sampled.zoh(2 * s / (s + 1), 0.02))
    with pytest.raises(ValueError, match="unknown spec"):
        sampled.w_problem(p, 0.01, sensitivty=2.0)
    wp = sampled.w_problem(qftedu.Problem(horowitz.plant, [0.5, 5.0], margin=1.2), 0.01)
    with pytest.raises(ValueError, match="discrete-time"):
        sampled.validate(wp, horowitz.controller)
    with pytest.raises(TypeError, match="sampled problem"):
        sampled.validate(horowitz.problem, sampled.controller(horowitz.controller, 0.01))


def _direct_margin_and_stability(sp, Kz, params, omega):
    """Worst |T| (dB) over the plants on real frequencies, and the plants whose closed loop has a root
    outside the unit circle, from P(z) and K(z) alone."""
    T = sp.T
    z = np.exp(1j * omega * T)
    Kv = np.polyval(Kz.num[0][0], z) / np.polyval(Kz.den[0][0], z)
    worst, unstable = -np.inf, 0
    n = len(next(iter(params.values())))
    for j in range(n):
        p = {k: float(v[j]) for k, v in params.items()}
        Pz = sp.discrete(**p)
        L = Kv * np.polyval(Pz.num[0][0], z) / np.polyval(Pz.den[0][0], z)
        worst = max(worst, float(np.max(20 * np.log10(np.abs(L / (1 + L))))))
        Lz = Kz * Pz
        char = np.polyadd(Lz.num[0][0], Lz.den[0][0])
        unstable += bool(np.any(np.abs(np.roots(char)) > 1))
    return worst, unstable


@pytest.mark.parametrize("T, stable", [(0.002, True), (0.02, False)])
def test_validate_agrees_with_direct_evaluation_in_z(T, stable):
    """The course's continuous controller run digitally (read as a w-plane design): sampled.validate's
    margin excess and unstable plants equal a direct evaluation of K(z)P(z) at e^{jωT} and the roots of
    the closed loop in z; at T = 2 ms the loop is stable for every plant, at 20 ms for few of them."""
    wp = sampled.w_problem(qftedu.Problem(horowitz.plant, [0.5, 5.0, 15.0], margin=1.2, n=6), T)
    Kz = sampled.controller(horowitz.controller, T)
    rep = sampled.validate(wp, Kz, n_random=40, points=800)
    assert rep.frequencies.max() < np.pi / T
    from qftedu.analysis import samples
    params = samples(wp.plant, 40)
    worst, unstable = _direct_margin_and_stability(wp.plant, Kz, params, rep.frequencies)
    assert rep.excess("margin |T|") == pytest.approx(worst - 20 * np.log10(1.2), abs=1e-6 * max(1, abs(worst)))
    assert len(rep.unstable) == unstable and not rep.disagreements
    assert (unstable == 0) == stable
    for _, _, w, _ in rep.rows:
        assert 0 < w < np.pi / T


def test_hybrid_step_at_the_samples_is_the_discrete_closed_loop():
    """hybrid_step's output at the sampling instants equals the step response of the discrete closed
    loop F·K·P_ZOH z^−d/(1 + K·P_ZOH z^−d) (control.feedback), for several plants and delays, and it
    settles at 1 for a stable loop (an integrator in the plant)."""
    T = 0.002
    Kz = sampled.controller(horowitz.controller, T)
    Fz = sampled.controller(horowitz.prefilter, T)
    for j, (k, a) in enumerate([(1, 1), (10, 10), (4, 2.5)]):
        G = horowitz.plant.tf(k=k, a=a)
        for d in (0, 1):
            t, y = sampled.hybrid_step(G, Kz, T, F=Fz, delay=d, samples=1500, substeps=8)
            cl = control.ss(Fz) * control.feedback(control.ss(Kz) * control.ss(sampled.zoh(G, T, d)), 1)
            yd = control.forced_response(cl, T=np.arange(1501) * T, U=np.ones(1501)).outputs
            assert np.allclose(y[::8], yd, atol=1e-8 * np.abs(yd).max())
            assert abs(y[-1] - 1) < 0.02
    with pytest.raises(ValueError, match="discrete-time"):
        sampled.hybrid_step(G, horowitz.controller, T)


def test_z_plane_refuses_a_controller_its_coefficients_cannot_hold():
    """Twelve poles and zeros between 0.5 and 5 rad/s, sampled every 0.5 ms, crowd within 0.3 % of
    z = 1: expanded coefficients of z lose the controller (a relative error of order 1), so z_plane
    raises instead of returning them; the same controller at T = 0.5 s is held."""
    rng = np.random.default_rng(2)
    K = control.tf(np.real(np.poly(-rng.uniform(0.5, 5, 11))), np.real(np.poly(np.r_[-rng.uniform(0.5, 5, 11), -2e3])))
    with pytest.raises(ValueError, match="expanded coefficients"):
        systems.z_plane(K, 5e-4)
    assert systems.z_plane(K, 0.5).dt == 0.5


def test_hybrid_sinusoid_has_the_closed_loop_gain_that_validate_reports():
    """Driven by a sampled sinusoid at the frequency where sampled.validate finds the worst |T| of a
    vertex plant, the hybrid simulation's samples settle to that amplitude: the w-plane |T| at ν is the
    gain a computer running K(z) on the continuous plant measures at ω."""
    T = 1e-3
    wp = sampled.w_problem(qftedu.Problem(horowitz.plant, [0.5, 5.0, 15.0], margin=1.2, n=6), T)
    Kz = sampled.controller(horowitz.controller, T)
    G = horowitz.plant.tf(k=10.0, a=10.0)
    for m in (24, 158, 477):                                # whole periods in the 3000 samples kept
        w = 2 * np.pi * m / (3000 * T)                      # 50, 331 and 999 rad/s
        Lz = Kz * wp.plant.discrete(k=10.0, a=10.0)
        z = np.exp(1j * w * T)
        Lv = np.polyval(Lz.num[0][0], z) / np.polyval(Lz.den[0][0], z)
        gain = abs(Lv / (1 + Lv))
        nu = sampled.w_frequency(w, T)
        Lw = systems.frequency_response(horowitz.controller * wp.plant.tf(k=10.0, a=10.0), np.atleast_1d(nu))[0]
        assert abs(Lw / (1 + Lw)) == pytest.approx(gain, rel=1e-9)
        k = np.arange(6000)
        t, y = sampled.hybrid_response(G, Kz, T, np.sin(w * T * k), delay=1, substeps=1)
        tail = y[3000:]                                     # the transient is gone (its poles at |z| < 0.999)
        amp = np.abs(np.sum(tail * np.exp(-1j * w * T * k[3000:]))) * 2 / tail.size
        assert amp == pytest.approx(gain, rel=2e-3)


def test_hybrid_errors():
    T = 0.01
    Kz = sampled.controller(horowitz.controller, T)
    G = horowitz.plant.tf()
    with pytest.raises(ValueError, match="sampled every"):
        sampled.hybrid_step(G, sampled.controller(horowitz.controller, 0.02), T)
    with pytest.raises(ValueError, match="finite"):
        sampled.hybrid_response(G, Kz, T, [0.0, np.nan, 1.0])
    with pytest.raises(ValueError, match="strictly proper"):
        sampled.hybrid_step(control.tf([1.0, 1.0], [1.0, 2.0]), Kz, T)
    with pytest.raises(ValueError, match="discrete-time"):
        sampled.hybrid_step(G, Kz, T, F=horowitz.prefilter)


def _cascade(parts, z):
    out = np.ones_like(z)
    for H in parts:
        out = out * np.polyval(H.num[0][0], z) / np.polyval(H.den[0][0], z)
    return out


@pytest.mark.parametrize("T", [2.5e-4, 1.0, 1e-6])
def test_sections_hold_a_controller_expanded_coefficients_cannot(T):
    """Twelve random poles and eleven zeros (real and complex) far below the Nyquist frequency: their
    digital cascade of sections equals K̂(jν) at e^{jωT} to 1e-9 where z_plane must refuse (T = 0.25 ms,
    and the same controller at other time scales), and validate and hybrid_response take the cascade."""
    rng = np.random.default_rng(5)
    c = T / 2.5e-4                                      # the controller's frequencies scale with 1/T

    def roots(n):
        out = list(-rng.uniform(0.3, 30, n - 4) / c)
        for _ in range(2):
            r = rng.uniform(1, 20) / c * np.exp(1j * rng.uniform(0.55, 0.95) * np.pi)
            out += [r, np.conj(r)]
        return np.real(np.poly(out))
    K = control.tf(3.0 * roots(11) / c, roots(12))
    parts = sampled.sections(K, T)
    assert all(H.dt == T and H.den[0][0].size <= 3 for H in parts)
    w = np.geomspace(1e-3, 0.99 * np.pi, 300) / T
    z = np.exp(1j * w * T)
    want = systems.frequency_response(K, sampled.w_frequency(w, T))
    assert np.allclose(_cascade(parts, z), want, rtol=1e-9, atol=0)
    if T == 2.5e-4:
        with pytest.raises(ValueError, match="expanded coefficients"):
            sampled.controller(K, T)
    with pytest.raises(ValueError, match="improper"):
        sampled.sections(control.tf([1.0, 1.0, 1.0], [1.0, 2.0]), T)


def test_validate_and_hybrid_take_a_cascade():
    T = 1e-3
    wp = sampled.w_problem(qftedu.Problem(horowitz.plant, [0.5, 5.0, 15.0], margin=1.2, n=6), T)
    parts = sampled.sections(horowitz.controller, T)
    Kz = sampled.controller(horowitz.controller, T)
    a = sampled.validate(wp, parts, n_random=10, points=200)
    b = sampled.validate(wp, Kz, n_random=10, points=200)
    assert a.excess("margin |T|") == pytest.approx(b.excess("margin |T|"), abs=1e-9)
    G = horowitz.plant.tf(k=3.0, a=2.0)
    ya = sampled.hybrid_step(G, parts, T, F=sampled.sections(horowitz.prefilter, T), samples=300, substeps=4)[1]
    yb = sampled.hybrid_step(G, Kz, T, F=sampled.controller(horowitz.prefilter, T), samples=300, substeps=4)[1]
    assert np.allclose(ya, yb, atol=1e-9)
    with pytest.raises(ValueError, match="empty"):
        sampled.validate(wp, [])


def test_w_problem_imposes_the_margin_up_to_the_nyquist_frequency():
    """The sampled problem's margin frequencies reach 0.99 π/T in real frequency (6 a decade from 1.5 times
    the highest design frequency), and the family's high-frequency gain spread there is wider than at the
    highest design frequency: why a U-contour built at π/T would over-ask."""
    T = 1e-3
    wp = sampled.w_problem(horowitz.problem, T)
    omega = sampled.real_frequency(wp.margin_frequencies, T)
    assert omega.max() == pytest.approx(0.99 * np.pi / T, rel=1e-9)
    assert omega.min() == pytest.approx(1.5 * horowitz.frequencies.max(), rel=1e-9)
    assert np.all(np.diff(np.log10(omega)) <= 1 / sampled.MARGIN_PER_DECADE + 1e-12)
    assert sampled.w_problem(horowitz.problem, T, margin_to_nyquist=False).margin_frequencies.size == 0
    v = horowitz.plant.vertices()
    spread = lambda nu: np.ptp(20 * np.log10(np.abs(wp.plant.response([nu], v)[0])))   # noqa: E731
    assert spread(wp.u_contour.w[0]) > spread(wp.frequencies.max()) + 10


def test_a_sampled_design_passes_validation_and_the_hybrid_simulation():
    """A PDD2 with its roll-off designed on the sampled running example at T = 0.25 ms (fixed_structure on
    the w-plane bounds): sampled.validate finds every margin met and every loop stable, and the hybrid
    simulation agrees: sinusoids through the continuous vertex plants come out amplified by at most M at
    six frequencies, and every step response settles."""
    from qftedu.shaping import fixed_structure
    T = 0.25e-3
    wp = sampled.w_problem(qftedu.Problem(horowitz.plant, horowitz.frequencies, margin=1.2, n=8,
                                          tracking=(horowitz.tracking_upper, horowitz.tracking_lower),
                                          tracking_max_frequency=10.0), T)
    s = control.tf("s")
    G = 1 / (s ** 2 / 1660 ** 2 + s / 1660 + 1) / (1 + s / 1660)
    K = fixed_structure(wp.bounds, wp.nominal * G, "pdd2", u_contour=wp.u_contour).K * G
    Kz = sampled.controller(K, T)
    rep = sampled.validate(wp, Kz, n_random=60)
    assert rep.excess("margin |T|") <= rep.tol_db and rep.excess("tracking spread") <= rep.tol_db and not rep.unstable
    N = 8000
    for k_, a_ in [(1, 1), (1, 10), (10, 1), (10, 10)]:
        Gp = horowitz.plant.tf(k=k_, a=a_)
        for m in (3, 20, 100, 400, 1500, 5000):                   # 2.4 … 3930 rad/s, whole periods in N samples
            w = 2 * np.pi * m / (N * T)
            k = np.arange(2 * N)
            y = sampled.hybrid_response(Gp, Kz, T, np.sin(w * T * k), delay=1, substeps=1)[1]
            amp = 2 * np.abs(np.sum(y[N:] * np.exp(-1j * w * T * k[N:]))) / N
            assert amp <= 1.2 * (1 + 2e-3), (k_, a_, w, amp)
        y = sampled.hybrid_step(Gp, Kz, T, samples=20000, substeps=2)[1]
        assert abs(y[-1] - 1) < 1e-3 and np.all(np.isfinite(y))
