"""Load-resistance selection for an electromagnetic harvester.

The power converter of a regenerative damper emulates an external load resistance R_e [Ohm].
This module chooses it from the exact model (:func:`regenopt.h2.evaluate`, with L, J, c_p and
c_0): the power-optimal R_e at one operating condition, the best R_e under limits on comfort,
handling, 3σ stroke, RMS current and RMS voltage (naming the binding limit, or the limits that
conflict when none is feasible), one fixed R_e for an operating mix of roads and speeds, and a
scheduled R_e per condition with the energy it gains over the best fixed one.

Method
------
Everything is a one-dimensional problem in u = ln R_e over a range ``bounds`` [Ohm]:

1. a coarse sweep of ``n_grid`` points, equally spaced in u;
2. every sign change of a limit margin (value/limit - 1, worst checked condition) between two
   sweep points is refined with Brent's root finder to |Δu| <= 1e-12, so the feasible set is a
   union of intervals whose ends are exact limit crossings or the ends of the range;
3. on each feasible interval the electrical power is maximised by a bounded Brent search
   started from the best sweep point, then polished by Newton steps on central differences of
   the power (its slope is zero there; comparing values alone pins a flat maximum only to
   about 1e-6); an optimum on an interval end made by a limit crossing names that limit as
   the binding constraint.

Half car
--------
A :class:`~regenopt.params.HalfCar` (or a :class:`~regenopt.params.FullCar`: both sides of an
axle share its R_e, left = right by symmetry) gets one R_e per axle (:func:`select_axle_resistances`;
:func:`select_for_mix` and :func:`select_load_resistance` dispatch to it), maximising the
vehicle's total electrical power ``power_electrical_W`` in u = (ln R_front, ln R_rear): a
coarse ``n_grid`` × ``n_grid`` grid, SLSQP (central-difference gradients) from the best grid
point meeting every limit, then Newton-KKT steps on central differences with the binding
limits as equalities (the power optimum repeats to about 1e-6 in R_e, a limit crossing to
about 1e-10). Stroke, current, voltage and handling limits hold at each corner
(``front.stroke_3sigma``, ...), a comfort limit at the CG (``comfort``) or at a body point
(``driver.comfort``, the default where the vehicle has a driver's seat); the binding limit is
named that way. The wheelbase delay depends on the speed, so the exact q-scaling is used per
speed only. With dynamic index 1 the answer is each axle's quarter-car optimum.

Two crossings closer together than one sweep step (1/``n_grid`` of the range in u) would be
missed; the tests compare the answers with a brute-force sweep 20 times denser. The search
needs the power and the limited indices only: for each road cutoff they come from one model
evaluation at a reference intensity, scaled exactly to every condition (mean squares are
proportional to q in a linear model); the reported :class:`~regenopt.h2.Performance` of each
condition at the answer is a direct :func:`regenopt.h2.evaluate`.

Conventions
-----------
Indices are per corner and come from :func:`regenopt.h2.evaluate` (names, units and labels of
the index registry, :mod:`regenopt.indices`; a half car's are its flat names). The limits are
on ``comfort_weighted_rms_m_s2`` (``comfort``), ``handling_rms`` (``handling``),
3·``stroke_rms_m`` (``stroke_3sigma``), ``current_rms_A`` (``current_rms``) and
``voltage_rms_V`` (``voltage_rms``). An operating mix
weighs its conditions by time shares (``share="time"``) or distance shares
(``share="distance"``; time share ∝ distance share / speed). Expected power is the time-weighted
mean of the electrical power [W]; energy per km [Wh/km] is expected power over the
time-weighted mean speed, so both have the same maximiser.

Notes
-----
With L = 0 the transducer is a viscous damper c_eq = M² k_e k_t / (R + R_e) in parallel with
c_p + c_0, every dissipated power is a damping times E[(v2 - v1)²], and the share that reaches
the load, [c_eq/(c_eq + c_p + c_0)]·[R_e/(R + R_e)], is maximised by

    R_e* = √(R² + R M² k_e k_t / (c_p + c_0))

whatever the vehicle, the inerter J M², the road or the speed (:func:`closed_form_resistance`;
with k_e = k_t and c_0 = 0 it is :func:`regenopt.analytic.optimal_load_resistance`). With L > 0
the current lags the back-EMF and the optimum moves (:func:`inductance_departure`).

For a fixed road cutoff the model is linear in the road input, so at fixed R_e every mean
square scales with the road intensity q: the power-optimal R_e is the same in every condition,
and limits bind first in the condition of largest q. Scheduling R_e therefore pays only where
a limit binds.

References
----------
.. [1] L. Zuo and P.-S. Zhang, "Energy harvesting, ride comfort, and road handling of
   regenerative vehicle suspensions", ASME J. Vib. Acoust. 135 (2013) 011002 (Eq. 2: the
   transducer as a damper; §3: the power available from the road).
.. [2] D. Karnopp, "Power requirements for vehicle suspension systems", Vehicle System
   Dynamics 21 (1992) 65-71 (mean dissipated power k1 q / 2 for a white road velocity).

Examples
--------
>>> import regenopt as ro
>>> from regenopt.resistance import select_load_resistance, Limits
>>> car = ro.get_vehicle("zuo2013-midsize")
>>> t = ro.TRANSDUCER_PRESETS["ref-ballscrew"]
>>> best = select_load_resistance(car, t, ro.Road.iso8608_class("C"), ro.mph(60),
...                               weighting=None)
>>> round(best.load_resistance_ohm, 2), best.binding_constraint
(3.66, None)
>>> capped = select_load_resistance(car, t, ro.Road.iso8608_class("C"), ro.mph(60),
...                                 limits=Limits(max_stroke_3sigma=0.040), weighting=None)
>>> round(capped.load_resistance_ohm, 2), capped.binding_constraint
(2.35, 'stroke_3sigma')
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Literal, Mapping, Sequence

import numpy as np
import scipy.optimize

from .analytic import optimal_load_resistance
from .errors import ParameterError
from .h2 import FrozenMapping, Performance, evaluate
from .indices import REGISTRY, index_spec
from .params import FullCar, HalfCar, QuarterCar, Transducer, _read_table, check_number
from .road import Road
from .units import kmh, mph, to_mph

__all__ = [
    "LIMITS",
    "Limits",
    "OperatingCondition",
    "OperatingMix",
    "load_mix",
    "closed_form_resistance",
    "select_load_resistance",
    "select_for_mix",
    "power_optimal_resistance",
    "ResistanceChoice",
    "resistance_sweep",
    "ResistanceSweep",
    "schedule_resistance",
    "ResistanceSchedule",
    "analyse_resistance",
    "ResistanceAnalysis",
    "inductance_departure",
    "InductanceDeparture",
    "select_axle_resistances",
    "AxleResistanceChoice",
    "schedule_axle_resistances",
    "AxleResistanceSchedule",
    "COMFORT_AT_CG",
]

#: Limit name -> (Limits field, index of the registry (:mod:`regenopt.indices`), factor,
#: meaning of the limited quantity, its unit). The unit is the index's registry unit.
def _corner_spec(index: str) -> Any:
    """The registry's declaration of a per-corner index (the quarter car's keys)."""
    return REGISTRY[f"corner:{index}"]


LIMITS: dict[str, tuple[str, str, float, str, str]] = {
    name: (fld, index, factor, meaning, _corner_spec(index).unit)
    for name, fld, index, factor, meaning in (
        ("comfort", "max_comfort", "comfort_weighted_rms_m_s2", 1.0,
         "weighted RMS body acceleration"),
        ("handling", "max_handling", "handling_rms", 1.0, "RMS dynamic/static tyre load"),
        ("stroke_3sigma", "max_stroke_3sigma", "stroke_rms_m", 3.0,
         "3 sigma suspension stroke"),
        ("current_rms", "max_current_rms", "current_rms_A", 1.0, "RMS coil current"),
        ("voltage_rms", "max_voltage_rms", "voltage_rms_V", 1.0, "RMS load voltage"),
    )
}

_XTOL_ROOT = 1e-12   # limit crossings, in u = ln R_e
_XTOL_MAX = 1e-10    # bounded maximisation, in u
_SNAP = 1e-7         # an optimum this close (in u) to a limit crossing is on it
_FD_STEP = 1e-4      # central-difference step (in u) of the final Newton steps


# ---------------------------------------------------------------------------------------------
# inputs


@dataclass(frozen=True, kw_only=True)
class Limits:
    """Upper limits on performance indices (per corner); ``None`` means no limit.

    Parameters
    ----------
    max_comfort : float, optional
        Weighted RMS body acceleration [m/s^2] (needs a comfort weighting).
    max_handling : float, optional
        RMS dynamic/static tyre load [-] (1/3 keeps lift-off a 3σ event).
    max_stroke_3sigma : float, optional
        Three times the RMS suspension stroke [m] (the available travel).
    max_current_rms : float, optional
        RMS coil current [A] (the machine's continuous rating).
    max_voltage_rms : float, optional
        RMS voltage across the load [V] (the converter's input rating).
    """

    max_comfort: float | None = None
    max_handling: float | None = None
    max_stroke_3sigma: float | None = None
    max_current_rms: float | None = None
    max_voltage_rms: float | None = None

    def __post_init__(self) -> None:
        for name, (fld, _, _, meaning, unit) in LIMITS.items():
            value = getattr(self, fld)
            if value is not None:
                object.__setattr__(self, fld, check_number(
                    fld, value, unit=unit, description=f"limit on the {meaning}", positive=True))

    def active(self) -> dict[str, float]:
        """The limits that are set: ``{limit name: value}`` in the order of :data:`LIMITS`."""
        return {name: getattr(self, spec[0]) for name, spec in LIMITS.items()
                if getattr(self, spec[0]) is not None}

    def describe(self) -> dict[str, Any]:
        """Plain description: every field with its unit."""
        return {spec[0]: {"value": getattr(self, spec[0]), "unit": spec[4],
                          "index": spec[1], "factor": spec[2]} for spec in LIMITS.values()}


def limit_value(name: str, performance: Performance) -> float:
    """The quantity limit ``name`` bounds, read from ``performance`` [unit of the limit]."""
    _, index, factor, meaning, _ = LIMITS[name]
    value = getattr(performance, index)
    if value is None:
        raise ParameterError(
            f"limit {name!r} ({meaning}) needs index {index!r}, which this evaluation lacks "
            "(a comfort limit needs a comfort weighting)"
        )
    return factor * float(value)


@dataclass(frozen=True, kw_only=True)
class OperatingCondition:
    """One road at one speed, with its weight in a mix.

    Parameters
    ----------
    road : Road
    speed : float
        Vehicle speed [m/s], > 0.
    weight : float, optional
        Share of time or distance (see :class:`OperatingMix`), >= 0; normalised by the mix.
    label : str, optional
        Name in tables; default "<road label>, <speed> mph".
    """

    road: Road
    speed: float
    weight: float = 1.0
    label: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.road, Road):
            raise ParameterError(f"road must be a Road; got {type(self.road).__name__}")
        object.__setattr__(self, "speed", check_number(
            "speed", self.speed, unit="m/s", description="vehicle speed", positive=True))
        object.__setattr__(self, "weight", check_number(
            "weight", self.weight, unit="-", description="share of the condition",
            nonnegative=True))
        if not self.label:
            object.__setattr__(self, "label", f"{self.road.label}, {to_mph(self.speed):.4g} mph")

    @property
    def intensity(self) -> float:
        """Road intensity q at this speed [m^2/s] (:meth:`regenopt.road.Road.intensity`)."""
        return self.road.intensity(self.speed)

    def describe(self) -> dict[str, Any]:
        """Plain description for result files."""
        return {"label": self.label, "road": self.road.describe(), "speed_m_s": self.speed,
                "speed_mph": to_mph(self.speed), "road_intensity_q": self.intensity,
                "weight": self.weight}


_SHARES = ("time", "distance")


@dataclass(frozen=True, kw_only=True)
class OperatingMix:
    """Where a car is driven: conditions weighted by shares of time or of distance.

    Parameters
    ----------
    conditions : tuple of OperatingCondition
        At least one; weights need not sum to one but must not all be zero.
    share : {"time", "distance"}
        What the weights are shares of.
    name : str, optional

    Examples
    --------
    >>> mix = OperatingMix.grid(["B", "C"], [mph(30), mph(60)], speed_weights=[1, 1],
    ...                         share="distance")
    >>> [round(float(t), 3) for t in mix.time_shares()]      # 2/3 of the time at 30 mph
    [0.333, 0.167, 0.333, 0.167]
    """

    conditions: tuple[OperatingCondition, ...]
    share: Literal["time", "distance"] = "time"
    name: str = ""

    def __post_init__(self) -> None:
        conds = tuple(self.conditions)
        if not conds:
            raise ParameterError("an operating mix needs at least one condition")
        for c in conds:
            if not isinstance(c, OperatingCondition):
                raise ParameterError(
                    f"mix conditions must be OperatingCondition; got {type(c).__name__}")
        if self.share not in _SHARES:
            raise ParameterError(f"share must be 'time' or 'distance'; got {self.share!r}")
        if not sum(c.weight for c in conds) > 0:
            raise ParameterError("the weights of an operating mix must not all be zero")
        object.__setattr__(self, "conditions", conds)

    @classmethod
    def single(cls, road: Road, speed: float) -> "OperatingMix":
        """A mix of one condition."""
        return cls(conditions=(OperatingCondition(road=road, speed=speed),))

    @classmethod
    def grid(cls, roads: Sequence[Road | str], speeds: Sequence[float], *,
             road_weights: Sequence[float] | None = None,
             speed_weights: Sequence[float] | None = None,
             share: Literal["time", "distance"] = "time", name: str = "") -> "OperatingMix":
        """Every road at every speed [m/s]; weight = road weight × speed weight.

        ``roads`` are :class:`Road` objects or ISO 8608 class letters; weights default to 1.
        """
        roads = [Road.iso8608_class(r) if isinstance(r, str) else r for r in roads]
        rw = _weights("road_weights", road_weights, len(roads))
        sw = _weights("speed_weights", speed_weights, len(speeds))
        conds = tuple(OperatingCondition(road=r, speed=v, weight=a * b)
                      for r, a in zip(roads, rw) for v, b in zip(speeds, sw))
        return cls(conditions=conds, share=share, name=name)

    @classmethod
    def speed_histogram(cls, road: Road | str, speeds: Sequence[float],
                        weights: Sequence[float], *,
                        share: Literal["time", "distance"] = "time",
                        name: str = "") -> "OperatingMix":
        """One road, a histogram of speeds [m/s] with ``weights`` (time or distance shares)."""
        return cls.grid([road], speeds, speed_weights=weights, share=share, name=name)

    def time_shares(self) -> np.ndarray:
        """Share of time in each condition (sums to 1) [-]."""
        w = np.array([c.weight for c in self.conditions], dtype=float)
        if self.share == "distance":
            w = w / np.array([c.speed for c in self.conditions])
        return w / w.sum()

    def distance_shares(self) -> np.ndarray:
        """Share of distance in each condition (sums to 1) [-]."""
        d = self.time_shares() * np.array([c.speed for c in self.conditions])
        return d / d.sum()

    def mean_speed(self) -> float:
        """Time-weighted mean speed = distance / time [m/s]."""
        return float(self.time_shares() @ np.array([c.speed for c in self.conditions]))

    def describe(self) -> dict[str, Any]:
        """Plain description for result files (with both kinds of share)."""
        t, d = self.time_shares(), self.distance_shares()
        return {"name": self.name, "share": self.share,
                "conditions": [{**c.describe(), "time_share": float(a), "distance_share": float(b)}
                               for c, a, b in zip(self.conditions, t, d)]}


def _weights(name: str, values: Sequence[float] | None, n: int) -> list[float]:
    if values is None:
        return [1.0] * n
    values = list(values)
    if len(values) != n:
        raise ParameterError(f"{name} must have {n} entries (one per item); got {len(values)}")
    return [check_number(name, v, unit="-", description="weight", nonnegative=True)
            for v in values]


# --- TOML mixes -------------------------------------------------------------------------------

_MIX_KEYS = ("name", "share", "condition", "roads", "road_weights", "speeds_mph", "speeds_kmh",
             "speeds_m_s", "speed_weights", "cutoff")
_CONDITION_KEYS = ("road", "gd", "zuo2013_gr", "cutoff", "speed_mph", "speed_kmh", "speed_m_s",
                   "weight", "label")


def _road_from(entry: Mapping[str, Any], where: str, cutoff: float) -> Road:
    given = [k for k in ("road", "gd", "zuo2013_gr") if k in entry]
    if len(given) != 1:
        raise ParameterError(f"{where}: give exactly one of 'road' (ISO class), 'gd' [m^3] or "
                             f"'zuo2013_gr'; got {given or 'none'}")
    cutoff = entry.get("cutoff", cutoff)
    if "road" in entry:
        return Road.iso8608_class(str(entry["road"]), cutoff=cutoff)
    if "gd" in entry:
        return Road.iso8608(entry["gd"], cutoff=cutoff)
    return Road.zuo2013(entry["zuo2013_gr"], cutoff=cutoff)


def _speed_from(entry: Mapping[str, Any], where: str, keys: tuple[str, str, str]) -> Any:
    given = [k for k in keys if k in entry]
    if len(given) != 1:
        raise ParameterError(f"{where}: give exactly one of {', '.join(map(repr, keys))}; "
                             f"got {given or 'none'}")
    key = given[0]
    convert = {keys[0]: mph, keys[1]: kmh, keys[2]: float}[key]
    value = entry[key]
    if isinstance(value, list):
        return [convert(check_number(key, v, unit=key.rsplit("_", 1)[-1], positive=True))
                for v in value]
    return convert(check_number(key, value, unit=key.rsplit("_", 1)[-1], positive=True))


def load_mix(path: str | Path) -> OperatingMix:
    """Load an :class:`OperatingMix` from the ``[mix]`` table of a TOML file.

    Either explicit conditions::

        [mix]
        share = "time"                 # or "distance"
        [[mix.condition]]
        road = "C"                     # or gd = 2.56e-4 [m^3], or zuo2013_gr = 64e-7
        speed_mph = 60                 # or speed_kmh, speed_m_s
        weight = 0.3
        label = "motorway"             # optional; also optional: cutoff [rad/s]

    or a grid of ISO classes × speeds (a speed histogram is a grid with one road)::

        [mix]
        share = "distance"
        roads = ["B", "C"]
        road_weights = [0.7, 0.3]      # optional, default equal
        speeds_mph = [30, 50, 70]      # or speeds_kmh, speeds_m_s
        speed_weights = [0.2, 0.5, 0.3]

    Unknown tables or keys are errors naming the key and what is allowed.
    """
    path = Path(path)
    mix = _read_table(path, "mix", _MIX_KEYS)  # the one TOML reader: unknown keys are errors
    where = f"mix file {str(path)!r}"
    share = mix.get("share", "time")
    name = str(mix.get("name", path.stem))
    cutoff = mix.get("cutoff", 0.0)
    for key in ("condition", "roads", "road_weights", "speeds_mph", "speeds_kmh", "speeds_m_s",
                "speed_weights"):
        if key in mix and not isinstance(mix[key], list):
            raise ParameterError(f"{where}: '{key}' must be a list; got {mix[key]!r}")
    if any(not isinstance(c, dict) for c in mix.get("condition", [])):
        raise ParameterError(f"{where}: 'condition' must be [[mix.condition]] tables")
    try:
        if "condition" in mix:
            if "roads" in mix or any(k.startswith("speed") for k in mix):
                raise ParameterError(f"{where}: give either [[mix.condition]] tables or a grid "
                                     "(roads, speeds_*), not both")
            conds = []
            for k, entry in enumerate(mix["condition"]):
                here = f"{where}, condition {k + 1}"
                for key in entry:
                    if key not in _CONDITION_KEYS:
                        raise ParameterError(f"{here}: unknown key {key!r}; allowed: "
                                             f"{', '.join(_CONDITION_KEYS)}")
                conds.append(OperatingCondition(
                    road=_road_from(entry, here, cutoff),
                    speed=_speed_from(entry, here, ("speed_mph", "speed_kmh", "speed_m_s")),
                    weight=entry.get("weight", 1.0), label=str(entry.get("label", ""))))
            return OperatingMix(conditions=tuple(conds), share=share, name=name)
        if "roads" not in mix:
            raise ParameterError(f"{where}: give [[mix.condition]] tables or 'roads' with "
                                 "'speeds_mph' (or speeds_kmh, speeds_m_s)")
        roads = [Road.iso8608_class(str(r), cutoff=cutoff) for r in mix["roads"]]
        speeds = _speed_from(mix, where, ("speeds_mph", "speeds_kmh", "speeds_m_s"))
        if not isinstance(speeds, list):
            speeds = [speeds]
        return OperatingMix.grid(roads, speeds, road_weights=mix.get("road_weights"),
                                 speed_weights=mix.get("speed_weights"), share=share, name=name)
    except ParameterError as exc:
        if str(exc).startswith(where):
            raise
        raise ParameterError(f"{where}: {exc}") from None


# ---------------------------------------------------------------------------------------------
# the one-dimensional problem


def closed_form_resistance(transducer: Transducer) -> float:
    """Power-optimal load resistance of the ideal-damper limit L = 0 [Ohm].

    R_e* = √(R² + R M² k_e k_t / (c_p + c_0)); exact for L = 0 whatever the vehicle, J, road
    and speed (see module notes); ``inf`` when c_p + c_0 = 0.

    Examples
    --------
    >>> from regenopt import TRANSDUCER_PRESETS
    >>> round(closed_form_resistance(TRANSDUCER_PRESETS["ref-ballscrew"]), 4)
    3.6619
    """
    return optimal_load_resistance(M=transducer.M, k_t=math.sqrt(transducer.k_e * transducer.k_t),
                                   R=transducer.R, c_p=transducer.c_p + transducer.c_0)


def default_bounds(transducer: Transducer) -> tuple[float, float]:
    """Default search range of R_e [Ohm]: R/100 to 100·max(R, R_e*(L = 0)) (10⁴ R if c_p = 0)."""
    r_cf = closed_form_resistance(transducer)
    top = 100.0 * max(transducer.R, r_cf) if math.isfinite(r_cf) else 1e4 * transducer.R
    return (transducer.R / 100.0, top)


def _check_bounds(bounds: tuple[float, float] | None, transducer: Transducer
                  ) -> tuple[float, float]:
    if bounds is None:
        return default_bounds(transducer)
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise ParameterError(f"bounds must be (R_e_min, R_e_max) [Ohm]; got {bounds!r}") from None
    lo = check_number("R_e_min", lo, unit="Ohm", description="lower end of the search range",
                      positive=True)
    hi = check_number("R_e_max", hi, unit="Ohm", description="upper end of the search range",
                      positive=True)
    if not hi > lo:
        raise ParameterError(f"R_e_max must be > R_e_min [Ohm]; got {lo!r} to {hi!r}")
    return (lo, hi)


def _q_exponent(index: str) -> float:
    """How ``index`` scales with the road intensity q at fixed R_e and road cutoff (from the
    registry: the model is linear in the road input, so every mean square is proportional
    to q)."""
    exponent = index_spec(index).q_exponent
    if exponent is None:
        raise ParameterError(f"index {index!r} is no power law of the road intensity")
    return exponent


class _Evaluator:
    """Indices of the transducer with load e^u in a condition, cached (internal).

    The search itself needs the power and the limited indices only. The model is linear in the
    road input, so for a given road cutoff one evaluation at a reference intensity q_ref gives
    them in every condition exactly, as q/q_ref (powers) or √(q/q_ref) (RMS values)
    (:func:`_q_exponent`, from the registry; checked against full evaluations in the tests).
    The full :class:`~regenopt.h2.Performance` of a condition (:meth:`performance`) is
    evaluated directly. Selections over a mix, its conditions and a sweep share one evaluator.
    """

    _REFERENCE_SPEED = 1.0  # [m/s]

    def __init__(self, vehicle: QuarterCar, transducer: Transducer,
                 weighting: str | None) -> None:
        if not isinstance(transducer, Transducer):
            raise ParameterError(
                f"the load resistance is chosen for a Transducer; got {type(transducer).__name__}")
        if isinstance(vehicle, (HalfCar, FullCar)):
            raise ParameterError("sweeps and schedules of one R_e are for a QuarterCar; a "
                                 f"{type(vehicle).__name__} gets one R_e per axle from "
                                 "select_axle_resistances (or select_for_mix)")
        if not isinstance(vehicle, QuarterCar):
            raise ParameterError(f"vehicle must be a QuarterCar; got {type(vehicle).__name__}")
        self.vehicle = vehicle
        self.transducer = transducer if transducer.R_e is None else transducer.with_load(None)
        self.weighting = weighting
        self._base: dict[tuple[float, float], Performance] = {}
        self._full: dict[tuple[float, OperatingCondition], Performance] = {}
        self.evaluations = 0

    def _evaluate(self, u: float, road: Road, speed: float) -> Performance:
        self.evaluations += 1
        return evaluate(self.vehicle, self.transducer.with_load(math.exp(u)), road, speed,
                        weighting=self.weighting)

    def value(self, u: float, condition: OperatingCondition, index: str) -> float | None:
        """Index ``index`` (a power law of q, :func:`_q_exponent`) in ``condition`` at e^u."""
        cutoff = condition.road.cutoff
        key = (round(float(u), 13), cutoff)
        if key not in self._base:
            self._base[key] = self._evaluate(u, Road.iso8608(1e-4, cutoff=cutoff),
                                             self._REFERENCE_SPEED)
        base = self._base[key]
        v = getattr(base, index)
        if v is None:
            return None
        ratio = condition.intensity / base.road_intensity_q
        return float(v) * ratio ** _q_exponent(index)

    def performance(self, u: float, condition: OperatingCondition) -> Performance:
        """Every index of ``condition`` at R_e = e^u, from its own model evaluation."""
        key = (round(float(u), 13), condition)
        if key not in self._full:
            self._full[key] = self._evaluate(u, condition.road, condition.speed)
        return self._full[key]


class _Problem:
    """Objective and limit margins of R_e for a mix (internal)."""

    def __init__(self, evaluator: _Evaluator, mix: OperatingMix, limits: Limits,
                 limits_in: str) -> None:
        if limits_in not in ("every", "worst"):
            raise ParameterError(f"limits_in must be 'every' or 'worst'; got {limits_in!r}")
        if not isinstance(limits, Limits):
            raise ParameterError(f"limits must be a Limits; got {type(limits).__name__}")
        if not isinstance(mix, OperatingMix):
            raise ParameterError(f"mix must be an OperatingMix; got {type(mix).__name__}")
        if limits.max_comfort is not None and evaluator.weighting is None:
            raise ParameterError("a comfort limit (max_comfort) needs a comfort weighting; "
                                 "got weighting=None")
        self.evaluator = evaluator
        self.vehicle, self.transducer = evaluator.vehicle, evaluator.transducer
        self.weighting = evaluator.weighting
        self.mix = mix
        self.limits_in = limits_in
        self.limits = limits.active()
        self.shares = mix.time_shares()
        q = [c.intensity for c in mix.conditions]
        self.checked = (tuple(range(len(q))) if limits_in == "every"
                        else (int(np.argmax(q)),))

    @property
    def evaluations(self) -> int:
        return self.evaluator.evaluations

    def performances(self, u: float) -> tuple[Performance, ...]:
        return tuple(self.evaluator.performance(u, c) for c in self.mix.conditions)

    def expected(self, index: str, u: float) -> float:
        """Time-weighted mean of ``index`` (a power) over the mix [W]."""
        return float(self.shares @ [self.evaluator.value(u, c, index)
                                    for c in self.mix.conditions])

    def power(self, u: float) -> float:
        """Expected (time-weighted) electrical power [W]."""
        return self.expected("power_electrical_W", u)

    def worst(self, name: str, u: float) -> tuple[float, int]:
        """Largest value of limit ``name`` over the checked conditions, and where."""
        _, index, factor, meaning, _ = LIMITS[name]
        values = []
        for k in self.checked:
            v = self.evaluator.value(u, self.mix.conditions[k], index)
            if v is None:
                raise ParameterError(f"limit {name!r} ({meaning}) needs index {index!r}, "
                                     "which this evaluation lacks")
            values.append(factor * v)
        j = int(np.argmax(values))
        return values[j], self.checked[j]

    def margin(self, name: str, u: float) -> float:
        return self.worst(name, u)[0] / self.limits[name] - 1.0

    def feasible(self, u: float) -> dict[str, bool]:
        return {n: self.margin(n, u) <= 0.0 for n in self.limits}


@dataclass(frozen=True)
class _Piece:
    lo: float
    hi: float
    lo_limit: str | None
    hi_limit: str | None
    ok: dict[str, bool]


def _pieces(problem: _Problem, grid: np.ndarray) -> list[_Piece]:
    """Split the range at every refined limit crossing; feasibility of each piece per limit."""
    crossings: list[tuple[float, str]] = []
    for name in problem.limits:
        m = [problem.margin(name, u) for u in grid]
        for k in range(len(grid) - 1):
            if (m[k] <= 0.0) != (m[k + 1] <= 0.0):
                root = scipy.optimize.brentq(lambda u: problem.margin(name, u), grid[k],
                                             grid[k + 1], xtol=_XTOL_ROOT)
                crossings.append((float(root), name))
    crossings.sort()
    ends = [(float(grid[0]), None)] + crossings + [(float(grid[-1]), None)]
    pieces = []
    for (a, na), (b, nb) in zip(ends[:-1], ends[1:]):
        if b > a:
            pieces.append(_Piece(a, b, na, nb, problem.feasible(0.5 * (a + b))))
    return pieces


def _intervals(pieces: Sequence[_Piece], names: Iterable[str]) -> list[tuple[float, float,
                                                                               str | None,
                                                                               str | None]]:
    """Merged pieces where every limit of ``names`` holds: (lo, hi, lo limit, hi limit) in u."""
    names = list(names)
    out: list[list[Any]] = []
    for p in pieces:
        if all(p.ok[n] for n in names):
            if out and out[-1][1] == p.lo:
                out[-1][1], out[-1][3] = p.hi, p.hi_limit
            else:
                out.append([p.lo, p.hi, p.lo_limit, p.hi_limit])
    return [tuple(x) for x in out]  # type: ignore[misc]


def _maximise_on(problem: _Problem, grid: np.ndarray, lo: float, hi: float) -> float:
    """Bounded maximisation of the power on [lo, hi] (in u), from the best sweep point."""
    inside = [u for u in grid if lo < u < hi]
    candidates = [lo, hi] + inside
    best = max(candidates, key=problem.power)
    pts = sorted(set([lo, hi] + inside))
    k = pts.index(best)
    a, b = pts[max(k - 1, 0)], pts[min(k + 1, len(pts) - 1)]
    if b > a:
        res = scipy.optimize.minimize_scalar(lambda u: -problem.power(u), bounds=(a, b),
                                             method="bounded", options={"xatol": _XTOL_MAX})
        if res.success and -res.fun > problem.power(best):
            best = float(res.x)
    # The power is flat at an interior maximum, so comparing values pins u only to about
    # sqrt(rounding) ~ 1e-6. Newton steps on central differences of the power (step h) find
    # the zero of its slope instead, to about h² = 1e-8 relative in R_e.
    h = _FD_STEP
    for _ in range(3):
        if not (lo + 2 * h < best < hi - 2 * h):
            break
        p_minus, p_0, p_plus = (problem.power(best + d) for d in (-h, 0.0, h))
        curvature = p_plus - 2.0 * p_0 + p_minus
        if not curvature < 0.0:
            break
        step = -h * (p_plus - p_minus) / (2.0 * curvature)
        if abs(step) > h:
            break
        best += step
        if abs(step) < 1e-12:
            break
    return best


def _conflicts(pieces: Sequence[_Piece], names: Sequence[str]) -> tuple[tuple[str, ...], ...]:
    """Smallest sets of limits that no R_e of the range satisfies together."""
    found: list[tuple[str, ...]] = []
    for size in range(1, len(names) + 1):
        for subset in itertools.combinations(names, size):
            if any(set(f) <= set(subset) for f in found):
                continue
            if not any(all(p.ok[n] for n in subset) for p in pieces):
                found.append(subset)
        if found:
            break
    return tuple(found)


# ---------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class ResistanceChoice:
    """The chosen load resistance and everything needed to trust and reproduce it.

    Attributes
    ----------
    load_resistance_ohm : float or None
        Chosen R_e [Ohm]; None when no R_e of the range meets the limits.
    feasible : bool
    binding_constraint : str or None
        Name (key of :data:`LIMITS`) of the limit the answer sits on; None when the power
        optimum is inside the feasible set.
    binding_condition : str or None
        Label of the condition where that limit binds (mixes).
    power_electrical_W : float or None
        Expected (time-weighted) electrical power at the load [W] per corner.
    efficiency : float or None
        Expected electrical power / expected mechanical power [-].
    energy_per_km_Wh : float or None
        Electrical energy per km driven [Wh/km] per corner.
    performances : tuple of Performance
        Every index in every condition of the mix at the chosen R_e (empty if infeasible).
    limit_values : tuple of (name, worst value, limit, condition label)
        Each active limit at the chosen R_e (worst checked condition).
    feasible_intervals : tuple of (lo, hi)
        Ranges of R_e [Ohm] meeting every limit.
    limit_intervals : tuple of (name, ((lo, hi), ...))
        Ranges of R_e [Ohm] meeting each limit alone.
    conflicting_limits : tuple of tuple of str
        When infeasible: the smallest sets of limits no R_e satisfies together.
    best_attainable : tuple of (name, smallest worst value on the sweep, at R_e [Ohm])
        How far each limit could be met, to see how much to relax.
    unconstrained_ohm, unconstrained_power_W : float
        Power optimum over the range without limits [Ohm], [W].
    closed_form_ohm : float
        :func:`closed_form_resistance` of the transducer (exact when L = 0) [Ohm].
    at_range_bound : bool
        The answer is an end of the search range, where the power still grows outward: widen
        ``bounds``.
    bounds : (float, float)
        Search range [Ohm]; ``n_grid`` sweep points; ``evaluations``: model evaluations.
    vehicle, transducer, mix, limits, limits_in, weighting
        The inputs (transducer without load).
    """

    load_resistance_ohm: float | None
    feasible: bool
    binding_constraint: str | None
    binding_condition: str | None
    power_electrical_W: float | None
    efficiency: float | None
    energy_per_km_Wh: float | None
    performances: tuple[Performance, ...]
    limit_values: tuple[tuple[str, float, float, str], ...]
    feasible_intervals: tuple[tuple[float, float], ...]
    limit_intervals: tuple[tuple[str, tuple[tuple[float, float], ...]], ...]
    conflicting_limits: tuple[tuple[str, ...], ...]
    best_attainable: tuple[tuple[str, float, float], ...]
    unconstrained_ohm: float
    unconstrained_power_W: float
    closed_form_ohm: float
    at_range_bound: bool
    bounds: tuple[float, float]
    n_grid: int
    evaluations: int
    vehicle: QuarterCar
    transducer: Transducer
    mix: OperatingMix
    limits: Limits
    limits_in: str
    weighting: str | None

    @property
    def performance(self) -> Performance | None:
        """The performance of a single-condition choice (first condition of a mix)."""
        return self.performances[0] if self.performances else None

    def summary(self) -> str:
        """A few lines for a terminal."""
        lines = []
        if self.feasible:
            lines.append(f"load resistance R_e = {self.load_resistance_ohm:.6g} Ohm: "
                         f"electrical power {self.power_electrical_W:.5g} W per corner, "
                         f"efficiency {self.efficiency:.4f}")
            if self.binding_constraint:
                where = (f" in {self.binding_condition}" if len(self.mix.conditions) > 1
                         else "")
                lines.append(f"binding constraint: {self.binding_constraint} "
                             f"({LIMITS[self.binding_constraint][3]}){where}")
            elif self.limits.active():
                lines.append("binding constraint: none (the power optimum meets every limit)")
        else:
            lines.append(f"no load resistance in {self.bounds[0]:.4g}-{self.bounds[1]:.4g} Ohm "
                         "meets the limits")
            lines.append("conflicting limits: " + "; ".join(
                " + ".join(s) for s in self.conflicting_limits))
            intervals = dict(self.limit_intervals)
            for name, value in self.limits.active().items():
                spans = ", ".join(f"{a:.4g}-{b:.4g}" for a, b in intervals[name]) or "none"
                lines.append(f"  {name} <= {value:g} {LIMITS[name][4]} holds for R_e in "
                             f"[{spans}] Ohm")
        if self.at_range_bound:
            lines.append("warning: the answer is at the end of the search range; widen bounds")
        lines.append(f"unconstrained power optimum: R_e = {self.unconstrained_ohm:.6g} Ohm, "
                     f"{self.unconstrained_power_W:.5g} W; closed form (L = 0): "
                     f"{self.closed_form_ohm:.6g} Ohm")
        return "\n".join(lines)

    def __repr__(self) -> str:
        n = len(self.mix.conditions)
        where = f"{n} conditions" if n > 1 else self.mix.conditions[0].label
        if not self.feasible or self.load_resistance_ohm is None:
            conflict = "; ".join(" + ".join(c) for c in self.conflicting_limits) or "-"
            return f"ResistanceChoice(infeasible, {where}: conflicting limits {conflict})"
        binding = self.binding_constraint or "none (power optimum)"
        return (f"ResistanceChoice(R_e={self.load_resistance_ohm:.4g} Ohm, {where}: "
                f"power_electrical_W={self.power_electrical_W:.4g} W per corner, "
                f"efficiency={self.efficiency:.3g}, binding {binding})")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready record with the inputs, the convention and q of every condition."""
        perf = self.performance
        return {
            "load_resistance_ohm": self.load_resistance_ohm,
            "power_electrical_W": self.power_electrical_W,
            "efficiency": self.efficiency,
            "binding_constraint": self.binding_constraint,
            "binding_condition": self.binding_condition,
            "feasible": self.feasible,
            "energy_per_km_Wh": self.energy_per_km_Wh,
            "indices": perf.indices() if perf is not None and len(self.performances) == 1
            else None,
            "per_condition": [
                {"label": c.label, **p.as_dict()}
                for c, p in zip(self.mix.conditions, self.performances)],
            "limit_values": [{"limit": n, "value": v, "max": m, "condition": c,
                              "unit": LIMITS[n][4]} for n, v, m, c in self.limit_values],
            "feasible_intervals_ohm": [list(x) for x in self.feasible_intervals],
            "limit_intervals_ohm": {n: [list(x) for x in iv] for n, iv in self.limit_intervals},
            "conflicting_limits": [list(s) for s in self.conflicting_limits],
            "best_attainable": [{"limit": n, "value": v, "at_load_resistance_ohm": r}
                                for n, v, r in self.best_attainable],
            "unconstrained": {"load_resistance_ohm": self.unconstrained_ohm,
                              "power_electrical_W": self.unconstrained_power_W},
            "closed_form_load_resistance_ohm": self.closed_form_ohm,
            "closed_form_note": "sqrt(R^2 + R M^2 k_e k_t/(c_p + c_0)), exact for L = 0",
            "departure_from_closed_form": (self.unconstrained_ohm / self.closed_form_ohm - 1.0
                                           if math.isfinite(self.closed_form_ohm) else None),
            "at_range_bound": self.at_range_bound,
            "search": {"bounds_ohm": list(self.bounds), "n_grid": self.n_grid,
                       "evaluations": self.evaluations, "variable": "ln R_e"},
            "limits": self.limits.describe(),
            "limits_in": self.limits_in,
            "weighting": self.weighting,
            "mix": self.mix.describe(),
            "vehicle": asdict(self.vehicle),
            "transducer": asdict(self.transducer),
            "per": "corner",
        }


def _check_grid(n_grid: int) -> int:
    if isinstance(n_grid, bool) or not isinstance(n_grid, (int, np.integer)) or n_grid < 5:
        raise ParameterError(f"n_grid (sweep points) must be an integer >= 5; got {n_grid!r}")
    return int(n_grid)


def _solve(problem: _Problem, bounds: tuple[float, float], n_grid: int) -> ResistanceChoice:
    grid = np.linspace(math.log(bounds[0]), math.log(bounds[1]), n_grid)
    names = list(problem.limits)
    # unconstrained optimum over the range
    u_free = _maximise_on(problem, grid, float(grid[0]), float(grid[-1]))
    pieces = _pieces(problem, grid)
    feasible = _intervals(pieces, names)
    best_u, best_end = None, None
    for lo, hi, lo_lim, hi_lim in feasible:
        u = _maximise_on(problem, grid, lo, hi)
        end = None
        if lo_lim is not None and u - lo <= _SNAP:
            u, end = lo, lo_lim
        elif hi_lim is not None and hi - u <= _SNAP:
            u, end = hi, hi_lim
        if best_u is None or problem.power(u) > problem.power(best_u):
            best_u, best_end = u, end
    mix = problem.mix
    speeds = np.array([c.speed for c in mix.conditions])
    best_att = []
    for n in names:
        vals = [problem.worst(n, u)[0] for u in grid]
        k = int(np.argmin(vals))
        best_att.append((n, float(vals[k]), float(math.exp(grid[k]))))
    common = dict(
        feasible_intervals=tuple((math.exp(a), math.exp(b)) for a, b, _, _ in feasible),
        limit_intervals=tuple((n, tuple((math.exp(a), math.exp(b))
                                        for a, b, _, _ in _intervals(pieces, [n])))
                              for n in names),
        best_attainable=tuple(best_att),
        unconstrained_ohm=math.exp(u_free), unconstrained_power_W=problem.power(u_free),
        closed_form_ohm=closed_form_resistance(problem.transducer),
        bounds=bounds, n_grid=n_grid, vehicle=problem.vehicle,
        transducer=problem.transducer,
        mix=mix, limits=Limits(**{LIMITS[n][0]: v for n, v in problem.limits.items()}),
        weighting=problem.weighting,
    )
    if best_u is None:
        return ResistanceChoice(
            load_resistance_ohm=None, feasible=False, binding_constraint=None,
            binding_condition=None, power_electrical_W=None, efficiency=None,
            energy_per_km_Wh=None, performances=(), limit_values=(),
            conflicting_limits=_conflicts(pieces, names), at_range_bound=False,
            evaluations=problem.evaluations, limits_in=problem.limits_in, **common)
    perfs = problem.performances(best_u)
    shares = problem.shares
    p_e = float(shares @ [p.power_electrical_W for p in perfs])
    p_m = float(shares @ [p.power_mechanical_W for p in perfs])
    limit_values = []
    for n in names:
        values = [limit_value(n, perfs[k]) for k in problem.checked]
        j = int(np.argmax(values))
        limit_values.append((n, values[j], problem.limits[n],
                             mix.conditions[problem.checked[j]].label))
    binding_condition = None
    if best_end is not None:
        binding_condition = mix.conditions[problem.worst(best_end, best_u)[1]].label
    at_bound = False
    for edge, step in ((float(grid[0]), -1e-3), (float(grid[-1]), 1e-3)):
        if best_end is None and abs(best_u - edge) <= _SNAP:
            at_bound = problem.power(edge + step) > problem.power(edge)
    if at_bound:
        warnings.warn(f"the chosen load resistance {math.exp(best_u):.4g} Ohm is at the end of "
                      f"the search range {bounds[0]:.4g}-{bounds[1]:.4g} Ohm and the power still "
                      "grows beyond it: widen bounds", RuntimeWarning, stacklevel=3)
    return ResistanceChoice(
        load_resistance_ohm=math.exp(best_u), feasible=True, binding_constraint=best_end,
        binding_condition=binding_condition, power_electrical_W=p_e,
        efficiency=p_e / p_m, energy_per_km_Wh=p_e / float(shares @ speeds) * 1000.0 / 3600.0,
        performances=perfs, limit_values=tuple(limit_values), conflicting_limits=(),
        at_range_bound=at_bound, evaluations=problem.evaluations,
        limits_in=problem.limits_in, **common)


# ---------------------------------------------------------------------------------------------
# public selection functions


def select_for_mix(
    vehicle: QuarterCar | HalfCar,
    transducer: Transducer,
    mix: OperatingMix,
    *,
    limits: Limits | None = None,
    limits_in: Literal["every", "worst"] = "every",
    weighting: str | None = "iso2631",
    bounds: tuple[float, float] | None = None,
    n_grid: int | None = None,
    comfort_at: str | None = None,
) -> ResistanceChoice | AxleResistanceChoice:
    """One fixed R_e maximising the expected electrical power of an operating mix.

    Parameters
    ----------
    vehicle : QuarterCar or HalfCar
        A half car gets one R_e per axle (:func:`select_axle_resistances`).
    transducer : Transducer
        Its ``R_e``, if set, is ignored.
    mix : OperatingMix
    limits : Limits, optional
        Upper limits on indices; default none.
    limits_in : {"every", "worst"}
        Limits must hold in every condition of the mix, or only in the worst one (the
        condition of largest road intensity q). With one road cutoff throughout the mix
        every index scales with √q at fixed R_e, so both give the same answer; they differ
        when the conditions have different cutoffs.
    weighting : {"iso2631", "zuo-nayfeh", None}
        Comfort weighting (needed for a comfort limit).
    bounds : (float, float), optional
        Search range of R_e [Ohm]; default :func:`default_bounds`.
    n_grid : int, optional
        Points of the coarse sweep (log spaced), >= 5; default 61 (17 per axle for a half
        car).
    comfort_at : str, optional
        Half car only: where the comfort limit applies (:func:`select_axle_resistances`).

    Returns
    -------
    ResistanceChoice or AxleResistanceChoice
        With ``feasible=False`` and the conflicting limits named when no R_e meets them.

    Notes
    -----
    The objective is Σ t_i P_e,i (time shares t_i); energy per km is that over Σ t_i V_i, a
    constant of the mix, so it has the same maximiser and is reported alongside.
    """
    if isinstance(vehicle, (HalfCar, FullCar)):
        return select_axle_resistances(vehicle, transducer, mix, limits=limits,
                                       limits_in=limits_in, weighting=weighting,
                                       comfort_at=comfort_at, bounds=bounds,
                                       n_grid=17 if n_grid is None else n_grid)
    if comfort_at is not None:
        raise ParameterError(f"comfort_at applies to a vehicle with body points (a half car); "
                             f"got comfort_at={comfort_at!r} for a {type(vehicle).__name__}")
    return _select(_Evaluator(vehicle, transducer, weighting), mix, limits, limits_in, bounds,
                   61 if n_grid is None else n_grid)


def _select(evaluator: _Evaluator, mix: OperatingMix, limits: Limits | None, limits_in: str,
            bounds: tuple[float, float] | None, n_grid: int) -> ResistanceChoice:
    problem = _Problem(evaluator, mix, Limits() if limits is None else limits, limits_in)
    return _solve(problem, _check_bounds(bounds, evaluator.transducer), _check_grid(n_grid))


def select_load_resistance(
    vehicle: QuarterCar | HalfCar,
    transducer: Transducer,
    road: Road,
    speed: float,
    *,
    limits: Limits | None = None,
    weighting: str | None = "iso2631",
    bounds: tuple[float, float] | None = None,
    n_grid: int | None = None,
    comfort_at: str | None = None,
) -> ResistanceChoice | AxleResistanceChoice:
    """The R_e maximising electrical power at one condition, under optional limits.

    Parameters
    ----------
    road : Road
    speed : float
        Vehicle speed [m/s].
    vehicle, transducer, limits, weighting, bounds, n_grid, comfort_at
        As in :func:`select_for_mix` (limits on comfort, handling, 3σ stroke, RMS current and
        RMS voltage; the transducer's own ``R_e`` is ignored; a half car gets one R_e per
        axle).

    Returns
    -------
    ResistanceChoice or AxleResistanceChoice
        ``binding_constraint`` names the limit the answer sits on; ``feasible=False`` with
        ``conflicting_limits`` when no R_e of the range meets the limits.
    """
    return select_for_mix(vehicle, transducer, OperatingMix.single(road, speed), limits=limits,
                          weighting=weighting, bounds=bounds, n_grid=n_grid,
                          comfort_at=comfort_at)


def power_optimal_resistance(vehicle: QuarterCar | HalfCar, transducer: Transducer, road: Road,
                             speed: float, *, weighting: str | None = None,
                             bounds: tuple[float, float] | None = None,
                             n_grid: int | None = None
                             ) -> ResistanceChoice | AxleResistanceChoice:
    """The unconstrained power-optimal R_e of the exact model at one condition.

    Equal to :func:`closed_form_resistance` when L = 0 (measured to about 1e-8 relative; with
    L > 0 the Lyapunov solve is less well conditioned and R_e* repeats to about 1e-6).
    ``weighting=None`` by default: the power does not depend on it. ``n_grid`` defaults to 61
    (17 per axle for a half car, which gets one R_e per axle).
    """
    return select_load_resistance(vehicle, transducer, road, speed, weighting=weighting,
                                  bounds=bounds, n_grid=n_grid)


# ---------------------------------------------------------------------------------------------
# sweeps


#: Curves a sweep holds, key -> (index of the registry, factor): indices under their own
#: key, and 3 x stroke_rms_m as ``stroke_3sigma_m``.
_SWEEP_SOURCES: dict[str, tuple[str, float]] = {
    "power_electrical_W": ("power_electrical_W", 1.0),
    "efficiency": ("efficiency", 1.0),
    "comfort_weighted_rms_m_s2": ("comfort_weighted_rms_m_s2", 1.0),
    "handling_rms": ("handling_rms", 1.0),
    "stroke_3sigma_m": ("stroke_rms_m", 3.0),
    "current_rms_A": ("current_rms_A", 1.0),
    "voltage_rms_V": ("voltage_rms_V", 1.0),
}

#: Curves a sweep holds: key -> (label, unit), labels and units from the index registry.
SWEEP_CURVES: dict[str, tuple[str, str]] = {
    key: (_corner_spec(index).label if factor == 1.0
          else f"{factor:g} x {_corner_spec(index).label}", _corner_spec(index).unit)
    for key, (index, factor) in _SWEEP_SOURCES.items()
}


def _readonly(x: Any) -> np.ndarray:
    a = np.array(x, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ResistanceSweep:
    """Indices along a log sweep of R_e, for one condition or the worst of a mix.

    Attributes
    ----------
    load_resistance_ohm : numpy.ndarray
        Sweep points [Ohm] (read-only arrays throughout).
    curves : tuple of (key, array)
        ``power_electrical_W`` and ``efficiency`` are mix expectations; comfort, handling,
        ``stroke_3sigma_m``, current and voltage are the worst over the checked conditions
        (keys and units in :data:`SWEEP_CURVES`).
    feasible : numpy.ndarray of bool
        Every limit holds at the sweep point.
    limits : Limits
    choice : ResistanceChoice
        The selection on the same inputs (feasible band, chosen and unconstrained R_e).
    """

    load_resistance_ohm: np.ndarray
    curves: tuple[tuple[str, np.ndarray], ...]
    feasible: np.ndarray
    limits: Limits
    choice: ResistanceChoice

    def curve(self, key: str) -> np.ndarray:
        """The curve of ``key`` (see :data:`SWEEP_CURVES`)."""
        for k, v in self.curves:
            if k == key:
                return v
        raise ParameterError(f"sweep has no curve {key!r}; curves: "
                             f"{', '.join(k for k, _ in self.curves)}")

    def table(self) -> tuple[list[str], list[list[float]]]:
        """Header and rows (R_e first, then every curve, then feasible 0/1)."""
        keys = [k for k, _ in self.curves]
        header = ["load_resistance_ohm", *keys, "feasible"]
        rows = [[float(r), *[float(self.curve(k)[i]) for k in keys], int(self.feasible[i])]
                for i, r in enumerate(self.load_resistance_ohm)]
        return header, rows


def resistance_sweep(vehicle: QuarterCar, transducer: Transducer, mix: OperatingMix, *,
                     limits: Limits | None = None, limits_in: Literal["every", "worst"] = "every",
                     weighting: str | None = "iso2631",
                     bounds: tuple[float, float] | None = None, n: int = 121,
                     n_grid: int = 61) -> ResistanceSweep:
    """Sweep R_e over ``bounds`` (``n`` log-spaced points [Ohm]) and select on the same inputs.

    A single condition is ``OperatingMix.single(road, speed)``. With ``n - 1`` a multiple of
    ``n_grid - 1`` the sweep reuses the selection's evaluations.
    """
    return _sweep(_Evaluator(vehicle, transducer, weighting), mix, limits, limits_in, bounds,
                  n, n_grid)


def _sweep(evaluator: _Evaluator, mix: OperatingMix, limits: Limits | None, limits_in: str,
           bounds: tuple[float, float] | None, n: int, n_grid: int) -> ResistanceSweep:
    limits = Limits() if limits is None else limits
    choice = _select(evaluator, mix, limits, limits_in, bounds, n_grid)
    problem = _Problem(evaluator, mix, limits, limits_in)
    us = np.linspace(math.log(choice.bounds[0]), math.log(choice.bounds[1]), _check_grid(n))
    rows: dict[str, list[float]] = {k: [] for k in SWEEP_CURVES}
    feasible = []
    for u in us:
        p_e = problem.power(u)
        rows["power_electrical_W"].append(p_e)
        rows["efficiency"].append(p_e / problem.expected("power_mechanical_W", u))
        for key, (index, factor) in _SWEEP_SOURCES.items():
            if key in ("power_electrical_W", "efficiency"):
                continue
            values = [evaluator.value(u, mix.conditions[k], index) for k in problem.checked]
            rows[key].append(math.nan if values[0] is None else factor * max(values))
        feasible.append(all(problem.feasible(u).values()))
    curves = tuple((k, _readonly(v)) for k, v in rows.items()
                   if not all(math.isnan(x) for x in v))
    flags = np.array(feasible, dtype=bool)
    flags.setflags(write=False)
    return ResistanceSweep(load_resistance_ohm=_readonly(np.exp(us)), curves=curves,
                           feasible=flags, limits=limits, choice=choice)


# ---------------------------------------------------------------------------------------------
# schedules


@dataclass(frozen=True)
class ResistanceSchedule:
    """The best R_e per condition (what a converter could switch), against one fixed R_e.

    Attributes
    ----------
    per_condition : tuple of ResistanceChoice
        One single-condition choice per condition of the mix, in its order.
    fixed : ResistanceChoice
        The best single R_e for the whole mix (limits in every condition).
    time_shares : numpy.ndarray
        Time share of each condition [-].
    feasible : bool
        Every condition has a feasible R_e.
    scheduled_power_W, fixed_power_W : float or None
        Expected electrical power per corner [W]; None where infeasible.
    gain_W, gain_fraction : float or None
        Scheduled minus fixed [W], and that over fixed [-].
    scheduled_energy_per_km_Wh, fixed_energy_per_km_Wh : float or None
        Energy per km driven per corner [Wh/km].
    """

    per_condition: tuple[ResistanceChoice, ...]
    fixed: ResistanceChoice
    time_shares: np.ndarray
    feasible: bool
    scheduled_power_W: float | None
    fixed_power_W: float | None
    gain_W: float | None
    gain_fraction: float | None
    scheduled_energy_per_km_Wh: float | None
    fixed_energy_per_km_Wh: float | None

    HEADER = ("condition", "road", "road_intensity_q_m2_s", "speed_mph", "time_share",
              "distance_share", "load_resistance_ohm", "power_electrical_W", "efficiency",
              "binding_constraint", "feasible", "fixed_load_power_W")

    def table(self) -> tuple[list[str], list[list[Any]]]:
        """Header and one row per condition (the table a converter would apply)."""
        mix = self.fixed.mix
        d = mix.distance_shares()
        fixed = self.fixed.performances
        rows = []
        for k, (c, ch) in enumerate(zip(mix.conditions, self.per_condition)):
            rows.append([c.label, c.road.label, c.intensity, to_mph(c.speed),
                         float(self.time_shares[k]), float(d[k]),
                         ch.load_resistance_ohm, ch.power_electrical_W, ch.efficiency,
                         ch.binding_constraint or "", int(ch.feasible),
                         fixed[k].power_electrical_W if fixed else None])
        return list(self.HEADER), rows

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (rows of :meth:`table`, the fixed choice's key numbers)."""
        header, rows = self.table()
        return {"table": [dict(zip(header, r)) for r in rows], "feasible": self.feasible,
                "fixed_load_resistance_ohm": self.fixed.load_resistance_ohm,
                "fixed_binding_constraint": self.fixed.binding_constraint,
                "fixed_binding_condition": self.fixed.binding_condition,
                "scheduled_power_W": self.scheduled_power_W, "fixed_power_W": self.fixed_power_W,
                "gain_W": self.gain_W, "gain_fraction": self.gain_fraction,
                "scheduled_energy_per_km_Wh": self.scheduled_energy_per_km_Wh,
                "fixed_energy_per_km_Wh": self.fixed_energy_per_km_Wh, "per": "corner"}


def schedule_resistance(vehicle: QuarterCar, transducer: Transducer, mix: OperatingMix, *,
                        limits: Limits | None = None, weighting: str | None = "iso2631",
                        bounds: tuple[float, float] | None = None, n_grid: int = 61,
                        progress: Callable[[int, int, str], None] | None = None
                        ) -> ResistanceSchedule:
    """Best R_e for each condition of ``mix`` and the energy gained over the best fixed R_e.

    Parameters
    ----------
    vehicle, transducer, mix, limits, weighting, bounds, n_grid
        As in :func:`select_for_mix`; limits hold in every condition.
    progress : callable, optional
        Called as ``progress(k, n, label)`` before condition k of n (e.g. to print to stderr).

    Returns
    -------
    ResistanceSchedule
    """
    return _schedule(_Evaluator(vehicle, transducer, weighting), mix, limits, bounds, n_grid,
                     progress)


def _schedule(evaluator: _Evaluator, mix: OperatingMix, limits: Limits | None,
              bounds: tuple[float, float] | None, n_grid: int,
              progress: Callable[[int, int, str], None] | None,
              fixed: ResistanceChoice | None = None) -> ResistanceSchedule:
    if fixed is None:  # first: its sweep evaluates every condition on the common grid
        fixed = _select(evaluator, mix, limits, "every", bounds, n_grid)
    per = []
    n = len(mix.conditions)
    for k, c in enumerate(mix.conditions):
        if progress is not None:
            progress(k + 1, n, c.label)
        per.append(_select(evaluator, OperatingMix(conditions=(c,)), limits, "every",
                           fixed.bounds, n_grid))
    return _schedule_of(ResistanceSchedule, per, fixed, mix)


def _schedule_of(cls: type, per: list[Any], fixed: Any, mix: OperatingMix) -> Any:
    """A schedule (``ResistanceSchedule`` or ``AxleResistanceSchedule``) from the per-condition
    choices and the fixed one: time-weighted powers, the gain and the energy per km."""
    t = mix.time_shares()
    ok = all(ch.feasible for ch in per)
    sched = float(t @ [ch.power_electrical_W for ch in per]) if ok else None
    fixed_p = fixed.power_electrical_W
    gain = sched - fixed_p if (sched is not None and fixed_p is not None) else None
    return cls(
        per_condition=tuple(per), fixed=fixed, time_shares=_readonly(t), feasible=ok,
        scheduled_power_W=sched, fixed_power_W=fixed_p, gain_W=gain,
        gain_fraction=gain / fixed_p if gain is not None and fixed_p > 0 else None,
        scheduled_energy_per_km_Wh=(sched / mix.mean_speed() / 3.6 if sched is not None
                                    else None),
        fixed_energy_per_km_Wh=fixed.energy_per_km_Wh)


@dataclass(frozen=True)
class ResistanceAnalysis:
    """A sweep and a schedule computed together (one set of model evaluations).

    Attributes
    ----------
    sweep : ResistanceSweep
        Curves against R_e and the fixed choice (``sweep.choice``).
    schedule : ResistanceSchedule
        Best R_e per condition against that fixed choice.
    """

    sweep: ResistanceSweep
    schedule: ResistanceSchedule

    @property
    def choice(self) -> ResistanceChoice:
        """The fixed choice for the whole mix."""
        return self.sweep.choice


def analyse_resistance(vehicle: QuarterCar, transducer: Transducer, mix: OperatingMix, *,
                       limits: Limits | None = None,
                       limits_in: Literal["every", "worst"] = "every",
                       weighting: str | None = "iso2631",
                       bounds: tuple[float, float] | None = None, n: int = 121,
                       n_grid: int = 61,
                       progress: Callable[[int, int, str], None] | None = None
                       ) -> ResistanceAnalysis:
    """:func:`resistance_sweep` and :func:`schedule_resistance` sharing their evaluations.

    The schedule's fixed R_e is the sweep's choice (with ``limits_in``).
    """
    evaluator = _Evaluator(vehicle, transducer, weighting)
    sweep = _sweep(evaluator, mix, limits, limits_in, bounds, n, n_grid)
    schedule = _schedule(evaluator, mix, limits, sweep.choice.bounds, n_grid, progress,
                         fixed=sweep.choice)
    return ResistanceAnalysis(sweep=sweep, schedule=schedule)


# ---------------------------------------------------------------------------------------------
# inductance


@dataclass(frozen=True)
class InductanceDeparture:
    """How the power-optimal R_e moves with the coil inductance L.

    Attributes
    ----------
    inductance_H : numpy.ndarray
        Coil inductances [H].
    optimal_ohm : numpy.ndarray
        Power-optimal R_e of the exact model at each L [Ohm].
    optimal_power_W : numpy.ndarray
        Electrical power there [W].
    closed_form_ohm : float
        The L = 0 closed form [Ohm].
    power_at_closed_form_W : numpy.ndarray
        Electrical power if R_e is set to the closed form instead [W].
    relative_shift, power_loss_fraction : numpy.ndarray
        optimal_ohm / closed_form_ohm - 1 [-] and 1 - power_at_closed_form / optimal_power [-].
    condition : OperatingCondition
    transducer : Transducer
        The transducer whose L was varied.
    """

    inductance_H: np.ndarray
    optimal_ohm: np.ndarray
    optimal_power_W: np.ndarray
    closed_form_ohm: float
    power_at_closed_form_W: np.ndarray
    relative_shift: np.ndarray
    power_loss_fraction: np.ndarray
    condition: OperatingCondition
    transducer: Transducer


def inductance_departure(vehicle: QuarterCar, transducer: Transducer, road: Road, speed: float,
                         inductances: Sequence[float], *,
                         bounds: tuple[float, float] | None = None,
                         n_grid: int = 41) -> InductanceDeparture:
    """Power-optimal R_e of the exact model for each coil inductance [H] in ``inductances``.

    Examples
    --------
    >>> import regenopt as ro
    >>> d = inductance_departure(ro.get_vehicle("zuo2013-midsize"),
    ...                          ro.TRANSDUCER_PRESETS["ref-ballscrew"],
    ...                          ro.Road.iso8608_class("C"), ro.mph(60), [0.0, 2e-3])
    >>> bool(abs(d.relative_shift[0]) < 1e-6)         # L = 0: the closed form
    True
    >>> round(100 * float(d.relative_shift[1]), 3)     # L = 2 mH moves R_e* up by [%]
    0.053
    """
    if not isinstance(vehicle, QuarterCar):
        raise ParameterError(f"inductance_departure is for a QuarterCar; got "
                             f"{type(vehicle).__name__}")
    r_cf = closed_form_resistance(transducer)
    opt, p_opt, p_cf = [], [], []
    for L in inductances:
        t = replace(transducer, L=L, R_e=None)
        ch = power_optimal_resistance(vehicle, t, road, speed, bounds=bounds, n_grid=n_grid)
        opt.append(ch.load_resistance_ohm)
        p_opt.append(ch.power_electrical_W)
        p_cf.append(evaluate(vehicle, t.with_load(r_cf), road, speed,
                             weighting=None).power_electrical_W)
    opt_a, p_a, cf_a = np.array(opt), np.array(p_opt), np.array(p_cf)
    return InductanceDeparture(
        inductance_H=_readonly(inductances), optimal_ohm=_readonly(opt_a),
        optimal_power_W=_readonly(p_a), closed_form_ohm=r_cf,
        power_at_closed_form_W=_readonly(cf_a), relative_shift=_readonly(opt_a / r_cf - 1.0),
        power_loss_fraction=_readonly(1.0 - cf_a / p_a),
        condition=OperatingCondition(road=road, speed=speed), transducer=transducer)



# ---------------------------------------------------------------------------------------------
# one R_e per axle (half car)

#: Limit names on the half car: per-corner limits are checked at every corner
#: (``front.stroke_3sigma``, ``rear.stroke_3sigma``); the comfort limit at the CG
#: (``comfort``) or at a named body point (``driver.comfort``).
COMFORT_AT_CG = "cg"

_ACTIVE = 1e-7       # a limit whose margin is within this (relative) of zero binds
_NEAR = 1e-4         # limits this close to binding after SLSQP start as equalities of the polish
_FEAS_TOL = 1e-9     # margins up to this count as met (the optimiser lands on the boundary)
_FD_GRAD = 1e-6      # central-difference step (in u) of the gradients given to SLSQP


_AXLES = ("front", "rear")


def _axle_transducers(vehicle: HalfCar | FullCar, transducer: Any) -> dict[str, Transducer]:
    if isinstance(transducer, Mapping):
        if set(transducer) != set(_AXLES):
            raise ParameterError("per-axle transducers need exactly the keys "
                                 f"{', '.join(_AXLES)}; got "
                                 f"{', '.join(sorted(map(str, transducer))) or 'none'}")
        items = {c: transducer[c] for c in _AXLES}
    else:
        items = {c: transducer for c in _AXLES}
    for c, t in items.items():
        if not isinstance(t, Transducer):
            raise ParameterError(f"the load resistance is chosen for a Transducer; got "
                                 f"{type(t).__name__} at the {c} axle")
    return {c: t if t.R_e is None else t.with_load(None) for c, t in items.items()}


def _axle_bounds(bounds: Any, transducers: Mapping[str, Transducer]
                 ) -> dict[str, tuple[float, float]]:
    if isinstance(bounds, Mapping):
        if set(bounds) != set(transducers):
            raise ParameterError("per-axle bounds need exactly the keys "
                                 f"{', '.join(transducers)}; got "
                                 f"{', '.join(sorted(map(str, bounds))) or 'none'}")
        return {c: _check_bounds(bounds[c], t) for c, t in transducers.items()}
    return {c: _check_bounds(bounds, t) for c, t in transducers.items()}


def _check_comfort_at(vehicle: HalfCar | FullCar, comfort_at: str | None) -> str:
    points = list(vehicle.point_positions)
    if comfort_at is None:
        return "driver" if "driver" in points else COMFORT_AT_CG
    if comfort_at != COMFORT_AT_CG and comfort_at not in points:
        raise ParameterError(f"comfort_at must be {COMFORT_AT_CG!r} (the CG) or a body point "
                             f"of the vehicle ({', '.join(points) or 'none'}); got "
                             f"{comfort_at!r}")
    return comfort_at


class _AxleEvaluator:
    """Vehicle indices of the half car (or full car) with loads e^u (u per axle; both sides of
    a full car's axle share it) in a condition (internal).

    The wheelbase delay (a + b)/V depends on the speed, so one reference evaluation per
    (speed, road cutoff) at q_ref gives every condition of that speed exactly (mean squares
    are proportional to q); the full :class:`~regenopt.h2.VehiclePerformance` of a condition is
    evaluated directly.
    """

    def __init__(self, vehicle: HalfCar | FullCar, transducer: Any, weighting: str | None
                 ) -> None:
        if not isinstance(vehicle, (HalfCar, FullCar)):
            raise ParameterError(f"vehicle must be a HalfCar or a FullCar; got "
                                 f"{type(vehicle).__name__}")
        self.vehicle = vehicle
        #: the axles (one R_e each) and the corners where limits hold
        self.corners: tuple[str, ...] = _AXLES
        self.limit_corners: tuple[str, ...] = tuple(vehicle.corner_names)
        self.transducers = _axle_transducers(vehicle, transducer)
        self.weighting = weighting
        self._base: dict[Any, tuple[dict[str, float | None], float]] = {}
        self._full: dict[Any, Any] = {}
        self.evaluations = 0

    def _suspension(self, u: Sequence[float]) -> dict[str, Transducer]:
        per_axle = {c: self.transducers[c].with_load(math.exp(float(x)))
                    for c, x in zip(self.corners, u)}
        return {c: per_axle[c.split("_", 1)[0]] for c in self.limit_corners}

    @staticmethod
    def _key(u: Sequence[float]) -> tuple[float, ...]:
        return tuple(round(float(x), 13) for x in u)

    def value(self, u: Sequence[float], condition: OperatingCondition, name: str
              ) -> float | None:
        """Flat index ``name`` (``power_electrical_W``, ``front.stroke_rms_m``, ...)."""
        key = (self._key(u), condition.road.cutoff, condition.speed)
        if key not in self._base:
            self.evaluations += 1
            perf = evaluate(self.vehicle, self._suspension(u),
                            Road.iso8608(1e-4, cutoff=condition.road.cutoff), condition.speed,
                            weighting=self.weighting)
            self._base[key] = (perf.flat(), perf.road_intensity_q)
        flat, q_ref = self._base[key]
        if name not in flat:
            raise ParameterError(f"index {name!r} is not an index of this vehicle; indices: "
                                 f"{', '.join(flat)}")
        v = flat[name]
        if v is None:
            return None
        return float(v) * (condition.intensity / q_ref) ** _q_exponent(name)

    def performance(self, u: Sequence[float], condition: OperatingCondition) -> Any:
        """Every index of ``condition`` at the loads e^u, from its own model evaluation."""
        key = (self._key(u), condition)
        if key not in self._full:
            self.evaluations += 1
            self._full[key] = evaluate(self.vehicle, self._suspension(u), condition.road,
                                       condition.speed, weighting=self.weighting)
        return self._full[key]


class _AxleProblem:
    """Total electrical power of the two axles and the limit margins (internal)."""

    def __init__(self, evaluator: _AxleEvaluator, mix: OperatingMix, limits: Limits,
                 limits_in: str, comfort_at: str | None) -> None:
        if limits_in not in ("every", "worst"):
            raise ParameterError(f"limits_in must be 'every' or 'worst'; got {limits_in!r}")
        if not isinstance(limits, Limits):
            raise ParameterError(f"limits must be a Limits; got {type(limits).__name__}")
        if not isinstance(mix, OperatingMix):
            raise ParameterError(f"mix must be an OperatingMix; got {type(mix).__name__}")
        if limits.max_comfort is not None and evaluator.weighting is None:
            raise ParameterError("a comfort limit (max_comfort) needs a comfort weighting; "
                                 "got weighting=None")
        self.evaluator = evaluator
        self.corners = evaluator.corners
        self.comfort_at = _check_comfort_at(evaluator.vehicle, comfort_at)
        self.mix = mix
        self.limits_in = limits_in
        self.limits = limits.active()
        self.shares = mix.time_shares()
        q = [c.intensity for c in mix.conditions]
        self.checked = (tuple(range(len(q))) if limits_in == "every"
                        else (int(np.argmax(q)),))
        # (instance name, limit name, flat index, factor)
        self.instances: list[tuple[str, str, str, float]] = []
        for name in self.limits:
            _, index, factor, _, _ = LIMITS[name]
            if name == "comfort":
                at = "" if self.comfort_at == COMFORT_AT_CG else f"{self.comfort_at}."
                self.instances.append((f"{at}{name}", name, f"{at}{index}", factor))
            else:
                self.instances += [(f"{c}.{name}", name, f"{c}.{index}", factor)
                                   for c in evaluator.limit_corners]
        self._spec = {inst: (name, flat, factor) for inst, name, flat, factor in self.instances}

    @property
    def evaluations(self) -> int:
        return self.evaluator.evaluations

    @property
    def names(self) -> list[str]:
        return [inst for inst, _, _, _ in self.instances]

    def limit_of(self, inst: str) -> float:
        return self.limits[self._spec[inst][0]]

    def expected(self, index: str, u: Sequence[float]) -> float:
        return float(self.shares @ [self.evaluator.value(u, c, index)
                                    for c in self.mix.conditions])

    def power(self, u: Sequence[float]) -> float:
        """Expected (time-weighted) total electrical power of the vehicle [W]."""
        return self.expected("power_electrical_W", u)

    def worst(self, inst: str, u: Sequence[float]) -> tuple[float, int]:
        name, flat, factor = self._spec[inst]
        values = []
        for k in self.checked:
            v = self.evaluator.value(u, self.mix.conditions[k], flat)
            if v is None:
                raise ParameterError(f"limit {inst!r} ({LIMITS[name][3]}) needs index "
                                     f"{flat!r}, which this evaluation lacks")
            values.append(factor * v)
        j = int(np.argmax(values))
        return values[j], self.checked[j]

    def margin(self, inst: str, u: Sequence[float]) -> float:
        return self.worst(inst, u)[0] / self.limit_of(inst) - 1.0

    def margins(self, u: Sequence[float]) -> np.ndarray:
        return np.array([self.margin(n, u) for n in self.names], dtype=float)


def _gradient(fun: Callable[[np.ndarray], float], u: np.ndarray, lo: np.ndarray,
              hi: np.ndarray, h: float = _FD_GRAD) -> np.ndarray:
    """Central differences of ``fun`` at ``u`` (one-sided at the box)."""
    g = np.zeros(len(u))
    for i in range(len(u)):
        e = np.zeros(len(u))
        e[i] = h
        a, b = np.clip(u - e, lo, hi), np.clip(u + e, lo, hi)
        g[i] = (fun(b) - fun(a)) / (b[i] - a[i])
    return g


def _maximise_axles(problem: _AxleProblem, start: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    scale: float, constrained: bool) -> np.ndarray:
    """SLSQP on u = ln R_e per axle from ``start`` (a grid point), then Newton steps on
    central differences at an interior maximum where no limit binds."""

    def objective(u: np.ndarray) -> float:
        return -problem.power(u) / scale

    constraints = []
    if constrained:
        for inst in problem.names:
            constraints.append({
                "type": "ineq",
                "fun": lambda u, n=inst: -problem.margin(n, u),
                "jac": lambda u, n=inst: -_gradient(lambda v: problem.margin(n, v), u, lo, hi),
            })
    res = scipy.optimize.minimize(
        objective, start, jac=lambda u: _gradient(objective, u, lo, hi), method="SLSQP",
        bounds=list(zip(lo, hi)), constraints=constraints,
        options={"ftol": 1e-10, "maxiter": 100})
    u = np.clip(np.asarray(res.x, dtype=float), lo, hi)
    start = np.asarray(start, dtype=float)
    if constrained and problem.names and problem.margins(u).max() > _FEAS_TOL:
        # SLSQP meets its constraints only to its own tolerance: go back along the segment
        # from the (feasible) start to the first limit crossing, to |dt| <= 1e-14
        def worst(t: float) -> float:
            return float(problem.margins(start + t * (u - start)).max())

        if worst(0.0) <= 0.0:
            t = scipy.optimize.brentq(worst, 0.0, 1.0, xtol=1e-14)
            while worst(t) > 0.0 and t > 0.0:
                t = max(t - 1e-14, 0.0)
            u = start + t * (u - start)
    ok = not constrained or not problem.names or problem.margins(u).max() <= _FEAS_TOL
    if not (ok and problem.power(u) >= problem.power(start)):
        u = start
    # Newton polish (as in the one-dimensional search: comparing values pins a flat maximum
    # only to about 1e-6): Newton-KKT steps on central differences, the limits that bind
    # (margin within _ACTIVE of zero) held as equalities, the rest of the box interior
    return _polish_axles(problem, u, lo, hi, constrained)


def _polish_axles(problem: _AxleProblem, u: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                  constrained: bool) -> np.ndarray:
    """Newton-KKT steps (central differences, step h = _FD_STEP) from SLSQP's answer.

    The limits within _NEAR of binding are held as equalities; one whose multiplier has the
    wrong sign (the power pulls away from it) is released. Returns the last iterate that meets
    every limit (to _FEAS_TOL).
    """
    names = problem.names if constrained else []
    h = _FD_STEP
    if np.any(u - lo <= 3 * h) or np.any(hi - u <= 3 * h):
        return u  # on (or next to) the box: leave SLSQP's answer
    margins = problem.margins(u) if names else np.zeros(0)
    active = [n for n, m in zip(names, margins) if m >= -_NEAR]
    best = u
    for _ in range(5):
        if np.any(u - lo <= 3 * h) or np.any(hi - u <= 3 * h):
            break
        p = {(i, j): problem.power(u + h * np.array([i, j])) for i in (-1, 0, 1)
             for j in (-1, 0, 1)}
        g = np.array([p[1, 0] - p[-1, 0], p[0, 1] - p[0, -1]]) / (2 * h)
        H = np.array([[p[1, 0] - 2 * p[0, 0] + p[-1, 0],
                       (p[1, 1] - p[1, -1] - p[-1, 1] + p[-1, -1]) / 4.0],
                      [0.0, p[0, 1] - 2 * p[0, 0] + p[0, -1]]]) / h**2
        H[1, 0] = H[0, 1]
        grads = {n: _gradient(lambda v, n=n: problem.margin(n, v), u, lo, hi) for n in active}
        step = None
        while len(active) <= len(u):
            k = len(active)
            J = np.array([grads[n] for n in active]).reshape(k, len(u))
            c = np.array([problem.margin(n, u) for n in active])
            K = np.block([[H, J.T], [J, np.zeros((k, k))]])
            try:
                sol = np.linalg.solve(K, np.concatenate([-g, -c]))
            except np.linalg.LinAlgError:
                break
            lam = sol[len(u):]
            if k and lam.max() > 0.0:  # multiplier of the wrong sign: release that limit
                del active[int(np.argmax(lam))]
                continue
            step = sol[:len(u)]
            break
        if step is None or not np.all(np.isfinite(step)) or np.max(np.abs(step)) > 100 * h:
            break
        trial = u + step
        worst = problem.margins(trial).max() if names else 0.0
        if worst > 1e-6:
            break
        if problem.power(trial) < problem.power(best) - 1e-9 * abs(problem.power(best)):
            break  # power noise is ~1e-11 relative; a real loss means Newton went astray
        u = trial
        if worst <= _FEAS_TOL:
            best = u
        if np.max(np.abs(step)) < 1e-8:  # below the noise of the power's differences
            break
    return best


@dataclass(frozen=True)
class AxleResistanceChoice:
    """One load resistance per axle of a half car and everything needed to trust it.

    Attributes
    ----------
    load_resistance_ohm : mapping of str to float, or None
        Chosen R_e per axle, ``{"front": .., "rear": ..}`` [Ohm]; None when infeasible.
    feasible : bool
    binding_constraint : str or None
        The limit the answer sits on, named with its corner (``rear.stroke_3sigma``) or body
        point (``driver.comfort``; ``comfort`` at the CG); when several bind, the first in the
        order of :data:`LIMITS` and of the corners (front before rear).
    binding_constraints : tuple of str
        Every limit that binds at the answer.
    binding_condition : str or None
        Label of the condition where ``binding_constraint`` binds.
    power_electrical_W : float or None
        Expected (time-weighted) total electrical power of the vehicle's axles [W].
    corner_power_electrical_W : mapping of str to float, or None
        The same per axle [W].
    efficiency : float or None
        Expected total electrical power / expected total mechanical power [-].
    energy_per_km_Wh : float or None
        Electrical energy per km driven, both axles [Wh/km].
    performances : tuple of VehiclePerformance
        Every index in every condition at the answer (empty if infeasible).
    limit_values : tuple of (limit, worst value, limit value, condition label)
        Each active limit at every corner (or point) at the answer.
    conflicting_limits : tuple of tuple of str
        When infeasible: the smallest sets of limits no grid point satisfies together.
    best_attainable : tuple of (limit, smallest worst value on the grid, {axle: R_e [Ohm]})
    unconstrained_ohm : mapping of str to float
        Power optimum over the box without limits [Ohm]; ``unconstrained_power_W`` its power.
    closed_form_ohm : mapping of str to float
        :func:`closed_form_resistance` of each axle's transducer [Ohm].
    at_range_bound : bool
        The answer is on the box where the power still grows outward: widen ``bounds``.
    bounds : mapping of str to (float, float)
        Search range per axle [Ohm]; ``n_grid`` points per axle; ``evaluations``.
    grid_ohm : tuple of numpy.ndarray
        The coarse grid of each axle [Ohm] (front, rear).
    grid_power_W, grid_feasible : numpy.ndarray
        Expected total electrical power [W] and every-limit-met flags on the grid,
        indexed [front, rear] (read-only).
    vehicle, transducers, mix, limits, limits_in, weighting, comfort_at
        The inputs (transducers without load).
    """

    load_resistance_ohm: Mapping[str, float] | None
    feasible: bool
    binding_constraint: str | None
    binding_constraints: tuple[str, ...]
    binding_condition: str | None
    power_electrical_W: float | None
    corner_power_electrical_W: Mapping[str, float] | None
    efficiency: float | None
    energy_per_km_Wh: float | None
    performances: tuple[Any, ...]
    limit_values: tuple[tuple[str, float, float, str], ...]
    conflicting_limits: tuple[tuple[str, ...], ...]
    best_attainable: tuple[tuple[str, float, Mapping[str, float]], ...]
    unconstrained_ohm: Mapping[str, float]
    unconstrained_power_W: float
    closed_form_ohm: Mapping[str, float]
    at_range_bound: bool
    bounds: Mapping[str, tuple[float, float]]
    n_grid: int
    evaluations: int
    grid_ohm: tuple[np.ndarray, ...]
    grid_power_W: np.ndarray
    grid_feasible: np.ndarray
    vehicle: HalfCar | FullCar
    transducers: Mapping[str, Transducer]
    mix: OperatingMix
    limits: Limits
    limits_in: str
    weighting: str | None
    comfort_at: str

    @property
    def performance(self) -> Any:
        """The performance of a single-condition choice (first condition of a mix)."""
        return self.performances[0] if self.performances else None

    def summary(self) -> str:
        """A few lines for a terminal."""
        lines = []
        if self.feasible:
            r = self.load_resistance_ohm
            per = self.corner_power_electrical_W
            lines.append("load resistances R_e = " + ", ".join(
                f"{r[c]:.6g} Ohm ({c})" for c in r) + f": electrical power "
                f"{self.power_electrical_W:.5g} W (" + " + ".join(
                f"{c} {per[c]:.5g} W" for c in per) + f"), efficiency {self.efficiency:.4f}")
            if self.binding_constraint:
                where = (f" in {self.binding_condition}" if len(self.mix.conditions) > 1
                         else "")
                lines.append("binding constraint: " + ", ".join(
                    f"{n} ({LIMITS[n.rsplit('.', 1)[-1]][3]})"
                    for n in self.binding_constraints) + where)
            elif self.limits.active():
                lines.append("binding constraint: none (the power optimum meets every limit)")
        else:
            lines.append("no pair of load resistances in " + ", ".join(
                f"{lo:.4g}-{hi:.4g} Ohm ({c})" for c, (lo, hi) in self.bounds.items())
                + " meets the limits")
            lines.append("conflicting limits: " + "; ".join(
                " + ".join(s) for s in self.conflicting_limits))
            for name, value, at in self.best_attainable:
                unit = LIMITS[name.rsplit(".", 1)[-1]][4]
                lines.append(f"  {name}: at best {value:.5g} {unit} (R_e = " + ", ".join(
                    f"{at[c]:.4g} Ohm {c}" for c in at) + ")")
        if self.at_range_bound:
            lines.append("warning: the answer is at the end of the search range; widen bounds")
        lines.append("unconstrained power optimum: R_e = " + ", ".join(
            f"{self.unconstrained_ohm[c]:.6g} Ohm ({c})" for c in self.unconstrained_ohm)
            + f", {self.unconstrained_power_W:.5g} W; closed form (L = 0): " + ", ".join(
            f"{self.closed_form_ohm[c]:.6g} Ohm ({c})" for c in self.closed_form_ohm))
        return "\n".join(lines)

    def __repr__(self) -> str:
        n = len(self.mix.conditions)
        where = f"{n} conditions" if n > 1 else self.mix.conditions[0].label
        if not self.feasible or self.load_resistance_ohm is None:
            conflict = "; ".join(" + ".join(c) for c in self.conflicting_limits) or "-"
            return f"AxleResistanceChoice(infeasible, {where}: conflicting limits {conflict})"
        ohms = ", ".join(f"{c}={v:.4g}" for c, v in self.load_resistance_ohm.items())
        binding = self.binding_constraint or "none (power optimum)"
        return (f"AxleResistanceChoice(R_e {ohms} Ohm, {where}: "
                f"power_electrical_W={self.power_electrical_W:.4g} W (vehicle), "
                f"binding {binding})")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready record: ``load_resistance_ohm`` is ``{"front": .., "rear": ..}``."""
        perf = self.performance
        return {
            "load_resistance_ohm": (None if self.load_resistance_ohm is None
                                    else dict(self.load_resistance_ohm)),
            "power_electrical_W": self.power_electrical_W,
            "corner_power_electrical_W": (None if self.corner_power_electrical_W is None
                                          else dict(self.corner_power_electrical_W)),
            "efficiency": self.efficiency,
            "binding_constraint": self.binding_constraint,
            "binding_constraints": list(self.binding_constraints),
            "binding_condition": self.binding_condition,
            "feasible": self.feasible,
            "energy_per_km_Wh": self.energy_per_km_Wh,
            "indices": perf.as_dict() if perf is not None and len(self.performances) == 1
            else None,
            "per_condition": [{"label": c.label, **p.as_dict()}
                              for c, p in zip(self.mix.conditions, self.performances)],
            "limit_values": [{"limit": n, "value": v, "max": m, "condition": c,
                              "unit": LIMITS[n.rsplit(".", 1)[-1]][4]}
                             for n, v, m, c in self.limit_values],
            "conflicting_limits": [list(s) for s in self.conflicting_limits],
            "best_attainable": [{"limit": n, "value": v, "at_load_resistance_ohm": dict(r)}
                                for n, v, r in self.best_attainable],
            "unconstrained": {"load_resistance_ohm": dict(self.unconstrained_ohm),
                              "power_electrical_W": self.unconstrained_power_W},
            "closed_form_load_resistance_ohm": dict(self.closed_form_ohm),
            "closed_form_note": "sqrt(R^2 + R M^2 k_e k_t/(c_p + c_0)), exact for L = 0 "
                                "(a quarter car's optimum; the half car's axles interact "
                                "through the body)",
            "at_range_bound": self.at_range_bound,
            "search": {"bounds_ohm": {c: list(b) for c, b in self.bounds.items()},
                       "n_grid": self.n_grid, "evaluations": self.evaluations,
                       "variable": "ln R_e per axle",
                       "method": "grid, then SLSQP from the best feasible grid point"},
            "limits": self.limits.describe(),
            "limits_apply": "per corner (stroke, current, voltage, handling); comfort at "
                            + ("the CG" if self.comfort_at == COMFORT_AT_CG
                               else f"the body point {self.comfort_at!r}"),
            "comfort_at": self.comfort_at,
            "limits_in": self.limits_in,
            "weighting": self.weighting,
            "mix": self.mix.describe(),
            "vehicle": asdict(self.vehicle),
            "transducer": {c: asdict(t) for c, t in self.transducers.items()},
            "per": "vehicle",
        }


def _solve_axles(problem: _AxleProblem, bounds: Mapping[str, tuple[float, float]],
                 n_grid: int) -> AxleResistanceChoice:
    corners = problem.corners
    lo = np.array([math.log(bounds[c][0]) for c in corners])
    hi = np.array([math.log(bounds[c][1]) for c in corners])
    axes = [np.linspace(lo[i], hi[i], n_grid) for i in range(len(corners))]
    points = [np.array([a, b]) for a in axes[0] for b in axes[1]]
    power = np.array([problem.power(u) for u in points])
    names = problem.names
    margins = (np.array([problem.margins(u) for u in points]) if names
               else np.zeros((len(points), 0)))
    ok = np.all(margins <= 0.0, axis=1)
    scale = max(float(np.max(np.abs(power))), 1e-300)
    u_free = _maximise_axles(problem, points[int(np.argmax(power))], lo, hi, scale,
                             constrained=False)
    r_of = lambda u: {c: math.exp(float(x)) for c, x in zip(corners, u)}  # noqa: E731
    best_att = []
    for j, n in enumerate(names):
        k = int(np.argmin(margins[:, j]))
        best_att.append((n, float((margins[k, j] + 1.0) * problem.limit_of(n)),
                         FrozenMapping(r_of(points[k]))))
    grid_power = power.reshape(n_grid, n_grid).copy()
    grid_ok = ok.reshape(n_grid, n_grid).copy()
    for a in (grid_power, grid_ok):
        a.setflags(write=False)
    common = dict(
        best_attainable=tuple(best_att),
        unconstrained_ohm=FrozenMapping(r_of(u_free)),
        unconstrained_power_W=problem.power(u_free),
        closed_form_ohm=FrozenMapping({c: closed_form_resistance(problem.evaluator.transducers[c])
                                       for c in corners}),
        bounds=FrozenMapping(dict(bounds)), n_grid=n_grid,
        grid_ohm=tuple(_readonly(np.exp(a)) for a in axes), grid_power_W=grid_power,
        grid_feasible=grid_ok, vehicle=problem.evaluator.vehicle,
        transducers=FrozenMapping(problem.evaluator.transducers), mix=problem.mix,
        limits=Limits(**{LIMITS[n][0]: v for n, v in problem.limits.items()}),
        limits_in=problem.limits_in, weighting=problem.evaluator.weighting,
        comfort_at=problem.comfort_at,
    )
    if not ok.any() and names:
        # phase one: a feasible region narrower than the grid step may still exist; minimise
        # the worst margin from the grid point where it is smallest
        k = int(np.argmin(margins.max(axis=1)))
        res = scipy.optimize.minimize(
            lambda u: float(problem.margins(u).max()), points[k], method="Nelder-Mead",
            options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 150})
        u1 = np.clip(np.asarray(res.x, dtype=float), lo, hi)
        if problem.margins(u1).max() <= 0.0:
            points.append(u1)
            power = np.append(power, problem.power(u1))
            margins = np.vstack([margins, problem.margins(u1)])
            ok = np.append(ok, True)
    if not ok.any():
        found: list[tuple[str, ...]] = []
        for size in range(1, len(names) + 1):
            for subset in itertools.combinations(range(len(names)), size):
                if any(set(f) <= set(names[i] for i in subset) for f in found):
                    continue
                if not np.any(np.all(margins[:, list(subset)] <= 0.0, axis=1)):
                    found.append(tuple(names[i] for i in subset))
            if found:
                break
        return AxleResistanceChoice(
            load_resistance_ohm=None, feasible=False, binding_constraint=None,
            binding_constraints=(), binding_condition=None, power_electrical_W=None,
            corner_power_electrical_W=None, efficiency=None, energy_per_km_Wh=None,
            performances=(), limit_values=(), conflicting_limits=tuple(found),
            at_range_bound=False, evaluations=problem.evaluations, **common)
    feasible_idx = np.flatnonzero(ok)
    start = points[int(feasible_idx[np.argmax(power[feasible_idx])])]
    u = _maximise_axles(problem, start, lo, hi, scale, constrained=True)
    m = problem.margins(u) if names else np.zeros(0)
    active = [n for n, mj in zip(names, m) if mj >= -_ACTIVE]  # in the order of LIMITS
    binding = active[0] if active else None
    mix = problem.mix
    perfs = tuple(problem.evaluator.performance(u, c) for c in mix.conditions)
    shares = problem.shares
    p_e = float(shares @ [p.power_electrical_W for p in perfs])
    p_m = float(shares @ [p.power_mechanical_W for p in perfs])
    per_corner = {c: float(shares @ [p.corners[c].power_electrical_W for p in perfs])
                  for c in problem.evaluator.limit_corners}
    limit_values = []
    for n in names:
        _, flat, factor = problem._spec[n]
        values = [factor * float(perfs[k].flat()[flat]) for k in problem.checked]
        j = int(np.argmax(values))
        limit_values.append((n, values[j], problem.limit_of(n),
                             mix.conditions[problem.checked[j]].label))
    at_bound = False
    if binding is None:
        for i in range(len(corners)):
            for edge, step in ((lo[i], -1e-3), (hi[i], 1e-3)):
                if abs(u[i] - edge) <= _SNAP:
                    out = u.copy()
                    out[i] = edge + step
                    at_bound = at_bound or problem.power(out) > problem.power(u)
    if at_bound:
        warnings.warn("the chosen load resistances " + ", ".join(
            f"{math.exp(x):.4g} Ohm ({c})" for c, x in zip(corners, u)) + " are at the end of "
            "the search range and the power still grows beyond it: widen bounds",
            RuntimeWarning, stacklevel=3)
    speeds = np.array([c.speed for c in mix.conditions])
    return AxleResistanceChoice(
        load_resistance_ohm=FrozenMapping(r_of(u)), feasible=True, binding_constraint=binding,
        binding_constraints=tuple(active),
        binding_condition=(mix.conditions[problem.worst(binding, u)[1]].label
                           if binding is not None else None),
        power_electrical_W=p_e, corner_power_electrical_W=FrozenMapping(per_corner),
        efficiency=p_e / p_m,
        energy_per_km_Wh=p_e / float(shares @ speeds) * 1000.0 / 3600.0,
        performances=perfs, limit_values=tuple(limit_values), conflicting_limits=(),
        at_range_bound=at_bound, evaluations=problem.evaluations, **common)


def select_axle_resistances(
    vehicle: HalfCar | FullCar,
    transducer: Transducer | Mapping[str, Transducer],
    mix: OperatingMix,
    *,
    limits: Limits | None = None,
    limits_in: Literal["every", "worst"] = "every",
    weighting: str | None = "iso2631",
    comfort_at: str | None = None,
    bounds: Any = None,
    n_grid: int = 17,
) -> AxleResistanceChoice:
    """One R_e per axle of a half car (or full car, both sides of an axle sharing it)
    maximising the expected total electrical power.

    Parameters
    ----------
    vehicle : HalfCar or FullCar
    transducer : Transducer or mapping
        One transducer for both axles or ``{"front": .., "rear": ..}``; ``R_e`` is ignored.
    mix : OperatingMix
        A single condition is ``OperatingMix.single(road, speed)``.
    limits : Limits, optional
        Stroke, current, voltage and handling limits hold at each corner; the comfort limit at
        ``comfort_at``.
    limits_in : {"every", "worst"}
        As in :func:`select_for_mix`.
    weighting : {"iso2631", "zuo-nayfeh", None}
    comfort_at : str, optional
        ``"cg"`` (Wk-weighted heave at the CG) or a body point of the vehicle; default the
        driver's seat (``"driver"``) if the vehicle has one, else the CG.
    bounds : (float, float) or mapping, optional
        Search range of R_e [Ohm] for both axles, or per axle; default
        :func:`default_bounds` of each axle's transducer.
    n_grid : int
        Grid points per axle (log spaced; n_grid² evaluations per speed), >= 5.

    Returns
    -------
    AxleResistanceChoice

    Notes
    -----
    A coarse n_grid × n_grid grid in u = ln R_e per axle, then SLSQP (central-difference
    gradients) from the best grid point meeting every limit, with every limit at every corner
    as an inequality; at an interior optimum with no limit binding, Newton steps on central
    differences pin the flat maximum. A feasible region that falls between grid points is
    missed. With dynamic index 1 the half car is two quarter cars, and the answer is each
    axle's quarter-car optimum (checked in the tests).
    """
    return _select_axles(_AxleEvaluator(vehicle, transducer, weighting), mix, limits, limits_in,
                         comfort_at, bounds, n_grid)


def _select_axles(evaluator: _AxleEvaluator, mix: OperatingMix, limits: Limits | None,
                  limits_in: str, comfort_at: str | None, bounds: Any,
                  n_grid: int) -> AxleResistanceChoice:
    problem = _AxleProblem(evaluator, mix, Limits() if limits is None else limits, limits_in,
                           comfort_at)
    return _solve_axles(problem, _axle_bounds(bounds, evaluator.transducers),
                        _check_grid(n_grid))


@dataclass(frozen=True)
class AxleResistanceSchedule:
    """Half car: the best R_e pair per condition against the best fixed pair.

    Attributes
    ----------
    per_condition : tuple of AxleResistanceChoice
        One single-condition choice per condition of the mix, in its order.
    fixed : AxleResistanceChoice
        The best fixed pair for the whole mix (limits in every condition).
    time_shares : numpy.ndarray
        Time share of each condition [-].
    feasible : bool
        Every condition has a feasible pair.
    scheduled_power_W, fixed_power_W, gain_W, gain_fraction : float or None
        Expected total electrical power of the vehicle [W] scheduled and fixed, their
        difference [W] and that over fixed [-]; None where infeasible.
    scheduled_energy_per_km_Wh, fixed_energy_per_km_Wh : float or None
        Energy per km driven, both axles [Wh/km].
    """

    per_condition: tuple[AxleResistanceChoice, ...]
    fixed: AxleResistanceChoice
    time_shares: np.ndarray
    feasible: bool
    scheduled_power_W: float | None
    fixed_power_W: float | None
    gain_W: float | None
    gain_fraction: float | None
    scheduled_energy_per_km_Wh: float | None
    fixed_energy_per_km_Wh: float | None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary: one row per condition with its pair of R_e."""
        mix = self.fixed.mix
        d = mix.distance_shares()
        fixed = self.fixed.performances
        rows = [{"condition": c.label, "road": c.road.label, "road_intensity_q_m2_s": c.intensity,
                 "speed_mph": to_mph(c.speed), "time_share": float(self.time_shares[k]),
                 "distance_share": float(d[k]),
                 "load_resistance_ohm": (None if ch.load_resistance_ohm is None
                                         else dict(ch.load_resistance_ohm)),
                 "power_electrical_W": ch.power_electrical_W, "efficiency": ch.efficiency,
                 "binding_constraint": ch.binding_constraint, "feasible": ch.feasible,
                 "fixed_load_power_W": fixed[k].power_electrical_W if fixed else None}
                for k, (c, ch) in enumerate(zip(mix.conditions, self.per_condition))]
        return {"table": rows, "feasible": self.feasible,
                "fixed_load_resistance_ohm": (None if self.fixed.load_resistance_ohm is None
                                              else dict(self.fixed.load_resistance_ohm)),
                "fixed_binding_constraint": self.fixed.binding_constraint,
                "fixed_binding_condition": self.fixed.binding_condition,
                "scheduled_power_W": self.scheduled_power_W, "fixed_power_W": self.fixed_power_W,
                "gain_W": self.gain_W, "gain_fraction": self.gain_fraction,
                "scheduled_energy_per_km_Wh": self.scheduled_energy_per_km_Wh,
                "fixed_energy_per_km_Wh": self.fixed_energy_per_km_Wh, "per": "vehicle"}


def schedule_axle_resistances(
    vehicle: HalfCar | FullCar,
    transducer: Transducer | Mapping[str, Transducer],
    mix: OperatingMix,
    *,
    limits: Limits | None = None,
    weighting: str | None = "iso2631",
    comfort_at: str | None = None,
    bounds: Any = None,
    n_grid: int = 17,
    fixed: AxleResistanceChoice | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> AxleResistanceSchedule:
    """Half car: the best R_e pair for each condition of ``mix`` and the power gained over the
    best fixed pair (:func:`select_axle_resistances`; limits hold in every condition).

    ``fixed``, if given, is that fixed choice (e.g. from the same inputs) and is not searched
    again. The conditions of one speed share their model evaluations.
    """
    evaluator = _AxleEvaluator(vehicle, transducer, weighting)
    if fixed is None:
        fixed = _select_axles(evaluator, mix, limits, "every", comfort_at, bounds, n_grid)
    per = []
    n = len(mix.conditions)
    for k, c in enumerate(mix.conditions):
        if progress is not None:
            progress(k + 1, n, c.label)
        per.append(_select_axles(evaluator, OperatingMix(conditions=(c,)), limits, "every",
                                 comfort_at, bounds, n_grid))
    return _schedule_of(AxleResistanceSchedule, per, fixed, mix)
