"""Fixed-structure optimisation (qftedu.shaping.fixed), checked against brute force: the specs
evaluated directly on random plants over dense frequency grids, closed-loop roots, and a direct
search of the parameter plane for a cheaper controller."""
import control
import numpy as np
import pytest

import qftedu
from qftedu import bounds
from qftedu.cases import zolotas_halikias as zh
from qftedu.shaping import fixed as fx
from qftedu.shaping import fixed_structure


# ---- independent truth --------------------------------------------------------------------------
def _draws(n=3000, seed=1):
    rng = np.random.default_rng(seed)
    k, a = rng.uniform(1, 10, n), rng.uniform(1, 10, n)
    corners = np.array([[1, 1], [1, 10], [10, 1], [10, 10]], float)
    return np.concatenate([k, corners[:, 0]]), np.concatenate([a, corners[:, 1]])


def _pid_response(kp, ki, kd, w):
    return kp + ki / (1j * w) + kd * 1j * w


def _brute_force_zh(kp, ki, kd):
    """Worst margin excess (dB, dense ω), worst tracking-spread excess (dB, design ω), and the number
    of unstable closed loops (roots of s²(s+a) + k a (k_d s² + k_p s + k_i)) over random plants."""
    k, a = _draws()
    w = np.geomspace(1e-2, 1e5, 3000)[:, None]
    L = _pid_response(kp, ki, kd, w) * k * a / (1j * w * (1j * w + a))
    margin = 20 * np.log10(np.abs(L / (1 + L)).max()) - 20 * np.log10(zh.margin)
    wd = zh.frequencies[:, None]
    Ld = _pid_response(kp, ki, kd, wd) * k * a / (1j * wd * (1j * wd + a))
    T = 20 * np.log10(np.abs(Ld / (1 + Ld)))
    allowed = 20 * np.log10(np.abs(zh.tracking_upper(1j * zh.frequencies)) / np.abs(zh.tracking_lower(1j * zh.frequencies)))
    spread = (T.max(axis=1) - T.min(axis=1)) - allowed
    unstable = sum(np.any(np.roots([1, ai + ki_ * kd, ki_ * kp, ki_ * ki]).real >= 0)
                   for ki_, ai in zip(k * a, a))
    return margin, spread.max(), unstable


@pytest.fixture(scope="module")
def zh_pid():
    return fixed_structure(zh.problem.bounds, zh.problem.nominal, "pid", u_contour=zh.problem.u_contour,
                           phase_frequencies=zh.frequencies[[0, 2, 4]])


def test_zolotas_halikias_pid_meets_every_spec_by_brute_force(zh_pid):
    assert zh_pid.feasible <= zh_pid.directions
    p = zh_pid.params
    margin, spread, unstable = _brute_force_zh(p["kp"], p["ki"], p["kd"])
    assert margin <= 1e-3 and spread <= 1e-3 and unstable == 0


def test_zolotas_halikias_pid_against_the_published_pids(zh_pid):
    kd = zh_pid.params["kd"]
    # at least as good as the PID published as optimal (k_d = 3.89), within 10 % of it ...
    assert 0.9 * zh.published_pid[2] <= kd <= zh.published_pid[2]
    # ... and as good as the second published PID (k_d = 3.53, "on the bound at 30 rad/s"): by
    # brute force it misses the tracking spec there by only 0.024 dB, so the least k_d is near 3.53
    # and the PID published as optimal (3.89) is not
    m, s_, u = _brute_force_zh(*[zh.published_pid_alt[i] for i in (0, 1, 2)])
    assert m <= 0 and 0 < s_ <= 0.03 and u == 0
    assert kd <= 1.01 * zh.published_pid_alt[2]
    # both published PIDs meet the specs: the published optimum is not cheaper than ours
    m, s_, u = _brute_force_zh(*zh.published_pid)
    assert m <= 0 and s_ <= 0 and u == 0


def test_zolotas_halikias_no_cheaper_pid_by_direct_search(zh_pid):
    """A direct search of (k_p, k_i) at k_d 3 % below the optimum finds no controller meeting the
    specs on the template's plants (evaluated directly, not through the bounds)."""
    kd = 0.97 * zh_pid.params["kd"]
    tpl = zh.problem.plant.template(zh.frequencies, "edges", n=16)
    kp, ki = np.meshgrid(np.geomspace(1, 300, 120), np.concatenate([[0.0], np.geomspace(1e-3, 20, 60)]))
    kp, ki = kp.ravel(), ki.ravel()
    w = zh.frequencies[:, None, None]
    Kw = kp[None, :, None] + ki[None, :, None] / (1j * w) + 1j * kd * w
    L = Kw * tpl.points[:, None, :]
    T = 20 * np.log10(np.abs(L / (1 + L)))
    allowed = 20 * np.log10(np.abs(zh.tracking_upper(1j * zh.frequencies)) / np.abs(zh.tracking_lower(1j * zh.frequencies)))
    ok = np.all((T.max(axis=2) - T.min(axis=2)) <= allowed[:, None], axis=0)
    ok &= np.all(T.max(axis=2) <= 20 * np.log10(zh.margin), axis=0)
    assert not ok.any()


