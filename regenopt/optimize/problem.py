"""Multi-objective design problems: variables, objectives, constraints, operating condition.

A :class:`DesignProblem` names design variables picked from the model's parameters (with
bounds and optional log scaling), objectives picked from the indices of
:data:`regenopt.h2.INDEX_UNITS` (minimise or maximise), constraints on any index
(``factor * index <= upper`` and/or ``>= lower``) and one fixed operating condition (vehicle,
suspension, road, speed, comfort weighting). Everything is validated at construction.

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
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, Mapping

from ..errors import ParameterError
from ..h2 import ELECTRICAL_INDICES, INDEX_UNITS
from ..model import model_parameters, model_structure
from ..params import (
    QuarterCar,
    Transducer,
    ViscousDamper,
    check_number,
    get_transducer,
    get_vehicle,
)
from ..road import Road
from ..units import kmh, mph
from ..weighting import WEIGHTINGS

__all__ = [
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
        [rad/m], ``k2`` [N/m], ``c_0`` [N s/m] ...).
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
        if self.name not in VARIABLE_UNITS:
            raise ParameterError(
                f"unknown design variable {self.name!r}; allowed: {', '.join(VARIABLE_UNITS)}"
            )
        unit = VARIABLE_UNITS[self.name]
        lo = check_number(f"{self.name} lower bound", self.lower, unit=unit)
        hi = check_number(f"{self.name} upper bound", self.upper, unit=unit)
        if not lo < hi:
            raise ParameterError(
                f"design variable {self.name!r}: empty bounds, lower {lo!r} must be < "
                f"upper {hi!r} [{unit}]"
            )
        positive = self.log or self.name in ("lead", "M", "k2", "J", "L")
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
    def unit(self) -> str:
        """SI unit of the variable."""
        return VARIABLE_UNITS[self.name]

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


@dataclass(frozen=True, kw_only=True)
class Objective:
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
                f"objective {self.index!r} reference", self.reference,
                unit=INDEX_UNITS[self.index]))

    @property
    def unit(self) -> str:
        """Unit of the index."""
        return INDEX_UNITS[self.index]

    @property
    def sign(self) -> float:
        """+1 for a minimised objective, -1 for a maximised one (minimise sign·index)."""
        return 1.0 if self.sense == "min" else -1.0


@dataclass(frozen=True, kw_only=True)
class Constraint:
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
        unit = INDEX_UNITS[self.index]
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
    if index not in INDEX_UNITS:
        raise ParameterError(
            f"{what} index {index!r} is unknown; allowed: {', '.join(INDEX_UNITS)}"
        )


@dataclass(frozen=True, kw_only=True)
class DesignProblem:
    """A multi-objective design problem at one operating condition.

    Parameters
    ----------
    vehicle : QuarterCar
    suspension : Transducer or ViscousDamper
        Base design; the design variables replace some of its parameters (a transducer's
        ``R_e`` may be unset when ``R_e`` is a variable).
    road : Road
    speed : float
        Vehicle speed [m/s].
    variables : tuple of Variable
    objectives : tuple of Objective
        Two or three objectives (one is allowed for single-objective use).
    constraints : tuple of Constraint, optional
    weighting : {"iso2631", "zuo-nayfeh"}, optional
        Comfort weighting of the model (default ``"iso2631"``).
    name : str, optional

    Raises
    ------
    ParameterError
        For an unknown, repeated or inapplicable variable or index, empty or infeasible bounds,
        or a base design that cannot be completed.
    """

    vehicle: QuarterCar
    suspension: Transducer | ViscousDamper
    road: Road
    speed: float
    variables: tuple[Variable, ...]
    objectives: tuple[Objective, ...]
    constraints: tuple[Constraint, ...] = ()
    weighting: str = "iso2631"
    name: str = ""
    metadata: Mapping[str, Any] = field(default_factory=dict)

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
        if not isinstance(self.suspension, (Transducer, ViscousDamper)):
            raise ParameterError("suspension must be a Transducer or a ViscousDamper; got "
                                 f"{type(self.suspension).__name__}")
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
        if "lead" in names and "M" in names:
            raise ParameterError("design variables 'lead' and 'M' exclude each other "
                                 "(M = 2 pi/lead); give one")
        is_transducer = isinstance(self.suspension, Transducer)
        for v in self.variables:
            if v.name in _TRANSDUCER_ONLY and not is_transducer:
                raise ParameterError(
                    f"design variable {v.name!r} needs a transducer; the suspension is a "
                    "passive damper")
            if v.name == "c" and is_transducer:
                raise ParameterError("design variable 'c' is the passive damper's coefficient;"
                                     " with a transducer use 'c_0'")
        if is_transducer and self.suspension.L == 0 and "L" in names:
            raise ParameterError("design variable 'L' needs a base transducer with L > 0")
        if is_transducer and self.suspension.J == 0 and "J" in names:
            raise ParameterError("design variable 'J' needs a base transducer with J > 0")
        if is_transducer and self.suspension.R_e is None and "R_e" not in names:
            raise ParameterError("the transducer's load resistance R_e is not set and R_e is "
                                 "not a design variable")
        indices = [o.index for o in self.objectives]
        for i in indices:
            if indices.count(i) > 1:
                raise ParameterError(f"objective {i!r} is given more than once")
        for item in (*self.objectives, *self.constraints):
            if not is_transducer and item.index in ELECTRICAL_INDICES:
                raise ParameterError(
                    f"index {item.index!r} needs a transducer; the suspension is a passive "
                    "damper")
        if any(o.reference is not None for o in self.objectives) and not all(
                o.reference is not None for o in self.objectives):
            raise ParameterError("give a hypervolume 'reference' for every objective or none")

    # ---- derived quantities --------------------------------------------------------------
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

    def base_values(self) -> dict[str, float]:
        """Model parameter values of the base design (R_e at its box middle when unset)."""
        susp = self.suspension
        if isinstance(susp, Transducer) and susp.R_e is None:
            var = self.variables[self.variable_names.index("R_e")]
            susp = susp.with_load(var.from_unit(0.5))
        return model_parameters(self.vehicle, susp, self.road, self.speed)

    def structure(self) -> Any:
        """The :class:`regenopt.model.ModelStructure` of this problem."""
        susp = self.suspension
        if isinstance(susp, Transducer) and susp.R_e is None:
            susp = susp.with_load(1.0)
        return model_structure(self.vehicle, susp, self.road, self.weighting)

    def initial_design(self) -> dict[str, float]:
        """Start design: the base value of each variable when inside its bounds, else the
        middle of the box (log middle for log variables)."""
        values = self.base_values()
        out = {}
        for v in self.variables:
            base = 2.0 * math.pi / values["M"] if v.name == "lead" else values.get(v.name)
            if base is None or not v.lower <= base <= v.upper:
                base = v.from_unit(0.5)
            out[v.name] = float(base)
        return out

    def design_values(self, design: Mapping[str, Any]) -> dict[str, Any]:
        """The model's parameter dictionary with ``design`` substituted (floats or symbols)."""
        values: dict[str, Any] = dict(self.base_values())
        for name, value in design.items():
            if name == "lead":
                values["M"] = 2.0 * math.pi / value
            else:
                values[name] = value
        return values

    def suspension_for(self, design: Mapping[str, float]) -> Transducer | ViscousDamper:
        """The numeric suspension object of ``design`` (for :func:`regenopt.evaluate`)."""
        changes = {}
        for name, value in design.items():
            if name == "lead":
                changes["M"] = 2.0 * math.pi / float(value)
            elif name != "k2":
                changes[name] = float(value)
        return replace(self.suspension, **changes)

    def vehicle_for(self, design: Mapping[str, float]) -> QuarterCar:
        """The numeric vehicle of ``design`` (k2 replaced when it is a variable)."""
        if "k2" in design:
            return replace(self.vehicle, k2=float(design["k2"]))
        return self.vehicle

    def describe(self) -> dict[str, Any]:
        """Plain description for result files (JSON-ready)."""
        susp = self.suspension
        if isinstance(susp, Transducer):
            suspension = {"type": "transducer", **asdict(susp), "lead": susp.lead,
                          "inertance": susp.inertance}
        else:
            suspension = {"type": "viscous_damper", **asdict(susp)}
        return {
            "name": self.name,
            "vehicle": {"name": self.vehicle.name, "m1": self.vehicle.m1,
                        "m2": self.vehicle.m2, "k1": self.vehicle.k1,
                        "k2": self.vehicle.k2, "c1": self.vehicle.c1},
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
                             "upper": c.upper, "unit": INDEX_UNITS[c.index],
                             "text": c.describe()} for c in self.constraints],
            "hypervolume_reference": self.hypervolume_reference,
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


