"""Convex bounds by LMIs (cvxpy): H2 analysis and the H2-optimal active suspension.

Two semidefinite programs on the models of :mod:`regenopt.model`:

* :func:`covariance_sdp` — the stationary covariance (and so every H2 index) of a stable
  model as the smallest X with A X + X Aᵀ + q B Bᵀ ⪯ 0; a cross-check of the Lyapunov
  solution of :func:`regenopt.h2.covariance`.
* :func:`h2_state_feedback` — the full-state feedback u = K x of an ideal force actuator
  between body and wheel (the ``actuator_force`` input of a model built with
  ``ModelStructure(..., actuator=True)``) that minimises a weighted sum of mean squares of
  comfort, handling, stroke and actuator force; :func:`active_front` sweeps the weights.

Because full-state H2 feedback minimises the weighted mean square among *all* causal policies
that measure the state (stochastic LQR: dynamic and nonlinear ones included), it bounds the
weighted objective of every passive, semi-active or regenerative design of the same car: a
passive damper c and spring change Δk are the gain u = -c (v2 - v1) - Δk z2, a transducer
with coil inductance is a dynamic controller, a clipped semi-active damper a nonlinear one.

Formulation (the standard change of variables, Y = K X)
--------------------------------------------------------
Plant ẋ = A x + B_w w + B_u u with E[w w'] = q δ(τ), performance output z = C_z x + D_z u
(:func:`performance_matrices`: the model's C and D rows of ``comfort_weighted``,
``tyre_load_ratio``, ``stroke``, optionally the unweighted ``body_acceleration``, and the
force u, each weighted by √(weight)/scale)::

    minimise    q · trace(W)
    over        X = Xᵀ (n×n), Y (1×n), W = Wᵀ
    subject to  A X + X Aᵀ + B_u Y + Yᵀ B_uᵀ + B_w B_wᵀ ⪯ 0
                [ W                 C_z X + D_z Y ]
                [ (C_z X + D_z Y)ᵀ  X             ] ⪰ 0
    optional    [ F²/q  Y ; Yᵀ  X ] ⪰ 0          (RMS force ≤ F)
                c_s X c_sᵀ ≤ s²/q                 (RMS stroke ≤ s)

and K = Y X⁻¹. At the optimum X is the closed-loop covariance per unit intensity and
q·trace(W) = E[zᵀz] (Schur complement). The result is checked by recomputing the closed loop
with the core engine (:func:`regenopt.h2.covariance`).

Numerics
--------
Solver: CLARABEL, named explicitly. cvxpy installs two SDP-capable solvers as required
dependencies, SCS and CLARABEL, and left to itself (``solve()`` without ``solver``) cvxpy 1.9
picks SCS for an SDP. SCS is a first-order method: on this problem, even self-scaled, it
stops at ``optimal_inaccurate`` with a gain 5 % off the Riccati gain. CLARABEL is an
interior-point method that reaches the tolerances asked (here 1e-9 on gap and feasibility);
``studies/benchmarks/lmi_scaling.py`` measures both.

Scaling: in SI units the states span five decades (tyre deflection ~1e-3 m, filter states
~1), q ~ 1e-3 m²/s and gains ~1e5 N/m; CLARABEL then fails outright (``solver_error``) and
SCS returns ``optimal_inaccurate`` with an objective 58 % too low and a destabilising gain.
The default ``scaling="self"`` solves in the coordinates x = T x̃, u = σ_u ũ, with
T = diag(√diag X_k), σ_u the RMS force and the objective divided by J_k, where X_k, J_k
belong to a stabilising gain K_k: first a reference gain (the actuator as a viscous damper
√(k2 m2)), then the gain of the previous pass; a solve is accepted only with status
``optimal`` *and* a closed loop recomputed by the core engine that agrees with the SDP
(objective within 1e-6, limits met). ``studies/benchmarks/lmi_scaling.py`` measures the
three scalings against the Riccati solution. The program is built once per shape with cvxpy
Parameters (canonicalised once) and solved without warm start, so a result does not depend
on what was solved before.

Well-posedness (checked before solving, :class:`~regenopt.errors.ModelError`):

* D_z must have full column rank: the exact ISO 2631-1 Wk (like the tyre load and the stroke)
  is strictly proper in the force, so without a force weight or an RMS-force limit the
  infimum is reached only with infinite gains (a singular problem).
* every mode of A - B_u R⁻¹Nᵀ on or right of the imaginary axis must be seen by the
  objective (detectability, PBH test). Without a stroke weight or travel limit the stroke
  mode is invisible when the plant has no spring (k2 = 0: the body may sit anywhere above
  the wheel). With k2 > 0 the quarter car in relative coordinates stays detectable without
  a stroke weight (measured: tests solve and cross-check that case).

Examples
--------
>>> import regenopt as ro
>>> from regenopt.lmi import active_plant, h2_state_feedback, ActiveWeights
>>> plant = active_plant(ro.get_vehicle("zuo2013-midsize"), ro.Road.iso8608_class("C"),
...                      ro.mph(60))
>>> design = h2_state_feedback(plant, ActiveWeights(comfort=1, handling=1, stroke=1, force=1))
>>> design.status
'optimal'
>>> round(-design.actuator_power_W / (plant.parameters["k1"] * plant.q / 2), 6)   # Karnopp
1.0
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, Mapping, Sequence

import numpy as np
import scipy.linalg

from .errors import ModelError, ParameterError, SolverError
from .h2 import covariance, indices_from_covariance
from .model import LinearSystem, assemble, model_parameters, model_structure
from .params import QuarterCar, ViscousDamper, _validate, check_number
from .road import Road

__all__ = [
    "ActiveWeights",
    "ObjectiveScales",
    "ActiveDesign",
    "SdpCovariance",
    "active_plant",
    "performance_matrices",
    "closed_loop",
    "covariance_sdp",
    "h2_state_feedback",
    "active_front",
    "weight_sweep",
    "bound_figure",
    "front_record",
    "bound_table",
    "DEFAULT_SOLVER",
    "SOLVER_TOLERANCE",
]

#: SDP solver used unless told otherwise (interior point, a required dependency of cvxpy;
#: cvxpy's own default for SDPs is SCS, which is not accurate enough here).
DEFAULT_SOLVER = "CLARABEL"

#: Feasibility and duality-gap tolerance asked of CLARABEL.
SOLVER_TOLERANCE = 1e-9

#: Largest relative gap accepted between the SDP objective and the objective recomputed by
#: the core engine on the closed loop.
_RECHECK_TOLERANCE = 1e-6

#: Relative size below which a mode counts as unseen by the objective (detectability test).
_DETECT_TOLERANCE = 1e-9

#: Terms of the objective, in words (for messages).
_TERMS = {"comfort": "Wk-weighted body acceleration", "handling": "dynamic tyre load",
          "stroke": "stroke", "force": "actuator force",
          "body_acceleration": "unweighted body acceleration"}

#: Performance outputs of the model and the weight that multiplies each.
_OUTPUT_OF = {"comfort": "comfort_weighted", "handling": "tyre_load_ratio", "stroke": "stroke",
              "body_acceleration": "body_acceleration"}


@dataclass(frozen=True, kw_only=True)
class ActiveWeights:
    """Dimensionless weights of the H2 objective E[zᵀz].

    J = comfort·(a_w/s_c)² + handling·(η/s_h)² + stroke·(z2/s_s)² + force·(u/s_u)²
    + body_acceleration·(a2/s_a)² in mean square, with the scales s of :class:`ObjectiveScales`.

    Attributes
    ----------
    comfort, handling, stroke, force : float
        Weights [-], finite and >= 0.
    body_acceleration : float
        Weight of the *unweighted* body acceleration [-] (default 0). Unlike the Wk-weighted
        one it feeds the force through (a2 = ... + u/m2), so it makes cross terms C_zᵀD_z
        and by itself keeps the problem regular.
    """

    comfort: float = 1.0
    handling: float = 0.0
    stroke: float = 0.0
    force: float = 0.0
    body_acceleration: float = 0.0

    def __post_init__(self) -> None:
        _validate(self, {name: ("-", f"weight of the {what}", "nonnegative")
                         for name, what in _TERMS.items()})

    def as_dict(self) -> dict[str, float]:
        """The weights as a plain dictionary."""
        return dataclasses.asdict(self)


@dataclass(frozen=True, kw_only=True)
class ObjectiveScales:
    """RMS values that make the objective terms dimensionless (typical magnitudes of a
    passenger car on an ISO 8608 class C road at highway speed).

    Attributes
    ----------
    comfort : float
        Weighted RMS body acceleration scale [m/s^2].
    handling : float
        RMS dynamic tyre load ratio scale [-].
    stroke : float
        RMS stroke scale [m].
    force : float
        RMS actuator force scale [N].
    body_acceleration : float
        Unweighted RMS body acceleration scale [m/s^2].
    """

    comfort: float = 1.0
    handling: float = 0.1
    stroke: float = 0.01
    force: float = 1000.0
    body_acceleration: float = 1.0

    def __post_init__(self) -> None:
        units = {"comfort": "m/s^2", "handling": "-", "stroke": "m", "force": "N",
                 "body_acceleration": "m/s^2"}
        _validate(self, {name: (units[name], f"RMS scale of the {what}", "positive")
                         for name, what in _TERMS.items()})


@dataclass(frozen=True)
class SdpCovariance:
    """Stationary covariance of a model computed by semidefinite programming.

    Attributes
    ----------
    X : numpy.ndarray
        State covariance [state units squared], (n, n).
    indices : dict
        The core engine's indices (:func:`regenopt.h2.indices_from_covariance`) of X.
    status, solver : str
        cvxpy status and solver name.
    """

    X: np.ndarray
    indices: Mapping[str, float]
    status: str
    solver: str


@dataclass(frozen=True)
class ActiveDesign:
    """One H2-optimal full-state feedback and its closed-loop performance (per corner, SI).

    Attributes
    ----------
    gain : numpy.ndarray
        K, shape (n,), actuator force u = K x [N per state unit], in the order of ``states``.
    states : tuple of str
        State names of the plant.
    weights : ActiveWeights
    scales : ObjectiveScales
    objective : float
        E[zᵀz] of the SDP [-] (dimensionless weighted mean square).
    objective_closed_loop : float
        The same objective recomputed from the core engine's closed-loop covariance [-].
    indices : dict
        Core-engine indices of the closed loop (:func:`regenopt.h2.indices_from_covariance`):
        comfort_weighted_rms_m_s2, handling_rms, stroke_rms_m ... ``power_mechanical_W`` and
        ``force_rms_N`` there belong to the passive damper c of the plant (0 if c = 0).
    actuator_force_rms_N : float
        RMS actuator force [N].
    actuator_power_W : float
        Mean mechanical power the actuator delivers to the masses, E[u (v2 - v1)] [W]
        (u > 0 pushes body up and wheel down); negative means the actuator absorbs power.
    force_rms_max, stroke_rms_max : float or None
        Limits the design was solved with [N], [m].
    status, solver : str
        Status of the accepted solve and the solver's name.
    passes : int
        Number of rescaled solves.
    accurate : bool
        False only when an inaccurate solve was let through with ``on_inaccurate="warn"``.
    """

    gain: np.ndarray
    states: tuple[str, ...]
    weights: ActiveWeights
    scales: ObjectiveScales
    objective: float
    objective_closed_loop: float
    indices: Mapping[str, float]
    actuator_force_rms_N: float
    actuator_power_W: float
    force_rms_max: float | None
    stroke_rms_max: float | None
    status: str
    solver: str
    passes: int
    accurate: bool = True
    metadata: Mapping[str, Any] = field(default_factory=dict)

    @property
    def actuator_power_absorbed_W(self) -> float:
        """Mean power the actuator absorbs, -E[u (v2 - v1)] [W]."""
        return -self.actuator_power_W

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the point."""
        return {
            "weights": self.weights.as_dict(),
            "scales": dataclasses.asdict(self.scales),
            "objective": self.objective,
            "objective_closed_loop": self.objective_closed_loop,
            **{k: float(v) for k, v in self.indices.items()},
            "actuator_force_rms_N": self.actuator_force_rms_N,
            "actuator_power_W": self.actuator_power_W,
            "actuator_power_absorbed_W": self.actuator_power_absorbed_W,
            "force_rms_max_N": self.force_rms_max,
            "stroke_rms_max_m": self.stroke_rms_max,
            "gain": dict(zip(self.states, (float(g) for g in self.gain))),
            "status": self.status,
            "solver": self.solver,
            "passes": self.passes,
            "accurate": self.accurate,
        }


