"""Uncertain plants and their templates (thesis §3.3, §4.2, §6.2–6.3).

An :class:`UncertainPlant` is a model ``model(s, **params)`` written with ordinary arithmetic, plus a
box of parameter ranges. The same model evaluates on numpy arrays (vectorised over parameter
samples, for templates) and on ``s = control.tf('s')`` (for one plant's ``TransferFunction``).

A :class:`Template` holds the values of a set of plants at each design frequency: a complex array
of shape (frequencies, plants), one column per plant, with one column marked as the nominal.
Frequencies are in rad/s, magnitudes in dB, phases in degrees.
"""
from __future__ import annotations

import inspect
import itertools

import control
import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull

from . import _checks
from .systems import as_siso, snap_to_axis

__all__ = ["UncertainPlant", "Template", "DiskUncertainty"]


def _check_frequencies(w, name: str = "design frequencies") -> np.ndarray:
    """Design frequencies: a non-empty 1-D array, positive and finite (rad/s), order kept."""
    return _checks.frequencies(w, name)


class Template:
    """Values of a set of plants at each design frequency, with a nominal.

    A Template is a value: its methods return new Templates and none changes it, and its rasters
    (:meth:`raster`) are computed once and kept, so its arrays are not to be changed in place.

    Parameters
    ----------
    w : array (n_w,)
        Design frequencies, rad/s, positive.
    points : complex array (n_w, n)
        Plant values P(jω); column ``nominal`` is the nominal plant.
    nominal : int
        Column index of the nominal plant.
    params : dict of arrays (n,), optional
        The parameter values of each column, when the template came from an :class:`UncertainPlant`.
    nominal_phase_deg : array (n_w,), optional
        Continuous phase of the nominal plant (degrees). Without it the phase is unwrapped along
        the frequencies, which needs design frequencies close enough for < 180° steps.
    relative_phase_deg : array (n_w, n), optional
        arg(P/P0) in degrees, continuous over the family (it may exceed ±180° for a template that
        wraps around). Without it the principal value in (−180°, 180°] is used.
        :meth:`UncertainPlant.template` computes it by following every plant from low frequency.
    """

    def __init__(self, w, points, nominal=0, params=None, nominal_phase_deg=None, relative_phase_deg=None):
        self.w = _check_frequencies(w)
        pts = np.asarray(points, dtype=complex)
        if pts.ndim == 1:
            pts = pts[None, :]
        if pts.shape[0] != self.w.size:
            raise ValueError(f"points must have one row per frequency: {self.w.size} frequencies, "
                             f"got shape {pts.shape}")
        if nominal is None:
            raise ValueError("a template needs its nominal plant: give nominal=<column index>")
        if not (isinstance(nominal, (int, np.integer)) and 0 <= nominal < pts.shape[1]):
            raise ValueError(f"nominal must be a column index in 0..{pts.shape[1] - 1}, got {nominal!r}")
        bad = ~np.isfinite(pts) | (pts == 0)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise ValueError(f"template point {j} at ω = {self.w[i]:g} rad/s is {pts[i, j]} "
                             "(zero, infinite or NaN): a plant has a pole or zero there")
        self.points = pts
        self.nominal = int(nominal)
        self.params = params
        p0 = pts[:, self.nominal]
        if nominal_phase_deg is None:
            nominal_phase_deg = np.degrees(np.unwrap(np.angle(p0)))
        self.nominal_phase_deg = _checks.finite_array(np.atleast_1d(np.asarray(nominal_phase_deg, dtype=float)),
                                                      "nominal_phase_deg (degrees)", shape=(self.w.size,), where=self.w)
        if relative_phase_deg is not None:
            rel = np.asarray(relative_phase_deg, dtype=float)
            if rel.shape != pts.shape:
                raise ValueError(f"relative_phase_deg must have the shape of points {pts.shape}, got {rel.shape}")
            if not np.all(np.isfinite(rel)):
                i, j = np.argwhere(~np.isfinite(rel))[0]
                raise ValueError(f"relative_phase_deg is {rel[i, j]} for point {j} at ω = {self.w[i]:g} rad/s")
            principal = np.angle(pts / p0[:, None], deg=True)
            off = (rel - principal) / 360.0
            if np.any(np.abs(off - np.rint(off)) > 1e-6):
                raise ValueError("relative_phase_deg must equal arg(P/P0) modulo 360°")
            rel = principal + 360.0 * np.rint(off)
        self._rel = rel if relative_phase_deg is not None else None
        self._rasters = {}  # (i, cells) -> raster(i, cells): a Template is not changed once built
        self.plant = self.sampling = None  # set by UncertainPlant.template: the family it samples

    @property
    def n(self) -> int:
        """Number of plants (columns)."""
        return self.points.shape[1]

    @property
    def nominal_values(self) -> np.ndarray:
        """P0(jω) at the design frequencies, shape (n_w,)."""
        return self.points[:, self.nominal]

    @property
    def mag_db(self) -> np.ndarray:
        """|P(jω)| in dB, shape (n_w, n)."""
        return 20.0 * np.log10(np.abs(self.points))

    @property
    def relative_phase_deg(self) -> np.ndarray:
        """arg(P/P0) in degrees, shape (n_w, n): continuous over the family when the template was
        built with it (see the constructor), else the principal value in (−180°, 180°]."""
        if self._rel is not None:
            return self._rel
        return np.angle(self.points / self.nominal_values[:, None], deg=True)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase in degrees, continuous relative to the nominal's continuous phase, shape (n_w, n)."""
        return self.nominal_phase_deg[:, None] + self.relative_phase_deg

    def at(self, i) -> "Template":
        """The template at the frequencies selected by index/slice/mask ``i``."""
        idx = np.atleast_1d(np.arange(self.w.size)[i])
        rel = None if self._rel is None else self._rel[idx]
        out = Template(self.w[idx], self.points[idx], self.nominal, self.params, self.nominal_phase_deg[idx], rel)
        out.plant, out.sampling = self.plant, self.sampling
        return out

    def _with_columns(self, cols_per_freq) -> "Template":
        """A template keeping, at each frequency, the given columns (nominal first, padded by repeats)."""
        width = max(len(c) for c in cols_per_freq)
        pts = np.empty((self.w.size, width + 1), dtype=complex)
        rel = np.empty(pts.shape)
        for i, cols in enumerate(cols_per_freq):
            cols = np.asarray(cols, dtype=int)
            row = np.concatenate([[self.nominal], cols, np.full(width - len(cols), cols[0] if len(cols) else self.nominal)])
            pts[i] = self.points[i, row]
            rel[i] = self.relative_phase_deg[i, row]
        return Template(self.w, pts, 0, None, self.nominal_phase_deg, rel)

    def convex_hull(self, densify_db: float | None = 0.5) -> "Template":
        """The convex hull of each frequency's template in Nichols coordinates (phase, dB).

        Returns a :class:`Template` whose columns are the nominal followed by the hull's vertices
        (padded by repeats, so every frequency has the same width); with ``densify_db`` the hull's
        edges are filled with points no further apart than that (in dB and degrees), so that bounds
        computed from it cover the whole hull, not only its corners. Uses ``scipy.spatial``.
        """
        rows = []
        for i in range(self.w.size):
            xy = np.c_[self.relative_phase_deg[i], self.mag_db[i]]
            try:
                hull = ConvexHull(xy)
                verts = hull.vertices
            except Exception:  # degenerate (collinear or too few points): keep all
                verts = np.arange(self.n)
            rows.append(xy[verts])
        pts = []
        for i, v in enumerate(rows):
            if densify_db and len(v) > 1:
                seg = []
                for a, b in zip(v, np.roll(v, -1, axis=0)):
                    k = max(1, int(np.ceil(np.max(np.abs(b - a)) / densify_db)))
                    seg.append(a + (b - a) * np.linspace(0, 1, k, endpoint=False)[:, None])
                v = np.concatenate(seg)
            rows[i] = v
        width = max(len(v) for v in rows)
        out = np.empty((self.w.size, width + 1), dtype=complex)
        rel = np.zeros(out.shape)
        for i, v in enumerate(rows):
            v = np.concatenate([v, np.repeat(v[:1], width - len(v), axis=0)])
            vals = 10 ** (v[:, 1] / 20) * np.exp(1j * np.radians(v[:, 0])) * self.nominal_values[i] / abs(self.nominal_values[i])
            out[i] = np.concatenate([[self.nominal_values[i]], vals])
            rel[i, 1:] = v[:, 0]
        return Template(self.w, out, 0, None, self.nominal_phase_deg, rel)

    def _cells(self, cells):
        return int(np.clip(np.sqrt(self.n / 4.0), 8, 64)) if cells is None else int(cells)

    def raster(self, i: int, cells: int | None = None):
        """The template at frequency index ``i`` as a filled raster in relative Nichols coordinates.

        Returns ``(filled, x_edges, y_edges, cx, cy)``: ``filled[a, b]`` is True where cell (a, b)
        (phase a, magnitude b) holds a point or is enclosed by occupied cells; the edges are the
        cell boundaries in degrees (arg P/P0) and dB (|P|/|P0|); cx, cy the cell of each point.
        Default size: about four points per cell, 8 to 64 cells a side. Computed once per
        (i, cells) and kept (the outline reduction and the critical fill both use it): the arrays
        returned are read-only.
        """
        cells = self._cells(cells)
        key = (int(i), cells)
        if key not in self._rasters:
            x = self.relative_phase_deg[i]
            y = self.mag_db[i] - self.mag_db[i, self.nominal]
            cx, x_edges = _bins(x, cells)
            cy, y_edges = _bins(y, cells)
            occ = np.zeros((cells + 2, cells + 2), dtype=bool)
            occ[cx + 1, cy + 1] = True
            filled = ndimage.binary_fill_holes(occ)[1:-1, 1:-1]
            out = (filled, x_edges, y_edges, cx, cy)
            for a in out:
                a.flags.writeable = False
            self._rasters[key] = out
        return self._rasters[key]

    def boundary_indices(self, cells: int | None = None) -> list:
        """Per frequency, the columns on the template's outline (see :meth:`boundary`)."""
        cells = self._cells(cells)
        keep = []
        for i in range(self.w.size):
            if self.n <= 4 * cells:
                keep.append(np.arange(self.n))
                continue
            filled, _, _, cx, cy = self.raster(i, cells)
            padded = np.pad(filled, 1)
            interior = ndimage.binary_erosion(padded, structure=np.ones((3, 3), dtype=bool))
            keep.append(np.flatnonzero(~interior[cx + 1, cy + 1]))
        return keep

    def outline_indices(self, max_points: int = 120, seed: int = 0) -> list:
        """Per frequency, at most about ``max_points`` columns tracing the template's outline:
        convex-hull vertices (evenly thinned), the outermost point of each angular sector around the
        centroid (which follows concave stretches of a star-shaped outline), and a sample of the
        raster outline of :meth:`boundary_indices`. The nominal column is always included."""
        rng = np.random.default_rng(seed)
        third = max(4, max_points // 3)
        out = []
        for i, idx in enumerate(self.boundary_indices()):
            x, y = self.relative_phase_deg[i], self.mag_db[i]
            xy = np.c_[(x - x.mean()) / (np.ptp(x) or 1.0), (y - y.mean()) / (np.ptp(y) or 1.0)]
            keep = {self.nominal}
            try:
                hull = ConvexHull(xy).vertices  # in order around the hull
                keep.update(hull[np.linspace(0, len(hull) - 1, min(len(hull), third)).astype(int)].tolist())
            except Exception:  # degenerate (collinear) template
                pass
            ang = np.floor((np.arctan2(xy[:, 1], xy[:, 0]) + np.pi) / (2 * np.pi) * third).astype(int)
            order = np.lexsort((-np.hypot(xy[:, 0], xy[:, 1]), ang))
            first = np.r_[True, ang[order][1:] != ang[order][:-1]]
            keep.update(order[first].tolist())
            if len(idx) > third:
                idx = rng.choice(idx, third, replace=False)
            keep.update(idx.tolist())
            out.append(np.array(sorted(keep)))
        return out

    def outline(self, max_points: int = 120) -> "Template":
        """The template reduced to at most about ``max_points`` outline points per frequency
        (:meth:`outline_indices`), nominal in column 0."""
        return self._with_columns(self.outline_indices(max_points))

    def boundary(self, cells: int | None = None) -> "Template":
        """Keep only the points on each frequency's template outline (the boundary reduction).

        The points are binned on a ``cells`` × ``cells`` raster of the template's extent in Nichols
        coordinates (default: about four points per cell, 8 to 64 cells a side); enclosed holes are filled; points in raster cells whose 8 neighbours are all
        inside the filled template are dropped. By the maximum modulus principle (T, S, … are
        Möbius maps of L) the extreme closed-loop values over a simply connected template lie on its
        boundary, so bounds from the reduced template equal those of the full one to within the
        raster's resolution. Templates in several pieces keep every piece's outline. The result has
        the nominal in column 0, then each frequency's outline points (padded by repeats).
        """
        return self._with_columns(self.boundary_indices(cells))


def _bins(x: np.ndarray, cells: int):
    """Cell index of each value on ``cells`` equal cells spanning x, and the cell edges."""
    lo, span = x.min(), np.ptp(x)
    if span == 0:
        return np.zeros(x.size, dtype=int), lo + np.linspace(-0.5, 0.5, cells + 1) * 1e-9
    return np.minimum((x - lo) / span * cells, cells - 1).astype(int), lo + np.linspace(0, span, cells + 1)


def _rhp_poles(G) -> int:
    """Right-half-plane poles of G, judged relative to each pole's modulus (the same in any time
    unit; poles within 1e-7·|p| of the imaginary axis are on it)."""
    p = snap_to_axis(as_siso(G, "the plant").poles())
    return int(np.sum(p.real > 0))


def _model_tf(model, params: dict) -> control.TransferFunction:
    """``model(s, **params)`` on s = control.tf('s'), checked: a TransferFunction with finite
    coefficients, or a ValueError naming the parameters."""
    try:
        G = model(control.tf("s"), **params)
    except Exception as err:
        raise ValueError(
            "the model does not evaluate on s = control.tf('s') (a delay np.exp(-T*s)? use "
            f"qftedu.DelayPlant): {err}") from None
    if not isinstance(G, control.TransferFunction):
        try:
            G = control.tf([float(G)], [1.0])
        except (TypeError, ValueError):
            raise ValueError(f"the model gives {G!r} on s = control.tf('s'), not a transfer function") from None
    coeffs = np.concatenate([np.ravel(G.num[0][0]), np.ravel(G.den[0][0])]).astype(complex)
    if not np.all(np.isfinite(coeffs)):
        where = ", ".join(f"{k}={v:g}" for k, v in params.items())
        raise ValueError(f"the plant with {where} has non-finite (NaN or infinite) coefficients: "
                         f"num {G.num[0][0]}, den {G.den[0][0]}; the model is not defined there")
    return G


class UncertainPlant:
    """A plant model of s and named parameters, with a box of parameter ranges.

    Parameters
    ----------
    model : callable ``model(s, **params)``
        Ordinary arithmetic in ``s`` and the parameters, e.g. ``lambda s, k, a: k*a/(s*(s+a))``;
        delays as ``np.exp(-T*s)`` work on numpy arrays (templates) but have no
        ``TransferFunction`` (use a Padé approximation in the model for ``.tf``).
    nominal : dict, optional
        Nominal parameter values; default: the lower end of every range.
    **ranges : (lo, hi)
        The range of each uncertain parameter (lo ≤ hi, finite). Parameters of the model without
        a range must be given in ``nominal``; they are then fixed.
    """

    def __init__(self, model, nominal=None, **ranges):
        if not callable(model):
            raise TypeError("model must be a callable model(s, **params)")
        self.model = model
        names = [p for p in inspect.signature(model).parameters][1:]
        self.ranges = {}
        for name, r in ranges.items():
            if name not in names:
                raise ValueError(f"parameter {name!r} is not an argument of the model {names}")
            try:
                lo, hi = (float(v) for v in r)
            except (TypeError, ValueError):
                raise ValueError(f"range of {name!r} must be a pair (lo, hi), got {r!r}") from None
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise ValueError(f"range of {name!r} must be finite, got ({lo}, {hi})")
            if lo > hi:
                raise ValueError(f"range of {name!r} is reversed or empty: lo = {lo} > hi = {hi}")
            self.ranges[name] = (lo, hi)
        nominal = dict(nominal or {})
        for name in nominal:
            if name not in names:
                raise ValueError(f"nominal parameter {name!r} is not an argument of the model {names}")
        for name in names:
            if name not in nominal:
                if name not in self.ranges:
                    raise ValueError(f"parameter {name!r} has neither a range nor a nominal value")
                nominal[name] = self.ranges[name][0]
            try:
                nominal[name] = float(nominal[name])
            except (TypeError, ValueError):
                raise TypeError(f"nominal {name} must be a real number, got {nominal[name]!r}") from None
            if not np.isfinite(nominal[name]):
                raise ValueError(f"nominal {name} must be finite, got {nominal[name]}")
            if name in self.ranges:
                lo, hi = self.ranges[name]
                if not lo <= nominal[name] <= hi:
                    raise ValueError(f"nominal {name} = {nominal[name]} is outside its range [{lo}, {hi}]")
        self.nominal = nominal
        self.names = list(self.ranges)
        self._check_rhp_poles()

    # ---- evaluation -------------------------------------------------------------------------
    def _full(self, params: dict) -> dict:
        full = dict(self.nominal)
        full.update(params)
        return full

    def response(self, w, params: dict) -> np.ndarray:
        """P(jω) for arrays of parameter values: shape (n_w, n) for ``params`` of arrays (n,)."""
        w = _check_frequencies(w)
        cols = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in self._full(params).items()}
        n = max(v.size for v in cols.values())
        cols = {k: np.broadcast_to(v, (n,))[None, :] for k, v in cols.items()}
        with np.errstate(divide="ignore", invalid="ignore"):
            out = self.model(1j * w[:, None], **cols)
        return np.broadcast_to(np.asarray(out, dtype=complex), (w.size, n)).copy()

    def tf(self, **params) -> control.TransferFunction:
        """The plant with the given parameters (the rest nominal) as a ``control.TransferFunction``."""
        for k in params:
            if k not in self.nominal:
                raise ValueError(f"unknown parameter {k!r}; the model's parameters are {list(self.nominal)}")
        return _model_tf(self.model, self._full(params))

    # ---- parameter sets ---------------------------------------------------------------------
    def vertices(self) -> dict:
        """Parameter arrays of the 2^p corners of the box (nominal first is not guaranteed)."""
        corners = np.array(list(itertools.product(*[self.ranges[k] for k in self.names])))
        return {k: corners[:, i] for i, k in enumerate(self.names)}

    def grid(self, n: int) -> dict:
        """n values per parameter, all combinations (n^p plants)."""
        total = n ** len(self.names)
        if total > 2_000_000:
            raise ValueError(f"a grid of {n}^{len(self.names)} = {total:.3g} plants is too large; "
                             "use method='boundary', 'edges' or 'random'")
        axes = [np.linspace(*self.ranges[k], n) for k in self.names]
        mesh = np.meshgrid(*axes, indexing="ij")
        return {k: m.ravel() for k, m in zip(self.names, mesh)}

    def edges(self, n: int) -> dict:
        """n points along every edge of the box (p·2^(p−1) edges)."""
        p = len(self.names)
        out = {k: [] for k in self.names}
        t = np.linspace(0, 1, n)
        for i in range(p):
            others = [k for j, k in enumerate(self.names) if j != i]
            for corner in itertools.product(*[self.ranges[k] for k in others]):
                lo, hi = self.ranges[self.names[i]]
                out[self.names[i]].append(lo + (hi - lo) * t)
                for k, v in zip(others, corner):
                    out[k].append(np.full(n, v))
        return {k: np.concatenate(v) for k, v in out.items()}

    def random(self, n: int, seed: int = 0) -> dict:
        """n uniform random draws from the box (seeded)."""
        rng = np.random.default_rng(seed)
        return {k: rng.uniform(*self.ranges[k], n) for k in self.names}

    def _with_nominal(self, params: dict) -> dict:
        return {k: np.concatenate([[self.nominal[k]], np.asarray(v, dtype=float)]) for k, v in params.items()}

    def rational_tf(self, **params) -> control.TransferFunction:
        """The plant's rational part, exactly: the plant itself (a :class:`DelayPlant`'s without its
        delay). Its poles are the plant's."""
        return self.tf(**params)

    #: Whether the plants carry a delay e^{−sτ} (:class:`DelayPlant`): their loops are then decided
    #: by :func:`qftedu.stability.closed_loop_rhp_poles` with the delay, and have no poles to compare.
    delayed = False

    def loop(self, K, **params):
        """(K·R, τ): the loop K·P of the plant with the given parameters, as its rational part and its
        delay (s; 0 here, a :class:`DelayPlant`'s own), for
        ``qftedu.stability.closed_loop_rhp_poles(*plant.loop(K, ...))``."""
        return K * self.rational_tf(**params), 0.0

    def nominal_response(self, w) -> np.ndarray:
        """P0(jω) of the nominal plant at the frequencies ``w`` (rad/s), exactly."""
        from .systems import frequency_response

        return frequency_response(self.tf(), w)

    def _check_rhp_poles(self):
        """Reject a family whose number of right-half-plane poles changes across the box."""
        try:
            self.rational_tf()
        except ValueError:
            return  # not rational (a delay): nothing to count
        # every corner for up to 6 parameters, random corners beyond (each check builds a
        # TransferFunction, ~5 ms), and random interior draws
        if len(self.names) <= 6:
            sets = self.vertices()
        else:
            rng = np.random.default_rng(1)
            sets = {k: np.where(rng.random(64) < 0.5, *self.ranges[k]) for k in self.names}
        extra = self.random(32, seed=2)
        sets = {k: np.concatenate([sets[k], extra[k]]) for k in self.names} if self.names else {}
        n = len(next(iter(sets.values()))) if sets else 0
        counts = {}
        for j in range(n):
            p = {k: sets[k][j] for k in self.names}
            P = _rhp_poles(self.rational_tf(**p))
            counts.setdefault(P, p)
        P0 = _rhp_poles(self.rational_tf())
        counts.setdefault(P0, dict(self.nominal))
        if len(counts) > 1:
            desc = "; ".join(f"{P} at {', '.join(f'{k}={v:g}' for k, v in p.items())}" for P, p in counts.items())
            raise ValueError(
                "the number of right-half-plane poles changes across the parameter box "
                f"({desc}): QFT's stability test needs the same number for every plant; split the box")

    # ---- templates --------------------------------------------------------------------------
    def template(self, w, method: str = "grid", n: int = 5, seed: int = 0) -> Template:
        """The template of the family at design frequencies ``w`` (rad/s).

        method: ``"grid"`` (n values per parameter), ``"vertices"`` (the 2^p corners), ``"edges"``
        (n points on every edge of the box), ``"random"`` (n uniform draws) or ``"boundary"`` (an
        outline refinement that reaches the template's true outline without gridding: see
        :meth:`boundary_template`). Column 0 is always the nominal plant.
        """
        w = _check_frequencies(w)
        if method == "boundary":
            return self.boundary_template(w, seed=seed)
        makers = {"grid": lambda: self.grid(n), "vertices": self.vertices,
                  "edges": lambda: self.edges(n), "random": lambda: self.random(n, seed)}
        if method not in makers:
            raise ValueError(f"unknown template method {method!r}; use one of {list(makers) + ['boundary']}")
        params = self._with_nominal(makers[method]())
        return self._template(w, params, (method, n, seed))

    def _check_points(self, w, pts, params):
        """Refuse NaN, infinite or zero plant values, naming the parameters and the frequency."""
        bad = ~np.isfinite(pts) | (pts == 0)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            where = ", ".join(f"{k}={np.asarray(params[k])[j]:g}" for k in self.names) or "the nominal parameters"
            v = pts[i, j]
            what = "NaN" if np.isnan(v) else ("zero" if v == 0 else "infinite")
            hint = (" (undefined: a pole there, 0/0, or a square root or log of a negative number)"
                    if what == "NaN" else ": it has a pole or zero at s = jω")
            raise ValueError(f"the plant with {where} is {what} at ω = {w[i]:g} rad/s{hint}")

    def _template(self, w, params, sampling=None) -> Template:
        pts = self.response(w, params)
        self._check_points(w, pts, params)
        tpl = Template(w, pts, 0, params, self._nominal_phase(w), self._relative_phase(w, params))
        # the family and how it was sampled (method, n, seed), so that a bound can refine it (qftedu.gaps)
        tpl.plant, tpl.sampling = self, sampling
        return tpl

    #: Largest phase step (radians) between neighbouring frequencies of the grid on which phases are
    #: followed; wider steps are bisected until none is left (or the step is 1e-12 wide: a zero or
    #: pole on the imaginary axis, where the phase jumps by 180° anyway).
    PHASE_STEP = np.radians(20.0)

    @staticmethod
    def _tracking_grid(w) -> np.ndarray:
        """The starting grid on which phases are followed: 100 points a decade from 1000× below the
        lowest design frequency, 300 evenly spaced points up to the highest where they are denser
        than that (a delay's phase is linear in ω: steps stay below 360° up to delays of about
        1800/max(w) s, so that the refinement of :meth:`_follow` cannot be fooled by a step of a
        whole turn), and the design frequencies themselves."""
        lo, hi = np.log10(w.min()) - 3.0, np.log10(w.max())
        lin = np.linspace(0.0, w.max(), 301)[1:]
        lin = lin[lin >= max(10 ** lo, w.max() / 7.0)]
        return np.unique(np.concatenate([np.logspace(lo, hi, int((hi - lo) * 100) + 2), lin, w]))

    def _follow(self, w, values) -> np.ndarray:
        """Continuous phase (radians) at the design frequencies ``w`` of the columns of
        ``values(grid)`` (complex, (len(grid), n)), started at the principal value at the bottom of
        :meth:`_tracking_grid` and followed up a grid refined until every step is below
        :attr:`PHASE_STEP`. Returns (the phase at w, (n_w, n); the two lowest grid frequencies,
        (2,); the values there, (2, n)). Each round bisects every step that is too wide, so 60
        rounds resolve a step 2⁶⁰ times narrower than the starting grid's."""
        grid = self._tracking_grid(w)
        V = values(grid)

        def steps(grid, V):
            ok = np.all(np.isfinite(V) & (V != 0), axis=1) | np.isin(grid, w)
            grid, V = grid[ok], V[ok]            # drop a grid point on a zero or pole of a plant
            with np.errstate(invalid="ignore", divide="ignore"):
                return grid, V, np.angle(V[1:] / V[:-1])

        for _ in range(60):
            grid, V, d = steps(grid, V)
            bad = (np.abs(d).max(axis=1) > self.PHASE_STEP) & (np.diff(grid) > 1e-12 * grid[1:])
            if not bad.any():
                break
            mid = np.sqrt(grid[:-1][bad] * grid[1:][bad])
            grid = np.concatenate([grid, mid])
            V = np.concatenate([V, values(mid)])
            order = np.argsort(grid, kind="stable")
            grid, V = grid[order], V[order]
        else:
            grid, V, d = steps(grid, V)
        ph = np.angle(V[0])[None, :] + np.concatenate([np.zeros((1, V.shape[1])), np.cumsum(d, axis=0)])
        return ph[np.searchsorted(grid, w)], grid[:2], V[:2]

    def _nominal_phase(self, w) -> np.ndarray:
        """The nominal's continuous phase (degrees) at ``w``: exact from its TransferFunction, or for
        a model without one (np.exp(-T*s) in it): followed from 1000× below the lowest design frequency, where
        it starts at arg(c) + 90°·m for P ≈ c·s^m (the convention of :func:`qftedu.systems.phase_deg`:
        arg c = 0° for c > 0, −180° for c < 0)."""
        from .systems import phase_deg

        try:
            return phase_deg(self.tf(), w)
        except ValueError:
            pass
        ph, g, V = self._follow(w, lambda x: self.response(x, {})[:, :1])
        m = int(np.rint(np.log(np.abs(V[1, 0] / V[0, 0])) / np.log(g[1] / g[0])))
        c = V[0, 0] / (1j * g[0]) ** m
        start = (0.0 if c.real > 0 else -180.0) + 90.0 * m
        a0 = np.degrees(np.angle(V[0, 0]))
        shift = 360.0 * np.rint((start - a0) / 360.0)
        return np.degrees(ph[:, 0]) + shift

    def _relative_phase(self, w, params) -> np.ndarray:
        """arg(P/P0) in degrees, continuous over the family: each plant's phase relative to the
        nominal's is followed from 1000× below the lowest design frequency (where the plants of one
        family share their phase) up a grid refined until every step is below 20° (so that sparse
        design frequencies, delays and sharp resonances are followed exactly)."""
        n = len(next(iter(params.values()))) if params else 1
        rel = np.empty((w.size, n))
        step = max(1, int(2e5 // (self._tracking_grid(w).size)))
        for j in range(0, n, step):
            sub = {k: np.asarray(v)[j:j + step] for k, v in params.items()}

            def ratio(x, sub=sub):
                with np.errstate(invalid="ignore", divide="ignore"):
                    return self.response(x, sub) / self.response(x, {})[:, :1]

            ph, _, _ = self._follow(w, ratio)
            rel[:, j:j + step] = np.degrees(ph)  # started at the principal value: the plants agree far below ω
        return rel

    def boundary_template(self, w, seed: int = 0, iterations: int = 12, n_seed: int = 200) -> Template:
        """A template of the outline of the family, found without gridding all parameters.

        Start from the box's vertices (or, beyond 10 parameters, random corners) and random draws;
        then repeatedly take the plants on each frequency's current outline (:meth:`Template.boundary`
        and convex-hull vertices) and try their neighbours in parameter space: each parameter moved
        towards either end of its range by a step that halves every iteration, and the midpoints of
        outline neighbours. New plants that extend an outline are kept. The cost grows with the number
        of outline plants, not with the size of a grid, so ten parameters take milliseconds.
        """
        rng = np.random.default_rng(seed)
        p = len(self.names)
        if p == 0:
            return self._template(w, {})
        lo = np.array([self.ranges[k][0] for k in self.names])
        hi = np.array([self.ranges[k][1] for k in self.names])
        if p <= 10:
            corners = np.array(list(itertools.product(*zip(lo, hi))))
        else:
            corners = np.where(rng.random((1024, p)) < 0.5, lo, hi)
        X = np.vstack([[self.nominal[k] for k in self.names], corners, lo + (hi - lo) * rng.random((n_seed, p))])

        def evaluate(X):
            params = {k: X[:, i] for i, k in enumerate(self.names)}
            P = self.response(w, params)
            self._check_points(w, P, params)
            return P

        def outline(P):
            """Columns on some frequency's outline (nominal, column 0, included)."""
            return np.unique(np.concatenate(Template(w, P, 0).outline_indices(240, seed)))

        P = evaluate(X)
        keep = outline(P)
        X, P = X[keep], P[:, keep]
        step = 0.5
        for _ in range(iterations):
            moves = []
            for j in range(p):
                for target in (lo[j], hi[j]):
                    Y = X.copy()
                    Y[:, j] += step * (target - Y[:, j])
                    moves.append(Y)
            moves.append(0.5 * (X + X[rng.permutation(len(X))]))
            moves.append(np.clip(X + 0.3 * step * (hi - lo) * rng.normal(size=X.shape), lo, hi))
            Y = np.vstack(moves)
            X = np.vstack([X, Y])
            P = np.hstack([P, evaluate(Y)])
            keep = outline(P)
            X, P = X[keep], P[:, keep]
            step *= 0.6
        params = {k: X[:, i] for i, k in enumerate(self.names)}
        return self._template(w, params, ("boundary", None, seed))


class DelayPlant(UncertainPlant):
    """A rational plant family times a time delay: P(s) = R(s, params)·e^{−s·τ}.

    Parameters
    ----------
    model : callable ``model(s, **params)``
        The rational part R, as for :class:`UncertainPlant` (no delay in it).
    delay : str or float
        The name of the delay parameter τ (s; its range in ``ranges`` or its value in ``nominal``),
        or a fixed delay in seconds.
    pade_order : int
        The order n of the Padé approximation that :meth:`tf` uses (default 8).
    nominal, **ranges
        As for :class:`UncertainPlant`, the delay's range among them.

    Exact: templates, :meth:`response` (e^{−jωτ} evaluated), the nominal phase, and the stability of
    a loop K·P judged by :meth:`loop` with :func:`qftedu.stability.closed_loop_rhp_poles`
    (``delay=``), which :func:`qftedu.analysis.validate` uses. Approximate, and said so: :meth:`tf`,
    the rational part times the [n/n] Padé approximant of e^{−sτ}, exact in magnitude and within
    0.01° in phase for ωτ ≤ 2.5, 5.1, 7.9, 11.0, 14.1 at n = 4, 6, 8, 10, 12; it serves the design
    searches (a nominal TransferFunction) and time responses.
    """

    def __init__(self, model, delay, nominal=None, pade_order: int = 8, **ranges):
        if not callable(model):
            raise TypeError("model must be a callable model(s, **params)")
        names = [p for p in inspect.signature(model).parameters][1:]
        if isinstance(delay, str):
            if delay in names:
                raise ValueError(f"the delay {delay!r} is an argument of the rational model {names}: give the "
                                 "model without its delay (DelayPlant multiplies it by e^(-s·delay))")
            self.delay_name, fixed = delay, None
        else:
            try:
                fixed = float(delay)
            except (TypeError, ValueError):
                raise TypeError(f"delay must be a parameter name or a number of seconds, got {delay!r}") from None
            if not (np.isfinite(fixed) and fixed >= 0):
                raise ValueError(f"a fixed delay must be finite and non-negative (s), got {delay!r}")
            self.delay_name = None
        self.pade_order = _checks.integer(pade_order, "pade_order", minimum=1)
        self.rational_model, self._fixed_delay = model, fixed
        full_names = names + ([self.delay_name] if self.delay_name else [])
        rational = model
        tau = self.delay_name

        def delayed(s, **params):
            d = params.pop(tau) if tau else fixed
            return rational(s, **params) * np.exp(-d * s)

        delayed.__signature__ = inspect.Signature(
            [inspect.Parameter("s", inspect.Parameter.POSITIONAL_OR_KEYWORD)]
            + [inspect.Parameter(n, inspect.Parameter.KEYWORD_ONLY) for n in full_names])
        super().__init__(delayed, nominal, **ranges)
        lo = self.ranges.get(self.delay_name, (self.delay(),))[0] if self.delay_name else fixed
        if lo < 0:
            raise ValueError(f"the delay {self.delay_name!r} must be non-negative (s); its range starts at {lo:g}")

    def delay(self, **params) -> float:
        """τ (s) of the plant with the given parameters (the rest nominal)."""
        return float(self._full(params)[self.delay_name]) if self.delay_name else self._fixed_delay

    def rational_tf(self, **params) -> control.TransferFunction:
        """The rational part R(s) of the plant with the given parameters, exactly."""
        for k in params:
            if k not in self.nominal:
                raise ValueError(f"unknown parameter {k!r}; the model's parameters are {list(self.nominal)}")
        full = self._full(params)
        full.pop(self.delay_name, None)
        return _model_tf(self.rational_model, full)

    def tf(self, **params) -> control.TransferFunction:
        """R(s)·Padé_n(e^{−sτ}): an approximation (see the class docstring for its accuracy)."""
        num, den = control.pade(self.delay(**params), self.pade_order)
        return self.rational_tf(**params) * control.tf(num, den)

    delayed = True

    def loop(self, K, **params):
        """(K·R, τ): the loop K·P of the plant with the given parameters as its rational part and
        its delay (s), for ``qftedu.stability.closed_loop_rhp_poles(*plant.loop(K, ...))``."""
        return K * self.rational_tf(**params), self.delay(**params)

    def nominal_response(self, w) -> np.ndarray:
        """P0(jω) = R0(jω)·e^{−jωτ0} at the frequencies ``w`` (rad/s), exactly (not its Padé :meth:`tf`)."""
        return self.response(w, {})[:, 0]

    def _nominal_phase(self, w) -> np.ndarray:
        """The nominal's continuous phase (degrees): the rational part's, minus ωτ (exact)."""
        from .systems import phase_deg

        return phase_deg(self.rational_tf(), w) - np.degrees(w * self.delay())


class DiskUncertainty:
    """Frequency-domain (unstructured) uncertainty around a nominal plant (thesis §3.3.2).

    ``kind="additive"``: P = P0 + Δ with |Δ(jω)| ≤ |W(jω)|; ``kind="multiplicative"``:
    P = P0 (1 + Δ) with |Δ(jω)| ≤ |W(jω)|. W is a number, an array over the frequencies or a
    ``control.TransferFunction``. :meth:`template` samples each disk (its rim and centre).
    """

    def __init__(self, nominal, weight, kind: str = "multiplicative"):
        if kind not in ("additive", "multiplicative"):
            raise ValueError(f"kind must be 'additive' or 'multiplicative', got {kind!r}")
        from .systems import as_siso

        as_siso(nominal, "nominal")
        self.nominal, self.weight, self.kind = nominal, weight, kind

    def template(self, w, n: int = 64, rings: int = 4) -> Template:
        """Sample each disk on ``rings`` concentric circles of n points (radius |W|·k/rings) and its
        centre: the interior matters, since a disk may cover the critical point."""
        from .specs import weight_on

        w = _check_frequencies(w)
        n = _checks.integer(n, "n (points a ring)", minimum=3)
        rings = _checks.integer(rings, "rings", minimum=1)
        from .systems import frequency_response, phase_deg

        p0 = frequency_response(self.nominal, w)
        W = weight_on(self.weight, w, "weight")
        ring = np.exp(1j * np.linspace(0, 2 * np.pi, n, endpoint=False))
        radii = np.arange(1, rings + 1) / rings
        r = W[:, None] * (radii[:, None] * ring[None, :]).ravel()[None, :]
        disk = p0[:, None] + (r if self.kind == "additive" else p0[:, None] * r)
        if self.kind == "multiplicative" and np.any(W >= 1):
            i = int(np.argmax(W >= 1))
            raise ValueError(f"multiplicative weight |W| = {W[i]:g} ≥ 1 at ω = {w[i]:g} rad/s: the disk "
                             "contains P = 0 and the phase of the plant is unknown there")
        if self.kind == "additive" and np.any(W >= np.abs(p0)):
            i = int(np.argmax(W >= np.abs(p0)))
            raise ValueError(f"additive weight |W| = {W[i]:g} ≥ |P0| at ω = {w[i]:g} rad/s: the disk "
                             "contains P = 0")
        pts = np.hstack([p0[:, None], disk])
        return Template(w, pts, 0, None, phase_deg(self.nominal, w))
