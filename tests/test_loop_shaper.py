"""The loop shaper's callback logic, driven in plain pytest, against direct evaluation."""
import control
import numpy as np
import pytest

from qftedu import shaping
from qftedu.cases import horowitz
from qftedu.systems import closed_loop_poles
from qftedu.widgets import LoopShaper

s = control.tf("s")


def direct_met(K):
    """Every template plant meets |T| ≤ 1.2 at every design frequency, and the tracking spread at
    ω ≤ 10: evaluated directly over the template, without the bounds."""
    tpl = horowitz.problem.template
    L0 = np.array([complex((K * horowitz.problem.nominal)(1j * w)) for w in tpl.w])
    L = L0[:, None] * tpl.points / tpl.nominal_values[:, None]
    T = np.abs(L / (1 + L))
    ok = T.max(axis=1) <= 1.2
    d = 20 * np.log10(np.abs(horowitz.tracking_upper(1j * tpl.w)) / np.abs(horowitz.tracking_lower(1j * tpl.w)))
    spread = 20 * np.log10(T.max(axis=1) / T.min(axis=1))
    return ok & np.where(tpl.w <= 10, spread <= d, True)


def tharewal(scale=1.0):
    k = scale * 3462219 * 3.85 / (931.27 * 946.83)
    return [shaping.gain(k), shaping.real_zero(3.85), shaping.real_pole(931.27), shaping.real_pole(946.83)]


def test_published_design_meets_every_bound_and_the_readout_says_so():
    ls = LoopShaper(elements=tharewal())
    K = ls.K
    np.testing.assert_array_equal(ls.met, direct_met(K))
    assert ls.met.all() and ls.stable
    assert np.all(closed_loop_poles(K * horowitz.problem.nominal).real < 0)
    assert "violated" not in ls.readout.value and "stable" in ls.readout.value
    assert ls.crossover == pytest.approx(4.8, rel=0.05)


def test_gain_slider_moves_the_loop_and_the_verdicts():
    ls = LoopShaper(elements=tharewal())
    ls.selected.value = 0
    k0 = ls.elements[0].params["k"]
    ls.sliders[0][0].value = 0.05 * k0          # far too little gain
    assert ls.elements[0].params["k"] == pytest.approx(0.05 * k0, rel=1e-9)
    np.testing.assert_array_equal(ls.met, direct_met(ls.K))
    assert not ls.met.all() and "violated" in ls.readout.value
    # the loop line moved down by 26 dB
    _, mag = ls.loop_line.get_data()
    full = 20 * np.log10(np.abs((ls.K * horowitz.problem.nominal)(1j * ls.w)))
    np.testing.assert_allclose(mag, full, atol=1e-9)
    # a typed value does the same
    ls.texts[0].value = k0
    assert ls.met.all()


def test_add_remove_undo_and_export():
    ls = LoopShaper()
    assert len(ls.elements) == 1
    ls.kind.value = "integrator"
    ls.add.click()
    ls.kind.value = "lead"
    ls.add.click()
    assert [e.kind for e in ls.elements] == ["gain", "integrator", "lead"]
    ls.sliders[0][1].value = 0.5                # the lead's phase: half way along its slider, 1°…85°
    assert ls.elements[2].params["phase_deg"] == pytest.approx(43.0)
    assert ls.texts[0].value == pytest.approx(43.0)
    ls.sliders[1][0].value = 3.0                # its frequency (a log slider)
    assert ls.elements[2].params["w_max"] == pytest.approx(3.0, rel=1e-6)
    ls.undo.click()                             # one undo per edited element
    assert ls.elements[2].params["phase_deg"] == pytest.approx(45.0)
    ls.remove.click()
    assert [e.kind for e in ls.elements] == ["gain", "integrator"]
    ls.export.click()
    w = np.array([0.3, 3.0])
    np.testing.assert_allclose(np.array([complex(ls.exported(1j * x)) for x in w]), 1 / (1j * w))
    assert "exported K" in ls.readout.value


def test_unstable_loop_is_reported():
    ls = LoopShaper(elements=[shaping.gain(1e4), shaping.integrator()])
    Z = int(np.sum(closed_loop_poles(ls.K * horowitz.problem.nominal).real > 0))
    assert (not ls.stable) == (Z > 0)
    assert Z > 0 and "unstable" in ls.readout.value


def test_typed_value_is_kept_exactly_when_the_slider_echoes_it():
    ls = LoopShaper()
    ls.texts[0].value = 30.0
    assert ls.elements[0].params["k"] == 30.0
    log_slider = ls.sliders[0][0]
    log_slider.value = 10 ** np.log10(30.0) * (1 + 2e-16)  # the browser's echo: 10^(log10 30), rounded
    assert ls.elements[0].params["k"] == 30.0
    log_slider.value = 45.0     # a real move
    assert ls.elements[0].params["k"] == 45.0