# ---- building blocks ------------------------------------------------------------------------------
@pytest.mark.parametrize("name,poles", [("pi", None), ("pd", None), ("pid", None), ("pdd2", None), ("lead-lag", (0.1, 50.0)),
                                        ("lead-lag", 20.0)])
def test_structure_transfer_function_and_basis_agree(name, poles):
    st = fx.structure(name, poles)
    x = np.linspace(1.0, 2.0, st.size)
    w = np.geomspace(0.1, 100, 7)
    K = st.tf(x)
    assert np.allclose(K(1j * w), x @ st.basis(w))


def test_pid_transfer_function():
    K = fx.structure("pid").tf([7.03, 0.1, 3.89])
    assert np.allclose(K.num[0][0], [3.89, 7.03, 0.1]) and np.allclose(K.den[0][0], [1, 0])


@pytest.mark.parametrize("name", ["pi", "pd", "pid", "pdd2", "lead-lag"])
def test_directions_have_the_prescribed_phases(name):
    """The null-space directions give the controller exactly the gridded phases at the pair."""
    st = fx.structure(name, (0.2, 30.0))
    w = np.array([0.7, 5.0])
    phases = np.arange(-80.0, 81.0, 20.0) if name in ("pi", "pid") else np.arange(-170.0, 171.0, 20.0)
    X = fx._directions(st, w[: st.size - 1], phases)
    assert X.shape[0] > 0 and np.all(X > 0)
    ph = np.angle(X @ st.basis(w[: st.size - 1]), deg=True)
    on_grid = np.min(np.abs(ph[..., None] - phases), axis=-1)
    assert on_grid.max() < 1e-8


def test_scale_for_bounds_against_a_gain_scan():
    """The smallest feasible scale of random loops, against a 0.01 dB scan of forbidden_at."""
    B = zh.problem.bounds
    rng = np.random.default_rng(3)
    st = fx.structure("pid")
    X = np.abs(rng.standard_normal((20, 3))) * np.array([10, 0.3, 3])
    L = (X @ st.basis(B.w)) * qftedu.systems.frequency_response(zh.problem.nominal, B.w)
    # put every loop on grid phases, so the bands are read exactly
    L = np.abs(L) * np.exp(1j * np.radians(np.round(np.angle(L, deg=True))))
    lam = fx.scale_for_bounds_db(B, L)
    scan = np.arange(-200, 200, 0.01)
    for row, lam_k in zip(L, lam):
        m = 20 * np.log10(np.abs(row))[:, None] + scan[None, :]
        bad = np.zeros(scan.size, bool)
        for i in range(B.w.size):
            bad |= B.forbidden_at(i, np.full(scan.size, np.angle(row[i], deg=True)), m[i])
        first = scan[np.argmax(~bad)] if (~bad).any() else np.nan
        if np.isnan(lam_k):
            assert bad.all()
        else:
            assert abs(first - lam_k) <= 0.011


def test_pd_optimum_against_a_brute_force_scan():
    """The PD optimum k_p + k_d s on the Zolotas–Halikias bounds meets every bound with a stable
    loop, and a scan of 14 400 PDs with a k_d 0.5 % or more below it finds none that does."""
    B, P0 = zh.problem.bounds, zh.problem.nominal
    r = fixed_structure(B, P0, "pd", u_contour=zh.problem.u_contour)
    assert np.allclose(r.K.num[0][0], [r.params["kd"], r.params["kp"]]) and np.allclose(r.K.den[0][0], [1.0])
    assert B.satisfied(qftedu.systems.frequency_response(r.K * P0, B.w)).all() and qftedu.stability.is_stable(r.K * P0)
    kp, kd = np.meshgrid(np.geomspace(r.params["kp"] / 30, r.params["kp"] * 30, 120),
                         np.linspace(r.params["kd"] / 20, r.params["kd"] * 0.995, 120))
    P = qftedu.systems.frequency_response(P0, B.w)
    L = (kp.ravel()[:, None] + 1j * kd.ravel()[:, None] * B.w[None, :]) * P[None, :]
    met = np.array([B.satisfied(row).all() for row in L])
    assert not any(qftedu.stability.is_stable(control.tf([d, p], [1.0]) * P0)
                   for p, d in zip(kp.ravel()[met], kd.ravel()[met]))


def test_pdd2_and_lead_lag_meet_the_bounds(zh_pid):
    B, P0 = zh.problem.bounds, zh.problem.nominal
    for name, poles in (("pdd2", None), ("lead-lag", (0.01, 300.0))):
        r = fixed_structure(B, P0, name, poles=poles, u_contour=zh.problem.u_contour,
                            phase_frequencies=zh.frequencies[[0, 2, 4]])
        L0 = qftedu.systems.frequency_response(r.K * P0, B.w)
        assert B.satisfied(L0).all() and qftedu.stability.is_stable(r.K * P0)
        assert all(v > 0 for v in r.params.values())


