"""Multivariable QFT by sequential loop closure (thesis §4.8).

An uncertain m×m plant P(s) with a diagonal controller G = diag(g_1 … g_m) and prefilter
F = diag(f_1 … f_m), closed loop T = (I + P G)⁻¹ P G F. The loops are designed one at a time: once
the loops in a set c are closed, loop k sees the *effective plant*

    p_k,eff = p_kk − P_k,c (I + G_c P_cc)⁻¹ G_c P_c,k,

and every closed-loop entry is a bilinear (Möbius) function of g_k, because det(I + P G) and the
cofactors of I + P G are affine in each g_k:

    [(I + P G)⁻¹ P G]_ij = (A + B g_k)/(C + D g_k),

so a coupling spec |T_ij| ≤ W is a bound of :func:`qftedu.bounds.bilinear` on the nominal loop of
loop k, and the loop's own margin and tracking specs are the SISO bounds of the effective plants'
template. Responses are numpy arrays with the frequency first and the matrix indices last:
(n_w, n_plants, m, m).
"""
from __future__ import annotations

import functools

import control
import numpy as np

from . import _checks
from . import bounds as _bounds
from .uncertainty import Template, UncertainPlant

__all__ = ["UncertainMIMOPlant", "closed_loop", "effective_plant", "mobius_coefficients",
           "effective_template", "coupling_bounds", "closed_loop_ss", "closed_loop_poles", "is_stable", "diagonal",
           "validate"]


class UncertainMIMOPlant:
    """A matrix-valued model of s and named parameters, e.g.
    ``UncertainMIMOPlant(lambda s, a: [[a/d(s, a), (3 + a/2)/d(s, a)], [1/d(s, a), 8/d(s, a)]], a=(6, 8))``.

    Parameters and ranges as for :class:`~qftedu.UncertainPlant` (each entry is one, sharing the
    parameters): ``random``, ``vertices``, ``grid``, ``edges`` and ``nominal`` come from there.
    """

    def __init__(self, model, nominal=None, **ranges):
        if not callable(model):
            raise TypeError("model must be a callable model(s, **params) returning an m×m nested list")
        self.model = model
        first = UncertainPlant(self._entry(0, 0), nominal=nominal, **ranges)
        value = model(1j, **first.nominal)
        try:
            m = len(value)
            if any(len(row) != m for row in value):
                raise TypeError
        except TypeError:
            raise ValueError("the model must return a square nested list [[p11, p12], [p21, p22]]") from None
        self.size = m
        self.entries = [[first if (i, j) == (0, 0) else UncertainPlant(self._entry(i, j), nominal=nominal, **ranges)
                         for j in range(m)] for i in range(m)]
        self._first = first
        self.names, self.nominal, self.ranges = first.names, first.nominal, first.ranges

    def _entry(self, i, j):
        model = self.model

        @functools.wraps(model)
        def entry(s, *args, **kw):
            return model(s, *args, **kw)[i][j]
        return entry

    # parameter sets, from the shared parameter box
    def random(self, n: int, seed: int = 0) -> dict:
        return self._first.random(n, seed=seed)

    def vertices(self) -> dict:
        return self._first.vertices()

    def grid(self, n: int) -> dict:
        return self._first.grid(n)

    def response(self, w, params: dict) -> np.ndarray:
        """P(jω) of every parameter set: shape (n_w, n, m, m)."""
        rows = [np.stack([e.response(w, params) for e in row], axis=-1) for row in self.entries]
        return np.stack(rows, axis=-2)

    def tf(self, **params) -> control.TransferFunction:
        """The plant with the given parameters (the rest nominal) as a MIMO TransferFunction."""
        G = [[e.tf(**params) for e in row] for row in self.entries]
        return control.tf([[g.num[0][0] for g in row] for row in G], [[g.den[0][0] for g in row] for row in G])


def diagonal(*siso) -> control.TransferFunction:
    """diag(g_1, …, g_m) as an m×m TransferFunction (a diagonal controller or prefilter); each
    entry a continuous-time SISO TransferFunction."""
    m = len(siso)
    if m == 0:
        raise ValueError("diagonal needs at least one entry")
    for i, g in enumerate(siso):
        _check_entry(g, f"g{i + 1}")
    num = [[siso[i].num[0][0] if i == j else [0.0] for j in range(m)] for i in range(m)]
    den = [[siso[i].den[0][0] if i == j else [1.0] for j in range(m)] for i in range(m)]
    return control.tf(num, den)


