"""The PID explorer's callback logic in plain pytest: its feasibility map, point verdicts, readouts and
artists against exact bound checks, closed-loop roots and direct evaluation over the template."""
from types import SimpleNamespace

import numpy as np
import pytest

from qftedu.cases import zolotas_halikias as zh
from qftedu.shaping import fixed_structure
from qftedu.systems import frequency_response
from qftedu.widgets import PIDExplorer
from qftedu.widgets.pid_explorer import FEASIBLE_RGBA

B, P0 = zh.problem.bounds, zh.problem.nominal


@pytest.fixture(scope="module")
def result():
    return fixed_structure(B, P0, "pid", u_contour=zh.problem.u_contour, phase_frequencies=zh.frequencies[[0, 2, 4]])


@pytest.fixture(scope="module")
def explorer(result):
    return PIDExplorer(zh.problem, result=result, presets={"published": zh.published_pid})


def loop(kp, ki, kd, w):
    """L0 = (k_p + k_i/s + k_d s)·P0 at s = jω, evaluated directly."""
    w = np.asarray(w, dtype=float)
    return (kp + ki / (1j * w) + kd * 1j * w) * frequency_response(P0, w)


def roots_stable(kp, ki, kd):
    """Nominal closed loop s²(s + 1) + k_d s² + k_p s + k_i by its roots."""
    return bool(np.all(np.roots([1.0, 1.0 + kd, kp, ki]).real < 0))


def template_ok(kp, ki, kd):
    """Margin and tracking spread met over the template's plants at every design frequency, directly."""
    tpl = zh.problem.template
    L = loop(kp, ki, kd, tpl.w)[:, None] * tpl.points / tpl.nominal_values[:, None]
    T = np.abs(L / (1 + L))
    delta = 20 * np.log10(np.abs(zh.tracking_upper(1j * tpl.w)) / np.abs(zh.tracking_lower(1j * tpl.w)))
    return bool(np.all(T.max(axis=1) <= zh.margin) and np.all(20 * np.log10(T.max(axis=1) / T.min(axis=1)) <= delta))


def set_point(e, kd, kp, ki):
    e.kd.value, e.kp.value, e.ki.value = kd, kp, ki


def test_optimum_marker_is_fixed_structures_result(explorer, result):
    x, y = explorer.star.get_data()
    assert x[0] == pytest.approx(result.params["kp"]) and y[0] == pytest.approx(result.params["ki"])
    assert explorer.kd.value == pytest.approx(1.1 * result.params["kd"])
    assert f"optimum {result.params['kd']:.4g}" in explorer.readout.value


