"""Fixed-structure controllers by optimisation (thesis §5.4; Zolotas & Halikias; Halikias, Zolotas &
Nandakumar 2007): the least asymptotic gain among PI, PD, PID, PDD2 or lead-lag controllers meeting
every QFT bound.

A controller linear in its parameters, C(jω) = Σ x_i φ_i(jω), has phase θ at ω exactly when

    Σ x_i Im(e^{−jθ} φ_i(jω)) = 0     (and Re(e^{−jθ} C(jω)) > 0).

For a PID, C(jω) = k_p + j(k_d ω − k_i/ω), this is [tan θ, 1/ω, −ω]·[k_p, k_i, k_d] = 0. Prescribing
the phases at p − 1 design frequencies (p parameters) gives p − 1 homogeneous equations whose null
space (for p = 3 the cross product of the two rows, the SVD's last singular vector) fixes the
parameters up to a scale λ. Scaling C by λ slides the nominal loop straight up or down the Nichols
chart at every frequency at once, so the smallest λ that takes every frequency out of its forbidden
bands is read exactly off the bands' edges (a sweep over the sorted bands). Gridding the phases (1°)
over every pair of design frequencies and keeping the feasible direction of least asymptotic gain
(k_d for a PD or PID, k_d2 for a PDD2, k_p for a PI, the high-frequency gain of a lead-lag) gives the
optimum to within the grid. The cheapest directions often meet the bounds from the wrong side of
the critical point (an unstable loop): candidates are screened by their closed-loop poles (all at
once, by companion-matrix eigenvalues), then the best is checked exactly against every bound and
for stability by the Nichols rule.

The plant's phase is taken exactly (its frequency response), so unstable and non-minimum-phase
nominal plants are covered; the parameters are required to be positive.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import control
import numpy as np

from .. import stability
from ..systems import as_siso, frequency_response

__all__ = ["fixed_structure", "FixedStructureResult", "Structure", "structure", "STRUCTURES",
           "scale_for_bounds_db", "u_contour_at", "roll_off", "stable_parameters"]

STRUCTURES = ("pi", "pd", "pid", "pdd2", "lead-lag")
_FLOOR_DB = -200.0   # the lowest gain scale_for_bounds_db tries


@dataclass(frozen=True)
class Structure:
    """A controller C(s) = Σ x_i n_i(s) / d(s), linear in its parameters x (all positive).

    ``numerators``: one polynomial (coefficients, highest power first) per parameter;
    ``denominator``: the fixed denominator d(s); ``names``: the parameter names.
    The asymptotic gain is lim C(s)/s^r as s → ∞ for the controller's excess of zeros r.
    """

    name: str
    names: tuple
    numerators: tuple
    denominator: tuple

    @property
    def size(self) -> int:
        return len(self.names)

    def basis(self, w) -> np.ndarray:
        """φ_i(jω) = n_i(jω)/d(jω), shape (p, len(w))."""
        s = 1j * np.asarray(w, dtype=float)
        d = np.polyval(self.denominator, s)
        return np.stack([np.polyval(n, s) / d for n in self.numerators])

    def numerator(self, x) -> np.ndarray:
        """Numerator coefficients of the controller with parameters x (one row per parameter set)."""
        x = np.atleast_2d(x)
        deg = max(len(n) for n in self.numerators)
        N = np.stack([np.pad(np.asarray(n, float), (deg - len(n), 0)) for n in self.numerators])
        return x @ N

    def asymptotic_gain(self, x) -> np.ndarray:
        """The high-frequency gain: the leading numerator coefficient over the leading denominator
        coefficient (k_d for a PD or PID, k_d2 for a PDD2, k_p for a PI)."""
        return self.numerator(x)[:, 0] / self.denominator[0]

    def tf(self, x) -> control.TransferFunction:
        num = np.trim_zeros(self.numerator(x)[0], "f")
        return control.tf(num, list(self.denominator))


def roll_off(K, crossover: float, decades: float = 1.0) -> control.TransferFunction:
    """K made proper for simulation: K/(τs + 1)^n, n the excess of zeros over poles of K, with
    1/τ ``decades`` decades above ``crossover`` (rad/s). A PID or PDD2 is ideal (improper); the
    roll-off changes the loop by less than 0.5 dB and 6°·n below the crossover for one decade."""
    num, den = np.trim_zeros(np.asarray(K.num[0][0], float), "f"), np.trim_zeros(np.asarray(K.den[0][0], float), "f")
    n = num.size - den.size
    if not crossover > 0 or not decades > 0:
        raise ValueError(f"crossover (rad/s) and decades must be positive, got {crossover} and {decades}")
    if n <= 0:
        return K
    tau = 1.0 / (crossover * 10 ** decades)
    return K * control.tf([1.0], [tau, 1.0]) ** n


def structure(name: str, poles=None) -> Structure:
    """The :class:`Structure` called ``name``:

    * ``"pi"``: k_p + k_i/s = (k_p s + k_i)/s;
    * ``"pd"``: k_p + k_d s (improper, like the PDD2: cascade it with a roll-off);
    * ``"pid"``: k_p + k_i/s + k_d s = (k_d s² + k_p s + k_i)/s (ideal, improper);
    * ``"pdd2"``: k_p + k_d s + k_d2 s² (improper: for simulation cascade it with a roll-off
      1/(τs + 1)², 1/τ a decade or more above the crossover: :func:`roll_off`);
    * ``"lead-lag"``: (b_0 + b_1 s + b_2 s²)/((1 + s/p_1)(1 + s/p_2)) with the poles ``poles`` =
      (p_1, p_2) rad/s fixed (one pole: (b_0 + b_1 s)/(1 + s/p_1), a lead or a lag).
    """
    if name == "pi":
        return Structure("pi", ("kp", "ki"), ((1.0, 0.0), (1.0,)), (1.0, 0.0))
    if name == "pid":
        return Structure("pid", ("kp", "ki", "kd"), ((1.0, 0.0), (1.0,), (1.0, 0.0, 0.0)), (1.0, 0.0))
    if name == "pd":
        return Structure("pd", ("kp", "kd"), ((1.0,), (1.0, 0.0)), (1.0,))
    if name == "pdd2":
        return Structure("pdd2", ("kp", "kd", "kd2"), ((1.0,), (1.0, 0.0), (1.0, 0.0, 0.0)), (1.0,))
    if name == "lead-lag":
        p = np.atleast_1d(np.asarray(poles, dtype=float)) if poles is not None else np.array([])
        if p.ndim != 1 or p.size not in (1, 2) or np.any(~np.isfinite(p)) or np.any(p <= 0):
            raise ValueError(f"a lead-lag needs one or two positive pole frequencies (rad/s), got poles={poles!r}")
        den = np.array([1.0])
        for pk in p:
            den = np.polymul(den, [1.0 / pk, 1.0])
        nums = ((1.0,), (1.0, 0.0), (1.0, 0.0, 0.0))[: p.size + 1]
        return Structure("lead-lag", tuple(f"b{i}" for i in range(p.size + 1)), nums, tuple(den))
    raise ValueError(f"unknown structure {name!r}; use one of {list(STRUCTURES)}")


def _directions(st: Structure, w, phases_deg):
    """Unit parameter vectors (n_dir, p) whose controller has the gridded phases at each choice of
    p − 1 of the frequencies ``w`` (rad/s); only directions with every parameter positive are kept."""
    p = st.size
    th = np.radians(np.asarray(phases_deg, dtype=float))
    combos = list(itertools.combinations(range(w.size), p - 1))
    grids = np.meshgrid(*[th] * (p - 1), indexing="ij")
    T = np.stack([g.ravel() for g in grids], axis=1)                    # (n, p − 1) phases
    rot = np.exp(-1j * T)
    out = []
    for combo in combos:
        B = st.basis(w[list(combo)])                                     # (p, p − 1)
        R = np.imag(rot[:, :, None] * B.T[None, :, :])                   # (n, p − 1, p) equations
        if p == 2:
            x = np.stack([R[:, 0, 1], -R[:, 0, 0]], axis=1)
        elif p == 3:
            x = np.cross(R[:, 0, :], R[:, 1, :])
        else:  # the null space of each (p − 1) × p system: the SVD's last right singular vector
            x = np.linalg.svd(R)[2][:, -1, :]
        re = np.real(rot * (x @ B))                                      # Re(e^{−jθ} C) at each
        x = x * np.sign(re[:, :1])
        re = re * np.sign(re[:, :1])
        ok = np.all(re > 0, axis=1) & np.all(x > 0, axis=1)
        out.append(x[ok])
    X = np.vstack(out) if out else np.zeros((0, p))
    X = np.unique(np.round(X / np.linalg.norm(X, axis=1, keepdims=True), 12), axis=0)
    return X[np.all(X > 0, axis=1)]   # a parameter zero but for rounding (a PD's k_p at 90°) is not positive


def scale_for_bounds_db(bounds, L_unit, floor_db: float = -200.0, gaps: int = 1) -> np.ndarray:
    """The smallest gain λ (dB) for which λ·L_unit is outside every forbidden band.

    ``L_unit``: complex (n_dir, n_w), nominal loops at the bounds' frequencies (each row one
    candidate direction). Multiplying a loop by a gain moves it vertically on the Nichols chart, so
    at each frequency each band [lo, hi] of its phase forbids λ ∈ (lo − |L|, hi − |L|) dB. Starting
    above every band that reaches down to zero gain (and at least at ``floor_db``), then climbing to
    the top of every band that holds λ until none does, finds the first uncovered gain. Bands are
    read at the nearest grid phase. NaN where no finite λ works.

    With ``gaps`` > 1, the lowest gains of the first ``gaps`` feasible intervals of λ, shape
    (n_dir, gaps): on an unstable plant the lowest feasible gain is often on the wrong side of the
    critical point, and a stable loop needs the next interval.
    """
    L_unit = np.asarray(L_unit, dtype=complex)
    n_dir, n_w = L_unit.shape
    if n_w != bounds.w.size:
        raise ValueError(f"L_unit needs one column per bound frequency ({bounds.w.size}), got {n_w}")
    m0 = 20 * np.log10(np.abs(L_unit))
    j = bounds.grid_index(np.angle(L_unit, deg=True), nearest=True)                 # (n_dir, n_w)
    lo, hi = [], []
    for i in range(n_w):     # the bands at each loop's phase, without columns no loop meets
        lo_i = bounds.lo[i][j[:, i]]
        used = ~np.isnan(lo_i).all(axis=0)
        lo.append(lo_i[:, used] - m0[:, i, None])
        hi.append(bounds.hi[i][j[:, i]][:, used] - m0[:, i, None])
    lo, hi = np.hstack(lo), np.hstack(hi)
    with np.errstate(invalid="ignore"):   # start above every band that reaches down to zero gain
        lam = np.maximum(float(_FLOOR_DB if floor_db is None else floor_db), np.where(np.isneginf(lo), hi, -np.inf).max(axis=1, initial=-np.inf))
    out = np.full((n_dir, gaps), np.nan)
    for g in range(gaps):
        lam = _climb(lo, hi, lam)
        out[:, g] = np.where(np.isfinite(lam), lam, np.nan)
        with np.errstate(invalid="ignore"):   # the next gap: from the bottom of the next band up
            lam = np.where(lo > lam[:, None], lo, np.inf).min(axis=1, initial=np.inf) + 1e-9
    return out[:, 0] if gaps == 1 else out


def _climb(lo, hi, lam):
    """From λ, climb out of every band that holds it, to the top of the highest, until none does."""
    lam = lam.copy()
    active = np.flatnonzero(np.isfinite(lam))
    with np.errstate(invalid="ignore"):
        while active.size:
            la = lam[active, None]
            inside = (lo[active] < la) & (la < hi[active])
            moved = inside.any(axis=1)
            top = np.where(inside, hi[active], -np.inf).max(axis=1, initial=-np.inf)
            lam[active[moved]] = top[moved]
            active = active[moved & np.isfinite(top)]
    return lam


def _exact_scale(ok, x, steps_db=(0.0, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0), tol_db=1e-4):
    """The smallest gain above ``x`` (within 1 dB) meeting the exact check ``ok``: the bands were
    read at the nearest grid phase, the loop's true phase is off the grid by up to half a step."""
    prev = None
    for d in steps_db:
        if ok(x * 10 ** (d / 20)):
            if prev is None:
                return x * 10 ** (d / 20)
            a, b = prev, d
            while b - a > tol_db:
                m = (a + b) / 2
                a, b = (a, m) if ok(x * 10 ** (m / 20)) else (m, b)
            return x * 10 ** (b / 20)
        prev = d
    return None