# ---------------------------------------------------------------------------------------------
# Plant and performance output


def active_plant(
    vehicle: QuarterCar,
    road: Road,
    speed: float,
    *,
    damping: float = 0.0,
    weighting: str | None = "iso2631",
) -> LinearSystem:
    """Quarter car with an ideal force actuator between body and wheel (the core builder).

    Parameters
    ----------
    vehicle : QuarterCar
    road : Road
    speed : float
        Vehicle speed [m/s].
    damping : float
        Passive damper c in parallel with the actuator [N s/m], >= 0 (0: all damping comes
        from the controller).
    weighting : {"iso2631", "zuo-nayfeh", None}
        Comfort weighting filter.

    Returns
    -------
    LinearSystem
        Inputs ``("w", "actuator_force")``.
    """
    damper = ViscousDamper(c=damping, name="passive damper in parallel with the actuator")
    structure = model_structure(vehicle, damper, road, weighting).with_actuator()
    values = model_parameters(vehicle, damper, road, speed)
    metadata = {"road": road.describe(), "road_convention": road.convention,
                "road_intensity_q": values["q"], "speed_m_s": float(speed),
                "weighting": weighting, "vehicle": vehicle.name,
                "suspension": damper.name}
    return assemble(structure, values, metadata=metadata)


def _actuator_columns(plant: LinearSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                    np.ndarray]:
    if "actuator_force" not in plant.inputs:
        raise ModelError(
            "the plant has no 'actuator_force' input: build it with "
            "ModelStructure(..., actuator=True) or regenopt.lmi.active_plant()"
        )
    j = plant.inputs.index("actuator_force")
    A = np.asarray(plant.A, dtype=float)
    B = np.asarray(plant.B, dtype=float)
    return A, B[:, :1], B[:, j:j + 1], np.asarray(plant.D, dtype=float)[:, j:j + 1]


