"""All H2 indices for a batch of designs of one model structure, evaluated at once.

A design optimiser, a Monte Carlo tolerance study or a grid sweep evaluates thousands of designs
of the *same* :class:`~regenopt.model.ModelStructure` that differ only in a few parameter values
(``R_e``, ``M``, ``k2``, ``c_0``, ``q`` ...). :class:`BatchEvaluator` assembles the model once
in CasADi form from THE model builder (:func:`regenopt.model.assemble`) with the varying values
as symbols, writes the stationary covariance as an expression of them, exploiting the
block-triangular structure of the model instead of one dense Kronecker system, substitutes it
into THE index formulas (:func:`regenopt.h2.indices_from_covariance`, CasADi backend) and
evaluates the resulting expression graph for all designs at once.

Notes
-----
With the states ordered as the builder orders them, the model is block lower triangular::

    A = [[A11, 0  ],     x = [x1; x2],  x1 = road (if ω0 > 0), vehicle, current (n1 <= 6)
         [A21, A22]]                    x2 = comfort filter states (n2 = 8 or 3, A22 constant)

and the stationary covariance X = [[X11, X21ᵀ], [X21, X22]] of A X + X Aᵀ + q B Bᵀ = 0 follows
block by block:

1. vehicle block, A11 X11 + X11 A11ᵀ + q B1 B1ᵀ = 0: the n1 (n1 + 1)/2 unknowns of the
   symmetric X11 (at most 21) from one sparse linear system (the symmetric vectorisation of
   the Lyapunov operator);
2. cross block, A22 X21 + X21 A11ᵀ + R = 0, R = A21 X11 + q B2 B1ᵀ: with the constant
   eigendecomposition A22 = V Λ V⁻¹ and X21 = V Y, row i of Y solves
   (λ_i I + A11) Y_iᵀ = -(V⁻¹ R)_iᵀ, one n1 x n1 complex system per filter pole (one per
   conjugate pair; in real form). The builder drives the filter by the body acceleration
   a = c_a x1 + d_a w only, so A21 = b_f c_a and B2 = b_f d_a (checked on the expression
   graph); then R = b_f hᵀ with h = X11 c_aᵀ + q d_a B1, each pole needs one solve
   (λ_i I + A11) z_i = h with a real right-hand side, and the filter block needs only
   g = X21 c_aᵀ = Σ_i Re(u_i c_a z_i) (u_i constant), X21 itself only if an index reads it;
3. filter block, A22 X22 + X22 A22ᵀ + Q22 = 0 with Q22 = A21 X21ᵀ + X21 A21ᵀ + q B2 B2ᵀ
   (= b_f gᵀ + g b_fᵀ + q d_a² b_f b_fᵀ):
   X22 = V Z Vᵀ with Z_ij = -(V⁻¹ Q22 V⁻ᵀ)_ij / (λ_i + λ_j), elementwise; a constant
   linear map of Q22, applied to the few vectors Q22 is made of.

The linear systems of steps 1 and 2 are solved symbolically, by sparse Gaussian elimination in
an order fixed once (threshold Markowitz pivoting at the representative design given to the
evaluator), so the graph from parameters to indices has a few thousand scalar operations. It
is evaluated for N designs by :class:`_Replay`: one numpy operation over the N designs per
instruction of the CasADi function, the same operations in the same order as CasADi's own
virtual machine, without its per-number conversions between numpy and CasADi (measured here:
0.1 s for the 6e5 numbers of 10 000 covariances, more than the whole batch evaluation).
Every design's vehicle block (X11 and P below) and cross block (the shifted solves) are then
checked by their residuals; a design with a relative residual above
:attr:`BatchEvaluator.RESIDUAL_TOLERANCE` (a poor pivot far from the representative design)
is recomputed by the robust path: numeric blocks with Gaussian
elimination with partial pivoting per design, vectorised over the designs (:func:`_solve`),
and the index graph of X.

Stability (the full A is Hurwitz iff A11 is, A22 being a fixed stable filter) is decided by
Lyapunov's theorem, at the cost of one more right-hand side in step 1: A11 is Hurwitz iff the
solution P of A11 P + P A11ᵀ + I = 0 exists and is positive definite (tested by a vectorised
LDLᵀ factorisation). Unstable designs get ``stable = False`` and ``inf`` indices, with a
:class:`RuntimeWarning`. Near the stability margin this test and the eigenvalue test of
:func:`regenopt.h2.covariance` (margin 1e-12 relative) may disagree.

The indices are :func:`regenopt.h2.indices_from_covariance` itself, evaluated on the CasADi
expression of X, so the quadratic forms (through the model's C rows) and the power formulas
are the library's, not a copy. One consequence: CasADi has no ``erfc``, so that path computes
the lift-off probability as 1 - erf(...), accurate to about 1e-16 *absolutely* (a probability
below ~1e-16 comes out as 0 where :func:`regenopt.h2.evaluate` gives the tiny value).

Not supported: structures whose indices have white-noise feed-through (tyre damping c1 > 0
together with an inerter J > 0); :class:`~regenopt.errors.ModelError` says so.

Examples
--------
>>> import numpy as np
>>> import regenopt as ro
>>> from regenopt.batch import batch_evaluate
>>> car = ro.get_vehicle("zuo2013-midsize")
>>> tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
>>> road = ro.Road.iso8608_class("C")
>>> structure = ro.model_structure(car, tr, road, "iso2631")
>>> values = ro.model_parameters(car, tr, road, ro.mph(60))
>>> res = batch_evaluate(structure, values, {"R_e": np.array([2.0, 5.0, 20.0])})
>>> res.stable.tolist()
[True, True, True]
>>> one = ro.evaluate(car, tr, road, ro.mph(60))
>>> bool(np.isclose(res.indices["power_electrical_W"][1], one.power_electrical_W, rtol=1e-9))
True
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.sparse

from .errors import ModelError, ParameterError
from .h2 import INDEX_UNITS, indices_from_covariance
from .model import ModelStructure, Suspension, assemble, model_parameters, model_structure
from .params import QuarterCar
from .road import Road
from .weighting import comfort_filter

__all__ = ["BatchResult", "BatchEvaluator", "batch_evaluate", "batch_evaluate_objects"]

_FILTER_PREFIX = "comfort_filter_"


@dataclass(frozen=True)
class BatchResult:
    """Indices of N designs of one model structure (per corner, SI units).

    Attributes
    ----------
    designs : dict of str to numpy.ndarray
        The varying parameter values, each of shape (N,), keyed by the model's parameter names
        (``R_e`` [Ohm], ``M`` [rad/m], ``k2`` [N/m], ``c_0`` [N s/m], ``q`` [m^2/s] ...).
    indices : dict of str to numpy.ndarray
        Every index :func:`regenopt.h2.indices_from_covariance` gives for this structure, keyed
        as in :data:`regenopt.h2.INDEX_UNITS`, each of shape (N,); ``inf`` for unstable designs.
    stable : numpy.ndarray of bool
        Shape (N,): whether design j is asymptotically stable.
    structure : ModelStructure
        The structure all designs share.
    fixed : dict of str to float
        The parameter values common to all designs.

    Notes
    -----
    All arrays are read-only.
    """

    designs: Mapping[str, np.ndarray]
    indices: Mapping[str, np.ndarray]
    stable: np.ndarray
    structure: ModelStructure
    fixed: Mapping[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.stable.shape[0])

    @property
    def units(self) -> dict[str, str]:
        """Unit of each index in :attr:`indices`."""
        return {k: INDEX_UNITS[k] for k in self.indices}

    def index(self, name: str) -> np.ndarray:
        """Values of index ``name`` for all designs, shape (N,)."""
        try:
            return self.indices[name]
        except KeyError:
            raise ParameterError(
                f"index {name!r} is not in this result; indices: {', '.join(self.indices)}"
            ) from None

    def design(self, j: int) -> dict[str, float]:
        """Parameter values and indices of design ``j`` as a plain dictionary."""
        row = {k: float(v[j]) for k, v in self.designs.items()}
        row.update({k: float(v[j]) for k, v in self.indices.items()})
        row["stable"] = bool(self.stable[j])
        return row


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _sparse_solve(L: list[list[Any]], L0: np.ndarray, rhs: list[list[Any]]) -> list[list[Any]]:
    """Solve L x = rhs symbolically (CasADi SX scalars) by sparse Gaussian elimination.

    The elimination order is fixed once, by threshold Markowitz pivoting on the sparsity of
    ``L`` and the magnitudes of a representative numeric matrix ``L0`` (a pivot must be at least
    0.1 of the largest entry of its column in ``L0``; among those the least fill is chosen).
    Only structurally nonzero entries are operated on, so the expression graph stays small.
    A design far from the representative can meet a poor pivot: callers check the residual.

    Parameters
    ----------
    L : list of list of casadi.SX
        Square matrix, (m, m) scalars.
    L0 : numpy.ndarray
        Numeric values of L at a representative design, (m, m).
    rhs : list of list of casadi.SX
        Right-hand sides, (m, r) scalars.

    Returns
    -------
    list of list of casadi.SX
        The solution, (m, r) scalars.
    """
    m = len(L)
    L = [row[:] for row in L]
    rhs = [row[:] for row in rhs]
    L0 = np.array(L0, dtype=float)
    rows, cols = list(range(m)), list(range(m))
    nonzero = np.array([[not L[i][j].is_zero() for j in range(m)] for i in range(m)])
    order = []
    for _ in range(m):
        sub = nonzero[np.ix_(rows, cols)]
        mag = np.abs(L0[np.ix_(rows, cols)])
        colmax = mag.max(axis=0)
        fill = np.outer(sub.sum(axis=1) - 1, sub.sum(axis=0) - 1)
        allowed = sub & (mag >= 0.1 * colmax)
        if not allowed.any():
            raise ModelError("batch evaluation: structurally singular linear system")
        rel = np.where(colmax > 0, mag / np.where(colmax > 0, colmax, 1.0), 0.0)
        # least fill first, then the largest pivot relative to its column
        key = np.where(allowed, fill - rel / 2.0, np.inf)
        r_best, c_best = np.unravel_index(int(np.argmin(key)), key.shape)
        pi, pj = rows[r_best], cols[c_best]
        rows.remove(pi)
        cols.remove(pj)
        order.append((pi, pj))
        for i in rows:
            if not nonzero[i, pj]:
                continue
            f = L[i][pj] / L[pi][pj]
            f0 = L0[i, pj] / L0[pi, pj] if L0[pi, pj] != 0 else 0.0
            for c in cols:
                if nonzero[pi, c]:
                    L[i][c] = L[i][c] - f * L[pi][c]
                    L0[i, c] -= f0 * L0[pi, c]
                    nonzero[i, c] = True
            rhs[i] = [a - f * b for a, b in zip(rhs[i], rhs[pi])]
            nonzero[i, pj] = False
    x: list[Any] = [None] * m
    for pi, pj in reversed(order):
        acc = rhs[pi]
        for c in range(m):
            if c != pj and x[c] is not None and nonzero[pi, c]:
                acc = [a - L[pi][c] * b for a, b in zip(acc, x[c])]
        x[pj] = [a / L[pi][pj] for a in acc]
    return x


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve M x = b for a batch: M (m, m, K), b (m, r, K) -> x (m, r, K).

    Gaussian elimination with partial pivoting, vectorised over the last axis (numpy's batched
    ``solve`` costs a LAPACK call per small matrix, which dominates for m <= 21). A singular
    matrix gives non-finite entries of x, not an error.
    """
    M = np.array(M)
    b = np.array(b)
    m = M.shape[0]
    cols = np.arange(M.shape[-1])
    for k in range(m):
        if k < m - 1:
            piv = k + np.argmax(np.abs(M[k:, k, :]), axis=0)
            move = piv != k
            if move.any():
                j = cols[move]
                pj = piv[move]
                top_m = M[k][:, j].copy()
                top_b = b[k][:, j].copy()
                M[k][:, j] = M[pj, :, j].T
                b[k][:, j] = b[pj, :, j].T
                M[pj, :, j] = top_m.T
                b[pj, :, j] = top_b.T
        lower = M[k + 1:, k, :] / M[k, k, :]
        M[k + 1:, k + 1:, :] -= lower[:, None, :] * M[k, None, k + 1:, :]
        b[k + 1:] -= lower[:, None, :] * b[k, None]
    x = np.empty_like(b)
    for k in range(m - 1, -1, -1):
        acc = b[k] - np.einsum("jk,jrk->rk", M[k, k + 1:], x[k + 1:])
        x[k] = acc / M[k, k]
    return x


