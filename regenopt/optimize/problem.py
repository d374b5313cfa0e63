"""Multi-objective design problems: variables, objectives, constraints, operating condition.

A :class:`DesignProblem` names design variables picked from the model's parameters (with
bounds and optional log scaling), objectives picked from the indices of the registry
(:mod:`regenopt.indices`; minimise or maximise), constraints on any index
(``factor * index <= upper`` and/or ``>= lower``) and one fixed operating condition (vehicle,
suspension, road, speed, comfort weighting). Everything is validated at construction.

Names are the model's flat names (:func:`regenopt.model.model_parameters`,
:func:`regenopt.h2.indices_from_covariance`): unprefixed on the quarter car (``R_e``,
``stroke_rms_m``); on the half car per axle for variables (``front.R_e``, ``rear.k2``,
``front.lead``) and for corner indices (``front.stroke_rms_m``), plain for vehicle indices
(``power_electrical_W`` = total, ``handling_rms_worst``, ``pitch_accel_rms_rad_s2``) and with
the point for seat indices (``driver.comfort_weighted_rms_m_s2``). A maximum over the corners
(``handling_rms_worst``) may only be minimised or bounded above: the NLP replaces it by an
epigraph variable.

TOML files
----------
::

    [problem]
    name = "my-problem"
    vehicle = "zuo2013-midsize"        # preset name, path to a .toml file, or a table
    transducer = "ref-ballscrew"       # or: damping = 1388.0 (passive damper)
    road_class = "C"                   # or gd = 2.56e-4 | zuo2013_gr = 64e-7; road_cutoff
    speed_mph = 60.0                   # or speed = 26.8 (m/s) | speed_kmh = 96.6
    weighting = "iso2631"

    [[variables]]
    name = "R_e"
    lower = 0.1
    upper = 100.0
    log = true

    [[objectives]]
    index = "comfort_weighted_rms_m_s2"
    sense = "min"
    reference = 2.0                    # hypervolume reference (optional)

    [[constraints]]
    index = "stroke_rms_m"
    factor = 3.0
    upper = 0.08

A half car (one suspension for both axles as above, or one per axle)::

    [problem]
    vehicle = "zuo2013-half-car"       # or a file with model = "half-car"
    road_class = "C"
    speed_mph = 60.0

    [problem.front]
    transducer = "ref-ballscrew"
    [problem.rear]
    damping = 1500.0                   # or transducer = ...

    [[variables]]
    name = "front.R_e"
    lower = 0.1
    upper = 100.0
    log = true

    [[objectives]]
    index = "driver.comfort_weighted_rms_m_s2"

    [[objectives]]
    index = "handling_rms_worst"

    [[constraints]]
    index = "rear.stroke_rms_m"
    factor = 3.0
    upper = 0.08

A robust problem (quarter car; docs/formats.md, ``docs/formats/problem-robust.toml``): the
uncertain parameters in ``[problem.uncertain.NAME]`` tables (the sweep's reader,
:func:`regenopt.uncertainty.parse_uncertain`), and objectives or constraints on their
statistics over the scenarios, ``INDEX_mean``, ``INDEX_std``, ``INDEX_worst``::

    [problem]
    uncertain_samples = 8              # draws of normal/uniform parameters
    uncertain_seed = 0
    [problem.uncertain.k1]
    distribution = "scenarios"         # taken exactly, with weights
    values = [163878.3, 182087.0, 200295.7]
    weights = [0.25, 0.5, 0.25]

    [[objectives]]
    index = "comfort_weighted_rms_m_s2_worst"

    [[constraints]]
    index = "stroke_rms_m_worst"
    factor = 3.0
    upper = 0.08

Examples
--------
>>> from regenopt.optimize import get_problem
>>> p = get_problem("zuo2013-regen")
>>> [v.name for v in p.variables]
['R_e', 'lead', 'k2']
>>> [o.index for o in p.objectives]
['comfort_weighted_rms_m_s2', 'handling_rms', 'power_electrical_W']
>>> p.hypervolume_reference
(2.0, 0.5, 0.0)
>>> get_problem("zuo2013-half-regen").variable_names
('front.R_e', 'front.k2', 'rear.R_e', 'rear.k2')
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from ..errors import ParameterError
from ..h2 import ELECTRICAL_INDICES, INDEX_UNITS
from ..indices import index_spec, specs
from ..io import not_utf8
from ..model import model_parameters, model_structure
from ..params import (
    Corner,
    FullCar,
    HalfCar,
    QuarterCar,
    Transducer,
    ViscousDamper,
    check_number,
    get_transducer,
    get_vehicle,
)
from ..road import Road
from ..uncertainty import (MAX_SCENARIOS, PROBLEM_STATISTICS, Scenario, Uncertain, check_values,
                           model_name, parse_uncertain, refuse_quantile, robust_output,
                           robust_value, scenario_set, split_robust, to_model,
                           uncertain_parameter_names, worst_is_maximum)
from ..units import kmh, mph
from ..weighting import WEIGHTINGS

__all__ = [
    "available_indices",
    "corner_maximum_of",
    "Variable",
    "Objective",
    "Constraint",
    "DesignProblem",
    "PROBLEM_PRESETS",
    "VARIABLE_UNITS",
    "get_problem",
    "load_problem",
]

#: Parameters that may be design variables, with their unit. ``lead`` is the ball-screw lead
#: (M = 2π/lead); ``lead`` and ``M`` exclude each other.
VARIABLE_UNITS: dict[str, str] = {
    "R_e": "Ohm",
    "lead": "m",
    "M": "rad/m",
    "k2": "N/m",
    "c_0": "N s/m",
    "c_p": "N s/m",
    "J": "kg m^2",
    "L": "H",
    "c": "N s/m",
}

_TRANSDUCER_ONLY = ("R_e", "lead", "M", "c_0", "c_p", "J", "L")


@dataclass(frozen=True, kw_only=True)
class Variable:
    """A design variable: a model parameter between bounds.

    Parameters
    ----------
    name : str
        Parameter name, one of :data:`VARIABLE_UNITS` (``R_e`` [Ohm], ``lead`` [m], ``M``
        [rad/m], ``k2`` [N/m], ``c_0`` [N s/m] ...); on a multi-corner vehicle with the
        corner as prefix, as in the model's flat values (``front.R_e``, ``rear.k2``).
    lower, upper : float
        Bounds in the parameter's SI unit, ``lower < upper``.
    log : bool, optional
        Scale logarithmically (the optimiser moves in log(value)); needs ``lower > 0``.
    """

    name: str
    lower: float
    upper: float
    log: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or self.local not in VARIABLE_UNITS:
            raise ParameterError(
                f"unknown design variable {self.name!r}; allowed: {', '.join(VARIABLE_UNITS)}"
                " (on a half car with the axle as prefix: front.R_e, rear.k2)"
            )
        unit = VARIABLE_UNITS[self.local]
        lo = check_number(f"{self.name} lower bound", self.lower, unit=unit)
        hi = check_number(f"{self.name} upper bound", self.upper, unit=unit)
        if not lo < hi:
            raise ParameterError(
                f"design variable {self.name!r}: empty bounds, lower {lo!r} must be < "
                f"upper {hi!r} [{unit}]"
            )
        positive = self.log or self.local in ("lead", "M", "k2", "J", "L")
        if positive and not lo > 0:
            why = "log scaling" if self.log else "the model"
            raise ParameterError(
                f"design variable {self.name!r}: lower bound must be > 0 for {why} "
                f"[{unit}]; got {lo!r}"
            )
        if not positive and lo < 0:
            raise ParameterError(
                f"design variable {self.name!r}: lower bound must be >= 0 [{unit}]; got {lo!r}"
            )
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        if not isinstance(self.log, bool):
            raise ParameterError(f"variable {self.name!r}: log must be true or false; "
                                 f"got {self.log!r}")
        object.__setattr__(self, "log", bool(self.log))

    @property
    def local(self) -> str:
        """The parameter name without the corner prefix (``front.R_e`` -> ``R_e``)."""
        return str(self.name).rsplit(".", 1)[-1]

    @property
    def corner(self) -> str:
        """The corner prefix (``front``), ``""`` for an unprefixed (quarter-car) name."""
        return str(self.name).rsplit(".", 1)[0] if "." in str(self.name) else ""

    @property
    def unit(self) -> str:
        """SI unit of the variable."""
        return VARIABLE_UNITS[self.local]

    def to_unit(self, value: float) -> float:
        """Position of ``value`` in the box, 0 at ``lower`` and 1 at ``upper`` (log or linear)."""
        if self.log:
            return (math.log(value) - math.log(self.lower)) / (
                math.log(self.upper) - math.log(self.lower))
        return (value - self.lower) / (self.upper - self.lower)

    def from_unit(self, u: Any, exp: Any = math.exp) -> Any:
        """The value at box position ``u`` (floats or CasADi expressions with ``exp``)."""
        if self.log:
            lo, hi = math.log(self.lower), math.log(self.upper)
            return exp(lo + (hi - lo) * u)
        return self.lower + (self.upper - self.lower) * u


class _IndexName:
    """The index name of an objective or a constraint: a registry index, or a robust
    statistic of one over a problem's scenarios (``stroke_rms_m_worst``)."""

    index: str

    @property
    def base_index(self) -> str:
        """The index of a robust statistic (``stroke_rms_m`` of ``stroke_rms_m_worst``), else
        the index itself."""
        return split_robust(self.index)[0]

    @property
    def statistic(self) -> str | None:
        """``mean``, ``std`` or ``worst`` for a robust index, else None."""
        return split_robust(self.index)[1]

    @property
    def unit(self) -> str:
        """Unit of the index (of a robust statistic: of its index)."""
        return index_spec(self.base_index).unit


