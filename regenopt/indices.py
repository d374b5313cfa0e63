"""The index registry: every performance index declared once, as data.

Each :class:`IndexSpec` says what an index is called (the key of ``evaluate --json``), its
unit, its label for tables and plots, the formula (a function of the mean squares and mean
products of the model's outputs, and of parameter values), how it scales with the road
intensity q, whether it is electrical, and whether it may be an objective or a limit.
:data:`REGISTRY` holds them in report order. Everything that lists indices (the
:class:`regenopt.h2.Performance` fields, :data:`regenopt.h2.INDEX_UNITS`, the ``evaluate``
table, plot labels, limits, CLI help, problem files) derives from it.

Scopes
------
``corner``
    One per corner: the quarter car's indices, unprefixed for the quarter car, prefixed with
    the corner (``front.handling_rms``) on a multi-corner vehicle.
``vehicle``
    Whole-vehicle indices of multi-corner vehicles (total power, heave and pitch acceleration
    at the CG, Wk-weighted comfort at the CG, worst-corner handling), unprefixed.
``point``
    One per named body point (seat), prefixed with the point (``driver.comfort_weighted_rms_m_s2``).

A new index is one :func:`register` call (or one entry below): name, unit, label, formula.

Examples
--------
>>> from regenopt.indices import REGISTRY, index_spec
>>> index_spec("power_electrical_W").unit, index_spec("power_electrical_W").electrical
('W', True)
>>> index_spec("front.handling_rms").name   # a corner's index resolves to its declaration
'handling_rms'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Literal

from .errors import ParameterError

__all__ = ["IndexSpec", "REGISTRY", "register", "index_spec", "specs", "unit_of",
           "label_of", "INDEX_UNITS", "ELECTRICAL_INDICES", "SEAT_FACTORS"]

Scope = Literal["corner", "vehicle", "point"]


@dataclass(frozen=True)
class IndexSpec:
    """The declaration of one performance index.

    Attributes
    ----------
    name : str
        Key in results (``evaluate --json``, CSV columns), local to its scope.
    unit : str
        SI unit (``"W"``, ``"m/s^2"``, ``"-"``).
    label : str
        Words for tables and axis labels.
    scope : {"corner", "vehicle", "point"}
        Where it is evaluated (see module notes).
    formula : str
        The quadratic form or output it reads, in words (for docs and help).
    compute : callable
        ``compute(reader)`` -> value (float or CasADi expression), or None where the index
        does not apply (e.g. electrical indices of a passive damper). The reader gives
        ``ms(output)``, ``mp(a, b)``, ``p(name)``, ``has(output)``, ``has_param(name)``,
        ``index(name)`` (another index of the same scope), ``has_vehicle(output)`` and
        ``ms_vehicle(output)`` (an unprefixed output of the vehicle, e.g. from a point's
        index), ``sqrt``, ``erfc``, ``maximum``.
    q_exponent : float or None
        The index is proportional to q**q_exponent at fixed design (0.5 for RMS values, 1 for
        powers, 0 for ratios); None where it is no power law (lift-off probability).
    electrical : bool
        An index of the electrical side (None for a passive damper).
    sense : {"min", "max", None}
        The natural direction as an objective (None: not an objective).
    limit : bool
        Whether it may be bounded in a problem or a selection.
    aggregate : (str, str) or None
        For a vehicle index that combines one corner index over the corners: ``("sum",
        corner_index)`` or ``("max", corner_index)`` (an optimiser replaces a max by an
        epigraph variable); None otherwise.
    """

    name: str
    unit: str
    label: str
    scope: Scope
    formula: str
    compute: Callable[[Any], Any]
    q_exponent: float | None = 0.5
    electrical: bool = False
    sense: Literal["min", "max"] | None = "min"
    limit: bool = True
    aggregate: tuple[Literal["sum", "max"], str] | None = None

    def scales_with(self, q_ratio: float) -> float | None:
        """The factor the index changes by when q is multiplied by ``q_ratio``."""
        return None if self.q_exponent is None else q_ratio ** self.q_exponent


REGISTRY: dict[str, IndexSpec] = {}


def register(spec: IndexSpec) -> IndexSpec:
    """Add an index to :data:`REGISTRY` (refusing a second declaration of a name in a scope)."""
    key = f"{spec.scope}:{spec.name}"
    if key in REGISTRY:
        raise ParameterError(f"index {spec.name!r} ({spec.scope}) is declared twice")
    REGISTRY[key] = spec
    return spec


def specs(scope: Scope) -> list[IndexSpec]:
    """The declared indices of ``scope``, in report order."""
    return [s for s in REGISTRY.values() if s.scope == scope]


def index_spec(name: str, *, multi_corner: bool = False) -> IndexSpec:
    """The declaration of a flat index name (``handling_rms``, ``front.handling_rms``,
    ``driver.comfort_weighted_rms_m_s2``, ``pitch_accel_rms_rad_s2``).

    An unprefixed name declared in both scopes (``power_electrical_W``) is the corner's on a
    quarter car and the vehicle total on a multi-corner vehicle: ``multi_corner`` says which.
    """
    order = ("vehicle", "corner", "point") if multi_corner else ("corner", "vehicle", "point")
    for scope in order:
        if f"{scope}:{name}" in REGISTRY:
            return REGISTRY[f"{scope}:{name}"]
    if "." in name:
        local = name.rsplit(".", 1)[1]
        for scope in ("corner", "point"):
            if f"{scope}:{local}" in REGISTRY:
                return REGISTRY[f"{scope}:{local}"]
    known = sorted({s.name for s in REGISTRY.values()})
    raise ParameterError(f"index {name!r} is unknown; indices: {', '.join(known)} (a corner's "
                         "or a point's with its prefix, e.g. front.handling_rms)")


def unit_of(name: str) -> str:
    """Unit of a flat index name."""
    return index_spec(name).unit


def label_of(name: str, *, multi_corner: bool = False) -> str:
    """Label of a flat index name, with the corner or point it belongs to (``multi_corner``:
    see :func:`index_spec`)."""
    spec = index_spec(name, multi_corner=multi_corner)
    if "." in name and name != spec.name:
        return f"{spec.label} ({name.rsplit('.', 1)[0]})"
    return spec.label


def _rms(output: str) -> Callable[[Any], Any]:
    return lambda r: r.sqrt(r.ms(output)) if r.has(output) else None


def _electrical(f: Callable[[Any], Any]) -> Callable[[Any], Any]:
    return lambda r: f(r) if r.has("current") else None


def _passive_power(r: Any) -> Any:
    if r.has_param("c_0"):
        return r.p("c_0") * r.ms("suspension_velocity")
    return r.index("power_mechanical_W")


def _efficiency(r: Any) -> Any:
    elec = r.index("power_electrical_W")
    return None if elec is None else elec / r.index("power_mechanical_W")


_C = "corner"
for _spec in (
    IndexSpec("comfort_weighted_rms_m_s2", "m/s^2",
              "ride comfort: weighted RMS body acceleration", _C,
              "RMS of the body acceleration through the comfort weighting (Wk or the seed's fit)",
              _rms("comfort_weighted")),
    IndexSpec("body_accel_rms_m_s2", "m/s^2", "unweighted RMS body acceleration", _C,
              "RMS vertical acceleration of the body point over the corner",
              _rms("body_acceleration")),
    IndexSpec("handling_rms", "-", "road handling: RMS dynamic/static tyre load", _C,
              "RMS of k1 z1 / ((m1 + body share) g)", _rms("tyre_load_ratio")),
    IndexSpec("liftoff_probability", "-", "wheel lift-off probability P(eta <= -1)", _C,
              "erfc(1/(sqrt(2) handling_rms))/2 for Gaussian eta: the one tail where the "
              "dynamic load unloads the tyre completely",
              lambda r: 0.5 * r.erfc(1.0 / (r.index("handling_rms") * math.sqrt(2.0))),
              q_exponent=None),
    IndexSpec("stroke_rms_m", "m", "RMS suspension stroke", _C, "RMS of z2", _rms("stroke")),
    IndexSpec("suspension_velocity_rms_m_s", "m/s", "RMS suspension velocity", _C,
              "RMS of the stroke velocity v", _rms("suspension_velocity")),
    IndexSpec("power_mechanical_W", "W", "mean power absorbed by the suspension", _C,
              "E[F v] with F the dissipative force of the corner's elements",
              lambda r: r.mp("dissipative_force", "suspension_velocity"), q_exponent=1.0,
              sense="max"),
    IndexSpec("power_electrical_W", "W", "mean electrical power at the load", _C,
              "R_e E[i^2]", _electrical(lambda r: r.p("R_e") * r.ms("current")),
              q_exponent=1.0, electrical=True, sense="max"),
    IndexSpec("power_coil_loss_W", "W", "mean coil (copper) loss", _C, "R E[i^2]",
              _electrical(lambda r: r.p("R") * r.ms("current")), q_exponent=1.0,
              electrical=True),
    IndexSpec("power_parasitic_W", "W", "mean parasitic loss", _C, "c_p E[v^2]",
              _electrical(lambda r: r.p("c_p") * r.ms("suspension_velocity")),
              q_exponent=1.0, electrical=True),
    IndexSpec("power_passive_W", "W", "mean power in the passive damper", _C,
              "c_0 E[v^2] (transducer) or c E[v^2] (passive damper)", _passive_power,
              q_exponent=1.0),
    IndexSpec("efficiency", "-", "harvesting efficiency P_e / P_mech", _C,
              "power_electrical_W / power_mechanical_W", _efficiency, q_exponent=0.0,
              electrical=True, sense="max"),
    IndexSpec("current_rms_A", "A", "RMS coil current", _C, "RMS of i", _rms("current"),
              electrical=True),
    IndexSpec("voltage_rms_V", "V", "RMS load voltage", _C, "RMS of R_e i",
              _rms("load_voltage"), electrical=True),
    IndexSpec("emf_rms_V", "V", "RMS back-EMF", _C, "RMS of M k_e v", _rms("emf"),
              electrical=True),
    IndexSpec("force_rms_N", "N", "RMS electromagnetic force (damper: c v)", _C,
              "RMS of the electromagnetic force M k_t i only (or of c v for a damper); the "
              "screw's total force is screw_force_rms_N",
              _rms("transducer_force")),
    # None for a passive damper, like the electrical indices (hence electrical=True)
    IndexSpec("screw_force_rms_N", "N", "RMS total transducer (screw) force", _C,
              "RMS of M k_t i + J M^2 (a_body point - a_wheel) + c_p v: electromagnetic, "
              "inertance and parasitic force; c_0 is a separate damper, not in the screw",
              _rms("screw_force"), electrical=True),
    IndexSpec("power_nonconservative_W", "W", "non-conservative machine power (k_e != k_t)", _C,
              "E[F_em v] - (R + R_e) E[i^2] = (k_t/k_e - 1)(R + R_e) E[i^2] (stationary); "
              "0 for an ideal machine (k_e = k_t), negative where it creates power",
              _electrical(lambda r: (r.p("k_t") / r.p("k_e") - 1.0)
                          * (r.p("R") + r.p("R_e")) * r.ms("current")),
              q_exponent=1.0, electrical=True),
):
    register(_spec)


def _corner_sum(name: str) -> Callable[[Any], Any]:
    def total(r: Any) -> Any:
        parts = [v for v in r.corner_indices(name) if v is not None]
        if not parts:
            return None
        out = parts[0]
        for v in parts[1:]:
            out = out + v
        return out
    return total


def _corner_max(name: str) -> Callable[[Any], Any]:
    def worst(r: Any) -> Any:
        parts = r.corner_indices(name)
        out = parts[0]
        for v in parts[1:]:
            out = r.maximum(out, v)
        return out
    return worst


def _vehicle_efficiency(r: Any) -> Any:
    elec = r.index("power_electrical_W")
    return None if elec is None else elec / r.index("power_mechanical_W")


_V = "vehicle"
for _spec in (
    IndexSpec("comfort_weighted_rms_m_s2", "m/s^2",
              "ride comfort: weighted RMS heave acceleration at the CG", _V,
              "RMS of the CG's vertical acceleration through the comfort weighting",
              _rms("comfort_weighted")),
    IndexSpec("heave_accel_rms_m_s2", "m/s^2", "RMS heave acceleration at the CG", _V,
              "RMS of the body's vertical acceleration at the CG", _rms("body_acceleration")),
    IndexSpec("pitch_accel_rms_rad_s2", "rad/s^2", "RMS pitch acceleration", _V,
              "RMS of the body's pitch acceleration", _rms("pitch_acceleration")),
    IndexSpec("roll_accel_rms_rad_s2", "rad/s^2", "RMS roll acceleration", _V,
              "RMS of the body's roll acceleration (full car)", _rms("roll_acceleration")),
    IndexSpec("pitch_weighted_rms_rad_s2", "rad/s^2",
              "ride comfort: We-weighted RMS pitch acceleration", _V,
              "RMS of the pitch acceleration through ISO 2631-1 We (full car)",
              _rms("pitch_weighted")),
    IndexSpec("roll_weighted_rms_rad_s2", "rad/s^2",
              "ride comfort: We-weighted RMS roll acceleration", _V,
              "RMS of the roll acceleration through ISO 2631-1 We (full car)",
              _rms("roll_weighted")),
    IndexSpec("handling_rms_worst", "-", "road handling: worst corner's RMS tyre load", _V,
              "max over the corners of handling_rms", _corner_max("handling_rms"),
              aggregate=("max", "handling_rms")),
    IndexSpec("power_mechanical_W", "W", "mean power absorbed by all suspensions", _V,
              "sum over the corners of power_mechanical_W", _corner_sum("power_mechanical_W"),
              q_exponent=1.0, sense="max", aggregate=("sum", "power_mechanical_W")),
    IndexSpec("power_electrical_W", "W", "mean electrical power at all loads", _V,
              "sum over the corners of power_electrical_W", _corner_sum("power_electrical_W"),
              q_exponent=1.0, electrical=True, sense="max",
              aggregate=("sum", "power_electrical_W")),
    IndexSpec("efficiency", "-", "harvesting efficiency of the vehicle", _V,
              "power_electrical_W / power_mechanical_W (totals)", _vehicle_efficiency,
              q_exponent=0.0, electrical=True, sense="max"),
):
    register(_spec)

#: ISO 2631-1:1997 clause 8.2.3 (comfort), multiplying factors at the seat surface of a seated
#: person: 1 for the z axis, 0.63 m/rad for roll (r_x) and 0.4 m/rad for pitch (r_y).
SEAT_FACTORS = {"z": 1.0, "roll": 0.63, "pitch": 0.4}


def _vibration_total_value(r: Any) -> Any:
    if not (r.has("comfort_weighted") and r.has_vehicle("pitch_weighted")
            and r.has_vehicle("roll_weighted")):
        return None
    return r.sqrt(SEAT_FACTORS["z"] ** 2 * r.ms("comfort_weighted")
                  + SEAT_FACTORS["pitch"] ** 2 * r.ms_vehicle("pitch_weighted")
                  + SEAT_FACTORS["roll"] ** 2 * r.ms_vehicle("roll_weighted"))


_P = "point"
for _spec in (
    IndexSpec("comfort_weighted_rms_m_s2", "m/s^2",
              "ride comfort: weighted RMS vertical acceleration", _P,
              "RMS of the point's vertical acceleration through the comfort weighting",
              _rms("comfort_weighted")),
    IndexSpec("body_accel_rms_m_s2", "m/s^2", "RMS vertical acceleration", _P,
              "RMS of the point's vertical acceleration", _rms("body_acceleration")),
    IndexSpec("vibration_total_value_m_s2", "m/s^2",
              "ride comfort: point vibration total value (z, pitch, roll)", _P,
              "sqrt(a_wz^2 + (0.4 a_w,pitch)^2 + (0.63 a_w,roll)^2): ISO 2631-1 8.2.3 seat "
              "surface factors, Wk on z, We on the rotations (full car)",
              _vibration_total_value),
):
    register(_spec)

#: Every corner index and its unit; the names of ``regenopt evaluate --json`` (quarter car).
INDEX_UNITS: dict[str, str] = {s.name: s.unit for s in specs("corner")}
#: The corner indices that are ``None`` for a passive damper.
ELECTRICAL_INDICES: tuple[str, ...] = tuple(s.name for s in specs("corner") if s.electrical)