def _op_tables() -> tuple[dict[int, Any], dict[int, Any]]:
    """numpy ufuncs (output array as last positional argument) for the CasADi SX operations."""
    import casadi as ca
    import scipy.special

    def assign(x: Any, out: np.ndarray) -> np.ndarray:
        np.copyto(out, x)
        return out

    def twice(x: Any, out: np.ndarray) -> np.ndarray:
        return np.multiply(x, 2.0, out)

    def inverse(x: Any, out: np.ndarray) -> np.ndarray:
        return np.divide(1.0, x, out)

    def if_else_zero(c: Any, x: Any, out: np.ndarray) -> np.ndarray:
        np.copyto(out, np.where(np.asarray(c) != 0, x, 0.0))
        return out

    unary = {
        ca.OP_ASSIGN: assign, ca.OP_NEG: np.negative, ca.OP_SQRT: np.sqrt,
        ca.OP_SQ: np.square, ca.OP_TWICE: twice, ca.OP_INV: inverse,
        ca.OP_EXP: np.exp, ca.OP_LOG: np.log, ca.OP_FABS: np.abs, ca.OP_SIGN: np.sign,
        ca.OP_ERF: scipy.special.erf, ca.OP_SIN: np.sin, ca.OP_COS: np.cos, ca.OP_TAN: np.tan,
        ca.OP_TANH: np.tanh, ca.OP_EXPM1: np.expm1, ca.OP_LOG1P: np.log1p,
    }
    binary = {
        ca.OP_ADD: np.add, ca.OP_SUB: np.subtract, ca.OP_MUL: np.multiply,
        ca.OP_DIV: np.divide, ca.OP_POW: np.power, ca.OP_CONSTPOW: np.power,
        ca.OP_FMIN: np.minimum, ca.OP_FMAX: np.maximum, ca.OP_ATAN2: np.arctan2,
        ca.OP_HYPOT: np.hypot, ca.OP_COPYSIGN: np.copysign, ca.OP_IF_ELSE_ZERO: if_else_zero,
    }
    return unary, binary