def _siso_entries(G, m: int, name: str) -> list:
    """The m diagonal entries of a diagonal controller or prefilter ``G`` (a list of SISO TFs or an
    m×m TF), each a continuous-time SISO TransferFunction; refuses anything else naming the entry
    (g1, g2, … for a controller, f1, … for a prefilter)."""
    if isinstance(G, control.TransferFunction):
        if G.noutputs != m or G.ninputs != m:
            raise ValueError(f"{name} must be {m}×{m} (diagonal), got {G.noutputs}×{G.ninputs}")
        for i in range(m):
            for j in range(m):
                if i != j and np.any(np.asarray(G.num[i][j], float)):
                    raise ValueError(f"{name} must be diagonal: its entry ({i + 1}, {j + 1}) is not zero")
        gs = [G[i, i] for i in range(m)]
    else:
        try:
            gs = list(G)
        except TypeError:
            raise TypeError(f"{name} must be a list of {m} SISO TransferFunctions or an {m}×{m} "
                            f"TransferFunction, got {type(G).__name__}") from None
        if len(gs) != m:
            raise ValueError(f"{name} needs {m} diagonal entries (one per loop), got {len(gs)}")
    for i, g in enumerate(gs):
        _check_entry(g, f"{name[0]}{i + 1}")
    return gs


def _check_entry(g, name: str):
    """A continuous-time SISO TransferFunction with finite coefficients, or a clear error."""
    if not isinstance(g, control.TransferFunction):
        raise TypeError(f"entry {name} must be a control.TransferFunction, got {type(g).__name__}")
    if g.ninputs != 1 or g.noutputs != 1:
        raise ValueError(f"entry {name} must be SISO, got {g.noutputs}×{g.ninputs}")
    if g.dt not in (0, None):
        raise ValueError(f"entry {name} is a discrete-time system (dt = {g.dt}): the multivariable "
                         "loop here is continuous-time; discretise the plant too or give a "
                         "continuous-time controller")
    c = np.concatenate([np.ravel(g.num[0][0]), np.ravel(g.den[0][0])]).astype(float)
    if not np.all(np.isfinite(c)):
        raise ValueError(f"entry {name} has non-finite coefficients")


def _diag_response(G, w, name: str = "g"):
    """Responses (n_w, m) of the diagonal entries of G: a list of SISO TFs or an m×m TF."""
    w = np.asarray(w, dtype=float)
    m = G.noutputs if isinstance(G, control.TransferFunction) else len(list(G))
    gs = _siso_entries(G, m, name)
    return np.stack([np.asarray(g(1j * w), dtype=complex).reshape(-1) * np.ones(w.size) for g in gs], axis=-1)


def _singular(M, w=None):
    """A ValueError naming where the stacked matrices M (…, m, m) are singular: the leading indices
    (frequency first; with ``w``, the frequency in rad/s) and, for a family, the plant."""
    with np.errstate(all="ignore"):
        d = np.abs(np.linalg.det(M))
        scale = np.prod(np.linalg.norm(M, axis=-1), axis=-1)
    bad = ~(d > 1e-13 * scale)
    idx = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
    where = ""
    if idx:
        where = f" at ω = {np.ravel(w)[idx[0]]:g} rad/s" if w is not None else f" at frequency index {idx[0]}"
        if len(idx) > 1:
            where += f", plant {', '.join(str(i) for i in idx[1:])} of the family"
    return ValueError(f"I + P G is singular{where}: the closed loop has a pole on the imaginary axis "
                      "there (1 + L = 0 for some loop), so (I + P G)⁻¹ does not exist")


