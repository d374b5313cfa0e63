"""The one Lyapunov module: stationary covariance of a model driven by (delayed) white noise.

Everything that needs a state covariance or a stability verdict comes here: the H2 indices
(:mod:`regenopt.h2`), the batch evaluator, the optimiser, the LMI bound and the time-domain
checks. This module owns

* the sign convention: A X + X Aᵀ + Q = 0 with Q ⪰ 0 for a stable A;
* the unit-intensity solve, scaled by q afterwards (no overflow for extreme q);
* the stability verdict, one rule: every eigenvalue λ of A must have a damping ratio
  -Re λ/|λ| above :data:`STABILITY_MARGIN` (scale-free per mode, so a very fast electrical
  pole does not hide a slow undamped pair);
* the refusal of over-stiff models: an eigenvalue spread max|λ|/min(-Re λ) above
  :data:`SPREAD_LIMIT` (the covariance would be off by about spread x machine epsilon), a
  warning above :data:`SPREAD_WARN`;
* the noise intensity of delayed inputs (the wheelbase delay), exactly;
* the accuracy of the covariance (:func:`accurate_unit_covariance`): a solve whose residual in
  balanced coordinates is above :data:`RESIDUAL_RESOLVE` (a badly scaled A, e.g. a tyre
  stiffness of 1e12 N/m: entries k1/m1 ~ 1e10 beside entries ~ 1) is repeated on the balanced
  matrix D⁻¹ A D, and a covariance that is then still not accurate (residual above
  :data:`RESIDUAL_LIMIT`) or not positive semi-definite (balanced eigenvalues below
  -:data:`PSD_TOL` times the largest) is refused, naming the mode and the state that make it so. SciPy's
  warnings of the solve (perturbed eigenvalues) are caught there and count as not accurate.

The delay term
--------------
Input channel k of B is the white source s_k delayed by τ_k; the sources have intensity
q·I (I relative). With x(t) = Σ_k ∫ e^{As} B_k w_{s_k}(t - τ_k - s) ds the stationary
covariance is

    X = q Σ_{j,l} I_{s_j s_l} ∫∫ e^{As} B_j B_lᵀ e^{Aᵀu} δ(s - u - (τ_l - τ_j)) ds du.

For τ_l ≥ τ_j the delta fixes s = u + (τ_l - τ_j) and the term is e^{A(τ_l - τ_j)} Y_jl with
A Y_jl + Y_jl Aᵀ + B_j B_lᵀ = 0 (for τ_l < τ_j its transpose partner). Since A commutes with
e^{Aτ}, A (e^{Aτ} Y) + (e^{Aτ} Y) Aᵀ = -e^{Aτ} B_j B_lᵀ, so X itself solves *one* Lyapunov
equation

    A X + X Aᵀ + q Q = 0,   Q = Σ_{j,l} I_{s_j s_l} G_jl,
    G_jl = (e^{A(τ_l - τ_j)} B_j) B_lᵀ  (τ_l ≥ τ_j),   B_j (e^{A(τ_j - τ_l)} B_l)ᵀ  (τ_l < τ_j),

whose right-hand side needs only the vectors e^{Aτ} B_j, the free response of the model at
time τ to an impulse on channel j. For the half car (rear = front delayed by τ = (a + b)/V)
this is X = q (P_ff + P_rr + e^{Aτ} Y + (e^{Aτ} Y)ᵀ) of docs/theory.md, solved as one equation
with Q = B_f B_fᵀ + B_r B_rᵀ + g B_rᵀ + B_r gᵀ, g = e^{Aτ} B_f. No Padé approximation is
needed on the numeric path (:func:`scipy.linalg.expm`); the CasADi path (:func:`expm_casadi`)
uses a diagonal Padé approximant with scaling and squaring, whose error the tests measure.

Examples
--------
>>> import numpy as np
>>> from regenopt.lyapunov import solve_unit
>>> A = np.array([[-1.0]]); Q = np.array([[2.0]])
>>> solve_unit(A, Q)   # -2 X + 2 = 0
array([[1.]])
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .errors import ModelError

# scipy.linalg (about 0.18 s to import) is imported in the functions that call it:
# ``import regenopt`` does not need it, the first covariance does

__all__ = [
    "STABILITY_MARGIN",
    "SPREAD_LIMIT",
    "SPREAD_WARN",
    "RESIDUAL_RESOLVE",
    "RESIDUAL_LIMIT",
    "PSD_TOL",
    "accurate_unit_covariance",
    "StabilityVerdict",
    "stability",
    "verdict_of_eigenvalues",
    "check_stable",
    "solve_unit",
    "SchurLyapunov",
    "noise_intensity",
    "covariance",
    "delayed_pairs",
    "noise_rhs",
    "pade_coefficients",
    "expm_casadi",
    "expm_times_batch",
    "expm_times_casadi",
    "expm_times_iteration",
    "DelayExponential",
    "squarings_for",
]

#: Damping ratio -Re λ/|λ| a mode must exceed to count as asymptotically stable.
STABILITY_MARGIN = 1e-10
#: Eigenvalue ratio max|λ| / min(-Re λ) above which the covariance is refused.
SPREAD_LIMIT = 1e16
#: Eigenvalue ratio above which a warning is given (digits may be lost).
SPREAD_WARN = 1e12
#: Relative residual max|Ã X̃ + X̃ Ãᵀ + Q̃| / (max|Ã| max|X̃|), in the balanced coordinates of
#: A, above which the plain solve is repeated on the balanced matrix (the plain solve of every
#: ordinary model is near 1e-14, so its numbers are those of the plain solve).
RESIDUAL_RESOLVE = 1e-12
#: Relative residual above which a covariance is refused (after the balanced solve).
RESIDUAL_LIMIT = 1e-10
#: Most negative ratio of the smallest to the largest eigenvalue of the balanced covariance
#: D⁻¹ X D⁻¹ accepted (round-off of a positive semi-definite X) [-].
PSD_TOL = 1e-8


@dataclass(frozen=True)
class StabilityVerdict:
    """The stability verdict of a state matrix.

    Attributes
    ----------
    stable : bool
        Every mode has a damping ratio above :data:`STABILITY_MARGIN`.
    worst_eigenvalue : complex
        The eigenvalue with the smallest damping ratio [1/s].
    damping_ratio : float
        Its damping ratio -Re λ/|λ| [-].
    spread : float
        max|λ| / min(-Re λ) [-] (inf when unstable).
    """

    stable: bool
    worst_eigenvalue: complex
    damping_ratio: float
    spread: float


def stability(A: Any) -> StabilityVerdict:
    """The stability verdict of a numeric state matrix ``A`` (one rule for all of regenopt)."""
    A = np.asarray(A, dtype=float)
    if not np.all(np.isfinite(A)):
        raise ModelError("model matrices are not finite: a parameter is too large or too "
                         "small for double precision")
    if A.size == 0:
        return StabilityVerdict(True, complex(-math.inf), 1.0, 1.0)
    return verdict_of_eigenvalues(np.linalg.eigvals(A))


def verdict_of_eigenvalues(eig: Any) -> StabilityVerdict:
    """The verdict of :func:`stability` from the eigenvalues of the state matrix (the same
    rule, for a caller that has them already, e.g. from a Schur form)."""
    eig = np.asarray(eig, dtype=complex)
    if eig.size == 0:
        return StabilityVerdict(True, complex(-math.inf), 1.0, 1.0)
    if not np.all(np.isfinite(eig)):
        return StabilityVerdict(False, complex(math.nan, math.nan), -math.inf, math.inf)
    ratio = -eig.real / np.maximum(np.abs(eig), np.finfo(float).tiny)
    k = int(np.argmin(ratio))
    stable = bool(ratio[k] > STABILITY_MARGIN)
    spread = float(np.max(np.abs(eig)) / np.min(-eig.real)) if stable else math.inf
    return StabilityVerdict(stable, complex(eig[k]), float(ratio[k]), spread)


def check_stable(A: Any) -> StabilityVerdict:
    """The verdict of :func:`stability`, or :class:`ModelError` for an unstable or over-stiff
    model (and a :class:`RuntimeWarning` for a very stiff one)."""
    verdict = stability(A)
    if not verdict.stable:
        size = np.abs(np.linalg.eigvals(np.asarray(A, dtype=float)))
        size = size[size > 0]
        span = float(size.max() / size.min()) if size.size else 1.0
        hint = ("check for zero damping" if span <= SPREAD_WARN else
                f"the eigenvalues span {size.min():.3g} to {size.max():.3g} 1/s (ratio "
                f"{span:.2g} > {SPREAD_WARN:.0e}), so round-off alone can move a lightly damped "
                "mode across the axis: a stiffness, mass, damping, load resistance or "
                "inductance far outside the others makes it so")
        raise ModelError(
            f"model is not asymptotically stable (eigenvalue {verdict.worst_eigenvalue:.4g} "
            f"1/s has damping ratio {verdict.damping_ratio:.2g}): mean-square responses are "
            f"unbounded; {hint}"
        )
    if verdict.spread > SPREAD_LIMIT:
        eig = np.linalg.eigvals(np.asarray(A, dtype=float))
        raise ModelError(
            f"model too stiff for double precision: eigenvalues from {np.min(-eig.real):.3g} "
            f"to {np.max(np.abs(eig)):.3g} 1/s (ratio {verdict.spread:.2g} > "
            f"{SPREAD_LIMIT:.0e}); an extreme damping, load resistance or cutoff makes the "
            "covariance meaningless"
        )
    if verdict.spread > SPREAD_WARN:
        warnings.warn(
            f"model is very stiff (eigenvalue ratio {verdict.spread:.2g}): the covariance may "
            f"lose up to {math.log10(verdict.spread) - 12:.0f}+ significant digits",
            RuntimeWarning, stacklevel=3,
        )
    return verdict


def solve_unit(A: Any, Q: Any) -> np.ndarray:
    """X with A X + X Aᵀ + Q = 0 (Bartels-Stewart), symmetrised; A must be stable."""
    import scipy.linalg

    X = scipy.linalg.solve_continuous_lyapunov(np.asarray(A, dtype=float),
                                               -np.asarray(Q, dtype=float))
    return 0.5 * (X + X.T)


class SchurLyapunov:
    """A X + X Aᵀ + Q = 0 (or Aᵀ X + X A + Q = 0 with ``transpose=True``) for many Q with one
    real Schur form of A: Bartels-Stewart (LAPACK trsyl on the quasi-triangular factor), the
    sign convention of :func:`solve_unit`; for a caller that solves several equations with
    the same A (sensitivities and adjoints of the reduced NLP,
    :mod:`regenopt.optimize._reduced`). ``verdict`` is that of :func:`stability`, from the
    Schur form's eigenvalues.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix (n, n).
    """

    def __init__(self, A: np.ndarray) -> None:
        import scipy.linalg

        self.T, self.U = scipy.linalg.schur(np.asarray(A, dtype=float), output="real")
        self.verdict = verdict_of_eigenvalues(_quasi_eigenvalues(self.T))

    @property
    def stable(self) -> bool:
        """Every mode's damping ratio above :data:`STABILITY_MARGIN`."""
        return self.verdict.stable

    def solve(self, Q: np.ndarray, transpose: bool = False) -> np.ndarray:
        """X, symmetrised [units of Q times s]."""
        from scipy.linalg import lapack

        U, T = self.U, self.T
        F = U.T @ Q @ U
        # trsyl solves op(T) Y + Y op(T)ᵀ = scale F with op = T (N, T) or Tᵀ (T, N)
        trana, tranb = ("T", "N") if transpose else ("N", "T")
        Y, scale, info = lapack.dtrsyl(T, T, -F, trana=trana, tranb=tranb)
        if info < 0:
            raise ValueError(f"dtrsyl: illegal argument {-info}")
        X = U @ (Y / scale) @ U.T
        return 0.5 * (X + X.T)