def performance_matrices(
    plant: LinearSystem,
    weights: ActiveWeights,
    scales: ObjectiveScales = ObjectiveScales(),
) -> tuple[np.ndarray, np.ndarray]:
    """C_z, D_z of the weighted performance output z = C_z x + D_z u.

    Rows: comfort (``comfort_weighted``), handling (``tyre_load_ratio``), stroke,
    unweighted ``body_acceleration``, force, each scaled by √(weight)/scale; rows of zero
    weight are kept (they are zero).

    Returns
    -------
    C_z : numpy.ndarray
        (5, n) [1/state unit].
    D_z : numpy.ndarray
        (5, 1) [1/N].
    """
    _, _, _, Du = _actuator_columns(plant)
    C = np.asarray(plant.C, dtype=float)
    D = np.asarray(plant.D, dtype=float)
    n = C.shape[1]
    rows_c, rows_d = [], []
    for name, output in _OUTPUT_OF.items():
        w = getattr(weights, name)
        if output == "comfort_weighted" and plant.structure.weighting is None:
            if w > 0:
                raise ModelError("weights.comfort > 0 needs a plant with a comfort weighting "
                                 "(weighting='iso2631' or 'zuo-nayfeh'); got weighting=None")
            rows_c.append(np.zeros(n))
            rows_d.append(0.0)
            continue
        if w == 0.0:
            rows_c.append(np.zeros(n))
            rows_d.append(0.0)
            continue
        k = plant.output_index(output)
        if D[k, 0] != 0.0:
            raise ModelError(f"output {output!r} has a direct feed-through of the white road "
                             "velocity: its mean square is infinite")
        factor = math.sqrt(w) / getattr(scales, name)
        rows_c.append(factor * C[k])
        rows_d.append(factor * Du[k, 0])
    rows_c.append(np.zeros(n))
    rows_d.append(math.sqrt(weights.force) / scales.force)
    return np.vstack(rows_c), np.array(rows_d).reshape(-1, 1)