def test_late_values_do_not_reach_the_next_element():
    """A value from the browser may arrive after the selection moved on (a drag's last move, the
    echo of a value the kernel set): it reaches the previous selection's sliders and number boxes,
    which no longer edit anything, never the element selected now."""
    ls = LoopShaper()
    ls.texts[0].value = 300.0                 # gain k = 300 (log slider of slot 0)
    old_log, old_lin = ls.sliders[0]
    old_text = ls.texts[0]
    ls.kind.value = "lead"
    ls.add.click()                            # now editing the lead: slot 0 is phase_deg (linear)
    lead = ls.elements[1]
    old_log.value = 300.0000000000001         # the gain slider's late echo
    old_lin.value = 0.25
    old_text.value = 299.0
    assert ls.elements[1] == lead and ls.elements[0].params["k"] == 300.0
    assert "one network" not in ls.readout.value  # not read as a 300° lead
    ls.kind.value = "real pole"
    ls.add.click()                            # slot 0: the pole's w (log slider again)
    pole = ls.elements[2]
    old_log.value = 3.0
    assert ls.elements[2] == pole and ls.elements[0].params["k"] == 300.0


def test_every_move_is_applied_even_back_to_an_earlier_value():
    """A drag back to a value the slider had before (wiggling a handle) moves the loop: the old
    echo filter ignored any value equal to one of the last 8 the kernel set (issue 16)."""
    ls = LoopShaper()
    log = ls.sliders[0][0]
    seen = []
    for v in [2.0, 3.0, 2.0, 3.0, 1.0, 2.0, 1.0, 1.0, 5.0, 2.0]:
        log.value = v
        assert ls.elements[0].params["k"] == v
        assert ls.texts[0].value == v
        assert ls.selected.options[0][0] == f"1: {shaping.gain(v)}"
        _, mag = ls.loop_line.get_data()
        full = 20 * np.log10(v * np.abs(horowitz.problem.nominal(1j * ls.w)))
        np.testing.assert_allclose(mag, full, atol=1e-9)
        seen.append(ls.readout.value)
    assert seen[0] == seen[2] and seen[1] == seen[3] and seen[0] != seen[1]


def test_typed_values_beyond_the_slider_stay_typed():
    """A typed gain beyond the slider's range puts the handle at the end of the track; the slider's
    echo of that position does not clip the gain."""
    ls = LoopShaper()
    ls.texts[0].value = 1e9
    log = ls.sliders[0][0]
    assert log.value == 1e7 and ls.elements[0].params["k"] == 1e9
    log.value = 1e7 * (1 + 1e-15)
    assert ls.elements[0].params["k"] == 1e9
    log.value = 1e6
    assert ls.elements[0].params["k"] == 1e6


def test_margin_checked_between_design_frequencies():
    """Tharewal's G_A meets every design-frequency bound, yet peaks at |T| = 1.203 near 2.9 rad/s:
    the dense check finds it, and a direct evaluation with each plant's TransferFunction agrees."""
    ls = LoopShaper(elements=tharewal())
    tpl = horowitz.problem.template
    def max_T(w):
        return max(abs(complex((ls.K * horowitz.plant.tf(k=k, a=a))(1j * w)) /
                       (1 + complex((ls.K * horowitz.plant.tf(k=k, a=a))(1j * w))))
                   for k, a in zip(tpl.params["k"], tpl.params["a"]))
    assert ls.met.all()
    assert ls.max_T == pytest.approx(max_T(ls.max_T_frequency), rel=1e-9)
    assert ls.max_T > 1.2 and 2 < ls.max_T_frequency < 5
    assert all(max_T(w) <= ls.max_T + 1e-12 for w in ls.w[::40])
    assert f"{ls.max_T:.3f}" in ls.readout.value


def test_loop_shaper_on_a_problem_with_margin_only_frequencies():
    """Bounds at design and margin-only frequencies: the design-frequency readouts stay per design
    frequency, and the margin-only ones are checked too (against BoundSet.satisfied)."""
    import qftedu
    from qftedu.cases import horowitz
    from qftedu.widgets import LoopShaper

    pr = qftedu.Problem(horowitz.plant, horowitz.frequencies, margin=1.2,
                        tracking=(horowitz.tracking_upper, horowitz.tracking_lower), tracking_max_frequency=10,
                        n=4, margin_frequencies=np.geomspace(0.05, 500, 20))
    ls = LoopShaper(pr, elements=horowitz.controller_elements)
    ls.update()
    assert ls.met.shape == (horowitz.frequencies.size,)
    L0 = qftedu.systems.frequency_response(horowitz.controller * pr.nominal, pr.bounds.w)
    ok = pr.bounds.satisfied(L0)
    extra = ~np.isin(pr.bounds.w, horowitz.frequencies)
    assert np.array_equal(ls.met_extra, ok[extra])
    assert "margin-only frequencies" in ls.readout.value