def stable_parameters(st: Structure, X, P0) -> np.ndarray:
    """Closed-loop stability of every parameter set (rows of X) on the plant P0 (a Rational or
    TransferFunction), all at once: every root of d_K·d_P + n_K·n_P (companion-matrix eigenvalues)
    with real part below −10⁻⁶ of its modulus (a loop on the edge of stability is not accepted), at
    any time scale."""
    P0 = as_siso(P0, "nominal")
    num, den = np.asarray(P0.num, float), np.asarray(P0.den, float)
    nK = st.numerator(X)
    base = np.polymul(st.denominator, den)
    terms = np.stack([np.convolve(row, num) for row in np.eye(nK.shape[1])])   # each power of s
    char_x = nK @ terms
    deg = max(base.size, char_x.shape[1])
    C = np.pad(char_x, ((0, 0), (deg - char_x.shape[1], 0))) + np.pad(base, (deg - base.size, 0))
    lead = C[:, 0] != 0
    out = np.zeros(C.shape[0], dtype=bool)
    if deg == 1:
        return np.ones(C.shape[0], dtype=bool)
    good = np.flatnonzero(lead)
    Cn = C[good, 1:] / C[good, :1]
    # in σ = s/c, c the largest |a_i|^(1/i) of the monic s^n + a_1 s^(n−1) + … (every root within 2c,
    # Fujiwara): coefficients of one size at any time scale; the roots' signs are the same
    i = np.arange(1, deg)
    c = np.max(np.abs(Cn) ** (1.0 / i), axis=1)
    Cn = Cn / np.where(c > 0, c, 1.0)[:, None] ** i
    comp = np.zeros((good.size, deg - 1, deg - 1))
    comp[:, 0, :] = -Cn
    comp[:, np.arange(1, deg - 1), np.arange(deg - 2)] = 1.0
    r = np.linalg.eigvals(comp)
    out[good] = np.all(r.real < -1e-6 * np.abs(r), axis=1)
    for k in np.flatnonzero(~lead):    # degree drops: roots of the trimmed polynomial
        rk = np.roots(np.trim_zeros(C[k], "f"))
        out[k] = bool(np.all(rk.real < -1e-6 * np.abs(rk)))
    return out