def closed_loop(P, g, f=None, w=None) -> np.ndarray:
    """T = (I + P G)⁻¹ P G F for responses P (…, m, m) and diagonals g, f (…, m), broadcasting.

    The leading axes are typically (frequency, plant). ``w`` (rad/s, optional, one per row of the
    first axis) is only used to name the frequency in the error raised where I + P G is singular
    (``ValueError`` naming the frequency and plant). NaN or infinite responses are refused."""
    P = np.asarray(P, dtype=complex)
    if P.ndim < 2 or P.shape[-1] != P.shape[-2]:
        raise ValueError(f"P must hold square matrices (…, m, m), got shape {P.shape}")
    m = P.shape[-1]
    g = np.asarray(g, dtype=complex)
    if g.shape[-1:] != (m,):
        raise ValueError(f"g must hold {m} diagonal entries in its last axis, got shape {g.shape}")
    for name, x in (("P", P), ("g", g)) + ((("f", np.asarray(f, dtype=complex)),) if f is not None else ()):
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} has NaN or infinite values (at index {np.argwhere(~np.isfinite(x))[0].tolist()})")
    PG = P * g[..., None, :]
    M = np.eye(m) + PG
    try:
        T = np.linalg.solve(M, PG)
    except np.linalg.LinAlgError:
        raise _singular(M, w) from None
    if not np.all(np.isfinite(T)):
        raise _singular(M, w)
    return T if f is None else T * np.asarray(f)[..., None, :]


def effective_plant(P, g, k: int, closed) -> np.ndarray:
    """The plant loop ``k`` sees once the loops in ``closed`` are closed with the controllers g
    (responses (…, m); only the entries in ``closed`` are used):
    p_kk − P_k,c (I + G_c P_cc)⁻¹ G_c P_c,k. Shape: P's without the matrix indices."""
    P = np.asarray(P, dtype=complex)
    m = P.shape[-1]
    for x, name in [(k, "k")] + [(j, "closed loop index") for j in closed]:
        if not (isinstance(x, (int, np.integer)) and not isinstance(x, bool) and 0 <= x < m):
            raise ValueError(f"{name} = {x!r} is not a loop index of the {m}×{m} plant (0…{m - 1})")
    c = [j for j in closed if j != k]
    if not c:
        return P[..., k, k]
    gc = np.asarray(g)[..., c]
    Pcc = P[..., c, :][..., :, c]
    M = np.eye(len(c)) + gc[..., :, None] * Pcc
    rhs = gc[..., :, None] * P[..., c, :][..., :, [k]]                # G_c P_c,k
    try:
        X = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        raise _singular(M) from None
    return P[..., k, k] - (P[..., [k], :][..., :, c] @ X)[..., 0, 0]


def mobius_coefficients(P, g, k: int, i: int, j: int):
    """(A, B, C, D) with [(I + P G)⁻¹ P G]_ij = (A + B g_k)/(C + D g_k), the other loops' g fixed
    (zero for loops still open). From det(I + P G) and its cofactors, affine in g_k, evaluated at
    g_k = 0 and 1."""
    P = np.asarray(P, dtype=complex)
    m = P.shape[-1]
    for x, name in ((k, "k"), (i, "i"), (j, "j")):
        if not (isinstance(x, (int, np.integer)) and not isinstance(x, bool) and 0 <= x < m):
            raise ValueError(f"{name} = {x!r} is not a loop index of the {m}×{m} plant (0…{m - 1})")
    g0 = np.array(np.broadcast_to(g, P.shape[:-1]), dtype=complex)
    g1 = g0.copy()
    g0[..., k], g1[..., k] = 0.0, 1.0
    out = []
    for gv in (g0, g1):
        Mx = np.eye(m) + P * gv[..., None, :]
        d = np.linalg.det(Mx)
        try:
            S = np.linalg.inv(Mx)
        except np.linalg.LinAlgError:
            raise _singular(Mx) from None
        out.append((d, S[..., i, j] * d))        # det and the (j, i) cofactor
    (d0, c0), (d1, c1) = out
    kron = 1.0 if i == j else 0.0
    A = kron * d0 - c0
    B = kron * (d1 - d0) - (c1 - c0)
    return A, B, d0, d1 - d0


def _check_loop(plant, k, name):
    if not (isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 0 <= k < plant.size):
        raise ValueError(f"{name} = {k!r} is not a loop index of the {plant.size}×{plant.size} plant (0…{plant.size - 1})")