def _quasi_eigenvalues(T: np.ndarray) -> np.ndarray:
    """The eigenvalues of a real quasi-triangular Schur factor (1x1 and 2x2 blocks)."""
    n = T.shape[0]
    out = []
    k = 0
    while k < n:
        if k + 1 < n and T[k + 1, k] != 0.0:
            a, b, c, d = T[k, k], T[k, k + 1], T[k + 1, k], T[k + 1, k + 1]
            mean, det = 0.5 * (a + d), a * d - b * c
            disc = mean * mean - det
            root = np.sqrt(complex(disc))
            out += [mean + root, mean - root]
            k += 2
        else:
            out.append(complex(T[k, k]))
            k += 1
    return np.array(out)


def _balancing(A: np.ndarray) -> np.ndarray:
    """The diagonal d of the balancing similarity D⁻¹ A D (LAPACK gebal, no permutation)."""
    import scipy.linalg

    _, (d, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    return np.asarray(d, dtype=float)


def _residual(A: np.ndarray, Q: np.ndarray, X: np.ndarray, d: np.ndarray) -> float:
    """Relative residual of A X + X Aᵀ + Q = 0 in the balanced coordinates D⁻¹ (·) D⁻¹."""
    S = d[:, None] * d[None, :]
    Ab, Xb = A * (d[None, :] / d[:, None]), X / S
    R = Ab @ Xb + Xb @ Ab.T + Q / S
    scale = float(np.max(np.abs(Ab))) * float(np.max(np.abs(Xb)))
    return float(np.max(np.abs(R))) / scale if scale > 0 else 0.0


def _min_relative_eigenvalue(X: np.ndarray, d: np.ndarray) -> float:
    """Smallest over largest eigenvalue of the balanced covariance D⁻¹ X D⁻¹ (units made
    comparable by the balancing of A); -inf if X is zero or not finite."""
    w = np.linalg.eigvalsh(X / (d[:, None] * d[None, :]))
    return float(w[0] / w[-1]) if w[-1] > 0 else (0.0 if w[0] == 0 else -math.inf)


def _solve_quietly(A: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """:func:`solve_unit` with SciPy's warnings caught (returned, never printed)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        X = solve_unit(A, Q)
    return X, [str(w.message) for w in caught]


def _dominant_state(A: np.ndarray, d: np.ndarray, eigenvalue: complex,
                    states: Sequence[str] | None) -> str:
    """The state with the largest balanced component of the eigenvector of ``eigenvalue``."""
    w, V = np.linalg.eig(A * (d[None, :] / d[:, None]))
    v = np.abs(V[:, int(np.argmin(np.abs(w - eigenvalue)))])
    k = int(np.argmax(v))
    return repr(states[k]) if states is not None and k < len(states) else f"state {k}"


def accurate_unit_covariance(A: Any, Q: Any, states: Sequence[str] | None = None
                             ) -> np.ndarray:
    """X with A X + X Aᵀ + Q = 0, checked: accurate and positive semi-definite, or refused.

    The plain Bartels-Stewart solve (:func:`solve_unit`) is kept when its relative residual in
    the balanced coordinates of A is at most :data:`RESIDUAL_RESOLVE` and SciPy raised no
    warning; otherwise the equation is solved again for X̃ = D⁻¹ X D⁻¹ with the balanced
    Ã = D⁻¹ A D (D of LAPACK's gebal), which keeps the digits that a badly scaled A loses.
    ``A`` must be stable (:func:`check_stable`).

    Parameters
    ----------
    A, Q : numpy.ndarray
        State matrix [1/s] and right-hand side (n, n).
    states : sequence of str, optional
        State names, for the message.

    Raises
    ------
    ModelError
        If X is not finite, its residual stays above :data:`RESIDUAL_LIMIT`, or the balanced
        D⁻¹ X D⁻¹ has an eigenvalue below -:data:`PSD_TOL` times its largest:
        the message names the fastest mode and the state it mostly moves.
    """
    A = np.asarray(A, dtype=float)
    Q = np.asarray(Q, dtype=float)
    X, caught = _solve_quietly(A, Q)
    if A.size == 0:
        return X
    d = _balancing(A)
    finite = bool(np.all(np.isfinite(X)))
    residual = _residual(A, Q, X, d) if finite else math.inf
    if caught or not residual <= RESIDUAL_RESOLVE:
        S = d[:, None] * d[None, :]
        Xb, caught = _solve_quietly(A * (d[None, :] / d[:, None]), Q / S)
        X = Xb * S
        finite = bool(np.all(np.isfinite(X)))
        residual = _residual(A, Q, X, d) if finite else math.inf
    low = _min_relative_eigenvalue(X, d) if finite else -math.inf
    if not (residual <= RESIDUAL_LIMIT and low >= -PSD_TOL):
        eig = np.linalg.eigvals(A)
        fast = complex(eig[int(np.argmax(np.abs(eig)))])
        slow = float(np.min(-eig.real))
        why = (f"relative residual {residual:.2g} > {RESIDUAL_LIMIT:.0e}"
               if not residual <= RESIDUAL_LIMIT else
               f"not positive semi-definite: eigenvalue ratio {low:.2g} < -{PSD_TOL:.0e}")
        raise ModelError(
            f"the state covariance cannot be computed accurately in double precision ({why}): "
            f"the fastest mode s = {fast:.3g} 1/s (mostly {_dominant_state(A, d, fast, states)})"
            f" is {abs(fast) / slow:.2g} times faster than the slowest decay {slow:.3g} 1/s; "
            "a stiffness, mass, damping or transducer constant far outside the others makes it "
            "so")
    return X


def delayed_pairs(noise: Any) -> tuple[tuple[int, float], ...]:
    """The (channel j, delay d > 0) pairs whose e^{A d} b_j the noise intensity needs.

    For channels j, l with a nonzero relative intensity and d = τ_l - τ_j > 0 the term of Q is
    (e^{A d} b_j) b_lᵀ (module notes).
    """
    delays = [float(d) for d in noise.delays]
    if any(not (math.isfinite(d) and d >= 0) for d in delays):
        raise ModelError(f"input delays must be finite and >= 0 [s]; got {delays}")
    out: list[tuple[int, float]] = []
    for j in range(len(noise.channels)):
        for l in range(len(noise.channels)):
            if noise.intensity[noise.sources[j]][noise.sources[l]] == 0.0:
                continue
            d = delays[l] - delays[j]
            if d > 0 and (j, d) not in out:
                out.append((j, d))
    return tuple(out)


def noise_rhs(B: Any, noise: Any, columns: Any, delayed: Any) -> Any:
    """The unit-intensity right-hand side Q = Σ_{j,l} I_{s_j s_l} G_jl (module notes), numpy
    or CasADi alike, with the delayed columns given.

    Parameters
    ----------
    B : numpy.ndarray or casadi matrix
        Input matrix (all inputs; ``columns`` picks the noise channels).
    noise : NoiseInputs
    columns : sequence of int
        B's column of each noise channel.
    delayed : mapping (j, d) -> column
        e^{A d} b_j for each pair of :func:`delayed_pairs`, as (n, 1) columns.
    """
    numeric = isinstance(B, np.ndarray)

    def col(x: Any) -> Any:
        return np.asarray(x, dtype=float).reshape(-1, 1) if numeric else x

    delays = [float(d) for d in noise.delays]
    Q = None
    for j, cj in enumerate(columns):
        for l, cl in enumerate(columns):
            weight = noise.intensity[noise.sources[j]][noise.sources[l]]
            if weight == 0.0:
                continue
            d = delays[l] - delays[j]
            bj, bl = col(B[:, cj]), col(B[:, cl])
            if d > 0:
                bj = col(delayed[(j, d)])
            elif d < 0:
                bl = col(delayed[(l, -d)])
            term = weight * (bj @ bl.T)
            Q = term if Q is None else Q + term
    if Q is None:
        n = B.shape[0]
        return np.zeros((n, n)) if numeric else 0
    return 0.5 * (Q + Q.T)


def noise_intensity(system: Any) -> np.ndarray:
    """The unit-intensity right-hand side Q of A X + X Aᵀ + q Q = 0, delays included.

    See the module notes: Q = Σ_{j,l} I_{s_j s_l} G_jl over the noise channels of
    ``system.noise``, the delayed columns by :func:`scipy.linalg.expm` (exact).
    """
    import scipy.linalg

    A = np.asarray(system.A, dtype=float)
    B = np.asarray(system.B, dtype=float)
    cols = system.noise_columns
    pairs = delayed_pairs(system.noise)
    # one exponential per distinct delay (the full car's common and difference tracks share
    # theirs): the same e^{A d} for every channel delayed by d
    exponentials = {d: scipy.linalg.expm(A * d) for d in dict.fromkeys(d for _, d in pairs)}
    delayed = {(j, d): exponentials[d] @ B[:, cols[j]] for j, d in pairs}
    return noise_rhs(B, system.noise, cols, delayed)


_CONTROLLER: Any = None


def _one_blas_thread() -> Any:
    """A context in which BLAS runs on one thread (threadpoolctl), restored on exit.

    The matrices here are small (tens of states): threaded BLAS only adds overhead, and on a
    busy machine a lot of it (the half car's e^{Aτ}: 7.7 ms with 2 OpenBLAS threads against
    0.06 ms with one, measured here under load). The limit holds only inside the solve.
    """
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")


def covariance(system: Any) -> np.ndarray:
    """Stationary state covariance X of a numeric model [state units squared].

    Solves A X + X Aᵀ + q Q = 0 at unit intensity (Q of :func:`noise_intensity`, the solve
    checked by :func:`accurate_unit_covariance`) and scales by q afterwards, with BLAS on one
    thread for the duration (small dense matrices).

    Raises
    ------
    ModelError
        If A is not asymptotically stable, too stiff, X is not accurate or not positive
        semi-definite, or X overflows.
    """
    A = np.asarray(system.A, dtype=float)
    if not np.all(np.isfinite(np.asarray(system.B, dtype=float))):
        raise ModelError("model matrices are not finite: a parameter is too large or too "
                         "small for double precision")
    with _one_blas_thread():
        check_stable(A)
        X = float(system.q) * accurate_unit_covariance(A, noise_intensity(system),
                                                       getattr(system, "states", None))
    if not np.all(np.isfinite(X)):
        raise ModelError("state covariance overflows double precision: the road intensity "
                         f"q = {float(system.q):.3g} m^2/s (road roughness x speed) is too "
                         "large")
    return X


def pade_coefficients(m: int) -> list[float]:
    """Coefficients c_k of the diagonal Padé approximant of degree m of e^x,
    Σ c_k x^k / Σ c_k (-x)^k."""
    return [math.factorial(2 * m - k) * math.factorial(m)
            / (math.factorial(2 * m) * math.factorial(k) * math.factorial(m - k))
            for k in range(m + 1)]


def expm_casadi(M: Any, *, squarings: int, degree: int = 6) -> Any:
    """e^M for a CasADi matrix M by the diagonal Padé approximant of ``degree`` with
    ``squarings`` scalings (e^M = (r(M/2^s))^(2^s)); differentiable, since only products and
    one linear solve appear.

    Choose ``squarings`` so that ‖M‖/2^s ≲ 0.5 over the designs of interest
    (:func:`squarings_for`): the Padé truncation is then about 2e-17, and rounding in the
    squarings dominates (measured on the half car's e^{Aτ}: 1.3e-11 relative to scipy's
    expm, see ``python -m studies.half_car``). CasADi's own ``casadi.expm`` needs the SLICOT
    plugin, which the casadi wheel does not ship.
    """
    import casadi as ca

    n = M.shape[0]
    X = M / (2.0 ** squarings)
    c = pade_coefficients(degree)
    eye = ca.DM.eye(n)
    P = eye
    num = c[0] * eye
    den = c[0] * eye
    for k in range(1, degree + 1):
        P = ca.mtimes(P, X)
        num = num + c[k] * P
        den = den + ((-1) ** k) * c[k] * P
    R = ca.solve(den, num)
    for _ in range(squarings):
        R = ca.mtimes(R, R)
    return R


def squarings_for(norm: float, target: float = 0.5) -> int:
    """The number of squarings that brings a matrix of 1-norm ``norm`` below ``target``."""
    if not norm > target:
        return 0
    return int(math.ceil(math.log2(norm / target)))


def _pade_parts(X: Any, mul: Any, eye: Any, c: Sequence[float]) -> tuple[Any, Any]:
    """Odd and even parts U, V of the diagonal Padé approximant of degree 6 (or 7: ``c`` of
    length 8) of e^X (r(X) = (V - U)⁻¹ (V + U)), with ``mul`` the matrix product (numpy's
    ``@`` over a batch or CasADi's ``mtimes``): four products for either degree, the same
    operations for both."""
    X2 = mul(X, X)
    X4 = mul(X2, X2)
    X6 = mul(X4, X2)
    odd = c[1] * eye + c[3] * X2 + c[5] * X4
    if len(c) > 7:
        odd = odd + c[7] * X6
    U = mul(X, odd)
    V = c[0] * eye + c[2] * X2 + c[4] * X4 + c[6] * X6
    return U, V


#: ‖X‖₁ at or below which the degree-6 Padé approximant of e^X is used unsquared (backward
#: error below 1e-16 relative): :func:`expm_times_batch` and :func:`expm_times_casadi`.
PADE_TARGET = 0.5
#: The same for the degree-7 approximant, which costs the same four products
#: (:func:`expm_times_iteration`): θ_7 = 0.950 of Higham (2005), "The scaling and squaring
#: method for the matrix exponential revisited", SIAM J. Matrix Anal. Appl. 26, table 2.3
#: (backward error at most 2^-53 for ‖X‖₁ <= θ_7).
PADE7_TARGET = 0.95


def expm_times_batch(A: np.ndarray, tau: np.ndarray, b: np.ndarray, scale: np.ndarray
                ) -> np.ndarray:
    """e^{A_j τ_j} b_j for a batch: A (N, n, n), τ (N,), b (N, n) -> (N, n), or several
    vectors of the same exponential, b (N, n, r) -> (N, n, r).

    The diagonal Padé approximant of degree 6 with scaling and squaring (the method of
    :func:`regenopt.lyapunov.expm_casadi`), vectorised over the designs, on the balanced
    matrix D⁻¹ A D (D = diag(scale), fixed) so that the 1-norm is not inflated by the units
    of the states; per design the number of squarings brings ‖D⁻¹ A D τ‖₁ below 0.5
    (backward error below 1e-16 relative for the approximant).
    """
    vector = b.ndim == 2
    if vector:
        b = b[:, :, None]
    N, n, r = b.shape
    M = A * (scale[None, None, :] / scale[None, :, None]) * tau[:, None, None]
    bt = b / scale[None, :, None]
    norm = np.max(np.sum(np.abs(M), axis=1), axis=1)
    target = PADE_TARGET
    squarings = np.where(norm > target, np.ceil(np.log2(np.maximum(norm, target) / target)),
                         0.0)
    squarings = squarings.astype(int)
    c = pade_coefficients(6)
    eye = np.eye(n)
    out = np.empty((N, n, r))
    for s in np.unique(squarings):
        sel = squarings == s
        U, Vm = _pade_parts(M[sel] / (2.0 ** s), np.matmul, eye, c)
        R = np.linalg.solve(Vm - U, Vm + U)
        for _ in range(int(s)):
            R = R @ R
        out[sel] = R @ bt[sel]
    out *= scale[None, :, None]
    return out[:, :, 0] if vector else out


def expm_times_casadi(A: Any, tau: Any, b: Any, scale: np.ndarray, max_squarings: int
                      ) -> tuple[Any, Any]:
    """e^{A τ} b as a CasADi SX expression of one design, by the method of
    :func:`expm_times_batch`, with the number of squarings chosen per design inside the
    expression (so one graph serves a batch evaluated lane by lane).

    Parameters
    ----------
    A : casadi.SX
        (n, n) state matrix [1/s] (its structural zeros are kept).
    tau : casadi.SX
        Delay τ [s].
    b : casadi.SX
        (n, 1) vector.
    scale : numpy.ndarray
        The fixed balancing D (powers of 2), shape (n,).
    max_squarings : int
        Squarings the expression holds; a design that needs more gets ``nu > 0.5``.

    Returns
    -------
    (casadi.SX, casadi.SX)
        e^{A τ} b (n, 1), and ``nu`` = ‖D⁻¹ A D τ‖₁ / 2^s with s the squarings done: the
        result is that of :func:`expm_times_batch` (to rounding) where ``nu <= 0.5``;
        anything else (larger, NaN) means the design must be computed otherwise.

    Notes
    -----
    With c_k = [ν > 0.5 · 2^k] (k = 0 … S-1; ν = ‖D⁻¹ A D τ‖₁), s = Σ c_k is the count of
    :func:`expm_times_batch`; the scaling Π (1 - c_k/2) = 2^{-s} is exact, and squaring k
    is R ← c_k R² + (1 - c_k) R, exact for finite R and R² (one term is an exact zero).
    The denominator V - U of the approximant at ‖X‖₁ <= 0.5 is I + E with ‖E‖₁ < 0.3
    (the coefficients of V - U - I sum to 0.28 at 0.5), strictly diagonally dominant by
    columns, so Gaussian elimination needs no row interchanges (partial pivoting would make
    none); it is done without them.
    """
    import casadi as ca

    R, flags, nu = _scaled_pade_casadi(A, tau, scale, max_squarings)
    for f in flags:
        R = f * ca.mtimes(R, R) + (1.0 - f) * R
    D = ca.DM(scale)
    return ca.mtimes(R, b / D) * D, nu


def _scaled_pade_casadi(A: Any, tau: Any, scale: np.ndarray, max_squarings: int,
                        degree: int = 6, target: float = PADE_TARGET, min_squarings: int = 0
                        ) -> tuple[Any, list[Any], Any]:
    """The first part of :func:`expm_times_casadi`: r(D⁻¹ A D τ / 2^s) (n, n) of ``degree``
    with s the squarings that bring ‖D⁻¹ A D τ‖₁ below ``target`` (at most
    ``max_squarings``; at least ``min_squarings``), the flags c_k of the squarings (their
    sum is s) and ``nu`` = ‖D⁻¹ A D τ‖₁ / 2^s. The denominator V - U is I + E with
    ‖E‖₁ <= p(target) - 1 (p the numerator's polynomial, coefficients > 0): 0.28 for degree
    6 at 0.5, 0.59 for degree 7 at 0.95, so Gaussian elimination needs no interchanges."""
    import casadi as ca

    n = A.shape[0]
    D = ca.DM(scale)
    Ab = A * ca.mtimes(1.0 / D, D.T)          # D⁻¹ A D: entry (i, j) times d_j / d_i
    M = Ab * tau
    colsum = [ca.sum1(ca.fabs(M[:, j])) for j in range(n)]
    nu = colsum[0]
    for v in colsum[1:]:
        nu = ca.fmax(nu, v)
    flags = [ca.SX(1.0) if k < min_squarings else ca.fmax(ca.sign(nu - target * 2.0 ** k), 0.0)
             for k in range(max_squarings)]
    factor = ca.SX(1.0)
    for f in flags:
        factor = factor * (1.0 - 0.5 * f)
    c = pade_coefficients(degree)
    U, V = _pade_parts(M * factor, ca.mtimes, ca.SX.eye(n), c)
    return _solve_no_interchanges(V - U, V + U), flags, nu * factor


#: Squarings :func:`expm_times_iteration` does on the vector instead of the matrix: with s
#: squarings in all, R^(2^s) b = (R^(2^(s-k)))^(2^k) b, 2^k products of an n x n matrix with
#: a vector (2 n² operations each) instead of k squarings (2 n³) and one product. k = 4 is
#: the cheapest for the half car's 10 x 10 block (per design: 16 x 190 instructions against
#: 3 x 2 100 + 2 x 190 for the last squaring on the vector alone; k = 3 and 5 save
#: 3 100 and 2 700); designs that need fewer than k squarings are scaled by 2^k all the
#: same (the approximant is then taken at a smaller norm).
VECTOR_SQUARINGS = 4


def expm_times_iteration(A: Any, tau: Any, b: Any, scale: np.ndarray, max_squarings: int,
                         inputs: Sequence[Any]) -> Any:
    """e^{A τ} b as a :class:`regenopt.compiled.Iteration`: the squarings of each design run
    in a loop of the compiled kernel, as many as that design needs, instead of all
    ``max_squarings`` masked (:func:`expm_times_casadi`); the approximant is the diagonal
    Padé of degree 7 with ‖D⁻¹ A D τ‖₁ / 2^s <= :data:`PADE7_TARGET` (the same four products
    as degree 6 at 0.5, and about one squaring fewer); the last :data:`VECTOR_SQUARINGS`
    squarings are done on the vector.

    Parameters
    ----------
    A, tau, b, scale, max_squarings
        As :func:`expm_times_casadi` (SX expressions of ``inputs``).
    inputs : sequence of casadi.SX
        The kernel's inputs: the symbols A, τ and b are expressions of.

    Returns
    -------
    regenopt.compiled.Iteration
        ``init``: R = r(D⁻¹ A D τ / 2^s) with s >= k = :data:`VECTOR_SQUARINGS`, the count
        s - k, and D⁻¹ b and ``nu``; ``step``: R -> R²; ``finish``: (e^{A τ} b (n, 1) =
        D R^(2^k) D⁻¹ b by 2^k products with the vector, ``nu`` = ‖D⁻¹ A D τ‖₁ / 2^s): the
        result is accurate where ``nu <= PADE7_TARGET``; anything else (larger, NaN) means
        the design must be computed otherwise.

    Notes
    -----
    The higher degrees of Higham (2005) would save squarings (degree 13 at θ_13 = 5.37: about
    2.5, for two more products) but their denominator V - U is no longer diagonally dominant
    at θ (‖V - U - I‖₁ <= p(θ) - 1, above 1 from degree 9 at θ_9 = 2.10), so its solve would
    need row interchanges, which a straight-line graph of SIMD lanes does not have.
    """
    import casadi as ca

    from .compiled import Iteration

    n = A.shape[0]
    k = min(VECTOR_SQUARINGS, max_squarings)
    R, flags, nu = _scaled_pade_casadi(A, tau, scale, max_squarings, 7, PADE7_TARGET,
                                       min_squarings=k)
    D = ca.DM(scale)
    s = ca.SX(0.0)
    for f in flags:
        s = s + f
    init = ca.Function("expm_init", list(inputs),
                       [ca.vec(R), s - float(k), ca.vertcat(ca.densify(b / D), nu)])
    Rs = ca.SX.sym("R", n * n)
    Rm = ca.reshape(Rs, n, n)
    step = ca.Function("expm_step", [Rs], [ca.vec(ca.mtimes(Rm, Rm))])
    carry = ca.SX.sym("carry", n + 1)
    y = carry[:n]
    for _ in range(2 ** k):
        y = ca.mtimes(Rm, y)
    finish = ca.Function("expm_finish", [Rs, carry], [y * D, carry[n]])
    return Iteration(init, step, finish, max_squarings - k)


def reciprocal_casadi(y: Any) -> Any:
    """1/y as a CasADi SX expression that stays a factor of the products it enters: CasADi
    rewrites x * (1/y) into x / y, not x * (0.5 (2/y)), the same number (scaling by a power
    of 2 is exact; for |y| below 2/DBL_MAX, a subnormal pivot, inf instead, which the callers'
    residual checks catch). One division per pivot instead of one per multiplier: a division
    costs several products in the compiled kernels (:mod:`regenopt.compiled`)."""
    return 0.5 * (2.0 / y)


def _solve_no_interchanges(L: Any, R: Any) -> Any:
    """L⁻¹ R for CasADi SX matrices by Gaussian elimination without row interchanges (for a
    matrix diagonally dominant by columns)."""
    import casadi as ca

    n = L.shape[0]
    L = [[L[i, j] for j in range(n)] for i in range(n)]
    R = [[R[i, j] for j in range(R.shape[1])] for i in range(n)]
    inverse = []
    for k in range(n):
        inv = reciprocal_casadi(L[k][k])
        inverse.append(inv)
        for i in range(k + 1, n):
            f = L[i][k] * inv
            for j in range(k + 1, n):
                L[i][j] = L[i][j] - f * L[k][j]
            R[i] = [a - f * b for a, b in zip(R[i], R[k])]
    x: list[Any] = [None] * n
    for k in range(n - 1, -1, -1):
        acc = R[k]
        for j in range(k + 1, n):
            acc = [a - L[k][j] * b for a, b in zip(acc, x[j])]
        x[k] = [a * inverse[k] for a in acc]
    return ca.vertcat(*[ca.horzcat(*row) for row in x])


class DelayExponential:
    """e^{A_s(u) d} b_j for the delayed pairs, by the Padé-6 scaling-and-squaring approximant of
    :func:`expm_casadi`, with its exact first and second derivatives in the
    design u, propagated in forward mode through the chain with numpy (dense n x n products).

    The same approximant as the CasADi graph of ``expm_casadi``; only the derivatives are
    computed here instead of by CasADi's MX differentiation (measured ~10x slower for the
    26-state half car, docs/benchmarks.md).

    Parameters
    ----------
    A_fun : casadi.Function
        u -> (A_s, jacobian of vec(A_s) (n², nv), jacobian of that (n² nv, nv)).
    B : numpy.ndarray
        Scaled input matrix (constant in u).
    pairs : sequence of (j, d)
        Channel column and delay [s] of each delayed column.
    squarings : int
    """

    def __init__(self, A_fun: Any, B: np.ndarray, pairs: Sequence[tuple[int, float]],
                 squarings: int, degree: int = 6) -> None:
        self.A_fun = A_fun
        self.B = np.asarray(B, dtype=float)
        self.pairs = tuple(pairs)
        self.squarings = int(squarings)
        self.coefficients = pade_coefficients(degree)
        self.n = self.B.shape[0]
        self.nv = A_fun.size1_in(0)
        self._index_patterns()
        self._last: tuple[bytes, int, Any] | None = None
        self._stacks: dict[float, tuple[bytes, dict[str, Any], list[Any]]] = {}
        self._current_key = b""

    def _matrices(self, u: np.ndarray, order: int) -> tuple[Any, Any, Any]:
        """A_s, its first derivatives (nv, n, n) and second derivatives (nv, nv, n, n) at u,
        scattered from the (fixed, very sparse) nonzeros of the CasADi Jacobians."""
        n, nv = self.n, self.nv
        A, dA, d2A = self.A_fun(u)
        A = A.full()
        dense = np.zeros((nv, n, n))
        dense[self._d1_index] = np.asarray(dA.nonzeros())
        d2 = None
        if order > 1:
            d2 = np.zeros((nv, nv, n, n))
            d2[self._d2_index] = np.asarray(d2A.nonzeros())
        return A, dense, d2

    def _index_patterns(self) -> None:
        """Where the nonzeros of the Jacobians of vec(A_s) go in the dense derivative arrays
        (vec is column-major: entry (i, j) of A is row i + n j)."""
        n = self.n
        rows, cols = self.A_fun.sparsity_out(1).get_triplet()
        rows, cols = np.asarray(rows), np.asarray(cols)
        self._d1_index = (cols, rows % n, rows // n)
        rows2, l2 = self.A_fun.sparsity_out(2).get_triplet()
        rows2, l2 = np.asarray(rows2), np.asarray(l2)
        m, k2 = rows2 % (n * n), rows2 // (n * n)
        self._d2_index = (k2, l2, m % n, m // n)
        self._second_pairs = sorted({(int(k), int(l)) for k, l in zip(k2, l2)})

    def _exponential(self, A: np.ndarray, dA: np.ndarray, d2A: Any, d: float, order: int,
                     squaring: bool = True) -> tuple[np.ndarray, Any, Any]:
        """R = r(A d / 2^s)^(2^s) and its derivatives (None above ``order``)."""
        import scipy.linalg

        if order == 1 and squaring:
            # the Jacobian's chain, kept for the Hessian contraction at the same point
            f = self._pade_forward(A, dA, d)
            R, dR = f["R"], f["dR"]
            stack = []
            for _ in range(self.squarings):
                stack.append((R, dR))
                dR = dR @ R + R @ dR
                R = R @ R
            self._stacks[d] = (self._current_key, f, stack)
            return R, dR, None
        n = self.n
        scale = d / 2.0 ** self.squarings
        X = A * scale
        dX = dA * scale if order > 0 else None
        d2X = d2A * scale if order > 1 else None
        eye = np.eye(n)
        c = self.coefficients
        nv = A.shape[0] if dA is None else dA.shape[0]
        P = eye
        dP = np.zeros((nv, n, n)) if order > 0 else None
        d2P = np.zeros((nv, nv, n, n)) if order > 1 else None
        num, den = c[0] * eye, c[0] * eye
        dnum = np.zeros((nv, n, n)) if order > 0 else None
        dden = np.zeros((nv, n, n)) if order > 0 else None
        d2num = np.zeros((nv, nv, n, n)) if order > 1 else None
        d2den = np.zeros((nv, nv, n, n)) if order > 1 else None
        for k in range(1, len(c)):
            # P_k = P_{k-1} X; d2 before d1 before the value (each uses the old ones)
            if order > 1:
                cross = dP[:, None] @ dX[None, :]          # [k, l] = dP_k dX_l
                d2P = d2P @ X + cross + cross.swapaxes(0, 1)
                for a, b in self._second_pairs:
                    d2P[a, b] += P @ d2X[a, b]
            if order > 0:
                dP = dP @ X + P @ dX
            P = P @ X
            sign = (-1.0) ** k
            num = num + c[k] * P
            den = den + sign * c[k] * P
            if order > 0:
                dnum = dnum + c[k] * dP
                dden = dden + sign * c[k] * dP
            if order > 1:
                d2num = d2num + c[k] * d2P
                d2den = d2den + sign * c[k] * d2P
        lu = scipy.linalg.lu_factor(den, check_finite=False)
        R = scipy.linalg.lu_solve(lu, num)
        dR = d2R = None
        if order > 0:
            dR = self._solve_stack(lu, dnum - dden @ R)
        if order > 1:
            cross = dden[:, None] @ dR[None, :]          # [k, l] = dden_k dR_l
            d2R = self._solve_stack(lu, d2num - d2den @ R - cross - cross.swapaxes(0, 1))
        if squaring:
            for _ in range(self.squarings):
                if order > 1:
                    d2R = (d2R @ R + dR[:, None] @ dR[None, :] + dR[None, :] @ dR[:, None]
                           + R @ d2R)
                if order > 0:
                    dR = dR @ R + R @ dR
                R = R @ R
        return R, dR, d2R

    @staticmethod
    def _solve_stack(lu: Any, rhs: np.ndarray) -> np.ndarray:
        """den⁻¹ r for a stack of n x n right-hand sides (one LU solve of all columns)."""
        import scipy.linalg

        n = rhs.shape[-1]
        flat = np.moveaxis(rhs.reshape(-1, n, n), 0, 1).reshape(n, -1)
        out = scipy.linalg.lu_solve(lu, flat, check_finite=False)
        return np.moveaxis(out.reshape(n, -1, n), 1, 0).reshape(rhs.shape)

    def _pade_forward(self, A: np.ndarray, dA: np.ndarray, d: float) -> dict[str, Any]:
        """The Padé stage with first derivatives, keeping what its reverse pass needs."""
        import scipy.linalg

        n = self.n
        scale = d / 2.0 ** self.squarings
        X, dX = A * scale, dA * scale
        c = self.coefficients
        eye = np.eye(n)
        Ps, dPs = [eye], [np.zeros_like(dX)]
        num, den = c[0] * eye, c[0] * eye
        dnum, dden = np.zeros_like(dX), np.zeros_like(dX)
        for k in range(1, len(c)):
            dPs.append(dPs[-1] @ X + Ps[-1] @ dX)
            Ps.append(Ps[-1] @ X)
            sign = (-1.0) ** k
            num = num + c[k] * Ps[-1]
            den = den + sign * c[k] * Ps[-1]
            dnum = dnum + c[k] * dPs[-1]
            dden = dden + sign * c[k] * dPs[-1]
        lu = scipy.linalg.lu_factor(den, check_finite=False)
        R = scipy.linalg.lu_solve(lu, num, check_finite=False)
        dR = self._solve_stack(lu, dnum - dden @ R)
        return dict(X=X, dX=dX, scale=scale, Ps=Ps, dPs=dPs, dden=dden, lu=lu, R=R, dR=dR)

    @staticmethod
    def _solve_stack_t(lu: Any, rhs: np.ndarray) -> np.ndarray:
        """den⁻ᵀ r for a stack of n x n right-hand sides."""
        import scipy.linalg

        n = rhs.shape[-1]
        flat = np.moveaxis(rhs.reshape(-1, n, n), 0, 1).reshape(n, -1)
        out = scipy.linalg.lu_solve(lu, flat, trans=1, check_finite=False)
        return np.moveaxis(out.reshape(n, -1, n), 1, 0).reshape(rhs.shape)

    def hessian_contraction(self, u: Any, mu: Any) -> np.ndarray:
        """Σ_i mu_i ∇²G_i(u) (nv x nv) by forward-over-reverse through the whole chain.

        Forward: the Padé stage and the squarings with first derivatives (R_i, dR_i; reused
        from the Jacobian at the same point). Reverse: the adjoint W_i of R_i (W_s = Σ mu_p
        b_pᵀ; W_i = W_{i+1} R_iᵀ + R_iᵀ W_{i+1}) and its directional derivatives dW_i,l,
        then through R_0 = den⁻¹ num and the powers P_j = P_{j-1} X to the adjoint X̄ of
        X = A_s d/2^s and its derivatives; H_kl = ⟨dX̄_l, dX_k⟩ + ⟨X̄, d²X_kl⟩. Equal to the
        forward-over-forward second derivatives of :meth:`evaluate` to rounding (tested).
        """
        import scipy.linalg

        u = np.asarray(u, dtype=float).ravel()
        mu = np.asarray(mu, dtype=float).ravel().reshape(len(self.pairs), self.n)
        A, dA, d2A = self._matrices(u, 2)
        nv, n = self.nv, self.n
        H = np.zeros((nv, nv))
        key = u.tobytes()
        c = self.coefficients
        for d in dict.fromkeys(dd for _, dd in self.pairs):
            cached = self._stacks.get(d)
            if cached is not None and cached[0] == key:
                f, stack = cached[1], cached[2]
            else:
                f = self._pade_forward(A, dA, d)
                stack, R, dR = [], f["R"], f["dR"]
                for _ in range(self.squarings):
                    stack.append((R, dR))
                    dR = dR @ R + R @ dR
                    R = R @ R
            W = sum(np.outer(mu[p], self.B[:, j]) for p, (j, dd) in enumerate(self.pairs)
                    if dd == d)
            dW = np.zeros((nv, n, n))
            for R_i, dR_i in reversed(stack):
                Rt, dRt = R_i.T, dR_i.transpose(0, 2, 1)
                dW = dW @ Rt + W @ dRt + dRt @ W + Rt @ dW
                W = W @ Rt + Rt @ W
            # through R_0 = den⁻¹ num: num̄ = den⁻ᵀ W, den̄ = -num̄ R_0ᵀ (and derivatives)
            lu, R0, dR0, dden = f["lu"], f["R"], f["dR"], f["dden"]
            nb = scipy.linalg.lu_solve(lu, W, trans=1, check_finite=False)
            dnb = self._solve_stack_t(lu, dW - dden.transpose(0, 2, 1) @ nb)
            db = -nb @ R0.T
            ddb = -dnb @ R0.T - nb @ dR0.transpose(0, 2, 1)
            # through the powers P_j = P_{j-1} X (j = 1..m), T_j the total adjoint of P_j
            X, dX, Ps, dPs = f["X"], f["dX"], f["Ps"], f["dPs"]
            Xt, dXt = X.T, dX.transpose(0, 2, 1)
            m = len(c) - 1
            T = c[m] * (nb + (-1.0) ** m * db)
            dT = c[m] * (dnb + (-1.0) ** m * ddb)
            Xbar = np.zeros((n, n))
            dXbar = np.zeros((nv, n, n))
            for j in range(m, 0, -1):
                Xbar += Ps[j - 1].T @ T
                dXbar += dPs[j - 1].transpose(0, 2, 1) @ T + Ps[j - 1].T @ dT
                if j > 1:
                    sign = (-1.0) ** (j - 1)
                    T, dT = (c[j - 1] * (nb + sign * db) + T @ Xt,
                             c[j - 1] * (dnb + sign * ddb) + dT @ Xt + T @ dXt)
            H += np.einsum("lij,kij->kl", dXbar, dX)
            for k, l in self._second_pairs:
                H[k, l] += f["scale"] * np.sum(Xbar * d2A[k, l])
        return 0.5 * (H + H.T)

    def evaluate(self, u: Any, order: int = 0) -> tuple[np.ndarray, Any, Any]:
        """G (n·k, column-major), its Jacobian (n·k, nv) and second derivatives
        (n·k, nv, nv) where ``order`` asks for them."""
        u = np.asarray(u, dtype=float).ravel()
        key = u.tobytes()
        if self._last is not None and self._last[0] == key and self._last[1] >= order:
            # IPOPT asks for g and its Jacobian at the same point: one chain for both
            G, J, H = self._last[2]
            return G, (J if order > 0 else None), (H if order > 1 else None)
        result = self._evaluate(u, order)
        self._last = (key, order, result)
        return result

    def _evaluate(self, u: np.ndarray, order: int) -> tuple[np.ndarray, Any, Any]:
        self._current_key = u.tobytes()
        A, dA, d2A = self._matrices(u, order)
        cache: dict[float, Any] = {}
        G, J, H = [], [], []
        for j, d in self.pairs:
            if d not in cache:
                cache[d] = self._exponential(A, dA, d2A, d, order)
            R, dR, d2R = cache[d]
            b = self.B[:, j]
            G.append(R @ b)
            if order > 0:
                J.append((dR @ b).T)
            if order > 1:
                H.append(np.moveaxis(d2R @ b, -1, 0))
        return (np.concatenate(G), np.concatenate(J) if order > 0 else None,
                np.concatenate(H) if order > 1 else None)