def test_unstable_and_non_minimum_phase_plants(s):
    """A PID on an unstable plant and on a non-minimum-phase one: every random plant's closed loop
    is stable (roots) and within the margin on a dense grid."""
    for model, ranges in ((lambda s, k, a: k / ((s - a) * (s + 10)), dict(k=(20.0, 40.0), a=(0.5, 1.0))),
                          (lambda s, k, z: k * (1 - s / z) / (s * (s + 1)), dict(k=(1.0, 2.0), z=(8.0, 12.0)))):
        plant = qftedu.UncertainPlant(model, **ranges)
        pr = qftedu.Problem(plant, [0.1, 0.5, 1, 2, 5, 10], margin=1.4, n=6,
                            margin_frequencies=np.geomspace(0.05, 200, 30))
        r = fixed_structure(pr.bounds, pr.nominal, "pid", u_contour=pr.u_contour)
        draws = plant.random(200, seed=5)
        w = np.geomspace(1e-3, 1e4, 2000)
        for j in range(200):
            G = plant.tf(**{k: float(v[j]) for k, v in draws.items()})
            L = r.K * G
            num, den = L.num[0][0], L.den[0][0]
            assert np.all(np.roots(np.polyadd(num, den)).real < 0)
            Lw = L(1j * w)
            assert np.abs(Lw / (1 + Lw)).max() <= 1.4 * 1.002


def test_errors(s):
    B, P0 = zh.problem.bounds, zh.problem.nominal
    with pytest.raises(ValueError, match="unknown structure"):
        fixed_structure(B, P0, "pidd")
    with pytest.raises(ValueError, match="pole"):
        fixed_structure(B, P0, "lead-lag")
    with pytest.raises(ValueError, match="phase_step_deg"):
        fixed_structure(B, P0, "pid", phase_step_deg=0)
    with pytest.raises(ValueError, match="phase_frequencies"):
        fixed_structure(B, P0, "pid", phase_frequencies=[1.0])
    # a PI cannot keep this type-2 loop out of the U-contour: the loop tends to −180°
    with pytest.raises(ValueError, match="U-contour|meets every bound"):
        fixed_structure(B, P0, "pi", u_contour=zh.problem.u_contour)


def test_roll_off_makes_an_ideal_controller_proper_and_changes_little_below_crossover(s):
    K = fx.structure("pdd2").tf([17.0, 42.0, 0.5])
    Kr = fx.roll_off(K, crossover=50.0)
    assert len(Kr.den[0][0]) == len(Kr.num[0][0])               # proper: biproper here
    w = np.geomspace(0.01, 50, 200)
    ratio = Kr(1j * w) / K(1j * w)
    assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < 0.5 and np.max(np.abs(np.angle(ratio, deg=True))) < 12
    assert fx.roll_off(1 / (s + 1), 10.0) is not None
    with pytest.raises(ValueError, match="crossover"):
        fx.roll_off(K, crossover=0)


@pytest.mark.parametrize("c", [1.0, 1e6, 1e-6])
def test_stable_parameters_at_any_time_scale(c):
    """Closed-loop stability of many PIDs and PDD2s at once, against np.roots of each characteristic
    polynomial at time scale 1, for the same loops in other units (s → s/c: K(s/c)·P(s/c))."""
    rng = np.random.default_rng(4)
    P1 = control.tf([1.0], [1.0, 0.4, 4.0, 0.0])   # type 1 with a lightly damped pair

    def in_units(poly):   # p(s/c): the coefficient of s^k divided by c^k
        return np.asarray(poly, float) * c ** -np.arange(len(poly) - 1, -1, -1.0)
    Pc = control.tf(in_units(P1.num[0][0]), in_units(P1.den[0][0]))
    w = np.geomspace(0.01, 100, 7)
    assert np.allclose(qftedu.systems.frequency_response(Pc, c * w), qftedu.systems.frequency_response(P1, w))
    for name, powers in (("pid", np.array([0, -1, 1])), ("pdd2", np.array([0, 1, 2]))):
        st = fx.structure(name)
        X = np.exp(rng.uniform(-3, 3, (400, 3)))
        truth = []
        for x in X:
            L = st.tf(x) * P1
            r = np.roots(np.polyadd(L.num[0][0], L.den[0][0]))
            truth.append(bool(np.all(r.real < -1e-6 * np.abs(r))))
        Xc = X * c ** -powers.astype(float)       # K(s/c): each parameter of s^p divided by c^p
        assert 40 < sum(truth) < 360, sum(truth)
        assert fx.stable_parameters(st, Xc, Pc).tolist() == truth, name