@dataclass(frozen=True, kw_only=True)
class Objective(_IndexName):
    """An objective: one index of :data:`regenopt.h2.INDEX_UNITS`, minimised or maximised.

    Parameters
    ----------
    index : str
        Index name as in ``regenopt evaluate --json``.
    sense : {"min", "max"}
    reference : float, optional
        Hypervolume reference value of this objective, in the index's unit (a value worse
        than every front point).
    """

    index: str
    sense: Literal["min", "max"] = "min"
    reference: float | None = None

    def __post_init__(self) -> None:
        _check_index(self.index, "objective")
        if self.sense not in ("min", "max"):
            raise ParameterError(
                f"objective {self.index!r}: sense must be 'min' or 'max'; got {self.sense!r}"
            )
        if self.reference is not None:
            object.__setattr__(self, "reference", check_number(
                f"objective {self.index!r} reference", self.reference, unit=self.unit))

    @property
    def sign(self) -> float:
        """+1 for a minimised objective, -1 for a maximised one (minimise sign·index)."""
        return 1.0 if self.sense == "min" else -1.0


@dataclass(frozen=True, kw_only=True)
class Constraint(_IndexName):
    """A constraint ``lower <= factor * index <= upper`` (either bound may be absent).

    Parameters
    ----------
    index : str
        Index name as in ``regenopt evaluate --json``.
    upper, lower : float, optional
        Bounds on ``factor * index`` in the index's unit.
    factor : float, optional
        Multiplier of the index, default 1 (e.g. 3 for "3 sigma stroke <= travel").
    """

    index: str
    upper: float | None = None
    lower: float | None = None
    factor: float = 1.0

    def __post_init__(self) -> None:
        _check_index(self.index, "constraint")
        unit = self.unit
        factor = check_number(f"constraint {self.index!r} factor", self.factor, unit="-")
        if factor == 0.0:
            raise ParameterError(f"constraint {self.index!r}: factor must be nonzero; got 0.0")
        object.__setattr__(self, "factor", factor)
        if self.upper is None and self.lower is None:
            raise ParameterError(f"constraint {self.index!r}: give 'upper' and/or 'lower'")
        for side in ("upper", "lower"):
            value = getattr(self, side)
            if value is not None:
                object.__setattr__(self, side, check_number(
                    f"constraint {self.index!r} {side}", value, unit=unit))
        if self.upper is not None and self.lower is not None and not self.lower <= self.upper:
            raise ParameterError(
                f"constraint {self.index!r}: infeasible bounds, lower {self.lower!r} > upper "
                f"{self.upper!r} [{unit}]"
            )

    def describe(self) -> str:
        """Human-readable form, e.g. ``3*stroke_rms_m <= 0.08``."""
        lhs = self.index if self.factor == 1.0 else f"{self.factor:g}*{self.index}"
        parts = []
        if self.lower is not None:
            parts.append(f"{self.lower:g} <= ")
        parts.append(lhs)
        if self.upper is not None:
            parts.append(f" <= {self.upper:g}")
        return "".join(parts)


def _check_index(index: str, what: str) -> None:
    """A quarter-car index (:data:`INDEX_UNITS`) or any flat name of the registry
    (``front.stroke_rms_m``, ``driver.comfort_weighted_rms_m_s2``, ``handling_rms_worst``);
    whether it exists on the problem's vehicle is checked by :class:`DesignProblem`."""
    if isinstance(index, str) and index in INDEX_UNITS:
        return
    try:
        if not isinstance(index, str):
            raise ParameterError("not a name")
        statistic = split_robust(index)[1]
    except ParameterError:
        raise ParameterError(
            f"{what} index {index!r} is unknown; allowed: {', '.join(INDEX_UNITS)} (on a "
            "half car also the vehicle indices, e.g. handling_rms_worst, and prefixed ones, "
            "e.g. front.stroke_rms_m, driver.comfort_weighted_rms_m_s2; with "
            "[problem.uncertain] parameters an index with " + ", ".join(
                "_" + s for s in PROBLEM_STATISTICS) + ")"
        ) from None
    if statistic == "quantile":
        refuse_quantile(index, f"{what} index")


def available_indices(vehicle: Any, suspension: Any) -> tuple[str, ...]:
    """The flat index names a problem on ``vehicle`` with ``suspension`` can use.

    Quarter car: the corner indices (:data:`INDEX_UNITS`, electrical ones only with a
    transducer). Half car: per corner ``front.<index>`` (without ``comfort_weighted_rms_m_s2``,
    which the half car reports at the CG and at the points), the vehicle indices and per named
    point ``driver.<index>``; all from the registry.
    """
    if isinstance(vehicle, QuarterCar):
        electrical = isinstance(suspension, Transducer)
        return tuple(s.name for s in specs("corner") if electrical or not s.electrical)
    out: list[str] = []
    any_electrical = False
    for corner in vehicle.corner_names:
        element = suspension[corner] if isinstance(suspension, Mapping) else suspension
        electrical = isinstance(element, Transducer)
        any_electrical |= electrical
        out += [f"{corner}.{s.name}" for s in specs("corner")
                if (electrical or not s.electrical) and s.name != "comfort_weighted_rms_m_s2"]
    full = isinstance(vehicle, FullCar)
    rotational = ("roll_accel_rms_rad_s2", "pitch_weighted_rms_rad_s2",
                  "roll_weighted_rms_rad_s2", "vibration_total_value_m_s2")
    out += [s.name for s in specs("vehicle") if (any_electrical or not s.electrical)
            and (full or s.name not in rotational)]
    for point, _ in vehicle.points:
        out += [f"{point}.{s.name}" for s in specs("point") if full or s.name not in rotational]
    return tuple(out)


