"""The self-checks of exercises/08-fixed-structure-controllers.ipynb: right answers pass, wrong ones fail with a
hint and without the expected value; expected values checked against independent computation (direct evaluation
over templates and random plants, closed-loop roots, a brute-force search of the parameter plane)."""
import control
import numpy as np
import pytest

from qftedu.cases import horowitz, zolotas_halikias as zh
from qftedu.check import ex08
from qftedu.shaping import fixed_structure

s = control.tf("s")


def _hides(result, *values):
    for v in values:
        for digits in (2, 3):
            assert f"{v:.{digits}f}" not in result.message


def _phase_matrix():
    w = np.array([1.0, 10.0])
    return np.column_stack([np.tan(np.radians([-10.0, 30.0])), 1 / w, -w])


def test_phase_equations():
    A = _phase_matrix()
    x = np.linalg.svd(A)[2][-1]
    x = x * np.sign(x[0])
    # independent: the PID built by python-control has the prescribed phases
    K = (x[2] * s ** 2 + x[0] * s + x[1]) / s
    for w, th in ((1.0, -10.0), (10.0, 30.0)):
        assert np.degrees(np.angle(complex(K(1j * w)))) == pytest.approx(th, abs=1e-9)
    assert ex08.phase_equations(A, x) and ex08.phase_equations(A, 4.2 * x)
    r = ex08.phase_equations(np.column_stack([np.tan([-10.0, 30.0]), A[:, 1:]]), x)   # degrees fed to tan
    assert not r and r.message.startswith("✘ A") and "Hint" in r.message and "x:" not in r.message
    r = ex08.phase_equations(A, -x)
    assert not r and "positive" in r.message
    r = ex08.phase_equations(A, [1.0, 1.0, 1.0])
    assert not r and "prescribed phases" in r.message
    _hides(r, *x)
    assert "shape" in ex08.phase_equations(A[:1], x).message
    assert "numeric" in ex08.phase_equations("A", x).message


def test_least_scale_against_direct_evaluation_over_the_template():
    grid, exact = ex08._least_scale()
    assert abs(grid - exact) < 0.01
    assert ex08.least_scale(grid) and ex08.least_scale(exact)
    tpl = zh.problem.template
    i = int(np.flatnonzero(tpl.w == 30.0)[0])
    x = np.array(ex08.DIRECTION)
    K30 = x[0] + x[1] / 30j + x[2] * 30j
    delta = 20 * np.log10(abs(complex(zh.tracking_upper(30j))) / abs(complex(zh.tracking_lower(30j))))

    def met(lam_db):
        L = 10 ** (lam_db / 20) * K30 * tpl.points[i]
        T = np.abs(L / (1 + L))
        return T.max() <= zh.margin and 20 * np.log10(T.max() / T.min()) <= delta

    assert met(exact + 0.02) and not met(exact - 0.02)
    r = ex08.least_scale(exact + 0.2)
    assert not r and "Hint" in r.message
    _hides(r, exact, grid)
    assert not ex08.least_scale(10 ** (exact / 20))     # a linear gain, not dB
    assert "number" in ex08.least_scale("23").message


