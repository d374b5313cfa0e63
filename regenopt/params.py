"""Parameters of a quarter car and of its suspension element, in SI units.

All parameter objects are frozen, keyword-only dataclasses, validated at construction. Changed
copies are made with :func:`dataclasses.replace`, which validates again.

Presets
-------
``zuo2013-midsize``
    The nominal mid-size passenger car of Zuo & Zhang (2013), section 3 (values taken there
    from Zuo & Nayfeh 2003): m1 = 40 kg, m2 = 362.7 kg, k1 = 182 087 N/m, k2 = 20 053 N/m,
    with the viscous damper c2 = 1388 N s/m (:data:`DAMPER_PRESETS`).
``ref-ballscrew``
    The reference ball-screw electromagnetic transducer of the regenopt reference problem;
    see :data:`TRANSDUCER_PRESETS` for where each number comes from.

TOML files
----------
A vehicle file holds a ``[vehicle]`` table with keys ``m1, m2, k1, k2`` and optional ``c1`` and
``name``; a transducer file holds a ``[transducer]`` table with ``k_e, k_t, R`` and exactly one
of ``M`` or ``lead``, optional ``R_e, L, J, c_p, c_0, name`` and ``allow_unequal_constants``
(true to accept k_t > k_e). Numbers must be TOML numbers (``m1 = 40``, not ``"40"``).
Unknown keys are errors.

Examples
--------
>>> from regenopt.params import QuarterCar, Transducer
>>> car = QuarterCar(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0)
>>> round(car.static_tyre_load, 1)
3949.1
>>> t = Transducer.from_lead(lead=0.010, k_e=0.1, k_t=0.1, R=0.5, R_e=2.0)
>>> round(t.M, 2), round(t.equivalent_damping, 1)
(628.32, 1579.1)
"""

from __future__ import annotations

import math
import numbers
import tomllib
from dataclasses import MISSING, dataclass, fields, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .errors import ParameterError
from .io import not_utf8
from .units import STANDARD_GRAVITY

__all__ = [
    "QuarterCar",
    "Corner",
    "HalfCar",
    "FullCar",
    "Vehicle",
    "ViscousDamper",
    "Transducer",
    "VEHICLE_PRESETS",
    "DAMPER_PRESETS",
    "TRANSDUCER_PRESETS",
    "get_vehicle",
    "get_transducer",
    "load_vehicle",
    "load_transducer",
    "check_number",
    "is_real_number",
    "check_model_values",
    "KE_KT_RTOL",
]


def is_real_number(value: Any) -> bool:
    """True for a real int or float (numpy's included, a 0-d array of one too); False for a
    bool, a string, None, a complex number or anything else.

    Examples
    --------
    >>> [is_real_number(v) for v in (1, 2.5, True, "40", None, 1j)]
    [True, True, False, False, False, False]
    """
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, numbers.Real):
        return True
    return (isinstance(value, np.ndarray) and value.ndim == 0
            and value.dtype.kind in "iuf")


def check_number(
    name: str,
    value: Any,
    *,
    unit: str,
    description: str = "",
    positive: bool = False,
    nonnegative: bool = False,
) -> float:
    """Return ``value`` as a finite float, or raise :class:`ParameterError` naming it.

    Parameters
    ----------
    name : str
        Symbol of the parameter as the user knows it (``"k1"``).
    value : object
        The value to check.
    unit : str
        SI unit shown in the message (``"N/m"``).
    description : str, optional
        Plain-words meaning (``"tyre stiffness"``).
    positive, nonnegative : bool
        The rule to enforce.

    A number is a real int or float (numpy's too): a bool, a string (even ``"40"``), None or
    a complex number is refused, with its type in the message.

    Examples
    --------
    >>> check_number("k1", -1.2e5, unit="N/m", description="tyre stiffness", positive=True)
    Traceback (most recent call last):
    ...
    regenopt.errors.ParameterError: k1 (tyre stiffness) must be > 0 [N/m]; got -120000.0
    >>> check_number("m1", "40", unit="kg", description="wheel (unsprung) mass")
    Traceback (most recent call last):
    ...
    regenopt.errors.ParameterError: m1 (wheel (unsprung) mass) must be a number [kg]; got '40' (str; a number is an int or a float)
    """
    label = f"{name} ({description})" if description else name
    if not is_real_number(value):
        raise ParameterError(f"{label} must be a number [{unit}]; got {value!r} "
                             f"({type(value).__name__}; a number is an int or a float)")
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(f"{label} must be finite [{unit}]; got {value!r}")
    if positive and not number > 0:
        raise ParameterError(f"{label} must be > 0 [{unit}]; got {number!r}")
    if nonnegative and not number >= 0:
        raise ParameterError(f"{label} must be >= 0 [{unit}]; got {number!r}")
    return number


def _validate(obj: Any, rules: Mapping[str, tuple[str, str, str]]) -> None:
    """Check and normalise the float fields of a frozen dataclass in place (every parameter
    class calls it from ``__post_init__``).

    ``rules`` maps a field name to ``(unit, description, rule)`` with rule one of
    ``"positive"``, ``"nonnegative"``, ``"any"`` or ``"scale"`` (> 0 and within
    :data:`SCALE_RANGE`, for a value whose inverse square weights an objective). A value must be
    a real int or float
    (:func:`check_number`); ``None`` only where the field's default is ``None`` (not chosen
    yet, such as a transducer's ``R_e``). A ``name`` field must be a string.
    """
    optional = {f.name for f in fields(obj) if f.default is None}
    label = getattr(obj, "name", "")
    if not isinstance(label, str):
        raise ParameterError(f"name (label of the {type(obj).__name__}) must be a string; got "
                             f"{type(label).__name__} {label!r}")
    for name, (unit, description, rule) in rules.items():
        value = getattr(obj, name)
        if value is None and name in optional:
            continue
        number = check_number(
            name,
            value,
            unit=unit,
            description=description,
            positive=rule in ("positive", "scale"),
            nonnegative=rule == "nonnegative",
        )
        if rule == "scale" and not SCALE_RANGE[0] <= number <= SCALE_RANGE[1]:
            raise ParameterError(
                f"{name} ({description}) must be within {SCALE_RANGE[0]:.0e} ... "
                f"{SCALE_RANGE[1]:.0e} [{unit}] (its inverse square must be a normal double); "
                f"got {number!r}")
        object.__setattr__(obj, name, number)