def axle_aliases(vehicle: Any) -> dict[str, tuple[str, ...]]:
    """Prefixes that stand for several corners: on a full car ``front`` and ``rear`` for both
    sides of an axle (left = right by symmetry); none on other vehicles."""
    if isinstance(vehicle, FullCar):
        return {axle: tuple(c for c in vehicle.corner_names if c.startswith(axle + "_"))
                for axle in ("front", "rear")}
    return {}


def corner_maximum_of(index: str) -> str | None:
    """The corner index of which ``index`` is the maximum over the corners
    (``handling_rms_worst`` -> ``handling_rms``), from the registry's ``aggregate``; else None.

    The NLP replaces such a maximum by an epigraph variable (smooth), which is valid only when
    the index is minimised or bounded above.
    """
    if split_robust(index)[1] is not None:  # a statistic over scenarios (INDEX_worst ...)
        return None
    spec = index_spec(index)
    if spec.scope == "vehicle" and spec.aggregate is not None and spec.aggregate[0] == "max":
        return spec.aggregate[1]
    return None


@dataclass(frozen=True, kw_only=True)
class DesignProblem:
    """A multi-objective design problem at one operating condition.

    Parameters
    ----------
    vehicle : QuarterCar or HalfCar
    suspension : Transducer or ViscousDamper, or a mapping corner -> element
        Base design; the design variables replace some of its parameters (a transducer's
        ``R_e`` may be unset when ``R_e`` is a variable). A half car takes one element for
        both axles or ``{"front": ..., "rear": ...}``.
    road : Road
    speed : float
        Vehicle speed [m/s].
    variables : tuple of Variable
        Unprefixed names on the quarter car (``R_e``), per axle on the half car
        (``front.R_e``, ``rear.k2``), as in :func:`regenopt.model.model_parameters`.
    objectives : tuple of Objective
        Two or three objectives (one is allowed for single-objective use); flat index names
        (``driver.comfort_weighted_rms_m_s2``, ``handling_rms_worst``, ``front.stroke_rms_m``).
    constraints : tuple of Constraint, optional
    weighting : {"iso2631", "zuo-nayfeh"}, optional
        Comfort weighting of the model (default ``"iso2631"``).
    name : str, optional
    uncertain : tuple of regenopt.uncertainty.Uncertain, optional
        Uncertain parameters (quarter car only): model parameters that are not design
        variables (``k1`` [N/m], ``m2`` [kg] ...) or ``road`` (scenarios of ISO 8608 classes).
        Objectives and constraints may then name ``INDEX_mean``, ``INDEX_std`` and
        ``INDEX_worst`` over the scenarios (:meth:`scenarios`).
    uncertain_samples : int, optional
        Draws of the ``normal`` and ``uniform`` parameters (default 8); scenario lists are
        taken exactly.
    uncertain_seed : int, optional
        Seed of the draws (``numpy.random.default_rng``), default 0.

    Raises
    ------
    ParameterError
        For an unknown, repeated or inapplicable variable or index, empty or infeasible bounds,
        or a base design that cannot be completed.
    """

    vehicle: QuarterCar | HalfCar | FullCar
    suspension: Any
    road: Road
    speed: float
    variables: tuple[Variable, ...]
    objectives: tuple[Objective, ...]
    constraints: tuple[Constraint, ...] = ()
    weighting: str = "iso2631"
    name: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)
    uncertain: tuple[Uncertain, ...] = ()
    uncertain_samples: int = 8
    uncertain_seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "variables", tuple(self.variables))
        object.__setattr__(self, "objectives", tuple(self.objectives))
        object.__setattr__(self, "constraints", tuple(self.constraints))
        object.__setattr__(self, "speed", check_number(
            "speed", self.speed, unit="m/s", description="vehicle speed", positive=True))
        if self.weighting not in WEIGHTINGS:
            raise ParameterError(
                f"weighting must be one of {', '.join(WEIGHTINGS)}; got {self.weighting!r}"
            )
        if not isinstance(self.vehicle, (QuarterCar, HalfCar, FullCar)):
            raise ParameterError("vehicle must be a QuarterCar, a HalfCar or a FullCar; got "
                                 f"{type(self.vehicle).__name__}")
        if isinstance(self.suspension, Mapping):
            if self.is_quarter_car:
                raise ParameterError("a suspension per corner (front, rear) needs a half car; "
                                     "this is a quarter car: give one suspension")
            given = dict(self.suspension)
            for axle, sides in axle_aliases(self.vehicle).items():
                if axle in given:   # an axle's element on both of its sides
                    element = given.pop(axle)
                    for side in sides:
                        if side in given:
                            raise ParameterError(f"suspension per corner: {axle!r} and "
                                                 f"{side!r} both give corner {side}")
                        given[side] = element
            keys = sorted(given)
            if keys != sorted(self.corners):
                raise ParameterError(f"suspension per corner: give exactly the corners "
                                     f"{', '.join(self.corners)}"
                                     + (" (or front and rear for both sides)"
                                        if axle_aliases(self.vehicle) else "")
                                     + f"; got {', '.join(sorted(self.suspension))}")
            object.__setattr__(self, "suspension", given)
        for corner in self.corners:
            element = self.suspension_of(corner)
            if not isinstance(element, (Transducer, ViscousDamper)):
                where = f" at corner {corner!r}" if corner else ""
                raise ParameterError(f"suspension{where} must be a Transducer or a "
                                     f"ViscousDamper; got {type(element).__name__}")
        if not self.variables:
            raise ParameterError("a design problem needs at least one design variable")
        if not 1 <= len(self.objectives) <= 3:
            raise ParameterError(
                f"a design problem needs 1 to 3 objectives; got {len(self.objectives)}"
            )
        names = [v.name for v in self.variables]
        for n in names:
            if names.count(n) > 1:
                raise ParameterError(f"design variable {n!r} is given more than once")
        aliases = axle_aliases(self.vehicle)
        for v in self.variables:
            if v.corner not in self.corners and v.corner not in aliases:
                allowed = ", ".join(f"{c}.{v.local}" for c in tuple(aliases) + self.corners
                                    if c) or v.local
                what = "a quarter car has no corner prefix" if self.is_quarter_car else \
                    f"the {self.vehicle.topology().kind.replace('-', ' ')}'s corners are " \
                    f"{', '.join(self.corners)}"
                raise ParameterError(f"design variable {v.name!r}: {what}; allowed: {allowed}")
        for corner in self.corners:
            local = [v.local for v in self.variables if corner in self.targets(v)]
            for name in set(local):
                if local.count(name) > 1:
                    both = [v.name for v in self.variables
                            if v.local == name and corner in self.targets(v)]
                    raise ParameterError(f"design variables {both[0]!r} and {both[1]!r} both "
                                         f"set {name} at corner {corner!r}; give one")
        for corner in self.corners:
            self._check_corner_variables(corner)
        indices = [o.index for o in self.objectives]
        for i in indices:
            if indices.count(i) > 1:
                raise ParameterError(f"objective {i!r} is given more than once")
        available = available_indices(self.vehicle, self.suspension)
        for kind, item in [("objective", o) for o in self.objectives] + [
                ("constraint", c) for c in self.constraints]:
            base = item.base_index
            if self.is_quarter_car:
                if not isinstance(self.suspension, Transducer) and \
                        base in ELECTRICAL_INDICES:
                    raise ParameterError(
                        f"index {item.index!r} needs a transducer; the suspension is a "
                        "passive damper")
                if base not in available:
                    raise ParameterError(
                        f"{kind} index {item.index!r} is not an index of a quarter car; "
                        f"allowed: {', '.join(available)}")
            elif base not in available:
                raise ParameterError(
                    f"{kind} index {item.index!r} is not an index of this half car; allowed: "
                    f"{', '.join(available)}")
            if corner_maximum_of(base) is not None:
                bad = (kind == "objective" and item.sense == "max") or (
                    kind == "constraint" and item.lower is not None) or (
                    kind == "constraint" and item.factor < 0)
                if bad:
                    raise ParameterError(
                        f"{kind} index {item.index!r} is a maximum over the corners: it can "
                        "only be minimised or bounded above (positive factor, 'upper')")
        self._check_robust(available)
        given = [o.index for o in self.objectives if o.reference is not None]
        missing = [o.index for o in self.objectives if o.reference is None]
        if given and missing:
            raise ParameterError(
                f"objective {missing[0]!r} has no hypervolume 'reference' but "
                f"{', '.join(repr(i) for i in given)} {'has' if len(given) == 1 else 'have'} "
                "one: the reference is one point "
                "(a value of every objective, worse than every front point, in the index's "
                "unit); give 'reference' for every objective, or for none (no hypervolume)")

    def _check_robust(self, available: tuple[str, ...]) -> None:
        """The uncertain parameters, the scenarios and the robust objectives and limits."""
        object.__setattr__(self, "uncertain", tuple(self.uncertain))
        robust = bool(self.uncertain)
        items = [("objective", o) for o in self.objectives] + [
            ("constraint", c) for c in self.constraints]
        for kind, item in items:
            robust_output("problem", item.index, available, robust, "q", kind,
                          table_name="problem", statistics=PROBLEM_STATISTICS)
        if not robust:
            return
        if not self.is_quarter_car:
            raise ParameterError(
                "uncertain parameters need a model without an input delay (the quarter car); "
                f"on this {self.vehicle.topology().kind.replace('-', ' ')} the rear wheels see "
                "the front road (a + b)/V later")
        for key, low in (("uncertain_samples", 1), ("uncertain_seed", 0)):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ParameterError(f"{key} must be an integer >= {low}; got {value!r}")
        allowed = uncertain_parameter_names(self.structure()) + ["road"]
        design = [model_name(v.name) for v in self.variables]
        seen: list[str] = []
        for u in self.uncertain:
            if not isinstance(u, Uncertain):
                raise ParameterError("uncertain parameters must be regenopt.uncertainty."
                                     f"Uncertain objects; got {type(u).__name__}")
            if u.name not in allowed:
                raise ParameterError(f"unknown uncertain parameter {u.name!r}; allowed: "
                                     f"{', '.join(allowed)}")
            if model_name(u.name) in design:
                raise ParameterError(f"{u.name!r} is a design variable and uncertain; give one")
            if model_name(u.name) in seen:
                raise ParameterError(f"uncertain parameter {u.name!r} is given twice")
            seen.append(model_name(u.name))
        scenarios = self.scenarios()
        if len(scenarios) > MAX_SCENARIOS:
            raise ParameterError(
                f"the uncertain parameters give {len(scenarios)} scenarios; at most "
                f"{MAX_SCENARIOS} (each is a copy of the model in the NLP): lower "
                "uncertain_samples or shorten the scenario lists")
        for u in self.uncertain:
            if u.name != "road":
                check_values(f"uncertain parameter {u.name!r} ({u.distribution}, seed "
                             f"{self.uncertain_seed})", u.name,
                             np.array([s.values[u.name] for s in scenarios], dtype=float))
        for kind, item in items:
            if item.statistic != "worst":
                continue
            maximum = worst_is_maximum(item.base_index)
            extreme = "maximum" if maximum else "minimum"
            if kind == "objective" and (item.sense == "min") != maximum:
                raise ParameterError(
                    f"objective {item.index!r}: the worst case of {item.base_index} is its "
                    f"{extreme} over the scenarios, which can only be "
                    f"{'minimised' if maximum else 'maximised'}; got sense {item.sense!r}")
            if kind == "constraint":
                side = "upper" if maximum else "lower"
                other = "lower" if maximum else "upper"
                if getattr(item, other) is not None or item.factor < 0:
                    raise ParameterError(
                        f"constraint {item.index!r}: the worst case of {item.base_index} is "
                        f"its {extreme} over the scenarios; it can only be bounded by "
                        f"'{side}' (with a positive factor)")

    @property
    def robust_indices(self) -> tuple[str, ...]:
        """The indices of the robust objectives and constraints, each once (``stroke_rms_m``
        of ``stroke_rms_m_worst``), whose per-scenario values the results report."""
        items = list(self.objectives) + list(self.constraints)
        return tuple(dict.fromkeys(i.base_index for i in items if i.statistic is not None))

    def scenarios(self) -> tuple[Scenario, ...]:
        """The scenarios of the uncertain parameters (empty without any), see
        :func:`regenopt.uncertainty.scenario_set`."""
        if not self.uncertain:
            return ()
        return scenario_set(self.uncertain, self.uncertain_samples, self.uncertain_seed)

    def scenario_values(self, scenario: Scenario) -> dict[str, float]:
        """The model parameters ``scenario`` changes, by model name (``M`` of a ``lead``, the
        road intensity ``q`` of a road class at the problem's speed)."""
        out = {}
        for name, value in scenario.values.items():
            if name == "road":
                out["q"] = Road.iso8608_class(value, cutoff=self.road.cutoff).intensity(
                    self.speed)
            else:
                out[model_name(name)] = float(to_model(name, value))
        return out

    def scenario_inputs(self, design: Mapping[str, float], scenario: Scenario
                        ) -> tuple[Any, Any, Road]:
        """The numeric vehicle, suspension and road of ``design`` in ``scenario`` (for
        :func:`regenopt.evaluate`)."""
        vehicle, suspension, road = self.vehicle_for(design), self.suspension_for(design), \
            self.road
        for name, value in scenario.values.items():
            if name == "road":
                road = Road.iso8608_class(value, cutoff=self.road.cutoff)
            elif name in vehicle.__dataclass_fields__:
                vehicle = replace(vehicle, **{name: float(value)})
            else:
                suspension = replace(suspension, **{model_name(name): float(to_model(name,
                                                                                     value))})
        return vehicle, suspension, road

    def targets(self, variable: Variable) -> tuple[str, ...]:
        """The corners a variable sets: its own corner, or both sides of an axle on a full
        car (``front.R_e``)."""
        return axle_aliases(self.vehicle).get(variable.corner, (variable.corner,))

    def _check_corner_variables(self, corner: str) -> None:
        susp = self.suspension_of(corner)
        prefix = f"{corner}." if corner else ""
        local = [v.local for v in self.variables if corner in self.targets(v)]
        if "lead" in local and "M" in local:
            raise ParameterError(f"design variables '{prefix}lead' and '{prefix}M' exclude each "
                                 "other (M = 2 pi/lead); give one")
        is_transducer = isinstance(susp, Transducer)
        where = f" at corner {corner!r}" if corner else ""
        for name in local:
            if name in _TRANSDUCER_ONLY and not is_transducer:
                raise ParameterError(
                    f"design variable {prefix + name!r} needs a transducer; the suspension"
                    f"{where} is a passive damper")
            if name == "c" and is_transducer:
                raise ParameterError(f"design variable {prefix + 'c'!r} is the passive "
                                     f"damper's coefficient; with a transducer use "
                                     f"{prefix + 'c_0'!r}")
        if is_transducer and susp.L == 0 and "L" in local:
            raise ParameterError(f"design variable {prefix + 'L'!r} needs a base transducer "
                                 "with L > 0")
        if is_transducer and susp.J == 0 and "J" in local:
            raise ParameterError(f"design variable {prefix + 'J'!r} needs a base transducer "
                                 "with J > 0")
        if is_transducer and susp.R_e is None and "R_e" not in local:
            raise ParameterError(f"the transducer's load resistance R_e{where} is not set and "
                                 f"{prefix}R_e is not a design variable")

    # ---- derived quantities --------------------------------------------------------------
    @property
    def is_quarter_car(self) -> bool:
        return isinstance(self.vehicle, QuarterCar)

    @property
    def corners(self) -> tuple[str, ...]:
        """Corner names: ``("",)`` for the quarter car, ``("front", "rear")`` for the half car,
        ``front_left`` ... for the full car."""
        return ("",) if self.is_quarter_car else tuple(self.vehicle.corner_names)

    def suspension_of(self, corner: str) -> Any:
        """The base element of ``corner``."""
        if isinstance(self.suspension, Mapping):
            return self.suspension[corner]
        return self.suspension

    @property
    def variable_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables)

    @property
    def objective_indices(self) -> tuple[str, ...]:
        return tuple(o.index for o in self.objectives)

    @property
    def hypervolume_reference(self) -> tuple[float, ...] | None:
        """Reference point of the hypervolume in the objectives' own units, or None."""
        if self.objectives[0].reference is None:
            return None
        return tuple(float(o.reference) for o in self.objectives)  # type: ignore[arg-type]

    def _completed_suspension(self, load: Mapping[str, float]) -> Any:
        """The base suspension with an unset R_e replaced by ``load[corner]``."""
        out = {}
        for corner in self.corners:
            susp = self.suspension_of(corner)
            if isinstance(susp, Transducer) and susp.R_e is None:
                susp = susp.with_load(load[corner])
            out[corner] = susp
        if self.is_quarter_car:
            return out[""]
        if not isinstance(self.suspension, Mapping) and len(set(out.values())) == 1:
            return out[self.corners[0]]
        return out

    def _variable(self, name: str) -> Variable:
        return self.variables[self.variable_names.index(name)]

    def base_values(self) -> dict[str, float]:
        """Model parameter values of the base design (R_e at its box middle when unset)."""
        load = {}
        for v in self.variables:
            if v.local == "R_e":
                for corner in self.targets(v):
                    load[corner] = v.from_unit(0.5)
        susp = self._completed_suspension(load)
        return model_parameters(self.vehicle, susp, self.road, self.speed)

    def structure(self) -> Any:
        """The :class:`regenopt.model.ModelStructure` of this problem."""
        susp = self._completed_suspension({c: 1.0 for c in self.corners})
        return model_structure(self.vehicle, susp, self.road, self.weighting)

    @staticmethod
    def _lead_name(name: str) -> str:
        return name[: -len("lead")] + "M"

    def _model_names(self, variable: Variable) -> list[str]:
        """The model's flat names a variable sets (``M`` for ``lead``; both sides of an axle
        on a full car)."""
        local = "M" if variable.local == "lead" else variable.local
        return [f"{c}.{local}" if c else local for c in self.targets(variable)]

    def initial_design(self) -> dict[str, float]:
        """Start design: the base value of each variable when inside its bounds, else the
        middle of the box (log middle for log variables)."""
        values = self.base_values()
        out = {}
        for v in self.variables:
            first = self._model_names(v)[0]
            base = (2.0 * math.pi / values[first] if v.local == "lead" else values.get(first))
            if base is None or not v.lower <= base <= v.upper:
                base = v.from_unit(0.5)
            out[v.name] = float(base)
        return out

    def design_values(self, design: Mapping[str, Any]) -> dict[str, Any]:
        """The model's parameter dictionary with ``design`` substituted (floats or symbols)."""
        return self._substituted(self.base_values(), design)

    def _substituted(self, base: Mapping[str, Any], design: Mapping[str, Any]
                     ) -> dict[str, Any]:
        """``base`` (model parameter values) with ``design`` substituted."""
        values: dict[str, Any] = dict(base)
        for name, value in design.items():
            var = self._variable(name)
            for target in self._model_names(var):
                values[target] = 2.0 * math.pi / value if var.local == "lead" else value
        return values

    def suspension_for(self, design: Mapping[str, float]) -> Any:
        """The numeric suspension of ``design`` (for :func:`regenopt.evaluate`): one element
        on the quarter car, ``{"front": ..., "rear": ...}`` on the half car."""
        out = {}
        for corner in self.corners:
            changes = {}
            for name, value in design.items():
                var = self._variable(name)
                if corner not in self.targets(var) or var.local == "k2":
                    continue
                if var.local == "lead":
                    changes["M"] = 2.0 * math.pi / float(value)
                else:
                    changes[var.local] = float(value)
            out[corner] = replace(self.suspension_of(corner), **changes)
        return out[""] if self.is_quarter_car else out

    def vehicle_for(self, design: Mapping[str, float]) -> QuarterCar | HalfCar | FullCar:
        """The numeric vehicle of ``design`` (k2 replaced when it is a variable)."""
        if self.is_quarter_car:
            if "k2" in design:
                return replace(self.vehicle, k2=float(design["k2"]))
            return self.vehicle
        vehicle = self.vehicle
        for name, value in design.items():
            var = self._variable(name)
            if var.local != "k2":
                continue
            for corner in self.targets(var):
                vehicle = replace(vehicle, **{corner: replace(vehicle.corner(corner),
                                                              k2=float(value))})
        return vehicle

    def evaluate_design(self, design: Mapping[str, float]) -> dict[str, float | None]:
        """Every index of ``design`` through the numeric path (:func:`regenopt.h2.evaluate`),
        under the flat names (``front.stroke_rms_m``; the quarter car's unprefixed keys)."""
        from ..h2 import evaluate

        perf = evaluate(self.vehicle_for(design), self.suspension_for(design), self.road,
                        self.speed, weighting=self.weighting)
        values = perf.indices() if self.is_quarter_car else perf.flat()
        if not self.uncertain:
            return values
        # a robust problem: per scenario its robust indices (scenario1.stroke_rms_m ...) and
        # the statistics over the scenarios (stroke_rms_m_worst ...)
        scenarios = self.scenarios()
        per: dict[str, list[float]] = {k: [] for k in self.robust_indices}
        for scenario in scenarios:
            vehicle, suspension, road = self.scenario_inputs(design, scenario)
            indices = evaluate(vehicle, suspension, road, self.speed,
                               weighting=self.weighting).indices()
            for k in per:
                values[f"{scenario.label}.{k}"] = indices[k]
                per[k].append(indices[k])
        weights = [s.weight for s in scenarios]
        for item in list(self.objectives) + list(self.constraints):
            if item.statistic is not None:
                values[item.index] = robust_value(item.statistic, per[item.base_index],
                                                  weights,
                                                  maximum=worst_is_maximum(item.base_index))
        return values

    #: Fewest designs :meth:`evaluate_designs` evaluates as one batch (measured: a replayed
    #: batch of the quarter car costs about 2 ms whatever its size up to thousands of
    #: designs, :meth:`evaluate_design` about 1.2 ms per design).
    BATCH_MIN_DESIGNS = 4

    def batch_evaluator(self) -> Any | None:
        """The batch evaluator of this problem's designs (the quarter car without uncertain
        parameters; :func:`regenopt.batch.cached_evaluator`, replayed, its graph cached on
        disk), or None where :meth:`evaluate_designs` goes design by design (other vehicles,
        robust problems, or a structure the batch does not take)."""
        from ..batch import cached_evaluator
        from ..errors import ModelError

        if not self.is_quarter_car or self.uncertain:
            return None
        varying = [name for v in self.variables for name in self._model_names(v)]
        try:
            batch = cached_evaluator(self.structure(), self.base_values(), varying)
        except (ModelError, ParameterError):
            return None
        # the quarter car's indices are those of Performance.indices() (INDEX_UNITS)
        return batch if set(batch.index_names) <= set(INDEX_UNITS) else None

    def evaluate_designs(self, designs: Sequence[Mapping[str, float]], *,
                         batch: Any = None
                         ) -> list[dict[str, float | None] | Exception]:
        """:meth:`evaluate_design` of many designs: every index of each design, or the
        :class:`~regenopt.errors.ModelError` that path raises for it.

        Parameters
        ----------
        designs : sequence of mapping
            Designs {variable: value [SI]}.
        batch : BatchEvaluator or False, optional
            From :meth:`batch_evaluator` (fetched here when not given; False: design by
            design).

        Returns
        -------
        list of dict or ModelError
            One entry per design, in order.

        Notes
        -----
        With a batch evaluator and at least :attr:`BATCH_MIN_DESIGNS` designs, all designs
        are evaluated at once (:class:`regenopt.batch.BatchEvaluator`: the exact stationary
        covariance by block elimination from the same model builder, the same index
        formulas; equal to :func:`regenopt.h2.evaluate` to about 1e-10 relative, tested). A
        design the batch finds unstable, too stiff or with a non-finite index, and every
        design when the batch refuses the whole call, is evaluated by :meth:`evaluate_design`
        itself, so its values or its error are those of the reference path.
        """
        from ..errors import ModelError

        def one(design: Mapping[str, float]) -> dict[str, float | None] | Exception:
            try:
                return self.evaluate_design(design)
            except ModelError as exc:
                return exc

        designs = list(designs)
        if len(designs) >= self.BATCH_MIN_DESIGNS and batch is None:
            batch = self.batch_evaluator()
        if batch is None or batch is False or len(designs) < self.BATCH_MIN_DESIGNS:
            return [one(d) for d in designs]
        base = self.base_values()
        values = [self._substituted(base, d) for d in designs]
        try:
            result = batch({k: np.array([v[k] for v in values]) for k in batch.varying})
        except (ModelError, ParameterError):
            return [one(d) for d in designs]
        table = np.vstack([result.indices[k] for k in batch.index_names])
        good = result.stable & ~result.too_stiff & np.all(np.isfinite(table), axis=0)
        out: list[dict[str, float | None] | Exception] = []
        for j, design in enumerate(designs):
            if good[j]:
                got = dict(zip(batch.index_names, table[:, j].tolist()))
                # the keys of evaluate_design (Performance.indices), None where not applicable
                out.append({k: got.get(k) for k in INDEX_UNITS})
            else:
                out.append(one(design))
        return out

    def index_units(self) -> dict[str, str]:
        """Unit of every index this problem's vehicle reports, by flat name (registry); a
        robust problem adds its robust objectives and constraints and, per scenario, their
        indices (``scenario1.stroke_rms_m``)."""
        units = {k: index_spec(k).unit for k in available_indices(self.vehicle,
                                                                  self.suspension)}
        if self.uncertain:
            for item in list(self.objectives) + list(self.constraints):
                if item.statistic is not None:
                    units[item.index] = item.unit
            for scenario in self.scenarios():
                for k in self.robust_indices:
                    units[f"{scenario.label}.{k}"] = index_spec(k).unit
        return units

    def describe(self) -> dict[str, Any]:
        """Plain description for result files (JSON-ready)."""
        def element(susp: Any) -> dict[str, Any]:
            if isinstance(susp, Transducer):
                return {"type": "transducer", **asdict(susp), "lead": susp.lead,
                        "inertance": susp.inertance}
            return {"type": "viscous_damper", **asdict(susp)}

        if self.is_quarter_car:
            suspension: Any = element(self.suspension)
            vehicle: dict[str, Any] = {
                "name": self.vehicle.name, "m1": self.vehicle.m1, "m2": self.vehicle.m2,
                "k1": self.vehicle.k1, "k2": self.vehicle.k2, "c1": self.vehicle.c1}
        else:
            suspension = {c: element(self.suspension_of(c)) for c in self.corners}
            car = self.vehicle
            vehicle = {"name": car.name, "model": car.topology().kind, "m_body": car.m_body,
                       "I_pitch": car.I_pitch, "a": car.a, "b": car.b,
                       **{c: asdict(car.corner(c)) for c in self.corners},
                       "points": {k: (list(x) if isinstance(x, tuple) else x)
                                  for k, x in car.points}}
            if isinstance(car, FullCar):
                vehicle.update({k: getattr(car, k) for k in (
                    "I_roll", "track_front", "track_rear", "k_arb_front", "k_arb_rear",
                    "road_tracks")})
        return {
            "name": self.name,
            "vehicle": vehicle,
            "suspension": suspension,
            "road": self.road.describe(),
            "road_intensity_q": self.road.intensity(self.speed),
            "speed_m_s": self.speed,
            "weighting": self.weighting,
            "variables": [{"name": v.name, "lower": v.lower, "upper": v.upper, "log": v.log,
                           "unit": v.unit} for v in self.variables],
            "objectives": [{"index": o.index, "sense": o.sense, "unit": o.unit,
                            "reference": o.reference} for o in self.objectives],
            "constraints": [{"index": c.index, "factor": c.factor, "lower": c.lower,
                             "upper": c.upper, "unit": c.unit,
                             "text": c.describe()} for c in self.constraints],
            "hypervolume_reference": self.hypervolume_reference,
            "index_units": self.index_units(),
            **({} if not self.uncertain else {
                "uncertain": [u.describe() for u in self.uncertain],
                "uncertain_samples": self.uncertain_samples,
                "uncertain_seed": self.uncertain_seed,
                "scenarios": [s.describe() for s in self.scenarios()]}),
        }