class _Replay:
    """A CasADi SX function evaluated for N points at once, one numpy operation per instruction.

    CasADi's own ``map`` runs its virtual machine once per point and converts every number
    between numpy and CasADi; replaying the instruction list on arrays of N values evaluates
    exactly the same expression graph (same operations, same order) at numpy speed.

    Parameters
    ----------
    function : casadi.Function
        An SX function with dense column-vector inputs and outputs.

    Raises
    ------
    ModelError
        If the function uses an operation this replay does not implement.
    """

    def __init__(self, function: Any) -> None:
        import casadi as ca

        unary, binary = _op_tables()
        self.n_out = [function.nnz_out(i) for i in range(function.n_out())]
        self.size_w = function.sz_w()
        program = []
        for k in range(function.n_instructions()):
            op = function.instruction_id(k)
            args = function.instruction_input(k)
            res = function.instruction_output(k)
            if op == ca.OP_INPUT:
                program.append(("in", res[0], args[0], args[1]))
            elif op == ca.OP_OUTPUT:
                program.append(("out", args[0], res[0], res[1]))
            elif op == ca.OP_CONST:
                program.append(("const", res[0], float(function.instruction_constant(k)), None))
            elif op in unary:
                program.append(("un", res[0], unary[op], args[0]))
            elif op in binary:
                program.append(("bin", res[0], binary[op], tuple(args)))
            else:
                raise ModelError(f"batch evaluation cannot replay CasADi operation {op} of "
                                 f"{function.name()!r}")
        self.program = program

    #: Points evaluated per pass (bounds the memory of the work arrays).
    CHUNK = 16384

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        """Evaluate for N points: ``inputs[i]`` has shape (nnz_in(i), N)."""
        N = inputs[0].shape[-1]
        outs = [np.zeros((n, N)) for n in self.n_out]
        size = min(N, self.CHUNK)
        bufs = [np.empty(size) for _ in range(max(self.size_w, 1))]
        for start in range(0, N, size):
            stop = min(start + size, N)
            if stop - start != size:
                bufs = [np.empty(stop - start) for _ in bufs]
            chunk = [x[:, start:stop] for x in inputs]
            work: list[Any] = [0.0] * len(bufs)
            for kind, a, b, c in self.program:
                if kind == "bin":
                    work[a] = b(work[c[0]], work[c[1]], bufs[a])
                elif kind == "un":
                    work[a] = b(work[c], bufs[a])
                elif kind == "in":
                    work[a] = chunk[b][c]
                elif kind == "const":
                    work[a] = b
                else:
                    outs[b][c, start:stop] = work[a]
        return outs