#: Range of a scale whose inverse square weights an objective (rule ``"scale"`` of
#: :func:`_validate`): 1/s² stays a normal double, far from overflow, for every s in it.
SCALE_RANGE = (1e-100, 1e100)

_VEHICLE_RULES = {
    "m1": ("kg", "wheel (unsprung) mass", "positive"),
    "m2": ("kg", "body (sprung) mass", "positive"),
    "k1": ("N/m", "tyre stiffness", "positive"),
    "k2": ("N/m", "suspension spring stiffness", "positive"),
    "c1": ("N s/m", "tyre damping", "nonnegative"),
}


@dataclass(frozen=True, kw_only=True)
class QuarterCar:
    """One corner of a vehicle: wheel and body masses, tyre and suspension springs.

    Parameters
    ----------
    m1 : float
        Wheel (unsprung) mass [kg].
    m2 : float
        Body (sprung) mass carried by this corner [kg].
    k1 : float
        Tyre vertical stiffness [N/m].
    k2 : float
        Suspension spring stiffness [N/m].
    c1 : float, optional
        Tyre damping [N s/m], default 0. With ``c1 > 0`` the tyre force has a direct
        feed-through of the white road velocity.
    name : str, optional
        Label used in reports.
    """

    m1: float
    m2: float
    k1: float
    k2: float
    c1: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        _validate(self, _VEHICLE_RULES)

    @property
    def static_tyre_load(self) -> float:
        """Static tyre-ground contact force (m1 + m2)·g [N]."""
        return (self.m1 + self.m2) * STANDARD_GRAVITY

    corner_names = ("",)

    def topology(self) -> Any:
        """The topology of :mod:`regenopt.vehicles` (one corner carrying m2 in heave)."""
        from .vehicles import QuarterCarTopology

        return QuarterCarTopology()

    def corner(self, name: str) -> "QuarterCar":
        """The single corner ``""`` (the quarter car itself)."""
        if name != "":
            raise ParameterError(f"a quarter car has one corner (no name); got {name!r}")
        return self

    def model_values(self, speed: float) -> dict[str, float]:
        """Values of the body and corner for :func:`regenopt.model.assemble` (not the road's
        nor the elements')."""
        return {"m1": self.m1, "m2": self.m2, "k1": self.k1, "k2": self.k2, "c1": self.c1}


_CORNER_RULES = {k: v for k, v in _VEHICLE_RULES.items() if k != "m2"}


@dataclass(frozen=True, kw_only=True)
class Corner:
    """One wheel of a multi-corner vehicle: unsprung mass, tyre and suspension spring.

    The body mass a corner carries follows from the vehicle's geometry (for a half car the
    front share is m_body·b/(a + b)).

    Parameters
    ----------
    m1 : float
        Wheel (unsprung) mass [kg].
    k1 : float
        Tyre vertical stiffness [N/m].
    k2 : float
        Suspension spring stiffness [N/m].
    c1 : float, optional
        Tyre damping [N s/m], default 0.
    """

    m1: float
    k1: float
    k2: float
    c1: float = 0.0

    def __post_init__(self) -> None:
        _validate(self, _CORNER_RULES)


_HALF_CAR_RULES = {
    "m_body": ("kg", "sprung mass of the half vehicle", "positive"),
    "I_pitch": ("kg m^2", "pitch inertia of the half vehicle about its CG", "positive"),
    "a": ("m", "CG to front axle", "positive"),
    "b": ("m", "CG to rear axle", "positive"),
}


