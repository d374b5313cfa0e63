"""Performance indices from one Lyapunov solve (the H2 analysis).

For ẋ = A x + B w with E[w(t) w(t+τ)] = q δ(τ) the stationary state covariance X solves

    A X + X Aᵀ + q B Bᵀ = 0

(with delayed inputs, the right-hand side of :func:`regenopt.lyapunov.noise_intensity`),

and every index is a quadratic form of X: the mean square of an output y = c x is c X cᵀ, and a
mean power is a resistance or damping times a mean square. The Lyapunov solve belongs to
:mod:`regenopt.lyapunov`, the formulas to the registry; this module applies them, once for
floats and CasADi symbols.

Indices
-------
The indices, their units and formulas are declared once in the index registry
(:mod:`regenopt.indices`); :data:`INDEX_UNITS` lists the per-corner ones (the keys of
``regenopt evaluate --json``). A multi-corner vehicle (the half car) gives a
:class:`VehiclePerformance`: vehicle indices (total powers, heave and pitch acceleration,
comfort at the CG and at named seats) and the per-corner indices of each corner.

Electrical indices are ``None`` for a passive damper.

Examples
--------
>>> import regenopt as ro
>>> car = ro.get_vehicle("zuo2013-midsize")
>>> perf = ro.evaluate(car, ro.ViscousDamper(c=1388.0), ro.Road.zuo2013(64e-7), ro.mph(60),
...                    weighting="zuo-nayfeh")
>>> round(perf.suspension_velocity_rms_m_s, 4)   # sqrt(pi Gr V k1 / c2)
0.266
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, make_dataclass
from typing import Any, Literal, Mapping

import numpy as np
import scipy.special

from . import lyapunov
from .errors import ModelError
from .indices import ELECTRICAL_INDICES, INDEX_UNITS, specs  # noqa: F401 (re-exported)
from .model import LinearSystem, build_model
from .road import Road
from .vehicles import corner_name

__all__ = [
    "INDEX_UNITS",
    "Performance",
    "VehiclePerformance",
    "covariance",
    "indices_from_covariance",
    "performance_of",
    "evaluate",
]


def covariance(system: LinearSystem) -> np.ndarray:
    """Stationary state covariance X of a numeric model [state units squared].

    Solves A X + X Aᵀ + q Q = 0 by :func:`regenopt.lyapunov.covariance` (Bartels-Stewart;
    Q includes the exact wheelbase-delay terms of delayed inputs).

    Raises
    ------
    ModelError
        If A is not asymptotically stable (then no stationary covariance exists).
    """
    return lyapunov.covariance(system)


class _NumpyOps:
    sqrt = staticmethod(np.sqrt)
    maximum = staticmethod(max)

    @staticmethod
    def erfc(x: Any) -> Any:
        return scipy.special.erfc(x)

    @staticmethod
    def is_zero(x: Any) -> bool:
        return bool(np.all(np.asarray(x, dtype=float) == 0.0))


class _CasadiOps:
    def __init__(self) -> None:
        import casadi as ca

        self.ca = ca
        self.sqrt = ca.sqrt
        self.maximum = ca.fmax
        self.erfc = lambda x: 1 - ca.erf(x)

    def is_zero(self, x: Any) -> bool:
        ca = self.ca
        if not isinstance(x, (ca.SX, ca.MX, ca.DM)):
            x = ca.DM(x)
        return bool(x.is_zero())


class _Reader:
    """What an index formula reads: mean squares and products of outputs, parameter values
    and other indices of the same scope, under the local names of a corner or point."""

    def __init__(self, system: LinearSystem, X: Any, backend: str, ops: Any,
                 prefix: str = "", corner_values: Mapping[str, list[Any]] | None = None
                 ) -> None:
        self.system, self.X, self.backend, self.ops = system, X, backend, ops
        self.prefix = prefix
        self.sqrt, self.erfc, self.maximum = ops.sqrt, ops.erfc, ops.maximum
        self._values: dict[str, Any] = {}
        self._specs: dict[str, Any] = {}
        self._corner_values = corner_values or {}
        self._noise_cols = system.noise_columns
        # a feed-through gain counts as zero below 1e-12 of the largest one in the model:
        # exact cancellations (e.g. 1/m - a b/I at dynamic index 1) leave round-off behind
        self._d_tol = 0.0
        if backend == "numpy" and self._noise_cols:
            D = np.asarray(system.D, dtype=float)[:, self._noise_cols]
            self._d_tol = 1e-12 * float(np.max(np.abs(D))) if D.size else 0.0

    def _name(self, local: str) -> str:
        return corner_name(self.prefix, local)

    def has(self, output: str) -> bool:
        return self.system.has_output(self._name(output))

    def has_param(self, name: str) -> bool:
        return self._name(name) in self.system.parameters

    def p(self, name: str) -> Any:
        return self.system.parameters[self._name(name)]

    def _row(self, output: str, check: bool = True) -> Any:
        name = self._name(output)
        k = self.system.output_index(name)
        if check:
            for j in self._noise_cols:
                d = self.system.D[k, j]
                if self.backend == "numpy" and abs(float(d)) <= self._d_tol:
                    continue
                if not self.ops.is_zero(d):
                    if self.backend != "numpy":
                        raise ModelError(
                            f"output {name!r} has a direct feed-through of white noise: "
                            "infinite mean square (e.g. tyre damping with an inerter)"
                        )
                    warnings.warn(
                        f"output {name!r} has a direct feed-through of white road velocity; "
                        "its mean square is infinite", RuntimeWarning, stacklevel=5,
                    )
                    return None
        return self.system.C[k, :]

    def _quad(self, a: Any, b: Any) -> Any:
        if self.backend == "numpy":
            a = np.asarray(a, dtype=float).reshape(1, -1)
            b = np.asarray(b, dtype=float).reshape(1, -1)
            return float((a @ self.X @ b.T)[0, 0])
        return (a @ self.X @ b.T)[0, 0]

    def ms(self, output: str) -> Any:
        c = self._row(output)
        if c is None:
            return math.inf
        value = self._quad(c, c)
        if self.backend == "numpy" and value < 0.0:
            # an output the road does not excite (roll of a symmetric car on correlated
            # tracks) is 0 up to round-off: |c X c'| <= |c|^2 max|X|
            c = np.asarray(c, dtype=float)
            if value >= -1e-12 * float(c @ c) * float(np.max(np.abs(self.X))):
                return 0.0
        return value

    def has_vehicle(self, output: str) -> bool:
        return self.system.has_output(output)

    def ms_vehicle(self, output: str) -> Any:
        """Mean square of an unprefixed (vehicle) output, whatever the reader's prefix."""
        prefix, self.prefix = self.prefix, ""
        try:
            return self.ms(output)
        finally:
            self.prefix = prefix

    def mp(self, a: str, b: str) -> Any:
        ca_, cb_ = self._row(a), self._row(b)
        if ca_ is None or cb_ is None:
            return math.inf
        return self._quad(ca_, cb_)

    def index(self, name: str) -> Any:
        if name not in self._values:
            self._values[name] = self._specs[name].compute(self)
        return self._values[name]

    def corner_indices(self, name: str) -> list[Any]:
        return self._corner_values[name]

    def evaluate(self, scope_specs: list[Any]) -> dict[str, Any]:
        self._specs = {s.name: s for s in scope_specs}
        return {s.name: self.index(s.name) for s in scope_specs}


