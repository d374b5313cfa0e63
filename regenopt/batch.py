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

    A = [[A11, 0  ],     x = [x1; x2],  x1 = road (if ω0 > 0), vehicle, current (quarter
         [A21, A22]]     car: n1 <= 6),  x2 = comfort filter states (n2 = 8 or 3, A22 constant)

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
is evaluated for N designs either by a compiled kernel (:mod:`regenopt.compiled`: the
instruction list as C, 8 designs per SIMD operation, compiled once per graph and machine with
the system C compiler and cached) or, where no compiler is found, by :class:`_Replay`: one
numpy operation over the N designs per instruction of the CasADi function. Both perform the
same operations in the same order as CasADi's own virtual machine, without its per-number
conversions between numpy and CasADi (measured here: 0.1 s for the 6e5 numbers of 10 000
covariances, more than the whole batch evaluation); :attr:`BatchResult.metadata` says which
ran. Every design's vehicle block (X11 and P below) and cross block (the shifted solves) are
checked by their residuals, inside the same graph (so the kernel writes a handful of numbers
per design besides the indices); a design with a relative residual above
:attr:`BatchEvaluator.RESIDUAL_TOLERANCE` (a poor pivot far from the representative design)
is recomputed by the robust path: numeric blocks with Gaussian
elimination with partial pivoting per design, vectorised over the designs (:func:`_solve`),
and the index graph of X.

Several or delayed noise inputs (the half car)
----------------------------------------------
The half car has two noise channels, the front and rear road velocities, the rear one the
front one delayed by τ = (a + b)/V, and a comfort filter at the CG and one per named body point
(``driver.comfort_filter_k``), each driven by its own body-point acceleration; x1 holds the
road states, both corners, heave and pitch and the currents (n1 = 8 to 12). The right-hand side
is that of :func:`regenopt.lyapunov.noise_intensity`,
Q = B_f B_fᵀ + B_r B_rᵀ + g B_rᵀ + B_r gᵀ with the delayed vector g = e^{Aτ} B_f, exactly:

* the vehicle part g1 = e^{A11 τ} b1 (A lower block triangular), by the diagonal Padé
  approximant of degree 6 with scaling and squaring (the method of
  :func:`regenopt.lyapunov.expm_casadi`) on the balanced matrix D⁻¹ A11 D (D fixed, from the
  representative design) with as many squarings per design as bring ‖D⁻¹ A11 D τ‖₁ below 0.5,
  enters the graph as an input. Where the kernels are compiled, the vehicle block has at
  most :attr:`BatchEvaluator.DELAY_GRAPH_STATES` states and one noise channel is delayed (the
  half car), g1 is a second compiled kernel of the parameters
  (:func:`regenopt.lyapunov.expm_times_iteration`, a :class:`regenopt.compiled.Iteration`):
  the approximant as a graph (degree 7 below ‖·‖₁ = 0.95, the same four products as degree 6
  below 0.5 and one squaring fewer; the half car's 9 700 instructions), then the squarings in
  a loop of the kernel (2 100 instructions each), as many per SIMD vector of 8 designs as the
  one that needs most of them, at most :attr:`BatchEvaluator.DELAY_SQUARINGS`, the designs
  ordered by their counts in windows of 64 so that a vector's designs need about as many (the
  last :data:`regenopt.lyapunov.VECTOR_SQUARINGS` = 4 squarings on the vector: 16 products
  R (R (... R b1)) instead of 3 squarings and 2 products, 3 175 instructions against
  3 x 2 100 + 553); a design that needs more squarings (or
  gives a non-finite g1 there), the replay and larger vehicle blocks (the full car's 22
  states, where numpy's batched products on whole matrices are faster than 2 n1³
  instructions per squaring) use the same approximant in numpy, vectorised over the designs
  (:func:`regenopt.lyapunov.expm_times_batch`);
* the filter part g2 is exact in the filter's constant eigenbasis: per filter pole λ_i,
  (V⁻¹ g2)_i = β_i c_f (A11 - λ_i I)⁻¹ (g1 - e^{λ_i τ} b1)
  (= ∫₀^τ e^{λ_i (τ - s)} β_i c_f e^{A11 s} b1 ds), one more shifted solve per pole;
  a filter pole close to a vehicle pole makes it ill-conditioned: a design whose
  amplification ‖D r‖ (|Ã| + |λ_i|)/‖D c_fᵀ‖ (r = (A11ᵀ - λ_i I)⁻¹ c_fᵀ, max norms, |Ã| the
  largest entry of the balanced Ã = D⁻¹ A11 D) exceeds
  :attr:`BatchEvaluator.AMPLIFICATION_LIMIT` is recomputed by the robust path. The measure
  is taken in the balanced coordinates because that is where the errors arise: g1 is
  computed from D⁻¹ A11 D, and the elimination's rounding does not change under a scaling
  by powers of 2; in the model's units the largest entry of A11 inflates it by the spread
  of the scales (measured on the half-car benchmark's 10⁴ designs: the 7 designs over 1e6
  in the model's units have 3.9e3-1.1e5 balanced, and indices within 5e-11 of
  :func:`regenopt.h2.evaluate` and of Bartels-Stewart on the balanced model, which differ
  from each other by as much);
* the cross block gets the extra term q g2 b_r1ᵀ in R (one more real right-hand side per
  pole, the same elimination), the filter block none (the noise does not enter the filters);
  the filters at the CG and at the seats are the same filter, so one elimination per distinct
  pole serves all of them;
* where no index reads X21 itself (the half car), the filter block needs only the scalars
  c_f' Y_i of every filter f' (γ_f' = X21 c_f'ᵀ), bilinear forms
  c_f' (A11 + λ_i I)⁻¹ v = u_f'ᵀ v with u_f' = (A11ᵀ + λ_i I)⁻¹ c_f'ᵀ: the elimination is then
  of A11ᵀ + λ_i I with one column per filter (the half car: c_CG and c_driver, 2 columns
  instead of h_CG, h_driver and b_r1), the same columns as the solve with A11ᵀ - λ_i I of g2
  (measured on the half car: 31 910 instructions instead of 34 754; a shared Hessenberg
  reduction of A11 with O(n1²) solves per shift instead would take 1 781 + 8 x 1 150
  instructions for the 8 shifted solves against 8 x 1 052 for the sparse elimination).

Measured (``python -m studies.benchmarks.half_car_evaluate``, docs/benchmarks.md): g1 agrees
with :func:`scipy.linalg.expm` to about 1e-11 relative (max norm); the indices agree with
:func:`regenopt.h2.evaluate` to about 1e-10 relative, lift-off probabilities to 1e-9 (tested to
1e-9 and 5e-9 on 40 random designs at two speeds). The reference itself is not better: the
Bartels-Stewart solve of :func:`regenopt.lyapunov.covariance` on the unbalanced 26-state
model has errors up to 2e-10 relative in X11 (measured against Bartels-Stewart on the balanced
model, which this path matches to 7e-13). The robust path of these structures is
:func:`regenopt.lyapunov.noise_intensity` and :func:`regenopt.lyapunov.solve_unit` per design.

Left/right symmetric full cars (the mirror split)
-------------------------------------------------
A full car with equal left and right corners is invariant under the mirror y -> -y
(:mod:`regenopt.symmetry`, docs/theory.md §12): in z = T⁻¹ x1 (T from the eigenspaces of the
mirror S, S² = I) the vehicle block is block diagonal, an even half of 12 states driven by the
common track (heave, pitch) and an odd half of 10 driven by the difference track (roll, warp),
so X11 = T_e X_e T_eᵀ + T_o X_o T_oᵀ with X_eo = 0: two Lyapunov equations of 78 and 55
unknowns instead of one of 253, and the delayed vectors two exponentials of 12 and 10 states,
each small enough (:attr:`BatchEvaluator.DELAY_GRAPH_STATES`) to be a compiled graph. The
evaluator builds such a *split kernel* where the structure has a mirror, every varying
parameter's mirror image varies too (one symbol for both: ``front_left.R_e`` and
``front_right.R_e``) and the model at the representative design (tied values equal) passes
:func:`regenopt.symmetry.check_mirror`: the model is assembled with the shared symbols and
transformed by :func:`regenopt.symmetry.transform` (off blocks structural zeros), and
everything below (elimination, residuals, certificate, robust path) runs on the transformed
model. Per batch, rows whose varying values equal their mirror images' go through it, the
others through the full kernel (built at the first such row, ``mirror=False``);
:attr:`BatchResult.metadata` says how many rows went each way (``mirror_rows``).

Stability
---------
The verdict is that of :func:`regenopt.lyapunov.stability` (every mode's damping ratio
-Re λ/|λ| above :data:`regenopt.lyapunov.STABILITY_MARGIN`) for every design. The fast path
has a certificate at the cost of one more right-hand side in step 1: P with
A11 P + P A11ᵀ + D² = 0 (D the balancing above). With Ã = D⁻¹ A11 D and P̃ = D⁻¹ P D⁻¹,
every eigenvalue has |λ| <= ‖Ã‖ and, if P̃ > 0 (a vectorised LDLᵀ factorisation),
-Re λ >= 1/(2 ‖P̃‖): each mode's damping ratio is at least 1/κ, κ = 2 ‖Ã‖ ‖P̃‖, and the
eigenvalue spread of A at most a bound of the same kind. Where both are below
:attr:`BatchEvaluator.CERTIFICATE_LIMIT` (1e8, a hundredth of 1/STABILITY_MARGIN and of
:data:`~regenopt.lyapunov.SPREAD_WARN`) the design is stable by the rule and not stiff; where P
is indefinite with κ below it, unstable (inertia theorem: A11 has an eigenvalue with Re λ > 0).
Every other design, i.e. every design near the margin or very stiff, is decided by
:func:`regenopt.lyapunov.stability` on its numeric A and recomputed by the robust path, so the
two never disagree. A design recomputed only for the amplification check of its delayed vector
(its residuals pass, so its P is accurate) keeps the certificate's verdict; the robust path
then computes its covariance alone, without the eigenvalues (measured on the 7 such designs
of the half-car benchmark's 10⁴ with the amplification in the model's units, before it was
taken in the balanced coordinates: 0.33 against 1.24 us per design of the batch, load 4.5;
none of them is handed over now).
Unstable designs get ``stable = False`` and ``inf`` indices, with a :class:`RuntimeWarning`.
Designs over :data:`regenopt.lyapunov.SPREAD_LIMIT` (which
:func:`regenopt.lyapunov.check_stable` refuses) are refused per design: ``too_stiff = True``,
``inf`` indices and a :class:`RuntimeWarning`; above :data:`~regenopt.lyapunov.SPREAD_WARN` a
warning that digits may be lost.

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

import functools
import math
import threading
import types
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.linalg
import scipy.sparse

from . import lyapunov, symmetry
from .errors import ModelError, ParameterError
from .h2 import indices_from_covariance
from .indices import unit_of
from .model import ModelStructure, NoiseInputs, assemble, model_parameters, model_structure
from .params import Vehicle
from .road import Road, check_intensity
from .weighting import ROTATIONAL_WEIGHTING, comfort_filter

