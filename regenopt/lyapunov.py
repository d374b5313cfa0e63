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
* the noise intensity of delayed inputs (the wheelbase delay), exactly.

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
from typing import Any

import numpy as np
import scipy.linalg

from .errors import ModelError

__all__ = [
    "STABILITY_MARGIN",
    "SPREAD_LIMIT",
    "SPREAD_WARN",
    "StabilityVerdict",
    "stability",
    "check_stable",
    "solve_unit",
    "noise_intensity",
    "covariance",
    "expm_casadi",
    "squarings_for",
]

#: Damping ratio -Re λ/|λ| a mode must exceed to count as asymptotically stable.
STABILITY_MARGIN = 1e-10
#: Eigenvalue ratio max|λ| / min(-Re λ) above which the covariance is refused.
SPREAD_LIMIT = 1e16
#: Eigenvalue ratio above which a warning is given (digits may be lost).
SPREAD_WARN = 1e12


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
    eig = np.linalg.eigvals(A)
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
        raise ModelError(
            f"model is not asymptotically stable (eigenvalue {verdict.worst_eigenvalue:.4g} "
            f"1/s has damping ratio {verdict.damping_ratio:.2g}): mean-square responses are "
            "unbounded; check for zero damping"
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
    X = scipy.linalg.solve_continuous_lyapunov(np.asarray(A, dtype=float),
                                               -np.asarray(Q, dtype=float))
    return 0.5 * (X + X.T)


def _delayed_columns(A: np.ndarray, B: np.ndarray, delays: list[float]) -> dict[float, Any]:
    """e^{A d} for each distinct positive relative delay d (numeric, exact)."""
    out: dict[float, Any] = {}
    for dj in delays:
        for dl in delays:
            d = dl - dj
            if d > 0 and d not in out:
                out[d] = scipy.linalg.expm(A * d)
    return out


def noise_intensity(system: Any) -> np.ndarray:
    """The unit-intensity right-hand side Q of A X + X Aᵀ + q Q = 0, delays included.

    See the module notes: Q = Σ_{j,l} I_{s_j s_l} G_jl over the noise channels of
    ``system.noise``.
    """
    A = np.asarray(system.A, dtype=float)
    B = np.asarray(system.B, dtype=float)
    noise = system.noise
    cols = system.noise_columns
    delays = [float(d) for d in noise.delays]
    if any(not (math.isfinite(d) and d >= 0) for d in delays):
        raise ModelError(f"input delays must be finite and >= 0 [s]; got {delays}")
    expms = _delayed_columns(A, B, delays)
    n = A.shape[0]
    Q = np.zeros((n, n))
    for j, cj in enumerate(cols):
        for l, cl in enumerate(cols):
            weight = noise.intensity[noise.sources[j]][noise.sources[l]]
            if weight == 0.0:
                continue
            d = delays[l] - delays[j]
            bj, bl = B[:, cj], B[:, cl]
            if d > 0:
                bj = expms[d] @ bj
            elif d < 0:
                bl = expms[-d] @ bl
            Q += weight * np.outer(bj, bl)
    return 0.5 * (Q + Q.T)


def covariance(system: Any) -> np.ndarray:
    """Stationary state covariance X of a numeric model [state units squared].

    Solves A X + X Aᵀ + q Q = 0 at unit intensity (Q of :func:`noise_intensity`) and scales by
    q afterwards.

    Raises
    ------
    ModelError
        If A is not asymptotically stable, too stiff, or X overflows.
    """
    A = np.asarray(system.A, dtype=float)
    if not np.all(np.isfinite(np.asarray(system.B, dtype=float))):
        raise ModelError("model matrices are not finite: a parameter is too large or too "
                         "small for double precision")
    check_stable(A)
    X = float(system.q) * solve_unit(A, noise_intensity(system))
    if not np.all(np.isfinite(X)):
        raise ModelError("state covariance overflows double precision: the road intensity "
                         f"q = {float(system.q):.3g} m^2/s is too large")
    return X


def _pade_coefficients(m: int) -> list[float]:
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
    c = _pade_coefficients(degree)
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