@dataclass(frozen=True, kw_only=True)
class HalfCar:
    """Pitch-plane half vehicle: a body in heave and pitch on a front and a rear corner.

    Parameters
    ----------
    m_body : float
        Sprung mass of the half vehicle [kg].
    I_pitch : float
        Pitch inertia of the half vehicle about its centre of gravity [kg m^2].
    a, b : float
        Distances from the centre of gravity to the front and to the rear axle [m].
    front, rear : Corner
        The two corners.
    points : mapping of str to float, optional
        Named body points for comfort indices: x position [m] ahead of the CG (negative:
        behind it). Default ``{"driver": -0.2}``; stored as a tuple of (name, x) pairs
        (:attr:`point_positions` gives the dictionary). The point at x moves z - x·θ (θ positive
        nose down), so the front axle is x = a and the rear axle x = -b.
    name : str, optional
        Label used in reports.

    Notes
    -----
    The body point over the front axle moves z - a·θ, over the rear axle z + b·θ. The static
    tyre load of a corner is (m1 + its body share)·g with the shares m_body·b/(a + b) (front)
    and m_body·a/(a + b) (rear). With I_pitch = m_body·a·b (dynamic index 1) the two corners
    are two independent quarter cars with those body masses.

    Examples
    --------
    >>> car = HalfCar(m_body=725.4, I_pitch=1200.0, a=1.2, b=1.5,
    ...               front=Corner(m1=40.0, k1=182087.0, k2=20053.0),
    ...               rear=Corner(m1=40.0, k1=182087.0, k2=20053.0))
    >>> round(car.body_share("front"), 1), round(car.dynamic_index, 3)
    (403.0, 0.919)
    """

    m_body: float
    I_pitch: float
    a: float
    b: float
    front: Corner
    rear: Corner
    points: Any = (("driver", -0.2),)
    name: str = ""

    def __post_init__(self) -> None:
        _validate(self, _HALF_CAR_RULES)
        for label in ("front", "rear"):
            if not isinstance(getattr(self, label), Corner):
                raise ParameterError(f"{label} must be a Corner (m1, k1, k2, c1); got "
                                     f"{type(getattr(self, label)).__name__}")
        raw = self.points
        if isinstance(raw, Mapping):
            raw = tuple(raw.items())
        try:
            pairs = [(k, x) for k, x in raw]
        except (TypeError, ValueError):
            raise ParameterError(f"points must be a table of name = x [m]; got {self.points!r}"
                                 ) from None
        points = []
        for key, x in pairs:
            if not isinstance(key, str) or not key.isidentifier() or key in ("front", "rear"):
                raise ParameterError(f"point name {key!r} must be an identifier other than "
                                     "front and rear (e.g. driver)")
            points.append((key, check_number(f"points.{key}", x, unit="m",
                                             description="x ahead of the CG")))
        object.__setattr__(self, "points", tuple(points))

    corner_names = ("front", "rear")

    @property
    def point_positions(self) -> dict[str, float]:
        """Named body points: name -> x ahead of the CG [m]."""
        return dict(self.points)

    @property
    def wheelbase(self) -> float:
        """a + b [m]."""
        return self.a + self.b

    @property
    def dynamic_index(self) -> float:
        """I_pitch/(m_body·a·b) [-]: 1 decouples front and rear."""
        return self.I_pitch / (self.m_body * self.a * self.b)

    def corner(self, name: str) -> Corner:
        """The corner ``"front"`` or ``"rear"``."""
        if name not in self.corner_names:
            raise ParameterError(f"corner must be one of front, rear; got {name!r}")
        return getattr(self, name)

    def body_share(self, name: str) -> float:
        """Body mass statically carried by corner ``name`` [kg]."""
        self.corner(name)  # validates the name
        return self.topology().body_share(self.model_values(0.0), name)  # one formula

    def static_tyre_load(self, name: str) -> float:
        """Static tyre load of corner ``name``, (m1 + body share)·g [N]."""
        return (self.corner(name).m1 + self.body_share(name)) * STANDARD_GRAVITY

    def topology(self) -> Any:
        """The topology of :mod:`regenopt.vehicles` (heave and pitch on front and rear)."""
        from .vehicles import HalfCarTopology

        return HalfCarTopology(points=tuple(name for name, _ in self.points))

    def model_values(self, speed: float) -> dict[str, float]:
        """Values of the body and corners for :func:`regenopt.model.assemble` (flat names:
        ``m_body, I_pitch, a, b, speed, <point>.x, front.m1, ...``)."""
        values = {"m_body": self.m_body, "I_pitch": self.I_pitch, "a": self.a, "b": self.b,
                  "speed": float(speed)}
        values.update({f"{pt}.x": x for pt, x in self.points})
        for name in self.corner_names:
            c = self.corner(name)
            values.update({f"{name}.m1": c.m1, f"{name}.k1": c.k1, f"{name}.k2": c.k2,
                           f"{name}.c1": c.c1})
        return values

    def equivalent_quarter_cars(self) -> dict[str, QuarterCar]:
        """The two quarter cars a dynamic index of 1 decouples the half car into."""
        return {n: QuarterCar(m1=self.corner(n).m1, m2=self.body_share(n), k1=self.corner(n).k1,
                              k2=self.corner(n).k2, c1=self.corner(n).c1,
                              name=f"{self.name or 'half car'} {n}")
                for n in self.corner_names}


_FULL_CAR_RULES = {
    "m_body": ("kg", "sprung mass of the vehicle", "positive"),
    "I_pitch": ("kg m^2", "pitch inertia of the sprung mass about its CG", "positive"),
    "I_roll": ("kg m^2", "roll inertia of the sprung mass about its CG", "positive"),
    "a": ("m", "CG to front axle", "positive"),
    "b": ("m", "CG to rear axle", "positive"),
    "track_front": ("m", "front track width", "positive"),
    "track_rear": ("m", "rear track width", "positive"),
    "k_arb_front": ("N/m", "front anti-roll bar wheel rate", "nonnegative"),
    "k_arb_rear": ("N/m", "rear anti-roll bar wheel rate", "nonnegative"),
}