def closed_loop(plant: LinearSystem, gain: np.ndarray) -> LinearSystem:
    """The plant with u = K x + r: A + B_u K, C + D_u K (r, the ``actuator_force`` input, is an
    extra force on top of the feedback)."""
    A, _, Bu, Du = _actuator_columns(plant)
    K = np.asarray(gain, dtype=float).reshape(1, -1)
    if K.shape[1] != A.shape[0]:
        raise ParameterError(f"gain must have {A.shape[0]} entries (one per state); "
                             f"got {K.shape[1]}")
    C = np.asarray(plant.C, dtype=float)
    return dataclasses.replace(
        plant, A=A + Bu @ K, C=C + Du @ K,
        metadata={**plant.metadata, "feedback": "u = K x (full state)"},
    )


def _check_well_posed(A: np.ndarray, Bu: np.ndarray, Cz: np.ndarray, Dz: np.ndarray,
                      states: Sequence[str], weights: ActiveWeights,
                      force_limit: bool, stroke_row: np.ndarray | None) -> None:
    """Raise ModelError for a singular or undetectable H2 problem."""
    R = Dz.T @ Dz
    N = Cz.T @ Dz
    if not force_limit and not R[0, 0] > 0:
        raise ModelError(
            "singular H2 problem: weights.force = 0 and no force_rms_max; the comfort "
            "weighting (exact Wk), tyre load and stroke are strictly proper in the actuator "
            "force (D_z = 0), so the optimum needs infinite gains. Give weights.force > 0 or "
            "force_rms_max [N]"
        )
    if R[0, 0] > 0:
        A_t = A - Bu @ np.linalg.solve(R, N.T)
        Q_t = Cz.T @ Cz - N @ np.linalg.solve(R, N.T)
    else:  # a force limit only: the multiplier weighs the force, no cross term
        A_t, Q_t = A, Cz.T @ Cz
    q_norm = float(np.linalg.norm(Q_t, 2))
    if stroke_row is not None:  # a travel limit weighs the stroke through its multiplier
        unit_row = stroke_row / np.linalg.norm(stroke_row)
        Q_t = Q_t + max(q_norm, 1.0) * np.outer(unit_row, unit_row)
        q_norm = float(np.linalg.norm(Q_t, 2))
    q_norm = max(q_norm, 1e-300)
    eig, vec = np.linalg.eig(A_t)
    scale = max(1.0, float(np.max(np.abs(eig))))
    for lam, v in zip(eig, vec.T):
        if lam.real < -_DETECT_TOLERANCE * scale:
            continue
        v = v / np.linalg.norm(v)
        seen = float(np.real(np.conj(v) @ Q_t @ v)) / q_norm
        if seen < _DETECT_TOLERANCE:
            main = states[int(np.argmax(np.abs(v)))]
            hint = ("give weights.stroke > 0 or stroke_rms_max [m]" if weights.stroke == 0
                    and stroke_row is None else "weight an output that sees this mode")
            raise ModelError(
                f"undetectable H2 problem: the mode at s = {lam.real:.3g}{lam.imag:+.3g}j "
                f"(mostly {main!r}) is seen by no weighted output, so the objective cannot "
                f"make the feedback stabilise it and no stabilising optimum exists; {hint}"
            )


# ---------------------------------------------------------------------------------------------
# SDP solves


def _solve(problem: Any, solver: str) -> str:
    import cvxpy as cp

    options: dict[str, Any] = {}
    if solver.upper() == "CLARABEL":
        options = {"tol_gap_abs": SOLVER_TOLERANCE, "tol_gap_rel": SOLVER_TOLERANCE,
                   "tol_feas": SOLVER_TOLERANCE}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # cvxpy's "may be inaccurate"
            problem.solve(solver=solver, warm_start=False, **options)  # history-free
    except cp.error.SolverError:
        return "solver_error"
    return str(problem.status)


def covariance_sdp(system: LinearSystem, *, solver: str = DEFAULT_SOLVER) -> SdpCovariance:
    """Stationary covariance of a stable model by SDP: min trace(T⁻¹ X T⁻¹) subject to
    A X + X Aᵀ + q B Bᵀ ⪯ 0.

    Every feasible X satisfies X ⪰ X_L (the Lyapunov solution), so the minimum is X_L. Solved
    per unit intensity in coordinates scaled by a first SDP pass (see module notes).

    Parameters
    ----------
    system : LinearSystem
        Numeric, asymptotically stable model (the white input is the first column of B).
    solver : str
        cvxpy solver name.

    Returns
    -------
    SdpCovariance

    Raises
    ------
    SolverError
        If the solver does not return ``optimal``.
    """
    import cvxpy as cp

    A = np.asarray(system.A, dtype=float)
    Bw = np.asarray(system.B, dtype=float)[:, :1]
    n = A.shape[0]
    T = np.eye(n)
    status = ""
    for _ in range(2):
        Ti = np.diag(1.0 / np.diag(T))
        As, Bs = Ti @ A @ T, Ti @ Bw
        Xs = cp.Variable((n, n), symmetric=True)
        lyap = As @ Xs + Xs @ As.T + Bs @ Bs.T
        prob = cp.Problem(cp.Minimize(cp.trace(Xs)), [0.5 * (lyap + lyap.T) << 0, Xs >> 0])
        status = _solve(prob, solver)
        if status != "optimal" or Xs.value is None:
            raise SolverError(solver, status, "the model may be unstable or badly scaled; "
                                              "compare regenopt.h2.covariance()")
        X1 = T @ Xs.value @ T
        T = np.diag(np.sqrt(np.maximum(np.diag(X1), 1e-300)))
    X = float(system.q) * 0.5 * (X1 + X1.T)
    X.setflags(write=False)
    idx = {k: float(v) for k, v in indices_from_covariance(system, X).items()}
    return SdpCovariance(X=X, indices=idx, status=status, solver=solver)