@dataclass
class FixedStructureResult:
    """The optimum: the controller ``K``, its parameters ``params`` (by name), the asymptotic gain
    ``asymptotic_gain``, and the search's size (``directions`` tried, ``feasible`` among them)."""

    K: control.TransferFunction
    params: dict
    asymptotic_gain: float
    structure: Structure
    directions: int
    feasible: int

    def __iter__(self):   # K, params = fixed_structure(...)
        return iter((self.K, self.params))


def fixed_structure(bounds, nominal, structure: str = "pid", poles=None, u_contour=None,
                    phase_step_deg: float = 1.0,
                    phase_frequencies=None, candidates: int = 50,
                    refine=(0.03, 0.01, 0.003, 0.001, 0.0003)) -> FixedStructureResult:
    """The controller of the given structure with the least asymptotic gain meeting every bound.

    Parameters
    ----------
    bounds : BoundSet (e.g. ``Problem.bounds``, combined with margin bounds at extra frequencies
        or the U-contour at high frequencies: the search meets exactly the bounds it is given).
    nominal : the nominal plant P0 (TransferFunction; unstable or non-minimum-phase allowed).
    structure : ``"pi"``, ``"pd"``, ``"pid"``, ``"pdd2"`` or ``"lead-lag"`` (see :func:`structure`).
    poles : the fixed pole frequencies (rad/s) of a lead-lag: a pair, or a list of pairs to search.
    u_contour : the U-contour (``Problem.u_contour``), to be respected at every frequency above the
        bounds' highest. It is imposed at 31 frequencies over the next six decades; the optimum is
        then checked on 600 frequencies over six decades, and any frequency where the loop enters
        the contour is added and the search repeated (up to five times). By the end of those six
        decades the loop must be below the contour (its crossover inside the checked range). Without it nothing stops
        the optimum from buying a small asymptotic gain with a crossover beyond the last bound.
    phase_step_deg : grid step of the prescribed controller phases (degrees, over (−90°, 90°) for
        a PI and PID; (−180°, 180°) otherwise).
    phase_frequencies : the frequencies (rad/s) at whose pairs the phases are prescribed (default:
        the lowest, a middle and the highest bound frequency). Any one pair reaches every direction;
        more pairs sample the directions more densely (and cost more).
    candidates : how many of the cheapest stable candidates are checked exactly before giving up.
    refine : relative step sizes of the local refinement around the grid optimum (2,000 random
        directions each, parameters perturbed by factors e^{σ·N(0,1)}); ``()`` for none.

    Returns a :class:`FixedStructureResult` (``K, params = fixed_structure(...)`` also works).
    Raises ``ValueError`` naming the structure if no candidate meets every bound with a stable
    nominal closed loop. Where no bound limits the gain from below (e.g. margin bounds only, on a
    plant whose template never nears the critical point, such as a pure gain), the least gain is
    zero and the search returns a controller at its floor, λ = −200 dB: check
    ``result.asymptotic_gain``.
    """
    if structure not in STRUCTURES:
        raise ValueError(f"unknown structure {structure!r}; use one of {list(STRUCTURES)}")
    if not phase_step_deg > 0:
        raise ValueError(f"phase_step_deg must be positive, got {phase_step_deg}")
    as_siso(nominal, "nominal")
    P0 = nominal
    if structure == "lead-lag":
        pole_sets = [poles] if poles is None or np.ndim(poles) <= 1 else list(poles)
        results = []
        for ps in pole_sets:
            try:
                results.append(_search_u(_structure(structure, ps), bounds, u_contour, P0, phase_step_deg, phase_frequencies, candidates, refine))
            except ValueError as err:
                if len(pole_sets) == 1:
                    raise err
        if not results:
            raise ValueError(f"no lead-lag with any of the poles {pole_sets} meets every bound with a stable nominal loop")
        return min(results, key=lambda r: r.asymptotic_gain)
    return _search_u(_structure(structure), bounds, u_contour, P0, phase_step_deg, phase_frequencies, candidates, refine)