@dataclass(frozen=True, kw_only=True)
class FullCar:
    """A vehicle body in heave, pitch and roll on four corners.

    Parameters
    ----------
    m_body : float
        Sprung mass [kg].
    I_pitch, I_roll : float
        Pitch and roll inertia of the sprung mass about its centre of gravity [kg m^2].
    a, b : float
        Distances from the centre of gravity to the front and to the rear axle [m].
    track_front, track_rear : float
        Track widths [m]; the CG is on the centre line.
    front_left, front_right, rear_left, rear_right : Corner
        The four corners.
    k_arb_front, k_arb_rear : float, optional
        Anti-roll bar wheel rates [N/m], default 0: an axle's bar adds -k_arb (z2_left -
        z2_right) to the left suspension force and the opposite to the right one.
    points : mapping of str to (float, float), optional
        Named body points (seats): x ahead of the CG and y left of the centre line [m].
        Default driver (-0.2, 0.37) and rear passenger (-1.0, -0.37).
    road_tracks : {"isotropic", "correlated", "independent"}, optional
        The left/right road model the car is analysed on (:mod:`regenopt.tracks`), default
        ``"isotropic"``; recorded with every result.
    name : str, optional
        Label used in reports.

    Notes
    -----
    The point at (x, y) moves z - x·θ + y·φ (θ nose down, φ left side up). The static tyre
    load of a front corner is (m1 + m_body·b/(2(a + b)))·g, of a rear corner
    (m1 + m_body·a/(2(a + b)))·g. With fully correlated tracks, no anti-roll bars and equal
    left and right corners the roll is not excited and each side is the half car of half the
    mass and pitch inertia (:meth:`half_car`).

    Examples
    --------
    >>> from regenopt.params import VEHICLE_PRESETS
    >>> car = VEHICLE_PRESETS["zuo2013-full-car"]
    >>> round(car.body_share("front_left"), 1), car.road_tracks
    (403.0, 'isotropic')
    """

    m_body: float
    I_pitch: float
    I_roll: float
    a: float
    b: float
    track_front: float
    track_rear: float
    front_left: Corner
    front_right: Corner
    rear_left: Corner
    rear_right: Corner
    k_arb_front: float = 0.0
    k_arb_rear: float = 0.0
    points: Any = (("driver", (-0.2, 0.37)), ("rear_passenger", (-1.0, -0.37)))
    road_tracks: str = "isotropic"
    name: str = ""

    def __post_init__(self) -> None:
        from .tracks import check_track_model
        from .vehicles import FULL_CAR_CORNERS

        _validate(self, _FULL_CAR_RULES)
        for label in FULL_CAR_CORNERS:
            if not isinstance(getattr(self, label), Corner):
                raise ParameterError(f"{label} must be a Corner (m1, k1, k2, c1); got "
                                     f"{type(getattr(self, label)).__name__}")
        check_track_model(self.road_tracks)
        raw = self.points
        if isinstance(raw, Mapping):
            raw = tuple(raw.items())
        try:
            pairs = [(k, xy) for k, xy in raw]
        except (TypeError, ValueError):
            raise ParameterError("points must be a table of name = [x, y] [m]; got "
                                 f"{self.points!r}") from None
        points = []
        for key, xy in pairs:
            if not isinstance(key, str) or not key.isidentifier() or key in FULL_CAR_CORNERS:
                raise ParameterError(f"point name {key!r} must be an identifier other than "
                                     "the corner names (e.g. driver)")
            if isinstance(xy, (str, bytes)) or not hasattr(xy, "__len__") or len(xy) != 2:
                raise ParameterError(f"points.{key} must be [x, y] [m] (x ahead of the CG, y "
                                     f"left of the centre line); got {xy!r}")
            points.append((key, (check_number(f"points.{key}.x", xy[0], unit="m",
                                              description="x ahead of the CG"),
                                 check_number(f"points.{key}.y", xy[1], unit="m",
                                              description="y left of the centre line"))))
        object.__setattr__(self, "points", tuple(points))

    corner_names = ("front_left", "front_right", "rear_left", "rear_right")

    @property
    def point_positions(self) -> dict[str, tuple[float, float]]:
        """Named body points: name -> (x, y) [m]."""
        return dict(self.points)

    @property
    def wheelbase(self) -> float:
        """a + b [m]."""
        return self.a + self.b

    def corner(self, name: str) -> Corner:
        """One of the corners ``front_left``, ``front_right``, ``rear_left``, ``rear_right``."""
        if name not in self.corner_names:
            raise ParameterError(f"corner must be one of {', '.join(self.corner_names)}; got "
                                 f"{name!r}")
        return getattr(self, name)

    def body_share(self, name: str) -> float:
        """Body mass statically carried by corner ``name`` [kg]."""
        self.corner(name)
        return self.topology().body_share(self.model_values(0.0), name)  # one formula

    def static_tyre_load(self, name: str) -> float:
        """Static tyre load of corner ``name``, (m1 + body share)·g [N]."""
        return (self.corner(name).m1 + self.body_share(name)) * STANDARD_GRAVITY

    def topology(self) -> Any:
        """The topology of :mod:`regenopt.vehicles` (heave, pitch, roll on four corners)."""
        from .vehicles import FullCarTopology

        return FullCarTopology(points=tuple(name for name, _ in self.points),
                               road_tracks=self.road_tracks)

    def model_values(self, speed: float) -> dict[str, float]:
        """Values of the body and corners for :func:`regenopt.model.assemble`."""
        values = {k: getattr(self, k) for k in _FULL_CAR_RULES}
        values["speed"] = float(speed)
        for pt, (x, y) in self.points:
            values.update({f"{pt}.x": x, f"{pt}.y": y})
        for name in self.corner_names:
            c = self.corner(name)
            values.update({f"{name}.m1": c.m1, f"{name}.k1": c.k1, f"{name}.k2": c.k2,
                           f"{name}.c1": c.c1})
        return values

    def half_car(self, side: str = "left") -> HalfCar:
        """The half car of one side: half the sprung mass and pitch inertia, that side's
        corners and the points (x only). With correlated tracks, no anti-roll bars and equal
        sides the full car moves as two of these."""
        if side not in ("left", "right"):
            raise ParameterError(f"side must be 'left' or 'right'; got {side!r}")
        return HalfCar(m_body=0.5 * self.m_body, I_pitch=0.5 * self.I_pitch, a=self.a,
                       b=self.b, front=self.corner(f"front_{side}"),
                       rear=self.corner(f"rear_{side}"),
                       points={pt: xy[0] for pt, xy in self.points},
                       name=f"{self.name or 'full car'} {side} half")


Vehicle = QuarterCar | HalfCar | FullCar


_DAMPER_RULES = {"c": ("N s/m", "damping coefficient", "nonnegative")}


@dataclass(frozen=True, kw_only=True)
class ViscousDamper:
    """A passive linear viscous damper between body and wheel.

    Parameters
    ----------
    c : float
        Damping coefficient [N s/m], >= 0.
    name : str, optional
        Label used in reports.
    """

    c: float
    name: str = ""

    def __post_init__(self) -> None:
        _validate(self, _DAMPER_RULES)

    def element_structure(self) -> Any:
        """The element structure of :mod:`regenopt.elements` (a viscous damper)."""
        from .elements import Viscous

        return Viscous()

    def element_values(self) -> dict[str, float]:
        """Values under the element's parameter names."""
        return {"c": self.c}