def _positive_definite(P: np.ndarray) -> np.ndarray:
    """Whether each symmetric P[:, :, j] (n, n, N) is positive definite (LDLᵀ pivots > 0)."""
    n = P.shape[0]
    L = np.zeros_like(P)
    d = np.zeros((n, P.shape[-1]))
    ok = np.all(np.isfinite(P), axis=(0, 1))
    for k in range(n):
        d[k] = P[k, k] - np.sum(L[k, :k] ** 2 * d[:k], axis=0)
        ok &= d[k] > 0
        dk = np.where(d[k] > 0, d[k], 1.0)
        for i in range(k + 1, n):
            L[i, k] = (P[i, k] - np.sum(L[i, :k] * L[k, :k] * d[:k], axis=0)) / dk
    return ok


def _design_arrays(designs: Mapping[str, Any], varying: Sequence[str]) -> dict[str, np.ndarray]:
    """The design values as validated 1-D float arrays of equal length, keyed as ``varying``."""
    unknown = [k for k in designs if k not in varying]
    if unknown:
        raise ParameterError(
            f"unknown design parameter {unknown[0]!r}; this evaluator varies: "
            f"{', '.join(varying)}")
    missing = [k for k in varying if k not in designs]
    if missing:
        raise ParameterError(f"designs has no values for {', '.join(missing)}")
    arrays: dict[str, np.ndarray] = {}
    for name in varying:
        a = np.asarray(designs[name], dtype=float)
        if a.ndim != 1 or a.size == 0:
            raise ParameterError(
                f"design values of {name} must be a non-empty 1-D array; got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = int(np.flatnonzero(~np.isfinite(a))[0])
            raise ParameterError(f"design values of {name} must be finite; got {float(a[bad])!r} "
                                 f"at design {bad}")
        arrays[name] = a
    lengths = {k: v.size for k, v in arrays.items()}
    if len(set(lengths.values())) != 1:
        raise ParameterError(
            "design arrays must have equal lengths; got "
            + ", ".join(f"{k}: {v}" for k, v in lengths.items()))
    return arrays


def _rank_one_input(system: Any, A21: Any, B2: Any, n1: int) -> tuple[Any, Any, Any] | None:
    """(b_f, c_a, d_a) if the filter block is driven by the body acceleration only.

    True for the builder's comfort weighting (A21 = b_f c_a, B2 = b_f d_a with c_a, d_a the
    body-acceleration row of C and D); checked entry by entry on the expression graph, None if
    it does not hold.
    """
    import casadi as ca

    k = system.output_index("body_acceleration")
    c_a = system.C[k, :n1]
    d_a = system.D[k, 0]
    b_f = np.asarray(comfort_filter(system.structure.weighting).B, dtype=float)[:, 0]

    def same(entry: Any, coef: float, value: Any) -> bool:
        if coef == 0.0 or value.is_zero():
            return bool(entry.is_zero())
        return bool(ca.is_equal(entry, coef * value, 2))

    for r in range(len(b_f)):
        if not same(B2[r], b_f[r], d_a):
            return None
        for c in range(n1):
            if not same(A21[r, c], b_f[r], c_a[c]):
                return None
    return b_f, c_a, d_a


class BatchEvaluator:
    """Evaluates every index for batches of designs of one model structure.

    Built once (the CasADi expression graph from parameters to indices, the filter's
    eigendecomposition, the elimination orders), then called with arrays of the varying
    parameter values.

    Parameters
    ----------
    structure : ModelStructure
        The structure all designs share (:func:`regenopt.model.model_structure`).
    values : mapping of str to float
        Values of every parameter the structure needs (:func:`regenopt.model.model_parameters`)
        in SI units. Those named in ``varying`` are replaced per design; their values here
        make the representative design that fixes the elimination order (any stable design;
        the result does not depend on it beyond round-off).
    varying : sequence of str
        Names of the parameters that vary across designs, from
        ``structure.parameter_names()`` (e.g. ``("R_e", "M", "k2")``).

    Raises
    ------
    ParameterError
        For an empty or unknown ``varying`` name, or a missing or non-finite value.
    ModelError
        If the structure is not block triangular as expected, or has white-noise feed-through
        into an index (tyre damping with an inerter).

    See Also
    --------
    batch_evaluate : build and call in one go.

    Notes
    -----
    Fast path: the three blocks of the covariance (module Notes) are written as CasADi SX
    expressions of the design parameters, the linear systems solved by a sparse elimination
    in a fixed order (:func:`_sparse_solve`), X substituted into
    :func:`regenopt.h2.indices_from_covariance`, and the resulting graph replayed for all
    designs at once (:class:`_Replay`). Every design's vehicle and cross blocks are then
    checked by their residuals; a design whose relative residual exceeds 1e-10 (a poor pivot
    far from the representative design) is recomputed by the robust path, Gaussian
    elimination with partial pivoting per design (:func:`_solve`), vectorised as well.
    """

    #: Relative residual of the vehicle or cross block above which a design is recomputed.
    RESIDUAL_TOLERANCE = 1e-10

    def __init__(self, structure: ModelStructure, values: Mapping[str, float],
                 varying: Sequence[str]) -> None:
        import casadi as ca

        allowed = structure.parameter_names()
        varying = tuple(varying)
        if not varying:
            raise ParameterError(
                f"varying must name at least one parameter; allowed: {', '.join(allowed)}")
        for name in varying:
            if name not in allowed:
                raise ParameterError(
                    f"unknown design parameter {name!r} for this model structure; "
                    f"allowed: {', '.join(allowed)}")
        if len(set(varying)) != len(varying):
            raise ParameterError(f"varying names a parameter twice: {', '.join(varying)}")
        numeric: dict[str, float] = {}
        for name in allowed:
            if name not in values:
                raise ParameterError(f"values has no entry for {name!r} (needed by the model)")
            v = float(values[name])
            if not np.isfinite(v):
                raise ParameterError(f"{name} must be finite; got {v!r}")
            numeric[name] = v
        self.structure = structure
        self.varying = varying
        self.fixed = {k: v for k, v in numeric.items() if k not in varying}

        p = ca.SX.sym("p", len(varying))
        sym_values: dict[str, Any] = dict(self.fixed)
        sym_values.update({name: p[i] for i, name in enumerate(varying)})
        system = assemble(structure, sym_values, backend="casadi")
        states = system.states
        n = len(states)
        filt = [i for i, s in enumerate(states) if s.startswith(_FILTER_PREFIX)]
        n2 = len(filt)
        n1 = n - n2
        if filt != list(range(n1, n)):
            raise ModelError("batch evaluation expects the comfort filter states last")
        A = system.A
        Bw = system.B[:, 0]
        self.n1, self.n2 = n1, n2

        # --- the model's design-dependent entries (structural nonzeros), numeric at p0 -----
        def entries(block: Any) -> tuple[list[tuple[int, int]], Any]:
            where = [(i, j) for i in range(block.shape[0]) for j in range(block.shape[1])
                     if not block[i, j].is_zero()]
            return where, ca.vertcat(*[block[i, j] for i, j in where]) if where else ca.SX(0, 1)

        a11_at, a11 = entries(A[:n1, :n1])
        model_out = [a11, ca.densify(Bw[:n1]), ca.densify(ca.SX(system.q))]
        self._a11_at = tuple(np.array(a11_at).T)
        self._a21_at = None
        if n2:
            upper = A[:n1, n1:]
            if not all(upper[i, j].is_zero() for i in range(n1) for j in range(n2)):
                raise ModelError("batch evaluation expects no coupling from the comfort filter "
                                 "back into the vehicle (block-triangular A)")
            if not A[n1:, n1:].is_constant():
                raise ModelError("batch evaluation expects a constant comfort filter block")
            A22 = np.array(ca.evalf(A[n1:, n1:]), dtype=float)
            lam, V = np.linalg.eig(A22)
            if not np.all(lam.real < 0):
                raise ModelError("the comfort filter is not asymptotically stable")
            # conjugate eigenpairs give conjugate rows of the cross block: solve one of each
            # pair and weight it by 2 (dgeev returns exactly conjugate eigenvectors)
            reps, weights = [], []
            for i, li in enumerate(lam):
                if li.imag < 0:
                    continue
                if li.imag > 0 and not any(
                        lj == np.conj(li) and np.array_equal(V[:, j], np.conj(V[:, i]))
                        for j, lj in enumerate(lam)):
                    reps, weights = list(range(n2)), [1.0] * n2
                    break
                reps.append(i)
                weights.append(2.0 if li.imag > 0 else 1.0)
            self._A22, self._lam, self._V = A22, lam, V
            self._Vinv = np.linalg.inv(V)
            self._reps = np.array(reps)
            self._rep_V = V[:, reps] * np.array(weights)
            a21_at, a21 = entries(A[n1:, :n1])
            self._a21_at = tuple(np.array(a21_at).T) if a21_at else None
            model_out += [a21, ca.densify(Bw[n1:])]
        model = ca.Function("batch_model", [p], model_out)
        self._model = _Replay(model)
        p0 = np.array([[numeric[k]] for k in varying])
        out0 = self._model(p0)

        # --- robust path: indices of X (used entries only), pivoted numeric solves ---------
        Xs = ca.SX.sym("X", n, n)
        try:
            idx = indices_from_covariance(system, Xs, backend="casadi")
        except ModelError as exc:
            raise ModelError(f"batch evaluation is not available for this structure: {exc}; "
                             "use regenopt.h2.evaluate per design") from None
        self.index_names = tuple(idx)
        expr = ca.vertcat(*idx.values())
        used = sorted(set(ca.jacobian(expr, ca.vec(Xs)).sparsity().get_col()))
        self._x_at = (np.array([c % n for c in used]), np.array([c // n for c in used]))
        self._indices = _Replay(ca.Function("batch_indices", [p, ca.vec(Xs)[used]], [expr]))

        pairs = [(i, j) for i in range(n1) for j in range(i, n1)]
        ne = len(pairs)
        number = np.empty((n1, n1), dtype=int)
        for e, (i, j) in enumerate(pairs):
            number[i, j] = number[j, i] = e
        column = {at: c for c, at in enumerate(a11_at)}
        rows, cols = [], []
        for e, (k, l) in enumerate(pairs):
            for m in range(n1):
                if (k, m) in column:  # A[k, m] X[m, l]
                    rows.append(e * ne + number[m, l])
                    cols.append(column[k, m])
                if (l, m) in column:  # X[k, m] A[l, m]
                    rows.append(e * ne + number[k, m])
                    cols.append(column[l, m])
        self._lyap = scipy.sparse.csr_matrix(
            (np.ones(len(rows)), (rows, cols)), shape=(ne * ne, len(a11_at)))
        self._pairs = np.array(pairs)
        self._number = number

        # --- fast path: the whole chain p -> X -> indices as one SX graph --------------------
        op0 = (self._lyap @ out0[0]).reshape(ne, ne)
        A11s = A[:n1, :n1]
        q = system.q
        op = [[ca.SX(0) for _ in range(ne)] for _ in range(ne)]
        coo = self._lyap.tocoo()
        for r, c, times in zip(coo.row, coo.col, coo.data):
            e, u = divmod(int(r), ne)
            k, m = a11_at[int(c)]
            op[e][u] = op[e][u] + float(times) * A11s[k, m]
        rhs = [[-q * Bw[k] * Bw[l], ca.SX(-1.0 if k == l else 0.0)] for k, l in pairs]
        sol = _sparse_solve(op, op0, rhs)
        X11 = ca.SX(n1, n1)
        P11 = ca.SX(n1, n1)
        for i in range(n1):
            for j in range(n1):
                X11[i, j] = sol[number[i, j]][0]
                P11[i, j] = sol[number[i, j]][1]
        X = ca.SX(n, n)
        X[:n1, :n1] = X11
        fast_out = [ca.vertcat(*[P11[i, j] for i, j in pairs]),
                    ca.vertcat(*[X11[i, j] for i, j in pairs])]
        if n2:
            A21 = A[n1:, :n1]
            B1, B2 = Bw[:n1], Bw[n1:]
            A11_0 = np.zeros((n1, n1))
            A11_0[self._a11_at] = out0[0][:, 0]
            # the constant linear map Q22 -> X22 of the filter block, X22 = K(Q22)
            K = np.real(np.einsum("ai,bj,ij,ic,jd->abcd", V, V,
                                  -1.0 / (lam[:, None] + lam[None, :]), self._Vinv,
                                  self._Vinv, optimize=True))

            def shifted_solve(i: int, rhs_re: Any, rhs_im: Any) -> tuple[Any, Any]:
                """(λ_i I + A11)⁻¹ (rhs_re + j rhs_im), real form when λ_i is complex."""
                a, b = lam[i].real, lam[i].imag
                shifted = [[A11s[r, c] + (a if r == c else 0.0) for c in range(n1)]
                           for r in range(n1)]
                if b == 0.0:
                    y = _sparse_solve(shifted, A11_0 + a * np.eye(n1),
                                      [[rhs_re[r]] for r in range(n1)])
                    return ca.vertcat(*[v[0] for v in y]), ca.SX.zeros(n1, 1)
                Msx = [[ca.SX(0) for _ in range(2 * n1)] for _ in range(2 * n1)]
                for r in range(n1):
                    for c in range(n1):
                        Msx[r][c] = Msx[r + n1][c + n1] = shifted[r][c]
                    Msx[r][r + n1] = ca.SX(-b)
                    Msx[r + n1][r] = ca.SX(b)
                M0 = np.block([[A11_0 + a * np.eye(n1), -b * np.eye(n1)],
                               [b * np.eye(n1), A11_0 + a * np.eye(n1)]])
                y = _sparse_solve(Msx, M0, [[rhs_re[r]] for r in range(n1)]
                                  + [[rhs_im[r] if rhs_im is not None else ca.SX(0)]
                                     for r in range(n1)])
                return (ca.vertcat(*[v[0] for v in y[:n1]]),
                        ca.vertcat(*[v[0] for v in y[n1:]]))

            X21 = ca.SX(n2, n1)
            factor = _rank_one_input(system, A21, B2, n1)
            if factor is not None:
                # the filter is driven by one signal a = c_a x1 + d_a w: A21 = b_f c_a and
                # B2 = b_f d_a, so R = b_f hᵀ with h = X11 c_aᵀ + q d_a B1 (one real
                # right-hand side per filter pole) and
                # Q22 = b_f gᵀ + g b_fᵀ + q d_a² b_f b_fᵀ with g = X21 c_aᵀ
                b_f, c_a, d_a = factor
                h = ca.mtimes(X11, c_a.T) + q * d_a * B1
                beta = self._Vinv @ b_f
                # X21 itself is needed only if an index reads it (a filter with a direct
                # term); Q22 needs g = X21 c_aᵀ = Σ_i Re(u_i c_a z_i) only
                need_x21 = any((r < n1) != (c < n1) for r, c in zip(*self._x_at))
                g = ca.SX.zeros(n2, 1)
                shift_res, shift_sol = [], []
                for i, wV in zip(self._reps, self._rep_V.T):
                    z_re, z_im = shifted_solve(int(i), h, None)
                    u = -beta[i] * wV
                    t_re, t_im = ca.mtimes(c_a, z_re), ca.mtimes(c_a, z_im)
                    g = g + ca.DM(u.real) * t_re - ca.DM(u.imag) * t_im
                    if need_x21:
                        X21 = X21 + ca.mtimes(ca.DM(u.real), z_re.T) - ca.mtimes(
                            ca.DM(u.imag), z_im.T)
                    a, b = lam[i].real, lam[i].imag
                    shift_res += [ca.mtimes(A11s, z_re) + a * z_re - b * z_im - h,
                                  ca.mtimes(A11s, z_im) + a * z_im + b * z_re]
                    shift_sol += [z_re, z_im]
                G = np.einsum("abck,c->abk", K, b_f) + np.einsum("abkd,d->abk", K, b_f)
                kappa = np.einsum("abcd,c,d->ab", K, b_f, b_f)
                for a in range(n2):
                    for b in range(a, n2):
                        X[n1 + a, n1 + b] = X[n1 + b, n1 + a] = (
                            ca.mtimes(ca.DM(G[a, b]).T, g) + q * d_a * d_a * kappa[a, b])
            else:
                R = ca.mtimes(A21, X11) + q * ca.mtimes(B2, B1.T)
                for i, wV in zip(self._reps, self._rep_V.T):
                    s = -self._Vinv[i]  # S = -V⁻¹ R, row i
                    y_re, y_im = shifted_solve(int(i), ca.mtimes(ca.DM(s.real).T, R).T,
                                               ca.mtimes(ca.DM(s.imag).T, R).T)
                    X21 = X21 + ca.mtimes(ca.DM(wV.real), y_re.T) - ca.mtimes(ca.DM(wV.imag),
                                                                              y_im.T)
                Q22 = ca.mtimes(A21, X21.T)
                Q22 = Q22 + Q22.T + q * ca.mtimes(B2, B2.T)
                q_at = [(c, d) for c in range(n2) for d in range(c, n2)
                        if not Q22[c, d].is_zero()]
                for a in range(n2):
                    for b in range(a, n2):
                        # X22[a, b] over the nonzero Q22[c, d], c <= d (Q22 symmetric)
                        terms = [(K[a, b, c, d] + (K[a, b, d, c] if c != d else 0.0))
                                 * Q22[c, d] for c, d in q_at]
                        X[n1 + a, n1 + b] = X[n1 + b, n1 + a] = (
                            ca.sum1(ca.vertcat(*terms)) if terms else 0.0)
            X[n1:, :n1] = X21
            X[:n1, n1:] = X21.T
            if factor is not None:
                # residuals of the shifted solves (λ_i I + A11) z_i = h
                self._cross_check = "shifted"
                self._lam_peak = float(np.max(np.abs(lam)))
                fast_out += [ca.vertcat(*shift_res), ca.vertcat(*shift_sol), h]
            else:
                # residual of the cross block's Sylvester equation
                self._cross_check = "sylvester"
                cross = ca.mtimes(ca.DM(self._A22), X21) + ca.mtimes(X21, A11s.T) + R
                fast_out += [ca.vec(cross), ca.vec(X21), ca.vec(R)]
        # residuals of the vehicle block (X11 and the stability certificate P)
        res_x = [sum((op[e][u] * sol[u][0] for u in range(ne) if not op[e][u].is_zero()),
                     ca.SX(0)) - rhs[e][0] for e in range(ne)]
        res_p = [sum((op[e][u] * sol[u][1] for u in range(ne) if not op[e][u].is_zero()),
                     ca.SX(0)) - rhs[e][1] for e in range(ne)]
        fast_out += [ca.vertcat(*res_x), ca.vertcat(*res_p)]
        fast_idx = indices_from_covariance(system, X, backend="casadi")
        fast = ca.Function("batch_fast", [p], model_out + fast_out
                           + [ca.vertcat(*fast_idx.values())])
        self._fast = _Replay(fast)
        self._n_model = len(model_out)

    def _check(self, out: list[np.ndarray],
               fast: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Stability flags of the fast path, and the designs to recompute (large residual).

        A residual is measured against the size of the terms of its equation,
        max|A| max|X| + max|right-hand side| (per design).
        """
        def peak(a: np.ndarray) -> np.ndarray:
            return np.max(np.abs(a), axis=0)

        P, X11 = fast[0], fast[1]
        res_x, res_p = fast[-2], fast[-1]
        a11 = peak(out[0])
        stable = _positive_definite(P[self._number])
        worst = np.maximum(peak(res_x) / (2 * a11 * peak(X11) + out[2][0] * peak(out[1]) ** 2),
                           peak(res_p) / (2 * a11 * peak(P) + 1.0))
        if self.n2 and self._cross_check == "shifted":
            res, z, h = fast[2], fast[3], fast[4]
            worst = np.maximum(worst, peak(res) / ((self._lam_peak + a11) * peak(z) + peak(h)))
        elif self.n2:
            cross, X21, R = fast[2], fast[3], fast[4]
            scale = (np.max(np.abs(self._A22)) + a11) * peak(X21) + peak(R)
            worst = np.maximum(worst, peak(cross) / scale)
        redo = ~(worst <= self.RESIDUAL_TOLERANCE)
        return stable & ~redo, redo

    def _covariance(self, out: list[np.ndarray], N: int) -> tuple[np.ndarray, np.ndarray]:
        """State covariances X (n, n, N) block by block, and the stability flags (N,)."""
        n1, n2 = self.n1, self.n2
        A11 = np.zeros((n1, n1, N))
        A11[self._a11_at] = out[0]
        B1 = out[1]
        q = out[2][0]
        ne = len(self._pairs)
        op = (self._lyap @ out[0]).reshape(ne, ne, N)
        k_idx, l_idx = self._pairs[:, 0], self._pairs[:, 1]
        rhs = np.empty((ne, 2, N))
        rhs[:, 0] = -q * B1[k_idx] * B1[l_idx]
        rhs[:, 1] = -(k_idx == l_idx).astype(float)[:, None]
        sol = _solve(op, rhs)
        X11 = sol[self._number, 0]
        stable = _positive_definite(sol[self._number, 1]) & np.all(np.isfinite(X11), axis=(0, 1))
        X11[:, :, ~stable] = 0.0
        X = np.empty((n1 + n2, n1 + n2, N))
        X[:n1, :n1] = X11
        if not n2:
            return X, stable
        A21 = np.zeros((n2, n1, N))
        if self._a21_at is not None:
            A21[self._a21_at] = out[3]
        B2 = out[4]
        A11[:, :, ~stable] = -np.eye(n1)[:, :, None]  # keeps the cross solves regular
        lam, V, Vinv, reps = self._lam, self._V, self._Vinv, self._reps
        # cross block: (λ_i I + A11) Y_iᵀ = S_iᵀ with S = -V⁻¹ (A21 X11 + q B2 B1ᵀ)
        R = np.einsum("ikN,kjN->ijN", A21, X11) + q * B2[:, None] * B1[None, :]
        S = -(Vinv[reps] @ R.reshape(n2, n1 * N)).reshape(len(reps), n1, N)
        M = A11[:, :, None, :] + lam[reps][None, None, :, None] * np.eye(n1)[:, :, None, None]
        Y = _solve(M.reshape(n1, n1, -1), np.transpose(S, (1, 0, 2)).reshape(n1, 1, -1))
        Y = np.transpose(Y.reshape(n1, len(reps), N), (1, 0, 2))
        X21 = (self._rep_V @ Y.reshape(len(reps), n1 * N)).real.reshape(n2, n1, N)
        # filter block: X22 = V Z Vᵀ, Z_ij = -(V⁻¹ Q22 V⁻ᵀ)_ij / (λ_i + λ_j)
        AX = np.einsum("ikN,jkN->ijN", A21, X21)
        Q22 = AX + np.transpose(AX, (1, 0, 2)) + q * B2[:, None] * B2[None, :]
        G = (Vinv @ Q22.reshape(n2, n2 * N)).reshape(n2, n2, N)
        G = np.einsum("aiN,bi->abN", G, Vinv)
        Z = G / -(lam[:, None] + lam[None, :])[:, :, None]
        X22 = (V @ Z.reshape(n2, n2 * N)).reshape(n2, n2, N)
        X22 = np.einsum("aiN,bi->abN", X22, V).real
        X[n1:, :n1] = X21
        X[:n1, n1:] = np.transpose(X21, (1, 0, 2))
        X[n1:, n1:] = 0.5 * (X22 + np.transpose(X22, (1, 0, 2)))
        stable &= np.all(np.isfinite(X), axis=(0, 1))
        return X, stable

    def __call__(self, designs: Mapping[str, Any]) -> BatchResult:
        """Evaluate all indices for the designs.

        Parameters
        ----------
        designs : mapping of str to array_like
            One 1-D array of N values per name in :attr:`varying` [SI units].

        Returns
        -------
        BatchResult

        Raises
        ------
        ParameterError
            For a missing or unknown name, arrays of different lengths or dimensions, or
            non-finite values (also in the assembled model, e.g. a zero mass).
        ModelError
            If an index of a stable design comes out NaN (e.g. an efficiency 0/0).
        """
        arrays = _design_arrays(designs, self.varying)
        N = next(iter(arrays.values())).size
        P = np.vstack([arrays[k] for k in self.varying])
        with np.errstate(all="ignore"):
            outs = self._fast(P)
        out = outs[:self._n_model]
        finite = np.all(np.isfinite(np.vstack(out)), axis=0)
        if not finite.all():
            j = int(np.flatnonzero(~finite)[0])
            desc = ", ".join(f"{k}={arrays[k][j]:g}" for k in self.varying)
            raise ParameterError(f"design {j} ({desc}) gives a non-finite model (a zero mass, "
                                 "inductance or resistance?)")
        values = outs[-1]
        with np.errstate(all="ignore"):
            stable, redo = self._check(out, outs[self._n_model:-1])
            if redo.any():
                sub = [o[:, redo] for o in out]
                X, stable_r = self._covariance(sub, int(redo.sum()))
                X[:, :, ~stable_r] = np.eye(self.n1 + self.n2)[:, :, None]
                values[:, redo] = self._indices(P[:, redo], X[self._x_at])[0]
                stable[redo] = stable_r
        values[:, ~stable] = np.inf
        if np.isnan(values).any():
            j = int(np.flatnonzero(np.isnan(values).any(axis=0))[0])
            bad = [k for k, v in zip(self.index_names, values[:, j]) if np.isnan(v)]
            raise ModelError(f"design {j} gives NaN for {', '.join(bad)} (e.g. zero mechanical "
                             "power makes the efficiency 0/0)")
        if not stable.all():
            j = int(np.flatnonzero(~stable)[0])
            desc = ", ".join(f"{k}={arrays[k][j]:g}" for k in self.varying)
            warnings.warn(
                f"{int((~stable).sum())} of {N} designs are not asymptotically stable (first: "
                f"design {j}, {desc}); their indices are inf", RuntimeWarning, stacklevel=2)
        return BatchResult(
            designs={k: _readonly(v) for k, v in arrays.items()},
            indices={k: _readonly(values[i]) for i, k in enumerate(self.index_names)},
            stable=_readonly(stable),
            structure=self.structure,
            fixed=dict(self.fixed),
        )


def batch_evaluate(structure: ModelStructure, values: Mapping[str, float],
                   designs: Mapping[str, Any]) -> BatchResult:
    """Every index for N designs of one structure; the names in ``designs`` vary.

    Parameters
    ----------
    structure : ModelStructure
        The structure all designs share.
    values : mapping of str to float
        Values of every parameter of the structure [SI units]
        (:func:`regenopt.model.model_parameters`); those in ``designs`` are overridden.
    designs : mapping of str to array_like
        Names of the varying parameters, each with a 1-D array of its N values [SI units].

    Returns
    -------
    BatchResult
        Indices of all designs; ``stable`` flags the asymptotically stable ones.

    Raises
    ------
    ParameterError
        For bad names or values (see :class:`BatchEvaluator`, :meth:`BatchEvaluator.__call__`),
        checked before the evaluator is built.

    Notes
    -----
    Building the evaluator takes a few tenths of a second; for repeated batches of the same
    varying parameters keep a :class:`BatchEvaluator` and call it.
    """
    names = tuple(designs)
    allowed = structure.parameter_names()
    unknown = [k for k in names if k not in allowed]
    if unknown or not names:
        BatchEvaluator(structure, values, names)  # raises the error naming the parameter
    _design_arrays(designs, names)  # input errors before the (costlier) build
    return BatchEvaluator(structure, values, names)(designs)


def batch_evaluate_objects(vehicle: QuarterCar, suspension: Suspension, road: Road,
                           speed: float, designs: Mapping[str, Any], *,
                           weighting: str | None = "iso2631") -> BatchResult:
    """:func:`batch_evaluate` with the fixed values taken from parameter objects.

    Parameters
    ----------
    vehicle : QuarterCar
    suspension : ViscousDamper or Transducer
        A transducer must have ``R_e`` set even if ``R_e`` varies.
    road : Road
    speed : float
        Vehicle speed [m/s].
    designs : mapping of str to array_like
        One 1-D array of N values per varying parameter [SI units].
    weighting : {"iso2631", "zuo-nayfeh", None}
        Comfort weighting.

    Returns
    -------
    BatchResult
    """
    structure = model_structure(vehicle, suspension, road, weighting)
    values = model_parameters(vehicle, suspension, road, speed)
    return batch_evaluate(structure, values, designs)