def _family(plant, method, n):
    """The parameter sets of ``method`` (``grid`` with n points a parameter, ``random`` with n
    draws, or ``vertices``), the nominal first."""
    params = getattr(plant, method)(n) if method != "vertices" else plant.vertices()
    return {k: np.concatenate([[plant.nominal[k]], np.asarray(v, float)]) for k, v in params.items()}


def _closed_responses(plant, w, params, closed):
    P = plant.response(w, params)
    g = np.zeros(P.shape[:-1], dtype=complex)
    if not isinstance(closed, dict):
        raise TypeError(f"closed must be a dict {{loop index: controller TF}}, got {type(closed).__name__}")
    for j, G in closed.items():
        if not (isinstance(j, (int, np.integer)) and 0 <= j < plant.size):
            raise ValueError(f"closed loop index {j!r} is not a loop of the {plant.size}×{plant.size} plant (0…{plant.size - 1})")
        _check_entry(G, f"g{j + 1}")
        g[..., j] = np.asarray(G(1j * np.asarray(w, float)), dtype=complex).reshape(-1)[:, None]
    return P, g


def effective_template(plant: UncertainMIMOPlant, w, k: int, closed: dict, method: str = "grid", n: int = 11) -> Template:
    """The template of loop ``k``'s effective plant at the frequencies ``w`` (rad/s), with the loops
    in ``closed`` ({index: controller TF}) closed, over the parameter sets of ``method`` (``grid``
    with n points a parameter, ``random`` with n draws, or ``vertices``), the nominal first.

    Phases are continuous: every effective plant's is followed from far below the lowest design
    frequency up a grid fine enough for steps below 20° (as :meth:`UncertainPlant.template` does),
    so sparse design frequencies do not wrap them."""
    w = _checks.frequencies(w, "w")
    _check_loop(plant, k, "k")
    params = _family(plant, method, n)

    def values(x):
        P, g = _closed_responses(plant, x, params, closed)
        return effective_plant(P, g, k, list(closed))

    pe = values(w)
    phase, _, _ = plant._first._follow(w, values)
    phase = np.degrees(phase)
    return Template(w, pe, 0, params, phase[:, 0], phase - phase[:, :1])


def coupling_bounds(plant: UncertainMIMOPlant, w, k: int, closed: dict, i: int, j: int, W, method: str = "grid",
                    n: int = 11, phases=None):
    """Bounds on loop ``k``'s nominal loop for the coupling spec |[(I + P G)⁻¹ P G]_ij| ≤ W (linear)
    over the family, with the loops in ``closed`` closed and the others open: a
    :func:`qftedu.bounds.bilinear` bound set on L0 = g_k·p_k,eff(nominal)."""
    w = _checks.frequencies(w, "w")
    for name, x in (("k", k), ("i", i), ("j", j)):
        _check_loop(plant, x, name)
    params = _family(plant, method, n)
    P, g = _closed_responses(plant, w, params, closed)
    A, B, C, D = mobius_coefficients(P, g, k, i, j)
    p0 = effective_plant(P, g, k, list(closed))[:, 0]
    return _bounds.bilinear(w, A, B, C, D, W, p0, phases=phases, kind=f"coupling T{i + 1}{j + 1}")


def _ss(G, name: str = "G"):
    """A state-space realisation (A, B, C, D) of a SISO TF (scipy, no slycot): a static gain has no
    state (scipy's ``tf2ss`` would give it a dummy state with a pole at s = 0)."""
    _check_entry(G, name)
    num = np.trim_zeros(np.asarray(G.num[0][0], float).ravel(), "f")
    den = np.trim_zeros(np.asarray(G.den[0][0], float).ravel(), "f")
    if not den.size:
        raise ValueError(f"entry {name} has a zero denominator")
    if not num.size:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1))
    if num.size > den.size:
        raise ValueError(f"entry {name} is improper (numerator degree {num.size - 1} > denominator degree "
                         f"{den.size - 1}): it has no state-space realisation")
    if den.size == 1:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[num[0] / den[0]]])
    from scipy.signal import tf2ss
    A, B, C, D = tf2ss(num, den)
    return A, B, C, D