def indices_from_covariance(
    system: LinearSystem,
    X: Any,
    *,
    backend: Literal["numpy", "casadi"] = "numpy",
) -> dict[str, Any]:
    """All performance indices as functions of the state covariance ``X``.

    The formulas are those of the index registry (:mod:`regenopt.indices`), and serve floats
    (``backend="numpy"``) and CasADi expressions (``backend="casadi"``), e.g. with ``X`` an
    NLP variable constrained by the Lyapunov equation.

    Parameters
    ----------
    system : LinearSystem
    X : array or casadi matrix
        State covariance, (n, n).
    backend : {"numpy", "casadi"}

    Returns
    -------
    dict
        Flat index names that apply, in registry order: the corner indices (unprefixed for the
        quarter car, ``front.<name>`` on a multi-corner vehicle), then for multi-corner
        vehicles the vehicle indices and the named points' indices
        (``driver.<name>``). Electrical indices only for a transducer; comfort only with a
        weighting. A mean square with white-noise feed-through is ``inf`` (numpy, with a
        warning); the CasADi path raises :class:`ModelError` instead.
    """
    ops = _NumpyOps() if backend == "numpy" else _CasadiOps()
    top = system.structure.topology
    out: dict[str, Any] = {}
    per_corner: dict[str, list[Any]] = {}
    corner_specs = specs("corner")
    for corner in top.corners:
        values = _Reader(system, X, backend, ops, corner).evaluate(corner_specs)
        for key, value in values.items():
            per_corner.setdefault(key, []).append(value)
            if value is not None:
                out[corner_name(corner, key)] = value
    if len(top.corners) > 1:
        reader = _Reader(system, X, backend, ops, "", per_corner)
        out.update({k: v for k, v in reader.evaluate(specs("vehicle")).items() if v is not None})
        for pt in top.points:
            values = _Reader(system, X, backend, ops, pt).evaluate(specs("point"))
            out.update({f"{pt}.{k}": v for k, v in values.items() if v is not None})
    return out


