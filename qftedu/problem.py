"""A QFT design problem: an uncertain plant, design frequencies and specifications, with its
templates and bounds built once, on first use, and cached (for widgets that redraw on every drag)."""
from __future__ import annotations

from functools import cached_property

import numpy as np

from . import _checks, bounds
from .uncertainty import UncertainPlant

__all__ = ["Problem"]


class Problem:
    """Plant, design frequencies (rad/s) and specs → templates and bounds.

    Parameters
    ----------
    plant : UncertainPlant
    frequencies : array of design frequencies, rad/s
    margin : robust margin M (linear; number, array over the frequencies or TF), optional
    tracking : (upper, lower) tracking models B_U, B_L, optional, applied at the design frequencies up
        to ``tracking_max_frequency`` rad/s
    sensitivity, input_disturbance, control_effort : weights W (number, array or TF), optional
    template_method, n : how :meth:`UncertainPlant.template` samples the family
    margin_frequencies : extra frequencies (rad/s) where only the margin spec is imposed (the
        margin holds at every frequency; bounds at the design frequencies alone leave gaps that an
        optimiser finds)
    max_frequency : the highest frequency (rad/s) of each disturbance or effort spec, by name
        (``"sensitivity"``, ``"input_disturbance"``, ``"control_effort"``): e.g. ``{"sensitivity": 10}``
        imposes the sensitivity weight only up to 10 rad/s (its bounds at the design frequencies up to
        there, and :func:`~qftedu.analysis.validate` checks it up to there). Default: every frequency.
    """

    #: The specs a frequency limit (``max_frequency``) may be given for.
    LIMITED = ("sensitivity", "input_disturbance", "control_effort")

    def __init__(self, plant: UncertainPlant, frequencies, margin=None, tracking=None,
                 tracking_max_frequency=np.inf, sensitivity=None, input_disturbance=None,
                 control_effort=None, template_method: str = "edges", n: int = 4, margin_frequencies=None,
                 max_frequency=None):
        if not isinstance(plant, UncertainPlant):
            raise TypeError(f"plant must be an UncertainPlant, got {type(plant).__name__}")
        self.plant = plant
        self.frequencies = np.sort(_checks.frequencies(frequencies, "frequencies"))
        self.margin = margin
        self.tracking = tracking
        self.tracking_max_frequency = _checks.real(tracking_max_frequency, "tracking_max_frequency (rad/s)",
                                                   positive=True, finite=False)
        if tracking is not None:
            if not (isinstance(tracking, (tuple, list)) and len(tracking) == 2):
                raise ValueError(f"tracking must be a pair (upper B_U, lower B_L), got {type(tracking).__name__}")
            if not np.any(self.frequencies <= self.tracking_max_frequency):
                raise ValueError(f"tracking_max_frequency = {self.tracking_max_frequency:g} rad/s lies below every "
                                 f"design frequency (lowest {self.frequencies.min():g} rad/s): the tracking spec "
                                 "would apply nowhere; raise it or add a lower design frequency")
        self.sensitivity = sensitivity
        self.input_disturbance = input_disturbance
        self.control_effort = control_effort
        methods = ("grid", "vertices", "edges", "random", "boundary")
        if template_method not in methods:
            raise ValueError(f"unknown template_method {template_method!r}; use one of {list(methods)}")
        self.template_method, self.n = template_method, _checks.integer(n, "n (template points)", minimum=1)
        mf = (np.zeros(0) if margin_frequencies is None
              else _checks.frequencies(np.ravel(margin_frequencies), "margin_frequencies", min_size=0))
        if mf.size and margin is None:
            raise ValueError("margin_frequencies given without a margin spec")
        self.margin_frequencies = np.sort(mf)
        limits = {} if max_frequency is None else dict(max_frequency)
        for name, wmax in limits.items():
            if name not in self.LIMITED:
                raise ValueError(f"max_frequency: unknown spec {name!r}; use one of {list(self.LIMITED)}")
            if getattr(self, name) is None:
                raise ValueError(f"max_frequency given for {name!r}, but the problem has no {name} spec")
            limits[name] = _checks.real(wmax, f"max_frequency[{name!r}] (rad/s)", positive=True, finite=False)
            if not np.any(self.frequencies <= limits[name]):
                raise ValueError(f"max_frequency[{name!r}] = {limits[name]:g} rad/s lies below every design frequency "
                                 f"(lowest {self.frequencies.min():g} rad/s): the spec would apply nowhere")
        self.max_frequency = limits
        if all(x is None for x in (margin, tracking, sensitivity, input_disturbance, control_effort)):
            raise ValueError("a problem needs at least one specification")
        # the specs, checked now (not on first use): positive, finite weights at the design frequencies
        from .specs import allowed_spread_db, weight_on

        for name, W in (("margin", margin), ("sensitivity", sensitivity), ("input_disturbance", input_disturbance),
                        ("control_effort", control_effort)):
            if W is not None:
                weight_on(W, self.frequencies, name)
        if margin is not None and self.margin_frequencies.size and hasattr(margin, "num"):
            weight_on(margin, self.margin_frequencies, "margin")
        if tracking is not None:
            allowed_spread_db(tracking[0], tracking[1], self.frequencies[self.frequencies <= self.limit("tracking")])

    @cached_property
    def template(self):
        """The template at the design frequencies."""
        return self.plant.template(self.frequencies, self.template_method, n=self.n)

    @cached_property
    def nominal(self):
        """The nominal plant as a control.TransferFunction."""
        return self.plant.tf()

    @cached_property
    def bound_sets(self) -> dict:
        """Each specification's BoundSet, by name."""
        tpl, out = self.template, {}
        if self.margin is not None:
            out["margin"] = bounds.margin(tpl, self.margin)
            if self.margin_frequencies.size:
                extra = self.plant.template(self.margin_frequencies, self.template_method, n=self.n)
                M = self.margin if hasattr(self.margin, "num") else float(np.min(self.margin))
                out["margin"] = bounds.combine(out["margin"], bounds.margin(extra, M))
                out["margin"].kind = "margin"
        if self.tracking is not None:
            mask = self.frequencies <= self.limit("tracking")
            if mask.any():
                out["tracking"] = bounds.tracking(tpl.at(mask), *self.tracking)
        for name, fn in (("sensitivity", bounds.sensitivity), ("input disturbance", bounds.input_disturbance),
                         ("control effort", bounds.control_effort)):
            attr = name.replace(" ", "_")
            W = getattr(self, attr)
            if W is not None:
                mask = self.frequencies <= self.limit(attr)
                out[name] = fn(tpl.at(mask), W if np.ndim(W) == 0 or hasattr(W, "num") else np.asarray(W)[mask])
        return out

    def limit(self, spec: str) -> float:
        """The highest frequency (rad/s) where ``spec`` is imposed: a disturbance or effort spec's
        ``max_frequency`` (∞ if it has none); tracking's ``tracking_max_frequency``, but no higher
        than the highest design frequency (the spec is posed up to there; far above it no proper
        prefilter follows the corridor, so validation and design hold it up to there)."""
        if spec == "tracking":
            return min(self.tracking_max_frequency, float(self.frequencies.max()))
        return self.max_frequency.get(spec, np.inf)

    @cached_property
    def bounds(self):
        """All specifications combined, at the design frequencies."""
        return bounds.combine(*self.bound_sets.values())

    @cached_property
    def u_contour(self):
        """The U-contour of the margin spec (None without a margin)."""
        if self.margin is None:
            return None
        M = float(np.min(np.atleast_1d(self.margin))) if not hasattr(self.margin, "num") else self.margin
        return bounds.u_contour(M, plant=self.plant)

    def nominal_response(self, w) -> np.ndarray:
        """P0(jω) at frequencies ``w`` (rad/s), exactly (a delay plant's with its delay, not its Padé
        :attr:`nominal`): the plant's :meth:`~qftedu.UncertainPlant.nominal_response`."""
        return self.plant.nominal_response(w)