def _assemble(P, G):
    """State-space blocks (Ap, Bp, Cp) of P realised entry by entry, and (Ak, Bk, Ck, Dk) of a
    diagonal G (a list of SISO TFs or an m×m TF)."""
    if not isinstance(P, control.TransferFunction):
        raise TypeError(f"P must be an m×m control.TransferFunction, got {type(P).__name__}")
    m = P.noutputs
    if P.ninputs != m:
        raise ValueError(f"P must be square, got {P.noutputs}×{P.ninputs}")
    gs = _siso_entries(G, m, "g")
    blocks = []
    for i in range(m):
        for j in range(m):
            A, B, C, D = _ss(P[i, j], f"p{i + 1}{j + 1}")
            if np.any(np.abs(D) > 0):
                raise ValueError(f"entry p{i + 1}{j + 1} of P must be strictly proper")
            blocks.append((i, j, A, B, C))
    n_p = sum(b[2].shape[0] for b in blocks)
    Ap, Bp, Cp = np.zeros((n_p, n_p)), np.zeros((n_p, m)), np.zeros((m, n_p))
    o = 0
    for i, j, A, B, C in blocks:
        n = A.shape[0]
        Ap[o:o + n, o:o + n] = A
        Bp[o:o + n, j] = B[:, 0]
        Cp[i, o:o + n] = C[0]
        o += n
    return (Ap, Bp, Cp), _diag_ss(gs)


def _diag_ss(gs, name: str = "g"):
    m = len(gs)
    ks = [_ss(g, f"{name}{i + 1}") for i, g in enumerate(gs)]
    n_k = sum(k[0].shape[0] for k in ks)
    Ak, Bk, Ck, Dk = np.zeros((n_k, n_k)), np.zeros((n_k, m)), np.zeros((m, n_k)), np.zeros((m, m))
    o = 0
    for i, (A, B, C, D) in enumerate(ks):
        n = A.shape[0]
        Ak[o:o + n, o:o + n] = A
        Bk[o:o + n, i] = B[:, 0]
        Ck[i, o:o + n] = C[0]
        Dk[i, i] = D[0, 0]
        o += n
    return Ak, Bk, Ck, Dk


def closed_loop_ss(P, G, F=None) -> control.StateSpace:
    """The closed loop r → y as a StateSpace: y = P u, u = G(F r − y), for an m×m TF P (strictly
    proper entries) and diagonal G and F (lists of SISO TFs or m×m TFs; F = I by default), assembled
    entry by entry (no slycot, no high-order polynomial arithmetic: use it for time responses)."""
    (Ap, Bp, Cp), (Ak, Bk, Ck, Dk) = _assemble(P, G)
    m = P.noutputs
    if F is None:
        Af, Bf, Cf, Df = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.eye(m)
    else:
        Af, Bf, Cf, Df = _diag_ss(_siso_entries(F, m, "f"), "f")
    n_p, n_k, n_f = Ap.shape[0], Ak.shape[0], Af.shape[0]
    # states (x_p, x_k, x_f); e = Cf x_f + Df r − Cp x_p; u = Ck x_k + Dk e
    A = np.block([[Ap - Bp @ Dk @ Cp, Bp @ Ck, Bp @ Dk @ Cf],
                  [-Bk @ Cp, Ak, Bk @ Cf],
                  [np.zeros((n_f, n_p)), np.zeros((n_f, n_k)), Af]])
    B = np.vstack([Bp @ Dk @ Df, Bk @ Df, Bf])
    C = np.hstack([Cp, np.zeros((m, n_k + n_f))])
    return control.ss(A, B, C, np.zeros((m, m)))


def closed_loop_poles(P, G) -> np.ndarray:
    """Eigenvalues of the closed loop u = G(r − y), y = P u, for an m×m TF P (strictly proper
    entries) and a diagonal controller G (a list of SISO TFs or an m×m TF), from a state-space
    realisation assembled entry by entry (no slycot). The realisation is not minimal: it also has
    the poles of each entry of P as (uncontrollable or unobservable) closed-loop modes, so it
    decides stability when the entries of P are themselves stable, as they are here."""
    (Ap, Bp, Cp), (Ak, Bk, Ck, Dk) = _assemble(P, G)
    Acl = np.block([[Ap - Bp @ Dk @ Cp, Bp @ Ck], [-Bk @ Cp, Ak]])
    return np.linalg.eigvals(Acl)