# ---- presets ------------------------------------------------------------------------------

def _zuo2013_regen() -> DesignProblem:
    return DesignProblem(
        name="zuo2013-regen",
        vehicle=get_vehicle("zuo2013-midsize"),
        suspension=get_transducer("ref-ballscrew"),
        road=Road.iso8608_class("C"),
        speed=mph(60.0),
        weighting="iso2631",
        variables=(
            Variable(name="R_e", lower=0.1, upper=100.0, log=True),
            Variable(name="lead", lower=0.005, upper=0.020),
            Variable(name="k2", lower=10e3, upper=40e3),
        ),
        objectives=(
            Objective(index="comfort_weighted_rms_m_s2", sense="min", reference=2.0),
            Objective(index="handling_rms", sense="min", reference=0.5),
            Objective(index="power_electrical_W", sense="max", reference=0.0),
        ),
        constraints=(Constraint(index="stroke_rms_m", factor=3.0, upper=0.08),),
    )


def _axle_regen(name: str, vehicle: str, stroke_at: tuple[str, str]) -> DesignProblem:
    """The per-axle reference problem on a multi-corner vehicle: front/rear R_e (log) and
    k2, driver's comfort, worst handling and total power, 3 stroke_rms <= 0.08 m at
    ``stroke_at``."""
    return DesignProblem(
        name=name,
        vehicle=get_vehicle(vehicle),
        suspension=get_transducer("ref-ballscrew"),
        road=Road.iso8608_class("C"),
        speed=mph(60.0),
        weighting="iso2631",
        variables=tuple(
            Variable(name=f"{axle}.{var}", lower=lo, upper=hi, log=log)
            for axle in ("front", "rear")
            for var, lo, hi, log in (("R_e", 0.1, 100.0, True), ("k2", 10e3, 40e3, False))),
        objectives=(
            Objective(index="driver.comfort_weighted_rms_m_s2", sense="min", reference=2.0),
            Objective(index="handling_rms_worst", sense="min", reference=0.5),
            Objective(index="power_electrical_W", sense="max", reference=0.0),
        ),
        constraints=tuple(Constraint(index=f"{corner}.stroke_rms_m", factor=3.0, upper=0.08)
                          for corner in stroke_at),
    )