__all__ = ["BACKENDS", "BatchResult", "BatchEvaluator", "batch_evaluate", "batch_evaluate_objects",
           "cached_evaluator"]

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
        by its flat name (:mod:`regenopt.indices`), each of shape (N,); ``inf`` for unstable
        and too stiff designs.
    stable : numpy.ndarray of bool
        Shape (N,): whether design j is asymptotically stable (the rule of
        :func:`regenopt.lyapunov.stability`).
    structure : ModelStructure
        The structure all designs share.
    fixed : dict of str to float
        The parameter values common to all designs.
    too_stiff : numpy.ndarray of bool
        Shape (N,): design j is stable but its eigenvalue spread exceeds
        :data:`regenopt.lyapunov.SPREAD_LIMIT` (refused like
        :func:`regenopt.lyapunov.check_stable` does; its indices are ``inf``).
    metadata : dict of str to str
        How the batch was evaluated: ``path`` (``"compiled"``, the C kernel of
        :mod:`regenopt.compiled`, or ``"replay"``, the numpy replay) and ``detail`` (the
        kernel's file, or why the replay ran); for a full car with the mirror split (module
        Notes) also ``mirror_rows`` (``"1800 split, 200 full"``) and, where rows went to the
        full kernel, its ``full_path`` and ``full_detail``.

    Notes
    -----
    All arrays are read-only.
    """

    designs: Mapping[str, np.ndarray]
    indices: Mapping[str, np.ndarray]
    stable: np.ndarray
    structure: ModelStructure
    fixed: Mapping[str, float] = field(default_factory=dict)
    too_stiff: np.ndarray | None = None
    metadata: Mapping[str, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.stable.shape[0])

    def __repr__(self) -> str:
        n = len(self.stable)
        ranges = []
        for name in ("comfort_weighted_rms_m_s2", "power_electrical_W", "power_mechanical_W"):
            values = self.indices.get(name)
            if values is None:
                continue
            finite = np.asarray(values, dtype=float)
            finite = finite[np.isfinite(finite)]
            if finite.size:
                ranges.append(f"{name} {finite.min():.4g}..{finite.max():.4g} {unit_of(name)}")
        return (f"BatchResult({n} designs, {int(np.sum(self.stable))} stable, variables "
                f"{', '.join(self.designs) or '-'}: {'; '.join(ranges)})")

    @property
    def units(self) -> dict[str, str]:
        """Unit of each index in :attr:`indices`."""
        return {k: unit_of(k) for k in self.indices}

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


#: How :class:`BatchEvaluator` evaluates its expression graph.
BACKENDS = ("auto", "compiled", "replay")
#: :attr:`BatchEvaluator.metadata` of ``backend="replay"``.
_REPLAY_METADATA = {"path": "replay", "detail": "backend='replay' requested"}


def _kernels(functions: Mapping[str, Any], backend: str, threads: int, *,
             cached_only: bool = False, compiled_only: Mapping[str, Any] | None = None
             ) -> tuple[dict[str, str], dict[str, Any] | None]:
    """The evaluators of the SX ``functions``, compiled (:mod:`regenopt.compiled`) or
    replayed, with the metadata saying which and why; ``None`` for the evaluators if
    ``cached_only`` and no compiled kernel exists yet. The functions of ``compiled_only``
    are compiled with them and left out of a replay (numpy does their work better)."""
    if backend != "replay":
        from .compiled import compile_functions

        compiled, detail = compile_functions({**functions, **(compiled_only or {})},
                                             threads=threads, cached_only=cached_only)
        if compiled is not None:
            return {"path": "compiled", "detail": detail}, compiled
        if backend == "compiled":
            raise ModelError(f"backend='compiled' is not available: {detail}")
        if cached_only:
            return {"path": "replay", "detail": detail}, None
    else:
        detail = _REPLAY_METADATA["detail"]
    return ({"path": "replay", "detail": detail},
            {name: _Replay(f) for name, f in functions.items()})



def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _markowitz_pivot(nonzero: np.ndarray, L0: np.ndarray, rows: list[int], cols: list[int],
                     threshold: float) -> tuple[int, int]:
    """The next pivot (row, column) of the sparse elimination among the remaining ``rows`` and
    ``cols``: threshold Markowitz on the representative values ``L0`` (least fill first, then
    the largest pivot relative to its column)."""
    sub = nonzero[np.ix_(rows, cols)]
    mag = np.abs(L0[np.ix_(rows, cols)])
    colmax = mag.max(axis=0)
    fill = np.outer(sub.sum(axis=1) - 1, sub.sum(axis=0) - 1)
    allowed = sub & (mag >= threshold * colmax)
    if not allowed.any():
        raise ModelError("batch evaluation: structurally singular linear system")
    rel = np.where(colmax > 0, mag / np.where(colmax > 0, colmax, 1.0), 0.0)
    key = np.where(allowed, fill - rel / 2.0, np.inf)
    r_best, c_best = np.unravel_index(int(np.argmin(key)), key.shape)
    return rows[r_best], cols[c_best]


def _sparse_solve(L: list[list[Any]], L0: np.ndarray, rhs: list[list[Any]],
                  threshold: float = 0.1) -> list[list[Any]]:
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
    # one reciprocal per pivot, the multipliers and the back substitution by products (as
    # LAPACK's dgetf2 scales its column): a division costs several products in the kernels
    inv_piv: dict[int, Any] = {}
    for _ in range(m):
        pi, pj = _markowitz_pivot(nonzero, L0, rows, cols, threshold)
        rows.remove(pi)
        cols.remove(pj)
        order.append((pi, pj))
        inv_piv[pi] = lyapunov.reciprocal_casadi(L[pi][pj])
        for i in rows:
            if not nonzero[i, pj]:
                continue
            f = L[i][pj] * inv_piv[pi]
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
        x[pj] = [a * inv_piv[pi] for a in acc]
    return x


def _sparse_solve_complex(L: list[list[tuple[Any, Any]]], L0: np.ndarray,
                          rhs: list[list[Any]], threshold: float = 0.1
                          ) -> list[list[tuple[Any, Any]]]:
    """Solve L x = rhs symbolically in complex arithmetic, (re, im) pairs of CasADi SX.

    As :func:`_sparse_solve` (the same threshold Markowitz order, fixed at the complex
    representative matrix ``L0``), for complex L and real right-hand sides (m, r); half the
    operations of the real form [[Re L, -Im L], [Im L, Re L]] of twice the size.
    """
    import casadi as ca

    zero = ca.SX(0)

    def mul(a: tuple[Any, Any], b: tuple[Any, Any]) -> tuple[Any, Any]:
        return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])

    def sub(a: tuple[Any, Any], b: tuple[Any, Any]) -> tuple[Any, Any]:
        return (a[0] - b[0], a[1] - b[1])

    def inverse(a: tuple[Any, Any]) -> tuple[Any, Any]:
        if a[1].is_zero():
            return (lyapunov.reciprocal_casadi(a[0]), zero)
        d = lyapunov.reciprocal_casadi(a[0] * a[0] + a[1] * a[1])
        return (a[0] * d, -a[1] * d)

    m = len(L)
    L = [row[:] for row in L]
    x_rhs = [[(v, zero) for v in row] for row in rhs]
    L0 = np.array(L0, dtype=complex)
    rows, cols = list(range(m)), list(range(m))
    nonzero = np.array([[not (L[i][j][0].is_zero() and L[i][j][1].is_zero())
                         for j in range(m)] for i in range(m)])
    order = []
    inv_piv: dict[int, tuple[Any, Any]] = {}
    for _ in range(m):
        pi, pj = _markowitz_pivot(nonzero, L0, rows, cols, threshold)
        rows.remove(pi)
        cols.remove(pj)
        order.append((pi, pj))
        inv_piv[pi] = inverse(L[pi][pj])
        for i in rows:
            if not nonzero[i, pj]:
                continue
            f = mul(L[i][pj], inv_piv[pi])
            f0 = L0[i, pj] / L0[pi, pj] if L0[pi, pj] != 0 else 0.0
            for c in cols:
                if nonzero[pi, c]:
                    L[i][c] = sub(L[i][c], mul(f, L[pi][c]))
                    L0[i, c] -= f0 * L0[pi, c]
                    nonzero[i, c] = True
            x_rhs[i] = [sub(a, mul(f, b)) for a, b in zip(x_rhs[i], x_rhs[pi])]
            nonzero[i, pj] = False
    x: list[Any] = [None] * m
    for pi, pj in reversed(order):
        acc = x_rhs[pi]
        for c in range(m):
            if c != pj and x[c] is not None and nonzero[pi, c]:
                acc = [sub(a, mul(L[pi][c], b)) for a, b in zip(acc, x[c])]
        x[pj] = [mul(a, inv_piv[pi]) for a in acc]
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


@functools.lru_cache(maxsize=1)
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

    def fmin(x: Any, y: Any, out: np.ndarray) -> np.ndarray:
        return np.minimum(x, y, out=out)

    def fmax(x: Any, y: Any, out: np.ndarray) -> np.ndarray:
        return np.maximum(x, y, out=out)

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
        ca.OP_FMIN: fmin, ca.OP_FMAX: fmax, ca.OP_ATAN2: np.arctan2,
        ca.OP_HYPOT: np.hypot, ca.OP_COPYSIGN: np.copysign, ca.OP_IF_ELSE_ZERO: if_else_zero,
    }
    return unary, binary


class _Replay:
    """A CasADi SX function evaluated for N points at once, one numpy operation per instruction.

    CasADi's own ``map`` runs its virtual machine once per point and converts every number
    between numpy and CasADi; replaying the instruction list on arrays of N values evaluates
    exactly the same expression graph (same operations, same order) at numpy speed.

    A replay pickles as plain data (:meth:`__getstate__`: the CasADi operation codes, work
    slots and constants), its numpy operations looked up again when loaded: what
    :func:`cached_evaluator` stores, so that a loaded evaluator does not read the
    instructions from CasADi one call at a time again (about 10-20 ms for the quarter car's
    4 400).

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

        codes, slots, constants = [], [], []
        for k in range(function.n_instructions()):
            op = function.instruction_id(k)
            args = function.instruction_input(k)
            res = function.instruction_output(k)
            if op == ca.OP_INPUT:
                slot = (res[0], args[0], args[1])
            elif op == ca.OP_OUTPUT:
                slot = (args[0], res[0], res[1])
            elif op == ca.OP_CONST:
                slot = (res[0], len(constants), 0)
                constants.append(float(function.instruction_constant(k)))
            else:
                slot = (res[0], *args, *[0] * (2 - len(args)))[:3]
            codes.append(op)
            slots.append(slot)
        self._setup({"name": function.name(),
                     "n_out": [function.nnz_out(i) for i in range(function.n_out())],
                     "size_w": function.sz_w(), "codes": codes, "slots": slots,
                     "constants": constants})

    def _setup(self, state: dict[str, Any]) -> None:
        """The program of ``state`` (:meth:`__getstate__`): each instruction with its numpy
        operation."""
        import casadi as ca

        unary, binary = _op_tables()
        self._state = state
        self.n_out, self.size_w = list(state["n_out"]), int(state["size_w"])
        constants = state["constants"]
        program: list[tuple[str, int, Any, Any]] = []
        for op, (a, b, c) in zip(state["codes"], state["slots"]):
            if op == ca.OP_INPUT:
                program.append(("in", a, b, c))
            elif op == ca.OP_OUTPUT:
                program.append(("out", a, b, c))
            elif op == ca.OP_CONST:
                program.append(("const", a, constants[b], None))
            elif op in unary:
                program.append(("un", a, unary[op], b))
            elif op in binary:
                program.append(("bin", a, binary[op], (b, c)))
            else:
                raise ModelError(f"batch evaluation cannot replay CasADi operation {op} of "
                                 f"{state['name']!r}")
        self.program = program

    def __getstate__(self) -> dict[str, Any]:
        """Plain data: the function's name, output sizes, work size, and per instruction its
        CasADi operation code and three work-slot numbers (result and arguments; an input's
        or output's index and element, a constant's place in ``constants``)."""
        return self._state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._setup(state)

    #: Points evaluated per pass (bounds the memory of the work arrays).
    CHUNK = 16384
    #: Largest memory of the work arrays of one pass [bytes]; a large graph (the half car's
    #: ~1100 work slots) gets shorter passes instead of ~150 MB of fresh pages per call.
    WORK_BYTES = 1 << 25

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        """Evaluate for N points: ``inputs[i]`` has shape (nnz_in(i), N)."""
        N = inputs[0].shape[-1]
        outs = [np.zeros((n, N)) for n in self.n_out]
        size = max(1, min(N, self.CHUNK, self.WORK_BYTES // (8 * max(self.size_w, 1))))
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


def _peak(v: Any) -> Any:
    """max |v_k| of a CasADi vector or matrix (0 if empty); NaN if any entry is NaN."""
    import casadi as ca

    v = ca.densify(ca.vec(ca.SX(v)))
    best = ca.SX(0)
    for k in range(v.numel()):
        best = ca.fmax(best, ca.fabs(v[k]))
    return best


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
        raw = np.asarray(designs[name])
        if raw.dtype.kind not in "iuf":   # strings, None, bools are not numbers (issue 16)
            raise ParameterError(f"design values of {name} must be numbers (int or float); got "
                                 f"an array of {raw.dtype} {raw.ravel()[:3].tolist()!r}")
        a = np.asarray(raw, dtype=float)
        if a.ndim != 1 or a.size == 0:
            raise ParameterError(
                f"design values of {name} must be a non-empty 1-D array; got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = int(np.flatnonzero(~np.isfinite(a))[0])
            raise ParameterError(f"design values of {name} must be finite; got {float(a[bad])!r} "
                                 f"at design {bad}")
        if name.rpartition(".")[2] == "q":
            # each distinct value once, in order of first appearance: the same first error
            # as checking every design, without a Python call per design
            first = np.sort(np.unique(a, return_index=True)[1]) if (a != a[0]).any() else [0]
            for j in first:
                check_intensity(float(a[j]))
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


_FILTER_STATE = symmetry.FILTER_STATE   # one pattern for the comfort filters' states


def _group_filter(system: Any, prefix: str) -> tuple[np.ndarray, str]:
    """The input vector b_f of the weighting filter with state prefix ``prefix`` and the
    output driving it: the Wk (or the seed's) filter of a body point (``""`` the CG,
    ``"driver"``) driven by its vertical acceleration, or the full car's We filter of a body
    rotation (``"pitch"``, ``"roll"``) driven by its angular acceleration."""
    rotational = f"{prefix}_acceleration"
    if prefix and rotational in getattr(system.structure.topology, "rotational_outputs",
                                        lambda: ())():
        return (np.asarray(comfort_filter(ROTATIONAL_WEIGHTING).B, dtype=float)[:, 0],
                rotational)
    drive = f"{prefix}.body_acceleration" if prefix else "body_acceleration"
    return np.asarray(comfort_filter(system.structure.weighting).B, dtype=float)[:, 0], drive


def _filter_groups(states: Sequence[str]) -> list[tuple[str, list[int]]]:
    """The comfort filters' states: (body point prefix, state indices) per filter, in order;
    ``""`` is the filter at the CG (``comfort_filter_k``), ``"driver"`` that of
    ``driver.comfort_filter_k``."""
    groups: dict[str, list[int]] = {}
    for i, s in enumerate(states):
        m = _FILTER_STATE.match(s)
        if m:
            groups.setdefault(m.group("point") or "", []).append(i)
    for prefix, rows in groups.items():
        if rows != list(range(rows[0], rows[0] + len(rows))):
            raise ModelError(f"batch evaluation expects the states of the comfort filter "
                             f"{prefix or 'at the CG'} to be contiguous")
    return list(groups.items())


def _structurally_zero(x: Any) -> bool:
    if isinstance(x, (int, float)):
        return x == 0.0
    return bool(x.is_zero())


def _noise_terms(noise: Any, delays: Sequence[Any], numeric_delays: Sequence[float]
                 ) -> tuple[list[tuple[float, tuple[str, int], tuple[str, int]]],
                            list[tuple[int, int]]]:
    """The noise intensity Q = Σ w u vᵀ of :func:`regenopt.lyapunov.noise_intensity` as terms.

    Returns ``terms`` (w, u, v) with u, v either ``("B", j)`` (noise column j) or ``("G", t)``
    (delayed vector t), and the delayed vectors as (j, l): e^{A (d_l - d_j)} B_j with
    d_l > d_j at the representative design.
    """
    terms: list[tuple[float, tuple[str, int], tuple[str, int]]] = []
    delayed: list[tuple[int, int]] = []
    for j in range(len(noise.channels)):
        for l in range(len(noise.channels)):
            w = float(noise.intensity[noise.sources[j]][noise.sources[l]])
            if w == 0.0:
                continue
            dj, dl = numeric_delays[j], numeric_delays[l]
            if dl == dj:
                terms.append((w, ("B", j), ("B", l)))
                continue
            key = (j, l) if dl > dj else (l, j)
            if key not in delayed:
                delayed.append(key)
            t = delayed.index(key)
            terms.append((w, ("G", t), ("B", l)) if dl > dj else (w, ("B", j), ("G", t)))
    return terms, delayed


def _exp_cos_sin(a: float, b: float, d: Any) -> tuple[Any, Any]:
    """Real and imaginary part of e^{(a + jb) d}, d a float or a CasADi expression."""
    if isinstance(d, (int, float)):
        m = math.exp(a * d)
        return m * math.cos(b * d), m * math.sin(b * d)
    import casadi as ca

    m = ca.exp(a * d)
    return m * ca.cos(b * d), m * ca.sin(b * d)


def _complex_solve(shifted_solve: Any, i: int, rhs_re: Any, rhs_im: Any) -> tuple[Any, Any]:
    """(M + λ_i I)⁻¹ (rhs_re + j rhs_im) from the solves of the two real columns."""
    (a_re, a_im), (b_re, b_im) = shifted_solve(i, [rhs_re, rhs_im])
    return a_re - b_im, a_im + b_re


def _bilinear_gamma(gamma: list[Any], c_rows: list[Any], u: list[tuple[Any, Any]], h: Any,
                    cross: list[tuple[float, int, int]], b1: list[Any], q: Any, br: float,
                    bi: float, omega: Mapping[int, tuple[Any, Any]], wV: np.ndarray) -> None:
    """Adds one filter pole's part of γ_f' = X21 c_f'ᵀ for every filter f' (in place), from
    u_f' = (A11ᵀ + λ I)⁻¹ c_f'ᵀ (``u``, (re, im) per filter): c_f' Y = -β u_f'ᵀ h
    - Σ_t q w ω_t u_f'ᵀ b1_l, Y the row of V⁻¹ X21 of the pole (transposed), β = β_i,
    ω_t = (V⁻¹ g2_t)_i and ``wV`` the pole's column of V (weighted)."""
    import casadi as ca

    for fp, (u_re, u_im) in enumerate(u):
        d_re, d_im = ca.dot(u_re, h), ca.dot(u_im, h)
        s_re, s_im = -(br * d_re - bi * d_im), -(br * d_im + bi * d_re)
        for w, t, l in cross:
            o_re, o_im = omega[t]
            y_re, y_im = ca.dot(u_re, b1[l]), ca.dot(u_im, b1[l])
            s_re = s_re - (q * w) * (o_re * y_re - o_im * y_im)
            s_im = s_im - (q * w) * (o_re * y_im + o_im * y_re)
        gamma[fp] = gamma[fp] + ca.DM(wV.real) * s_re - ca.DM(wV.imag) * s_im


def _general_filter_blocks(system: Any, groups: list[tuple[str, list[int]]], n1: int, n2: int,
                           K: np.ndarray, Vinv: np.ndarray, rep_V: np.ndarray,
                           reps: np.ndarray, pole_group: np.ndarray, lam: np.ndarray,
                           X11: Any, q: Any, terms: list[Any], delayed: list[tuple[int, int]],
                           b1: list[Any], g1: list[Any], delays: Sequence[Any],
                           shifted_solve: Any, residual: Any, need_x21: bool,
                           original: Any = None, record: dict[str, list[Any]] | None = None
                           ) -> tuple[Any, Any, list[Any], list[Any]]:
    """Cross and filter blocks of X with several comfort filters and delayed noise inputs.

    Every filter f is driven by its body-point acceleration a_f = c_f x1 (no feed-through),
    so A21 = Σ_f b_f c_f; the noise inputs do not enter the filters, so the filter part of
    Q is zero except through the delayed vectors g = e^{Aτ} B_j, whose filter part is, per
    filter pole λ_i (V⁻¹ g2)_i = β_i c_f (A11 - λ_i I)⁻¹ (g1 - e^{λ_i τ} b1)
    (g1 = e^{A11 τ} b1 its vehicle part). See the module Notes.

    ``original``: the model before the mirror split's change of coordinates (``system`` is
    then the transformed one), on which A21 = Σ_f b_f c_f is checked entry by entry (A21 T =
    Σ_f b_f (c_f T) follows; the products with T hide it from a structural comparison).
    ``record``: where the parts of the graph go (:meth:`BatchEvaluator.instruction_breakdown`:
    ``"g2"``, the ω of the delayed vectors' filter parts).

    Returns X21, X22 (CasADi SX), the residual triplets of the shifted solves and the
    (solution, right-hand side) pairs of the solves with A11 - λ_i I (amplification check).
    """
    import casadi as ca

    cols = system.noise_columns
    checked = system if original is None else original
    A21 = checked.A[n1:, :n1]
    bb, c_rows = [], []
    for prefix, rows in groups:
        b_filt, drive = _group_filter(system, prefix)
        if len(b_filt) != len(rows):
            raise ModelError(f"batch evaluation: the weighting filter {prefix or 'at the CG'} "
                             f"has {len(rows)} states, its filter {len(b_filt)}")
        vec = np.zeros(n2)
        vec[rows[0] - n1:rows[-1] - n1 + 1] = b_filt
        bb.append(vec)
        k = system.output_index(drive)
        c = checked.C[k, :n1]
        where = prefix or "the CG"
        if any(not system.D[k, col].is_zero() for col in cols):
            raise ModelError(f"batch evaluation: the comfort filter at {where} has a white-noise "
                             "feed-through; not supported")
        for r, srow in enumerate(rows):
            for cc in range(n1):
                entry = A21[srow - n1, cc]
                if b_filt[r] == 0.0 or c[cc].is_zero():
                    ok = bool(entry.is_zero())
                else:
                    ok = bool(ca.is_equal(entry, b_filt[r] * c[cc], 2))
                if not ok:
                    raise ModelError(f"batch evaluation expects the comfort filter at {where} "
                                     f"to be driven by {drive} alone")
        c_rows.append(system.C[k, :n1])
    beta = Vinv @ np.sum(bb, axis=0)
    # terms of Q21 = Σ w g2_t v1ᵀ (those whose u is a delayed vector)
    cross = [(w, u[1], v[1]) for w, u, v in terms if u[0] == "G" and v[0] == "B"]
    h = [ca.mtimes(X11, c.T) for c in c_rows]
    gamma = [ca.SX.zeros(n2, 1) for _ in groups]
    X21 = ca.SX(n2, n1)
    checks: list[Any] = []
    amps: list[Any] = []
    # the filters at the CG and at the seats are the same filter: one elimination per
    # distinct pole serves all of them (their right-hand sides as extra columns)
    by_pole: dict[complex, list[int]] = {}
    for pos, i in enumerate(reps):
        by_pole.setdefault(complex(lam[int(i)]), []).append(pos)
    for positions in by_pole.values():
        i0 = int(reps[positions[0]])
        fs = [int(pole_group[int(reps[pos])]) for pos in positions]
        columns = [h[f] for f in fs] + [b1[l] for _, _, l in cross]
        # without X21 itself the filter block needs only the bilinear forms c_f' Y_k, i.e.
        # c_f' (A11 + λ I)⁻¹ v = u_f'ᵀ v with u_f' = (A11ᵀ + λ I)⁻¹ c_f'ᵀ: one column per
        # filter instead of one per right-hand side v (the half car: 2 instead of 3)
        bilinear = not need_x21 and len(c_rows) < len(columns)
        if bilinear:
            u_cols = [c.T for c in c_rows]
            sols = shifted_solve(i0, u_cols, transpose=True)
            checks += residual(i0, sols[0][0], sols[0][1], u_cols[0], transpose=True)
        else:
            sols = shifted_solve(i0, columns)
            # the residual of the first right-hand side checks the elimination (its pivots
            # serve all columns)
            checks += residual(i0, sols[0][0], sols[0][1], columns[0])
        if cross:
            t_cols = [c_rows[f].T for f in fs]
            r_sols = shifted_solve(i0, t_cols, transpose=True, sign=-1.0)
            checks += residual(i0, r_sols[0][0], r_sols[0][1], t_cols[0], transpose=True,
                               sign=-1.0)
            for (r_re, r_im), rhs in zip(r_sols, t_cols):
                amps += [ca.vertcat(r_re, r_im), rhs]

        def omegas(k: int, i: int) -> dict[int, tuple[Any, Any]]:
            """(V⁻¹ g2_t)_i = β_i c_f (A11 - λ_i I)⁻¹ (g1_t - e^{λ_i τ} b1) per delayed vector
            t, from r = (A11ᵀ - λ_i I)⁻¹ c_fᵀ of position k's filter (pole i)."""
            r_re, r_im = r_sols[k]
            br, bi = float(beta[i].real), float(beta[i].imag)
            omega = {}
            for t, (j, l) in enumerate(delayed):
                e_re, e_im = _exp_cos_sin(lam[i].real, lam[i].imag, delays[l] - delays[j])
                s1_re, s1_im = ca.dot(r_re, g1[t]), ca.dot(r_im, g1[t])
                s2_re, s2_im = ca.dot(r_re, b1[j]), ca.dot(r_im, b1[j])
                v_re = s1_re - (e_re * s2_re - e_im * s2_im)
                v_im = s1_im - (e_re * s2_im + e_im * s2_re)
                omega[t] = (br * v_re - bi * v_im, br * v_im + bi * v_re)
            if record is not None:
                record.setdefault("g2", []).extend(v for pair in omega.values() for v in pair)
            return omega

        for k, pos in enumerate(positions):
            i = int(reps[pos])
            wV = rep_V[:, pos]
            br, bi = float(beta[i].real), float(beta[i].imag)
            if bilinear:
                _bilinear_gamma(gamma, c_rows, sols, h[fs[k]], cross, b1, q, br, bi,
                                omegas(k, i) if cross else {}, wV)
                continue
            z_re, z_im = sols[k]
            # Y_i = -β_i z_i - q Σ w ω_{t,i} y_i  (row i of V⁻¹ X21, transposed)
            Y_re = -(br * z_re - bi * z_im)
            Y_im = -(br * z_im + bi * z_re)
            if cross:
                omega = omegas(k, i)
                for (w, t, _), (y_re, y_im) in zip(cross, sols[len(fs):]):
                    o_re, o_im = omega[t]
                    Y_re = Y_re - (q * w) * (o_re * y_re - o_im * y_im)
                    Y_im = Y_im - (q * w) * (o_re * y_im + o_im * y_re)
            for fp, c in enumerate(c_rows):
                s_re, s_im = ca.mtimes(c, Y_re), ca.mtimes(c, Y_im)
                gamma[fp] = gamma[fp] + ca.DM(wV.real) * s_re - ca.DM(wV.imag) * s_im
            if need_x21:
                X21 = X21 + ca.mtimes(ca.DM(wV.real), Y_re.T) - ca.mtimes(ca.DM(wV.imag),
                                                                          Y_im.T)
    # filter block: Q22 = Σ_f (b_f γ_fᵀ + γ_f b_fᵀ), γ_f = X21 c_fᵀ; X22 = K(Q22)
    Gs = [np.einsum("abck,c->abk", K, v) + np.einsum("abkd,d->abk", K, v) for v in bb]
    X22 = ca.SX(n2, n2)
    for a in range(n2):
        for b in range(a, n2):
            parts = [float(G[a, b, k]) * gamma[f][k] for f, G in enumerate(Gs)
                     for k in range(n2) if G[a, b, k] != 0.0]
            X22[a, b] = X22[b, a] = ca.sum1(ca.vertcat(*parts)) if parts else 0.0
    return X21, X22, checks, amps


def _mirror_plan(structure: ModelStructure, numeric: Mapping[str, float],
                 varying: Sequence[str], mirror: bool
                 ) -> tuple[dict[str, str], Any, str]:
    """Whether the batch of a structure uses the left/right split, and how.

    Returns (tie, split, reason): ``tie`` maps each varying parameter whose mirror image also
    varies and comes first in ``varying`` to that image (they share one symbol of the split
    kernel: ``front_right.R_e`` -> ``front_left.R_e``); ``split`` is the
    :class:`regenopt.symmetry.MirrorSplit` of the model at the representative values with
    tied parameters equal (None where the split does not apply); ``reason`` says why not
    (empty when it applies).
    """
    topology = structure.topology
    if not mirror:
        return {}, None, "mirror=False"
    if not hasattr(topology, "mirror"):
        return {}, None, f"the {topology.kind} topology has no left/right mirror"
    tie: dict[str, str] = {}
    for name in varying:
        other = symmetry.mirror_parameter(topology, name)
        if other == name or name in tie:
            continue
        if other not in varying:
            return {}, None, (f"{name} varies but its mirror image {other} does not (vary both, "
                              "e.g. one value per axle, for the split)")
        tie[other] = name
    rep = dict(numeric)
    rep.update({t: numeric[c] for t, c in tie.items()})
    check = symmetry.check_mirror(assemble(structure, rep))
    if check.split is None:
        return {}, None, check.reason
    # the split kernel sets the off blocks to zero for every value of its symbols: the mirror
    # (S depends on the track widths) and the symmetry must not change with them, checked at
    # a second design with every varying value moved by up to 10 %
    rng = np.random.default_rng(0)
    moved = dict(rep)
    for name in varying:
        if name not in tie:
            moved[name] = rep[name] * (1.0 + 0.1 * rng.uniform(-1.0, 1.0))
    moved.update({t: moved[c] for t, c in tie.items()})
    again = symmetry.check_mirror(assemble(structure, moved))
    if again.split is None or not np.allclose(again.split.S, check.split.S, rtol=0.0,
                                              atol=1e-12):
        return {}, None, ("the mirror split changes with the varying parameters ("
                          + (again.reason or "the mirror map depends on them") + ")")
    return tie, check.split, ""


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
    backend : {"auto", "compiled", "replay"}
        How the expression graph is evaluated: ``"compiled"``, C generated from it and
        compiled with the system C compiler (:mod:`regenopt.compiled`, cached by structure);
        ``"replay"``, one numpy operation per instruction over all designs; ``"auto"``
        (default): a kernel compiled before for this graph if there is one; else the replay,
        and the kernel is compiled at the first batch of :attr:`AUTO_COMPILE_DESIGNS` designs
        or more, if a C compiler is found and the graph has at most
        :attr:`AUTO_COMPILE_INSTRUCTIONS` instructions (no compiler or a failed compilation:
        the replay, silently). ``"compiled"`` raises :class:`~regenopt.errors.ModelError`
        where no kernel can be compiled. :attr:`metadata` (and every result's) says which
        path ran and why.
    threads : int
        Threads the compiled kernel splits a batch over (batches of at least 4096 designs
        per thread); 1 (default) is serial.
    mirror : bool
        Use the left/right split of a symmetric full car (module Notes) where it applies
        (default); False: one kernel for every row, as for other vehicles.

    Attributes
    ----------
    metadata : dict of str to str
        ``path`` (``"compiled"`` or ``"replay"``) and ``detail`` (the cached kernel, or why
        the replay runs); with the split, of the split kernel.
    mirror_reason : str
        Empty where the split kernel is used; else why not (``"mirror=False"``, no mirror
        in the topology, a varying parameter whose mirror image does not vary, or the reason
        of :func:`regenopt.symmetry.check_mirror`).

    Raises
    ------
    ParameterError
        For an empty or unknown ``varying`` name, a missing or non-finite value, or a bad
        ``backend`` or ``threads``.
    ModelError
        If the structure is not block triangular as expected, or has white-noise feed-through
        into an index (tyre damping with an inerter); for ``backend="compiled"`` where no
        kernel can be compiled.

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
    far from the representative design), whose stability certificate is not conclusive
    (module Notes, Stability) or whose delayed vector is ill-conditioned is recomputed by the
    robust path, with the verdict of :func:`regenopt.lyapunov.stability`: for one undelayed
    noise input Gaussian elimination with partial pivoting per design (:func:`_solve`),
    vectorised as well; for several or delayed inputs (the half car)
    :func:`regenopt.lyapunov.noise_intensity` and :func:`regenopt.lyapunov.solve_unit` per
    design. On the general path the vehicle block is eliminated in balanced form (the
    equations and unknowns scaled by the powers of 2 of D, exactly).

    Varying parameters use the flat names of :func:`regenopt.model.model_parameters`
    (``front.R_e``, ``rear.k2``, ``speed``, ``a``, ``driver.x`` ...); the indices are the
    flat names of :func:`regenopt.h2.indices_from_covariance` (``front.handling_rms``,
    ``pitch_accel_rms_rad_s2``, ``driver.comfort_weighted_rms_m_s2`` ...).
    """

    #: Threshold of the pivoting of the vehicle block on the general path (a pivot at least
    #: this fraction of the largest entry of its column at the representative design).
    PIVOT_THRESHOLD = 0.1

    #: Relative residual of the vehicle or cross block above which a design is recomputed.
    RESIDUAL_TOLERANCE = 1e-10

    def __init__(self, structure: ModelStructure, values: Mapping[str, float],
                 varying: Sequence[str], *, backend: str = "auto", threads: int = 1,
                 mirror: bool = True) -> None:
        import casadi as ca

        if backend not in BACKENDS:
            raise ParameterError(f"backend must be one of {', '.join(BACKENDS)}; got {backend!r}")
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise ParameterError(f"threads must be an integer >= 1; got {threads!r}")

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
        self._values, self._backend = numeric, backend
        self._full_evaluator: BatchEvaluator | None = None
        # the left/right split (module Notes, the mirror split): one symbol for a parameter
        # and its mirror image, the model in the coordinates of the two halves
        self._tie, self._split, self.mirror_reason = _mirror_plan(structure, numeric, varying,
                                                                  mirror)
        kernel_varying = tuple(k for k in varying if k not in self._tie)
        self._kernel_rows = [varying.index(k) for k in kernel_varying]
        p = ca.SX.sym("p", len(kernel_varying))
        sym_values: dict[str, Any] = dict(self.fixed)
        sym_values.update({name: p[i] for i, name in enumerate(kernel_varying)})
        sym_values.update({name: sym_values[c] for name, c in self._tie.items()})
        system = assemble(structure, sym_values, backend="casadi")
        original = system
        if self._split is not None:
            system = symmetry.transform(system, self._split)
        states = system.states
        n = len(states)
        groups = _filter_groups(states)
        filt = [i for _, rows in groups for i in rows]
        n2 = len(filt)
        n1 = n - n2
        if filt != list(range(n1, n)):
            raise ModelError("batch evaluation expects the comfort filter states last")
        A = system.A
        cols = system.noise_columns
        noise = system.noise
        delays = list(noise.delays)
        self.n1, self.n2 = n1, n2
        # the vehicle block's diagonal blocks: the two halves of the mirror split, else one
        split = self._split
        self._blocks = ([(0, split.n_even), (split.n_even, n1)] if split is not None
                        else [(0, n1)])
        self._block_channels = ([set(ch) for _, ch in split.halves()] if split is not None
                                else [set(range(len(cols)))])
        # the general path: several noise channels (the half car's front and rear road), a
        # wheelbase delay, or comfort filters at several body points
        self._general = len(cols) > 1 or len(groups) > 1 or any(
            not _structurally_zero(d) for d in delays)
        Bw = system.B[:, cols[0]]

        # --- the model's design-dependent entries (structural nonzeros), numeric at p0 -----
        def entries(block: Any) -> tuple[list[tuple[int, int]], Any]:
            where = [(i, j) for i in range(block.shape[0]) for j in range(block.shape[1])
                     if not block[i, j].is_zero()]
            return where, ca.vertcat(*[block[i, j] for i, j in where]) if where else ca.SX(0, 1)

        a11_at, a11 = entries(A[:n1, :n1])
        if self._general:
            B1_all = ca.vertcat(*[ca.densify(system.B[:n1, c]) for c in cols])
            model_out = [a11, B1_all, ca.densify(ca.SX(system.q))]
        else:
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
            if not lyapunov.stability(A22).stable:
                raise ModelError("the comfort filter is not asymptotically stable")
            # eigendecomposition per filter (block diagonal V): the CG and the seat filters
            # are the same filter, and a repeated eigenvalue must not mix their states
            lam = np.empty(n2, dtype=complex)
            V = np.zeros((n2, n2), dtype=complex)
            reps, weights = [], []
            self._pole_group = np.empty(n2, dtype=int)
            for gi, (_, rows) in enumerate(groups):
                sl = slice(rows[0] - n1, rows[-1] - n1 + 1)
                lg, Vg = np.linalg.eig(A22[sl, sl])
                lam[sl], V[sl, sl] = lg, Vg
                self._pole_group[sl] = gi
                # conjugate eigenpairs give conjugate rows of the cross block: solve one of
                # each pair and weight it by 2 (dgeev returns exactly conjugate eigenvectors)
                g_reps, g_weights = [], []
                for i, li in enumerate(lg):
                    if li.imag < 0:
                        continue
                    if li.imag > 0 and not any(
                            lj == np.conj(li) and np.array_equal(Vg[:, j], np.conj(Vg[:, i]))
                            for j, lj in enumerate(lg)):
                        g_reps, g_weights = list(range(len(lg))), [1.0] * len(lg)
                        break
                    g_reps.append(i)
                    g_weights.append(2.0 if li.imag > 0 else 1.0)
                reps += [sl.start + i for i in g_reps]
                weights += g_weights
            self._A22, self._lam, self._V = A22, lam, V
            self._Vinv = np.linalg.inv(V)
            self._reps = np.array(reps)
            self._rep_V = V[:, reps] * np.array(weights)
            a21_at, a21 = entries(A[n1:, :n1])
            self._a21_at = tuple(np.array(a21_at).T) if a21_at else None
            if self._general:
                model_out += [a21]
            else:
                model_out += [a21, ca.densify(Bw[n1:])]
        if self._general:
            if any(not system.B[n1:, c].is_zero() for c in cols):
                raise ModelError("batch evaluation of a model with several or delayed noise "
                                 "inputs expects no white-noise input into the comfort filters")
            model_out += [ca.densify(ca.vertcat(*[ca.SX(d) for d in delays]))]
            self._mo = {"a11": 0, "b1": 1, "q": 2, "a21": 3 if n2 else None,
                        "delays": len(model_out) - 1}
        else:
            self._mo = {"a11": 0, "b1": 1, "q": 2, "a21": 3 if n2 else None,
                        "b2": 4 if n2 else None}
        model = ca.Function("batch_model", [p], model_out)
        # the general path checks the model before computing the delayed vectors, with the
        # largest magnitude of its entries (finite if they all are) and the delays alone; the
        # whole model only for the designs that need it (numpy's delayed vectors, the robust
        # path)
        head = (ca.Function("batch_head", [p], [
            _peak(ca.vertcat(*[ca.vec(m) for m in model_out])), model_out[self._mo["delays"]]])
            if self._general else None)
        p0 = np.array([[numeric[k]] for k in kernel_varying])
        out0 = _Replay(model)(p0)
        A11_0 = np.zeros((n1, n1))
        A11_0[self._a11_at] = out0[0][:, 0]
        # a constant diagonal similarity (balancing at the representative design) that makes
        # the stability certificate scale-free: P solves A11 P + P A11ᵀ + D² = 0
        self._balance = np.asarray(scipy.linalg.matrix_balance(
            A11_0, permute=False, separate=True)[1][0], dtype=float)
        if n2:
            eig22 = lam
            self._lam22_abs = float(np.max(np.abs(eig22)))
            self._lam22_re = float(np.min(-eig22.real))
        else:
            self._lam22_abs, self._lam22_re = 0.0, math.inf
        self._noise_template = (tuple(noise.channels), tuple(noise.sources),
                                tuple(tuple(r) for r in noise.intensity))
        self._n_channels = len(cols)

        # --- robust path: indices of X (used entries only) ---------------------------------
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
        indices_function = ca.Function("batch_indices", [p, ca.vec(Xs)[used]], [expr])

        # the unknowns X[i, j], i <= j, of each diagonal block (the split's X_eo is zero)
        pairs = [(i, j) for lo, hi in self._blocks for i in range(lo, hi) for j in range(i, hi)]
        ne = len(pairs)
        number = np.full((n1, n1), -1, dtype=int)
        for e, (i, j) in enumerate(pairs):
            number[i, j] = number[j, i] = e
        column = {at: c for c, at in enumerate(a11_at)}
        rows, cols_ = [], []
        for e, (k, l) in enumerate(pairs):
            for m in range(n1):
                if (k, m) in column:  # A[k, m] X[m, l]
                    rows.append(e * ne + number[m, l])
                    cols_.append(column[k, m])
                if (l, m) in column:  # X[k, m] A[l, m]
                    rows.append(e * ne + number[k, m])
                    cols_.append(column[l, m])
        if (number[tuple(np.array(a11_at).T)] < 0).any():
            raise ModelError("batch evaluation: the vehicle block couples its diagonal blocks")
        self._lyap = scipy.sparse.csr_matrix(
            (np.ones(len(rows)), (rows, cols_)), shape=(ne * ne, len(a11_at)))
        self._pairs = np.array(pairs)
        self._number = number
        # weights of the Frobenius norms of D⁻¹ A11 D and D⁻¹ P D⁻¹ (stability certificate)
        bal = self._balance
        self._a11_weight = np.array([(bal[j] / bal[i]) ** 2 for i, j in a11_at])
        self._p_weight = np.array([(1.0 if i == j else 2.0) / (bal[i] * bal[j]) ** 2
                                   for i, j in pairs])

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
        d2 = self._balance ** 2
        fast_inputs = [p]
        self._delay_function = None
        #: ``nu`` at or below which the delay kernel's g1 is accurate
        self._delay_target = lyapunov.PADE_TARGET
        if self._general:
            # Q = Σ_{j,l} I_jl G_jl (regenopt.lyapunov): the delayed vectors e^{A d} B_j enter
            # as inputs (their vehicle part g1, computed per design by lyapunov.expm_times_batch)
            # channel pairs from independent sources (the full car's common and difference
            # tracks) are uncorrelated whatever their delays
            self._uncorrelated = {
                (j, l) for j in range(len(noise.channels)) for l in range(len(noise.channels))
                if noise.intensity[noise.sources[j]][noise.sources[l]] == 0.0}
            terms, self._delayed = _noise_terms(noise, delays, numeric_delays=[
                float(v) for v in out0[self._mo["delays"]][:, 0]])
            G1 = ca.SX.sym("g1", n1 * len(self._delayed))
            fast_inputs.append(G1)
            b1 = [system.B[:n1, c] for c in cols]
            if (len(self._delayed) == 1 and len(self._blocks) == 1
                    and n1 <= self.DELAY_GRAPH_STATES):
                # g1 = e^{A11 τ} b1 as a compiled kernel of p too (module Notes): the Padé
                # approximant as a graph, the squarings in a loop of the kernel
                ((j, l),) = self._delayed
                self._delay_function = lyapunov.expm_times_iteration(
                    A[:n1, :n1], delays[l] - delays[j], ca.densify(b1[j]), self._balance,
                    self.DELAY_SQUARINGS, [p])
                self._delay_target = lyapunov.PADE7_TARGET
            elif self._delayed and max(hi - lo for lo, hi in self._blocks) <= \
                    self.DELAY_GRAPH_STATES:
                # g1 = e^{A11 τ} b1 as a graph of p too, for the compiled kernel (module
                # Notes), one exponential per diagonal block (A11 is block diagonal where it
                # is split; a channel with no part in a block has a zero part there)
                g_all, nu_all = [], []
                for j, l in self._delayed:
                    g_parts, nu_j = [], ca.SX(0)
                    for (lo, hi), channels in zip(self._blocks, self._block_channels):
                        if j not in channels:
                            g_parts.append(ca.SX.zeros(hi - lo, 1))
                            continue
                        g_h, nu_h = lyapunov.expm_times_casadi(
                            A[lo:hi, lo:hi], delays[l] - delays[j], ca.densify(b1[j][lo:hi]),
                            self._balance[lo:hi], self.DELAY_SQUARINGS)
                        g_parts.append(g_h)
                        nu_j = ca.fmax(nu_j, nu_h)
                    g_all.append(ca.vertcat(*g_parts))
                    nu_all.append(nu_j)
                self._delay_function = ca.Function(
                    "batch_delay", [p], [ca.vertcat(*g_all), ca.vertcat(*nu_all)])
            g1 = [G1[t * n1:(t + 1) * n1] for t in range(len(self._delayed))]

            def part(spec: tuple[str, int]) -> Any:
                return b1[spec[1]] if spec[0] == "B" else g1[spec[1]]

            Q11 = ca.SX(n1, n1)
            for w, u, v in terms:
                Q11 = Q11 + w * ca.mtimes(part(u), part(v).T)
            rhs = [[-q * Q11[k, l], ca.SX(-d2[k] if k == l else 0.0)] for k, l in pairs]
        else:
            rhs = [[-q * Bw[k] * Bw[l], ca.SX(-d2[k] if k == l else 0.0)] for k, l in pairs]
        if self._general:
            # eliminate the balanced equations (unknowns X[k, l] / (d_k d_l), equation (k, l)
            # divided by d_k d_l; d powers of 2, so exact): the pivots are chosen on a
            # well-scaled matrix
            dd = np.array([d2[k] ** 0.5 * d2[l] ** 0.5 for k, l in pairs])
            # the balanced operator is that of D⁻¹ A11 D (entry (e, u) = op[e][u] d_u / d_e,
            # every term of an entry with the same power of 2): one product per entry of A11
            # instead of one per entry of the operator
            bal = self._balance
            A11b = {(k, m): A11s[k, m] * float(bal[m] / bal[k]) for k, m in a11_at}
            op_b = [[ca.SX(0) for _ in range(ne)] for _ in range(ne)]
            for r, c, times in zip(coo.row, coo.col, coo.data):
                e, u = divmod(int(r), ne)
                op_b[e][u] = op_b[e][u] + float(times) * A11b[a11_at[int(c)]]
            sol_b = _sparse_solve(op_b, op0 * (dd[None, :] / dd[:, None]),
                                  [[r_ * float(1.0 / dd[e]) for r_ in rhs[e]]
                                   for e in range(ne)], self.PIVOT_THRESHOLD)
            sol = [[x_ * float(dd[e]) for x_ in sol_b[e]] for e in range(ne)]
        else:
            sol = _sparse_solve(op, op0, rhs)
        # the parts of the graph, for instruction_breakdown (not kept by cached_evaluator)
        parts: dict[str, list[Any]] = {"model": list(model_out),
                                       "X11": [row[0] for row in sol],
                                       "P": [row[1] for row in sol]}
        X11 = ca.SX(n1, n1)
        P11 = ca.SX(n1, n1)
        for i in range(n1):
            for j in range(n1):
                if number[i, j] >= 0:
                    X11[i, j] = sol[number[i, j]][0]
                    P11[i, j] = sol[number[i, j]][1]
        X = ca.SX(n, n)
        X[:n1, :n1] = X11
        fast_out = [ca.vertcat(*[P11[i, j] for i, j in pairs]),
                    ca.vertcat(*[X11[i, j] for i, j in pairs])]
        self._solve_checks: list[tuple[float, float]] = []
        self._amplification_checks = 0
        if n2:
            A21 = A[n1:, :n1]
            # the constant linear map Q22 -> X22 of the filter block, X22 = K(Q22)
            K = np.real(np.einsum("ai,bj,ij,ic,jd->abcd", V, V,
                                  -1.0 / (lam[:, None] + lam[None, :]), self._Vinv,
                                  self._Vinv, optimize=True))

            def shifted_solve(i: int, columns: list[Any], *, transpose: bool = False,
                              sign: float = 1.0) -> list[tuple[Any, Any]]:
                """(M + μ I)⁻¹ c for real columns c, M = A11 (or A11ᵀ), μ = sign·λ_i; real
                form when μ is complex. Returns (real part, imaginary part) per column."""
                solved = _shifted_solve(i, columns, transpose=transpose, sign=sign)
                parts.setdefault("shifted solves", []).extend(
                    v for pair in solved for v in pair)
                return solved

            def _shifted_solve(i: int, columns: list[Any], *, transpose: bool,
                               sign: float) -> list[tuple[Any, Any]]:
                mu = sign * lam[i]
                a, b = mu.real, mu.imag
                Mt = A11s.T if transpose else A11s
                M0 = A11_0.T if transpose else A11_0
                shifted = [[Mt[r, c] + (a if r == c else 0.0) for c in range(n1)]
                           for r in range(n1)]
                if b == 0.0:
                    y = _sparse_solve(shifted, M0 + a * np.eye(n1),
                                      [[col[r] for col in columns] for r in range(n1)])
                    return [(ca.vertcat(*[v[k] for v in y]), ca.SX.zeros(n1, 1))
                            for k in range(len(columns))]
                if self._general:
                    # complex arithmetic: half the operations of the real form
                    Mc = [[(shifted[r][c], ca.SX(b) if r == c else ca.SX(0))
                           for c in range(n1)] for r in range(n1)]
                    yc = _sparse_solve_complex(Mc, M0 + mu * np.eye(n1),
                                               [[col[r] for col in columns]
                                                for r in range(n1)])
                    return [(ca.vertcat(*[v[k][0] for v in yc]),
                             ca.vertcat(*[v[k][1] for v in yc])) for k in range(len(columns))]
                Msx = [[ca.SX(0) for _ in range(2 * n1)] for _ in range(2 * n1)]
                for r in range(n1):
                    for c in range(n1):
                        Msx[r][c] = Msx[r + n1][c + n1] = shifted[r][c]
                    Msx[r][r + n1] = ca.SX(-b)
                    Msx[r + n1][r] = ca.SX(b)
                Mn = np.block([[M0 + a * np.eye(n1), -b * np.eye(n1)],
                               [b * np.eye(n1), M0 + a * np.eye(n1)]])
                y = _sparse_solve(Msx, Mn, [[col[r] for col in columns] for r in range(n1)]
                                  + [[ca.SX(0) for _ in columns] for r in range(n1)])
                return [(ca.vertcat(*[v[k] for v in y[:n1]]),
                         ca.vertcat(*[v[k] for v in y[n1:]])) for k in range(len(columns))]

            def residual(i: int, z_re: Any, z_im: Any, rhs_re: Any, *, transpose: bool = False,
                         sign: float = 1.0) -> list[Any]:
                """[residual, solution, right-hand side] of one shifted solve."""
                mu = sign * lam[i]
                a, b = mu.real, mu.imag
                Mt = A11s.T if transpose else A11s
                res = ca.vertcat(ca.mtimes(Mt, z_re) + a * z_re - b * z_im - rhs_re,
                                 ca.mtimes(Mt, z_im) + a * z_im + b * z_re)
                self._solve_checks.append((float(abs(mu)), 0.0))
                parts.setdefault("shifted residuals", []).append(res)
                return [res, ca.vertcat(z_re, z_im), rhs_re]

            if self._general:
                need_x21 = any((r < n1) != (c < n1) for r, c in zip(*self._x_at))
                X21, X22, checks, amps = _general_filter_blocks(
                    system, groups, n1, n2, K, self._Vinv, self._rep_V, self._reps,
                    self._pole_group, lam, X11, q, terms, self._delayed, b1, g1, delays,
                    shifted_solve, residual, need_x21, original, parts)
                fast_out += checks
                self._amplification_checks = len(amps)
                fast_out += amps
                X[n1:, n1:] = X22
                X[n1:, :n1] = X21
                X[:n1, n1:] = X21.T
                self._cross_check = "shifted"
                self._lam_peak = float(np.max(np.abs(lam)))
            else:
                X21 = ca.SX(n2, n1)
                B1, B2 = Bw[:n1], Bw[n1:]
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
                        ((z_re, z_im),) = shifted_solve(int(i), [h])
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
                        y_re, y_im = _complex_solve(shifted_solve, int(i),
                                                    ca.mtimes(ca.DM(s.real).T, R).T,
                                                    ca.mtimes(ca.DM(s.imag).T, R).T)
                        X21 = X21 + ca.mtimes(ca.DM(wV.real), y_re.T) - ca.mtimes(
                            ca.DM(wV.imag), y_im.T)
                    Q22 = ca.mtimes(A21, X21.T)
                    Q22 = Q22 + Q22.T + q * ca.mtimes(B2, B2.T)
                    q_at = [(c, d) for c in range(n2) for d in range(c, n2)
                            if not Q22[c, d].is_zero()]
                    for a in range(n2):
                        for b in range(a, n2):
                            # X22[a, b] over the nonzero Q22[c, d], c <= d (Q22 symmetric)
                            terms_ = [(K[a, b, c, d] + (K[a, b, d, c] if c != d else 0.0))
                                      * Q22[c, d] for c, d in q_at]
                            X[n1 + a, n1 + b] = X[n1 + b, n1 + a] = (
                                ca.sum1(ca.vertcat(*terms_)) if terms_ else 0.0)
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
                    cross = (ca.mtimes(ca.DM(self._A22), X21) + ca.mtimes(X21, A11s.T) + R)
                    fast_out += [ca.vec(cross), ca.vec(X21), ca.vec(R)]
        # residuals of the vehicle block (X11 and the stability certificate P)
        res_x = [sum((op[e][u] * sol[u][0] for u in range(ne) if not op[e][u].is_zero()),
                     ca.SX(0)) - rhs[e][0] for e in range(ne)]
        res_p = [sum((op[e][u] * sol[u][1] for u in range(ne) if not op[e][u].is_zero()),
                     ca.SX(0)) - rhs[e][1] for e in range(ne)]
        fast_idx = indices_from_covariance(system, X, backend="casadi")
        checks = self._check_expressions(model_out, fast_out, res_x, res_p, rhs, q)
        parts["vehicle residuals"] = res_x + res_p
        if n2:      # the entries of X22 the indices read
            parts["filter block"] = [X[int(r), int(c)] for r, c in zip(*self._x_at)
                                     if r >= n1 and c >= n1]
        parts["indices"] = list(fast_idx.values())
        parts["checks"] = checks
        self._graph_parts = (fast_inputs, parts)
        self.n_checks = len(checks)
        graph_out = [ca.vertcat(*checks), ca.vertcat(*fast_idx.values())]
        fast = ca.Function("batch_fast", fast_inputs, graph_out)
        if fast.n_instructions() <= self.AUTO_COMPILE_INSTRUCTIONS:
            # common subexpressions once (CasADi's cse: the same operations on the same
            # operands, so the same numbers): the peaks and products the checks and the index
            # formulas build more than once (half car: 29 753 instructions instead of
            # 31 910, quarter car 3 539 instead of 3 780; 0.2 s for the half car). Not for
            # larger graphs: the full car's 409 620 took 12 s more to build for 4 % fewer.
            fast = ca.Function("batch_fast", fast_inputs, ca.cse(graph_out))
        self._functions = {"model": model, "fast": fast, "indices": indices_function,
                           **({"head": head} if head is not None else {})}
        self._compiled_only = ({} if self._delay_function is None
                               else {"delay": self._delay_function})
        #: Instructions of the expression graph evaluated per design (parameters -> indices).
        self.n_instructions = fast.n_instructions()
        #: Instructions of the kernel of the delayed vectors' vehicle parts (compiled only; 0
        #: without a delayed input or for blocks of more than :attr:`DELAY_GRAPH_STATES`
        #: states). One delayed channel and one block (the half car): the Padé approximant,
        #: one squaring (run in a loop, per design about as many times as it needs, at most
        #: :attr:`DELAY_SQUARINGS`; :meth:`regenopt.compiled.Iteration.n_instructions`) and
        #: the product with b1; else the graph with every squaring, masked.
        from .compiled import Iteration

        self.n_delay_instructions = (
            0 if self._delay_function is None
            else int(self._delay_function.n_instructions(1))
            if isinstance(self._delay_function, Iteration)
            else self._delay_function.n_instructions())
        self._threads = threads
        self.metadata: dict[str, str]
        # "auto": a kernel compiled before, else the replay until a batch large enough to
        # gain from compiling comes (and only for graphs that compile in seconds)
        self._compile_pending = False
        kernels = None
        if backend == "auto":
            self.metadata, kernels = _kernels(self._functions, backend, threads,
                                              cached_only=True,
                                              compiled_only=self._compiled_only)
            if kernels is None:
                size = self.n_instructions + self.n_delay_instructions
                if size > self.AUTO_COMPILE_INSTRUCTIONS:
                    self.metadata["detail"] = (
                        f"{self.metadata['detail']}; a graph of {size} instructions (over "
                        f"{self.AUTO_COMPILE_INSTRUCTIONS}) is compiled only with "
                        "backend='compiled' (it takes minutes, once per machine)")
                else:
                    self._compile_pending = True
                    self.metadata["detail"] = (
                        f"{self.metadata['detail']}; compiled at the first batch of "
                        f"{self.AUTO_COMPILE_DESIGNS} designs or more")
                kernels = {name: _Replay(f) for name, f in self._functions.items()}
        if kernels is None:
            self.metadata, kernels = _kernels(self._functions, backend, threads,
                                              compiled_only=self._compiled_only)
        self._set_kernels(kernels)

    #: Largest vehicle block (n1 states) whose delayed vectors e^{A11 τ} b1 are also a graph
    #: of the parameters, compiled with the rest (about 2 n1³ instructions per squaring;
    #: above it numpy's batched products on the whole matrices do the work faster).
    DELAY_GRAPH_STATES = 16
    #: Squarings of that graph: designs with ‖D⁻¹ A11 D τ‖₁ up to 0.5 · 2^16 (e.g. an
    #: electrical pole of 3e5 1/s at τ = 0.1 s); numpy computes the others.
    DELAY_SQUARINGS = 16

    #: ``backend="auto"`` compiles (once; then cached) at the first batch of at least this
    #: many designs: smaller batches gain less than compiling costs (1-4 s).
    AUTO_COMPILE_DESIGNS = 2000
    #: ``backend="auto"`` compiles graphs of at most this many instructions, the delayed
    #: vectors' graph included (measured with GCC at a load average of 5-7 on 2 cores: the
    #: quarter car's 3 800, a few seconds; the half car's 35 000 + 43 000, 31 s, and with
    #: the delayed vectors' loop kernel 35 000 + 12 000, 17-19 s at a load of 2-3 (24 s
    #: before in the same conditions); the full car's 427 000 only with
    #: ``backend="compiled"``, minutes).
    AUTO_COMPILE_INSTRUCTIONS = 100000

    def _set_kernels(self, kernels: Mapping[str, Any]) -> None:
        self._model, self._fast, self._indices = (kernels[k] for k in ("model", "fast",
                                                                       "indices"))
        self._delay = kernels.get("delay")
        self._head = kernels.get("head")

    #: The parts of the main graph in the order :meth:`instruction_breakdown` adds them.
    GRAPH_PARTS = ("model", "X11", "P", "vehicle residuals", "shifted solves",
                   "shifted residuals", "g2", "filter block", "indices", "checks")

    def instruction_breakdown(self) -> dict[str, int]:
        """Instructions of the main graph by part, as built here (not for an evaluator
        loaded by :func:`cached_evaluator`).

        The parts, added in the order of :attr:`GRAPH_PARTS` (those a structure has):
        ``model``, the entries of A11, B1, q, A21 and the delays from the parameters (inputs
        included); ``X11``, the sparse elimination of the vehicle block's Lyapunov system
        with its first right-hand side; ``P``, its second one (the stability certificate);
        ``vehicle residuals``, the residuals of both; ``shifted solves``, the solves with
        A11 ± λ_i I (or their transposes) per filter pole; ``shifted residuals``, their
        residuals; ``g2``, the filter parts of the delayed vectors in the filter's
        eigenbasis (ω); ``filter block``, the γ_f = X21 c_fᵀ of every filter and the
        entries of X22 the indices read; ``indices``, the registry's formulas on X;
        ``checks``, the peaks, relative residuals, amplification, LDLᵀ pivots of P and the
        norms of the certificate.

        Returns
        -------
        dict of str to int
            Per part the instructions it adds to the graph of the parts before it (CasADi's
            common subexpression elimination applied to the whole, as for the graph that
            runs, the output instructions not counted), and ``total``: the graph that runs
            (:attr:`n_instructions`, its outputs included).

        Raises
        ------
        ModelError
            For an evaluator loaded from the graph cache (its parts are not stored).
        """
        import casadi as ca

        if not hasattr(self, "_graph_parts"):
            raise ModelError("instruction_breakdown needs an evaluator built in this process "
                             "(BatchEvaluator(...)); the graph cache does not store the parts")
        inputs, parts = self._graph_parts
        counts: dict[str, int] = {}
        exprs: list[Any] = []
        before = 0
        for name in self.GRAPH_PARTS:
            if name not in parts:
                continue
            exprs += [ca.vec(ca.densify(ca.SX(e))) for e in parts[name]]
            f = ca.Function("part", inputs, ca.cse([ca.vertcat(*exprs)]))
            size = f.n_instructions() - f.nnz_out(0)
            counts[name] = size - before
            before = size
        counts["total"] = int(self.n_instructions)
        return counts

    def _check_expressions(self, model_out: list[Any], fast_out: list[Any], res_x: list[Any],
                           res_p: list[Any], rhs: list[list[Any]], q: Any) -> list[Any]:
        """The fast path's checks as expressions (so that the replay and the compiled kernel
        compute them alike, inside the graph).

        Returns [model, worst, amplification, pivot, max|P|, ‖Ã‖, ‖P̃‖]: ``model`` is the
        largest magnitude of the model's entries (finite if they all are); ``worst`` the largest relative residual of the
        vehicle block, the certificate P and the cross-block solves, each measured against the
        size of the terms of its equation, max|A| max|X| + max|right-hand side|;
        ``amplification`` the largest ‖D (A11ᵀ - λ I)⁻¹ c‖ (|Ã| + |λ|)/‖D c‖ of the
        delayed vectors' solves (max norms, |Ã| the largest entry of Ã = D⁻¹ A11 D; 0
        without them); ``pivot`` the smallest LDLᵀ pivot of P; and the
        Frobenius norms of D⁻¹ A11 D and D⁻¹ P D⁻¹. NaN propagates
        through every maximum and minimum, so a NaN anywhere means a recomputation.
        """
        import casadi as ca

        peak = _peak
        a11 = peak(model_out[0])
        P, X11 = fast_out[0], fast_out[1]
        if self._general:
            rhs_peak = peak(ca.vertcat(*[r_[0] for r_ in rhs]))
        else:
            rhs_peak = q * peak(model_out[1]) ** 2
        worst = ca.fmax(peak(ca.vertcat(*res_x)) / (2 * a11 * peak(X11) + rhs_peak),
                        peak(ca.vertcat(*res_p)) / (2 * a11 * peak(P)
                                                    + float(np.max(self._balance ** 2))))
        amplification = ca.SX(0)
        rest = fast_out[2:]
        if self._general:
            k = 0
            for mu, _ in self._solve_checks:
                res, z, rhs_ = rest[k], rest[k + 1], rest[k + 2]
                worst = ca.fmax(worst, peak(res) / ((mu + a11) * peak(z) + peak(rhs_)))
                k += 3
            # in the balanced coordinates, where g1 is computed and the elimination rounds
            # (scaling by powers of 2 changes neither): (Ãᵀ - λ I)(D z) = D c, Ã = D⁻¹ A11 D
            bal = self._balance
            rows, cols = self._a11_at
            a11_b = peak(ca.densify(model_out[0]) * ca.DM(bal[cols] / bal[rows]))
            for _ in range(self._amplification_checks // 2):
                z, rhs_ = rest[k], rest[k + 1]
                amplification = ca.fmax(amplification, peak(z * ca.DM(np.r_[bal, bal]))
                                        * (a11_b + self._lam_peak) / peak(rhs_ * ca.DM(bal)))
                k += 2
        elif self.n2 and self._cross_check == "shifted":
            res, z, h = rest[0], rest[1], rest[2]
            worst = ca.fmax(worst, peak(res) / ((self._lam_peak + a11) * peak(z) + peak(h)))
        elif self.n2:
            cross, X21, R = rest[0], rest[1], rest[2]
            scale = (float(np.max(np.abs(self._A22))) + a11) * peak(X21) + peak(R)
            worst = ca.fmax(worst, peak(cross) / scale)
        # LDLᵀ pivots of P: a pivot <= 0 (or NaN) decides "not positive definite" whatever
        # comes after it, so the later divisions by it need no guard
        d: list[Any] = []
        for lo, hi in self._blocks:   # P is block diagonal where the model is split
            m = hi - lo
            Pm = [[P[int(self._number[lo + i, lo + j])] for j in range(m)] for i in range(m)]
            Lm = [[ca.SX(0) for _ in range(m)] for _ in range(m)]
            db: list[Any] = []
            for k in range(m):
                db.append(Pm[k][k] - sum((Lm[k][j] ** 2 * db[j] for j in range(k)), ca.SX(0)))
                for i in range(k + 1, m):
                    Lm[i][k] = (Pm[i][k] - sum((Lm[i][j] * Lm[k][j] * db[j] for j in range(k)),
                                               ca.SX(0))) / db[k]
            d += db
        pivot = d[0]
        for dk in d[1:]:
            pivot = ca.fmin(pivot, dk)
        # Frobenius norms from the stored entries: the structural nonzeros of A11 and the
        # upper triangle of P (off-diagonal entries twice)
        a11v = ca.densify(model_out[0])
        nA = ca.sqrt(ca.sum1(a11v * a11v * ca.DM(self._a11_weight)))
        nP = ca.sqrt(ca.sum1(P * P * ca.DM(self._p_weight)))
        finite = peak(ca.vertcat(*[ca.vec(m) for m in model_out]))
        return [finite, worst, amplification, pivot, peak(P), nA, nP]

    #: Bound on the stability certificate (module Notes) below which the fast path's verdict
    #: is final; 1e-2 of both 1/STABILITY_MARGIN and SPREAD_WARN of regenopt.lyapunov.
    CERTIFICATE_LIMIT = 1e-2 * min(1.0 / lyapunov.STABILITY_MARGIN, lyapunov.SPREAD_WARN)
    #: Largest amplification ‖D (A11ᵀ - λ I)⁻¹ c‖ (|Ã| + |λ|)/‖D c‖ (Ã = D⁻¹ A11 D, the
    #: balanced coordinates; a lower bound of the condition number of Ãᵀ - λ I) accepted for
    #: the filter part of a delayed vector (a filter pole near a vehicle pole); above it the
    #: design is recomputed.
    AMPLIFICATION_LIMIT = 1e6

    def _verdicts(self, checks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fast-path stability verdicts, whether they are certain, and the designs to
        recompute, from the checks of :meth:`_check_expressions` (7, N).

        With Ã = D⁻¹ A11 D and P̃ = D⁻¹ P D⁻¹ (Ã P̃ + P̃ Ãᵀ + I = 0) every eigenvalue λ of A11
        has |λ| <= ‖Ã‖ and, if P̃ > 0, -Re λ >= 1/(2 ‖P̃‖) (Frobenius norms): the damping
        ratio of each mode is at least κ⁻¹, κ = 2 ‖Ã‖ ‖P̃‖, and the eigenvalue spread of A
        (the filter's poles included) at most max(‖Ã‖, max|λ22|) / min(1/(2‖P̃‖), min -Re λ22).
        Both below :attr:`CERTIFICATE_LIMIT` (1e8): stable by the rule of
        :mod:`regenopt.lyapunov`, not stiff. P indefinite with κ below it: unstable (by the
        inertia theorem, A11 has an eigenvalue with Re λ > 0). Anything else is uncertain and
        goes to :func:`regenopt.lyapunov.stability` per design.
        """
        worst, amplification, pivot, p_peak, nA, nP = checks[1:7]
        redo = ~(worst <= self.RESIDUAL_TOLERANCE) | ~(amplification <= self.AMPLIFICATION_LIMIT)
        pd = (pivot > 0.0) & np.isfinite(p_peak)
        kappa = 2.0 * nA * nP
        spread = np.maximum(nA, self._lam22_abs) / np.minimum(0.5 / nP, self._lam22_re)
        limit = self.CERTIFICATE_LIMIT
        certain = (kappa <= limit) & (~pd | (spread <= limit))
        return pd & certain, certain, redo

    def _full_A(self, out: list[np.ndarray], j: int) -> np.ndarray:
        """The numeric state matrix of design j (from the model outputs)."""
        n1, n = self.n1, self.n1 + self.n2
        A = np.zeros((n, n))
        A11 = np.zeros((n1, n1))
        A11[self._a11_at] = out[0][:, j]
        A[:n1, :n1] = A11
        if self.n2:
            A21 = np.zeros((self.n2, n1))
            if self._a21_at is not None:
                A21[self._a21_at] = out[self._mo["a21"]][:, j]
            A[n1:, :n1] = A21
            A[n1:, n1:] = self._A22
        return A

    def _robust(self, out: list[np.ndarray], idx: np.ndarray,
                certified: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Covariances of designs ``idx`` by the robust path, with the verdicts of
        :func:`regenopt.lyapunov.stability`: (X (n, n, K), stable, too stiff, spread).

        ``certified`` (K,) marks designs the stability certificate has already found stable
        and not stiff, with residuals that pass (:meth:`_verdicts`; recomputed for the
        amplification check): their verdict stands (the rule's, by the certificate), spread
        NaN (not computed, below :attr:`CERTIFICATE_LIMIT`).

        BLAS runs on one thread meanwhile, as in :func:`regenopt.lyapunov.covariance` (small
        matrices; on a busy machine threaded BLAS makes the half car's e^{Aτ} a hundred
        times slower)."""
        with lyapunov._one_blas_thread():
            return self._robust_blocks(out, idx, certified)

    def _robust_blocks(self, out: list[np.ndarray], idx: np.ndarray,
                       certified: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = self.n1 + self.n2
        sub = [o[:, idx] for o in out]
        K = len(idx)
        certified = np.zeros(K, dtype=bool) if certified is None else certified
        stable, spread = np.ones(K, dtype=bool), np.full(K, np.nan)
        for k in np.flatnonzero(~certified):
            verdict = lyapunov.stability(self._full_A(sub, k))
            stable[k], spread[k] = verdict.stable, verdict.spread
        stiff = stable & (spread > lyapunov.SPREAD_LIMIT)
        ok = stable & ~stiff
        X = np.repeat(np.eye(n)[:, :, None], K, axis=2)
        if not ok.any():
            return X, stable, stiff, spread
        if self._general:
            channels, sources, intensity = self._noise_template
            n_ch = self._n_channels
            b1 = sub[self._mo["b1"]].reshape(n_ch, self.n1, K)
            dl = sub[self._mo["delays"]]
            q = sub[self._mo["q"]][0]
            for k in np.flatnonzero(ok):
                B = np.zeros((n, n_ch))
                B[:self.n1] = b1[:, :, k].T
                system = types.SimpleNamespace(
                    A=self._full_A(sub, k), B=B, noise_columns=list(range(n_ch)),
                    noise=NoiseInputs(channels=channels, sources=sources,
                                      delays=tuple(float(x) for x in dl[:, k]),
                                      intensity=intensity))
                Q = lyapunov.noise_intensity(system)
                X[:, :, k] = float(q[k]) * lyapunov.solve_unit(system.A, Q)
        else:
            Xo = self._covariance([o[:, ok] for o in sub], int(ok.sum()))
            X[:, :, ok] = Xo
        return X, stable, stiff, spread

    def _covariance(self, out: list[np.ndarray], N: int) -> np.ndarray:
        """State covariances X (n, n, N) block by block of stable designs (one noise input)."""
        n1, n2 = self.n1, self.n2
        A11 = np.zeros((n1, n1, N))
        A11[self._a11_at] = out[0]
        B1 = out[1]
        q = out[2][0]
        ne = len(self._pairs)
        op = (self._lyap @ out[0]).reshape(ne, ne, N)
        k_idx, l_idx = self._pairs[:, 0], self._pairs[:, 1]
        rhs = np.empty((ne, 1, N))
        rhs[:, 0] = -q * B1[k_idx] * B1[l_idx]
        sol = _solve(op, rhs)
        X11 = sol[self._number, 0]
        X = np.empty((n1 + n2, n1 + n2, N))
        X[:n1, :n1] = X11
        if not n2:
            return X
        A21 = np.zeros((n2, n1, N))
        if self._a21_at is not None:
            A21[self._a21_at] = out[3]
        B2 = out[4]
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
        return X

    def _delayed_vectors(self, out: list[np.ndarray] | None, arrays: Mapping[str, np.ndarray],
                         P: np.ndarray, rows: np.ndarray | None = None,
                         delays: np.ndarray | None = None) -> np.ndarray:
        """The vehicle parts g1 = e^{A11 τ} b1 of the delayed vectors, (n1 · count, N): by the
        compiled kernel of :func:`regenopt.lyapunov.expm_times_iteration` (one delayed
        channel, one block) or the graph of :func:`regenopt.lyapunov.expm_times_casadi` (the
        blocks of the mirror split) where it is compiled (a design it does not cover,
        ``nu > 0.5`` or a non-finite g1, by numpy), else by
        :func:`regenopt.lyapunov.expm_times_batch`. ``out`` are the model's outputs for the
        kernel inputs ``P``, or None with their ``delays`` given: the model is then evaluated
        for the designs numpy computes only; ``rows`` the designs' numbers (messages)."""
        n1 = self.n1
        N = P.shape[1]
        dl = out[self._mo["delays"]] if out is not None else delays
        pairs = {(j, l) for j in range(dl.shape[0]) for l in range(dl.shape[0])}
        for j, l in pairs:
            if (j, l) in self._uncorrelated:
                continue
            diff = dl[l] - dl[j]
            if (j, l) in self._delayed:
                bad = ~(diff > 0.0) | ~np.isfinite(diff)
            elif (l, j) in self._delayed:
                continue
            else:
                bad = diff != 0.0
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                k = i if rows is None else int(rows[i])
                desc = ", ".join(f"{name}={arrays[name][k]:g}" for name in self.varying)
                raise ParameterError(
                    f"design {k} ({desc}) gives input delays {dl[:, i].tolist()} s; the "
                    "delays must keep their order and sign (speed, a and b > 0)")
        count = len(self._delayed)
        if self._delay is not None:
            G, nu = self._delay(P)
            redo = ~(nu <= self._delay_target) | ~np.isfinite(G).reshape(
                count, n1, N).all(axis=1)
        else:
            G = np.empty((n1 * count, N))
            redo = np.ones((count, N), dtype=bool)
        if not redo.any():
            return G
        need = np.flatnonzero(redo.any(axis=0))
        sub = (self._model(P[:, need]) if out is None
               else out if need.size == N else [o[:, need] for o in out])
        A11 = np.zeros((n1, n1, need.size))
        A11[self._a11_at] = sub[0]
        A11 = np.ascontiguousarray(np.transpose(A11, (2, 0, 1)))
        b1 = sub[self._mo["b1"]].reshape(self._n_channels, n1, need.size)
        redo, dl = redo[:, need], dl[:, need]
        # pairs with the same delay (the full car's common and difference tracks) share one
        # exponential
        groups: list[tuple[np.ndarray, list[int]]] = []
        for t, (j, l) in enumerate(self._delayed):
            tau = dl[l] - dl[j]
            for tau_g, members in groups:
                if np.array_equal(tau_g, tau):
                    members.append(t)
                    break
            else:
                groups.append((tau, [t]))
        for tau, members in groups:
            at = np.flatnonzero(redo[members].any(axis=0))
            if not at.size:
                continue
            # per diagonal block of A11 (the halves of the mirror split), only the channels
            # with a part in it
            for (lo, hi), channels in zip(self._blocks, self._block_channels):
                here = [t for t in members if self._delayed[t][0] in channels]
                for t in members:
                    if t not in here:
                        G[t * n1 + lo:t * n1 + hi, need[at]] = 0.0
                if not here:
                    continue
                b = np.stack([b1[self._delayed[t][0]][lo:hi, at].T for t in here], axis=2)
                g = lyapunov.expm_times_batch(
                    np.ascontiguousarray(A11[at][:, lo:hi, lo:hi]), tau[at], b,
                    self._balance[lo:hi])
                for k, t in enumerate(here):
                    G[t * n1 + lo:t * n1 + hi, need[at]] = g[:, :, k].T
        return G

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
        extra: dict[str, str] = {}
        if self._split is None:
            values, stable, too_stiff, spread = self._evaluate(P, arrays, np.arange(N))
        else:
            # rows whose varying parameters equal their mirror images' go through the split
            # kernel (one symbol for both sides), the others through the full one
            symmetric = np.ones(N, dtype=bool)
            for name, image in self._tie.items():
                symmetric &= arrays[name] == arrays[image]
            values = np.empty((len(self.index_names), N))
            stable, too_stiff = np.empty(N, dtype=bool), np.empty(N, dtype=bool)
            spread = np.empty(N)
            parts = [(self, symmetric, self._kernel_rows)]
            if not symmetric.all():
                parts.append((self._full(), ~symmetric, list(range(len(self.varying)))))
            for kernel, rows, inputs in parts:
                at = np.flatnonzero(rows)
                if at.size:
                    values[:, at], stable[at], too_stiff[at], spread[at] = kernel._evaluate(
                        P[inputs][:, at], arrays, at)
            extra["mirror_rows"] = (f"{int(symmetric.sum())} split, "
                                    f"{int((~symmetric).sum())} full")
            if not symmetric.all():
                extra["full_path"] = self._full_evaluator.metadata["path"]
                extra["full_detail"] = self._full_evaluator.metadata["detail"]
        # after the evaluation: a kernel compiled at this batch ("auto") is what ran
        metadata = {**self.metadata, **extra}
        if np.isnan(values).any():
            j = int(np.flatnonzero(np.isnan(values).any(axis=0))[0])
            bad = [k for k, v in zip(self.index_names, values[:, j]) if np.isnan(v)]
            raise ModelError(f"design {j} gives NaN for {', '.join(bad)} (e.g. zero mechanical "
                             "power makes the efficiency 0/0)")

        def first(mask: np.ndarray) -> str:
            j = int(np.flatnonzero(mask)[0])
            return f"design {j}, " + ", ".join(f"{k}={arrays[k][j]:g}" for k in self.varying)

        if not stable.all():
            warnings.warn(
                f"{int((~stable).sum())} of {N} designs are not asymptotically stable (first: "
                f"{first(~stable)}); their indices are inf", RuntimeWarning, stacklevel=2)
        if too_stiff.any():
            warnings.warn(
                f"{int(too_stiff.sum())} of {N} designs are too stiff for double precision "
                f"(eigenvalue ratio above {lyapunov.SPREAD_LIMIT:.0e}; first: "
                f"{first(too_stiff)}): refused, their indices are inf (too_stiff)",
                RuntimeWarning, stacklevel=2)
        very = stable & ~too_stiff & (spread > lyapunov.SPREAD_WARN)
        if very.any():
            warnings.warn(
                f"{int(very.sum())} of {N} designs are very stiff (eigenvalue ratio above "
                f"{lyapunov.SPREAD_WARN:.0e}; first: {first(very)}): their indices may lose "
                "digits", RuntimeWarning, stacklevel=2)
        values.setflags(write=False)    # a fresh array: its rows are the result, not copies
        return BatchResult(
            designs={k: _readonly(v) for k, v in arrays.items()},
            indices={k: values[i] for i, k in enumerate(self.index_names)},
            stable=_readonly(stable),
            structure=self.structure,
            fixed=dict(self.fixed),
            too_stiff=_readonly(too_stiff),
            metadata=metadata,
        )

    def _full(self) -> "BatchEvaluator":
        """The evaluator without the split, for the rows that are not left/right symmetric
        (built at the first such row)."""
        if self._full_evaluator is None:
            self._full_evaluator = BatchEvaluator(self.structure, self._values, self.varying,
                                                  backend=self._backend,
                                                  threads=self._threads, mirror=False)
            if self._full_evaluator.index_names != self.index_names:
                raise ModelError("batch evaluation: the split and the full kernel give "
                                 "different indices")
        return self._full_evaluator

    def _evaluate(self, P: np.ndarray, arrays: Mapping[str, np.ndarray], rows: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(indices, stable, too stiff, spread) of the designs ``rows`` (their kernel inputs
        ``P``, one column each); unstable and too stiff designs get ``inf`` indices."""
        N = P.shape[1]
        if self._compile_pending and N >= self.AUTO_COMPILE_DESIGNS:
            self._compile_pending = False
            self.metadata, kernels = _kernels(self._functions, "auto", self._threads,
                                              compiled_only=self._compiled_only)
            self._set_kernels(kernels)

        def nonfinite(finite: np.ndarray) -> None:
            if not finite.all():
                j = int(rows[np.flatnonzero(~finite)[0]])
                desc = ", ".join(f"{k}={arrays[k][j]:g}" for k in self.varying)
                raise ParameterError(f"design {j} ({desc}) gives a non-finite model (a zero "
                                     "mass, inductance or resistance?)")

        out = None
        with np.errstate(all="ignore"):
            if self._general:
                finite, delays = self._head(P)
                nonfinite(np.isfinite(finite[0]))
                if self._delayed:
                    checks, values = self._fast(P, self._delayed_vectors(None, arrays, P, rows,
                                                                         delays))
                else:
                    checks, values = self._fast(P)
            else:
                checks, values = self._fast(P)
                nonfinite(np.isfinite(checks[0]))
        too_stiff = np.zeros(N, dtype=bool)
        spread = np.zeros(N)
        with np.errstate(all="ignore"):
            stable, certain, redo = self._verdicts(checks)
            redo |= ~certain
            if redo.any():
                idx = np.flatnonzero(redo)
                if out is None:
                    sub, at = self._model(P[:, idx]), np.arange(idx.size)
                else:
                    sub, at = out, idx
                # the certificate's verdict stands where its P is accurate (the residuals
                # pass: recomputed for the amplification check only)
                certified = (certain & stable & (checks[1] <= self.RESIDUAL_TOLERANCE))[idx]
                X, stable_r, stiff_r, spread_r = self._robust(sub, at, certified)
                values[:, idx] = self._indices(P[:, idx], X[self._x_at])[0]
                stable[idx] = stable_r
                too_stiff[idx] = stiff_r
                spread[idx] = spread_r
        values[:, ~stable | too_stiff] = np.inf
        return values, stable, too_stiff, spread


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


def batch_evaluate_objects(vehicle: Vehicle, suspension: Any, road: Road,
                           speed: float, designs: Mapping[str, Any], *,
                           weighting: str | None = "iso2631") -> BatchResult:
    """:func:`batch_evaluate` with the fixed values taken from parameter objects.

    Parameters
    ----------
    vehicle : QuarterCar or HalfCar
    suspension : ViscousDamper, Transducer, or a mapping corner -> element
        One element for every corner, or (half car) ``{"front": ..., "rear": ...}``. A
        transducer must have ``R_e`` set even if ``R_e`` varies.
    road : Road
    speed : float
        Vehicle speed [m/s].
    designs : mapping of str to array_like
        One 1-D array of N values per varying parameter [SI units], flat names
        (``front.R_e``, ``rear.k2`` on the half car).
    weighting : {"iso2631", "zuo-nayfeh", None}
        Comfort weighting.

    Returns
    -------
    BatchResult
    """
    structure = model_structure(vehicle, suspension, road, weighting)
    values = model_parameters(vehicle, suspension, road, speed)
    return batch_evaluate(structure, values, designs)


#: Attributes of a :class:`BatchEvaluator` that hold its kernels (rebuilt, never stored).
_KERNEL_ATTRIBUTES = ("_model", "_fast", "_indices", "_delay", "_head")


#: Evaluators :func:`cached_evaluator` built or loaded in this process, by key (the last few).
_EVALUATORS: dict[str, BatchEvaluator] = {}
_EVALUATORS_KEPT = 8
_EVALUATORS_LOCK = threading.Lock()


@functools.lru_cache(maxsize=1)
def _code_digest() -> bytes:
    """What a built graph depends on besides its inputs: the source of the package's core
    modules as imported by this process, and the versions of Python, numpy and CasADi."""
    import hashlib
    import platform
    from pathlib import Path

    import casadi as ca

    digest = hashlib.sha256()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    digest.update("\0".join([platform.python_version(), np.__version__,
                             ca.__version__]).encode())
    return digest.digest()


def _graph_key(structure: ModelStructure, values: Mapping[str, float],
               varying: Sequence[str], backend: str) -> str:
    """Key of a built evaluator: its inputs and :func:`_code_digest`."""
    import hashlib
    import pickle

    digest = hashlib.sha256(_code_digest() + backend.encode())
    digest.update(pickle.dumps((structure, sorted((k, float(v)) for k, v in values.items()),
                                tuple(varying)), protocol=4))
    return digest.hexdigest()[:32]


def _replays_of(evaluator: BatchEvaluator) -> dict[str, _Replay] | None:
    """The kernels of ``evaluator`` by the names of its functions, if each is a
    :class:`_Replay` of one (what :func:`_kernels` makes for ``backend="replay"``)."""
    kernels = {name: getattr(evaluator, f"_{name}", None) for name in evaluator._functions}
    return (kernels if all(isinstance(k, _Replay) for k in kernels.values()) else None)


def cached_evaluator(structure: ModelStructure, values: Mapping[str, float],
                     varying: Sequence[str], *, backend: str = "replay") -> BatchEvaluator:
    """A :class:`BatchEvaluator`, its built graph cached by its inputs (in this process and
    on disk).

    Building the expression graph (the symbolic elimination) takes 0.1-0.3 s for the quarter
    car, more than evaluating a hundred designs. The built evaluator (its CasADi functions,
    pickled, and its arrays) is stored in :func:`regenopt.compiled.cache_dir`
    (``$REGENOPT_CACHE_DIR``) under a key of ``structure``, ``values``, ``varying``,
    ``backend``, the source of regenopt's core modules and the versions of Python, numpy
    and CasADi, and loaded from there in milliseconds, its kernels made anew (``backend``);
    the last few evaluators are also kept in this process and shared by later calls with
    the same key (an evaluator with these backends keeps no state between its calls). The
    same inputs give the same evaluator as ``BatchEvaluator(structure, values, varying,
    backend=backend)``; a cache entry that cannot be read or written is passed over (the
    evaluator is then built). :attr:`~BatchEvaluator.metadata` says under ``graph`` where
    the graph came from. The cache directory is trusted as that of the compiled kernels is:
    its entries are loaded code.

    Parameters
    ----------
    structure, values, varying
        As for :class:`BatchEvaluator`.
    backend : {"replay", "compiled"}
        How the kernels are made (``"auto"`` decides at the first call and is not cached).

    Returns
    -------
    BatchEvaluator

    Raises
    ------
    ParameterError, ModelError
        As :class:`BatchEvaluator`; for ``backend`` not ``"replay"`` or ``"compiled"``.
    """
    import os
    import pickle
    import tempfile

    from .compiled import cache_dir

    if backend not in ("replay", "compiled"):
        raise ParameterError(f"backend must be 'replay' or 'compiled' for a cached evaluator; "
                             f"got {backend!r}")
    key = _graph_key(structure, values, varying, backend)
    with _EVALUATORS_LOCK:
        if key in _EVALUATORS:
            return _EVALUATORS[key]
    target = cache_dir() / f"graph-{key}.pickle"
    evaluator = None
    try:
        state = pickle.loads(target.read_bytes())
        replays = state.pop("_replays", None)
        loaded = BatchEvaluator.__new__(BatchEvaluator)
        loaded.__dict__.update(state)
        if backend == "replay" and replays is not None:
            metadata, kernels = _REPLAY_METADATA, replays
        else:
            metadata, kernels = _kernels(loaded._functions, backend, loaded._threads,
                                         compiled_only=loaded._compiled_only)
        loaded.metadata = {**metadata, "graph": f"cached {target}"}
        loaded._set_kernels(kernels)  # type: ignore[arg-type]
        evaluator = loaded
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, KeyError, TypeError,
            ValueError):
        pass  # no or an unreadable cache entry: build
    if evaluator is None:
        evaluator = BatchEvaluator(structure, values, varying, backend=backend)
        state = {k: v for k, v in vars(evaluator).items()
                 if k not in _KERNEL_ATTRIBUTES and k not in ("metadata", "_graph_parts")}
        replays = _replays_of(evaluator) if backend == "replay" else None
        if replays is not None:    # the replay programs as plain data (_Replay.__getstate__)
            state["_replays"] = replays
        tmp = None
        try:
            blob = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
            target.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=target.parent, delete=False,
                                             suffix=".tmp") as tmp:
                tmp.write(blob)
            os.replace(tmp.name, target)  # whole or not at all
            evaluator.metadata["graph"] = f"built, cached in {target}"
        except (OSError, pickle.PicklingError, TypeError, AttributeError) as exc:
            if tmp is not None and os.path.exists(tmp.name):
                os.unlink(tmp.name)
            evaluator.metadata["graph"] = f"built (not cached: {exc})"
    with _EVALUATORS_LOCK:
        while len(_EVALUATORS) >= _EVALUATORS_KEPT:
            _EVALUATORS.pop(next(iter(_EVALUATORS)))
        _EVALUATORS[key] = evaluator
    return evaluator