def is_stable(P, G) -> bool:
    """Whether every closed-loop pole (:func:`closed_loop_poles`) is in the open left half-plane."""
    return bool(np.all(closed_loop_poles(P, G).real < 0))


def validate(plant: UncertainMIMOPlant, g, f, params: dict, w, tracking=None, tracking_max_frequency=np.inf,
             coupling_max=None, coupling_max_frequency=np.inf, margin=None) -> dict:
    """Worst excess of every spec of a diagonal design (g, f: lists of SISO TFs) over the parameter
    sets ``params`` (arrays) and frequencies ``w`` (rad/s). Returns a dict (negative = met with that
    much to spare):

    * ``stability``: the largest real part of the closed-loop poles of every parameter set
      (:func:`closed_loop_poles`);
    * ``tracking i`` (with ``tracking`` = (uppers, lowers), one TF per channel): dB outside
      [B_L, B_U] of |T_ii| = |[(I + PG)⁻¹PGF]_ii| up to ``tracking_max_frequency``;
    * ``coupling ij`` (with ``coupling_max``, linear): max |[(I + PG)⁻¹PG]_ij| − coupling_max for
      every i ≠ j, up to ``coupling_max_frequency``;
    * ``margin k`` (with ``margin``, linear M): max |L_k/(1 + L_k)| − M, L_k = g_k·p_k,eff with every
      other loop closed.
    """
    w = _checks.frequencies(w, "w")
    if not isinstance(params, dict) or not params:
        raise ValueError("params must be a non-empty dict {parameter name: array of values}")
    params = {k: _checks.finite_array(np.atleast_1d(v), f"params[{k!r}]") for k, v in params.items()}
    sizes = {v.size for v in params.values()}
    if len(sizes) != 1 or 0 in sizes:
        raise ValueError(f"params must be arrays of one common, non-zero length, got lengths {sorted(sizes)}")
    for k, v in params.items():
        if k not in plant.nominal:
            raise ValueError(f"unknown parameter {k!r}; the model's parameters are {list(plant.nominal)}")
    n = len(next(iter(params.values())))
    m = plant.size
    out = {"stability": max(float(closed_loop_poles(plant.tf(**{k: float(v[j]) for k, v in params.items()}), g).real.max())
                            for j in range(n))}
    P = plant.response(w, params)
    G = np.broadcast_to(_diag_response(g, w)[:, None, :], P.shape[:-1])
    T = closed_loop(P, G, w=w)
    db = lambda x: 20 * np.log10(np.abs(x))
    if tracking is not None:
        uppers, lowers = tracking
        tr = w <= tracking_max_frequency
        try:
            uppers, lowers = list(uppers), list(lowers)
        except TypeError:
            raise TypeError("tracking must be (uppers, lowers): two lists of one TF per channel") from None
        if len(uppers) != m or len(lowers) != m:
            raise ValueError(f"tracking needs {m} upper and {m} lower models (one per channel), got "
                             f"{len(uppers)} and {len(lowers)}")
        for k in range(m):
            _check_entry(uppers[k], f"upper B_U{k + 1}")
            _check_entry(lowers[k], f"lower B_L{k + 1}")
        F = _diag_response(f, w[tr], "f") if f is not None else np.ones((int(tr.sum()), m))
        for k in range(m):
            TF = db(T[tr, :, k, k] * F[:, k][:, None])
            up = db(np.asarray(uppers[k](1j * w[tr])).reshape(-1))[:, None]
            lo = db(np.asarray(lowers[k](1j * w[tr])).reshape(-1))[:, None]
            out[f"tracking {k + 1}"] = float(np.max(np.maximum(TF - up, lo - TF)))
    if coupling_max is not None:
        cp = w <= coupling_max_frequency
        for i in range(m):
            for j in range(m):
                if i != j:
                    out[f"coupling {i + 1}{j + 1}"] = float(np.abs(T[cp, :, i, j]).max() - coupling_max)
    if margin is not None:
        for k in range(m):
            L = G[..., k] * effective_plant(P, G, k, [j for j in range(m) if j != k])
            out[f"margin {k + 1}"] = float(np.abs(L / (1 + L)).max() - margin)
    return out
