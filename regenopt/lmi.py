"""Convex bounds by LMIs (cvxpy): H2 analysis and the H2-optimal active suspension.

Two semidefinite programs on the models of :mod:`regenopt.model`:

* :func:`covariance_sdp` — the stationary covariance (and so every H2 index) of a stable
  model as the smallest X with A X + X Aᵀ + q B Bᵀ ⪯ 0; a cross-check of the Lyapunov
  solution of :func:`regenopt.h2.covariance`.
* :func:`harvest_state_feedback` — the harvest-aware bound: the transducer's coil current as
  the controller's (:func:`harvest_plant`), the least weighted objective at a bus power
  P_bus = -(k_e/k_t) E[u (v2 - v1)] - R/(M k_t)² E[u²] ≥ W, with the Lyapunov equality;
  :func:`max_harvest_power`, :func:`harvest_front`, :func:`harvest_optimal_gain`
  (docs/lmi.md, "The harvesting bound"); with the coil inductance as a state the converter
  voltage v_c is the input, P_bus = E[v_c i] is linear in Y and the RMS voltage is limited
  (``voltage_rms_max``; docs/lmi.md, "Coil inductance as a state");
* :func:`h2_state_feedback` — the full-state feedback u = K x of ideal force actuators
  between body and wheel (the ``actuator_force`` inputs of a model built with
  ``ModelStructure.with_actuator()``, one per corner) that minimises a weighted sum of mean
  squares of comfort, handling, stroke and actuator force; :func:`active_front` sweeps the
  weights.

Stability verdicts, covariances and the unit noise intensity come from
:mod:`regenopt.lyapunov` (a gain is stabilising only by :func:`regenopt.lyapunov.stability`).

Half car
--------
The rear road is the front road delayed by τ = (a + b)/V; with that delay the H2 synthesis is
not an LMI. :func:`active_plant` therefore returns, for a :class:`~regenopt.params.HalfCar`,
the *preview plant* (:func:`preview_plant`): the delay replaced by its all-pass diagonal Padé
approximant of order N (:func:`pade_delay`), whose states are driven by the front road and
measured by the controller. The optimum J*_N is a lower bound on the weighted objective of
every controller that measures the vehicle's state (passive, semi-active, regenerative), up to
that design's Padé error, which is measured (:func:`pade_error`,
:func:`reference_pade_error`; N is chosen so that it is at most :data:`PADE_ERROR_TARGET`
on a passive reference design). It includes the benefit of previewing the rear road in the
front road. Weights: :class:`HalfCarWeights` (comfort at the CG and/or named body points,
handling, stroke and force per axle). Each point's indices are the core engine's on the
preview closed loop; :attr:`ActiveDesign.exact_delay` gives those of the same controller
with the exact delay (:func:`restore_delay`). See docs/lmi.md, "The half car".

Full car
--------
The same for a :class:`~regenopt.params.FullCar`: four actuators, weights
:class:`FullCarWeights` (:func:`full_car_weight_sweep`), the road's sources those of its
``road_tracks`` model (the common and the difference track, or left and right), each delayed
channel previewed from the undelayed channel of its own source (:func:`preview_plant`).
Without limits its points are best solved by ``method="riccati"`` (the SDP over its 30 to 42
states takes about a minute). See docs/lmi.md, "The full car".

Because full-state H2 feedback minimises the weighted mean square among *all* causal policies
that measure the state (stochastic LQR: dynamic and nonlinear ones included), it bounds the
weighted objective of every passive, semi-active or regenerative design of the same car: a
passive damper c and spring change Δk are the gain u = -c (v2 - v1) - Δk z2, a transducer
with coil inductance is a dynamic controller, a clipped semi-active damper a nonlinear one.

Formulation (the standard change of variables, Y = K X)
--------------------------------------------------------
Plant ẋ = A x + B_w w + B_u u with E[w w'] = q δ(τ) (with several noise channels B_w B_wᵀ is
the unit intensity M_w of :func:`regenopt.lyapunov.noise_intensity`; B_u has one column per
actuator and Y one row), performance output z = C_z x + D_z u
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
from typing import Any, Callable, ClassVar, Literal, Mapping, Sequence

import numpy as np
import scipy.linalg

from . import lyapunov
from .elements import Transducer as TransducerElement
from .errors import ModelError, ParameterError, SolverError
from .h2 import covariance, indices_from_covariance
from .model import LinearSystem, assemble, model_parameters, model_structure
from .params import QuarterCar, Vehicle, ViscousDamper, _validate, check_number
from .road import Road
from .vehicles import FULL_CAR_CORNERS, corner_name

__all__ = [
    "ActiveWeights",
    "HalfCarWeights",
    "ObjectiveScales",
    "ActiveDesign",
    "SdpCovariance",
    "active_plant",
    "pade_delay",
    "preview_plant",
    "restore_delay",
    "pade_error",
    "reference_pade_error",
    "exact_preview_objective",
    "performance_matrices",
    "closed_loop",
    "covariance_sdp",
    "h2_state_feedback",
    "active_front",
    "weight_sweep",
    "half_car_weight_sweep",
    "FullCarWeights",
    "full_car_weight_sweep",
    "add_sweep_options",
    "bound_axes",
    "bound_figure",
    "front_record",
    "bound_table",
    "riccati_gain",
    "InerterElement",
    "ConverterCoilElement",
    "harvest_plant",
    "karnopp_power",
    "max_harvest_power",
    "harvest_state_feedback",
    "harvest_optimal_gain",
    "harvest_levels",
    "harvest_front",
    "harvest_csv",
    "harvest_table",
    "harvest_record",
    "HARVEST_COLUMNS",
    "HARVEST_POWER_TOLERANCE",
    "RICCATI_SOLVER",
    "DEFAULT_SOLVER",
    "SOLVER_TOLERANCE",
    "VEHICLE_SOLVER_TOLERANCE",
    "PADE_ERROR_TARGET",
    "PADE_ORDERS",
]

#: SDP solver used unless told otherwise (interior point, a required dependency of cvxpy;
#: cvxpy's own default for SDPs is SCS, which is not accurate enough here).
DEFAULT_SOLVER = "CLARABEL"

#: Largest relative index error of the Padé treatment of the wheelbase delay, measured on the
#: passive reference design, that :func:`active_plant` accepts when it chooses the order.
PADE_ERROR_TARGET = 1e-5

#: Orders :func:`active_plant` tries, smallest first (the last is used if none meets the
#: target; its measured error is reported with the bound).
PADE_ORDERS = (4, 6, 8, 10, 12, 14, 16, 20)

#: Feasibility and duality-gap tolerance asked of CLARABEL.
SOLVER_TOLERANCE = 1e-9

#: The same for a multi-corner plant (the half car's 24 to 32 states): at 1e-9 CLARABEL ends
#: ``optimal_inaccurate`` at handling-heavy weights; at 1e-8 it converges and the core
#: recheck below (1e-6) still decides acceptance.
VEHICLE_SOLVER_TOLERANCE = 1e-8

#: Largest relative gap accepted between the SDP objective and the objective recomputed by
#: the core engine on the closed loop.
_RECHECK_TOLERANCE = 1e-6

#: An RMS index below this fraction of the largest RMS index of its unit is taken as round-off
#: of the covariance (its mean square 1e-12 of the other's) by the Padé error measures.
_ROUND_OFF_RMS = 1e-6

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
        _validate(self, {name: (units[name], f"RMS scale of the {what}", "scale")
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

def _per_corner(label: str, value: Any, corners: tuple[str, ...] = ("front", "rear")
                ) -> tuple[tuple[str, float], ...]:
    """A weight given for every corner (one number) or per corner (a mapping), checked."""
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(corners))
        if unknown:
            raise ParameterError(f"{label}: corners are {', '.join(corners)}; got "
                                 f"{unknown[0]!r}")
        items = [(c, value.get(c, 0.0)) for c in corners]
    else:
        items = [(c, value) for c in corners]
    return tuple((c, check_number(f"{label}[{c}]" if isinstance(value, Mapping) else label, w,
                                  unit="-", description=f"weight of the {_TERMS[label]}",
                                  nonnegative=True))
                 for c, w in items)


@dataclass(frozen=True, kw_only=True)
class HalfCarWeights:
    """Dimensionless weights of the half car's H2 objective E[zᵀz].

    J = Σ_loc comfort_loc·(a_w,loc/s_c)² + Σ_corner [handling·(η/s_h)² + stroke·(z2/s_s)²
    + force·(u/s_u)²] with the scales s of :class:`ObjectiveScales` (the same scale at
    every corner).

    Attributes
    ----------
    comfort : mapping of str to float
        Weight of the Wk-weighted vertical acceleration [-] at each location: ``"cg"`` (the
        model output ``comfort_weighted``) or a named body point of the vehicle
        (``"driver"``: ``driver.comfort_weighted``). A single number weights the CG.
    handling, stroke, force : float or mapping of str to float
        Weights [-] of each corner's dynamic tyre load ratio ``<corner>.tyre_load_ratio``,
        stroke ``<corner>.stroke`` and actuator force ``<corner>.actuator_force``; one number
        for both corners or ``{"front": w, "rear": w}`` (a missing corner weighs 0).

    All weights are finite and >= 0. They are stored as tuples of (name, weight) pairs;
    :meth:`as_dict` gives the flat names (``driver.comfort``, ``front.handling``).
    :class:`FullCarWeights` is the same for the four corners of a full car.
    """

    #: The corners the per-corner weights belong to.
    corners: ClassVar[tuple[str, ...]] = ("front", "rear")

    comfort: Any = (("cg", 1.0),)
    handling: Any = 0.0
    stroke: Any = 0.0
    force: Any = 0.0

    def __post_init__(self) -> None:
        comfort = self.comfort
        if not isinstance(comfort, Mapping):
            comfort = dict(comfort) if isinstance(comfort, tuple) else {"cg": comfort}
        pairs = []
        for loc, w in comfort.items():
            if not isinstance(loc, str) or not loc.isidentifier():
                raise ParameterError(f"comfort location must be 'cg' or a body point name "
                                     f"(e.g. 'driver'); got {loc!r}")
            pairs.append((loc, check_number(f"comfort[{loc}]", w, unit="-",
                                            description="weight of the Wk-weighted body "
                                                        "acceleration", nonnegative=True)))
        object.__setattr__(self, "comfort", tuple(pairs))
        for label in ("handling", "stroke", "force"):
            value = getattr(self, label)
            if isinstance(value, tuple):
                value = dict(value)
            object.__setattr__(self, label, _per_corner(label, value, self.corners))

    @classmethod
    def from_active(cls, weights: ActiveWeights, comfort_at: Sequence[str] = ("cg",)
                    ) -> "HalfCarWeights":
        """The quarter-car weights at every corner, comfort at each of ``comfort_at``."""
        if weights.body_acceleration != 0.0:
            raise ParameterError("weights.body_acceleration is a quarter-car weight; the half "
                                 "car's bound weighs the Wk comfort, handling, stroke and "
                                 "force (HalfCarWeights)")
        return cls(comfort={loc: weights.comfort for loc in comfort_at},
                   handling=weights.handling, stroke=weights.stroke, force=weights.force)

    def as_dict(self) -> dict[str, float]:
        """Flat names: ``comfort`` (CG), ``<point>.comfort``, ``<corner>.handling`` ..."""
        out = {("comfort" if loc == "cg" else f"{loc}.comfort"): w for loc, w in self.comfort}
        for label in ("handling", "stroke", "force"):
            out.update({f"{c}.{label}": w for c, w in getattr(self, label)})
        return out


@dataclass(frozen=True)
class ActiveDesign:
    """One H2-optimal full-state feedback and its closed-loop performance (SI units).

    Attributes
    ----------
    gain : numpy.ndarray
        K, actuator force u = K x [N per state unit], in the order of ``states``: shape (n,)
        for one actuator (quarter car), (m, n) for m actuators in the order of ``actuators``.
    states : tuple of str
        State names of the plant.
    weights : ActiveWeights
    scales : ObjectiveScales
    objective : float
        E[zᵀz] of the SDP [-] (dimensionless weighted mean square).
    objective_closed_loop : float
        The same objective recomputed from the core engine's closed-loop covariance of the
        synthesis plant [-] (a half car's: the Padé preview plant).
    indices : dict
        Core-engine indices of the closed loop (:func:`regenopt.h2.indices_from_covariance`):
        comfort_weighted_rms_m_s2, handling_rms, stroke_rms_m ... ``power_mechanical_W`` and
        ``force_rms_N`` there belong to the passive damper c of the plant (0 if c = 0). For
        a half car: the flat names (``front.handling_rms``, ``driver.…``) of the closed loop
        with the *exact* wheelbase delay restored (:func:`restore_delay`).
    actuator_force_rms_N : float
        RMS actuator force [N] (several actuators: the root of the sum of their mean squares).
    actuator_power_W : float
        Mean mechanical power the actuator(s) deliver to the masses, Σ E[u (v2 - v1)] [W]
        (u > 0 pushes body up and wheel down); negative means the actuators absorb power.
    force_rms_max, stroke_rms_max : float or None
        Limits the design was solved with [N], [m].
    status, solver : str
        Status of the accepted solve and the solver's name.
    passes : int
        Number of rescaled solves.
    accurate : bool
        False only when an inaccurate solve was let through with ``on_inaccurate="warn"``.
    metadata : dict
        The plant's metadata.
    actuators : tuple of str
        Actuator inputs (``actuator_force``; ``front.actuator_force``, ``rear.actuator_force``).
    actuator_forces_rms_N, actuator_powers_W : dict
        Per actuator (several actuators only) [N], [W].
    objective_exact_delay : float or None
        Half car: the objective of the same controller (its Padé states a filter of the
        front road, i.e. a preview controller) with the exact wheelbase delay [-].
    pade_order : int or None
        Half car: order of the Padé approximant of the delay in the synthesis plant.
    exact_delay : dict or None
        Half car: the same controller realised as a preview controller (its Padé states a
        filter of the measured front road) with the exact wheelbase delay: ``objective``, the
        flat indices and the actuators' forces and powers. An achievable point, not a bound.
    objective_exact_preview : float or None
        Half car without force or stroke limits: the exact optimum with the delay, no Padé
        approximant (:func:`exact_preview_objective`) [-]; ``objective`` tends to it as the
        Padé order grows.
    method : {"lmi", "riccati"}
        Which solve gave the point: the SDP, or the Riccati equation (the cross-check and
        fallback of unconstrained points; the Lagrangian path of the harvest bound).
    riccati_objective : float or None
        Unconstrained points of :func:`h2_state_feedback`: the Riccati optimum [-].
    min_power_electrical_W : float or None
        Harvest bound: the least bus power asked, W [W].
    power_multiplier : float or None
        Harvest bound by Riccati: the multiplier λ of the power constraint [1/W] (0:
        inactive; inf: the largest bus power).
    voltage_rms_max : float or None
        Harvest bound with a converter-voltage limit (needed with the coil inductance as a
        state): the limit on the RMS converter voltage [V] the design was solved with.
    voltage_multiplier : float or None
        Harvest bound with a voltage limit by Riccati: the multiplier μ of E[v_c²] in the
        Lagrangian per unit road intensity [1/V²] (the search's start for a neighbour).

    On a transducer's plant (:func:`harvest_plant`) ``indices`` carry the transducer's
    ``power_electrical_W`` (P_bus), ``power_coil_loss_W``, ``power_parasitic_W``,
    ``power_passive_W``, ``power_mechanical_W``, ``force_rms_N`` and ``current_rms_A``.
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
    actuators: tuple[str, ...] = ("actuator_force",)
    actuator_forces_rms_N: Mapping[str, float] = field(default_factory=dict)
    actuator_powers_W: Mapping[str, float] = field(default_factory=dict)
    objective_exact_delay: float | None = None
    pade_order: int | None = None
    exact_delay: Mapping[str, Any] | None = None
    objective_exact_preview: float | None = None
    method: str = "lmi"
    riccati_objective: float | None = None
    min_power_electrical_W: float | None = None
    power_multiplier: float | None = None
    voltage_rms_max: float | None = None
    voltage_multiplier: float | None = None

    @property
    def power_electrical_W(self) -> float:
        """Mean power delivered to the electrical bus [W]: on a transducer's plant
        (:func:`harvest_plant`) P_bus = -(k_e/k_t) E[u (v2 - v1)] - R/(M k_t)² E[u²]; on an
        ideal actuator's plant the power it absorbs, -E[u (v2 - v1)] (no coil)."""
        return float(self.indices.get("power_electrical_W", self.actuator_power_absorbed_W))

    @property
    def power_coil_loss_W(self) -> float:
        """Mean coil loss R E[i²] = R/(M k_t)² E[u²] [W] (0 for an ideal actuator)."""
        return float(self.indices.get("power_coil_loss_W", 0.0))

    @property
    def actuator_power_absorbed_W(self) -> float:
        """Mean power the actuator absorbs, -E[u (v2 - v1)] [W]."""
        return -self.actuator_power_W

    def __repr__(self) -> str:
        from ._repr import KEY_INDICES, quantities

        names = [n for n in self.indices if n.rpartition(".")[2] in (*KEY_INDICES,
                                                                      "force_rms_N")]
        return (f"ActiveDesign(objective={self.objective:.4g}, {self.status}"
                f"{'' if self.accurate else ' (not accurate)'}: "
                f"{quantities(self.indices, names)})")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the point (a half car's with flat per-corner names)."""
        if len(self.actuators) > 1:
            return self._vehicle_dict()
        return {
            "weights": self.weights.as_dict(),
            "scales": dataclasses.asdict(self.scales),
            "objective": self.objective,
            "objective_closed_loop": self.objective_closed_loop,
            **{k: float(v) for k, v in self.indices.items()},
            "actuator_force_rms_N": self.actuator_force_rms_N,
            "actuator_power_W": self.actuator_power_W,
            "actuator_power_absorbed_W": self.actuator_power_absorbed_W,
            "power_electrical_W": self.power_electrical_W,
            "power_coil_loss_W": self.power_coil_loss_W,
            "min_power_electrical_W": self.min_power_electrical_W,
            "power_multiplier_per_W": self.power_multiplier,
            "force_rms_max_N": self.force_rms_max,
            "stroke_rms_max_m": self.stroke_rms_max,
            "voltage_rms_max_V": self.voltage_rms_max,
            "gain": dict(zip(self.states, (float(g) for g in self.gain))),
            "status": self.status,
            "solver": self.solver,
            "method": self.method,
            "riccati_objective": self.riccati_objective,
            "passes": self.passes,
            "accurate": self.accurate,
        }

    def _vehicle_dict(self) -> dict[str, Any]:
        per_corner: dict[str, float] = {}
        for u in self.actuators:
            corner = _corner_of(u)
            per_corner[f"{corner}.actuator_force_rms_N"] = self.actuator_forces_rms_N[u]
            per_corner[f"{corner}.actuator_power_W"] = self.actuator_powers_W[u]
            per_corner[f"{corner}.actuator_power_absorbed_W"] = -self.actuator_powers_W[u]
        gain = np.asarray(self.gain, dtype=float).reshape(len(self.actuators), -1)
        return {
            "weights": self.weights.as_dict(),
            "scales": dataclasses.asdict(self.scales),
            "objective": self.objective,
            "objective_closed_loop": self.objective_closed_loop,
            "objective_exact_preview": self.objective_exact_preview,
            "pade_order": self.pade_order,
            **{k: float(v) for k, v in self.indices.items()},
            **per_corner,
            "actuator_power_W": self.actuator_power_W,
            "actuator_power_absorbed_W": self.actuator_power_absorbed_W,
            "power_electrical_W": self.power_electrical_W,
            "power_coil_loss_W": self.power_coil_loss_W,
            "force_rms_max_N": self.force_rms_max,
            "stroke_rms_max_m": self.stroke_rms_max,
            "gain": {u: {s: float(g) for s, g in zip(self.states, row) if g != 0.0}
                     for u, row in zip(self.actuators, gain)},
            "status": self.status,
            "solver": self.solver,
            "method": self.method,
            "riccati_objective": self.riccati_objective,
            "passes": self.passes,
            "accurate": self.accurate,
            "exact_delay": dict(self.exact_delay) if self.exact_delay is not None else None,
        }


# ---------------------------------------------------------------------------------------------
# The wheelbase delay: Padé approximant as preview states


def pade_delay(delay: float, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """State-space realisation (A_p, B_p, C_p, D_p) of the diagonal Padé approximant
    P(-sτ)/P(sτ) of e^{-sτ}, order N (N states; N = 0 is the identity).

    P(x) = Σ_k c_k x^k, c_k = (2N - k)! N! / ((2N)! k! (N - k)!). The approximant is all-pass
    (|H(jω)| = 1 exactly, so a delayed white input stays white of the same intensity) and
    realised as a cascade of first- and second-order all-pass sections built from the roots
    of P (well conditioned up to N ≈ 20, unlike a companion form).

    Parameters
    ----------
    delay : float
        τ [s], > 0 (0 gives the identity for any order).
    order : int
        N >= 0.

    Returns
    -------
    A_p : (N, N) array [1/s]; B_p : (N,) array; C_p : (N,) array [1/s]; D_p : float
        ξ̇ = A_p ξ + B_p w, y = C_p ξ + D_p w approximates y(t) = w(t - τ).
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ParameterError(f"pade_order must be an integer >= 0; got {order!r}")
    delay = check_number("delay", delay, unit="s", nonnegative=True)
    order = int(order)
    if order == 0 or delay == 0.0:
        return np.zeros((0, 0)), np.zeros(0), np.zeros(0), 1.0
    c = [math.factorial(2 * order - k) * math.factorial(order)
         / (math.factorial(2 * order) * math.factorial(k) * math.factorial(order - k))
         for k in range(order + 1)]
    roots = np.roots(c[::-1]) / delay  # poles of P(sτ), Re < 0
    sections: list[tuple[np.ndarray, np.ndarray, np.ndarray, float]] = []
    done = np.zeros(len(roots), dtype=bool)
    for i, p in enumerate(roots):
        if done[i]:
            continue
        done[i] = True
        if abs(p.imag) <= 1e-9 * abs(p):  # real pole: -(s + p)/(s - p) = -1 - 2p/(s - p)
            sig = float(p.real)
            sections.append((np.array([[sig]]), np.array([1.0]), np.array([-2.0 * sig]),
                             -1.0))
            continue
        j = next(k for k in range(len(roots)) if not done[k]
                 and abs(roots[k] - np.conj(p)) <= 1e-6 * abs(p))
        done[j] = True
        # (s² + 2σ s + ω²)/(s² - 2σ s + ω²) = 1 + 4σ s/(s² - 2σ s + ω²), states scaled by ω
        sig, om = float(p.real), float(abs(p))
        sections.append((np.array([[0.0, om], [-om, 2.0 * sig]]), np.array([0.0, 1.0]),
                         np.array([0.0, 4.0 * sig]), 1.0))
    A = np.zeros((0, 0))
    B = np.zeros(0)
    C = np.zeros(0)
    D = 1.0
    for As, Bs, Cs, Ds in sections:  # series: previous output drives the next section
        n0, n1 = A.shape[0], As.shape[0]
        A = np.block([[A, np.zeros((n0, n1))], [np.outer(Bs, C), As]])
        B = np.concatenate([B, Bs * D])
        C = np.concatenate([Ds * C, Cs])
        D = Ds * D
    # balanced coordinates: an all-pass system's controllability Gramian P is the inverse of
    # its observability Gramian, so ξ -> L⁻¹ξ with P = L Lᵀ makes both the identity; the
    # preview states driven by unit white noise then have unit covariance (the cascade's are
    # strongly correlated, which leaves the SDP ill-conditioned)
    P = scipy.linalg.solve_continuous_lyapunov(A, -np.outer(B, B))
    L = np.linalg.cholesky(0.5 * (P + P.T))
    Li = np.linalg.inv(L)
    return Li @ A @ L, Li @ B, C @ L, float(D)


def preview_plant(system: LinearSystem, order: int) -> LinearSystem:
    """The model with each delayed road input replaced by a Padé approximant of its delay,
    driven by the first undelayed input of the same source (the *preview* states).

    The half car's rear input rear.w(t) = front.w(t - τ) becomes C_p ξ + D_p front.w with
    ξ̇ = A_p ξ + B_p front.w (:func:`pade_delay`); ξ are appended to the states
    (``rear.w_pade_0`` ...), and the model has one white input, ``front.w``. With several
    sources (a full car's common and difference tracks, or its left and right tracks) each
    delayed channel is driven by the first undelayed channel of its own source
    (``rear.w_common`` by ``front.w_common``, ``rear.w_difference`` by
    ``front.w_difference``); the undelayed channels stay white inputs with their sources and
    the source intensity matrix unchanged (any symmetric positive semi-definite one,
    correlated or rank-deficient: :func:`regenopt.lyapunov.noise_intensity` applies it
    exactly to undelayed channels). The delayed channels stay input columns (deterministic,
    not driven) so that :func:`restore_delay` can put the exact delays back. A model without
    delayed inputs is returned unchanged.

    Parameters
    ----------
    system : LinearSystem
        Numeric model in which every source with a delayed channel also has an undelayed
        one.
    order : int
        Padé order N >= 0 of every delay (N states per delayed channel).

    Returns
    -------
    LinearSystem
        ``metadata["delay_preview"]`` records the order, the delays, the preview states, the
        channel driving each delayed one and the original noise inputs.

    Raises
    ------
    ModelError
        If a source has delayed channels only.
    """
    noise = system.noise
    if not noise.delayed:
        return system
    pade_delay(1.0, order)  # validates the order
    delays = [float(d) for d in noise.delays]
    drivers: dict[int, str] = {}
    for channel, source, delay in zip(noise.channels, noise.sources, delays):
        if delay == 0.0:
            drivers.setdefault(source, channel)
    orphans = [ch for ch, src, d in zip(noise.channels, noise.sources, delays)
               if d != 0.0 and src not in drivers]
    if orphans:
        raise ModelError("preview_plant() needs an undelayed channel of every source that has "
                         f"a delayed one; channel {orphans[0]!r} has none (channels "
                         f"{noise.channels}, sources {noise.sources}, delays {noise.delays})")
    A = np.array(system.A, dtype=float)
    B = np.array(system.B, dtype=float)
    C = np.array(system.C, dtype=float)
    D = np.array(system.D, dtype=float)
    states = list(system.states)
    info: dict[str, Any] = {
        "order": int(order), "delays_s": {}, "states": {}, "drivers": {},
        "noise": {"channels": list(noise.channels), "sources": list(noise.sources),
                  "delays_s": delays, "intensity": [list(map(float, row))
                                                    for row in noise.intensity]}}
    for channel, source, delay in zip(noise.channels, noise.sources, delays):
        if delay == 0.0:
            continue
        j0 = system.input_index(drivers[source])
        jl = system.input_index(channel)
        Ap, Bp, Cp, Dp = pade_delay(delay, order)
        n0, k = A.shape[0], Ap.shape[0]
        names = [f"{channel}_pade_{i}" for i in range(k)]
        A = np.block([[A, np.outer(B[:, jl], Cp)], [np.zeros((k, n0)), Ap]])
        B = np.vstack([B, np.zeros((k, B.shape[1]))])
        B[:n0, j0] += Dp * B[:n0, jl]
        B[n0:, j0] = Bp
        C = np.hstack([C, np.outer(D[:, jl], Cp)])
        D[:, j0] += Dp * D[:, jl]
        states += names
        info["delays_s"][channel] = delay
        info["states"][channel] = names
        info["drivers"][channel] = drivers[source]
    from .model import NoiseInputs

    undelayed = [(ch, src) for ch, src, d in zip(noise.channels, noise.sources, delays)
                 if d == 0.0]
    white = NoiseInputs(channels=tuple(ch for ch, _ in undelayed),
                        sources=tuple(src for _, src in undelayed),
                        delays=tuple(0.0 for _ in undelayed), intensity=noise.intensity)
    return dataclasses.replace(
        system, A=A, B=B, C=C, D=D, states=tuple(states), noise=white,
        metadata={**system.metadata, "delay_preview": info})


def restore_delay(system: LinearSystem) -> LinearSystem:
    """The inverse of :func:`preview_plant` for any model built on a preview plant (e.g. its
    closed loop with a feedback that uses the preview states): the delayed channels get their
    exact delay back and the preview states become a filter of their driving undelayed input
    only (the states of a preview controller that measures the front road: on a full car the
    front axle's tracks).

    A model without ``metadata["delay_preview"]`` is returned unchanged.
    """
    info = system.metadata.get("delay_preview")
    if not info:
        return system
    from .model import NoiseInputs

    A = np.array(system.A, dtype=float)
    B = np.array(system.B, dtype=float)
    C = np.array(system.C, dtype=float)
    D = np.array(system.D, dtype=float)
    B_in = np.asarray(system.B, dtype=float)
    n_plant = len(system.states) - sum(len(v) for v in info["states"].values())
    for channel, delay in info["delays_s"].items():
        j0 = system.input_index(info["drivers"][channel])
        jl = system.input_index(channel)
        Ap, Bp, Cp, Dp = pade_delay(delay, info["order"])
        cols = [system.states.index(s) for s in info["states"][channel]]
        # undo the coupling of the plant (rows < n_plant) to the preview states
        A[:n_plant, cols] -= np.outer(B_in[:n_plant, jl], Cp)
        B[:n_plant, j0] -= Dp * B_in[:n_plant, jl]
        C[:, cols] -= np.outer(D[:, jl], Cp)
        D[:, j0] -= Dp * D[:, jl]
    original = info["noise"]
    noise = NoiseInputs(channels=tuple(original["channels"]),
                        sources=tuple(original["sources"]),
                        delays=tuple(original["delays_s"]),
                        intensity=tuple(tuple(row) for row in original["intensity"]))
    metadata = {k: v for k, v in system.metadata.items() if k != "delay_preview"}
    metadata["preview_states"] = info
    return dataclasses.replace(system, A=A, B=B, C=C, D=D, noise=noise, metadata=metadata)


def pade_error(system: LinearSystem, orders: Sequence[int]) -> list[dict[str, Any]]:
    """Error of the Padé treatment of the wheelbase delay on one fixed (e.g. passive) model.

    For each order N, the indices of :func:`preview_plant` (N) against those of the exact
    delay covariance (:func:`regenopt.lyapunov.covariance`, the same model).

    Returns
    -------
    list of dict
        Per order: ``order``, ``max_rel_error`` [-] over the indices (``worst`` names it) and
        ``rel_error`` per index.
    """
    exact = indices_from_covariance(system, covariance(system))
    rows = []
    for order in orders:
        approx_sys = preview_plant(system, order)
        approx = indices_from_covariance(approx_sys, covariance(approx_sys))
        rel = _relative_errors(approx, exact, len(system.structure.topology.corners) > 1)
        worst = max(rel, key=rel.get)
        rows.append({"order": int(order), "max_rel_error": rel[worst], "worst": worst,
                     "rel_error": rel})
    return rows


def _relative_errors(approx: Mapping[str, Any], exact: Mapping[str, Any],
                     multi_corner: bool) -> dict[str, float]:
    """|approx - exact|/|exact| per index, over the finite non-zero exact ones except the RMS
    values (q exponent 1/2 in the registry) below :data:`_ROUND_OFF_RMS` of the largest RMS
    index of the same unit: those are round-off of the covariance (e.g. the roll of a
    symmetric full car on correlated tracks, 0 in exact arithmetic, 1e-8 rad/s^2 computed)."""
    from .indices import index_spec

    values = {k: float(v) for k, v in exact.items() if math.isfinite(float(v)) and float(v) != 0.0}
    rms = {k: index_spec(k, multi_corner=multi_corner) for k in values}
    rms = {k: spec.unit for k, spec in rms.items() if spec.q_exponent == 0.5}
    largest: dict[str, float] = {}
    for k, unit in rms.items():
        largest[unit] = max(largest.get(unit, 0.0), abs(values[k]))
    return {k: abs(float(approx[k]) - v) / abs(v) for k, v in values.items()
            if k not in rms or abs(v) >= _ROUND_OFF_RMS * largest[rms[k]]}


def reference_pade_error(plant: LinearSystem) -> dict[str, Any] | None:
    """The Padé error of a preview plant measured on its passive reference design (each
    actuator as a damper √(k2 m_b), no gain on the preview states): the largest relative
    difference of its indices on the preview plant and with the exact delay. None for a
    plant without preview states."""
    if "delay_preview" not in plant.metadata:
        return None
    cl = closed_loop(plant, _reference_gain(plant))
    exact_cl = restore_delay(cl)
    approx = indices_from_covariance(cl, covariance(cl))
    exact = indices_from_covariance(exact_cl, covariance(exact_cl))
    rel = _relative_errors(approx, exact, True)
    worst = max(rel, key=rel.get)
    return {"design": "each actuator as a passive damper sqrt(k2 m_b), no preview gain",
            "max_rel_error": rel[worst], "worst": worst}


def exact_preview_objective(plant: LinearSystem, weights: Any,
                            scales: ObjectiveScales = ObjectiveScales()) -> dict[str, Any]:
    """The exact H2 optimum with the wheelbase delay, no Padé approximant (no limits).

    Among all causal controllers that measure the vehicle's state and the front road (so
    that they know the rear road τ ahead), the least weighted mean square E[zᵀz] is, with P
    the stabilising solution of the Riccati equation of the weights (Q = C_zᵀC_z,
    R = D_zᵀD_z, N = C_zᵀD_z), K = -R⁻¹(B_uᵀP + Nᵀ), A_cl = A + B_u K::

        J_preview = q [B_fᵀ P B_f + B_rᵀ P B_r + 2 B_fᵀ e^{A_clᵀτ} P B_r
                       - (P B_r)ᵀ W (P B_r)],
        A_cl W + W A_clᵀ = e^{A_cl τ} G e^{A_clᵀτ} - G,   G = B_u R⁻¹ B_uᵀ

    (the cost of a unit impulse of the road, known at the front wheel when it arrives and
    hence τ ahead at the rear: the LQ cost-to-go with a known future disturbance; W is
    ∫_0^τ e^{A_cl σ} G e^{A_clᵀσ} dσ, the value of knowing the rear impulse in advance). The
    first three terms alone are ``no_preview``: the same gain K without preview, with the
    exact delay. Checked against the Padé bound for growing N in tests/test_lmi.py.

    With several sources (a full car's tracks: B_f, B_r the sums of each source's undelayed
    and delayed columns) the source intensity I is factored, I = V Λ Vᵀ (correlated or
    rank-deficient I included), into independent unit sources B_f V Λ^½, B_r V Λ^½, whose
    costs add (the optimal preview controller is linear in each source's known future).
    One delay τ is required (the wheelbase).

    Parameters
    ----------
    plant : LinearSystem
        A half or full car's preview plant (:func:`active_plant`).
    weights : HalfCarWeights, FullCarWeights or ActiveWeights
    scales : ObjectiveScales

    Returns
    -------
    dict
        ``objective_preview`` and ``objective_no_preview`` [-], ``delay_s``.
    """
    preview = plant if "delay_preview" in plant.metadata else None
    if preview is None:
        raise ModelError("exact_preview_objective() needs a preview plant with a wheelbase "
                         "delay (regenopt.lmi.active_plant of a half or full car)")
    exact = restore_delay(preview)
    noise = exact.noise
    taus = sorted({float(d) for d in noise.delays if float(d) != 0.0})
    if len(taus) != 1:
        raise ModelError("exact_preview_objective() handles one delay (the wheelbase); got "
                         f"delays {noise.delays}")
    n_pade = sum(len(v) for v in preview.metadata["delay_preview"]["states"].values())
    Cz, Dz = performance_matrices(preview, weights, scales)
    n = len(exact.states) - n_pade
    if np.any(Cz[:, n:] != 0.0):
        raise ModelError("the objective reads the preview states; it must weigh the vehicle")
    A = np.asarray(exact.A, dtype=float)[:n, :n]
    B = np.asarray(exact.B, dtype=float)[:n]
    Bu = B[:, [exact.input_index(u) for u in _actuator_inputs(exact)]]
    # per source: the sum of its undelayed (front) and of its delayed (rear) columns; then
    # independent unit sources through the factor I = V Λ Vᵀ of the source intensity
    n_src = len(noise.intensity)
    front, rear = np.zeros((n, n_src)), np.zeros((n, n_src))
    for channel, source, delay in zip(noise.channels, noise.sources, noise.delays):
        target = rear if float(delay) != 0.0 else front
        target[:, source] += B[:, exact.input_index(channel)]
    lam, vec = np.linalg.eigh(np.asarray(noise.intensity, dtype=float))
    positive = lam > 1e-12 * max(float(np.max(lam)), 1e-300)   # rank-deficient: drop 0s
    factor = vec[:, positive] * np.sqrt(lam[positive])
    front, rear = front @ factor, rear @ factor
    tau = taus[0]
    keep = _needed_states(A, Cz[:, :n])
    A, Bu, front, rear, Cz = (A[np.ix_(keep, keep)], Bu[keep], front[keep], rear[keep],
                              Cz[:, :n][:, keep])
    Q, R, N = Cz.T @ Cz, Dz.T @ Dz, Cz.T @ Dz
    P = scipy.linalg.solve_continuous_are(A, Bu, Q, R, s=N)
    K = -np.linalg.solve(R, Bu.T @ P + N.T)
    Acl = A + Bu @ K
    lyapunov.check_stable(Acl)
    E = scipy.linalg.expm(Acl * tau)
    G = Bu @ np.linalg.solve(R, Bu.T)
    W = scipy.linalg.solve_continuous_lyapunov(Acl, E @ G @ E.T - G)
    q = float(exact.q)
    no_preview = preview_gain = 0.0
    for Bf, Br in zip(front.T, rear.T):  # independent sources: their costs add
        h = P @ Br
        no_preview += q * float(Bf @ P @ Bf + Br @ P @ Br + 2.0 * Bf @ E.T @ P @ Br)
        preview_gain += q * float(h @ W @ h)
    return {"objective_preview": no_preview - preview_gain,
            "objective_no_preview": no_preview, "delay_s": tau}


# ---------------------------------------------------------------------------------------------
# Plant and performance output


def active_plant(
    vehicle: Vehicle,
    road: Road,
    speed: float,
    *,
    damping: float | Mapping[str, float] = 0.0,
    weighting: str | None = "iso2631",
    pade_order: int | None = None,
) -> LinearSystem:
    """A vehicle with an ideal force actuator between body and wheel at every corner.

    Parameters
    ----------
    vehicle : QuarterCar, HalfCar or FullCar
        A full car's left/right road model is its ``road_tracks``
        (``dataclasses.replace(car, road_tracks="correlated")`` for another).
    road : Road
    speed : float
        Vehicle speed [m/s].
    damping : float or mapping of str to float
        Passive damper c in parallel with each actuator [N s/m], >= 0 (0: all damping comes
        from the controller); a half car also takes ``{"front": c, "rear": c}``, a full car
        a value per corner (``{"front_left": c, ...}``).
    weighting : {"iso2631", "zuo-nayfeh", None}
        Comfort weighting filter.
    pade_order : int, optional
        Half and full car: order N of the Padé approximant of the wheelbase delay
        (:func:`preview_plant`). Default: the first of :data:`PADE_ORDERS` whose error on the
        passive reference design (:func:`reference_pade_error`) is at most
        :data:`PADE_ERROR_TARGET` (8 at 60 mph for the zuo2013-half-car, 12 at 30 mph; 8 at
        60 mph for the zuo2013-full-car with either track model). Ignored for a quarter car
        (no delay).

    Returns
    -------
    LinearSystem
        Quarter car: inputs ``("w", "actuator_force")``. Half car: the preview plant, inputs
        ``("front.w", "rear.w", "front.actuator_force", "rear.actuator_force")`` with one
        white input ``front.w`` and N preview states. Full car: the preview plant with the
        track model's channels (isotropic: ``front.w_common``, ``front.w_difference`` white,
        their rear copies N preview states each; correlated: ``front.w`` white, ``rear.w``
        N preview states) and four actuators ``<corner>.actuator_force``.
    """
    name = "passive damper in parallel with the actuator"
    damper: Any = ({c: ViscousDamper(c=v, name=name) for c, v in damping.items()}
                   if isinstance(damping, Mapping) else ViscousDamper(c=damping, name=name))
    structure = model_structure(vehicle, damper, road, weighting).with_actuator()
    values = model_parameters(vehicle, damper, road, speed)
    metadata = {"road": road.describe(), "road_convention": road.convention,
                "road_intensity_q": values["q"], "speed_m_s": float(speed),
                "weighting": weighting, "vehicle": vehicle.name,
                "suspension": name}
    plant = assemble(structure, values, metadata=metadata)
    if isinstance(vehicle, QuarterCar):
        return plant
    if pade_order is not None:
        return preview_plant(plant, pade_order)
    for order in PADE_ORDERS:
        preview = preview_plant(plant, order)
        error = reference_pade_error(preview)
        if error is None or error["max_rel_error"] <= PADE_ERROR_TARGET:
            break
    return preview


def _actuator_inputs(plant: LinearSystem) -> list[str]:
    """The controller's inputs (``actuator_force``, ``front.actuator_force`` ...; the
    ``converter_voltage`` of a harvest plant with L as a state), corner order."""
    return [u for u in plant.inputs
            if u.rsplit(".", 1)[-1] in ("actuator_force", "converter_voltage")]


def _corner_of(actuator: str) -> str:
    return actuator.rsplit(".", 1)[0] if "." in actuator else ""


def _plant_matrices(plant: LinearSystem) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
    """A, the unit noise intensity M_w (A X + X Aᵀ + q M_w = 0), B_u and D_u of the
    actuator columns."""
    actuators = _actuator_inputs(plant)
    if not actuators:
        raise ModelError(
            "the plant has no 'actuator_force' input: build it with "
            "ModelStructure(...).with_actuator() or regenopt.lmi.active_plant()"
        )
    if plant.noise.delayed:
        raise ModelError(
            "the plant has delayed road inputs (the wheelbase delay): the exact delayed-input "
            "H2 synthesis is not an LMI; synthesise on regenopt.lmi.preview_plant(plant, N) "
            "(active_plant() does this for a half car)"
        )
    cols = [plant.input_index(u) for u in actuators]
    A = np.asarray(plant.A, dtype=float)
    return (A, lyapunov.noise_intensity(plant), np.asarray(plant.B, dtype=float)[:, cols],
            np.asarray(plant.D, dtype=float)[:, cols])


def _comfort_output(plant: LinearSystem, location: str) -> str:
    points = tuple(plant.structure.topology.points)
    if location != "cg" and location not in points:
        allowed = ", ".join(("cg",) + points)
        raise ParameterError(f"comfort location {location!r} is not a body point of this "
                             f"vehicle; allowed: {allowed}")
    return "comfort_weighted" if location == "cg" else f"{location}.comfort_weighted"


def _objective_terms(plant: LinearSystem, weights: Any, scales: ObjectiveScales
                     ) -> list[tuple[str, str, float, float]]:
    """Rows of z: (kind, signal, weight, scale), kind ``"output"`` or ``"force"``."""
    corners = tuple(plant.structure.topology.corners)
    if len(corners) == 1:
        if not isinstance(weights, ActiveWeights):
            raise ParameterError("a quarter car's weights are an ActiveWeights; got "
                                 f"{type(weights).__name__}")
        rows = [("output", _OUTPUT_OF[name], getattr(weights, name), getattr(scales, name),
                 name) for name in _OUTPUT_OF]
        rows.append(("force", _actuator_inputs(plant)[0], weights.force, scales.force,
                     "force"))
        return rows
    kind = FullCarWeights if corners == FullCarWeights.corners else HalfCarWeights
    if isinstance(weights, ActiveWeights):
        weights = kind.from_active(weights)
    if not isinstance(weights, HalfCarWeights) or weights.corners != corners:
        raise ParameterError(f"this vehicle's weights are a {kind.__name__} (or an "
                             f"ActiveWeights for every corner); got {type(weights).__name__}")
    rows = [("output", _comfort_output(plant, loc), w, scales.comfort, "comfort")
            for loc, w in weights.comfort]
    for label, output in (("handling", "tyre_load_ratio"), ("stroke", "stroke")):
        rows += [("output", corner_name(c, output), w, getattr(scales, label), label)
                 for c, w in getattr(weights, label)]
    forces = dict(weights.force)
    rows += [("force", u, forces[_corner_of(u)], scales.force, "force")
             for u in _actuator_inputs(plant)]
    return rows


def performance_matrices(
    plant: LinearSystem,
    weights: Any,
    scales: ObjectiveScales = ObjectiveScales(),
) -> tuple[np.ndarray, np.ndarray]:
    """C_z, D_z of the weighted performance output z = C_z x + D_z u.

    Quarter car (:class:`ActiveWeights`) rows: comfort (``comfort_weighted``), handling
    (``tyre_load_ratio``), stroke, unweighted ``body_acceleration``, force. Half car
    (:class:`HalfCarWeights`): comfort at each location, handling and stroke of each corner,
    the force of each actuator. Each row is scaled by √(weight)/scale; rows of zero weight
    are kept (they are zero).

    Returns
    -------
    C_z : numpy.ndarray
        (p, n) [1/state unit].
    D_z : numpy.ndarray
        (p, m) [1/N], one column per actuator.
    """
    _, _, _, Du = _plant_matrices(plant)
    C = np.asarray(plant.C, dtype=float)
    D = np.asarray(plant.D, dtype=float)
    noise_cols = plant.noise_columns
    actuators = _actuator_inputs(plant)
    n, m = C.shape[1], len(actuators)
    rows_c, rows_d = [], []
    for kind, signal, w, scale, label in _objective_terms(plant, weights, scales):
        if kind == "force" and _voltage_driven(plant):  # the force M k_t i is a state's
            k = plant.output_index("transducer_force")
            rows_c.append(math.sqrt(w) / scale * C[k])
            rows_d.append(math.sqrt(w) / scale * Du[k])
            continue
        if kind == "force":
            rows_c.append(np.zeros(n))
            row = np.zeros(m)
            row[actuators.index(signal)] = math.sqrt(w) / scale
            rows_d.append(row)
            continue
        if label == "comfort" and plant.structure.weighting is None:
            if w > 0:
                raise ModelError("weights.comfort > 0 needs a plant with a comfort weighting "
                                 "(weighting='iso2631' or 'zuo-nayfeh'); got weighting=None")
            rows_c.append(np.zeros(n))
            rows_d.append(np.zeros(m))
            continue
        if w == 0.0:
            rows_c.append(np.zeros(n))
            rows_d.append(np.zeros(m))
            continue
        k = plant.output_index(signal)
        if any(D[k, j] != 0.0 for j in noise_cols):
            raise ModelError(f"output {signal!r} has a direct feed-through of the white road "
                             "velocity: its mean square is infinite")
        factor = math.sqrt(w) / scale
        rows_c.append(factor * C[k])
        rows_d.append(factor * Du[k])
    return np.vstack(rows_c), np.vstack(rows_d)


def closed_loop(plant: LinearSystem, gain: np.ndarray) -> LinearSystem:
    """The plant with u = K x + r: A + B_u K, C + D_u K (r, the actuator inputs, is an extra
    force on top of the feedback). ``gain`` is (n,) for one actuator or (m, n)."""
    actuators = _actuator_inputs(plant)
    if not actuators:
        _plant_matrices(plant)  # raises the no-actuator error
    cols = [plant.input_index(u) for u in actuators]
    A = np.asarray(plant.A, dtype=float)
    Bu = np.asarray(plant.B, dtype=float)[:, cols]
    Du = np.asarray(plant.D, dtype=float)[:, cols]
    K = np.asarray(gain, dtype=float).reshape(len(cols), -1)
    if K.shape[1] != A.shape[0]:
        raise ParameterError(f"gain must have {A.shape[0]} entries (one per state) per "
                             f"actuator; got {K.shape[1]}")
    C = np.asarray(plant.C, dtype=float)
    return dataclasses.replace(
        plant, A=A + Bu @ K, C=C + Du @ K,
        metadata={**plant.metadata, "feedback": "u = K x (full state)"},
    )


def _stroke_unweighted(weights: Any) -> bool:
    if isinstance(weights, HalfCarWeights):
        return any(w == 0.0 for _, w in weights.stroke)
    return weights.stroke == 0


def _check_well_posed(A: np.ndarray, Bu: np.ndarray, Cz: np.ndarray, Dz: np.ndarray,
                      states: Sequence[str], weights: Any, force_limit: bool,
                      stroke_rows: Sequence[np.ndarray] | None,
                      actuators: Sequence[str] = ("actuator_force",)) -> None:
    """Raise ModelError for a singular or undetectable H2 problem."""
    R = Dz.T @ Dz
    N = Cz.T @ Dz
    regular = bool(np.all(np.linalg.eigvalsh(R) > 0)) if R.size else False
    if not force_limit and not regular:
        if len(actuators) == 1:
            raise ModelError(
                "singular H2 problem: weights.force = 0 and no force_rms_max; the comfort "
                "weighting (exact Wk), tyre load and stroke are strictly proper in the actuator "
                "force (D_z = 0), so the optimum needs infinite gains. Give weights.force > 0 or "
                "force_rms_max [N]"
            )
        unforced = [_corner_of(a) for j, a in enumerate(actuators) if not R[j, j] > 0]
        raise ModelError(
            f"singular H2 problem: force weight 0 at corner(s) {', '.join(unforced)} and no "
            "force_rms_max; the comfort weighting (exact Wk), tyre load and stroke are "
            "strictly proper in the actuator forces, so the optimum needs infinite gains. Give "
            "every corner a force weight > 0 or force_rms_max [N]"
        )
    if regular:
        A_t = A - Bu @ np.linalg.solve(R, N.T)
        Q_t = Cz.T @ Cz - N @ np.linalg.solve(R, N.T)
    else:  # a force limit only: the multiplier weighs the force, no cross term
        A_t, Q_t = A, Cz.T @ Cz
    q_norm = float(np.linalg.norm(Q_t, 2))
    for stroke_row in stroke_rows or ():  # a travel limit weighs the stroke (its multiplier)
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
            hint = ("give weights.stroke > 0 or stroke_rms_max [m]" if _stroke_unweighted(
                weights) and not stroke_rows else "weight an output that sees this mode")
            raise ModelError(
                f"undetectable H2 problem: the mode at s = {lam.real:.3g}{lam.imag:+.3g}j "
                f"(mostly {main!r}) is seen by no weighted output, so the objective cannot "
                f"make the feedback stabilise it and no stabilising optimum exists; {hint}"
            )


# ---------------------------------------------------------------------------------------------
# SDP solves


def _solve(problem: Any, solver: str, tolerance: float = SOLVER_TOLERANCE) -> str:
    import cvxpy as cp

    options: dict[str, Any] = {}
    if solver.upper() == "CLARABEL":
        options = {"tol_gap_abs": tolerance, "tol_gap_rel": tolerance, "tol_feas": tolerance}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # cvxpy's "may be inaccurate"
            problem.solve(solver=solver, warm_start=False, **options)  # history-free
    except cp.error.SolverError:
        return "solver_error"
    return str(problem.status)


def covariance_sdp(system: LinearSystem, *, solver: str = DEFAULT_SOLVER) -> SdpCovariance:
    """Stationary covariance of a stable model by SDP: min trace(T⁻¹ X T⁻¹) subject to
    A X + X Aᵀ + q Q ⪯ 0.

    Q is the unit noise intensity of :func:`regenopt.lyapunov.noise_intensity` (every noise
    channel, the exact wheelbase-delay term included; Q may be indefinite then). Every
    feasible X satisfies X ⪰ X_L (the Lyapunov solution, since X - X_L solves a Lyapunov
    inequality with a stable A), so the minimum is X_L. Solved per unit intensity in
    coordinates scaled by a first SDP pass (see module notes).

    Parameters
    ----------
    system : LinearSystem
        Numeric, asymptotically stable model.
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
    Mw = lyapunov.noise_intensity(system)
    n = A.shape[0]
    T = np.eye(n)
    status = ""
    for _ in range(2):
        Ti = np.diag(1.0 / np.diag(T))
        As, Ms = Ti @ A @ T, Ti @ Mw @ Ti
        Xs = cp.Variable((n, n), symmetric=True)
        lyap = As @ Xs + Xs @ As.T + Ms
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
    force_limit: tuple[Any, ...]
    stroke_form: tuple[Any, ...]
    stroke_limit: tuple[Any, ...]
    W: Any = None
    U: Any = None
    power_row: Any = None
    power_coil: Any = None
    power_min: Any = None
    power_weight: Any = None
    volt_form: Any = None
    volt_row: Any = None
    volt_coef: Any = None
    volt_lim: Any = None


@functools.lru_cache(maxsize=16)
def _feedback_program(n: int, p: int, force_limit: bool, stroke_limit: int | bool, m: int = 1,
                      harvest: bool = False, voltage: bool = False) -> _FeedbackProgram:
    """Build (once per shape) the DPP program; a solve only sets its Parameters.

    ``m`` actuators; ``force_limit``: one RMS-force LMI per actuator; ``stroke_limit``: the
    number of stroke limits (one per corner). cvxpy then canonicalises each shape once instead
    of at every solve (about half the time of a solve of the 12-state plant). Not safe to
    share between threads.
    """
    import cvxpy as cp

    A = cp.Parameter((n, n))
    Bu = cp.Parameter((n, m))
    Mw = cp.Parameter((n, n))
    C = cp.Parameter((p, n))
    D = cp.Parameter((p, m))
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    W = cp.Variable((p, p), symmetric=True)
    lyap = A @ X + X @ A.T + Bu @ Y + Y.T @ Bu.T + Mw
    Z = C @ X + D @ Y
    schur = cp.bmat([[W, Z], [Z.T, X]])
    cons = [0.5 * (lyap + lyap.T) << 0 if not harvest else 0.5 * (lyap + lyap.T) == 0,
            0.5 * (schur + schur.T) >> 0]
    harvest_items: dict[str, Any] = {}
    objective = cp.trace(W)
    if harvest:  # one actuator: E[u²] ⪰ Y X⁻¹ Yᵀ by Schur, bus power t, objective tr W - w t
        U = cp.Variable((1, 1), symmetric=True)
        t = cp.Variable()
        harvest_items = {"W": W, "U": U, "power_row": cp.Parameter(n),
                         "power_coil": cp.Parameter(nonneg=True), "power_min": cp.Parameter(),
                         "power_weight": cp.Parameter(nonneg=True)}
        umat = cp.bmat([[U, Y[0:1, :]], [Y[0:1, :].T, X]])
        cons += [0.5 * (umat + umat.T) >> 0,
                 t <= -(Y[0, :] @ harvest_items["power_row"])
                 - harvest_items["power_coil"] * U[0, 0],
                 t >= harvest_items["power_min"]]
        objective = objective - harvest_items["power_weight"] * t
        if voltage:  # E[v_c²] = e X eᵀ + 2 a e Yᵀ + a² U <= V² (v_c = e x + a u)
            harvest_items.update(volt_form=cp.Parameter((n, n)), volt_row=cp.Parameter(n),
                                 volt_coef=cp.Parameter(nonneg=True), volt_lim=cp.Parameter())
            cons.append(cp.trace(harvest_items["volt_form"] @ X)
                        + Y[0, :] @ harvest_items["volt_row"]
                        + harvest_items["volt_coef"] * U[0, 0] <= harvest_items["volt_lim"])
    f_lim: list[Any] = []
    s_form: list[Any] = []
    s_lim: list[Any] = []
    if force_limit:
        for j in range(m):
            f_lim.append(cp.Parameter((1, 1)))
            fmat = cp.bmat([[f_lim[j], Y[j:j + 1, :]], [Y[j:j + 1, :].T, X]])
            cons.append(0.5 * (fmat + fmat.T) >> 0)
    for _ in range(int(stroke_limit)):
        s_form.append(cp.Parameter((n, n)))
        s_lim.append(cp.Parameter())
        cons.append(cp.trace(s_form[-1] @ X) <= s_lim[-1])
    problem = cp.Problem(cp.Minimize(objective), cons)
    return _FeedbackProgram(problem, X, Y, A, Bu, Mw, C, D, tuple(f_lim), tuple(s_form),
                            tuple(s_lim), **harvest_items)


def _reference_gain(plant: LinearSystem) -> np.ndarray:
    """A stabilising gain for the first scaling: each actuator as a damper √(k2 m_b) (m_b the
    body mass its corner carries), plus a spring 0.1 k1 if the corner has none (k2 = 0
    leaves the stroke free). Shape (m, n)."""
    p = plant.parameters
    top = plant.structure.topology
    C = np.asarray(plant.C, dtype=float)
    rows = []
    for u in _actuator_inputs(plant):
        corner = _corner_of(u)
        k2, k1 = float(p[corner_name(corner, "k2")]), float(p[corner_name(corner, "k1")])
        k_add = 0.0 if k2 > 0 else 0.1 * k1
        c_ref = math.sqrt(float(top.body_share(p, corner)) * (k2 + k_add))
        if u.rsplit(".", 1)[-1] == "converter_voltage":  # the load R_e giving damping c_ref
            info = plant.metadata["harvest"]
            r_e = max(info["M"] ** 2 * info["k_e"] * info["k_t"] / c_ref - info["R"],
                      info["R"])
            rows.append(r_e * C[plant.output_index(corner_name(corner, "current"))])
            continue
        rows.append(-c_ref * C[plant.output_index(corner_name(corner, "suspension_velocity"))]
                    - k_add * C[plant.output_index(corner_name(corner, "stroke"))])
    return np.vstack(rows)


def _objective_of(Cz: np.ndarray, Dz: np.ndarray, K: np.ndarray, X: np.ndarray) -> float:
    Ccl = Cz + Dz @ K.reshape(Dz.shape[1], -1)
    return float(np.trace(Ccl @ X @ Ccl.T))


def _needed_states(A: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Mask of the states the objective depends on: those read by ``rows`` and, recursively,
    those their derivatives read. The others (e.g. the comfort filter of an unweighted seat)
    never act on the objective, so their optimal gain is 0 and they can be left out."""
    need = np.any(rows != 0.0, axis=0)
    while True:
        more = need | np.any(A[need] != 0.0, axis=0)
        if np.array_equal(more, need):
            return need
        need = more


def h2_state_feedback(
    plant: LinearSystem,
    weights: Any,
    scales: ObjectiveScales = ObjectiveScales(),
    *,
    force_rms_max: float | None = None,
    stroke_rms_max: float | None = None,
    solver: str = DEFAULT_SOLVER,
    scaling: Literal["self", "reference", "none"] = "self",
    initial_gain: np.ndarray | None = None,
    max_passes: int = 3,
    on_inaccurate: Literal["raise", "warn"] = "raise",
    method: Literal["auto", "lmi", "riccati"] = "auto",
) -> ActiveDesign:
    """H2-optimal full-state feedback of the ideal actuators, by LMIs (see module notes),
    cross-checked and, where the LMI fails, given by the Riccati equation.

    Without force and stroke limits the optimum is also the stabilising solution of the
    Riccati equation with cross terms (``scipy.linalg.solve_continuous_are`` with
    Q = C_zᵀC_z, R = D_zᵀD_z, S = C_zᵀD_z, :func:`riccati_gain`). The LMI point is kept
    (``method="lmi"``) when it is accurate and its objective is within 1e-6 of the Riccati
    one; otherwise the Riccati gain is the point (``method="riccati"``, solver
    ``scipy.linalg.solve_continuous_are``), rechecked by the core engine like every point.
    With a limit only the LMI applies (``method="lmi"``). ``method="lmi"`` asks for the LMI
    alone (no Riccati cross-check or fallback); ``method="riccati"`` the Riccati gain alone
    (no limits; the full car's unconstrained points, where the SDP over 40 to 70 states takes
    minutes and the Riccati equation about a second).

    Parameters
    ----------
    plant : LinearSystem
        Numeric model with actuator inputs and no delayed input (:func:`active_plant`; a half
        car's is the preview plant of :func:`preview_plant`).
    weights : ActiveWeights or HalfCarWeights
        ActiveWeights for a quarter car; for a half car HalfCarWeights (an ActiveWeights
        weighs both corners alike and the comfort at the CG).
    scales : ObjectiveScales
    force_rms_max : float, optional
        Upper limit on the RMS force of each actuator [N], > 0.
    stroke_rms_max : float, optional
        Upper limit on the RMS stroke of each corner [m], > 0 (e.g. available travel / 3).
    solver : str
        cvxpy SDP solver (default CLARABEL).
    scaling : {"self", "reference", "none"}
        ``"self"``: rescale from the previous pass until accepted (default); ``"reference"``:
        one pass scaled by the reference gain; ``"none"``: one pass in SI units and the
        physical q (for measurements only: it fails on this model).
    initial_gain : array, optional
        A stabilising gain whose closed loop scales the first pass (e.g. a neighbour on a
        front) [N per state unit], (n,) or (m, n).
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
        For a singular (no force weight or limit) or undetectable problem, a plant without
        actuator or with a delayed input.
    SolverError
        If the SDP is infeasible (limits too tight) or no solve is accurate.
    """
    if method not in ("auto", "lmi", "riccati"):
        raise ParameterError(f"method must be 'auto', 'lmi' or 'riccati'; got {method!r}")
    if method == "riccati":
        if force_rms_max is not None or stroke_rms_max is not None:
            raise ParameterError("method='riccati' solves the unconstrained problem only; with "
                                 "force_rms_max or stroke_rms_max use method='auto' or 'lmi'")
        K, J_ric = _riccati_design_gain(plant, weights, scales)
        return _design(plant, K, weights, scales, J_ric, None, None, "optimal",
                       RICCATI_SOLVER, 0, True, method="riccati", riccati_objective=J_ric)
    unconstrained = force_rms_max is None and stroke_rms_max is None and method == "auto"
    try:
        design = _lmi_feedback(plant, weights, scales, force_rms_max=force_rms_max,
                               stroke_rms_max=stroke_rms_max, solver=solver, scaling=scaling,
                               initial_gain=initial_gain, max_passes=max_passes,
                               on_inaccurate=on_inaccurate)
    except SolverError:
        if not unconstrained:
            raise
        design = None
    if not unconstrained:
        return design
    K, J_ric = _riccati_design_gain(plant, weights, scales)
    if design is not None and design.accurate and \
            design.objective <= J_ric * (1.0 + _RECHECK_TOLERANCE):
        return dataclasses.replace(design, riccati_objective=J_ric)
    return _design(plant, K, weights, scales, J_ric, None, None, "optimal", RICCATI_SOLVER,
                   0, True, method="riccati", riccati_objective=J_ric)


def _lmi_feedback(
    plant: LinearSystem,
    weights: Any,
    scales: ObjectiveScales,
    *,
    force_rms_max: float | None,
    stroke_rms_max: float | None,
    solver: str,
    scaling: str = "self",
    initial_gain: np.ndarray | None = None,
    max_passes: int = 3,
    on_inaccurate: str = "raise",
    power: "_PowerSpec | None" = None,
) -> ActiveDesign:
    """The LMI solve of :func:`h2_state_feedback`; with ``power`` the harvest program
    (:func:`harvest_state_feedback`: the Lyapunov *equality*, E[u²] by a Schur LMI and a
    bus-power constraint, or the largest bus power, and the RMS converter-voltage limit of
    ``power``, linear in X, Y, U). On a plant driven by its converter voltage (L as a
    state) ``force_rms_max`` limits the state output ``transducer_force``."""
    if not isinstance(weights, (ActiveWeights, HalfCarWeights)) \
            or not isinstance(scales, ObjectiveScales):
        raise ParameterError("weights must be an ActiveWeights (or HalfCarWeights) and scales "
                             f"an ObjectiveScales; got {type(weights).__name__} and "
                             f"{type(scales).__name__}")
    if scaling not in ("self", "reference", "none"):
        raise ParameterError(f"scaling must be 'self', 'reference' or 'none'; got {scaling!r}")
    if on_inaccurate not in ("raise", "warn"):
        raise ParameterError(f"on_inaccurate must be 'raise' or 'warn'; got {on_inaccurate!r}")
    if force_rms_max is not None:
        force_rms_max = check_number("force_rms_max", force_rms_max, positive=True, unit="N")
    if stroke_rms_max is not None:
        stroke_rms_max = check_number("stroke_rms_max", stroke_rms_max, positive=True,
                                      unit="m")
    A_full, Mw_full, Bu_full, _ = _plant_matrices(plant)
    actuators = _actuator_inputs(plant)
    m = len(actuators)
    q = float(plant.q)
    voltage = _voltage_driven(plant)
    input_max = None if voltage else force_rms_max  # the Schur limit on the input force
    vmax = power.voltage_rms_max if power is not None else None
    Cz_full, Dz = performance_matrices(plant, weights, scales)
    maximise = power is not None and power.maximise
    if maximise:  # the largest bus power: the weights only report the objective
        Cz_full, Dz = np.zeros_like(Cz_full), np.zeros_like(Dz)
    C_plant = np.asarray(plant.C, dtype=float)
    stroke_full = [C_plant[plant.output_index(corner_name(_corner_of(u), "stroke"))]
                   for u in actuators]
    # a multi-corner plant is solved on the states the objective depends on (the gain on the
    # others is 0) and to VEHICLE_SOLVER_TOLERANCE; the quarter car keeps all its states and
    # SOLVER_TOLERANCE (its numbers stay as they were)
    multi_corner = len(plant.structure.topology.corners) > 1
    if multi_corner:
        keep = _needed_states(A_full, np.vstack([Cz_full] + stroke_full))
    else:
        keep = np.ones(A_full.shape[0], dtype=bool)
    A = A_full[np.ix_(keep, keep)]
    Mw = Mw_full[np.ix_(keep, keep)]
    Bu = Bu_full[keep]
    Cz = Cz_full[:, keep]
    stroke_rows = [row[keep] for row in stroke_full]
    # RMS limits on rows of the state: the stroke of every corner, then the harvest caps
    limits = [(row, stroke_rms_max) for row in stroke_rows] if stroke_rms_max is not None \
        else []
    if power is not None:
        limits += [(C_plant[plant.output_index(name)][keep], cap)
                   for name, cap in power.output_caps]
    if voltage and force_rms_max is not None:  # the force M k_t i is a state's output
        limits.append((C_plant[plant.output_index("transducer_force")][keep], force_rms_max))
    states = tuple(s for s, k in zip(plant.states, keep) if k)
    n = A.shape[0]
    if not maximise:
        _check_well_posed(A, Bu, Cz, Dz, states, weights, input_max is not None
                          or vmax is not None or power is not None and power.coil > 0 and power.minimum > 0,
                          stroke_rows if stroke_rms_max is not None else None, actuators)

    def full_gain(K: np.ndarray) -> np.ndarray:
        out = np.zeros((m, A_full.shape[0]))
        out[:, keep] = K
        return out

    K_prev = (_reference_gain(plant) if initial_gain is None
              else np.asarray(initial_gain, dtype=float).reshape(m, -1))[:, keep]
    passes = 1 if scaling != "self" else max(1, int(max_passes))
    last: tuple[str, np.ndarray, float] | None = None
    done = 0
    p_tol = _RECHECK_TOLERANCE * (power.reference if power is not None else 0.0)
    for k in range(passes):
        if scaling == "none":
            T, sigma, J_norm, intensity = np.eye(n), np.ones(m), 1.0, q
        else:
            X0 = _unit_covariance(A, Mw, Bu, K_prev)
            if X0 is None:
                raise SolverError(solver, last[0] if last else "unstable_scaling_gain",
                                  "the gain used for scaling is not stabilising; give "
                                  "initial_gain or relax the weights")
            T = np.diag(np.sqrt(np.maximum(np.diag(X0), 1e-300)))
            sigma = np.array([max(math.sqrt(max(float(Kj @ X0 @ Kj), 0.0)), 1e-12)
                              for Kj in K_prev])
            J_norm = 1.0 if maximise else max(_objective_of(Cz, Dz, K_prev, X0), 1e-300)
            intensity = 1.0
        Ti = np.diag(1.0 / np.diag(T))
        prog = _feedback_program(n, Cz.shape[0], input_max is not None, len(limits), m,
                                 harvest=power is not None, voltage=vmax is not None)
        prog.A.value = Ti @ A @ T
        prog.Bu.value = Ti @ Bu * sigma
        prog.Mw.value = intensity * (Ti @ Mw @ Ti)
        prog.C.value = Cz @ T / math.sqrt(J_norm)
        prog.D.value = Dz * sigma / math.sqrt(J_norm)
        if input_max is not None:
            for j, param in enumerate(prog.force_limit):
                param.value = np.array([[input_max ** 2 / (q / intensity)
                                         / sigma[j] ** 2]])
        for (row, cap), form, lim in zip(limits, prog.stroke_form, prog.stroke_limit):
            cs = row @ T
            form.value = np.outer(cs, cs)
            lim.value = cap ** 2 / (q / intensity)
        if power is not None:
            # P/P_ref = g (-σ Ỹ T c_v - r σ² Ũ), g = (q/intensity)/P_ref: per unit of P_ref
            g = (q / intensity) / power.reference
            prog.power_row.value = g * sigma[0] * (T @ power.velocity[keep])
            prog.power_coil.value = g * power.coil * sigma[0] ** 2
            prog.power_min.value = (-1.0 if maximise else  # W = None: -inf, a loose -1000
                                    max(power.minimum / power.reference, -1e3))
            prog.power_weight.value = 1.0 if maximise else 0.0
            if vmax is not None:
                es = T @ power.voltage_row[keep]
                prog.volt_form.value = np.outer(es, es)
                prog.volt_row.value = 2.0 * power.voltage_coef * sigma[0] * es
                prog.volt_coef.value = power.voltage_coef ** 2 * sigma[0] ** 2
                prog.volt_lim.value = vmax ** 2 / (q / intensity)
        prob, Xs, Ys = prog.problem, prog.X, prog.Y
        Xs.value = Ys.value = None  # the program is reused: never read a previous solve
        status = _solve(prob, solver, SOLVER_TOLERANCE if not multi_corner
                        else VEHICLE_SOLVER_TOLERANCE)
        done = k + 1
        if status in ("infeasible", "infeasible_inaccurate"):
            raise SolverError(solver, status, "no stabilising feedback meets the limits; "
                                              "relax force_rms_max or stroke_rms_max"
                              + (" or the power and RMS caps" if power is not None else ""))
        if status not in ("optimal", "optimal_inaccurate") or Xs.value is None \
                or Ys.value is None:
            last = (status, np.full((m, n), math.nan), math.nan)
            break
        K = sigma[:, None] * (Ys.value @ np.linalg.inv(Xs.value) @ Ti)
        J_sdp = (float(prob.value) if power is None else float(np.trace(prog.W.value))) \
            * J_norm * (q / intensity)
        last = (status, K, J_sdp)
        X_cl = _unit_covariance(A, Mw, Bu, K)
        if X_cl is not None:
            J_cl = q * _objective_of(Cz, Dz, K, X_cl)
            within = (input_max is None
                      or all(q * float(Kj @ X_cl @ Kj) <= input_max ** 2
                             * (1 + _RECHECK_TOLERANCE) for Kj in K))
            within &= all(q * float(row @ X_cl @ row) <= cap ** 2 * (1 + _RECHECK_TOLERANCE)
                          for row, cap in limits)
            if vmax is not None:
                within &= _voltage_ms(power, q, K[0], X_cl, keep) <= vmax ** 2 * (
                    1 + _RECHECK_TOLERANCE)
            if power is not None:
                P_cl = _bus_power(power, q, K[0], X_cl, keep)
                P_sdp = power.reference * float(-(Ys.value @ prog.power_row.value)[0]
                                                - prog.power_coil.value * prog.U.value[0, 0])
                within &= (abs(P_cl - P_sdp) <= p_tol if maximise
                           else P_cl >= power.minimum - p_tol)
                if maximise:
                    J_sdp = J_cl = q * _objective_of(*performance_matrices(
                        plant, weights, scales), full_gain(K), _unit_covariance(
                        A_full, Mw_full, Bu_full, full_gain(K)))
            if (status == "optimal" and within
                    and abs(J_cl - J_sdp) <= _RECHECK_TOLERANCE * abs(J_cl)):
                return _design(plant, full_gain(K), weights, scales, J_sdp, force_rms_max,
                               stroke_rms_max, status, solver, done, True,
                               min_power=None if power is None or maximise
                               or not math.isfinite(power.minimum) else power.minimum,
                               voltage_rms_max=vmax)
            K_prev = K
        elif scaling == "self":
            break

    status, K, J_sdp = last if last is not None else ("not_solved", K_prev, math.nan)
    hint = ("status 'optimal' but the closed loop recomputed by Lyapunov disagrees (objective "
            "or limits) " if status == "optimal" else "")
    objective = f"SDP objective {J_sdp:.4g}" if math.isfinite(J_sdp) else "no SDP objective"
    hint += (f"after {done} pass(es) with scaling={scaling!r} ({objective}); "
             + ("use scaling='self'" if scaling != "self" else "raise max_passes")
             + ", give initial_gain (a neighbour's gain) or weights closer to 1"
             + ("; with the coil inductance as a state the SDP is singular where the voltage "
                "limit is not active (the optimum a current loop of unbounded gain): a lower "
                "voltage_rms_max (--voltage-rms-max)" if voltage else "")
             + "; the solution is not returned as a bound")
    if on_inaccurate == "raise" or not np.all(np.isfinite(K)):
        raise SolverError(solver, status, hint)
    if _unit_covariance(A, Mw, Bu, K) is None:
        raise SolverError(solver, status, "the returned gain does not stabilise the plant; "
                          + hint)
    warnings.warn(f"{solver} status {status!r}: {hint}", RuntimeWarning, stacklevel=2)
    return _design(plant, full_gain(K), weights, scales, J_sdp, force_rms_max, stroke_rms_max,
                   status, solver, done, False, voltage_rms_max=vmax)


def _unit_covariance(A: np.ndarray, Mw: np.ndarray, Bu: np.ndarray,
                     K: np.ndarray) -> np.ndarray | None:
    """Closed-loop covariance per unit intensity (A_cl X + X A_clᵀ + M_w = 0), or None if
    A + B_u K is not stable by the verdict of :func:`regenopt.lyapunov.stability`."""
    Acl = A + Bu @ K.reshape(Bu.shape[1], -1)
    if not np.all(np.isfinite(Acl)) or not lyapunov.stability(Acl).stable:
        return None
    return lyapunov.solve_unit(Acl, Mw)


def _actuator_stats(cl: LinearSystem, actuators: Sequence[str], K: np.ndarray, X: np.ndarray
                    ) -> tuple[dict[str, float], dict[str, float]]:
    """RMS force [N] and mean power E[u (v2 - v1)] [W] of each actuator of a closed loop
    (a converter-driven coil's force u = -M k_t i, the state output ``transducer_force``)."""
    C = np.asarray(cl.C, dtype=float)
    forces, powers = {}, {}
    for j, u in enumerate(actuators):
        v_rel = C[cl.output_index(corner_name(_corner_of(u), "suspension_velocity"))]
        row = (-C[cl.output_index(corner_name(_corner_of(u), "transducer_force"))]
               if u.rsplit(".", 1)[-1] == "converter_voltage" else K[j])
        forces[u] = math.sqrt(max(float(row @ X @ row), 0.0))
        powers[u] = float(row @ X @ v_rel)
    return forces, powers


def _design(plant: LinearSystem, K: np.ndarray, weights: Any,
            scales: ObjectiveScales, J_sdp: float, force_rms_max: float | None,
            stroke_rms_max: float | None, status: str, solver: str, passes: int,
            accurate: bool, *, method: str = "lmi", riccati_objective: float | None = None,
            min_power: float | None = None, multiplier: float | None = None,
            voltage_rms_max: float | None = None) -> ActiveDesign:
    """Closed-loop indices by the core engine on the synthesis plant (the bound point, and
    the check of the SDP) and, for a preview plant, of the same controller with the exact
    wheelbase delay restored (``exact_delay``)."""
    actuators = tuple(_actuator_inputs(plant))
    cl = closed_loop(plant, K)
    try:
        X = covariance(cl)
    except ModelError as exc:
        raise SolverError(solver, status, f"the feedback does not stabilise the plant ({exc})"
                          ) from None
    Cz, Dz = performance_matrices(plant, weights, scales)
    J_cl = _objective_of(Cz, Dz, K, X)
    idx = {k: float(v) for k, v in indices_from_covariance(cl, X).items()}
    forces, powers = _actuator_stats(cl, actuators, K, X)
    if "harvest" in plant.metadata:
        idx.update(_harvest_indices(plant, cl, forces[actuators[0]], powers[actuators[0]], X,
                                    K[0]))
    exact: dict[str, Any] | None = None
    if "delay_preview" in plant.metadata:
        exact_cl = restore_delay(cl)
        X_exact = covariance(exact_cl)
        f_ex, p_ex = _actuator_stats(exact_cl, actuators, K, X_exact)
        exact = {"objective": _objective_of(Cz, Dz, K, X_exact),
                 **{k: float(v) for k, v in indices_from_covariance(exact_cl, X_exact).items()},
                 **{f"{_corner_of(u)}.actuator_force_rms_N": f_ex[u] for u in actuators},
                 **{f"{_corner_of(u)}.actuator_power_W": p_ex[u] for u in actuators},
                 "actuator_power_W": sum(p_ex.values())}
    gain = np.array(K[0] if len(actuators) == 1 else K, dtype=float)
    gain.setflags(write=False)
    preview = plant.metadata.get("delay_preview")
    return ActiveDesign(
        gain=gain,
        states=tuple(plant.states),
        weights=weights,
        scales=scales,
        objective=J_sdp,
        objective_closed_loop=J_cl,
        indices=idx,
        actuator_force_rms_N=(forces[actuators[0]] if len(actuators) == 1
                              else math.sqrt(sum(f ** 2 for f in forces.values()))),
        actuator_power_W=sum(powers.values()),
        force_rms_max=force_rms_max,
        stroke_rms_max=stroke_rms_max,
        status=status,
        solver=solver,
        passes=passes,
        accurate=accurate,
        metadata=dict(plant.metadata),
        actuators=actuators,
        actuator_forces_rms_N=forces if len(actuators) > 1 else {},
        actuator_powers_W=powers if len(actuators) > 1 else {},
        objective_exact_delay=None if exact is None else exact["objective"],
        pade_order=None if preview is None else int(preview["order"]),
        exact_delay=exact,
        objective_exact_preview=(
            exact_preview_objective(plant, weights, scales)["objective_preview"]
            if preview is not None and force_rms_max is None and stroke_rms_max is None
            else None),
        method=method,
        riccati_objective=riccati_objective,
        min_power_electrical_W=min_power,
        power_multiplier=multiplier,
        voltage_rms_max=voltage_rms_max,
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


def half_car_weight_sweep(
    n: int,
    *,
    handling_ratio: tuple[float, float] = (1e-2, 1e2),
    stroke: float = 0.1,
    force: float = 0.01,
    comfort_at: Sequence[str] = ("driver",),
    weights_type: type["HalfCarWeights"] | None = None,
) -> tuple[HalfCarWeights, ...]:
    """The half car's sweep: :func:`weight_sweep` with the handling, stroke and force weights
    at every corner and the comfort weight at each location of ``comfort_at`` (``"cg"`` or
    a body point such as ``"driver"``). ``weights_type`` (default :class:`HalfCarWeights`)
    says whose corners: :func:`full_car_weight_sweep` passes :class:`FullCarWeights`."""
    if isinstance(comfort_at, str) or not comfort_at:
        raise ParameterError("comfort_at must be a non-empty sequence of locations ('cg' or "
                             f"a body point); got {comfort_at!r}")
    kind = HalfCarWeights if weights_type is None else weights_type
    return tuple(kind.from_active(w, comfort_at)
                 for w in weight_sweep(n, handling_ratio=handling_ratio, stroke=stroke,
                                       force=force))


@dataclass(frozen=True, kw_only=True)
class FullCarWeights(HalfCarWeights):
    """Dimensionless weights of the full car's H2 objective E[zᵀz]: :class:`HalfCarWeights`
    over the four corners ``front_left``, ``front_right``, ``rear_left``, ``rear_right``.

    J = Σ_loc comfort_loc·(a_w,loc/s_c)² + Σ_corner [handling·(η/s_h)² + stroke·(z2/s_s)²
    + force·(u/s_u)²]; comfort locations ``"cg"`` or the body points (``"driver"``,
    ``"rear_passenger"``: the Wk-weighted vertical acceleration there, the comfort index
    ``driver.comfort_weighted_rms_m_s2`` of the full-car problems). Handling, stroke and
    force: one number for every corner or a mapping per corner (a missing corner weighs 0).
    """

    corners: ClassVar[tuple[str, ...]] = FULL_CAR_CORNERS


def full_car_weight_sweep(
    n: int,
    *,
    handling_ratio: tuple[float, float] = (1e-2, 1e2),
    stroke: float = 0.1,
    force: float = 0.01,
    comfort_at: Sequence[str] = ("driver",),
) -> tuple[FullCarWeights, ...]:
    """The full car's sweep: :func:`half_car_weight_sweep` over the four corners
    (:class:`FullCarWeights`)."""
    return half_car_weight_sweep(n, handling_ratio=handling_ratio, stroke=stroke,
                                 force=force, comfort_at=comfort_at,
                                 weights_type=FullCarWeights)


def add_sweep_options(parser: Any, *, points: int) -> Any:
    """Declare the weight-sweep options of a bound on an ``argparse`` parser (used by
    ``regenopt bound`` and the active-bound study); returns the argument group."""
    from .argtypes import integer, number

    w = parser.add_argument_group("weights of the H2 objective (dimensionless, on "
                                  "(RMS/scale)^2)")
    w.add_argument("--points", type=integer(1), default=points, metavar="N",
                   help=f"points on the bound (default {points})")
    w.add_argument("--handling-ratio", type=number("-", "positive"), nargs=2,
                   default=(3e-3, 5.0), metavar=("LO", "HI"),
                   help="handling/comfort weight ratios swept (log-spaced; default 3e-3 5)")
    w.add_argument("--stroke-weight", type=number("-", "nonnegative"), default=1e-3,
                   help="stroke weight (default 1e-3)")
    w.add_argument("--force-weight", type=number("-", "nonnegative"), default=1e-3,
                   help="actuator force weight (default 1e-3; 0 is singular without a force "
                        "limit)")
    return w


def active_front(
    plant: LinearSystem,
    weights: Sequence[Any],
    scales: ObjectiveScales = ObjectiveScales(),
    *,
    progress: Callable[[int, int, ActiveDesign], Any] | None = None,
    **kwargs: Any,
) -> tuple[ActiveDesign, ...]:
    """H2-optimal designs for each of ``weights``, each solve scaled by its neighbour's gain
    (if that solve is not accurate: reached from the neighbour through intermediate weights,
    up to 3 halvings, whose designs only scale the next solve).

    Parameters
    ----------
    plant : LinearSystem
    weights : sequence of ActiveWeights or HalfCarWeights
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
    previous: Any = None
    for k, w in enumerate(weights):
        try:
            design = _continued(plant, w, scales, gain, previous, kwargs, depth=3)
        except SolverError:
            if kwargs.get("on_inaccurate", "raise") == "raise":
                raise
            design = h2_state_feedback(plant, w, scales, **kwargs)
        if design.accurate:
            gain, previous = design.gain, w
        out.append(design)
        if progress is not None:
            progress(k + 1, len(weights), design)
    return tuple(out)


def _blend(w0: Any, w1: Any, t: float) -> Any:
    """The weights (1 - t) w0 + t w1 (same type)."""
    if isinstance(w1, ActiveWeights):
        return ActiveWeights(**{f: (1 - t) * getattr(w0, f) + t * getattr(w1, f)
                                for f in w1.as_dict()})
    out = {}
    for f in ("comfort", "handling", "stroke", "force"):
        a, b = dict(getattr(w0, f)), dict(getattr(w1, f))
        out[f] = {k: (1 - t) * a.get(k, 0.0) + t * b.get(k, 0.0) for k in {**a, **b}}
    return type(w1)(**out)


def _continued(plant: LinearSystem, w: Any, scales: ObjectiveScales, gain: Any, previous: Any,
               kwargs: Mapping[str, Any], depth: int) -> ActiveDesign:
    """An accurate design at ``w``: scaled by ``gain`` (the design at ``previous``) or, if
    that solve is not accurate, reached through intermediate weights (continuation; the
    intermediate designs are only used for scaling). Raises SolverError if none is."""
    options = {**kwargs, "on_inaccurate": "raise"}
    try:
        return h2_state_feedback(plant, w, scales, initial_gain=gain, **options)
    except SolverError:
        if previous is None or depth == 0:
            raise
    mid = _blend(previous, w, 0.5)
    half = _continued(plant, mid, scales, gain, previous, kwargs, depth - 1)
    return _continued(plant, w, scales, half.gain, mid, kwargs, depth - 1)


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
    axes: tuple[str, str] | None = None,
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
    axes : (str, str), optional
        The comfort and handling index names (default :func:`bound_axes` of the first
        design: the quarter car's ``comfort_weighted_rms_m_s2``, ``handling_rms``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .plotting import label_axis, new_figure

    if not designs:
        raise ParameterError("bound_figure() needs at least one design")
    c_key, h_key = axes if axes is not None else bound_axes(designs[0])

    extra = {label: sorted(ds, key=lambda d: d.indices[c_key])
             for label, ds in (limited or {}).items()}
    bad = [d.status for d in [*designs, *(d for ds in extra.values() for d in ds)]
           if not d.accurate]
    if bad:
        raise ParameterError(f"bound_figure() draws accurate designs only; got status {bad}")
    pts = sorted(designs, key=lambda d: d.indices[c_key])
    comfort = np.array([d.indices[c_key] for d in pts])
    handling = np.array([d.indices[h_key] for d in pts])
    force = np.array([d.actuator_force_rms_N for d in pts])
    absorbed = np.array([d.actuator_power_absorbed_W for d in pts])

    fig, (ax, ax2) = new_figure(1, 2, width=5.6, height=4.4)
    for k, (label, points) in enumerate((fronts or {}).items()):
        xy = np.array(sorted(points))
        ax.plot(xy[:, 0], xy[:, 1], ["-", "--", ":", "-."][k % 4], color=f"C{k}", label=label)
    for label, (x, y) in (markers or {}).items():
        ax.plot([x], [y], "o", color="0.3", ms=5, label=label)
    # a limited bound runs on the unlimited one until its limit binds: drawn first as a wide
    # translucent band under it (with its points), so that it stays visible where they coincide
    for k, (label, ds) in enumerate(extra.items()):
        ax.plot([d.indices[c_key] for d in ds], [d.indices[h_key] for d in ds], "-",
                color=f"C{4 + k}", lw=6.0, alpha=0.45, marker="o", ms=6, solid_capstyle="round",
                label=label, zorder=1.5)
    ax.plot(comfort, handling, "-", color="C3", marker="D", ms=3.5, lw=2.0,
            label="H2-optimal active bound (full state)", zorder=2)
    # the mean actuator power on the labels only where it varies along the bound (without a
    # passive damper the actuator absorbs all the power the road puts in: the same at every
    # point, then it is said once, in the legend title)
    same_power = bool(np.ptp(absorbed) <= 1e-3 * max(1.0, float(np.max(np.abs(absorbed)))))
    step = max(1, int(annotate_every))
    for k in range(0, len(pts), step):
        text = f"{force[k]:.0f} N" if same_power else f"{force[k]:.0f} N\n{-absorbed[k]:+.0f} W"
        ax.annotate(text, (comfort[k], handling[k]),
                    textcoords="offset points", xytext=(8, 2) if k == 0 else (-8, -22),
                    fontsize=7, color="C3", ha="left" if k == 0 else "center")
    x_label = _axis_label(c_key, "ride comfort: weighted RMS body acceleration")
    label_axis(ax, x=x_label, y=_axis_label(h_key, "road handling: RMS dynamic tyre load"))
    legend_title = ("bound labels: RMS actuator force; mean actuator power E[u (v2 - v1)] = "
                    f"{-absorbed[0]:+.0f} W at every point" if same_power else
                    "bound labels: RMS actuator force, mean actuator power E[u (v2 - v1)]")
    # below the axes, never over the curves
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=1,
              title=legend_title, title_fontsize=7)
    ax.set_ylim(0.0, None)
    if title:
        fig.suptitle(title, fontsize=9)

    ax2.plot(comfort, force, "-", marker="D", ms=3.5, color="C3", label="RMS actuator force")
    for k, (label, ds) in enumerate(extra.items()):
        ax2.plot([d.indices[c_key] for d in ds],
                 [d.actuator_force_rms_N for d in ds], "-", color=f"C{4 + k}", lw=6.0,
                 alpha=0.45, marker="o", ms=6, solid_capstyle="round", label=label)
    label_axis(ax2, x=x_label, y=("RMS actuator force" if len(pts[0].actuators) == 1 else
                                  "RMS actuator force, √(Σ corners)", "N"))
    twin = ax2.twinx()
    twin.plot(comfort, absorbed, "--", color="k", label="mean power absorbed by the actuator")
    label_axis(twin, y=("mean power absorbed, -E[u (v2 - v1)]", "W"))
    top = max(float(np.max(absorbed)) * 1.3, 1.0)
    twin.set_ylim(min(0.0, float(np.min(absorbed)) * 1.3), top)
    lines = ax2.get_lines() + twin.get_lines()
    ax2.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper center",
               bbox_to_anchor=(0.5, -0.14), ncols=1)
    ax2.set_title("along the bound", fontsize=9)
    return fig


def bound_axes(design: ActiveDesign) -> tuple[str, str]:
    """The comfort and handling index names a bound is drawn on: the quarter car's
    ``comfort_weighted_rms_m_s2`` and ``handling_rms``; a half car's comfort at the first
    location its weights weigh most (``driver.comfort_weighted_rms_m_s2``) and
    ``handling_rms_worst``."""
    if not isinstance(design.weights, HalfCarWeights):
        return "comfort_weighted_rms_m_s2", "handling_rms"
    loc = max(design.weights.comfort, key=lambda pair: pair[1])[0]
    return ("comfort_weighted_rms_m_s2" if loc == "cg" else f"{loc}.comfort_weighted_rms_m_s2",
            "handling_rms_worst")


def _axis_label(name: str, quarter_car_label: str) -> tuple[str, str]:
    from .indices import label_of, unit_of

    if "." in name or name.endswith("_worst"):
        return label_of(name), unit_of(name)
    return quarter_car_label, unit_of(name)


def bound_table(designs: Sequence[ActiveDesign]) -> list[str]:
    """Text table of a bound: comfort, handling, stroke, RMS force and mean actuator power
    (a half car's: per corner)."""
    if designs and len(designs[0].actuators) > 1:
        return _vehicle_table(designs)
    lines = [f"{'comfort [m/s^2]':>16} {'handling [-]':>13} {'stroke [mm]':>12} "
             f"{'force RMS [N]':>14} {'E[u(v2-v1)] [W]':>16}"]
    for d in designs:
        i = d.indices
        lines.append(f"{i['comfort_weighted_rms_m_s2']:16.4f} {i['handling_rms']:13.4f} "
                     f"{1e3 * i['stroke_rms_m']:12.2f} {d.actuator_force_rms_N:14.1f} "
                     f"{d.actuator_power_W:16.3f}")
    return lines


def _vehicle_table(designs: Sequence[ActiveDesign]) -> list[str]:
    c_key, _ = bound_axes(designs[0])
    corners = [_corner_of(u) for u in designs[0].actuators]
    head = f"{'comfort [m/s^2]':>16}"
    for c in corners:
        head += f" {c + ' handl. [-]':>14} {c + ' stroke [mm]':>15} {c + ' force [N]':>14}"
    lines = [head + f" {'pitch [rad/s^2]':>16} {'Σ E[u v] [W]':>13}"]
    for d in designs:
        i = d.indices
        row = f"{i[c_key]:16.4f}"
        for c, u in zip(corners, d.actuators):
            row += (f" {i[c + '.handling_rms']:14.4f} {1e3 * i[c + '.stroke_rms_m']:15.2f}"
                    f" {d.actuator_forces_rms_N[u]:14.1f}")
        lines.append(row + f" {i['pitch_accel_rms_rad_s2']:16.4f} {d.actuator_power_W:13.3f}")
    return lines


def front_record(designs: Sequence[ActiveDesign], plant: LinearSystem) -> dict[str, Any]:
    """JSON-ready record of a bound: points, plant parameters, convention and q."""
    from .io import provenance

    if len(_actuator_inputs(plant)) > 1:
        return _vehicle_record(designs, plant)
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


def _vehicle_record(designs: Sequence[ActiveDesign], plant: LinearSystem) -> dict[str, Any]:
    from .io import provenance

    preview = plant.metadata.get("delay_preview", {})
    return provenance(
        kind="h2_optimal_active_bound",
        per="vehicle",
        feedback="full-state u = K x, an ideal force actuator between body and wheel at each "
                 "corner; the state includes the Padé preview states of the wheelbase delay "
                 "(the front road over the last wheelbase)",
        delay_treatment="Padé approximant of order pade_order of the wheelbase delay as "
                        "plant states driven by the front road (preview); indices of every "
                        "point recomputed with the exact delay (docs/lmi.md)",
        pade_order=preview.get("order"),
        pade_error=reference_pade_error(plant),
        **({"road_tracks": tracks} if (tracks := getattr(plant.structure.topology,
                                                          "road_tracks", None)) else {}),
        wheelbase_delay_s=next(iter(preview.get("delays_s", {}).values()), None),
        solver=designs[0].solver if designs else DEFAULT_SOLVER,
        solver_tolerance=VEHICLE_SOLVER_TOLERANCE,
        road=plant.metadata.get("road"),
        road_convention=plant.metadata.get("road_convention"),
        road_intensity_q=float(plant.q),
        speed_m_s=plant.metadata.get("speed_m_s"),
        weighting=plant.structure.weighting,
        axes=list(bound_axes(designs[0])) if designs else None,
        parameters={k: float(v) for k, v in plant.parameters.items()},
        actuator_power_sign="<corner>.actuator_power_W = E[u (v2 - v1)] > 0: the actuator "
                            "supplies power; < 0: it absorbs; actuator_power_W is the sum",
        note="<corner>.force_rms_N and power_mechanical_W are those of the passive dampers c "
             "in parallel with the actuators (0 when c = 0); the actuators' are "
             "<corner>.actuator_force_rms_N and <corner>.actuator_power_W",
        points=[d.as_dict() for d in designs],
    )


# ---------------------------------------------------------------------------------------------
# The harvesting bound: the transducer as the actuator, with its coil loss

#: Name recorded as the solver of points given by the Riccati equation.
RICCATI_SOLVER = "scipy.linalg.solve_continuous_are"

#: Relative accuracy of the bus power reached by the multiplier search of the Riccati path
#: (the power constraint is met to this fraction of the Karnopp budget k1 q/2, above W).
HARVEST_POWER_TOLERANCE = 1e-7


@dataclass(frozen=True)
class InerterElement:
    """The rotating parts of a transducer as an inerter: inertance ``b`` [kg] between body
    point and wheel (force b (a_body point - a_wheel), no dissipation). The mechanical part
    of :class:`regenopt.elements.Transducer` that stays when its electromagnetic force is
    the controller's (:func:`harvest_plant`)."""

    kind: str = "inerter"

    def parameter_names(self) -> tuple[str, ...]:
        return ("b",)

    def states(self) -> tuple[str, ...]:
        return ()

    def inputs(self) -> tuple[str, ...]:
        return ()

    def contribute(self, p: Mapping[str, Any], stroke: Any, velocity: Any,
                   name: Callable[[str], str]) -> Any:
        from .elements import ElementContribution

        return ElementContribution(force={}, inertance=p["b"])


@dataclass(frozen=True)
class ConverterCoilElement:
    """A transducer whose coil is driven by the power converter's voltage: the passive
    :class:`regenopt.elements.Transducer` with inductance (its equations, its states, its
    outputs) plus the input ``converter_voltage`` v_c [V] at the coil terminals::

        L di/dt = M k_e v - (R + R_e) i - v_c      (v_c = 0: the passive transducer)

    so the passive load R_e is the gain v_c = R_e i of the plant with R_e = 0. The
    converter receives v_c i [W] (:func:`harvest_plant` with L as a state)."""

    coil: TransducerElement = TransducerElement(inductance=True)
    kind: str = "converter-coil"

    def __post_init__(self) -> None:
        if not self.coil.inductance:
            raise ModelError("a converter-driven coil needs the transducer's current as a "
                             "state: coil=Transducer(inductance=True)")

    def parameter_names(self) -> tuple[str, ...]:
        return self.coil.parameter_names()

    def states(self) -> tuple[str, ...]:
        return self.coil.states()

    def inputs(self) -> tuple[str, ...]:
        return ("converter_voltage",)

    def contribute(self, p: Mapping[str, Any], stroke: Any, velocity: Any,
                   name: Callable[[str], str]) -> Any:
        from .forms import combine, var

        part = self.coil.contribute(p, stroke, velocity, name)
        current = name("current")
        derivatives = dict(part.derivatives)
        derivatives[current] = combine((1.0, derivatives[current]),
                                       (-1.0 / p["L"], var(name("converter_voltage"))))
        return dataclasses.replace(part, derivatives=derivatives)


def harvest_plant(
    vehicle: Vehicle,
    transducer: Any,
    road: Road,
    speed: float,
    *,
    weighting: str | None = "iso2631",
    neglect_inductance: bool = False,
) -> LinearSystem:
    """A quarter car whose transducer is driven by the controller through its converter.

    L = 0 (or ``neglect_inductance``): the controller commands the coil current i, so the
    electromagnetic force u = -M k_t i [N] between body and wheel is the ``actuator_force``
    input (u > 0 pushes the body up). What the transducer adds besides is the plant's: its
    parasitic damping c_p and parallel damper c_0 (one damper c = c_p + c_0) and its rotor
    and screw inertance J M² (an inerter). The bus power of a gain u = K x is
    P_bus = -(k_e/k_t) E[u (v2 - v1)] - R/(M k_t)² E[u²] (:func:`harvest_state_feedback`).

    L > 0: the coil current is a plant state and the converter's voltage v_c at the coil
    terminals the input ``converter_voltage`` [V] (:class:`ConverterCoilElement`: the
    passive transducer's element with L, R_e = 0, plus v_c), L di/dt = M k_e v - R i - v_c;
    the force on the masses is still u = -M k_t i, and the bus receives P_bus = E[v_c i]
    (docs/lmi.md, "Coil inductance as a state"). The bound on this plant needs a limit on
    the converter voltage (``voltage_rms_max``).

    Parameters
    ----------
    vehicle : QuarterCar
    transducer : regenopt.params.Transducer
        k_e, k_t [N m/A], M [rad/m], R [Ohm], L [H], c_p, c_0 [N s/m], J [kg m^2] are
        used; R_e is not (the controller replaces the load).
    road : Road
    speed : float
        Vehicle speed [m/s].
    weighting : {"iso2631", "zuo-nayfeh", None}
    neglect_inductance : bool
        Build the L = 0 plant for a transducer with L > 0: its bound still bounds the
        hardware with L (its current is one causal process among those an L = 0 coil can
        carry; docs/lmi.md, "Coil inductance").

    Returns
    -------
    LinearSystem
        Inputs ``("w", "actuator_force")`` (L = 0) or ``("w", "converter_voltage")`` (L as
        a state, state ``current``); ``metadata["harvest"]`` holds the transducer's numbers,
        the coil-loss coefficient R/(M k_t)² [W/N²], ``inductance_H`` (the L of the plant,
        0 when neglected) and ``control`` (``"coil_current"`` or ``"converter_voltage"``).
    """
    from .elements import Actuator, Viscous
    from .model import CornerStructure, ModelStructure
    from .params import Transducer

    if not isinstance(vehicle, QuarterCar):
        raise ParameterError("the harvesting bound is for a quarter car (one transducer); got "
                             f"a {type(vehicle).__name__}")
    if not isinstance(transducer, Transducer):
        raise ParameterError("transducer must be a regenopt.Transducer (with k_t, M, R); got "
                             f"{type(transducer).__name__}")
    if not isinstance(neglect_inductance, bool):
        raise ParameterError("neglect_inductance must be true or false; got "
                             f"{neglect_inductance!r}")
    state = transducer.L > 0 and not neglect_inductance
    c_par = transducer.c_p + transducer.c_0
    if state:
        name = "transducer driven by its converter (coil inductance as a state)"
        loaded = dataclasses.replace(transducer, R_e=0.0)
        base = model_structure(vehicle, loaded, road, weighting)
        coil = ConverterCoilElement(TransducerElement(inductance=True,
                                                      inerter=transducer.J > 0))
        structure = dataclasses.replace(
            base, corners=(dataclasses.replace(base.corners[0], elements=(coil,)),))
        values = model_parameters(vehicle, loaded, road, speed)
    else:
        name = "transducer parasitic and parallel damping c_p + c_0"
        damper = ViscousDamper(c=c_par, name=name)
        base = model_structure(vehicle, damper, road, weighting)
        elements: tuple[Any, ...] = (Viscous(),)
        if transducer.J > 0:
            elements += (InerterElement(),)
        structure = ModelStructure(
            topology=base.topology, road_cutoff=base.road_cutoff, weighting=base.weighting,
            corners=(CornerStructure("", elements + (Actuator(),),
                                     base.corners[0].tyre_damping),))
        values = model_parameters(vehicle, damper, road, speed)
        if transducer.J > 0:
            values["b"] = transducer.inertance
    force_per_current = transducer.M * transducer.k_t
    harvest = {"transducer": transducer.name, "k_e": transducer.k_e, "k_t": transducer.k_t,
               "M": transducer.M, "R": transducer.R, "L": transducer.L, "J": transducer.J,
               "c_p": transducer.c_p, "c_0": transducer.c_0,
               "force_per_current_N_A": force_per_current,
               "coil_loss_W_N2": transducer.R / force_per_current ** 2,
               "inductance_neglected": transducer.L > 0 and not state,
               "inductance_H": transducer.L if state else 0.0,
               "control": "converter_voltage" if state else "coil_current"}
    metadata = {"road": road.describe(), "road_convention": road.convention,
                "road_intensity_q": values["q"], "speed_m_s": float(speed),
                "weighting": weighting, "vehicle": vehicle.name, "suspension": name,
                "harvest": harvest}
    return assemble(structure, values, metadata=metadata)


def _voltage_driven(plant: LinearSystem) -> bool:
    """Whether a harvest plant has the coil current as a state and the converter voltage
    as its input (:func:`harvest_plant` with L > 0)."""
    return (plant.metadata.get("harvest") or {}).get("control") == "converter_voltage"


@dataclass(frozen=True)
class _PowerSpec:
    """The bus power of a harvest plant as data for the solvers: P_bus/q per unit intensity
    = -Y·velocity - coil·U (velocity: (k_e/k_t) × the suspension-velocity row; with L as a
    state, minus the current's row and coil 0); the converter voltage v_c = e x + a u
    (``voltage_row`` e, ``voltage_coef`` a) and its RMS limit [V]."""

    velocity: np.ndarray
    coil: float
    reference: float
    minimum: float = 0.0
    maximise: bool = False
    output_caps: tuple[tuple[str, float], ...] = ()
    voltage_row: np.ndarray | None = None
    voltage_coef: float = 0.0
    voltage_rms_max: float | None = None


def _power_spec(plant: LinearSystem, *, minimum: float = 0.0, maximise: bool = False,
                output_caps: Mapping[str, float] | None = None,
                voltage_rms_max: float | None = None) -> _PowerSpec:
    info = plant.metadata.get("harvest")
    if not info:
        raise ModelError("the plant has no transducer: build it with "
                         "regenopt.lmi.harvest_plant(vehicle, transducer, road, speed)")
    C = np.asarray(plant.C, dtype=float)
    if _voltage_driven(plant):  # P_bus = E[v_c i] = q Y c_i: linear in Y, no coil term
        velocity, coil = -C[plant.output_index("current")], 0.0
        v_row, v_coef = np.zeros(C.shape[1]), 1.0  # v_c is the input
    else:  # v_c = M k_e v - R i, i = -u/(M k_t)
        velocity = (info["k_e"] / info["k_t"]) * C[plant.output_index("suspension_velocity")]
        coil = float(info["coil_loss_W_N2"])
        v_row = info["M"] * info["k_e"] * C[plant.output_index("suspension_velocity")]
        v_coef = info["R"] / info["force_per_current_N_A"]
    if voltage_rms_max is not None:
        voltage_rms_max = check_number("voltage_rms_max", voltage_rms_max, unit="V",
                                       positive=True,
                                       description="RMS converter voltage limit")
    caps = []
    for output, cap in (output_caps or {}).items():
        plant.output_index(output)  # a known output
        unit = plant.units.get(output, "") if plant.units else ""
        caps.append((output, check_number(f"output_caps[{output}]", cap, positive=True,
                                          unit=unit or "output unit")))
    return _PowerSpec(velocity=velocity, coil=coil,
                      reference=karnopp_power(plant), minimum=float(minimum),
                      maximise=maximise, output_caps=tuple(caps), voltage_row=v_row,
                      voltage_coef=v_coef, voltage_rms_max=voltage_rms_max)


def karnopp_power(plant: LinearSystem) -> float:
    """The mean power the road puts into a quarter car without tyre damping, k1 q/2 [W]
    (Karnopp; independent of the suspension): the budget of every harvesting controller
    and the scale of the bus-power tolerances."""
    return float(plant.parameters["k1"]) * float(plant.q) / 2.0


def _bus_power(power: _PowerSpec, q: float, K: np.ndarray, X_unit: np.ndarray,
               keep: np.ndarray | None = None) -> float:
    """P_bus [W] of the gain K (one row) with closed-loop covariance X per unit intensity."""
    v = power.velocity if keep is None else power.velocity[keep]
    return q * float(-(K @ X_unit @ v) - power.coil * (K @ X_unit @ K))


def _harvest_indices(plant: LinearSystem, cl: LinearSystem, force_rms: float,
                     actuator_power: float, X: np.ndarray, K: np.ndarray) -> dict[str, float]:
    """The transducer's indices of a closed loop of :func:`harvest_plant` under the names the
    registry gives a passive transducer's (recomputed from the core covariance X [SI]);
    ``voltage_rms_V`` is the RMS converter voltage at the coil terminals [V]."""
    info = plant.metadata["harvest"]
    v_ms = float(indices_from_covariance(cl, X)["suspension_velocity_rms_m_s"]) ** 2
    C = np.asarray(cl.C, dtype=float)
    if _voltage_driven(plant):  # v_c = K x, P_bus = E[v_c i], coil loss R E[i²]
        i_row = C[cl.output_index("current")]
        bus = float(K @ X @ i_row)
        coil = info["R"] * float(i_row @ X @ i_row)
        voltage_ms = float(K @ X @ K)
    else:  # v_c = M k_e v - R i with i = -u/(M k_t), u = K x
        coil = info["coil_loss_W_N2"] * force_rms ** 2
        bus = -(info["k_e"] / info["k_t"]) * actuator_power - coil
        row = (info["M"] * info["k_e"] * C[cl.output_index("suspension_velocity")]
               + info["R"] / info["force_per_current_N_A"] * K)
        voltage_ms = float(row @ X @ row)
    mechanical = (info["c_p"] + info["c_0"]) * v_ms - actuator_power
    out = {"power_electrical_W": bus, "power_coil_loss_W": coil,
           "power_parasitic_W": info["c_p"] * v_ms, "power_passive_W": info["c_0"] * v_ms,
           "power_mechanical_W": mechanical, "force_rms_N": force_rms,
           "current_rms_A": force_rms / info["force_per_current_N_A"],
           "voltage_rms_V": math.sqrt(max(voltage_ms, 0.0))}
    if mechanical > 0:  # (k1 q/2 without tyre damping; a ratio only when it is positive)
        out["efficiency"] = bus / mechanical
    return out


def riccati_gain(A: np.ndarray, Bu: np.ndarray, Q: np.ndarray, N: np.ndarray,
                 R: np.ndarray) -> np.ndarray:
    """The stabilising LQ gain K (u = K x) minimising E[xᵀQx + 2xᵀNu + uᵀRu].

    ``scipy.linalg.solve_continuous_are(A, B_u, Q, R, s=N)``, K = -R⁻¹(B_uᵀP + Nᵀ); Q may be
    indefinite (the harvest Lagrangian). Raises :class:`SolverError` (solver
    ``scipy.linalg.solve_continuous_are``) if no stabilising solution exists or the closed
    loop is not stable by :func:`regenopt.lyapunov.stability`.
    """
    R = np.atleast_2d(R)
    try:
        P = scipy.linalg.solve_continuous_are(A, Bu, Q, R, s=N)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(RICCATI_SOLVER, "no_stabilising_solution", str(exc)) from None
    K = -np.linalg.solve(R, Bu.T @ P + N.T)
    Acl = A + Bu @ K
    if not np.all(np.isfinite(K)) or not lyapunov.stability(Acl).stable:
        raise SolverError(RICCATI_SOLVER, "not_stabilising",
                          "the Riccati gain does not stabilise the plant")
    return K


def _riccati_design_gain(plant: LinearSystem, weights: Any, scales: ObjectiveScales
                         ) -> tuple[np.ndarray, float]:
    """The unconstrained optimum by Riccati: full gain (m, n) and objective q·J [-] (on the
    states the objective depends on; the others get gain 0)."""
    A_full, Mw_full, Bu_full, _ = _plant_matrices(plant)
    Cz_full, Dz = performance_matrices(plant, weights, scales)
    keep = (_needed_states(A_full, Cz_full) if len(plant.structure.topology.corners) > 1
            else np.ones(A_full.shape[0], dtype=bool))
    A, Bu, Cz = A_full[np.ix_(keep, keep)], Bu_full[keep], Cz_full[:, keep]
    K = riccati_gain(A, Bu, Cz.T @ Cz, Cz.T @ Dz, Dz.T @ Dz)
    full = np.zeros((Bu.shape[1], A_full.shape[0]))
    full[:, keep] = K
    X = _unit_covariance(A_full, Mw_full, Bu_full, full)
    if X is None:
        raise SolverError(RICCATI_SOLVER, "not_stabilising", "the Riccati gain does not "
                          "stabilise the plant")
    return full, float(plant.q) * _objective_of(Cz_full, Dz, full, X)


def _lagrangian_gain(plant: LinearSystem, Cz: np.ndarray, Dz: np.ndarray, power: _PowerSpec,
                     multiplier: float, voltage_weight: float = 0.0) -> np.ndarray:
    """argmin over K of J - λ P_bus + μ E[v_c²] (per unit intensity): the Riccati gain of
    Q = C_zᵀC_z + μ eᵀe, S = C_zᵀD_z + λ c_v/2 + μ a eᵀ, R = D_zᵀD_z + λ r + μ a²
    (v_c = e x + a u, the converter voltage; μ = ``voltage_weight`` [W/V²], the multiplier
    of an RMS voltage limit); λ = ∞: the largest P_bus (-P_bus + μ E[v_c²] alone)."""
    A, _, Bu, _ = _plant_matrices(plant)
    c = power.velocity[:, None]
    Qv = Nv = Rv = 0.0
    if voltage_weight:
        e, a = power.voltage_row[:, None], power.voltage_coef
        Qv, Nv, Rv = voltage_weight * (e @ e.T), voltage_weight * a * e, voltage_weight * a * a
    if math.isinf(multiplier):
        return riccati_gain(A, Bu, np.zeros_like(A) + Qv, 0.5 * c + Nv,
                            np.array([[power.coil + Rv]]))
    return riccati_gain(A, Bu, Cz.T @ Cz + Qv, Cz.T @ Dz + 0.5 * multiplier * c + Nv,
                        Dz.T @ Dz + multiplier * power.coil + Rv)


def _voltage_ms(power: _PowerSpec, q: float, K: np.ndarray, X_unit: np.ndarray,
                keep: np.ndarray | None = None) -> float:
    """E[v_c²] [V²] of the gain K (one row) with closed-loop covariance X per unit
    intensity (v_c = e x + a u)."""
    e = power.voltage_row if keep is None else power.voltage_row[keep]
    a = power.voltage_coef
    return q * float(e @ X_unit @ e + 2.0 * a * (K @ X_unit @ e) + a * a * (K @ X_unit @ K))


def _voltage_multiplier(plant: LinearSystem, power: _PowerSpec,
                        gain_of: Callable[[float], np.ndarray],
                        score: Callable[[np.ndarray, np.ndarray], float],
                        hint: float | None = None) -> tuple[float, np.ndarray]:
    """The multiplier μ [W/V²] of the RMS converter-voltage limit of ``power`` and the gain
    ``gain_of(μ)`` (a Lagrangian gain with voltage weight μ) at which the RMS voltage is
    the limit, to 1e-9 relative below it (E[v_c²] falls as μ grows): a bracket in steps of
    100 from P_ref/V² (steps of 2 from ``hint``, a neighbouring point's μ), then the
    Illinois variant of regula falsi on log μ. If the limit
    holds as μ → 0 it is not active: the first μ at which ``score`` (to be minimised: the
    objective, or minus the power, of the gain with X per unit intensity) improved by at
    most 1e-8 relative over the last step, or the last μ before it got worse or improved
    more than over the step before (round-off of the growing current-loop gain). The optimum is then the infimum of the free-voltage
    problem, approached by a current loop of growing gain and not attained (docs/lmi.md)."""
    A, Mw, Bu, _ = _plant_matrices(plant)
    q, vmax = float(plant.q), float(power.voltage_rms_max)

    def f(x: float) -> tuple[float, np.ndarray, np.ndarray]:
        K = gain_of(math.exp(x))
        X = _unit_covariance(A, Mw, Bu, K)
        if X is None:
            raise SolverError(RICCATI_SOLVER, "not_stabilising", "the gain does not stabilise "
                              "the plant")
        return 0.5 * math.log(max(_voltage_ms(power, q, K[0], X), 1e-300) / vmax ** 2), K, X

    hinted = hint is not None and hint > 0 and math.isfinite(hint)
    x0 = math.log(hint if hinted else power.reference / vmax ** 2)
    step = math.log(2.0 if hinted else 100.0)
    fx, K, X = f(x0)
    if fx <= 0.0:  # the limit holds at x0: is it active?
        hi, f_hi, K_hi, s_hi = x0, fx, K, score(K, X)
        gain = math.inf  # the last step's improvement of the score
        while True:
            try:
                fx, K, X = f(hi - step)
            except SolverError:  # μ too small for a stabilising Riccati solution
                return math.exp(hi), K_hi
            if fx > 0.0:
                lo, f_lo = hi - step, fx
                break
            s_new = score(K, X)
            if not 0.0 <= s_hi - s_new <= gain:  # worse, or no longer converging: round-off
                return math.exp(hi), K_hi        # of the high-gain current loop
            converged = s_hi - s_new <= 1e-8 * max(abs(s_new), 1e-300)
            gain = s_hi - s_new
            hi, f_hi, K_hi, s_hi = hi - step, fx, K, s_new
            step = min(2.0 * step, math.log(100.0))
            if converged or hi < x0 - 16 * math.log(100.0):
                return math.exp(hi), K_hi
    else:
        lo, f_lo = x0, fx
        while True:
            fx, K, X = f(lo + step)
            if fx <= 0.0:
                hi, f_hi, K_hi = lo + step, fx, K
                break
            lo, f_lo = lo + step, fx
            step *= 2.0 if hinted else 1.0
            if lo > x0 + 16 * math.log(100.0):
                raise SolverError(RICCATI_SOLVER, "voltage_limit_not_reached",
                                  f"no Lagrangian gain keeps the RMS converter voltage at or "
                                  f"below {vmax:g} V")
    if f_hi >= -1e-9:
        return math.exp(hi), K_hi
    x, K = _illinois(lambda x: _negated(f(x)), lo, -f_lo, hi, -f_hi, K_hi, 1e-9)
    return math.exp(x), K


def _negated(value: tuple[float, np.ndarray, np.ndarray]) -> tuple[float, np.ndarray]:
    return -value[0], value[1]


def _illinois(fun: Callable[[float], tuple[float, np.ndarray]], lo: float, f_lo: float,
              hi: float, f_hi: float, K_hi: np.ndarray, tol: float
              ) -> tuple[float, np.ndarray]:
    """The root of an increasing f(x) bracketed by f(lo) < 0 <= f(hi) (x a log multiplier;
    ``fun(x)`` gives f and the gain there): the Illinois variant of regula falsi, halving
    the stale end's value, until f lands in [0, tol] or the bracket closes. Returns x and
    the gain of the last point with f >= 0."""
    side = 0
    for _ in range(200):
        x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        f, K = fun(x)
        if 0.0 <= f <= tol or hi - lo <= 1e-13 * max(1.0, abs(hi)):
            return (x, K) if f >= 0.0 else (hi, K_hi)
        if f < 0:
            lo, f_lo = x, f
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi, K_hi = x, f, K
            if side == 1:
                f_lo *= 0.5
            side = 1
    return hi, K_hi


def _voltage_limited_gain(plant: LinearSystem, power: _PowerSpec,
                          terms: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The Riccati gain under the RMS voltage limit of ``power``: without ``terms`` the
    largest-power one (the Lagrangian -P_bus + μ E[v_c²]); with ``terms`` (C_z, D_z) the
    least objective without a power constraint (J + μ E[v_c²]); μ by
    :func:`_voltage_multiplier`."""
    A, Mw, Bu, _ = _plant_matrices(plant)
    q = float(plant.q)
    if terms is None:
        zeros = np.zeros((1, A.shape[0])), np.zeros((1, 1))
        return _voltage_multiplier(
            plant, power, lambda mu: _lagrangian_gain(plant, *zeros, power, math.inf, mu),
            lambda K, X: -_bus_power(power, q, K[0], X))[1]
    return _voltage_multiplier(
        plant, power, lambda mu: _lagrangian_gain(plant, *terms, power, 0.0, mu),
        lambda K, X: _objective_of(*terms, K, X))[1]


def _harvest_point(plant: LinearSystem, K: np.ndarray, power: _PowerSpec
                   ) -> tuple[float, np.ndarray]:
    """(P_bus [W], X per unit intensity) of the gain K (1, n) on the harvest plant."""
    A, Mw, Bu, _ = _plant_matrices(plant)
    X = _unit_covariance(A, Mw, Bu, K)
    if X is None:
        raise SolverError(RICCATI_SOLVER, "not_stabilising", "the gain does not stabilise "
                          "the plant")
    return _bus_power(power, float(plant.q), K[0], X), X


def _limited(method: str, force_rms_max: float | None, stroke_rms_max: float | None,
             output_caps: Mapping[str, float] | None, plant: LinearSystem | None = None,
             voltage_rms_max: float | None = None) -> bool:
    """Whether a harvest problem has limits other than the converter voltage's (then only
    the LMI solves it); checks ``method`` and that a plant with the coil inductance as a
    state has a voltage limit."""
    if method not in ("auto", "riccati", "lmi"):
        raise ParameterError(f"method must be 'auto', 'riccati' or 'lmi'; got {method!r}")
    if plant is not None and _voltage_driven(plant) and voltage_rms_max is None:
        raise ParameterError(
            f"voltage_rms_max (RMS converter voltage limit [V]) is needed with the coil "
            f"inductance L = {plant.metadata['harvest']['L']:g} H as a state: with a free "
            "voltage the bound is the L = 0 one (neglect_inductance=True), approached only "
            "at unbounded voltage (docs/lmi.md)")
    limited = force_rms_max is not None or stroke_rms_max is not None or bool(output_caps)
    if limited and method == "riccati":
        raise ParameterError("method='riccati' solves the problem without limits; use 'lmi' "
                             "or 'auto' with force_rms_max, stroke_rms_max or output_caps")
    return limited


def max_harvest_power(
    plant: LinearSystem,
    *,
    force_rms_max: float | None = None,
    stroke_rms_max: float | None = None,
    output_caps: Mapping[str, float] | None = None,
    weights: ActiveWeights = ActiveWeights(comfort=1.0, force=1e-3, stroke=1e-3),
    scales: ObjectiveScales = ObjectiveScales(),
    method: Literal["auto", "riccati", "lmi"] = "auto",
    solver: str = DEFAULT_SOLVER,
    initial_gain: np.ndarray | None = None,
    voltage_rms_max: float | None = None,
) -> ActiveDesign:
    """The largest bus power any controller of the transducer can deliver on this plant.

    Maximises P_bus = -(k_e/k_t) E[u (v2 - v1)] - R/(M k_t)² E[u²] over full-state gains
    (and so over all causal controllers; docs/lmi.md). Without limits by Riccati (the LQ
    problem of cost E[u (k_e/k_t)(v2 - v1)] + R/(M k_t)² E[u²]); with RMS limits on the
    force, the stroke or outputs (``output_caps``: output name -> RMS cap in its unit) by
    the harvest LMI. ``weights`` only give the point its objective. ``voltage_rms_max``
    [V] limits the RMS converter voltage (required with the coil inductance as a state,
    :func:`harvest_plant` with L > 0, where P_bus = E[v_c i]): without other limits by
    Riccati, the Lagrangian -P_bus + μ E[v_c²] with μ found so that the limit holds.

    Returns
    -------
    ActiveDesign
        ``power_electrical_W`` is the largest attainable bus power [W].

    Examples
    --------
    >>> import regenopt as ro
    >>> plant = harvest_plant(ro.get_vehicle("zuo2013-midsize"),
    ...                       ro.get_transducer("ref-ballscrew"), ro.Road.iso8608_class("C"),
    ...                       ro.mph(60), neglect_inductance=True)
    >>> top = max_harvest_power(plant)
    >>> round(top.power_electrical_W, 2), round(top.power_coil_loss_W, 2), top.method
    (93.75, 12.8, 'riccati')
    """
    power = _power_spec(plant, maximise=True, output_caps=output_caps,
                        voltage_rms_max=voltage_rms_max)
    limited = _limited(method, force_rms_max, stroke_rms_max, output_caps, plant,
                       voltage_rms_max)
    if limited or method == "lmi":
        if initial_gain is None and not limited:
            initial_gain = (_lagrangian_gain(plant, *performance_matrices(plant, weights,
                                                                          scales),
                                             power, math.inf) if voltage_rms_max is None
                            else _voltage_limited_gain(plant, power))
        return _lmi_feedback(plant, weights, scales, force_rms_max=force_rms_max,
                             stroke_rms_max=stroke_rms_max, solver=solver,
                             initial_gain=initial_gain, power=power)
    K = (_lagrangian_gain(plant, *performance_matrices(plant, weights, scales), power,
                          math.inf) if voltage_rms_max is None
         else _voltage_limited_gain(plant, power))
    return _riccati_point(plant, K, weights, scales, power, None, math.inf)


def _riccati_point(plant: LinearSystem, K: np.ndarray, weights: Any, scales: ObjectiveScales,
                   power: _PowerSpec, minimum: float | None, multiplier: float
                   ) -> ActiveDesign:
    A, Mw, Bu, _ = _plant_matrices(plant)
    X = _unit_covariance(A, Mw, Bu, K)
    if X is None:
        raise SolverError(RICCATI_SOLVER, "not_stabilising", "the gain does not stabilise "
                          "the plant")
    J = float(plant.q) * _objective_of(*performance_matrices(plant, weights, scales), K, X)
    return _design(plant, K, weights, scales, J, None, None, "optimal", RICCATI_SOLVER, 0,
                   True, method="riccati", min_power=minimum,
                   multiplier=None if minimum is None else multiplier,
                   voltage_rms_max=power.voltage_rms_max)


def harvest_state_feedback(
    plant: LinearSystem,
    weights: ActiveWeights,
    scales: ObjectiveScales = ObjectiveScales(),
    *,
    min_power_W: float | None = None,
    force_rms_max: float | None = None,
    stroke_rms_max: float | None = None,
    output_caps: Mapping[str, float] | None = None,
    method: Literal["auto", "riccati", "lmi"] = "auto",
    solver: str = DEFAULT_SOLVER,
    initial_gain: np.ndarray | None = None,
    largest: ActiveDesign | None = None,
    multiplier_hint: float | None = None,
    voltage_rms_max: float | None = None,
    voltage_hint: float | None = None,
) -> ActiveDesign:
    """The least weighted objective of any controller of the transducer that delivers at
    least ``min_power_W`` to the bus (the harvest-aware bound; docs/lmi.md).

    minimise J = E[zᵀz] over K subject to P_bus(K) ≥ W, with
    P_bus = -(k_e/k_t) E[u (v2 - v1)] - R/(M k_t)² E[u²] and u = K x on
    :func:`harvest_plant`. As an SDP in X, Y = K X and U ⪰ Y X⁻¹ Yᵀ (Schur) with the
    Lyapunov *equality* A X + X Aᵀ + B_u Y + Yᵀ B_uᵀ + M_w = 0 (X is then the closed-loop
    covariance of K = Y X⁻¹, so the power term is exact, not relaxed), the power constraint
    q (-Y c_v - r U) ≥ W is linear. Without limits the same optimum comes from the
    Lagrangian: for a multiplier λ ≥ 0 the LQ problem J - λ P_bus is a Riccati equation
    with cross terms (:func:`riccati_gain`); P_bus grows with λ and λ is found by bracketing
    and Brent's method so that P_bus = W (λ = 0 when the unconstrained bound already
    delivers W). With limits the LMI solves it (``method="lmi"``).

    With the coil inductance as a state (:func:`harvest_plant`, L > 0) the input is the
    converter voltage v_c = K x, P_bus = E[v_c i] = q Y c_i is linear in Y (no Schur LMI
    for it), the coil loss R E[i²] linear in X, the force weight and ``force_rms_max``
    apply to the state output M k_t i, and ``voltage_rms_max`` [V] (required) is the
    Schur LMI on E[v_c²]: the bound of every controller whose converter voltage has at
    most that RMS value (docs/lmi.md, "Coil inductance as a state").

    Parameters
    ----------
    plant : LinearSystem
        :func:`harvest_plant`.
    weights : ActiveWeights
    scales : ObjectiveScales
    min_power_W : float, optional
        W [W], >= 0 (0: the self-powered bound); None: no power constraint (the plain bound
        on this plant, its bus power reported).
    force_rms_max, stroke_rms_max : float, optional
        RMS limits [N], [m] (LMI).
    output_caps : mapping of str to float, optional
        RMS caps on plant outputs (``comfort_weighted`` [m/s^2], ``tyre_load_ratio`` [-],
        ``stroke`` [m]) (LMI).
    method : {"auto", "riccati", "lmi"}
        ``auto``: Riccati without limits, the LMI with them.
    largest : ActiveDesign, optional
        :func:`max_harvest_power` of the same plant and limits, if already computed.
    multiplier_hint : float, optional
        A multiplier λ > 0 [1/W] near the answer (e.g. extrapolated from the previous power
        levels) to start the Riccati path's search from; it also says that the constraint
        is active (the unconstrained optimum is not tried).
    voltage_rms_max : float, optional
        Limit on the RMS converter voltage [V]; required with the coil inductance as a
        state. Without other limits by Riccati (the voltage multiplier μ found so that the
        limit holds), with them by the LMI.
    voltage_hint : float, optional
        μ of a neighbouring point (:attr:`ActiveDesign.voltage_multiplier`) to start the
        Riccati path's voltage search from.

    Returns
    -------
    ActiveDesign
        ``power_electrical_W``, ``power_coil_loss_W`` (also under ``indices``), ``method``,
        ``min_power_electrical_W`` and, by Riccati, ``power_multiplier`` λ [1/W].

    Raises
    ------
    ParameterError
        A negative power, or one above the largest attainable (named in the message).
    SolverError
        A solve that fails its status or the core engine's recheck.
    """
    if min_power_W is not None:
        min_power_W = check_number("min_power_electrical_W", min_power_W, unit="W",
                                   description="least bus power", nonnegative=True)
    power = _power_spec(plant, minimum=0.0 if min_power_W is None else min_power_W,
                        output_caps=output_caps, voltage_rms_max=voltage_rms_max)
    limited = _limited(method, force_rms_max, stroke_rms_max, output_caps, plant,
                       voltage_rms_max)
    tol = HARVEST_POWER_TOLERANCE * power.reference
    if min_power_W is not None:
        if largest is None:
            largest = max_harvest_power(plant, force_rms_max=force_rms_max,
                                        stroke_rms_max=stroke_rms_max,
                                        output_caps=output_caps, weights=weights,
                                        scales=scales, solver=solver,
                                        # with a voltage limit the Riccati path (the LMI
                                        # is singular when that limit is not active)
                                        method="lmi" if method == "lmi"
                                        and voltage_rms_max is None else "auto",
                                        voltage_rms_max=voltage_rms_max)
        top = largest.power_electrical_W
        if min_power_W > top + 1e-6 * power.reference:
            raise ParameterError(
                f"min_power_electrical_W = {min_power_W:.6g} W is above the largest bus "
                f"power any controller of this transducer attains here, {top:.6g} W")
        if min_power_W >= top - tol:  # the top itself: the largest-power controller,
            K = np.atleast_2d(largest.gain)  # its objective under these weights
            _, X = _harvest_point(plant, K, power)
            J = float(plant.q) * _objective_of(*performance_matrices(plant, weights, scales),
                                               K, X)
            return _design(plant, K, weights, scales, J, force_rms_max, stroke_rms_max,
                           largest.status, largest.solver, largest.passes, True,
                           method=largest.method, min_power=min_power_W, multiplier=math.inf,
                           voltage_rms_max=voltage_rms_max)
    if voltage_rms_max is not None and not limited and method != "lmi":
        return _voltage_riccati_point(plant, weights, scales, power, min_power_W,
                                      (voltage_hint, multiplier_hint))
    if voltage_rms_max is not None:  # the LMI with the voltage limit
        return _lmi_feedback(plant, weights, scales, force_rms_max=force_rms_max,
                             stroke_rms_max=stroke_rms_max, solver=solver,
                             initial_gain=initial_gain,
                             power=dataclasses.replace(power, minimum=-math.inf
                                                       if min_power_W is None
                                                       else min_power_W))
    if limited or method == "lmi":
        return _lmi_feedback(plant, weights, scales, force_rms_max=force_rms_max,
                             stroke_rms_max=stroke_rms_max, solver=solver,
                             initial_gain=initial_gain,
                             power=dataclasses.replace(power, minimum=min_power_W or 0.0)
                             if min_power_W is not None else None)
    Cz, Dz = performance_matrices(plant, weights, scales)
    if min_power_W is None or not multiplier_hint:  # a hint > 0: the constraint is active
        K0 = _lagrangian_gain(plant, Cz, Dz, power, 0.0)
        P0, _ = _harvest_point(plant, K0, power)
        if min_power_W is None or P0 >= min_power_W - tol:
            return _riccati_point(plant, K0, weights, scales, power, min_power_W, 0.0)
    lam, K = _power_multiplier(plant, Cz, Dz, power, min_power_W, multiplier_hint)
    return _riccati_point(plant, K, weights, scales, power, min_power_W, lam)


def _power_multiplier(plant: LinearSystem, Cz: np.ndarray, Dz: np.ndarray, power: _PowerSpec,
                      target: float, hint: float | None, voltage_weight: float = 0.0
                      ) -> tuple[float, np.ndarray]:
    """The multiplier λ > 0 [1/W] whose Lagrangian gain delivers P_bus in
    [target, target + :data:`HARVEST_POWER_TOLERANCE` k1 q/2] (P_bus grows with λ), and that
    gain: a bracket grown from ``hint`` (or 1/P_ref) in steps of log λ doubling from 0.05
    (1 without a hint), then the Illinois
    variant of regula falsi on log λ, which stops as soon as a solve lands in the band.
    ``voltage_weight``: μ [W/V²] of :func:`_lagrangian_gain`."""
    tol = HARVEST_POWER_TOLERANCE

    def shortfall(log_lam: float) -> tuple[float, np.ndarray]:
        K = _lagrangian_gain(plant, Cz, Dz, power, math.exp(log_lam), voltage_weight)
        return (_harvest_point(plant, K, power)[0] - target) / power.reference, K

    x = math.log(hint if hint is not None and hint > 0 and math.isfinite(hint)
                 else 1.0 / power.reference)
    step = 0.05 if hint is not None else 1.0
    f, K = shortfall(x)
    if 0.0 <= f <= tol:
        return math.exp(x), K
    lo, f_lo, hi, f_hi, K_hi = (x, f, None, None, None) if f < 0 else (None, None, x, f, K)
    for _ in range(80):  # grow the bracket
        if hi is None:
            x = lo + step
        elif lo is None:
            x = hi - step
        else:
            break
        f, K = shortfall(x)
        if 0.0 <= f <= tol:
            return math.exp(x), K
        if f < 0:
            lo, f_lo = x, f
        else:
            hi, f_hi, K_hi = x, f, K
        step *= 2.0
    if lo is None or hi is None:
        raise SolverError(RICCATI_SOLVER, "multiplier_not_bracketed",
                          f"no multiplier reaches {target:.6g} W")
    x, K = _illinois(shortfall, lo, f_lo, hi, f_hi, K_hi, tol)
    return math.exp(x), K


def _voltage_riccati_point(plant: LinearSystem, weights: Any, scales: ObjectiveScales,
                           power: _PowerSpec, min_power_W: float | None,
                           hints: tuple[float | None, float | None] = (None, None)
                           ) -> ActiveDesign:
    """The bound point under an RMS converter-voltage limit by Riccati (no other limits):
    min J + μ E[v_c²] - λ P_bus with μ found so that the voltage is at the limit
    (:func:`_voltage_multiplier`) and, at each μ, λ so that P_bus = W unless the gain of
    λ = 0 already delivers it (:func:`_power_multiplier`). By convex duality the gain is
    the optimum of min J s.t. P_bus ≥ W, E[v_c²] ≤ V². ``hints``: (μ, λ) of a neighbouring
    point to start the searches from."""
    Cz, Dz = performance_matrices(plant, weights, scales)
    q = float(plant.q)
    tol = HARVEST_POWER_TOLERANCE * power.reference
    state = {"lam": 0.0, "hint": hints[1] if hints[1] and math.isfinite(hints[1]) else None}

    def gain_of(mu: float) -> np.ndarray:
        K0 = _lagrangian_gain(plant, Cz, Dz, power, 0.0, mu)
        if min_power_W is None or _harvest_point(plant, K0, power)[0] >= min_power_W - tol:
            state["lam"] = 0.0
            return K0
        lam, K = _power_multiplier(plant, Cz, Dz, power, min_power_W, state["hint"], mu)
        state["lam"] = state["hint"] = lam
        return K

    mu, K = _voltage_multiplier(plant, power, gain_of,
                                lambda K, X: _objective_of(Cz, Dz, K, X), hints[0])
    _, X = _harvest_point(plant, K, power)
    P = _bus_power(power, q, K[0], X)
    if min_power_W is not None and P < min_power_W - tol:
        raise SolverError(RICCATI_SOLVER, "power_not_met",
                          f"the voltage-limited gain delivers {P:.6g} W < {min_power_W:.6g} W")
    lam = 0.0 if min_power_W is None or P > min_power_W + tol else state["lam"]
    return dataclasses.replace(_riccati_point(plant, K, weights, scales, power, min_power_W,
                                              lam), voltage_multiplier=mu)


def harvest_optimal_gain(
    plant: LinearSystem,
    weights: ActiveWeights,
    scales: ObjectiveScales = ObjectiveScales(),
    *,
    min_power_W: float | None = 0.0,
    **kwargs: Any,
) -> np.ndarray:
    """The gain K [N per state unit] (u = K x, in the order of ``plant.states``) of the
    harvest-aware bound: :func:`harvest_state_feedback` (default: the self-powered bound,
    P_bus ≥ 0). The force u is the transducer's electromagnetic force, positive pushing
    the body up; the coil current is i = -u/(M k_t). On a plant with the coil inductance
    as a state the gain is the converter voltage's, v_c = K x [V per state unit]."""
    return np.array(harvest_state_feedback(plant, weights, scales, min_power_W=min_power_W,
                                           **kwargs).gain, dtype=float)


def harvest_levels(largest_W: float, levels: int) -> tuple[float, ...]:
    """``levels`` bus powers from 0 to ``largest_W`` [W], equally spaced (both ends)."""
    if isinstance(levels, bool) or int(levels) != levels or int(levels) < 2:
        raise ParameterError(f"power levels must be an integer >= 2; got {levels!r}")
    return tuple(float(w) for w in np.linspace(0.0, max(largest_W, 0.0), int(levels)))


def harvest_front(
    plant: LinearSystem,
    weights: Sequence[ActiveWeights],
    scales: ObjectiveScales = ObjectiveScales(),
    *,
    levels: int = 6,
    progress: Callable[[int, int, ActiveDesign], Any] | None = None,
    **kwargs: Any,
) -> tuple[ActiveDesign, ...]:
    """The harvest bound surface: for each of ``weights``, the bound at ``levels`` bus powers
    W from 0 to the largest attainable (:func:`max_harvest_power`, computed once: it does not
    depend on the weights), in the order weights × levels.

    ``kwargs`` go to :func:`harvest_state_feedback` (limits, method, solver). Each point's
    ``min_power_electrical_W`` is its level, ``power_electrical_W`` what it delivers.
    """
    limits = {k: kwargs[k] for k in ("force_rms_max", "stroke_rms_max", "output_caps",
                                     "voltage_rms_max")
              if kwargs.get(k) is not None}
    method = kwargs.get("method", "auto")
    largest = max_harvest_power(plant, **limits, weights=weights[0], scales=scales,
                                method="lmi" if method == "lmi"
                                and "voltage_rms_max" not in limits else "auto",
                                solver=kwargs.get("solver", DEFAULT_SOLVER))
    targets = harvest_levels(largest.power_electrical_W, levels)
    out: list[ActiveDesign] = []
    total = len(weights) * len(targets)
    for w in weights:
        gain, hint, previous, mu_hint = None, None, None, None
        for target in targets:
            options = dict(kwargs)
            voltage_path = set(limits) == {"voltage_rms_max"} and method != "lmi"
            if gain is not None and (limits or method == "lmi") and not voltage_path:
                options["initial_gain"] = gain
            elif hint is not None and (not limits or voltage_path) and method != "lmi":
                options["multiplier_hint"] = hint
            if voltage_path and mu_hint:
                options["voltage_hint"] = mu_hint
            design = harvest_state_feedback(plant, w, scales, min_power_W=target,
                                            largest=largest, **options)
            gain = design.gain
            mu_hint = design.voltage_multiplier or mu_hint
            lam = design.power_multiplier
            if lam and math.isfinite(lam):  # geometric extrapolation of the last two
                hint = lam * min(lam / previous, 4.0) if previous else lam
                previous = lam
            out.append(design)
            if progress is not None:
                progress(len(out), total, design)
    return tuple(out)


#: Columns of a harvest front's CSV (:func:`harvest_csv`), each an index or a key of
#: :meth:`ActiveDesign.as_dict`.
HARVEST_COLUMNS = ("min_power_electrical_W", "comfort_weighted_rms_m_s2", "handling_rms",
                   "power_electrical_W", "power_coil_loss_W", "power_parasitic_W",
                   "power_mechanical_W", "stroke_rms_m", "actuator_force_rms_N",
                   "current_rms_A", "voltage_rms_V", "objective", "power_multiplier_per_W",
                   "method", "status")


def harvest_csv(designs: Sequence[ActiveDesign]) -> tuple[list[str], list[list[Any]]]:
    """Header and rows of a harvest front for :func:`regenopt.io.write_csv`: the weights
    (``weight_comfort`` ...) and :data:`HARVEST_COLUMNS`, one row per point."""
    if not designs:
        raise ParameterError("harvest_csv() needs at least one design")
    names = list(designs[0].weights.as_dict())
    header = [f"weight_{n}" for n in names] + list(HARVEST_COLUMNS)
    rows = []
    for d in designs:
        point = d.as_dict()
        rows.append([point["weights"][n] for n in names] + [point[c] for c in HARVEST_COLUMNS])
    return header, rows


def harvest_table(designs: Sequence[ActiveDesign]) -> list[str]:
    """Text table of harvest-bound points: power level, comfort, handling, stroke, RMS force,
    bus power, coil and parasitic loss, method."""
    lines = [f"{'P_bus >= [W]':>12} {'comfort [m/s^2]':>16} {'handling [-]':>13} "
             f"{'stroke [mm]':>12} {'force RMS [N]':>14} {'P_bus [W]':>10} "
             f"{'coil [W]':>9} {'parasitic [W]':>14} {'method':>8}"]
    for d in designs:
        i = d.indices
        level = ("-" if d.min_power_electrical_W is None
                 else f"{d.min_power_electrical_W:.3f}")
        lines.append(f"{level:>12} {i['comfort_weighted_rms_m_s2']:16.4f} "
                     f"{i['handling_rms']:13.4f} {1e3 * i['stroke_rms_m']:12.2f} "
                     f"{d.actuator_force_rms_N:14.1f} {d.power_electrical_W:10.3f} "
                     f"{d.power_coil_loss_W:9.3f} {i['power_parasitic_W']:14.3f} "
                     f"{d.method:>8}")
    return lines


def harvest_record(designs: Sequence[ActiveDesign], plant: LinearSystem,
                   largest: ActiveDesign) -> dict[str, Any]:
    """JSON-ready record of harvest-bound points: points, the transducer, the largest bus
    power and the road's power input k1 q/2."""
    from .io import provenance

    return provenance(
        kind="harvest_bound",
        per="corner",
        feedback="full-state u = K x; u = -M k_t i, the transducer's electromagnetic force "
                 "(the converter imposes the coil current)",
        solver=DEFAULT_SOLVER,
        riccati_solver=RICCATI_SOLVER,
        solver_tolerance=SOLVER_TOLERANCE,
        road=plant.metadata.get("road"),
        road_convention=plant.metadata.get("road_convention"),
        road_intensity_q=float(plant.q),
        speed_m_s=plant.metadata.get("speed_m_s"),
        weighting=plant.structure.weighting,
        parameters={k: float(v) for k, v in plant.parameters.items()},
        transducer=dict(plant.metadata["harvest"]),
        karnopp_power_W=karnopp_power(plant),
        largest_power_electrical_W=largest.power_electrical_W,
        largest_power_method=largest.method,
        power_sign="power_electrical_W = P_bus = -(k_e/k_t) E[u (v2 - v1)] - R E[i^2] > 0 "
                   "(with the coil inductance as a state: E[v_c i], v_c the converter "
                   "voltage at the coil terminals): delivered to the bus; power_coil_loss_W "
                   "= R E[i^2]; power_parasitic_W = c_p E[v^2]; power_passive_W = c_0 E[v^2]; "
                   "k1 q/2 = their sum (c1 = 0); voltage_rms_V: RMS converter voltage",
        note="force_rms_N is the RMS electromagnetic force (= actuator_force_rms_N); "
             "actuator_power_W = E[u (v2 - v1)]",
        points=[d.as_dict() for d in designs],
    )