def _zuo2013_half_regen() -> DesignProblem:
    return _axle_regen("zuo2013-half-regen", "zuo2013-half-car", ("front", "rear"))


def _zuo2013_full_regen() -> DesignProblem:
    return _axle_regen("zuo2013-full-regen", "zuo2013-full-car", ("front_left", "rear_left"))


#: Problem presets by name. ``zuo2013-regen``: the reference problem of issue 4 — the seed's
#: mid-size car on an ISO 8608 class C road (geometric mean) at 60 mph with the
#: ``ref-ballscrew`` transducer; variables R_e in [0.1, 100] Ohm (log), lead in [5, 20] mm,
#: k2 in [10, 40] kN/m; minimise the ISO 2631-1 Wk weighted RMS body acceleration and the RMS
#: dynamic/static tyre load, maximise the electrical power at the load; 3 stroke_rms <= 0.08 m;
#: hypervolume reference (2.0 m/s^2, 0.5, 0 W).
#: ``zuo2013-half-regen``: the half car ``zuo2013-half-car`` on the same road at the same
#: speed (the rear wheel sees the front road (a + b)/V later, exactly) with ``ref-ballscrew``
#: transducers at both axles; variables front/rear R_e in [0.1, 100] Ohm (log) and front/rear
#: k2 in [10, 40] kN/m; minimise the Wk-weighted RMS acceleration at the driver's seat and the
#: worst axle's RMS dynamic/static tyre load, maximise the total electrical power; 3
#: stroke_rms <= 0.08 m at each axle; hypervolume reference (2.0 m/s^2, 0.5, 0 W).
#: ``zuo2013-full-regen``: the full car ``zuo2013-full-car`` (isotropic left/right tracks) with
#: the same variables per axle (left = right by symmetry: ``front.R_e`` sets both front
#: corners), objectives (the four-corner total power) and stroke limits (one side per axle:
#: the sides are equal by symmetry of the car and of the road statistics).
PROBLEM_PRESETS: dict[str, Any] = {"zuo2013-regen": _zuo2013_regen,
                                   "zuo2013-half-regen": _zuo2013_half_regen,
                                   "zuo2013-full-regen": _zuo2013_full_regen}