_CONDITION_FIELDS: list[tuple[str, Any]] = [
    ("road_convention", str), ("road_intensity_q", float), ("speed_m_s", float | None),
    ("weighting", str | None), ("road_label", str),
]


def _as_dict(self: Any) -> dict[str, Any]:
    """Plain dictionary (JSON-ready)."""
    return asdict(self)


def _indices(self: Any) -> dict[str, float | None]:
    """Only the indices, keyed as in :data:`INDEX_UNITS`."""
    return {k: getattr(self, k) for k in INDEX_UNITS}


def _performance_repr(self: Any) -> str:
    """``Performance(ISO 8608 class C, 26.82 m/s: comfort_weighted_rms_m_s2=... m/s^2, ...)``."""
    from ._repr import quantities

    where = ", ".join(x for x in (self.road_label, f"{self.speed_m_s:.4g} m/s"
                                  if self.speed_m_s is not None else "") if x)
    return f"{type(self).__name__}({where}: {quantities(self.indices())})"


Performance = make_dataclass(
    "Performance",
    [(name, float | None) for name in INDEX_UNITS] + _CONDITION_FIELDS,
    frozen=True,
    namespace={"as_dict": _as_dict, "indices": _indices, "__repr__": _performance_repr,
               "__module__": __name__},
)
Performance.__doc__ = """Performance indices of one corner at one operating condition (SI units).

Index attributes are the corner indices of the registry (:data:`INDEX_UNITS`; ``None`` where
they do not apply); the others record the condition: ``road_convention``,
``road_intensity_q`` [m^2/s], ``speed_m_s`` [m/s] (None for a model assembled without one),
``weighting``, ``road_label``.
"""


