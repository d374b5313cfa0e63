"""The one model builder: parameters -> linear stochastic system (A, B, C, D, noise inputs).

The same code assembles the model with floats (numpy arrays) and with CasADi symbols, so the
numeric path and the optimiser's path cannot drift apart. A model is collected from parts that
each contribute linear forms (:mod:`regenopt.forms`): the vehicle topology
(:mod:`regenopt.vehicles`: body degrees of freedom and corners), one or more suspension
elements per corner (:mod:`regenopt.elements`: viscous damper, transducer, actuator, or any
object following the element protocol), the road inputs (one white road velocity per corner,
the rear ones delayed by the wheelbase) and the comfort weighting filters
(:mod:`regenopt.weighting`). The builder only collects the forms and turns them into matrices.

States, in this order (those that apply; a corner's names carry its prefix, ``front.stroke``,
except on the quarter car, whose single corner has none):

========================  ======  ==============================================================
``track_common``          [-]     full car, isotropic tracks: shaping-filter states per axle
``track_difference``      [m]     (``front.track_common`` ...; :mod:`regenopt.tracks`)
``road_displacement``     [m]     x0 per corner, only with a road cutoff ω0: ẋ0 = -ω0 x0 + w
``tyre_deflection``       [m]     z1 = x1 - x0 (per corner)
``stroke``                [m]     z2 = (body point over the corner) - x1 (per corner; not a
                                  state at the full car's rear_right corner, see
                                  :class:`regenopt.vehicles.FullCarTopology`)
``wheel_velocity``        [m/s]   v1 = ẋ1 (per corner)
body velocities           [m/s]   ``body_velocity`` (quarter car); ``heave_velocity`` [m/s]
                                  and ``pitch_rate`` [rad/s] (half car), ``roll_rate``
                                  [rad/s] (full car)
element states                    e.g. ``current`` [A] of a transducer with L > 0
``comfort_filter_k``      [-]     states of the comfort weighting at the CG; a named body point
                                  has its own (``driver.comfort_filter_k``); the full car's
                                  We filters of pitch and roll are ``pitch.comfort_filter_k``
                                  and ``roll.comfort_filter_k``
========================  ======  ==============================================================

Inputs: the white road velocity of each corner (``w`` for the quarter car; ``front.w`` and
``rear.w`` for the half car; the full car's depend on its track model, :mod:`regenopt.tracks`:
``front.w``/``rear.w`` correlated, one per corner independent, ``front.w_common``,
``front.w_difference``, ... isotropic), then deterministic inputs of elements
(``actuator_force``).
The noise description (:class:`NoiseInputs`) says which inputs are noise, from which white
source each comes and after which delay: on the half car ``rear.w(t) = front.w(t - τ)`` with
τ = (a + b)/V. The intensity of the source is q [m^2/s] (:meth:`regenopt.road.Road.intensity`).

Equations (relative coordinates, seed Eq. 1 extended to any body)::

    ż1 = v1 - ẋ0,  ż2 = J·u - v1                  (J·u: velocity of the body point, the lever)
    F_tyre = -k1 z1 - c1 (v1 - ẋ0)                 tyre on the wheel
    F_s    = -k2 z2 + Σ element forces              suspension on the body point
    M(u) u̇ = Σ_corners [Jᵀ F_s on the body, F_tyre - F_s on the wheel]
    M = diag(body inertias, m1 ...) + Σ_corners b (J - e_wheel)ᵀ(J - e_wheel)   (inerter b)

Examples
--------
>>> from regenopt import QuarterCar, ViscousDamper, Road, build_model
>>> car = QuarterCar(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0)
>>> sys = build_model(car, ViscousDamper(c=1388.0), Road.zuo2013(64e-7), 26.8224,
...                   weighting=None)
>>> sys.states
('tyre_deflection', 'stroke', 'wheel_velocity', 'body_velocity')
>>> sys.A.shape, sys.B.shape
((4, 4), (4, 1))
>>> sys.A.flags.writeable
False
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from .elements import RELATIVE_ACCELERATION, Actuator, SuspensionElement
from .errors import ModelError, ParameterError
from .forms import Form, combine, is_zero_coefficient, var
from .params import Transducer, Vehicle, ViscousDamper
from .road import Road
from .units import STANDARD_GRAVITY
from .tracks import needs_cutoff_message, track_inputs
from .vehicles import QuarterCarTopology, corner_name
from .weighting import ROTATIONAL_WEIGHTING, comfort_filter

__all__ = [
    "ModelStructure",
    "CornerStructure",
    "NoiseInputs",
    "LinearSystem",
    "model_structure",
    "model_parameters",
    "assemble",
    "build_model",
    "output_unit",
    "OUTPUT_UNITS",
]

Suspension = ViscousDamper | Transducer

#: Unit of every output the builder can produce (local names; a prefix keeps the unit).
OUTPUT_UNITS: dict[str, str] = {
    "tyre_deflection": "m",
    "stroke": "m",
    "suspension_velocity": "m/s",
    "body_acceleration": "m/s^2",
    "wheel_acceleration": "m/s^2",
    "tyre_load_ratio": "-",
    "comfort_weighted": "m/s^2",
    "current": "A",
    "transducer_force": "N",
    "inertance_force": "N",
    "screw_force": "N",
    "emf": "V",
    "load_voltage": "V",
    "dissipative_force": "N",
    "pitch_acceleration": "rad/s^2",
    "roll_acceleration": "rad/s^2",
    "pitch_weighted": "rad/s^2",
    "roll_weighted": "rad/s^2",
}


def output_unit(name: str) -> str:
    """Unit of output ``name`` (``"front.stroke"`` -> ``"m"``)."""
    return OUTPUT_UNITS[name.rsplit(".", 1)[-1]]


@dataclass(frozen=True)
class CornerStructure:
    """What a corner contains: its elements (in parallel) and whether the tyre is damped.

    Attributes
    ----------
    name : str
        ``""`` (quarter car), ``"front"``, ``"rear"``.
    elements : tuple of ElementStructure
        Elements between the body point and the wheel, in parallel.
    tyre_damping : bool
        Tyre damping c1 > 0.
    """

    name: str
    elements: tuple[Any, ...]
    tyre_damping: bool = False

    def parameter_names(self) -> tuple[str, ...]:
        local = ["m1", "k1", "k2"] + (["c1"] if self.tyre_damping else [])
        for element in self.elements:
            local += [n for n in element.parameter_names() if n not in local]
        return tuple(corner_name(self.name, n) for n in local)


@dataclass(frozen=True)
class ModelStructure:
    """What the model contains; decides the state vector, not the parameter values.

    Attributes
    ----------
    topology : QuarterCarTopology or HalfCarTopology
        The body and its corners.
    corners : tuple of CornerStructure
        One per corner of the topology, in its order.
    road_cutoff : bool
        A road displacement state per corner with cutoff ω0 > 0.
    weighting : str or None
        Comfort weighting filter (``"iso2631"``, ``"zuo-nayfeh"``) or None.

    The quarter-car attributes of earlier versions (``transducer``, ``inductance``,
    ``inerter``, ``tyre_damping``, ``actuator``) are properties of the first corner.
    """

    topology: Any
    corners: tuple[CornerStructure, ...]
    road_cutoff: bool = False
    weighting: str | None = "iso2631"

    def __post_init__(self) -> None:
        names = tuple(c.name for c in self.corners)
        if names != tuple(self.topology.corners):
            raise ModelError(f"corners {names} do not match the {self.topology.kind} topology "
                             f"{tuple(self.topology.corners)}")

    @classmethod
    def quarter_car(cls, *, transducer: bool, inductance: bool = False, inerter: bool = False,
                    tyre_damping: bool = False, road_cutoff: bool = False,
                    weighting: str | None = "iso2631", actuator: bool = False
                    ) -> "ModelStructure":
        """The quarter-car structure from flags (the form of earlier versions)."""
        from .elements import Transducer as TransducerElement
        from .elements import Viscous

        element = (TransducerElement(inductance=inductance, inerter=inerter) if transducer
                   else Viscous())
        elements = (element, Actuator()) if actuator else (element,)
        return cls(topology=QuarterCarTopology(),
                   corners=(CornerStructure("", elements, tyre_damping),),
                   road_cutoff=road_cutoff, weighting=weighting)

    # -- quarter-car views (first corner) -------------------------------------------------
    def _kinds(self) -> set[str]:
        return {e.kind for e in self.corners[0].elements}

    @property
    def transducer(self) -> bool:
        """The first corner has a transducer."""
        return "transducer" in self._kinds()

    @property
    def inductance(self) -> bool:
        return any(getattr(e, "inductance", False) for e in self.corners[0].elements)

    @property
    def inerter(self) -> bool:
        return any(getattr(e, "inerter", False) for e in self.corners[0].elements)

    @property
    def tyre_damping(self) -> bool:
        return any(c.tyre_damping for c in self.corners)

    @property
    def actuator(self) -> bool:
        return any(e.kind == "actuator" for c in self.corners for e in c.elements)

    def with_actuator(self) -> "ModelStructure":
        """The same structure with an ideal actuator added at every corner."""
        corners = tuple(c if any(e.kind == "actuator" for e in c.elements)
                        else replace(c, elements=c.elements + (Actuator(),))
                        for c in self.corners)
        return replace(self, corners=corners)

    @property
    def corner_names(self) -> tuple[str, ...]:
        return tuple(self.topology.corners)

    def parameter_names(self) -> tuple[str, ...]:
        """Names of the values :func:`assemble` needs for this structure."""
        names: list[str] = []
        if self.topology.kind == "quarter-car":
            # the historic order: m1, m2, k1, k2, q, ...
            corner = self.corners[0]
            names = ["m1", "m2", "k1", "k2", "q"]
            if corner.tyre_damping:
                names.append("c1")
            if self.road_cutoff:
                names.append("omega0")
            names += [n for n in corner.parameter_names() if n not in names]
            return tuple(names)
        names = list(self.topology.parameter_names()) + ["q"]
        if self.road_cutoff:
            names.append("omega0")
        for corner in self.corners:
            names += corner.parameter_names()
        return tuple(names)


@dataclass(frozen=True)
class NoiseInputs:
    """Which inputs are white noise, their common source and their delays.

    Input ``channels[k]`` is the white source ``sources[k]`` delayed by ``delays[k]`` [s];
    the sources have the intensity matrix ``q * intensity`` [m^2/s] (q of the system).

    Attributes
    ----------
    channels : tuple of str
        Input names (columns of B and D) that are noise.
    sources : tuple of int
        Source of each channel.
    delays : tuple
        Delay of each channel [s] (floats or CasADi expressions), 0 for the first corner.
    intensity : tuple of tuple of float
        Relative intensity matrix of the sources (symmetric positive semi-definite).
    """

    channels: tuple[str, ...] = ("w",)
    sources: tuple[int, ...] = (0,)
    delays: tuple[Any, ...] = (0.0,)
    intensity: tuple[tuple[float, ...], ...] = ((1.0,),)

    def __post_init__(self) -> None:
        k = len(self.channels)
        if len(self.sources) != k or len(self.delays) != k:
            raise ModelError(f"noise inputs: {k} channels need {k} sources and delays; got "
                             f"{len(self.sources)} and {len(self.delays)}")
        n_src = len(self.intensity)
        if any(len(row) != n_src for row in self.intensity) or (
                self.sources and max(self.sources) >= n_src):
            raise ModelError(f"noise inputs: intensity must be {n_src} x {n_src} and cover "
                             f"sources {self.sources}")

    @property
    def delayed(self) -> bool:
        """Whether any channel has a non-zero (or symbolic) delay."""
        return any(not is_zero_coefficient(d) for d in self.delays)


def _matrix_shape(M: Any) -> tuple[int, int]:
    shape = tuple(M.shape)
    return (shape[0], shape[1] if len(shape) > 1 else 1)


def _frozen_array(name: str, M: Any) -> np.ndarray:
    a = np.array(M, dtype=float)
    if a.ndim != 2:
        raise ModelError(f"{name} must be a 2-D matrix; got shape {a.shape}")
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class LinearSystem:
    """A linear stochastic model ẋ = A x + B u, y = C x + D u.

    The noise inputs among u (:attr:`noise`) are white with intensity q [m^2/s], possibly
    delayed copies of one source (the wheelbase delay).

    Attributes
    ----------
    A, B, C, D : numpy.ndarray or casadi.SX/MX
        System matrices; the columns of B and D are :attr:`inputs`. numpy matrices are
        read-only copies, and all shapes are checked at construction.
    q : float or casadi expression
        Intensity of the white source [m^2/s].
    states, outputs : tuple of str
        Names of the states and outputs (see module notes and :func:`output_unit`).
    structure : ModelStructure
        What the model contains.
    parameters : dict
        The values it was assembled from (floats or symbols).
    metadata : dict
        Road convention, speed and labels, for result files.
    inputs : tuple of str
        Input names: noise channels first, then deterministic inputs.
    noise : NoiseInputs
        Which inputs are noise, their source and delay.
    units : mapping of str to str
        Units of outputs that :data:`OUTPUT_UNITS` does not know (from elements).
    """

    A: Any
    B: Any
    C: Any
    D: Any
    q: Any
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    structure: ModelStructure
    parameters: Mapping[str, Any]
    metadata: Mapping[str, Any] = field(default_factory=dict)
    inputs: tuple[str, ...] = ("w",)
    noise: NoiseInputs = field(default_factory=NoiseInputs)
    units: Mapping[str, str] = field(default_factory=dict)

    def output_unit(self, name: str) -> str:
        """Unit of output ``name``."""
        if name in self.units:
            return self.units[name]
        try:
            return output_unit(name)
        except KeyError:
            raise ModelError(f"output {name!r} has no declared unit (an element should give "
                             "it in ElementContribution.output_units)") from None

    def __post_init__(self) -> None:
        numeric = all(isinstance(M, (np.ndarray, list, tuple, float, int))
                      for M in (self.A, self.B, self.C, self.D))
        if numeric:
            for label in ("A", "B", "C", "D"):
                object.__setattr__(self, label, _frozen_array(label, getattr(self, label)))
        n, m, p = len(self.states), len(self.inputs), len(self.outputs)
        for label, expected in (("A", (n, n)), ("B", (n, m)), ("C", (p, n)), ("D", (p, m))):
            actual = _matrix_shape(getattr(self, label))
            if actual != expected:
                raise ModelError(f"{label} must be {expected[0]} x {expected[1]} "
                                 f"({'states' if label in 'AB' else 'outputs'} x "
                                 f"{'states' if label in 'AC' else 'inputs'}); got "
                                 f"{actual[0]} x {actual[1]}")
        # positions of names (looked up many times by the index formulas)
        object.__setattr__(self, "_output_pos", {o: k for k, o in enumerate(self.outputs)})
        object.__setattr__(self, "_input_pos", {u: k for k, u in enumerate(self.inputs)})
        missing = [c for c in self.noise.channels if c not in self.inputs]
        if missing:
            raise ModelError(f"noise channel(s) {', '.join(missing)} are not inputs of the "
                             f"model; inputs: {', '.join(self.inputs)}")

    def has_output(self, name: str) -> bool:
        """Whether the model has output ``name``."""
        return name in self._output_pos

    def output_index(self, name: str) -> int:
        """Row of output ``name`` in C and D."""
        try:
            return self._output_pos[name]
        except KeyError:
            raise ModelError(
                f"output {name!r} is not in this model; outputs: {', '.join(self.outputs)}"
            ) from None

    def input_index(self, name: str) -> int:
        """Column of input ``name`` in B and D."""
        try:
            return self._input_pos[name]
        except KeyError:
            raise ModelError(
                f"input {name!r} is not in this model; inputs: {', '.join(self.inputs)}"
            ) from None

    @property
    def noise_columns(self) -> list[int]:
        """Columns of B and D that are noise channels, in :attr:`noise` order."""
        return [self.input_index(c) for c in self.noise.channels]

    def to_arrays(self) -> dict[str, Any]:
        """Plain arrays and labels: ``A, B, C, D, q, states, inputs, outputs, output_units``."""
        return {
            "A": np.array(self.A, dtype=float),
            "B": np.array(self.B, dtype=float),
            "C": np.array(self.C, dtype=float),
            "D": np.array(self.D, dtype=float),
            "q": float(self.q),
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "output_units": [self.output_unit(o) for o in self.outputs],
        }

    def to_statespace(self) -> Any:
        """A python-control ``StateSpace`` driven by *unit*-intensity white noise.

        The noise columns of B and D are scaled by √q, so ``control.norm(sys[k, 0], 2)`` is
        the RMS of output k (for a model without delayed inputs). Requires the optional
        ``control`` package.
        """
        try:
            import control
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_statespace() needs python-control: pip install control") from exc
        arr = self.to_arrays()
        scale = np.ones(len(self.inputs))
        scale[self.noise_columns] = np.sqrt(arr["q"])
        return control.ss(arr["A"], arr["B"] * scale, arr["C"], arr["D"] * scale,
                          states=arr["states"], inputs=arr["inputs"], outputs=arr["outputs"])

    def frequency_response(self, output: str, frequency_hz: Any, input: str | None = None
                           ) -> np.ndarray:
        """Complex gain to ``output`` at ``frequency_hz`` [Hz] (numeric model).

        ``input`` names one input column; by default (None) the gain is from the white
        *source* of the first noise channel, with every delayed channel included as
        e^{-jωτ}: the transfer function whose squared magnitude times q is the output's
        two-sided PSD for a single-source road.
        """
        arr = self.to_arrays()
        k = self.output_index(output)
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        n = arr["A"].shape[0]
        if input is None:
            cols = [(self.input_index(c), float(d)) for c, s, d in
                    zip(self.noise.channels, self.noise.sources, self.noise.delays) if s == 0]
        else:
            cols = [(self.input_index(input), 0.0)]
        out = np.empty(f.shape, dtype=complex)
        for idx, fk in enumerate(f):
            jw = 2j * np.pi * fk
            b = sum(arr["B"][:, j] * np.exp(-jw * d) for j, d in cols)
            dk = sum(arr["D"][k, j] * np.exp(-jw * d) for j, d in cols)
            x = np.linalg.solve(jw * np.eye(n) - arr["A"], b)
            out[idx] = arr["C"][k] @ x + dk
        return out


# ---------------------------------------------------------------------------------------------
# Structure and values from parameter objects

def _check_vehicle(vehicle: Any) -> None:
    if not all(hasattr(vehicle, m) for m in ("topology", "corner", "model_values",
                                             "corner_names")):
        raise ParameterError("vehicle must be a QuarterCar, a HalfCar or another vehicle "
                             "(topology(), corner(), model_values(), corner_names); got "
                             f"{type(vehicle).__name__}")


def _element_objects(vehicle: Any, suspension: Any) -> dict[str, SuspensionElement]:
    """The suspension element of each corner: one object for all, or a mapping per corner."""
    _check_vehicle(vehicle)
    corners = tuple(vehicle.corner_names)
    if isinstance(suspension, Mapping):
        if corners == ("",):
            raise ParameterError("a suspension per corner (front=..., rear=...) needs a "
                                 "multi-corner vehicle; this is a quarter car: give one "
                                 "suspension")
        unknown = sorted(set(suspension) - set(corners))
        missing = [c for c in corners if c not in suspension]
        if unknown or missing:
            raise ParameterError(
                f"suspension per corner: corners are {', '.join(corners)}; "
                + (f"unknown {unknown[0]!r}" if unknown else f"missing {missing[0]!r}"))
        chosen = dict(suspension)
    else:
        chosen = {c: suspension for c in corners}
    for corner, element in chosen.items():
        if not (hasattr(element, "element_structure") and hasattr(element, "element_values")):
            where = f" at corner {corner!r}" if corner else ""
            raise ParameterError(
                f"suspension{where} must be a ViscousDamper, a Transducer or another element "
                f"(element_structure() and element_values()); got {type(element).__name__}")
    return chosen


def model_structure(
    vehicle: Vehicle,
    suspension: Any,
    road: Road,
    weighting: str | None = "iso2631",
) -> ModelStructure:
    """The structure implied by numeric parameters (which states exist).

    ``suspension`` is one element object for every corner, or (multi-corner vehicles) a
    mapping ``{"front": ..., "rear": ...}``.
    """
    if weighting is not None:
        comfort_filter(weighting)  # validates the name
    elements = _element_objects(vehicle, suspension)
    topology = vehicle.topology()
    corners = tuple(
        CornerStructure(name, (elements[name].element_structure(),),
                        vehicle.corner(name).c1 > 0)
        for name in topology.corners)
    return ModelStructure(topology=topology, corners=corners, road_cutoff=road.cutoff > 0,
                          weighting=weighting)


def model_parameters(
    vehicle: Vehicle, suspension: Any, road: Road, speed: float
) -> dict[str, float]:
    """The flat dictionary of values :func:`assemble` takes, from parameter objects.

    Quarter car: ``m1, m2, k1, k2, c1, q, omega0`` and the element's names (``c``; ``R_e``,
    ``M`` ...). Half car: ``m_body, I_pitch, a, b, speed, <point>.x, q, omega0`` and per
    corner ``front.m1, front.k1, front.k2, front.c1`` and the element's names under the same
    prefix (``front.R_e``). ``speed`` [m/s] enters through q and the wheelbase delay.
    """
    elements = _element_objects(vehicle, suspension)
    values: dict[str, float] = dict(vehicle.model_values(speed))
    values.update(q=road.intensity(speed), omega0=road.cutoff)
    for name in vehicle.corner_names:
        values.update({corner_name(name, k): v
                       for k, v in elements[name].element_values().items()})
    return values


# ---------------------------------------------------------------------------------------------
# The builder

class _Prefixed(Mapping[str, Any]):
    """A corner's view of the values: local name -> value of ``corner.name``."""

    def __init__(self, values: Mapping[str, Any], corner: str) -> None:
        self._values, self._corner = values, corner

    def __getitem__(self, key: str) -> Any:
        return self._values[corner_name(self._corner, key)]

    def __iter__(self) -> Any:
        prefix = f"{self._corner}." if self._corner else ""
        return (k[len(prefix):] for k in self._values if k.startswith(prefix))

    def __len__(self) -> int:
        return sum(1 for _ in self)