def get_problem(name_or_path: str | Path) -> DesignProblem:
    """A problem preset by name, or a problem loaded from a ``.toml`` file."""
    text = str(name_or_path)
    if text.endswith(".toml"):
        return load_problem(text)
    if text not in PROBLEM_PRESETS:
        raise ParameterError(
            f"problem preset {text!r} is unknown; allowed: {', '.join(PROBLEM_PRESETS)} "
            "(or a path to a .toml file)")
    return PROBLEM_PRESETS[text]()


_PROBLEM_KEYS = ("name", "vehicle", "transducer", "damping", "front", "rear", "front_left",
                 "front_right", "rear_left", "rear_right", "road_class",
                 "gd", "zuo2013_gr", "road_cutoff", "speed", "speed_mph", "speed_kmh",
                 "weighting", "uncertain", "uncertain_samples", "uncertain_seed")


def _suspension_from(table: Mapping[str, Any], where: str) -> Any:
    """The element of a table with exactly one of ``transducer`` / ``damping``."""
    kind = _one_of(table, ("transducer", "damping"), "the suspension", where)
    if kind == "damping":
        return ViscousDamper(c=table["damping"])
    spec = table["transducer"]
    if isinstance(spec, dict):
        spec = dict(spec)
        lead = spec.pop("lead", None)
        return (Transducer.from_lead(lead=lead, **spec) if lead is not None
                else Transducer(**spec))
    return get_transducer(spec)