@dataclass(frozen=True)
class _FeedbackProgram:
    """The state-feedback SDP in scaled coordinates, with its data as cvxpy Parameters."""

    problem: Any
    X: Any
    Y: Any
    A: Any
    Bu: Any
    Mw: Any
    C: Any
    D: Any
    force_limit: Any
    stroke_form: Any
    stroke_limit: Any


@functools.lru_cache(maxsize=16)
def _feedback_program(n: int, p: int, force_limit: bool, stroke_limit: bool
                      ) -> _FeedbackProgram:
    """Build (once per shape) the DPP program; a solve only sets its Parameters.

    cvxpy then canonicalises each shape once instead of at every solve (about half the time
    of a solve of the 12-state plant). Not safe to share between threads.
    """
    import cvxpy as cp

    A = cp.Parameter((n, n))
    Bu = cp.Parameter((n, 1))
    Mw = cp.Parameter((n, n))
    C = cp.Parameter((p, n))
    D = cp.Parameter((p, 1))
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((1, n))
    W = cp.Variable((p, p), symmetric=True)
    lyap = A @ X + X @ A.T + Bu @ Y + Y.T @ Bu.T + Mw
    Z = C @ X + D @ Y
    schur = cp.bmat([[W, Z], [Z.T, X]])
    cons = [0.5 * (lyap + lyap.T) << 0, 0.5 * (schur + schur.T) >> 0]
    f_lim = s_form = s_lim = None
    if force_limit:
        f_lim = cp.Parameter((1, 1))
        fmat = cp.bmat([[f_lim, Y], [Y.T, X]])
        cons.append(0.5 * (fmat + fmat.T) >> 0)
    if stroke_limit:
        s_form = cp.Parameter((n, n))
        s_lim = cp.Parameter()
        cons.append(cp.trace(s_form @ X) <= s_lim)
    problem = cp.Problem(cp.Minimize(cp.trace(W)), cons)
    return _FeedbackProgram(problem, X, Y, A, Bu, Mw, C, D, f_lim, s_form, s_lim)


def _reference_gain(plant: LinearSystem) -> np.ndarray:
    """A stabilising gain for the first scaling: the actuator as a damper √(k2 m2), plus a
    spring 0.1 k1 if the plant has none (k2 = 0 leaves the stroke free)."""
    p = plant.parameters
    C = np.asarray(plant.C, dtype=float)
    k_add = 0.0 if float(p["k2"]) > 0 else 0.1 * float(p["k1"])
    c_ref = math.sqrt(float(p["m2"]) * (float(p["k2"]) + k_add))
    return (-c_ref * C[plant.output_index("suspension_velocity")]
            - k_add * C[plant.output_index("stroke")])


def _objective_of(Cz: np.ndarray, Dz: np.ndarray, K: np.ndarray, X: np.ndarray) -> float:
    Ccl = Cz + Dz @ K.reshape(1, -1)
    return float(np.trace(Ccl @ X @ Ccl.T))