def _solve_mass(M: list[list[Any]], rhs: list[Form]) -> list[Form]:
    """Solve M a = rhs for the forms a (M symmetric positive definite: Gaussian elimination
    without pivoting, skipping structural zeros, so a diagonal M costs one division each)."""
    n = len(M)
    M = [row[:] for row in M]
    rhs = list(rhs)
    for k in range(n):
        for i in range(k + 1, n):
            if is_zero_coefficient(M[i][k]):
                continue
            f = M[i][k] / M[k][k]
            for j in range(k, n):
                if not is_zero_coefficient(M[k][j]):
                    M[i][j] = M[i][j] - f * M[k][j]
            rhs[i] = combine((1.0, rhs[i]), (-f, rhs[k]))
    out: list[Form] = [{} for _ in range(n)]
    for k in reversed(range(n)):
        terms = [(1.0, rhs[k])] + [(-M[k][j], out[j]) for j in range(k + 1, n)
                                   if not is_zero_coefficient(M[k][j])]
        out[k] = combine((1.0 / M[k][k], combine(*terms) if len(terms) > 1 else rhs[k]))
    return out


def _append_filter(flt: Any, drive: Form, state_stem: str, output: str, states: list[str],
                   derivatives: dict[str, Form], out: dict[str, Form]) -> None:
    """Append the constant-coefficient filter ``flt`` driven by the form ``drive``: its
    states ``<state_stem>_k`` and the output ``output``."""
    names = [f"{state_stem}_{k}" for k in range(flt.order)]
    states += names
    for r, fname in enumerate(names):
        form = combine(*[(float(flt.A[r, cc]), var(names[cc])) for cc in range(flt.order)
                         if flt.A[r, cc] != 0.0])
        derivatives[fname] = combine((1.0, form), (float(flt.B[r, 0]), drive))
    out[output] = combine(
        *[(float(flt.C[0, cc]), var(names[cc])) for cc in range(flt.order)
          if flt.C[0, cc] != 0.0],
        (float(flt.D[0, 0]), drive),
    )


