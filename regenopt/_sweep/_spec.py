"""The sweep file: what a sweep evaluates (design axes, samples, conditions, uncertainty).

:func:`load_sweep` reads a ``[sweep]`` TOML file into a validated :class:`SweepSpec`;
:func:`sweep_spec` builds one from keyword arguments (the same keys as the file). Everything is
checked here, before any evaluation: an unknown axis, an empty range, a chunk size of 0 or an
unknown index is one :class:`~regenopt.errors.ParameterError` naming the key, the value and what
is allowed.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ParameterError
from ..indices import index_spec
from ..model import model_parameters, model_structure
from ..params import HalfCar, QuarterCar, Transducer, check_number
from ..road import ISO8608_CLASSES, Road
from ..uncertainty import (ROBUST_STATISTICS, RobustIndex, Uncertain, _check_values,
                           _known_parameter, _model_name, _only, parameter_unit,
                           parse_uncertain, robust_output, to_model,
                           uncertain_parameter_names)
from ..units import kmh, mph
from ..weighting import WEIGHTINGS

__all__ = ["Axis", "SampleSpec", "Uncertain", "RobustIndex", "SweepLimit", "SweepObjective",
           "SweepSpec", "load_sweep", "sweep_spec", "ROBUST_STATISTICS", "DEFAULT_CHUNK"]

#: Evaluations (designs x (uncertainty samples + 1)) per chunk when the file gives no
#: chunk_size. Chosen by measurement (studies/benchmarks/sweep_scaling.py, docs/benchmarks.md,
#: "Sweep on Dask"): a chunk has a fixed cost (its Zarr chunk files, the evaluator's calls:
#: a few ms; a Dask task's round trip: tens of ms on a loaded machine) against about 1 us per
#: evaluation, so 1e5 evaluations (0.1 s of work) keep it at a few per cent, while a worker
#: holds about 150 bytes x 1e5 = 15 MB of one chunk's outputs; 1e9 designs are 1e4 tasks.
DEFAULT_CHUNK = 100000


_SWEEP_KEYS = ("name", "vehicle", "transducer", "damping", "front", "rear", "weighting",
               "roads", "gd", "zuo2013_gr", "road_cutoff", "speeds_mph", "speeds_m_s",
               "speeds_kmh", "mix", "axes", "sample", "uncertain", "limits", "objectives",
               "chunk_size")
_CONDITION_DIMS = ("road", "speed")
#: The keys of each table of a sweep file (docs/formats.md lists every one; a test checks).
_AXIS_KEYS = ("values", "start", "stop", "num", "scale")
_SAMPLE_KEYS = ("method", "n", "seed", "axes")
_SAMPLE_AXIS_KEYS = ("lower", "upper", "scale")
_UNCERTAIN_OPTIONS = ("samples", "seed", "quantile")
_LIMIT_KEYS = ("index", "upper", "lower", "factor")
_OBJECTIVE_KEYS = ("index", "sense")
_AXLE_KEYS = ("transducer", "damping")



@dataclass(frozen=True)
class Axis:
    """One grid axis: a design parameter and its values [SI unit of the parameter]."""

    name: str
    values: tuple[float, ...]
    scale: str = "values"

    @property
    def unit(self) -> str:
        return parameter_unit(self.name)


@dataclass(frozen=True)
class SampleSpec:
    """A space-filling sample (``scipy.stats.qmc``) of ``n`` designs over a box.

    ``axes`` holds ``(name, lower, upper, scale)``; ``scale`` is ``"linear"`` or ``"log"``.
    """

    method: str
    n: int
    seed: int
    axes: tuple[tuple[str, float, float, str], ...]

    def points(self) -> dict[str, np.ndarray]:
        """The n sample designs, by parameter name [SI units]; the same for the same seed."""
        from scipy.stats import qmc

        d = len(self.axes)
        engine_cls = qmc.Sobol if self.method == "sobol" else qmc.LatinHypercube
        try:
            engine = engine_cls(d, rng=np.random.default_rng(self.seed))
        except TypeError:  # scipy < 1.15 names it seed
            engine = engine_cls(d, seed=np.random.default_rng(self.seed))
        if self.method == "sobol":
            # the first n points of the 2^m-point sequence (balanced for n a power of 2)
            u = engine.random_base2(max(0, math.ceil(math.log2(self.n))))[: self.n]
        else:
            u = engine.random(self.n)
        out = {}
        for j, (name, lo, hi, scale) in enumerate(self.axes):
            if scale == "log":
                out[name] = np.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * u[:, j])
            else:
                out[name] = lo + (hi - lo) * u[:, j]
        return out



@dataclass(frozen=True)
class SweepLimit:
    """Feasibility: ``lower <= factor * output <= upper`` (either bound may be absent)."""

    output: RobustIndex
    upper: float | None = None
    lower: float | None = None
    factor: float = 1.0

    def describe(self) -> str:
        lhs = self.output.name if self.factor == 1.0 else f"{self.factor:g}*{self.output.name}"
        return (f"{self.lower:g} <= " if self.lower is not None else "") + lhs + (
            f" <= {self.upper:g}" if self.upper is not None else "")


@dataclass(frozen=True)
class SweepObjective:
    """An objective of the non-dominated subset: an output minimised or maximised."""

    output: RobustIndex
    sense: str = "min"


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: fixed vehicle and suspension, conditions, design axes and samples.

    Build it with :func:`load_sweep` (a file) or :func:`sweep_spec` (keywords); do not
    construct it directly.

    Attributes
    ----------
    vehicle, suspension
        The fixed parts (a transducer's ``R_e`` may be unset when ``R_e`` is an axis).
    conditions : tuple of (str, Road, float)
        Label, road and speed [m/s] of every condition, in the order of :attr:`condition_dims`.
    condition_dims : tuple of str
        ``("road", "speed")`` for a grid of roads x speeds, ``("condition",)`` for a mix file.
    axes : tuple of Axis
        Grid axes, one dimension each.
    sample : SampleSpec or None
        A ``design`` dimension of space-filling samples.
    uncertain : tuple of Uncertain
        Parameters sampled per design (the same ``uncertain_samples`` draws for every design).
    """

    name: str
    vehicle: Any
    suspension: Any
    weighting: str
    conditions: tuple[tuple[str, Road, float], ...]
    condition_dims: tuple[str, ...]
    condition_shape: tuple[int, ...]
    condition_coords: Mapping[str, Any]
    axes: tuple[Axis, ...]
    sample: SampleSpec | None
    uncertain: tuple[Uncertain, ...]
    uncertain_samples: int
    uncertain_seed: int
    quantile: float
    limits: tuple[SweepLimit, ...]
    objectives: tuple[SweepObjective, ...]
    chunk_size: int
    source: str = ""
    road_mix: Mapping[str, float] = field(default_factory=dict)

    # ---- derived -----------------------------------------------------------------------
    @property
    def is_quarter_car(self) -> bool:
        return isinstance(self.vehicle, QuarterCar)

    @property
    def design_dims(self) -> tuple[str, ...]:
        """Dimensions of the designs: one per grid axis, then ``design`` for a sample."""
        return tuple(a.name for a in self.axes) + (("design",) if self.sample else ())

    @property
    def design_shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes) + ((self.sample.n,) if self.sample
                                                         else ())

    @property
    def n_designs(self) -> int:
        return int(np.prod(self.design_shape, dtype=np.int64))

    @property
    def design_names(self) -> tuple[str, ...]:
        """The design parameters (grid axes, then sample axes)."""
        return tuple(a.name for a in self.axes) + tuple(
            a[0] for a in (self.sample.axes if self.sample else ()))

    @property
    def quantile_suffix(self) -> str:
        return "q" + f"{100 * self.quantile:g}".replace(".", "p")

    def completed_suspension(self) -> Any:
        """The suspension with an unset R_e set to 1 Ohm (for the structure: R_e varies)."""
        def done(e: Any) -> Any:
            return e.with_load(1.0) if isinstance(e, Transducer) and e.R_e is None else e
        if isinstance(self.suspension, Mapping):
            return {c: done(e) for c, e in self.suspension.items()}
        return done(self.suspension)

    def structure(self) -> Any:
        return model_structure(self.vehicle, self.completed_suspension(), self.conditions[0][1],
                               self.weighting)

    def base_values(self) -> dict[str, float]:
        """Model values of the representative design: the middle of every axis and box."""
        values = model_parameters(self.vehicle, self.completed_suspension(),
                                  self.conditions[0][1], self.conditions[0][2])
        for a in self.axes:
            values[_model_name(a.name)] = float(to_model(a.name, a.values[len(a.values) // 2]))
        for name, lo, hi, scale in (self.sample.axes if self.sample else ()):
            mid = math.sqrt(lo * hi) if scale == "log" else 0.5 * (lo + hi)
            values[_model_name(name)] = float(to_model(name, mid))
        return values

    def uncertain_draws(self) -> dict[str, np.ndarray]:
        """The uncertainty samples (common to every design), by name; ``road``: indices."""
        rng = np.random.default_rng(self.uncertain_seed)
        return {u.name: u.draw(rng, self.uncertain_samples) for u in self.uncertain}

    def fingerprint(self) -> str:
        """A hash of everything the stored numbers depend on (resume refuses another sweep)."""
        from .. import __version__

        text = json.dumps({"version": __version__, **self.description()}, sort_keys=True,
                          default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def description(self) -> dict[str, Any]:
        """Plain description of the sweep (JSON-ready)."""
        def element(e: Any) -> Any:
            if isinstance(e, Mapping):
                return {c: element(x) for c, x in e.items()}
            return {"type": type(e).__name__, **{k: getattr(e, k) for k in
                                                 e.__dataclass_fields__}}

        return {
            "name": self.name,
            "vehicle": repr(self.vehicle),
            "suspension": element(self.suspension),
            "weighting": self.weighting,
            "conditions": [{"label": lab, "road": road.describe(), "speed_m_s": v,
                            "road_intensity_q": road.intensity(v)}
                           for lab, road, v in self.conditions],
            "condition_dims": list(self.condition_dims),
            "axes": [{"name": a.name, "unit": a.unit, "scale": a.scale,
                      "values": list(a.values)} for a in self.axes],
            "sample": None if self.sample is None else {
                "method": self.sample.method, "n": self.sample.n, "seed": self.sample.seed,
                "axes": [list(a) for a in self.sample.axes]},
            "uncertain": [u.describe() for u in self.uncertain],
            "uncertain_samples": self.uncertain_samples if self.uncertain else 0,
            "uncertain_seed": self.uncertain_seed,
            "quantile": self.quantile,
            "limits": [lim.describe() for lim in self.limits],
            "objectives": [f"{o.sense} {o.output.name}" for o in self.objectives],
            "chunk_size": self.chunk_size,
        }


# ---- reading -----------------------------------------------------------------------------

def _number_list(where: str, key: str, value: Any, unit: str, *, positive: bool = True
                 ) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or not value:
        raise ParameterError(f"{where}: {key} must be a non-empty list [{unit}]; got {value!r}")
    return tuple(check_number(key, v, unit=unit, positive=positive) for v in value)


def _integer(where: str, key: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ParameterError(f"{where}: {key} must be an integer >= {low}; got {value!r}")
    return int(value)



def _conditions(head: Mapping[str, Any], where: str, mix_road: str | None = None
                ) -> tuple[tuple[tuple[str, Road, float], ...], tuple[str, ...],
                           tuple[int, ...], dict[str, Any]]:
    """Conditions: roads x speeds (dims road, speed) or the conditions of a mix file."""
    cutoff = check_number("road_cutoff", head.get("road_cutoff", 0.0), unit="rad/s",
                          nonnegative=True)
    road_keys = [k for k in ("roads", "gd", "zuo2013_gr") if k in head]
    speed_keys = [k for k in ("speeds_mph", "speeds_m_s", "speeds_kmh") if k in head]
    if "mix" in head:
        if road_keys or speed_keys:
            raise ParameterError(f"{where}: give either mix or roads and speeds; got mix and "
                                 f"{', '.join(road_keys + speed_keys)}")
        from ..resistance import load_mix

        mix = load_mix(Path(str(head["mix"])))
        conds = tuple((c.label, c.road, float(c.speed)) for c in mix.conditions)
        if len({c.road.cutoff for c in mix.conditions}) > 1:
            raise ParameterError(f"{where}: the conditions of mix {head['mix']!r} have "
                                 "different road cutoffs; a sweep needs one")
        labels = [c[0] for c in conds]
        if len(set(labels)) != len(labels):
            raise ParameterError(f"{where}: mix {head['mix']!r} has repeated condition labels")
        coords = {"condition": np.array(labels, dtype=object),
                  "road": ("condition", np.array([c.road.label for c in mix.conditions],
                                                 dtype=object)),
                  "speed": ("condition", np.array([c[2] for c in conds]), {"units": "m/s"}),
                  "weight": ("condition", np.array([c.weight for c in mix.conditions]),
                             {"units": "-"})}
        return conds, ("condition",), (len(conds),), coords
    if len(road_keys) > 1:
        raise ParameterError(f"{where}: give one of roads, gd, zuo2013_gr; got "
                             f"{', '.join(road_keys)}")
    if len(speed_keys) != 1:
        raise ParameterError(f"{where}: give exactly one of speeds_mph, speeds_m_s, speeds_kmh;"
                             f" got {', '.join(speed_keys) or 'none'}")
    roads: list[tuple[str, Road]] = []
    if road_keys == ["gd"]:
        roads = [(f"gd={g:g}", Road.iso8608(g, cutoff=cutoff))
                 for g in _number_list(where, "gd", head["gd"], "m^3")]
    elif road_keys == ["zuo2013_gr"]:
        roads = [(f"zuo2013_gr={g:g}", Road.zuo2013(g, cutoff=cutoff))
                 for g in _number_list(where, "zuo2013_gr", head["zuo2013_gr"], "m")]
    elif road_keys == ["roads"]:
        value = head["roads"]
        if not isinstance(value, list) or not value:
            raise ParameterError(f"{where}: roads must be a non-empty list of ISO 8608 classes "
                                 f"A-H; got {value!r}")
        for r in value:
            key = str(r).strip().upper()
            if key not in ISO8608_CLASSES:
                raise ParameterError(f"{where}: roads: {r!r} is not an ISO 8608 class A-H")
            roads.append((key, Road.iso8608_class(key, cutoff=cutoff)))
    elif mix_road is not None:  # an uncertain road: one road coordinate, "mix"
        roads = [("mix", Road.iso8608_class(mix_road, cutoff=cutoff))]
    else:
        raise ParameterError(f"{where}: give the roads: roads = [ISO 8608 classes], gd = "
                             "[...] or zuo2013_gr = [...] (or mix = FILE)")
    labels = [lab for lab, _ in roads]
    if len(set(labels)) != len(labels):
        raise ParameterError(f"{where}: a road is given twice: {', '.join(labels)}")
    key = speed_keys[0]
    unit = {"speeds_mph": "mph", "speeds_m_s": "m/s", "speeds_kmh": "km/h"}[key]
    raw = _number_list(where, key, head[key], unit)
    speeds = [{"speeds_mph": mph, "speeds_kmh": kmh}.get(key, float)(v) for v in raw]
    if len(set(speeds)) != len(speeds):
        raise ParameterError(f"{where}: {key} gives a speed twice: {list(raw)}")
    conds = tuple((f"{lab}, {v:g} m/s", road, float(v)) for lab, road in roads for v in speeds)
    q = np.array([[road.intensity(v) for v in speeds] for _, road in roads])
    coords = {"road": np.array(labels, dtype=object),
              "speed": ("speed", np.array(speeds), {"units": "m/s"}),
              "q": (("road", "speed"), q, {"units": "m^2/s",
                                            "long_name": "road intensity q"})}
    return conds, _CONDITION_DIMS, (len(roads), len(speeds)), coords


def _axis(where: str, name: str, table: Any) -> Axis:
    if not isinstance(table, Mapping):
        raise ParameterError(f"{where}: [sweep.axes.{name}] must be a table with values, or "
                             f"start, stop, num (and scale); got {table!r}")
    _only(where, table, _AXIS_KEYS, f"[sweep.axes.{name}]")
    label = f"{where}: axis {name!r}"
    if "values" in table:
        if any(k in table for k in ("start", "stop", "num", "scale")):
            raise ParameterError(f"{label}: give values, or start, stop and num; not both")
        raw = table["values"]
        if not isinstance(raw, list) or not raw:
            raise ParameterError(f"{label}: empty range: values must be a non-empty list; got "
                                 f"{raw!r}")
        try:
            values = np.array([float(v) for v in raw])
        except (TypeError, ValueError):
            raise ParameterError(f"{label}: values must be numbers; got {raw!r}") from None
        _check_values(label, name, values)
        if len(set(values.tolist())) != len(values):
            raise ParameterError(f"{label}: values repeat a value: {raw!r}")
        return Axis(name, tuple(values.tolist()), "values")
    missing = [k for k in ("start", "stop", "num") if k not in table]
    if missing:
        raise ParameterError(f"{label}: give values, or start, stop and num; missing "
                             f"{', '.join(missing)}")
    unit = parameter_unit(name)
    start = check_number(f"axis {name!r} start", table["start"], unit=unit)
    stop = check_number(f"axis {name!r} stop", table["stop"], unit=unit)
    num = _integer(where, f"axis {name!r} num", table["num"], 1)
    scale = table.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise ParameterError(f"{label}: scale must be 'linear' or 'log'; got {scale!r}")
    if num > 1 and not start < stop:
        raise ParameterError(f"{label}: empty range: start {start!r} must be < stop {stop!r} "
                             f"[{unit}]")
    if scale == "log":
        if not start > 0:
            raise ParameterError(f"{label}: a log scale needs start > 0 [{unit}]; got {start!r}")
        values = np.geomspace(start, stop, num)
    else:
        values = np.linspace(start, stop, num)
    _check_values(label, name, values)
    return Axis(name, tuple(values.tolist()), scale)


def _sample(where: str, table: Any, allowed: Sequence[str], taken: Sequence[str]
            ) -> SampleSpec:
    if not isinstance(table, Mapping):
        raise ParameterError(f"{where}: [sweep.sample] must be a table; got {table!r}")
    _only(where, table, _SAMPLE_KEYS, "[sweep.sample]")
    method = table.get("method", "lhs")
    if method not in ("lhs", "sobol"):
        raise ParameterError(f"{where}: [sweep.sample] method must be 'lhs' (Latin hypercube) "
                             f"or 'sobol'; got {method!r}")
    if "n" not in table:
        raise ParameterError(f"{where}: [sweep.sample] needs n (the number of designs)")
    n = _integer(where, "[sweep.sample] n", table["n"], 1)
    seed = _integer(where, "[sweep.sample] seed", table.get("seed", 0), 0)
    axes_table = table.get("axes")
    if not isinstance(axes_table, Mapping) or not axes_table:
        raise ParameterError(f"{where}: [sweep.sample] needs [sweep.sample.axes.NAME] tables "
                             "with lower, upper (and scale)")
    axes = []
    for name, box in axes_table.items():
        _known_parameter(where, name, allowed, "sample axis")
        if name in taken:
            raise ParameterError(f"{where}: {name!r} is both a grid axis and a sample axis")
        label = f"{where}: sample axis {name!r}"
        if not isinstance(box, Mapping):
            raise ParameterError(f"{label} must be a table with lower, upper; got {box!r}")
        _only(where, box, _SAMPLE_AXIS_KEYS, f"[sweep.sample.axes.{name}]")
        unit = parameter_unit(name)
        if "lower" not in box or "upper" not in box:
            raise ParameterError(f"{label}: give lower and upper [{unit}]")
        lo = check_number(f"sample axis {name!r} lower", box["lower"], unit=unit)
        hi = check_number(f"sample axis {name!r} upper", box["upper"], unit=unit)
        if not lo < hi:
            raise ParameterError(f"{label}: empty range: lower {lo!r} must be < upper {hi!r} "
                                 f"[{unit}]")
        scale = box.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise ParameterError(f"{label}: scale must be 'linear' or 'log'; got {scale!r}")
        if scale == "log" and not lo > 0:
            raise ParameterError(f"{label}: a log scale needs lower > 0 [{unit}]; got {lo!r}")
        _check_values(label, name, np.array([lo, hi]))
        axes.append((name, lo, hi, scale))
    return SampleSpec(method, n, seed, tuple(axes))





def _mapping_entries(where: str, data: Any, key: str, allowed: Sequence[str]
                     ) -> list[dict[str, Any]]:
    if data is None:
        return []
    if not isinstance(data, list) or not all(isinstance(x, Mapping) for x in data):
        raise ParameterError(f"{where}: [[sweep.{key}]] must be an array of tables")
    for item in data:
        _only(where, item, allowed, f"[[sweep.{key}]]")
    return [dict(x) for x in data]


def _suspension(head: Mapping[str, Any], vehicle: Any, where: str) -> Any:
    from ..optimize.problem import _suspension_from

    per_axle = [k for k in HalfCar.corner_names if k in head]
    if not per_axle:
        return _suspension_from(head, where)
    if isinstance(vehicle, QuarterCar):
        raise ParameterError(f"{where}: key {per_axle[0]!r} (a suspension per axle) needs a "
                             "half car; this vehicle is a quarter car")
    if len(per_axle) != 2 or "transducer" in head or "damping" in head:
        raise ParameterError(f"{where}: give the suspension for all axles (transducer or "
                             "damping) or per axle in both [sweep.front] and [sweep.rear]")
    out = {}
    for corner in HalfCar.corner_names:
        table = head[corner]
        if not isinstance(table, Mapping):
            raise ParameterError(f"{where}: [sweep.{corner}] must be a table with transducer "
                                 f"or damping; got {table!r}")
        _only(where, table, _AXLE_KEYS, f"[sweep.{corner}]")
        out[corner] = _suspension_from(table, f"{where} [sweep.{corner}]")
    return out


def sweep_spec(*, source: str = "", where: str = "sweep", **keys: Any) -> SweepSpec:
    """A :class:`SweepSpec` from the keys of a ``[sweep]`` table (see :func:`load_sweep`).

    Raises
    ------
    ParameterError
        For an unknown key, axis, distribution or index, an empty range, a chunk size < 1,
        and every check of the vehicle, suspension and road.
    """
    head = keys
    _only(where, head, _SWEEP_KEYS, "[sweep]")
    from ..optimize.problem import _vehicle_from, available_indices

    try:
        vehicle = _vehicle_from(head.get("vehicle", "zuo2013-midsize"), where)
        suspension = _suspension(head, vehicle, where)
    except TypeError as exc:
        from ..optimize.problem import _plain_type_error

        raise ParameterError(f"{where}: {_plain_type_error(exc)}") from None
    weighting = head.get("weighting", "iso2631")
    if weighting not in WEIGHTINGS:
        raise ParameterError(f"{where}: weighting must be one of {', '.join(WEIGHTINGS)}; got "
                             f"{weighting!r}")
    unc_road = head.get("uncertain", {}).get("road") if isinstance(
        head.get("uncertain"), Mapping) else None
    mix_road = None
    if unc_road is not None:  # nominal road: the scenario of largest weight (checked below)
        road_keys = [k for k in ("roads", "gd", "zuo2013_gr", "mix") if k in head]
        if road_keys:
            raise ParameterError(f"{where}: an uncertain road replaces {road_keys[0]}; give "
                                 "the classes in [sweep.uncertain.road] only")
        nominal_road = parse_uncertain(where, "road", unc_road, None)
        mix_road = nominal_road.values[int(np.argmax(nominal_road.weights))]
    conds, cdims, cshape, ccoords = _conditions(head, where, mix_road)
    completed = SweepSpec(
        name="", vehicle=vehicle, suspension=suspension, weighting=weighting,
        conditions=conds, condition_dims=cdims, condition_shape=cshape,
        condition_coords=ccoords, axes=(), sample=None, uncertain=(), uncertain_samples=0,
        uncertain_seed=0, quantile=0.9, limits=(), objectives=(), chunk_size=1
    ).completed_suspension()
    structure = model_structure(vehicle, completed, conds[0][1], weighting)
    allowed = uncertain_parameter_names(structure)
    axes_table = head.get("axes", {})
    if not isinstance(axes_table, Mapping):
        raise ParameterError(f"{where}: [sweep.axes] must be a table of [sweep.axes.NAME] "
                             f"tables; got {axes_table!r}")
    axes = []
    for name, table in axes_table.items():
        _known_parameter(where, name, allowed, "axis")
        axes.append(_axis(where, name, table))
    sample = (_sample(where, head["sample"], allowed, [a.name for a in axes])
              if "sample" in head else None)
    names = [a.name for a in axes] + [a[0] for a in (sample.axes if sample else ())]
    for n in names:
        other = n[:-4] + "M" if n.endswith("lead") else (n[:-1] + "lead" if n.rsplit(".", 1)[
            -1] == "M" else None)
        if other in names:
            raise ParameterError(f"{where}: {n!r} and {other!r} exclude each other "
                                 "(M = 2 pi/lead); give one")
    if not names:
        raise ParameterError(f"{where}: a sweep needs at least one design axis "
                             "([sweep.axes.NAME]) or a [sweep.sample]")
    _check_loads(where, vehicle, suspension, names)
    chunk = head.get("chunk_size")
    unc_table = head.get("uncertain", {})
    if not isinstance(unc_table, Mapping):
        raise ParameterError(f"{where}: [sweep.uncertain] must be a table; got {unc_table!r}")
    options = _UNCERTAIN_OPTIONS
    n_unc = _integer(where, "[sweep.uncertain] samples", unc_table.get("samples", 32), 2)
    seed = _integer(where, "[sweep.uncertain] seed", unc_table.get("seed", 0), 0)
    quantile = check_number("[sweep.uncertain] quantile", unc_table.get("quantile", 0.9),
                            unit="-")
    if not 0 < quantile < 1:
        raise ParameterError(f"{where}: [sweep.uncertain] quantile must be in (0, 1); got "
                             f"{quantile!r}")
    base = model_parameters(vehicle, completed, conds[0][1], conds[0][2])
    uncertain = []
    for name, table in unc_table.items():
        if name in options:
            continue
        _known_parameter(where, name, allowed + ["road"], "uncertain parameter")
        if name in names or _model_name(name) in map(_model_name, names):
            raise ParameterError(f"{where}: {name!r} is a design axis and uncertain; give one")
        nominal = (None if name == "road" else
                   (2 * math.pi / base[_model_name(name)] if name.endswith("lead")
                    else base[name]))
        uncertain.append(parse_uncertain(where, name, table, nominal))
    road_mix: dict[str, float] = {}
    robust = bool(uncertain)
    if chunk is None:
        chunk = max(1, DEFAULT_CHUNK // (n_unc + 1 if robust else 1))
    chunk = _integer(where, "chunk_size", chunk, 1)
    indices = available_indices(vehicle, completed)
    suffix = "q" + f"{100 * quantile:g}".replace(".", "p")
    limits = []
    for item in _mapping_entries(where, head.get("limits"), "limits",
                                 _LIMIT_KEYS):
        out = robust_output(where, item.get("index"), indices, robust, suffix, "limit")
        unit = index_spec(out.index, multi_corner=not isinstance(vehicle, QuarterCar)).unit
        factor = check_number(f"limit {out.name!r} factor", item.get("factor", 1.0), unit="-")
        upper, lower = item.get("upper"), item.get("lower")
        if upper is None and lower is None:
            raise ParameterError(f"{where}: limit {out.name!r}: give upper and/or lower")
        upper = None if upper is None else check_number(f"limit {out.name!r} upper", upper,
                                                        unit=unit)
        lower = None if lower is None else check_number(f"limit {out.name!r} lower", lower,
                                                        unit=unit)
        limits.append(SweepLimit(out, upper, lower, factor))
    objectives = []
    for item in _mapping_entries(where, head.get("objectives"), "objectives",
                                 _OBJECTIVE_KEYS):
        out = robust_output(where, item.get("index"), indices, robust, suffix, "objective")
        default = index_spec(out.index, multi_corner=not isinstance(vehicle, QuarterCar)).sense
        sense = item.get("sense", default or "min")
        if sense not in ("min", "max"):
            raise ParameterError(f"{where}: objective {out.name!r}: sense must be 'min' or "
                                 f"'max'; got {sense!r}")
        if out.name in [o.output.name for o in objectives]:
            raise ParameterError(f"{where}: objective {out.name!r} is given twice")
        objectives.append(SweepObjective(out, sense))
    if any(u.name == "road" for u in uncertain):
        road_unc = next(u for u in uncertain if u.name == "road")
        road_mix = dict(zip(road_unc.values, road_unc.weights))
    spec = SweepSpec(
        name=str(head.get("name", "sweep")), vehicle=vehicle, suspension=suspension,
        weighting=weighting, conditions=conds, condition_dims=cdims, condition_shape=cshape,
        condition_coords=ccoords, axes=tuple(axes), sample=sample, uncertain=tuple(uncertain),
        uncertain_samples=n_unc, uncertain_seed=seed, quantile=quantile,
        limits=tuple(limits), objectives=tuple(objectives), chunk_size=chunk, source=source,
        road_mix=road_mix)
    return spec


def _check_loads(where: str, vehicle: Any, suspension: Any, names: Sequence[str]) -> None:
    """An unset load resistance R_e must be a design axis (it is set per design)."""
    for corner in getattr(vehicle, "corner_names", ("",)):
        element = suspension[corner] if isinstance(suspension, Mapping) else suspension
        name = f"{corner}.R_e" if corner else "R_e"
        if isinstance(element, Transducer) and element.R_e is None and name not in names:
            raise ParameterError(
                f"{where}: the load resistance {name} of transducer {element.name!r} is not "
                f"set [Ohm]: give it in the transducer table or make {name} an axis")


def load_sweep(path: str | Path) -> SweepSpec:
    """Read a sweep file (TOML, a ``[sweep]`` table).

    Example (the names are the interface)::

        [sweep]
        vehicle = "zuo2013-midsize"
        transducer = "ref-ballscrew"
        roads = ["B", "C"]            # ISO 8608 classes (or gd = [...], zuo2013_gr = [...])
        speeds_mph = [30, 60]         # or speeds_m_s / speeds_kmh; or mix = "mix.toml"
        chunk_size = 100000           # designs per task (default 100000 / (samples + 1))
        [sweep.axes.R_e]              # a grid axis per design parameter, named as in the model
        start = 0.5
        stop = 50.0
        num = 40
        scale = "log"                 # "linear" (default) | "log"
        [sweep.axes.lead]
        values = [0.005, 0.01, 0.02]
        [sweep.sample]                # and/or a space-filling sample: a `design` dimension
        method = "sobol"              # or "lhs"
        n = 1024
        seed = 1
        [sweep.sample.axes.k2]
        lower = 10e3
        upper = 40e3
        [sweep.uncertain]             # robust indices: mean, std, quantile, worst
        samples = 32
        seed = 0
        quantile = 0.9
        [sweep.uncertain.m2]
        distribution = "normal"       # mean (default nominal), std or relative_std
        relative_std = 0.1
        [sweep.uncertain.k1]
        distribution = "uniform"      # lower, upper or relative (nominal x (1 +- relative))
        relative = 0.1
        [[sweep.limits]]
        index = "stroke_rms_m"        # or a robust index: stroke_rms_m_worst
        factor = 3.0
        upper = 0.08
        [[sweep.objectives]]
        index = "comfort_weighted_rms_m_s2"
        [[sweep.objectives]]
        index = "power_electrical_W"  # sense from the registry (max), or sense = "min"

    Raises
    ------
    ParameterError
        For a missing file, invalid TOML, and every check of :func:`sweep_spec`; the
        message starts with the file name.
    """
    where = f"sweep file {str(path)!r}"
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"{where} does not exist") from None
    except IsADirectoryError:
        raise ParameterError(f"{where} is a directory, not a TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where} is not valid TOML: {exc}") from None
    unknown = [k for k in data if k != "sweep"]
    if unknown:
        raise ParameterError(f"{where}: unknown table {unknown[0]!r}; a sweep file has one "
                             "[sweep] table")
    head = data.get("sweep")
    if not isinstance(head, dict):
        raise ParameterError(f"{where} has no [sweep] table")
    head = dict(head)
    if "mix" in head:
        head["mix"] = str((Path(path).parent / str(head["mix"])))
    try:
        return sweep_spec(source=text, where=where, **head)
    except ParameterError as exc:
        if str(exc).startswith(where):
            raise
        raise ParameterError(f"{where}: {exc}") from None
