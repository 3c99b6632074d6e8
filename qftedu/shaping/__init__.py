"""Loop shaping: controller elements (manual shaping); automatic methods follow in later modules."""
from .elements import (Element, complex_pole, complex_zero, controller, gain, integrator, lag, lead,
                       notch, real_pole, real_zero, response)

__all__ = ["Element", "gain", "integrator", "real_pole", "real_zero", "lead", "lag", "complex_pole",
           "complex_zero", "notch", "controller", "response"]