_TRANSDUCER_RULES = {
    "k_e": ("V s/rad", "back-EMF constant", "positive"),
    "k_t": ("N m/A", "torque constant", "positive"),
    "M": ("rad/m", "motion amplification", "positive"),
    "R": ("Ohm", "coil resistance", "positive"),
    "R_e": ("Ohm", "external load resistance", "nonnegative"),
    "L": ("H", "coil inductance", "nonnegative"),
    "J": ("kg m^2", "rotor and screw inertia", "nonnegative"),
    "c_p": ("N s/m", "parasitic damping", "nonnegative"),
    "c_0": ("N s/m", "parallel passive damping", "nonnegative"),
}


#: Largest relative difference |k_e - k_t| / max(k_e, k_t) a :class:`Transducer` accepts
#: without ``allow_unequal_constants`` (rounding of a unit conversion, not a model choice).
KE_KT_RTOL = 1e-9


@dataclass(frozen=True, kw_only=True)
class Transducer:
    """A rotary electromagnetic transducer driven through a motion amplifier.

    Parameters
    ----------
    k_e : float
        Back-EMF constant [V s/rad].
    k_t : float
        Torque constant [N m/A] (equal to ``k_e`` in SI units for an ideal machine).
    M : float
        Motion amplification [rad/m]: 2π/lead for a ball screw, 1/r for a rack and pinion.
    R : float
        Coil (internal) resistance [Ohm], > 0.
    R_e : float or None, optional
        External load resistance emulated by the power converter [Ohm]. ``None`` (default)
        means not chosen yet; the model builder then refuses to build.
    L : float, optional
        Coil inductance [H], default 0 (ideal-damper limit, no current state).
    J : float, optional
        Rotor plus screw inertia [kg m^2], default 0. Acts as an inerter of inertance J·M².
    c_p : float, optional
        Parasitic (friction, viscous) damping in parallel [N s/m], default 0.
    c_0 : float, optional
        Parallel passive damper [N s/m], default 0.
    name : str, optional
        Label used in reports.
    allow_unequal_constants : bool, optional
        Accept k_t > k_e (default False: refused). An ideal machine has k_e [V s/rad] = k_t
        [N m/A] in SI units; with k_t > k_e the machine loses the power
        E[F_em v] - (R + R_e) E[i²] = (k_t/k_e - 1)(R + R_e) E[i²] >= 0, reported as
        ``power_nonconservative_W``. k_t < k_e is refused even then: that machine would
        create power, and the load could receive more than the mechanical input.

    Raises
    ------
    ParameterError
        For an invalid value (a number must be a real int or float: not a bool, a string or
        None), if |k_e - k_t| > 1e-9 max(k_e, k_t) (:data:`KE_KT_RTOL`) without
        ``allow_unequal_constants=True``, or if k_t < k_e (1 - 1e-9).

    Notes
    -----
    With L = 0 the transducer acts as a viscous damper of coefficient
    ``c_eq = M² k_e k_t / (R + R_e)`` (seed Eq. 2, with k_e k_t in place of its k_e²).
    """

    k_e: float
    k_t: float
    M: float
    R: float
    R_e: float | None = None
    L: float = 0.0
    J: float = 0.0
    c_p: float = 0.0
    c_0: float = 0.0
    name: str = ""
    allow_unequal_constants: bool = False

    def __post_init__(self) -> None:
        _validate(self, _TRANSDUCER_RULES)
        if not isinstance(self.allow_unequal_constants, bool):
            raise ParameterError(
                "allow_unequal_constants (accept k_e != k_t) must be true or false; got "
                f"{self.allow_unequal_constants!r}")
        if (abs(self.k_e - self.k_t) > KE_KT_RTOL * max(self.k_e, self.k_t)
                and not self.allow_unequal_constants):
            raise ParameterError(
                f"k_e (back-EMF constant) = {self.k_e!r} V s/rad and k_t (torque constant) = "
                f"{self.k_t!r} N m/A must be equal (relative difference <= {KE_KT_RTOL:g}): an "
                "ideal machine has k_e = k_t in SI units; set allow_unequal_constants = true "
                "to accept the mismatch (the model then loses power in the machine)")
        if self.k_t < self.k_e * (1.0 - KE_KT_RTOL):
            raise ParameterError(
                f"k_t (torque constant) = {self.k_t!r} N m/A is below k_e (back-EMF constant) = "
                f"{self.k_e!r} V s/rad: such a machine creates power (the load would receive "
                "more than the mechanical input); allow_unequal_constants accepts only "
                "k_t >= k_e, a machine that loses power")

    @classmethod
    def from_lead(cls, *, lead: float, **kwargs: Any) -> "Transducer":
        """Build a ball-screw transducer from its lead [m/rev]: M = 2π/lead."""
        lead = check_number("lead", lead, unit="m", description="ball-screw lead", positive=True)
        return cls(M=2.0 * math.pi / lead, **kwargs)

    @property
    def lead(self) -> float:
        """Equivalent ball-screw lead 2π/M [m]."""
        return 2.0 * math.pi / self.M

    @property
    def inertance(self) -> float:
        """Inertance of the rotating parts seen between body and wheel, J·M² [kg]."""
        return self.J * self.M**2

    @property
    def equivalent_damping(self) -> float:
        """Electrical damping with L = 0, M² k_e k_t / (R + R_e) [N s/m]."""
        return self.M**2 * self.k_e * self.k_t / (self.R + self._load())

    def with_load(self, R_e: float) -> "Transducer":
        """A copy with the external load resistance set to ``R_e`` [Ohm]."""
        return replace(self, R_e=R_e)

    def element_structure(self) -> Any:
        """The element structure of :mod:`regenopt.elements` (states for L > 0, inerter for
        J > 0)."""
        from .elements import Transducer as TransducerElement

        return TransducerElement(inductance=self.L > 0, inerter=self.J > 0)

    def element_values(self) -> dict[str, float]:
        """Values under the element's parameter names (the load must be set)."""
        return {"k_e": self.k_e, "k_t": self.k_t, "M": self.M, "R": self.R,
                "R_e": self._load(), "L": self.L, "J": self.J, "c_p": self.c_p,
                "c_0": self.c_0}

    def _load(self) -> float:
        if self.R_e is None:
            raise ParameterError(
                "R_e (external load resistance) is not set [Ohm]; give it, e.g. "
                "transducer.with_load(5.0) or --load-resistance 5"
            )
        return self.R_e


