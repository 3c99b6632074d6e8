"""Loop shaping: controller elements (manual shaping, chapter 06), fixed-structure optimisation
(PI, PID, PDD2, lead-lag; chapter 08) and loop shaping by linear programming (chapter 07)."""
from .elements import (Element, complex_pole, complex_zero, controller, gain, integrator, lag, lead,
                       notch, real_pole, real_zero, response)
from .fixed import FixedStructureResult, fixed_structure
from .lp import LoopNotFoundError, LPDesign, LPModel, LPSolution, linear_program, solve_lp
from .realise import fit_minimum_phase

__all__ = ["Element", "gain", "integrator", "real_pole", "real_zero", "lead", "lag", "complex_pole",
           "complex_zero", "notch", "controller", "response", "fixed_structure", "FixedStructureResult",
           "linear_program", "solve_lp", "LoopNotFoundError", "LPModel", "LPSolution", "LPDesign", "fit_minimum_phase"]