def h2_state_feedback(
    plant: LinearSystem,
    weights: ActiveWeights,
    scales: ObjectiveScales = ObjectiveScales(),
    *,
    force_rms_max: float | None = None,
    stroke_rms_max: float | None = None,
    solver: str = DEFAULT_SOLVER,
    scaling: Literal["self", "reference", "none"] = "self",
    initial_gain: np.ndarray | None = None,
    max_passes: int = 3,
    on_inaccurate: Literal["raise", "warn"] = "raise",
) -> ActiveDesign:
    """H2-optimal full-state feedback of the ideal actuator, by LMIs (see module notes).

    Parameters
    ----------
    plant : LinearSystem
        Numeric model with an ``actuator_force`` input (:func:`active_plant`).
    weights : ActiveWeights
    scales : ObjectiveScales
    force_rms_max : float, optional
        Upper limit on the RMS actuator force [N], > 0.
    stroke_rms_max : float, optional
        Upper limit on the RMS stroke [m], > 0 (e.g. available travel / 3).
    solver : str
        cvxpy SDP solver (default CLARABEL).
    scaling : {"self", "reference", "none"}
        ``"self"``: rescale from the previous pass until accepted (default); ``"reference"``:
        one pass scaled by the reference gain; ``"none"``: one pass in SI units and the
        physical q (for measurements only: it fails on this model).
    initial_gain : array, optional
        A stabilising gain whose closed loop scales the first pass (e.g. a neighbour on a
        front) [N per state unit].
    max_passes : int
        Solves allowed with ``scaling="self"``.
    on_inaccurate : {"raise", "warn"}
        What to do if no pass is accepted: raise :class:`SolverError` (default), or warn and
        return the last design flagged ``accurate=False`` (never to be plotted as a bound).

    Returns
    -------
    ActiveDesign

    Raises
    ------
    ModelError
        For a singular (no force weight or limit) or undetectable problem, or a plant without
        actuator.
    SolverError
        If the SDP is infeasible (limits too tight) or no solve is accurate.
    """
    if not isinstance(weights, ActiveWeights) or not isinstance(scales, ObjectiveScales):
        raise ParameterError("weights must be an ActiveWeights and scales an ObjectiveScales; "
                             f"got {type(weights).__name__} and {type(scales).__name__}")
    if scaling not in ("self", "reference", "none"):
        raise ParameterError(f"scaling must be 'self', 'reference' or 'none'; got {scaling!r}")
    if on_inaccurate not in ("raise", "warn"):
        raise ParameterError(f"on_inaccurate must be 'raise' or 'warn'; got {on_inaccurate!r}")
    if force_rms_max is not None:
        force_rms_max = check_number("force_rms_max", force_rms_max, positive=True, unit="N")
    if stroke_rms_max is not None:
        stroke_rms_max = check_number("stroke_rms_max", stroke_rms_max, positive=True,
                                      unit="m")
    A, Bw, Bu, _ = _actuator_columns(plant)
    n = A.shape[0]
    q = float(plant.q)
    Cz, Dz = performance_matrices(plant, weights, scales)
    stroke_row = np.asarray(plant.C, dtype=float)[plant.output_index("stroke")]
    _check_well_posed(A, Bu, Cz, Dz, plant.states, weights, force_rms_max is not None,
                      stroke_row if stroke_rms_max is not None else None)

    K_prev = (_reference_gain(plant) if initial_gain is None
              else np.asarray(initial_gain, dtype=float).reshape(-1))
    passes = 1 if scaling != "self" else max(1, int(max_passes))
    last: tuple[str, np.ndarray, float] | None = None
    done = 0
    for k in range(passes):
        if scaling == "none":
            T, sigma_u, J_norm, intensity = np.eye(n), 1.0, 1.0, q
        else:
            X0 = _unit_covariance(A, Bw, Bu, K_prev)
            if X0 is None:
                raise SolverError(solver, last[0] if last else "unstable_scaling_gain",
                                  "the gain used for scaling is not stabilising; give "
                                  "initial_gain or relax the weights")
            T = np.diag(np.sqrt(np.maximum(np.diag(X0), 1e-300)))
            sigma_u = max(math.sqrt(max(float(K_prev @ X0 @ K_prev), 0.0)), 1e-12)
            J_norm = max(_objective_of(Cz, Dz, K_prev, X0), 1e-300)
            intensity = 1.0
        Ti = np.diag(1.0 / np.diag(T))
        prog = _feedback_program(n, Cz.shape[0], force_rms_max is not None,
                                 stroke_rms_max is not None)
        Bws = Ti @ Bw
        prog.A.value = Ti @ A @ T
        prog.Bu.value = Ti @ Bu * sigma_u
        prog.Mw.value = intensity * (Bws @ Bws.T)
        prog.C.value = Cz @ T / math.sqrt(J_norm)
        prog.D.value = Dz * sigma_u / math.sqrt(J_norm)
        if force_rms_max is not None:
            prog.force_limit.value = np.array([[force_rms_max ** 2 / (q / intensity)
                                                / sigma_u ** 2]])
        if stroke_rms_max is not None:
            cs = stroke_row @ T
            prog.stroke_form.value = np.outer(cs, cs)
            prog.stroke_limit.value = stroke_rms_max ** 2 / (q / intensity)
        prob, Xs, Ys = prog.problem, prog.X, prog.Y
        Xs.value = Ys.value = None  # the program is reused: never read a previous solve
        status = _solve(prob, solver)
        done = k + 1
        if status in ("infeasible", "infeasible_inaccurate"):
            raise SolverError(solver, status, "no stabilising feedback meets the limits; "
                                              "relax force_rms_max or stroke_rms_max")
        if status not in ("optimal", "optimal_inaccurate") or Xs.value is None \
                or Ys.value is None:
            last = (status, np.full(n, math.nan), math.nan)
            break
        K = sigma_u * (Ys.value @ np.linalg.inv(Xs.value) @ Ti).reshape(-1)
        J_sdp = float(prob.value) * J_norm * (q / intensity)
        last = (status, K, J_sdp)
        X_cl = _unit_covariance(A, Bw, Bu, K)
        if X_cl is not None:
            J_cl = q * _objective_of(Cz, Dz, K, X_cl)
            within = (force_rms_max is None
                      or q * float(K @ X_cl @ K) <= force_rms_max ** 2 * (1 + _RECHECK_TOLERANCE))
            within &= (stroke_rms_max is None or q * float(stroke_row @ X_cl @ stroke_row)
                       <= stroke_rms_max ** 2 * (1 + _RECHECK_TOLERANCE))
            if (status == "optimal" and within
                    and abs(J_cl - J_sdp) <= _RECHECK_TOLERANCE * abs(J_cl)):
                return _design(plant, K, weights, scales, J_sdp, force_rms_max,
                               stroke_rms_max, status, solver, done, True)
            K_prev = K
        elif scaling == "self":
            break

    status, K, J_sdp = last if last is not None else ("not_solved", K_prev, math.nan)
    hint = ("status 'optimal' but the closed loop recomputed by Lyapunov disagrees (objective "
            "or limits) " if status == "optimal" else "")
    objective = f"SDP objective {J_sdp:.4g}" if math.isfinite(J_sdp) else "no SDP objective"
    hint += (f"after {done} pass(es) with scaling={scaling!r} ({objective}); "
             + ("use scaling='self'" if scaling != "self" else "raise max_passes")
             + ", give initial_gain (a neighbour's gain) or weights closer to 1; the "
             "solution is not returned as a bound")
    if on_inaccurate == "raise" or not np.all(np.isfinite(K)):
        raise SolverError(solver, status, hint)
    if _unit_covariance(A, Bw, Bu, K) is None:
        raise SolverError(solver, status, "the returned gain does not stabilise the plant; "
                          + hint)
    warnings.warn(f"{solver} status {status!r}: {hint}", RuntimeWarning, stacklevel=2)
    return _design(plant, K, weights, scales, J_sdp, force_rms_max, stroke_rms_max, status,
                   solver, done, False)