#: Values of :func:`regenopt.model.assemble` that must be > 0 whatever the model (the mass
#: matrix is inverted), by local name; other signs are the model's business (a negative
#: damping or a zero spring is a legitimate low-level model, judged by the stability verdict).
_MODEL_VALUE_RULES: dict[str, tuple[str, str, str]] = {
    name: rules[name] for rules, names in ((_VEHICLE_RULES, ("m1", "m2")),
                                           (_FULL_CAR_RULES, ("m_body", "I_pitch", "I_roll")))
    for name in names}


def check_model_values(values: Mapping[str, Any], names: Any) -> None:
    """Check the numeric values among ``values[name]`` for ``name`` in ``names`` (the flat
    values of :func:`regenopt.model.assemble`).

    A value must be a real, finite int or float (not a bool, a string or None); ``q`` must be
    a road intensity of :func:`regenopt.road.check_intensity` (>= 1e-200 m^2/s); masses and
    inertias (``m1``, ``front.m1``, ``m_body`` ...) must be > 0. Symbolic values (CasADi) are
    left to the solver.

    Raises
    ------
    ParameterError
        Naming the value, its rule and the value or type received.
    """
    from .road import check_intensity

    for name in names:
        value = values[name]
        if type(value).__module__.split(".")[0] == "casadi":
            continue  # a CasADi symbol or expression: the solver's business
        if not is_real_number(value):
            raise ParameterError(f"value {name!r} must be a number; got {value!r} "
                                 f"({type(value).__name__}; a number is an int or a float)")
        local = name.rpartition(".")[2]
        if local == "q":
            check_intensity(value)
            continue
        unit, description, rule = _MODEL_VALUE_RULES.get(local, ("-", "", "any"))
        check_number(name, value, unit=unit, description=description,
                     positive=rule == "positive")


_ZUO2013_CORNER = Corner(m1=40.0, k1=182087.0, k2=20053.0)

VEHICLE_PRESETS: dict[str, Vehicle] = {
    "zuo2013-midsize": QuarterCar(
        m1=40.0, m2=362.7, k1=182087.0, k2=20053.0, name="zuo2013-midsize"
    ),
    # Half car of a mid-size sedan whose corners are the seed's (m1, k1, k2 of
    # zuo2013-midsize) and whose sprung mass is two of its corners (2 x 362.7 kg):
    #  a = 1.2 m, b = 1.5 m: wheelbase 2.7 m, the mid-size sedan class (2.7-2.85 m), with
    #    55.6 % of the sprung mass on the front axle (front-engine layout);
    #  I_pitch = 1200 kg m^2: radius of gyration 1.29 m, dynamic index
    #    I/(m a b) = 0.92, in the 0.8-1.2 band of passenger cars (Gillespie, Fundamentals of
    #    Vehicle Dynamics, SAE 1992, ch. 5: "dynamic index ... near unity");
    #  driver's seat 0.2 m behind the CG (H-point about 1.4 m behind the front axle).
    # These three are representative values, not one car's data: see docs/theory.md.
    "zuo2013-half-car": HalfCar(
        m_body=725.4, I_pitch=1200.0, a=1.2, b=1.5, front=_ZUO2013_CORNER,
        rear=_ZUO2013_CORNER, points={"driver": -0.2}, name="zuo2013-half-car",
    ),
    # Full car of the same mid-size sedan: two zuo2013-half-car halves side by side
    # (m_body = 2 x 725.4 kg, I_pitch = 2 x 1200 kg m^2, a, b and the corners as there), plus
    #  I_roll = 540 kg m^2: roll radius of gyration 0.61 m, the mid-size sedan range of
    #    measured sprung-mass roll inertias (about 450-650 kg m^2; Heydinger et al., "Measured
    #    vehicle inertial parameters - NHTSA's data through November 1998", SAE 1999-01-1336);
    #  track_front = track_rear = 1.55 m: the mid-size sedan class (1.52-1.60 m);
    #  no anti-roll bars (k_arb = 0), so its roll is the suspension's alone;
    #  seats: driver 0.2 m behind the CG and 0.37 m left of the centre line (half a seat
    #    spacing of 0.74 m), rear passenger 1.0 m behind the CG on the right.
    # Representative values, not one car's data: see docs/theory.md.
    "zuo2013-full-car": FullCar(
        m_body=1450.8, I_pitch=2400.0, I_roll=540.0, a=1.2, b=1.5, track_front=1.55,
        track_rear=1.55, front_left=_ZUO2013_CORNER, front_right=_ZUO2013_CORNER,
        rear_left=_ZUO2013_CORNER, rear_right=_ZUO2013_CORNER,
        points={"driver": (-0.2, 0.37), "rear_passenger": (-1.0, -0.37)},
        name="zuo2013-full-car",
    ),
}
"""Vehicle presets by name. ``zuo2013-midsize``: Zuo & Zhang (2013) section 3;
``zuo2013-half-car``: a mid-size sedan's half car with the seed's corners (a, b, I_pitch and
the driver's seat as documented in the source and in docs/theory.md); ``zuo2013-full-car``:
the same sedan with roll, both tracks and two seats (documented in the source)."""