def _dependent_stroke(top: Any, p: Mapping[str, Any], cross_level: Mapping[str, Any]) -> Form:
    """The stroke of ``top.dependent_stroke`` from the rigid-body relation of the four body
    points (:class:`regenopt.vehicles.FullCarTopology`): z2_rr = (z1 + z2)_rl - z1_rr + Δ_r
    - (t_r/t_f)((z1 + z2)_fl - (z1 + z2)_fr + Δ_f)."""
    if any(v is None for v in cross_level.values()):
        raise ModelError(needs_cutoff_message(getattr(top, "road_tracks", "")))
    ratio = p["track_rear"] / p["track_front"]

    def level(corner: str) -> Form:  # z1 + z2 of a corner with a stroke state
        return combine((1.0, var(corner_name(corner, "tyre_deflection"))),
                       (1.0, var(corner_name(corner, "stroke"))))

    return combine((1.0, level("rear_left")),
                   (-1.0, var(corner_name("rear_right", "tyre_deflection"))),
                   (1.0, cross_level["rear"]),
                   (-ratio, level("front_left")), (ratio, level("front_right")),
                   (-ratio, cross_level["front"]))


def assemble(
    structure: ModelStructure,
    values: Mapping[str, Any],
    *,
    backend: Literal["numpy", "casadi"] = "numpy",
    metadata: Mapping[str, Any] | None = None,
) -> LinearSystem:
    """Assemble the model of ``structure`` from ``values`` (floats or CasADi symbols).

    Parameters
    ----------
    structure : ModelStructure
        Which states the model has.
    values : mapping
        Every name of ``structure.parameter_names()`` (see :func:`model_parameters`): masses
        [kg], stiffnesses [N/m], q [m^2/s], dampings [N s/m], omega0 [rad/s], transducer
        constants, inertia [kg m^2], lengths [m], speed [m/s].
    backend : {"numpy", "casadi"}
        numpy arrays of floats, or CasADi matrices (SX or MX, as the values are).
    metadata : mapping, optional
        Stored with the result.

    Returns
    -------
    LinearSystem
    """
    missing = [n for n in structure.parameter_names() if n not in values]
    if missing:
        raise ModelError(f"assemble() needs value(s) for {', '.join(missing)}")
    if backend not in ("numpy", "casadi"):
        raise ParameterError(f"backend must be 'numpy' or 'casadi'; got {backend!r}")
    p = values
    g = STANDARD_GRAVITY
    top = structure.topology
    corners = structure.corners
    n_body = len(top.body_states)

    tracks = track_inputs(top, p)
    states: list[str] = list(tracks.states)
    noise_inputs: list[str] = list(tracks.channels)
    road_velocity: dict[str, Form] = {}
    derivatives: dict[str, Form] = dict(tracks.derivatives)
    cross_level: dict[str, Form | None] = dict(tracks.cross_level)
    if structure.road_cutoff:
        for c in corners:
            x0 = corner_name(c.name, "road_displacement")
            states.append(x0)
            road_velocity[c.name] = combine((-p["omega0"], var(x0)),
                                            (1.0, tracks.velocity[c.name]))
            derivatives[x0] = road_velocity[c.name]
        for axle in cross_level:
            left, right = (corner_name(c.name, "road_displacement") for c in corners
                           if top.axle(c.name) == axle)
            cross_level[axle] = combine((1.0, var(left)), (-1.0, var(right)))
    else:
        road_velocity = dict(tracks.velocity)
    dependent = getattr(top, "dependent_stroke", None)  # optional topology hooks
    for c in corners:
        states += [corner_name(c.name, s) for s in ("tyre_deflection", "stroke",
                                                     "wheel_velocity")
                   if not (s == "stroke" and c.name == dependent)]
    states += list(top.body_states)
    body_vel = [var(s) for s in top.body_states]
    stroke_of = {c.name: var(corner_name(c.name, "stroke")) for c in corners}
    if dependent is not None:
        stroke_of[dependent] = _dependent_stroke(top, p, cross_level)
    coupling_force: dict[str, Form] = {c.name: {} for c in corners}
    for left, right, k in getattr(top, "couplings", lambda _p: [])(p):
        if is_zero_coefficient(k):
            continue
        difference = combine((1.0, stroke_of[left]), (-1.0, stroke_of[right]))
        coupling_force[left] = combine((1.0, coupling_force[left]), (-k, difference))
        coupling_force[right] = combine((1.0, coupling_force[right]), (k, difference))

    # generalised velocities u = (body..., wheels...) and their inertia matrix
    n_u = n_body + len(corners)
    mass: list[list[Any]] = [[0.0] * n_u for _ in range(n_u)]
    for i, inertia in enumerate(top.inertias(p)):
        mass[i][i] = inertia
    forces: list[Form] = [{} for _ in range(n_u)]
    det_inputs: list[str] = []
    element_states: list[str] = []
    corner_outputs: dict[str, dict[str, Form]] = {}
    extra_units: dict[str, str] = {}
    lever_of: dict[str, list[Any]] = {}

    for w, c in enumerate(corners):
        cp = _Prefixed(p, c.name)
        name = lambda local, _c=c.name: corner_name(_c, local)  # noqa: E731
        z1, v1 = (var(name(s)) for s in ("tyre_deflection", "wheel_velocity"))
        z2 = stroke_of[c.name]
        lever = top.lever(p, c.name)
        lever_of[c.name] = lever
        body_point_vel = combine(*[(lever[k], body_vel[k]) for k in range(n_body)
                                   if not is_zero_coefficient(lever[k])])
        rel_velocity = combine((1.0, body_point_vel), (-1.0, v1))
        tyre_force = combine((-cp["k1"], z1))
        if c.tyre_damping:
            tyre_force = combine((1.0, tyre_force), (-cp["c1"], v1),
                                 (cp["c1"], road_velocity[c.name]))
        susp_force = combine((-cp["k2"], z2), (1.0, coupling_force[c.name]))
        dissipative: Form = {}
        outputs: dict[str, Form] = {}
        inertance: Any = 0.0
        placeholder = name(RELATIVE_ACCELERATION)
        for element in c.elements:
            part = element.contribute(cp, z2, rel_velocity, name)
            if (placeholder in part.force or placeholder in part.dissipative_force
                    or any(placeholder in f for f in part.derivatives.values())):
                raise ModelError(f"element {element.kind!r}: only outputs may use the relative "
                                 f"acceleration {RELATIVE_ACCELERATION!r}, not its force, "
                                 "dissipative force or derivatives")
            susp_force = combine((1.0, susp_force), (1.0, part.force))
            dissipative = combine((1.0, dissipative), (1.0, part.dissipative_force))
            if not is_zero_coefficient(part.inertance):
                inertance = part.inertance if is_zero_coefficient(inertance) else (
                    inertance + part.inertance)
            for s in element.states():
                element_states.append(name(s))
            derivatives.update(part.derivatives)
            det_inputs += [name(u) for u in element.inputs()]
            extra_units.update({name(k): u for k, u in part.output_units.items()})
            for key, form in part.outputs.items():
                if key in outputs:
                    raise ModelError(f"two elements at corner {c.name or 'of the quarter car'}"
                                     f" both give output {key!r}")
                outputs[key] = form
        outputs["dissipative_force"] = dissipative
        iw = n_body + w
        mass[iw][iw] = cp["m1"]
        if not is_zero_coefficient(inertance):
            # kinetic energy ½ b (J u_body - u_wheel)²
            vec = [lever[k] for k in range(n_body)] + [0.0] * len(corners)
            vec[iw] = -1.0
            for i in range(n_u):
                for j in range(n_u):
                    if not (is_zero_coefficient(vec[i]) or is_zero_coefficient(vec[j])):
                        mass[i][j] = mass[i][j] + inertance * vec[i] * vec[j]
        for k in range(n_body):
            if not is_zero_coefficient(lever[k]):
                forces[k] = combine((1.0, forces[k]), (lever[k], susp_force))
        forces[iw] = combine((1.0, tyre_force), (-1.0, susp_force))
        derivatives[name("tyre_deflection")] = combine((1.0, v1), (-1.0, road_velocity[c.name]))
        if c.name != dependent:
            derivatives[name("stroke")] = rel_velocity
        static_load = (cp["m1"] + top.body_share(p, c.name)) * g
        corner_outputs[c.name] = {
            "tyre_deflection": z1,
            "stroke": z2,
            "suspension_velocity": rel_velocity,
            "_tyre_force": tyre_force,
            "tyre_load_ratio": combine((cp["k1"] / static_load, z1)),
            **outputs,
        }

    acc = _solve_mass(mass, forces)
    body_acc = acc[:n_body]
    for w, c in enumerate(corners):
        derivatives[corner_name(c.name, "wheel_velocity")] = acc[n_body + w]
    for k, s in enumerate(top.body_states):
        derivatives[s] = body_acc[k]

    def body_point(lever: Sequence[Any]) -> Form:
        return combine(*[(lever[k], body_acc[k]) for k in range(n_body)
                         if not is_zero_coefficient(lever[k])])

    out: dict[str, Form] = {}
    for w, c in enumerate(corners):
        co = corner_outputs[c.name]
        name = lambda local, _c=c.name: corner_name(_c, local)  # noqa: E731
        out[name("tyre_deflection")] = co.pop("tyre_deflection")
        out[name("stroke")] = co.pop("stroke")
        out[name("suspension_velocity")] = co.pop("suspension_velocity")
        out[name("body_acceleration")] = body_point(lever_of[c.name])
        out[name("wheel_acceleration")] = acc[n_body + w]
        co.pop("_tyre_force")
        # the elements' placeholder for the relative acceleration (body point - wheel)
        placeholder = name(RELATIVE_ACCELERATION)
        rel_acc = combine((1.0, out[name("body_acceleration")]), (-1.0, acc[n_body + w]))
        for key, form in co.items():
            if placeholder in form:
                form = dict(form)
                coef = form.pop(placeholder)
                form = combine((1.0, form), (coef, rel_acc))
            out[name(key)] = form
    for key, row in top.body_outputs().items():
        out.setdefault(key, body_point(row))
    for pt in top.points:
        out[f"{pt}.body_acceleration"] = body_point(top.point_lever(p, pt))
    states += element_states

    # comfort weighting filters driven by body-point accelerations (constant coefficients)
    if structure.weighting is not None:
        flt = comfort_filter(structure.weighting)
        for prefix, source in [("", "body_acceleration")] + [
                (f"{pt}.", f"{pt}.body_acceleration") for pt in top.points]:
            _append_filter(flt, out[source], f"{prefix}comfort_filter",
                           f"{prefix}comfort_weighted", states, derivatives, out)

        rotational = comfort_filter(ROTATIONAL_WEIGHTING)
        for source in getattr(top, "rotational_outputs", lambda: ())():
            stem = source.rsplit("_", 1)[0]  # pitch_acceleration -> pitch
            _append_filter(rotational, out[source], f"{stem}.comfort_filter",
                           f"{stem}_weighted", states, derivatives, out)

    inputs = noise_inputs + det_inputs
    out_names = list(out)
    state_pos = {name: k for k, name in enumerate(states)}
    input_pos = {name: k for k, name in enumerate(inputs)}

    def rows(forms: Sequence[Form], columns: Mapping[str, int]) -> list[list[Any]]:
        # fill from the forms' own terms (sparse), not by looking up every column
        out_rows = []
        for form in forms:
            row: list[Any] = [0.0] * len(columns)
            for key, value in form.items():
                if key in columns:
                    row[columns[key]] = value
            out_rows.append(row)
        return out_rows

    state_forms = [derivatives[s] for s in states]
    output_forms = [out[o] for o in out_names]
    A_rows, B_rows = rows(state_forms, state_pos), rows(state_forms, input_pos)
    C_rows, D_rows = rows(output_forms, state_pos), rows(output_forms, input_pos)

    if backend == "numpy":
        to_matrix = lambda rows: np.array(rows, dtype=float)  # noqa: E731
    else:
        import casadi as ca

        to_matrix = lambda rows: ca.vertcat(*[ca.horzcat(*row) for row in rows])  # noqa: E731

    noise = NoiseInputs(
        channels=tuple(noise_inputs),
        sources=tracks.sources,
        delays=tracks.delays,
        intensity=tuple(tuple(1.0 if i == j else 0.0 for j in range(tracks.n_sources))
                        for i in range(tracks.n_sources)),
    )
    return LinearSystem(
        A=to_matrix(A_rows),
        B=to_matrix(B_rows),
        C=to_matrix(C_rows),
        D=to_matrix(D_rows),
        q=p["q"],
        states=tuple(states),
        outputs=tuple(out_names),
        structure=structure,
        parameters=dict(values),
        metadata=dict(metadata or {}),
        inputs=tuple(inputs),
        noise=noise,
        units=extra_units,
    )


