"""The one model builder: parameters -> linear stochastic system (A, B, C, D, q).

The same code assembles the model with floats (numpy arrays) and with CasADi symbols, so the
numeric path and the optimiser's path cannot drift apart.

States (in this order, those that apply):

========================  ======  ==============================================================
``road_displacement``     [m]     x0, only with a road cutoff ω0 > 0: ẋ0 = -ω0 x0 + w
``tyre_deflection``       [m]     z1 = x1 - x0
``stroke``                [m]     z2 = x2 - x1 (suspension stroke)
``wheel_velocity``        [m/s]   v1 = ẋ1
``body_velocity``         [m/s]   v2 = ẋ2
``current``               [A]     i, only for a transducer with L > 0
``comfort_filter_k``      [-]     states of the comfort weighting, when one is asked for
========================  ======  ==============================================================

The input ``w`` is white noise of intensity q [m^2/s] (:meth:`regenopt.road.Road.intensity`):
the road velocity ẋ0 itself when ω0 = 0.

Equations (relative coordinates, seed Eq. 1 extended)::

    ż1 = v1 - ẋ0,  ż2 = v2 - v1
    F_tyre = -k1 z1 - c1 (v1 - ẋ0)                      force of the tyre on the wheel
    F_s    = -k2 z2 - c_par (v2 - v1) - F_em             force of the suspension on the body
    F_em   = M k_t i   (L > 0),   c_eq (v2 - v1)  (L = 0, c_eq = M² k_e k_t/(R + R_e))
    [m1 + b, -b; -b, m2 + b] [a1; a2] = [F_tyre - F_s; F_s]     (inerter b = J M²)
    L di/dt = M k_e (v2 - v1) - (R + R_e) i

with c_par = c (passive damper) or c_p + c_0 (transducer).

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
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Mapping

import numpy as np

from .errors import ModelError, ParameterError
from .params import QuarterCar, Transducer, ViscousDamper
from .road import Road
from .units import STANDARD_GRAVITY
from .weighting import comfort_filter

__all__ = [
    "ModelStructure",
    "LinearSystem",
    "model_structure",
    "model_parameters",
    "assemble",
    "build_model",
    "OUTPUT_UNITS",
]

Suspension = ViscousDamper | Transducer

#: Unit of every output the builder can produce.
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
    "emf": "V",
    "load_voltage": "V",
}


@dataclass(frozen=True)
class ModelStructure:
    """What the model contains; decides the state vector, not the parameter values.

    Attributes
    ----------
    transducer : bool
        Electromagnetic transducer (True) or passive viscous damper (False).
    inductance : bool
        A coil-current state (transducer with L > 0).
    inerter : bool
        An inerter J·M² between body and wheel (transducer with J > 0).
    tyre_damping : bool
        Tyre damping c1 > 0.
    road_cutoff : bool
        A road displacement state with cutoff ω0 > 0.
    weighting : str or None
        Comfort weighting filter (``"iso2631"``, ``"zuo-nayfeh"``) or None.
    actuator : bool
        A second input ``actuator_force`` [N]: an ideal force actuator between body and wheel
        (positive pushes the body up and the wheel down). Default False.
    """

    transducer: bool
    inductance: bool = False
    inerter: bool = False
    tyre_damping: bool = False
    road_cutoff: bool = False
    weighting: str | None = "iso2631"
    actuator: bool = False

    def parameter_names(self) -> tuple[str, ...]:
        """Names of the values :func:`assemble` needs for this structure."""
        names = ["m1", "m2", "k1", "k2", "q"]
        if self.tyre_damping:
            names.append("c1")
        if self.road_cutoff:
            names.append("omega0")
        if self.transducer:
            names += ["k_e", "k_t", "M", "R", "R_e", "c_p", "c_0"]
            if self.inductance:
                names.append("L")
            if self.inerter:
                names.append("J")
        else:
            names.append("c")
        return tuple(names)


@dataclass(frozen=True)
class LinearSystem:
    """A linear stochastic model ẋ = A x + B w, y = C x + D w, E[w w'] = q δ(τ).

    Attributes
    ----------
    A, B, C, D : numpy.ndarray or casadi.SX/MX
        System matrices; the columns of B and D are :attr:`inputs`: first the white input w,
        then ``actuator_force`` [N] if the structure has an actuator.
    q : float or casadi expression
        Intensity of w [m^2/s].
    states, outputs : tuple of str
        Names of the states and outputs (see module notes and :data:`OUTPUT_UNITS`).
    structure : ModelStructure
        What the model contains.
    parameters : dict
        The values it was assembled from (floats or symbols).
    metadata : dict
        Road convention, speed and labels, for result files.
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

    def output_index(self, name: str) -> int:
        """Row of output ``name`` in C and D."""
        try:
            return self.outputs.index(name)
        except ValueError:
            raise ModelError(
                f"output {name!r} is not in this model; outputs: {', '.join(self.outputs)}"
            ) from None

    def to_arrays(self) -> dict[str, Any]:
        """Plain arrays and labels: ``A, B, C, D, q, states, outputs, output_units``."""
        return {
            "A": np.array(self.A, dtype=float),
            "B": np.array(self.B, dtype=float),
            "C": np.array(self.C, dtype=float),
            "D": np.array(self.D, dtype=float),
            "q": float(self.q),
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "output_units": [OUTPUT_UNITS[o] for o in self.outputs],
        }

    def to_statespace(self) -> Any:
        """A python-control ``StateSpace`` driven by *unit*-intensity white noise.

        B and D are scaled by √q, so ``control.norm(sys[k, 0], 2)`` is the RMS of output k.
        Requires the optional ``control`` package.
        """
        try:
            import control
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("to_statespace() needs python-control: pip install control") from exc
        arr = self.to_arrays()
        scale = np.ones(len(self.inputs))
        scale[0] = np.sqrt(arr["q"])
        return control.ss(arr["A"], arr["B"] * scale, arr["C"], arr["D"] * scale,
                          states=arr["states"], inputs=arr["inputs"], outputs=arr["outputs"])

    def frequency_response(self, output: str, frequency_hz: Any, input: str = "w") -> np.ndarray:
        """Complex gain from ``input`` to ``output`` at ``frequency_hz`` [Hz] (numeric model).

        The gain from ``w`` is per unit road velocity (e.g. [(m/s)/(m/s)] for the suspension
        velocity); multiply its squared magnitude by q for a two-sided PSD.
        """
        arr = self.to_arrays()
        k = self.output_index(output)
        j = self.inputs.index(input)
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        n = arr["A"].shape[0]
        out = np.empty(f.shape, dtype=complex)
        for idx, fk in enumerate(f):
            x = np.linalg.solve(2j * np.pi * fk * np.eye(n) - arr["A"], arr["B"][:, j])
            out[idx] = arr["C"][k] @ x + arr["D"][k, j]
        return out


def model_structure(
    vehicle: QuarterCar,
    suspension: Suspension,
    road: Road,
    weighting: str | None = "iso2631",
) -> ModelStructure:
    """The structure implied by numeric parameters (which states exist)."""
    if weighting is not None:
        comfort_filter(weighting)  # validates the name
    if isinstance(suspension, Transducer):
        return ModelStructure(
            transducer=True,
            inductance=suspension.L > 0,
            inerter=suspension.J > 0,
            tyre_damping=vehicle.c1 > 0,
            road_cutoff=road.cutoff > 0,
            weighting=weighting,
        )
    if isinstance(suspension, ViscousDamper):
        return ModelStructure(transducer=False, tyre_damping=vehicle.c1 > 0,
                              road_cutoff=road.cutoff > 0, weighting=weighting)
    raise ParameterError(
        f"suspension must be a ViscousDamper or a Transducer; got {type(suspension).__name__}"
    )


def model_parameters(
    vehicle: QuarterCar, suspension: Suspension, road: Road, speed: float
) -> dict[str, float]:
    """The flat dictionary of values :func:`assemble` takes, from parameter objects.

    ``speed`` [m/s] enters only through the road intensity ``q``.
    """
    values: dict[str, float] = {
        "m1": vehicle.m1, "m2": vehicle.m2, "k1": vehicle.k1, "k2": vehicle.k2,
        "c1": vehicle.c1, "q": road.intensity(speed), "omega0": road.cutoff,
    }
    if isinstance(suspension, Transducer):
        values.update(k_e=suspension.k_e, k_t=suspension.k_t, M=suspension.M, R=suspension.R,
                      R_e=suspension._load(), L=suspension.L, J=suspension.J,
                      c_p=suspension.c_p, c_0=suspension.c_0)
    else:
        values["c"] = suspension.c
    return values


# ---------------------------------------------------------------------------------------------
# Linear forms: a signal written as {state or "w": coefficient}. Coefficients are floats or
# CasADi expressions; only +, -, *, / are used on them, so one code path serves both.

Form = dict[str, Any]


def _combine(*terms: tuple[Any, Form]) -> Form:
    out: Form = {}
    for coef, form in terms:
        for key, value in form.items():
            out[key] = out[key] + coef * value if key in out else coef * value
    return out


def _var(name: str) -> Form:
    return {name: 1.0}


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
        Every name of ``structure.parameter_names()``: m1, m2 [kg], k1, k2 [N/m], q [m^2/s],
        and c1, c, c_p, c_0 [N s/m], omega0 [rad/s], k_e [V s/rad], k_t [N m/A], M [rad/m],
        R, R_e [Ohm], L [H], J [kg m^2] as they apply.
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
    p = values
    g = STANDARD_GRAVITY

    states: list[str] = []
    if structure.road_cutoff:
        states.append("road_displacement")
        road_velocity = _combine((-p["omega0"], _var("road_displacement")), (1.0, _var("w")))
    else:
        road_velocity = _var("w")
    states += ["tyre_deflection", "stroke", "wheel_velocity", "body_velocity"]
    z1, z2, v1, v2 = (_var(s) for s in states[-4:])
    rel_velocity = _combine((1.0, v2), (-1.0, v1))

    tyre_force = _combine((-p["k1"], z1))
    if structure.tyre_damping:
        tyre_force = _combine((1.0, tyre_force), (-p["c1"], v1), (p["c1"], road_velocity))

    derivatives: dict[str, Form] = {}
    outputs: dict[str, Form] = {}
    if structure.transducer:
        c_par = p["c_p"] + p["c_0"]
        total_r = p["R"] + p["R_e"]
        if structure.inductance:
            states.append("current")
            current = _var("current")
            derivatives["current"] = _combine(
                (p["M"] * p["k_e"] / p["L"], rel_velocity), (-total_r / p["L"], current)
            )
        else:
            current = _combine((p["M"] * p["k_e"] / total_r, rel_velocity))
        em_force = _combine((p["M"] * p["k_t"], current))
        b = p["M"] * p["M"] * p["J"] if structure.inerter else 0.0
        outputs["current"] = current
        outputs["transducer_force"] = em_force
        outputs["emf"] = _combine((p["M"] * p["k_e"], rel_velocity))
        outputs["load_voltage"] = _combine((p["R_e"], current))
    else:
        c_par = p["c"]
        em_force = {}
        b = 0.0
        outputs["transducer_force"] = _combine((p["c"], rel_velocity))
    susp_force = _combine((-p["k2"], z2), (-c_par, rel_velocity), (-1.0, em_force))
    if structure.actuator:
        susp_force = _combine((1.0, susp_force), (1.0, _var("actuator_force")))

    # mass matrix [m1 + b, -b; -b, m2 + b] inverted in closed form
    if structure.inerter:
        det = p["m1"] * p["m2"] + b * (p["m1"] + p["m2"])
        wheel_acc = _combine(((p["m2"] + b) / det, tyre_force), (-p["m2"] / det, susp_force))
        body_acc = _combine((b / det, tyre_force), (p["m1"] / det, susp_force))
    else:
        wheel_acc = _combine((1.0 / p["m1"], tyre_force), (-1.0 / p["m1"], susp_force))
        body_acc = _combine((1.0 / p["m2"], susp_force))

    derivatives["tyre_deflection"] = _combine((1.0, v1), (-1.0, road_velocity))
    derivatives["stroke"] = rel_velocity
    derivatives["wheel_velocity"] = wheel_acc
    derivatives["body_velocity"] = body_acc
    if structure.road_cutoff:
        derivatives["road_displacement"] = road_velocity

    outputs = {
        "tyre_deflection": z1,
        "stroke": z2,
        "suspension_velocity": rel_velocity,
        "body_acceleration": body_acc,
        "wheel_acceleration": wheel_acc,
        "tyre_load_ratio": _combine((p["k1"] / ((p["m1"] + p["m2"]) * g), z1)),
        **outputs,
    }

    # comfort weighting filter driven by the body acceleration (constant coefficients)
    if structure.weighting is not None:
        flt = comfort_filter(structure.weighting)
        names = [f"comfort_filter_{k}" for k in range(flt.order)]
        states += names
        for r, name in enumerate(names):
            form = _combine(*[(float(flt.A[r, c]), _var(names[c])) for c in range(flt.order)
                              if flt.A[r, c] != 0.0])
            derivatives[name] = _combine((1.0, form), (float(flt.B[r, 0]), body_acc))
        outputs["comfort_weighted"] = _combine(
            *[(float(flt.C[0, c]), _var(names[c])) for c in range(flt.order)
              if flt.C[0, c] != 0.0],
            (float(flt.D[0, 0]), body_acc),
        )

    inputs = ["w", "actuator_force"] if structure.actuator else ["w"]
    A_rows = [[derivatives[s].get(c, 0.0) for c in states] for s in states]
    B_rows = [[derivatives[s].get(u, 0.0) for u in inputs] for s in states]
    out_names = list(outputs)
    C_rows = [[outputs[o].get(c, 0.0) for c in states] for o in out_names]
    D_rows = [[outputs[o].get(u, 0.0) for u in inputs] for o in out_names]

    if backend == "numpy":
        to_matrix = lambda rows: np.array(rows, dtype=float)  # noqa: E731
    elif backend == "casadi":
        import casadi as ca

        to_matrix = lambda rows: ca.vertcat(*[ca.horzcat(*row) for row in rows])  # noqa: E731
    else:
        raise ParameterError(f"backend must be 'numpy' or 'casadi'; got {backend!r}")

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
    )


def build_model(
    vehicle: QuarterCar,
    suspension: Suspension,
    road: Road,
    speed: float,
    *,
    weighting: str | None = "iso2631",
) -> LinearSystem:
    """Numeric model of a quarter car with ``suspension`` on ``road`` at ``speed`` [m/s].

    Parameters
    ----------
    vehicle : QuarterCar
    suspension : ViscousDamper or Transducer
        A transducer must have its load resistance ``R_e`` set.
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
    metadata = {
        "road": road.describe(),
        "road_convention": road.convention,
        "road_intensity_q": values["q"],
        "speed_m_s": float(speed),
        "weighting": weighting,
        "vehicle": vehicle.name,
        "suspension": suspension.name,
    }
    return assemble(structure, values, backend="numpy", metadata=metadata)