_structure = structure


def u_contour_at(u_contour, w):
    """The U-contour (a one-frequency BoundSet) repeated at the frequencies ``w`` (rad/s)."""
    from ..bounds import BoundSet

    w = np.atleast_1d(np.asarray(w, dtype=float))
    bands = None if u_contour._bands is None else (lambda i, ph: u_contour._bands(0, ph))   # off the grid too
    return BoundSet("u-contour", w, u_contour.phases, [u_contour.lo[0]] * w.size, [u_contour.hi[0]] * w.size,
                    lambda i, L0: u_contour._direct(0, L0), bands=bands)


def _search_u(st, bounds, u, P0, phase_step_deg, phase_frequencies, candidates, refine):
    """The search, with the U-contour above the bounds' frequencies added as cutting planes."""
    if u is None:
        return _search(st, bounds, P0, phase_step_deg, phase_frequencies, candidates, refine)
    from ..bounds import combine

    top = bounds.w.max()
    if phase_frequencies is None:
        phase_frequencies = bounds.w[np.unique(np.linspace(0, bounds.w.size - 1, 3).round().astype(int))]
    w_hf = np.geomspace(2 * top, 1e6 * top, 31)
    w_check = np.geomspace(top, 1e6 * top, 601)[1:]
    # and by the end of that range the loop must have dropped below the contour (a crossover there
    # or beyond, where no bound is checked, is no design)
    from ..bounds import BoundSet

    floor = float(np.nanmin(np.where(np.isfinite(u.lo[0]), u.lo[0], np.nan)))
    n_phi = u.phases.size
    below = BoundSet("roll-off", [w_check[-1]], u.phases, [np.full((n_phi, 1), floor)], [np.full((n_phi, 1), np.inf)],
                     lambda i, L0: 20 * np.log10(np.abs(L0)) <= floor)
    for _ in range(6):
        res = _search(st, combine(bounds, u_contour_at(u, w_hf), below), P0, phase_step_deg, phase_frequencies,
                      candidates, refine)
        bad = w_check[~u._direct(0, frequency_response(res.K * P0, w_check))]
        if not bad.size:
            return res
        w_hf = np.union1d(w_hf, bad[:: max(1, bad.size // 4)][:4])
    raise ValueError(f"the {st.name} optimum still enters the U-contour at {bad[:3].tolist()} rad/s "
                     "after five rounds of adding those frequencies")


def _search(st: Structure, bounds, P0, phase_step_deg, phase_frequencies, candidates, refine) -> FixedStructureResult:
    half = 90.0 if st.name in ("pi", "pid") else 180.0
    phases = np.arange(-half + phase_step_deg, half, phase_step_deg)
    if phase_frequencies is None:
        wp = bounds.w[np.unique(np.linspace(0, bounds.w.size - 1, 3).round().astype(int))]
    else:
        wp = np.atleast_1d(np.asarray(phase_frequencies, dtype=float))
        if wp.size < st.size - 1 or np.any(~np.isfinite(wp)) or np.any(wp <= 0):
            raise ValueError(f"phase_frequencies must hold at least {st.size - 1} positive frequencies (rad/s), got {phase_frequencies!r}")
    X = _directions(st, wp, phases)
    if X.shape[0] == 0:
        raise ValueError(f"no {st.name} parameter direction with positive parameters and the gridded phases")
    w = bounds.w
    B = st.basis(w)
    P0w = frequency_response(P0, w)
    P0r = as_siso(P0, "nominal")

    def best(X, limit):
        """The cheapest direction of X that meets every bound exactly with a stable nominal loop:
        (parameters, asymptotic gain, number feasible on the grid phases), or (None, inf, n)."""
        lam_db = scale_for_bounds_db(bounds, (X @ B) * P0w[None, :], gaps=3)    # (n_dir, 3)
        X = np.repeat(X, 3, axis=0)
        lam_db = lam_db.ravel()
        cost = st.asymptotic_gain(X) * 10 ** (lam_db / 20)
        feasible = np.flatnonzero(np.isfinite(cost))
        order = feasible[np.argsort(cost[feasible])]
        n_dir = np.unique(feasible // 3).size       # directions with a feasible gain interval
        checked, found = 0, []
        for start in range(0, order.size, 4096):
            chunk = order[start:start + 4096]
            for k in chunk[stable_parameters(st, X[chunk] * 10 ** (lam_db[chunk, None] / 20), P0r)]:
                if checked >= limit or len(found) >= 5:
                    break
                checked += 1
                x = _exact_scale(lambda x: bounds.satisfied((x @ B) * P0w).all(), X[k] * 10 ** (lam_db[k] / 20))
                if x is not None and stability.is_stable(st.tf(x) * P0):
                    found.append(x)       # the exact scale can reorder near-equal candidates
            if checked >= limit or len(found) >= 5:
                break
        if not found:
            return None, np.inf, n_dir
        gains = [float(st.asymptotic_gain(x)[0]) for x in found]
        i = int(np.argmin(gains))
        return found[i], gains[i], n_dir

    x, gain, n_feasible = best(X, candidates)
    if x is None:
        raise ValueError(f"no {st.name} controller on the {phase_step_deg:g}° phase grid meets every bound "
                         f"with a stable nominal loop ({n_feasible} of {X.shape[0]} directions meet the "
                         f"bounds); refine phase_step_deg or check the bounds' feasibility")
    # refine off the grid: random directions ever closer around the best one
    rng = np.random.default_rng(0)
    for sigma in refine:
        u = x / np.linalg.norm(x)
        D = np.abs(u[None, :] * np.exp(sigma * rng.standard_normal((2000, st.size))))
        x_new, g_new, _ = best(np.vstack([u, D / np.linalg.norm(D, axis=1, keepdims=True)]), 5)
        if g_new < gain:
            x, gain = x_new, g_new
    return FixedStructureResult(st.tf(x), dict(zip(st.names, map(float, x))), gain, st, X.shape[0], n_feasible)
