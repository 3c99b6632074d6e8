"""The 2×2 case (qftedu.cases.mimo_2x2): the published design meets every spec for a fine grid and
random draws of a, on a dense frequency grid, with stability decided independently of the design
code (roots of the characteristic polynomial built by hand); the effective template against direct
matrix algebra."""
import control
import numpy as np
import pytest

from qftedu import mimo
from qftedu.cases import mimo_2x2 as case

A_VALUES = np.concatenate([np.linspace(6, 8, 101), np.random.default_rng(0).uniform(6, 8, 200)])
W = np.geomspace(0.01, 1000, 2000)


@pytest.fixture(scope="module")
def report():
    return case.validate(case.controllers, case.prefilters, A_VALUES, W)


def test_every_spec_met(report):
    for k in ("tracking 1", "tracking 2"):
        assert report[k] <= 1e-3, (k, report[k])        # dB; the prefilters touch the band at low ω
    for k in ("coupling 12", "coupling 21", "margin 1", "margin 2"):
        assert report[k] <= 0, (k, report[k])
    assert report["stability"] < 0 and report["stability_char"] < 0


def test_stability_by_hand_built_characteristic_polynomial():
    s = control.tf("s")
    for a in A_VALUES:
        dd = np.array([1, 0.03 * a, 10.0])
        (n1, d1), (n2, d2) = [(np.asarray(G.num[0][0], float), np.asarray(G.den[0][0], float)) for G in case.controllers]
        pm, pa = np.polymul, np.polyadd
        delta = a * 8 - (3 + 0.5 * a) * 1
        char = pa(pa(pm(pm(dd, dd), pm(d1, d2)), pm(dd, pa(pm([a], pm(n1, d2)), pm([8.0], pm(n2, d1))))), delta * pm(n1, n2))
        assert np.roots(char).real.max() < 0, a
    # and a destabilising controller is caught by both routes
    bad = [-case.controllers[0], case.controllers[1]]
    assert case.characteristic_roots(bad, 6.0).real.max() > 0 and not mimo.is_stable(case.plant.tf(a=6.0), bad)
    assert s is not None


def test_channels_directly_with_the_prefilter():
    """|T_ij| by solving (I + PG) T = PG F at each frequency, for a few a, against the specs."""
    w = np.geomspace(0.01, 10, 300)
    for a in (6.0, 6.77, 8.0):
        for x in w:
            sj = 1j * x
            dd = sj ** 2 + 0.03 * a * sj + 10
            P = np.array([[a, 3 + 0.5 * a], [1, 8]]) / dd
            G = np.diag([complex(g(sj)) for g in case.controllers])
            F = np.diag([complex(f(sj)) for f in case.prefilters])
            T = np.linalg.solve(np.eye(2) + P @ G, P @ G)
            for k in range(2):
                m = abs((T @ F)[k, k])
                assert abs(case.tracking_lower[k](sj)) * (1 - 2e-4) <= m <= abs(case.tracking_upper[k](sj)) * (1 + 2e-4)
            if x <= case.coupling_max_frequency:
                assert abs(T[0, 1]) <= case.coupling_max and abs(T[1, 0]) <= case.coupling_max


def test_effective_template_against_matrix_algebra():
    w = np.array([0.5, 3.16, 20.0])
    g1 = case.controllers[0]
    tpl = mimo.effective_template(case.plant, w, 1, {0: g1}, "grid", 5)
    pe = case.p22_effective(g1)
    for n, x in enumerate(w):
        for m, a in enumerate(tpl.params["a"]):
            sj = 1j * x
            dd = sj ** 2 + 0.03 * a * sj + 10
            g = complex(g1(sj))
            # y2/u2 with u1 = −g1 y1: y1 = p11 u1 + p12 u2, y2 = p21 u1 + p22 u2
            y1 = (3 + 0.5 * a) / dd / (1 + g * a / dd)
            direct = 8 / dd - g / dd * y1
            assert np.isclose(tpl.points[n, m], direct)
            assert np.isclose(pe.response([x], {"a": [a]})[0, 0], direct)
    assert tpl.params["a"][0] == 7.0