DAMPER_PRESETS: dict[str, ViscousDamper] = {
    "zuo2013-midsize": ViscousDamper(c=1388.0, name="zuo2013-midsize"),
    "zuo2013-half-car": ViscousDamper(c=1388.0, name="zuo2013-half-car"),
    "zuo2013-full-car": ViscousDamper(c=1388.0, name="zuo2013-full-car"),
}
"""Nominal passive dampers of the vehicle presets (same names)."""

TRANSDUCER_PRESETS: dict[str, Transducer] = {
    # Numbers and their origin (see docs/theory.md, "Reference transducer"):
    #  k_e = k_t = 0.1: issue #4 reference problem; a PM machine of this class (≈0.1 N m/A,
    #    e.g. 200-400 W servo motors) has k_e [V s/rad] = k_t [N m/A] in SI by energy balance.
    #  R = 0.5 Ohm, L = 2 mH: issue #4; electrical time constant L/(R+R_e) ≈ 0.4-4 ms, well
    #    above the 0-20 Hz suspension band, as for the motors of ball-screw harvesters.
    #  J = 3e-5 kg m^2: issue #4; inertance J·M² = 11.8 kg at 10 mm lead, the 10-20 kg order
    #    reported for ball-screw regenerative dampers.
    #  c_p = 150 N s/m: issue #4 (friction of screw and bearings, linearised).
    #  lead = 10 mm: issue #4; M = 2π/0.010 = 628.3 rad/m.
    "ref-ballscrew": Transducer.from_lead(
        lead=0.010, k_e=0.1, k_t=0.1, R=0.5, L=2e-3, J=3e-5, c_p=150.0, c_0=0.0,
        name="ref-ballscrew",
    ),
}
"""Transducer presets by name (load resistance not set)."""


def _preset(kind: str, name: str, table: Mapping[str, Any]) -> Any:
    try:
        return table[name]
    except KeyError:
        allowed = ", ".join(sorted(table))
        raise ParameterError(
            f"{kind} preset {name!r} is unknown; allowed: {allowed} (or a path to a .toml file)"
        ) from None