def build_model(
    vehicle: Vehicle,
    suspension: Any,
    road: Road,
    speed: float,
    *,
    weighting: str | None = "iso2631",
) -> LinearSystem:
    """Numeric model of ``vehicle`` with ``suspension`` on ``road`` at ``speed`` [m/s].

    Parameters
    ----------
    vehicle : QuarterCar or HalfCar
    suspension : ViscousDamper, Transducer, or a mapping corner -> element
        One element for every corner, or (half car) ``{"front": ..., "rear": ...}``. A
        transducer must have its load resistance ``R_e`` set.
    road : Road
    speed : float
        Vehicle speed [m/s], > 0.
    weighting : {"iso2631", "zuo-nayfeh", None}
        Comfort weighting filter to append.

    Returns
    -------
    LinearSystem
        With numpy arrays; ``metadata`` records the road convention, q and speed.
    """
    structure = model_structure(vehicle, suspension, road, weighting)
    values = model_parameters(vehicle, suspension, road, speed)
    elements = _element_objects(vehicle, suspension)
    names = {c: e.name for c, e in elements.items()}
    metadata = {
        "road": road.describe(),
        "road_convention": road.convention,
        "road_intensity_q": values["q"],
        "speed_m_s": float(speed),
        "weighting": weighting,
        "vehicle": vehicle.name,
        "vehicle_model": structure.topology.kind,
        "suspension": names[""] if "" in names else names,
    }
    return assemble(structure, values, backend="numpy", metadata=metadata)