def test_search_against_a_brute_force_plane_search():
    r = ex08._search()
    kd = r.params["kd"]
    assert ex08.search(r.K, kd)
    # independent: no (k_p, k_i) meets the margin and tracking directly over the template, at every design
    # and margin frequency, with 3 % less k_d; with 2 % more some do
    pb = ex08.problem()
    w_all = np.union1d(pb.frequencies, pb.margin_frequencies)
    tpl = pb.plant.template(w_all, "edges", n=16)
    trk = np.isin(w_all, pb.frequencies[pb.frequencies <= 10])
    delta = 20 * np.log10(np.abs(horowitz.tracking_upper(1j * w_all[trk])) / np.abs(horowitz.tracking_lower(1j * w_all[trk])))
    kp, ki = np.meshgrid(np.geomspace(3, 60, 90), np.concatenate([[0.0], np.geomspace(1e-4, 3, 25)]))
    kp, ki = kp.ravel(), ki.ravel()
    w = w_all[:, None, None]

    def n_feasible(kd_):
        L = (kp[None, :, None] + ki[None, :, None] / (1j * w) + 1j * kd_ * w) * tpl.points[:, None, :]
        T = 20 * np.log10(np.abs(L / (1 + L)))
        ok = np.all(T.max(axis=2) <= 20 * np.log10(1.2), axis=0)
        return int((ok & np.all(T[trk].max(axis=2) - T[trk].min(axis=2) <= delta[:, None], axis=0)).sum())

    assert n_feasible(0.97 * kd) == 0 and n_feasible(1.02 * kd) > 0
    # wrong answers
    res = ex08.search(r.K, 0.9 * kd)
    assert not res and res.message.startswith("✘ k_d") and "K's k_d" not in res.message
    _hides(res, kd)
    res = ex08.search(1.5 * r.K, kd)                    # meets the bounds, not the least k_d
    assert not res and "K's k_d" in res.message
    res = ex08.search(horowitz.controller, kd)          # not a PID
    assert not res and "not a PID" in res.message
    assert "TransferFunction" in ex08.search("K", kd).message
    assert not ex08.search(r.K, "3.07")


def test_pi_limit_against_evaluation_and_the_search():
    for K, lim in ((13 + 0.2 / s, -180.0), (13 + 0.2 / s + 3.5 * s, -90.0)):
        ph = np.degrees(np.angle(complex((K * zh.problem.nominal)(1j * 1e8))))
        assert abs((ph - lim + 180) % 360 - 180) < 1e-3
    with pytest.raises(ValueError):
        fixed_structure(zh.problem.bounds, zh.problem.nominal, "pi", u_contour=zh.problem.u_contour,
                        phase_frequencies=zh.frequencies[[0, 2, 4]])
    assert ex08.pi_limit(-180.0, -90.0, False)
    assert ex08.pi_limit(180.0, 270.0, False)           # the same angles modulo 360°
    r = ex08.pi_limit(-90.0, -180.0, False)
    assert not r and "PI loop" in r.message and "PID loop" in r.message
    r = ex08.pi_limit(-180.0, -90.0, True)
    assert not r and "PI feasible" in r.message and "Hint" in r.message
    assert "True or False" in ex08.pi_limit(-180.0, -90.0, "no").message


def test_brute_force_against_the_plant_model():
    k, a = ex08.draws()
    assert k.size == a.size == 2004 and np.all((k >= 1) & (k <= 10) & (a >= 1) & (a <= 10))
    w = ex08.dense_frequencies()
    P = zh.plant.response(w, dict(k=k, a=a))             # the plant model itself, not the formula
    kp, ki, kd = zh.published_pid_alt
    Kw = np.array([complex(zh.pid(kp, ki, kd)(1j * x)) for x in w])[:, None]
    T = np.abs(Kw * P / (1 + Kw * P))
    P30 = zh.plant.response([30.0], dict(k=k, a=a))[0]
    K30 = complex(zh.pid(kp, ki, kd)(30j))
    T30 = 20 * np.log10(np.abs(K30 * P30 / (1 + K30 * P30)))
    delta = 20 * np.log10(abs(complex(zh.tracking_upper(30j))) / abs(complex(zh.tracking_lower(30j))))
    max_T, excess = float(T.max()), float(T30.max() - T30.min() - delta)
    assert 1.17 < max_T < 1.19 and 0.0 < excess < 0.05           # within 0.05 dB of the bound: rounding
    assert ex08.brute_force(max_T, excess)
    r = ex08.brute_force(20 * np.log10(max_T), excess)
    assert not r and "max|T|" in r.message and "tracking" not in r.message
    r = ex08.brute_force(max_T, -excess)
    assert not r and "tracking excess" in r.message and "max|T|:" not in r.message
    _hides(r, max_T, excess)
    assert not ex08.brute_force(None, excess)