def _read_table(path: str | Path, table: str, allowed: tuple[str, ...] | None
                ) -> dict[str, Any]:
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ParameterError(f"{table} file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{table} file {str(path)!r} is not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise not_utf8(f"{table} file {str(path)!r}", exc) from None
    extra_tables = sorted(set(data) - {table})
    if table not in data or not isinstance(data[table], dict):
        raise ParameterError(f"{table} file {str(path)!r} has no [{table}] table")
    if extra_tables:
        raise ParameterError(
            f"{table} file {str(path)!r}: unknown table or key {extra_tables[0]!r}; "
            f"only [{table}] is allowed"
        )
    values = dict(data[table])
    for key in values if allowed is not None else ():
        if key not in allowed:
            raise ParameterError(
                f"{table} file {str(path)!r}: unknown key {key!r} in [{table}]; "
                f"allowed: {', '.join(allowed)}"
            )
    return values


def _construct(cls: type, path: str | Path, values: dict[str, Any]) -> Any:
    required = [f.name for f in fields(cls)
                if f.default is MISSING and f.default_factory is MISSING]
    missing = [k for k in required if k not in values]
    if missing:
        raise ParameterError(f"file {str(path)!r}: missing key {missing[0]!r}")
    try:
        return cls(**values)
    except ParameterError as exc:
        raise ParameterError(f"file {str(path)!r}: {exc}") from None


_VEHICLE_MODELS = ("quarter-car", "half-car", "full-car")


def _sub_table(path: str | Path, values: dict[str, Any], key: str, allowed: tuple[str, ...],
               required: bool = True) -> dict[str, Any] | None:
    """The nested table [vehicle.<key>] with its keys checked."""
    if key not in values:
        if required:
            raise ParameterError(
                f"vehicle file {str(path)!r}: missing table [vehicle.{key}] (a half-car needs "
                f"[vehicle.front] and [vehicle.rear], each with m1, k1, k2 and optional c1)")
        return None
    table = values.pop(key)
    if not isinstance(table, dict):
        raise ParameterError(f"vehicle file {str(path)!r}: vehicle.{key} must be a table "
                             f"[vehicle.{key}]; got {table!r}")
    for k in table:
        if k not in allowed:
            raise ParameterError(f"vehicle file {str(path)!r}: unknown key {k!r} in "
                                 f"[vehicle.{key}]; allowed: {', '.join(allowed)}")
    return dict(table)


def load_vehicle(path: str | Path) -> Vehicle:
    """Load a vehicle from the ``[vehicle]`` table of a TOML file.

    ``model = "quarter-car"`` (the default: keys ``m1, m2, k1, k2``, optional ``c1``) gives a
    :class:`QuarterCar`; ``model = "half-car"`` (keys ``m_body, I_pitch, a, b``, tables
    ``[vehicle.front]`` and ``[vehicle.rear]`` with ``m1, k1, k2``, optional ``c1``, and an
    optional ``[vehicle.points]`` of name = x [m] ahead of the CG) gives a :class:`HalfCar`;
    ``model = "full-car"`` (keys ``m_body, I_pitch, I_roll, a, b, track_front, track_rear``,
    optional ``k_arb_front, k_arb_rear, road_tracks``; tables ``[vehicle.front_left]``,
    ``[vehicle.front_right]``, ``[vehicle.rear_left]``, ``[vehicle.rear_right]`` or
    ``[vehicle.front]``/``[vehicle.rear]`` for both sides; optional ``[vehicle.points]`` of
    name = [x, y] [m]) gives a :class:`FullCar`.
    """
    half_keys = ("model", "m_body", "I_pitch", "a", "b", "front", "rear", "points", "name")
    quarter_keys = ("model", "m1", "m2", "k1", "k2", "c1", "name")
    full_keys = ("model", "m_body", "I_pitch", "I_roll", "a", "b", "track_front",
                 "track_rear", "k_arb_front", "k_arb_rear", "road_tracks", "front", "rear",
                 "front_left", "front_right", "rear_left", "rear_right", "points", "name")
    values = _read_table(path, "vehicle", None)  # keys checked below, per model
    model = values.pop("model", "quarter-car")
    if model not in _VEHICLE_MODELS:
        raise ParameterError(f"vehicle file {str(path)!r}: model must be one of "
                             f"{', '.join(_VEHICLE_MODELS)}; got {model!r}")
    allowed = {"quarter-car": quarter_keys, "half-car": half_keys, "full-car": full_keys}[model]
    for key in values:
        if key not in allowed:
            shown = ", ".join(k for k in allowed if k != "model")
            raise ParameterError(f"vehicle file {str(path)!r}: unknown key {key!r} in "
                                 f"[vehicle]; allowed: {shown} (with model = {model!r}; "
                                 f"models: {', '.join(_VEHICLE_MODELS)})")
    values.setdefault("name", Path(path).stem)
    if model == "quarter-car":
        return _construct(QuarterCar, path, values)
    corner_keys = ("m1", "k1", "k2", "c1")
    if model == "full-car":
        return _load_full_car(path, values, corner_keys)
    for label in ("front", "rear"):
        values[label] = _corner_from(path, _sub_table(path, values, label, corner_keys), label)
    _check_points_table(path, values, "x [m]")
    return _construct(HalfCar, path, values)


def _corner_from(path: str | Path, table: dict[str, Any], where: str) -> Corner:
    """The Corner of a table [vehicle.<where>], its errors prefixed with the table's name."""
    try:
        return _construct(Corner, path, table)
    except ParameterError as exc:
        raise ParameterError(str(exc).replace(f"file {str(path)!r}: ",
                                              f"file {str(path)!r}: [vehicle.{where}] ")
                             ) from None


def _check_points_table(path: str | Path, values: dict[str, Any], form: str) -> None:
    """[vehicle.points], if given, must be a table of name = ``form``."""
    if "points" in values and not isinstance(values["points"], dict):
        raise ParameterError(f"vehicle file {str(path)!r}: vehicle.points must be a table "
                             f"[vehicle.points] of name = {form}; got {values['points']!r}")


def _load_full_car(path: str | Path, values: dict[str, Any], corner_keys: tuple[str, ...]
                   ) -> FullCar:
    """The FullCar of a ``model = "full-car"`` table: each corner from its own table
    ``[vehicle.front_left]`` ... or from its axle's ``[vehicle.front]``/``[vehicle.rear]``
    (a corner's own table replaces the axle's; giving both for one corner is refused)."""
    axles = {a: _sub_table(path, values, a, corner_keys, required=False)
             for a in ("front", "rear")}
    for corner in FullCar.corner_names:
        axle = corner.split("_", 1)[0]
        own = _sub_table(path, values, corner, corner_keys, required=False)
        if own is not None and axles[axle] is not None:
            raise ParameterError(f"vehicle file {str(path)!r}: [vehicle.{corner}] and "
                                 f"[vehicle.{axle}] both describe {corner}; give one")
        table = own if own is not None else axles[axle]
        if table is None:
            raise ParameterError(
                f"vehicle file {str(path)!r}: missing table [vehicle.{corner}] (a full-car "
                f"needs [vehicle.front] and [vehicle.rear] for both sides, or "
                f"[vehicle.front_left], [vehicle.front_right], [vehicle.rear_left], "
                f"[vehicle.rear_right], each with m1, k1, k2 and optional c1)")
        values[corner] = _corner_from(path, table, corner if own is not None else axle)
    _check_points_table(path, values, "[x, y] [m]")
    return _construct(FullCar, path, values)


def load_transducer(path: str | Path) -> Transducer:
    """Load a :class:`Transducer` from the ``[transducer]`` table of a TOML file.

    Exactly one of ``M`` [rad/m] or ``lead`` [m] must be given; ``k_e`` and ``k_t`` must be
    equal unless the table says ``allow_unequal_constants = true``.
    """
    allowed = ("k_e", "k_t", "M", "lead", "R", "R_e", "L", "J", "c_p", "c_0", "name",
               "allow_unequal_constants")
    values = _read_table(path, "transducer", allowed)
    values.setdefault("name", Path(path).stem)
    if ("M" in values) == ("lead" in values):
        raise ParameterError(
            f"transducer file {str(path)!r}: give exactly one of 'M' [rad/m] or 'lead' [m]"
        )
    if "lead" in values:
        try:
            lead = check_number("lead", values.pop("lead"), unit="m",
                                description="ball-screw lead", positive=True)
        except ParameterError as exc:
            raise ParameterError(f"file {str(path)!r}: {exc}") from None
        values["M"] = 2.0 * math.pi / lead
    return _construct(Transducer, path, values)


def get_vehicle(name_or_path: str | Path) -> Vehicle:
    """A vehicle preset by name, or a vehicle loaded from a ``.toml`` file."""
    if str(name_or_path).endswith(".toml"):
        return load_vehicle(name_or_path)
    return _preset("vehicle", str(name_or_path), VEHICLE_PRESETS)


def get_transducer(name_or_path: str | Path) -> Transducer:
    """A transducer preset by name, or a transducer loaded from a ``.toml`` file."""
    if str(name_or_path).endswith(".toml"):
        return load_transducer(name_or_path)
    return _preset("transducer", str(name_or_path), TRANSDUCER_PRESETS)