def _unit_covariance(A: np.ndarray, Bw: np.ndarray, Bu: np.ndarray,
                     K: np.ndarray) -> np.ndarray | None:
    """Closed-loop covariance per unit intensity, or None if A + B_u K is not stable."""
    Acl = A + Bu @ K.reshape(1, -1)
    if not np.all(np.isfinite(Acl)) or np.max(np.linalg.eigvals(Acl).real) >= 0:
        return None
    X = scipy.linalg.solve_continuous_lyapunov(Acl, -(Bw @ Bw.T))
    return 0.5 * (X + X.T)


def _design(plant: LinearSystem, K: np.ndarray, weights: ActiveWeights,
            scales: ObjectiveScales, J_sdp: float, force_rms_max: float | None,
            stroke_rms_max: float | None, status: str, solver: str, passes: int,
            accurate: bool) -> ActiveDesign:
    """Closed-loop indices by the core engine."""
    cl = closed_loop(plant, K)
    try:
        X = covariance(cl)
    except ModelError as exc:
        raise SolverError(solver, status, f"the feedback does not stabilise the plant ({exc})"
                          ) from None
    idx = {k: float(v) for k, v in indices_from_covariance(cl, X).items()}
    Cz, Dz = performance_matrices(plant, weights, scales)
    v_rel = np.asarray(cl.C, dtype=float)[cl.output_index("suspension_velocity")]
    gain = np.array(K, dtype=float)
    gain.setflags(write=False)
    return ActiveDesign(
        gain=gain,
        states=tuple(plant.states),
        weights=weights,
        scales=scales,
        objective=J_sdp,
        objective_closed_loop=_objective_of(Cz, Dz, K, X),
        indices=idx,
        actuator_force_rms_N=math.sqrt(max(float(K @ X @ K), 0.0)),
        actuator_power_W=float(K @ X @ v_rel),
        force_rms_max=force_rms_max,
        stroke_rms_max=stroke_rms_max,
        status=status,
        solver=solver,
        passes=passes,
        accurate=accurate,
        metadata=dict(plant.metadata),
    )


# ---------------------------------------------------------------------------------------------
# Fronts


def weight_sweep(
    n: int,
    *,
    handling_ratio: tuple[float, float] = (1e-2, 1e2),
    stroke: float = 0.1,
    force: float = 0.01,
) -> tuple[ActiveWeights, ...]:
    """``n`` weights from comfort-heavy to handling-heavy at fixed stroke and force weights.

    Comfort and handling weights are 1/(1 + r) and r/(1 + r) with r log-spaced over
    ``handling_ratio`` [-].
    """
    if int(n) < 1:
        raise ParameterError(f"n (number of front points) must be >= 1; got {n!r}")
    lo = check_number("handling_ratio[0]", handling_ratio[0], positive=True, unit="-")
    hi = check_number("handling_ratio[1]", handling_ratio[1], positive=True, unit="-")
    ratios = np.geomspace(lo, hi, int(n)) if n > 1 else np.array([math.sqrt(lo * hi)])
    return tuple(ActiveWeights(comfort=1.0 / (1.0 + r), handling=r / (1.0 + r), stroke=stroke,
                               force=force) for r in ratios)


def active_front(
    plant: LinearSystem,
    weights: Sequence[ActiveWeights],
    scales: ObjectiveScales = ObjectiveScales(),
    *,
    progress: Callable[[int, int, ActiveDesign], Any] | None = None,
    **kwargs: Any,
) -> tuple[ActiveDesign, ...]:
    """H2-optimal designs for each of ``weights``, each solve scaled by its neighbour's gain.

    Parameters
    ----------
    plant : LinearSystem
    weights : sequence of ActiveWeights
    scales : ObjectiveScales
    progress : callable, optional
        Called as ``progress(k, n, design)`` after each point (e.g. to print to stderr).
    **kwargs
        Passed to :func:`h2_state_feedback` (limits, solver, scaling, on_inaccurate).

    Returns
    -------
    tuple of ActiveDesign
        In the order of ``weights``. With ``on_inaccurate="warn"`` inaccurate points are
        included flagged ``accurate=False``; plot only the accurate ones.
    """
    out: list[ActiveDesign] = []
    gain = kwargs.pop("initial_gain", None)
    for k, w in enumerate(weights):
        design = h2_state_feedback(plant, w, scales, initial_gain=gain, **kwargs)
        if design.accurate:
            gain = design.gain
        out.append(design)
        if progress is not None:
            progress(k + 1, len(weights), design)
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# Figure