@dataclass(frozen=True)
class VehiclePerformance:
    """Performance of a multi-corner vehicle (the half car) at one operating condition.

    Attributes
    ----------
    indices : mapping of str to float or None
        Vehicle indices of the registry (scope ``vehicle``): ``power_mechanical_W``,
        ``power_electrical_W`` (totals), ``heave_accel_rms_m_s2``, ``pitch_accel_rms_rad_s2``,
        ``comfort_weighted_rms_m_s2`` (at the CG), ``handling_rms_worst``, ``efficiency``.
    corners : mapping of str to Performance
        The per-corner indices of each corner (``front``, ``rear``), the quarter car's keys.
    points : mapping of str to mapping
        Indices at each named body point (``driver``): ``comfort_weighted_rms_m_s2``,
        ``body_accel_rms_m_s2``.
    road_convention, road_intensity_q, speed_m_s, weighting, road_label
        The condition, as for :class:`Performance`.
    road_tracks : str or None
        The left/right road model of a full car (:mod:`regenopt.tracks`); None for a vehicle
        on one track (the half car).
    """

    indices: Mapping[str, float | None]
    corners: Mapping[str, Any]
    points: Mapping[str, Mapping[str, float | None]]
    road_convention: str
    road_intensity_q: float
    speed_m_s: float | None
    weighting: str | None
    road_label: str
    road_tracks: str | None = None

    def __getattr__(self, name: str) -> Any:
        # vehicle indices as attributes: perf.power_mechanical_W
        indices = object.__getattribute__(self, "indices")
        if name in indices:
            return indices[name]
        raise AttributeError(name)

    def __repr__(self) -> str:
        from ._repr import quantities

        speed = f", {self.speed_m_s:.4g} m/s" if self.speed_m_s is not None else ""
        return (f"VehiclePerformance({self.road_label}{speed}, corners "
                f"{'/'.join(self.corners)}: {quantities(self.indices)})")

    def flat(self) -> dict[str, float | None]:
        """Every index under its flat name (``front.handling_rms``, ``driver.…``)."""
        out = dict(self.indices)
        for c, perf in self.corners.items():
            out.update({f"{c}.{k}": v for k, v in perf.indices().items()})
        for pt, vals in self.points.items():
            out.update({f"{pt}.{k}": v for k, v in vals.items()})
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: vehicle indices at the top level, ``corners`` and ``points`` nested."""
        return {
            **dict(self.indices),
            "corners": {c: {k: v for k, v in p.as_dict().items()
                            if k not in dict(_CONDITION_FIELDS)}
                        for c, p in self.corners.items()},
            "points": {pt: dict(v) for pt, v in self.points.items()},
            "road_convention": self.road_convention,
            "road_intensity_q": self.road_intensity_q,
            "speed_m_s": self.speed_m_s,
            "weighting": self.weighting,
            "road_label": self.road_label,
            **({"road_tracks": self.road_tracks} if self.road_tracks is not None else {}),
        }


class FrozenMapping(Mapping[str, Any]):
    """A read-only, picklable mapping (the nested parts of :class:`VehiclePerformance`)."""

    def __init__(self, data: Mapping[str, Any]) -> None:
        self._data = dict(data)

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __iter__(self) -> Any:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"FrozenMapping({self._data!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Mapping) and dict(self) == dict(other)

    def __hash__(self) -> int:
        return hash(tuple(self._data.items()))


def performance_of(system: LinearSystem) -> Any:
    """Evaluate every index of a numeric :class:`LinearSystem`: a :class:`Performance` for the
    quarter car, a :class:`VehiclePerformance` for a multi-corner vehicle."""
    X = covariance(system)
    values = {k: float(v) for k, v in indices_from_covariance(system, X).items()}
    md = system.metadata
    condition = dict(
        road_convention=md.get("road_convention", ""),
        road_intensity_q=float(system.q),
        speed_m_s=md.get("speed_m_s"),
        weighting=system.structure.weighting,
        road_label=md.get("road", {}).get("label", ""),
    )
    top = system.structure.topology
    if len(top.corners) == 1:
        return Performance(**{k: values.get(k) for k in INDEX_UNITS}, **condition)
    corners = {c: Performance(**{k: values.get(f"{c}.{k}") for k in INDEX_UNITS}, **condition)
               for c in top.corners}
    points = {pt: FrozenMapping({s.name: values.get(f"{pt}.{s.name}")
                                    for s in specs("point")}) for pt in top.points}
    vehicle = FrozenMapping({s.name: values.get(s.name) for s in specs("vehicle")})
    return VehiclePerformance(indices=vehicle, corners=FrozenMapping(corners),
                              points=FrozenMapping(points),
                              road_tracks=getattr(top, "road_tracks", None), **condition)


def evaluate(
    vehicle: Any,
    suspension: Any,
    road: Road,
    speed: float,
    *,
    weighting: str | None = "iso2631",
) -> Any:
    """Performance indices of ``vehicle`` with ``suspension`` on ``road`` at ``speed`` [m/s].

    Parameters
    ----------
    vehicle : QuarterCar or HalfCar
    suspension : ViscousDamper, Transducer, or a mapping corner -> element
        One element for every corner, or (half car) ``{"front": ..., "rear": ...}``.
    road : Road
    speed : float
        Vehicle speed [m/s] (see :func:`regenopt.mph`, :func:`regenopt.kmh`).
    weighting : {"iso2631", "zuo-nayfeh", None}
        Comfort weighting; None skips the comfort index.

    Returns
    -------
    Performance or VehiclePerformance
        A :class:`Performance` for a quarter car; a :class:`VehiclePerformance` for a half car
        (the rear wheel sees the front road (a + b)/V later, exactly).

    Raises
    ------
    ParameterError
        For invalid inputs (speed <= 0, unset load resistance ...).
    ModelError
        If the model is not asymptotically stable.
    """
    return performance_of(build_model(vehicle, suspension, road, speed, weighting=weighting))
