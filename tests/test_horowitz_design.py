"""The course's design of the running example holds for the whole box, not only on the grid."""
import numpy as np

from qftedu import analysis, prefilter
from qftedu.cases import horowitz
from qftedu.systems import closed_loop_poles


def test_design_meets_every_spec_on_random_draws():
    rep = analysis.validate(horowitz.problem, horowitz.controller, horowitz.prefilter, n_random=400, seed=7)
    assert rep.ok, str(rep)
    assert rep.excess("margin |T|") < 0


def test_every_random_plant_is_stable_by_closed_loop_poles():
    rng = np.random.default_rng(3)
    for k, a in rng.uniform(1, 10, (200, 2)):
        assert np.all(closed_loop_poles(horowitz.controller * horowitz.plant.tf(k=k, a=a)).real < 0)


def test_prefilter_lies_in_the_band():
    tpl = horowitz.plant.template(np.geomspace(0.05, 10, 30), "grid", n=20)
    lo, hi = prefilter.allowed_band_db(tpl, horowitz.controller, horowitz.tracking_upper, horowitz.tracking_lower)
    g = 20 * np.log10(np.abs(horowitz.prefilter(1j * tpl.w)))
    assert np.all((g >= lo - 1e-3) & (g <= hi + 1e-3))