def _vehicle_from(spec: Any, where: str) -> Any:
    """A vehicle from a preset name, a file, or an inline table (``model = "half-car"``
    with ``front`` and ``rear`` sub-tables)."""
    if not isinstance(spec, dict):
        return get_vehicle(spec)
    spec = dict(spec)
    model = spec.pop("model", "quarter-car")
    if model == "quarter-car":
        return QuarterCar(**spec)
    if model != "half-car":
        hint = (" (a full car: give a preset name or a vehicle file, vehicle = "
                "\"zuo2013-full-car\")" if model == "full-car" else "")
        raise ParameterError(f"{where}: an inline vehicle table's model must be 'quarter-car' "
                             f"or 'half-car'; got {model!r}{hint}")
    for corner in HalfCar.corner_names:
        if not isinstance(spec.get(corner), dict):
            raise ParameterError(f"{where}: a half-car vehicle table needs a "
                                 f"[problem.vehicle.{corner}] table with m1, k1, k2; got "
                                 f"{spec.get(corner)!r}")
        spec[corner] = Corner(**spec[corner])
    return HalfCar(**spec)


def _one_of(table: Mapping[str, Any], keys: tuple[str, ...], what: str, where: str) -> str:
    given = [k for k in keys if k in table]
    if len(given) != 1:
        raise ParameterError(f"{where}: give exactly one of {', '.join(keys)} ({what}); "
                             f"got {', '.join(given) or 'none'}")
    return given[0]


def _entries(data: Mapping[str, Any], key: str, allowed: tuple[str, ...], where: str
             ) -> list[dict[str, Any]]:
    items = data.get(key, [])
    if not isinstance(items, list):
        raise ParameterError(f"{where}: [[{key}]] must be an array of tables")
    for item in items:
        for k in item:
            if k not in allowed:
                raise ParameterError(f"{where}: unknown key {k!r} in [[{key}]]; allowed: "
                                     f"{', '.join(allowed)}")
    return [dict(i) for i in items]