def bound_figure(
    designs: Sequence[ActiveDesign],
    *,
    fronts: Mapping[str, Sequence[tuple[float, float]]] | None = None,
    markers: Mapping[str, tuple[float, float]] | None = None,
    limited: Mapping[str, Sequence[ActiveDesign]] | None = None,
    annotate_every: int = 3,
    title: str = "",
) -> Any:
    """Comfort-handling figure of the active bound, with other fronts on the same axes.

    Left: weighted RMS body acceleration vs RMS dynamic tyre load for the bound (points
    annotated with RMS actuator force and mean actuator power) and each of ``fronts``.
    Right: RMS actuator force and mean power absorbed by the actuator along the bound.

    Parameters
    ----------
    designs : sequence of ActiveDesign
        Accurate designs only (raises ParameterError otherwise: an inaccurate solve is never
        drawn as a bound).
    fronts : mapping, optional
        Label -> (comfort [m/s^2], handling [-]) points, drawn as lines in the given order.
    markers : mapping, optional
        Label -> one (comfort, handling) point, e.g. the nominal passive car.
    limited : mapping, optional
        Label -> further accurate designs (e.g. a bound under an RMS-force limit), drawn as
        thin dashed lines on both panels, without annotations.
    annotate_every : int
        Annotate every k-th bound point.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .plotting import label_axis, new_figure

    extra = {label: sorted(ds, key=lambda d: d.indices["comfort_weighted_rms_m_s2"])
             for label, ds in (limited or {}).items()}
    bad = [d.status for d in [*designs, *(d for ds in extra.values() for d in ds)]
           if not d.accurate]
    if bad:
        raise ParameterError(f"bound_figure() draws accurate designs only; got status {bad}")
    if not designs:
        raise ParameterError("bound_figure() needs at least one design")
    pts = sorted(designs, key=lambda d: d.indices["comfort_weighted_rms_m_s2"])
    comfort = np.array([d.indices["comfort_weighted_rms_m_s2"] for d in pts])
    handling = np.array([d.indices["handling_rms"] for d in pts])
    force = np.array([d.actuator_force_rms_N for d in pts])
    absorbed = np.array([d.actuator_power_absorbed_W for d in pts])

    fig, (ax, ax2) = new_figure(1, 2, width=5.6, height=4.4)
    for k, (label, points) in enumerate((fronts or {}).items()):
        xy = np.array(sorted(points))
        ax.plot(xy[:, 0], xy[:, 1], ["-", "--", ":", "-."][k % 4], color=f"C{k}", label=label)
    for label, (x, y) in (markers or {}).items():
        ax.plot([x], [y], "o", color="0.3", ms=5, label=label)
    ax.plot(comfort, handling, "-", color="C3", marker="D", ms=3.5, lw=2.0,
            label="H2-optimal active bound (full state)")
    for k, (label, ds) in enumerate(extra.items()):
        ax.plot([d.indices["comfort_weighted_rms_m_s2"] for d in ds],
                [d.indices["handling_rms"] for d in ds], ":", color=f"C{4 + k}", lw=2.2,
                label=label)
    step = max(1, int(annotate_every))
    for k in range(0, len(pts), step):
        ax.annotate(f"{force[k]:.0f} N\n{-absorbed[k]:+.0f} W", (comfort[k], handling[k]),
                    textcoords="offset points", xytext=(8, 2) if k == 0 else (-8, -22),
                    fontsize=7, color="C3", ha="left" if k == 0 else "center")
    label_axis(ax, x=("ride comfort: weighted RMS body acceleration", "m/s^2"),
               y=("road handling: RMS dynamic tyre load", "-"))
    ax.legend(fontsize=8, loc="upper right",
              title="bound labels: RMS actuator force,\nmean actuator power E[u (v2 - v1)]",
              title_fontsize=7)
    ax.set_ylim(0.0, None)
    if title:
        fig.suptitle(title, fontsize=9)

    ax2.plot(comfort, force, "-", marker="D", ms=3.5, color="C3", label="RMS actuator force")
    for k, (label, ds) in enumerate(extra.items()):
        ax2.plot([d.indices["comfort_weighted_rms_m_s2"] for d in ds],
                 [d.actuator_force_rms_N for d in ds], ":", color=f"C{4 + k}", lw=2.2,
                 label=label)
    label_axis(ax2, x=("ride comfort: weighted RMS body acceleration", "m/s^2"),
               y=("RMS actuator force", "N"))
    twin = ax2.twinx()
    twin.plot(comfort, absorbed, "--", color="k", label="mean power absorbed by the actuator")
    label_axis(twin, y=("mean power absorbed, -E[u (v2 - v1)]", "W"))
    top = max(float(np.max(absorbed)) * 1.3, 1.0)
    twin.set_ylim(min(0.0, float(np.min(absorbed)) * 1.3), top)
    lines = ax2.get_lines() + twin.get_lines()
    ax2.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper left")
    ax2.set_title("along the bound", fontsize=9)
    return fig


def bound_table(designs: Sequence[ActiveDesign]) -> list[str]:
    """Text table of a bound: comfort, handling, stroke, RMS force and mean actuator power."""
    lines = [f"{'comfort [m/s^2]':>16} {'handling [-]':>13} {'stroke [mm]':>12} "
             f"{'force RMS [N]':>14} {'E[u(v2-v1)] [W]':>16}"]
    for d in designs:
        i = d.indices
        lines.append(f"{i['comfort_weighted_rms_m_s2']:16.4f} {i['handling_rms']:13.4f} "
                     f"{1e3 * i['stroke_rms_m']:12.2f} {d.actuator_force_rms_N:14.1f} "
                     f"{d.actuator_power_W:16.3f}")
    return lines


def front_record(designs: Sequence[ActiveDesign], plant: LinearSystem) -> dict[str, Any]:
    """JSON-ready record of a bound: points, plant parameters, convention and q."""
    from .io import provenance

    return provenance(
        kind="h2_optimal_active_bound",
        per="corner",
        feedback="full-state u = K x, ideal force actuator between body and wheel",
        solver=designs[0].solver if designs else DEFAULT_SOLVER,
        solver_tolerance=SOLVER_TOLERANCE,
        road=plant.metadata.get("road"),
        road_convention=plant.metadata.get("road_convention"),
        road_intensity_q=float(plant.q),
        speed_m_s=plant.metadata.get("speed_m_s"),
        weighting=plant.structure.weighting,
        parameters={k: float(v) for k, v in plant.parameters.items()},
        actuator_power_sign="actuator_power_W = E[u (v2 - v1)] > 0: the actuator supplies "
                            "power; < 0: it absorbs",
        note="force_rms_N and power_mechanical_W are those of the passive damper c in "
             "parallel with the actuator (0 when c = 0); the actuator's are "
             "actuator_force_rms_N and actuator_power_W",
        points=[d.as_dict() for d in designs],
    )