def test_grid_feasibility_agrees_with_the_exact_check(explorer, result):
    """Every grid point's verdict (bands at the nearest grid phase) against BoundSet.satisfied (exact) and
    closed-loop roots; they may differ only next to the edge of a set."""
    kd = 1.05 * result.params["kd"]
    explorer.kd.value = kd
    KP, KI = np.meshgrid(explorer.kp_grid, explorer.ki_grid)
    L0 = np.stack([loop(kp, ki, kd, B.w) for kp, ki in zip(KP.ravel(), KI.ravel())], axis=1)
    exact = B.satisfied(L0).reshape(B.w.size, *KP.shape)
    differ = exact != explorer.met_grid
    assert differ.mean() < 0.002
    for i, r, c in zip(*np.nonzero(differ)):   # only at an edge: some neighbour has the other verdict
        block = explorer.met_grid[i, max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
        assert block.any() and not block.all()
    rng = np.random.default_rng(0)
    for r, c in rng.integers(0, explorer.n, (60, 2)):
        assert explorer.stable_grid[r, c] == roots_stable(KP[r, c], KI[r, c], kd)
    assert explorer.feasible_grid.any()
    np.testing.assert_array_equal(explorer.feasible_grid,
                                  explorer.met_grid.all(axis=0) & explorer.u_grid & explorer.stable_grid)
    # the shading: green exactly where every bound is met
    rgba = np.asarray(explorer.shade.get_array()).reshape(explorer.n, explorer.n, 4)
    np.testing.assert_allclose(rgba[explorer.feasible_grid], np.broadcast_to(FEASIBLE_RGBA, rgba[explorer.feasible_grid].shape))


def test_a_point_called_feasible_meets_every_spec_and_an_infeasible_one_does_not(explorer, result):
    kd = 1.05 * result.params["kd"]
    explorer.kd.value = kd
    # a feasible grid point away from every edge
    inner = explorer.feasible_grid.copy()
    inner[1:-1, 1:-1] &= (explorer.feasible_grid[:-2, 1:-1] & explorer.feasible_grid[2:, 1:-1]
                          & explorer.feasible_grid[1:-1, :-2] & explorer.feasible_grid[1:-1, 2:])
    r, c = np.argwhere(inner)[len(np.argwhere(inner)) // 2]
    kp, ki = explorer.kp_grid[c], explorer.ki_grid[r]
    set_point(explorer, kd, kp, ki)
    assert explorer.feasible and explorer.violations == []
    assert B.satisfied(loop(kp, ki, kd, B.w)).all() and roots_stable(kp, ki, kd) and template_ok(kp, ki, kd)
    assert "every bound met" in explorer.readout.value and "feasible" in explorer.readout.value
    assert explorer.point.get_markeredgecolor() == "tab:green"
    np.testing.assert_allclose(np.ravel(explorer.point.get_data()), [kp, ki])
    # twice the proportional gain: the margin between 2 and 10 rad/s fails
    explorer.kp.value = 2 * kp
    exact = B.satisfied(loop(2 * kp, ki, kd, B.w))
    assert not explorer.feasible and not exact.all()
    np.testing.assert_array_equal(explorer.met, exact)
    assert [w for w, _ in sorted(explorer.violations)] == B.w[~exact].tolist()
    w_worst, by = explorer.violations[0]
    assert by == pytest.approx(-B.clearance_db(loop(2 * kp, ki, kd, B.w)).min())
    assert f"at {w_worst:.3g} rad/s violated by {by:.2f} dB" in explorer.readout.value
    assert "infeasible" in explorer.readout.value and explorer.point.get_markeredgecolor() == "tab:red"


def test_below_the_optimum_nothing_is_feasible(explorer, result):
    explorer.kd.value = 0.99 * result.params["kd"]
    assert not explorer.feasible_grid.any()
    assert "no grid point" in explorer.plane_title.get_text()
    explorer.kd.value = 1.1 * result.params["kd"]
    assert explorer.feasible_grid.sum() > 100
    assert f"{explorer.feasible_grid.sum()} of {explorer.n ** 2}" in explorer.plane_title.get_text()


def test_published_pid_preset_and_its_loop(explorer):
    explorer.go_to.value = "published"
    assert explorer.go_to.value is None
    kp, ki, kd = zh.published_pid
    assert (explorer.kp.value, explorer.ki.value, explorer.kd.value) == pytest.approx((kp, ki, kd))
    assert explorer.feasible == (B.satisfied(loop(kp, ki, kd, B.w)).all() and roots_stable(kp, ki, kd))
    assert explorer.feasible and template_ok(kp, ki, kd)
    # the loop on the Nichols chart is K·P0 of the current PID, on the dense grid
    _, mag = explorer.loop_line.get_data()
    np.testing.assert_allclose(mag, 20 * np.log10(np.abs(loop(kp, ki, kd, explorer.w_dense))), atol=1e-9)
    Kw = np.array([complex(explorer.K(1j * w)) for w in (0.3, 3.0, 30.0)])
    np.testing.assert_allclose(Kw, kp + ki / (1j * np.array([0.3, 3.0, 30.0])) + kd * 1j * np.array([0.3, 3.0, 30.0]))


def test_show_one_frequency_shades_where_its_bound_is_violated(explorer, result):
    explorer.kd.value = 1.1 * result.params["kd"]
    j = 0                                       # 0.5 rad/s
    explorer.show_group.value = j
    i = int(np.flatnonzero(np.isclose(B.w, zh.frequencies[j]))[0])
    bad = ~explorer.met_grid[i]
    assert bad.any()
    rgba = np.asarray(explorer.shade.get_array()).reshape(explorer.n, explorer.n, 4)
    assert np.all(rgba[bad & ~explorer.feasible_grid][:, 3] > 0)
    assert np.all(rgba[~bad & ~explorer.feasible_grid][:, 3] == 0)
    assert f"violated on {100 * bad.mean():.0f} %" in explorer.plane_title.get_text()
    assert len(explorer._contours) == 1
    explorer.show_group.value = "all"
    assert len(explorer._contours) > 3


def test_click_in_the_plane_moves_the_point(explorer):
    event = SimpleNamespace(inaxes=explorer.ax_plane, xdata=20.0, ydata=0.5)
    explorer._on_click(event)
    assert explorer.kp.value == pytest.approx(20.0) and explorer.ki.value == pytest.approx(0.5)
    np.testing.assert_allclose(np.ravel(explorer.point.get_data()), [20.0, 0.5])
    explorer._on_click(SimpleNamespace(inaxes=explorer.ax_chart, xdata=-100.0, ydata=3.0))
    assert explorer.kp.value == pytest.approx(20.0)


def test_a_non_pid_result_is_refused(result):
    r = fixed_structure(B, P0, "pdd2", u_contour=zh.problem.u_contour, phase_frequencies=zh.frequencies[[0, 2, 4]],
                        refine=())
    with pytest.raises(ValueError, match="PID"):
        PIDExplorer(zh.problem, result=r)