def _plain_type_error(exc: TypeError) -> str:
    """A constructor's TypeError in the words of a TOML file (keys, not arguments)."""
    import re

    text = str(exc)
    m = re.search(r"(\w+)(?:\.__init__)?\(\) got an unexpected keyword argument '(\w+)'", text)
    if m:
        return f"unknown key {m.group(2)!r} in a {m.group(1)} table"
    m = re.search(r"(\w+)(?:\.__init__)?\(\) missing \d+ required keyword-only arguments?: (.+)$",
                  text)
    if m:
        return f"missing key(s) {m.group(2)} in a {m.group(1)} table"
    m = re.search(r"got multiple values for keyword argument '(\w+)'", text)
    if m:
        return f"key {m.group(1)!r} given twice (e.g. both M and lead)"
    return f"malformed problem table ({text})"


def _uncertain_tables(tables: Mapping[str, Any], vehicle: Any, suspension: Any, road: Road,
                      speed: float, weighting: str, where: str) -> tuple[Uncertain, ...]:
    """The ``[problem.uncertain.NAME]`` tables (the sweep's reader,
    :func:`regenopt.uncertainty.parse_uncertain`), with the nominal values of the base
    design."""
    if not tables:
        return ()

    def done(e: Any) -> Any:
        return e.with_load(1.0) if isinstance(e, Transducer) and e.R_e is None else e

    completed = ({c: done(e) for c, e in suspension.items()} if isinstance(suspension, Mapping)
                 else done(suspension))
    allowed = uncertain_parameter_names(model_structure(vehicle, completed, road, weighting))
    base = model_parameters(vehicle, completed, road, speed)
    out = []
    for name, table in tables.items():
        if name != "road" and name not in allowed:
            raise ParameterError(f"{where}: unknown uncertain parameter {name!r}; allowed: "
                                 f"{', '.join(allowed + ['road'])}")
        nominal = (None if name == "road" else
                   float(to_model(name, base[model_name(name)])))
        out.append(parse_uncertain(where, name, table, nominal, table_name="problem"))
    return tuple(out)


def load_problem(path: str | Path) -> DesignProblem:
    """Load a :class:`DesignProblem` from a TOML file (see the module notes for the format).

    Raises
    ------
    ParameterError
        For a missing file, invalid TOML, unknown tables or keys, and every check of
        :class:`DesignProblem`; the message starts with the file name.
    """
    where = f"problem file {str(path)!r}"
    try:
        with Path(path).open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError(f"{where} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where} is not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise not_utf8(where, exc) from None
    for key in data:
        if key not in ("problem", "variables", "objectives", "constraints"):
            raise ParameterError(f"{where}: unknown table {key!r}; allowed: problem, "
                                 "variables, objectives, constraints")
    head = data.get("problem")
    if not isinstance(head, dict):
        raise ParameterError(f"{where} has no [problem] table")
    for key in head:
        if key not in _PROBLEM_KEYS:
            raise ParameterError(f"{where}: unknown key {key!r} in [problem]; allowed: "
                                 f"{', '.join(_PROBLEM_KEYS)}")
    try:
        vehicle = _vehicle_from(head.get("vehicle", "zuo2013-midsize"), where)
        tables = HalfCar.corner_names + FullCar.corner_names
        per_corner = [k for k in tables if k in head]
        if per_corner:
            if isinstance(vehicle, QuarterCar):
                raise ParameterError(f"key {per_corner[0]!r} in [problem] (a suspension per "
                                     "axle) needs a half car; this vehicle is a quarter car: "
                                     "give transducer = ... or damping = ...")
            if isinstance(vehicle, HalfCar) and any(k in FullCar.corner_names
                                                    for k in per_corner):
                raise ParameterError(f"[problem.{per_corner[-1]}] needs a full car; this "
                                     "vehicle is a half car: use [problem.front] and "
                                     "[problem.rear]")
            shared = [k for k in ("transducer", "damping") if k in head]
            if shared or (isinstance(vehicle, HalfCar)
                          and len(per_corner) != len(HalfCar.corner_names)):
                raise ParameterError(
                    "give the suspension either for all axles (transducer or damping in "
                    "[problem]) or per axle in both [problem.front] and [problem.rear]; got "
                    f"{', '.join(shared + per_corner)}")
            suspension: Any = {}
            for corner in per_corner:
                table = head[corner]
                if not isinstance(table, dict):
                    raise ParameterError(f"[problem.{corner}] must be a table with "
                                         f"transducer or damping; got {table!r}")
                for k in table:
                    if k not in ("transducer", "damping"):
                        raise ParameterError(f"unknown key {k!r} in [problem.{corner}]; "
                                             "allowed: transducer, damping")
                suspension[corner] = _suspension_from(table, f"[problem.{corner}]")
        else:
            suspension = _suspension_from(head, where)
        cutoff = head.get("road_cutoff", 0.0)
        unc_table = head.get("uncertain", {})
        if not isinstance(unc_table, dict):
            raise ParameterError(f"{where}: [problem.uncertain] must be a table of "
                                 f"[problem.uncertain.NAME] tables; got {unc_table!r}")
        if "road" in unc_table:  # a road class mix: the nominal road is its likeliest class
            road_keys = [k for k in ("road_class", "gd", "zuo2013_gr") if k in head]
            if road_keys:
                raise ParameterError(f"{where}: an uncertain road replaces {road_keys[0]}; "
                                     "give the classes in [problem.uncertain.road] only")
            mix = parse_uncertain(where, "road", unc_table["road"], None, table_name="problem")
            road = Road.iso8608_class(mix.values[int(np.argmax(mix.weights))], cutoff=cutoff)
        else:
            rk = _one_of(head, ("road_class", "gd", "zuo2013_gr"), "the road", where)
            road = {"road_class": lambda v: Road.iso8608_class(v, cutoff=cutoff),
                    "gd": lambda v: Road.iso8608(v, cutoff=cutoff),
                    "zuo2013_gr": lambda v: Road.zuo2013(v, cutoff=cutoff)}[rk](head[rk])
        sk = _one_of(head, ("speed", "speed_mph", "speed_kmh"), "the speed", where)
        raw = check_number(sk, head[sk], unit={"speed": "m/s", "speed_mph": "mph",
                                               "speed_kmh": "km/h"}[sk], positive=True)
        speed = {"speed": raw, "speed_mph": mph(raw), "speed_kmh": kmh(raw)}[sk]
        uncertain = _uncertain_tables(unc_table, vehicle, suspension, road, speed,
                                      head.get("weighting", "iso2631"), where)
        variables = tuple(Variable(**v) for v in _entries(
            data, "variables", ("name", "lower", "upper", "log"), where))
        objectives = tuple(Objective(**o) for o in _entries(
            data, "objectives", ("index", "sense", "reference"), where))
        constraints = tuple(Constraint(**c) for c in _entries(
            data, "constraints", ("index", "upper", "lower", "factor"), where))
        for entry, needed in ((variables, "variables"), (objectives, "objectives")):
            if not entry:
                raise ParameterError(f"at least one [[{needed}]] entry is needed")
        return DesignProblem(
            name=str(head.get("name", Path(path).stem)), vehicle=vehicle,
            suspension=suspension, road=road, speed=speed, variables=variables,
            objectives=objectives, constraints=constraints,
            weighting=head.get("weighting", "iso2631"), uncertain=uncertain,
            **{k: head[k] for k in ("uncertain_samples", "uncertain_seed") if k in head},
        )
    except TypeError as exc:
        raise ParameterError(f"{where}: {_plain_type_error(exc)}") from None
    except ParameterError as exc:
        if str(exc).startswith(where):
            raise
        raise ParameterError(f"{where}: {exc}") from None