#: Problem presets by name. ``zuo2013-regen``: the reference problem of issue 4 — the seed's
#: mid-size car on an ISO 8608 class C road (geometric mean) at 60 mph with the
#: ``ref-ballscrew`` transducer; variables R_e in [0.1, 100] Ohm (log), lead in [5, 20] mm,
#: k2 in [10, 40] kN/m; minimise the ISO 2631-1 Wk weighted RMS body acceleration and the RMS
#: dynamic/static tyre load, maximise the electrical power at the load; 3 stroke_rms <= 0.08 m;
#: hypervolume reference (2.0 m/s^2, 0.5, 0 W).
PROBLEM_PRESETS: dict[str, Any] = {"zuo2013-regen": _zuo2013_regen}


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


_PROBLEM_KEYS = ("name", "vehicle", "transducer", "damping", "road_class", "gd", "zuo2013_gr",
                 "road_cutoff", "speed", "speed_mph", "speed_kmh", "weighting")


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
        vehicle_spec = head.get("vehicle", "zuo2013-midsize")
        vehicle = (QuarterCar(**vehicle_spec) if isinstance(vehicle_spec, dict)
                   else get_vehicle(vehicle_spec))
        kind = _one_of(head, ("transducer", "damping"), "the suspension", where)
        if kind == "transducer":
            spec = head["transducer"]
            if isinstance(spec, dict):
                spec = dict(spec)
                lead = spec.pop("lead", None)
                suspension: Any = (Transducer.from_lead(lead=lead, **spec) if lead is not None
                                   else Transducer(**spec))
            else:
                suspension = get_transducer(spec)
        else:
            suspension = ViscousDamper(c=head["damping"])
        cutoff = head.get("road_cutoff", 0.0)
        rk = _one_of(head, ("road_class", "gd", "zuo2013_gr"), "the road", where)
        road = {"road_class": lambda v: Road.iso8608_class(v, cutoff=cutoff),
                "gd": lambda v: Road.iso8608(v, cutoff=cutoff),
                "zuo2013_gr": lambda v: Road.zuo2013(v, cutoff=cutoff)}[rk](head[rk])
        sk = _one_of(head, ("speed", "speed_mph", "speed_kmh"), "the speed", where)
        raw = check_number(sk, head[sk], unit={"speed": "m/s", "speed_mph": "mph",
                                               "speed_kmh": "km/h"}[sk], positive=True)
        speed = {"speed": raw, "speed_mph": mph(raw), "speed_kmh": kmh(raw)}[sk]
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
            weighting=head.get("weighting", "iso2631"),
        )
    except TypeError as exc:
        raise ParameterError(f"{where}: {_plain_type_error(exc)}") from None
    except ParameterError as exc:
        if str(exc).startswith(where):
            raise
        raise ParameterError(f"{where}: {exc}") from None
