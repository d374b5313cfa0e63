"""Suspension elements as plug-ins: what sits between a body point and a wheel.

An element is described by a small frozen *structure* object (which states, inputs and
parameters it has; not their values) that follows the :class:`ElementStructure` protocol. The
model builder (:func:`regenopt.model.assemble`) calls :meth:`ElementStructure.contribute` with
the element's parameter values (floats or CasADi symbols, under the element's local names),
the corner's suspension stroke and stroke velocity as linear forms, and a function that turns a
local state or input name into the model's name (``"current"`` -> ``"front.current"``). The
element answers with an :class:`ElementContribution`: its force on the body (the opposite force
acts on the wheel), its inertance, the derivatives of its own states, its outputs and its
dissipative force. An output may depend on the corner's relative acceleration (body point
minus wheel, e.g. an inerter's force): the element writes it with the placeholder
``var(name(RELATIVE_ACCELERATION))``, which the builder replaces by the acceleration's form
once it has solved the mass matrix. The builder never looks inside an element, so a new one
(a shunt circuit, a converter, a hydraulic damper) is one module: a parameter dataclass with
``element_structure()`` and ``element_values()`` methods and a structure class here or
anywhere else.

Built in:

=====================  ==========================================================  ==========
structure              element                                                      states
=====================  ==========================================================  ==========
:class:`Viscous`       passive linear damper c [N s/m]                              none
:class:`Transducer`    electromagnetic transducer with its load R_e, L, J·M², c_p,  ``current``
                       c_0 (:class:`regenopt.params.Transducer`)                    (L > 0)
:class:`Actuator`      ideal force actuator, input ``actuator_force`` [N]           none
=====================  ==========================================================  ==========

Examples
--------
>>> from regenopt.elements import Viscous
>>> from regenopt.forms import var
>>> part = Viscous().contribute({"c": 1000.0}, var("stroke"), var("v"), lambda s: s)
>>> part.force
{'v': -1000.0}
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol, runtime_checkable

from .forms import Form, combine, var

#: Local name of the placeholder for the corner's relative acceleration, body point minus
#: wheel [m/s^2]. Only an element's *outputs* may contain ``var(name(RELATIVE_ACCELERATION))``
#: (its force and derivatives cannot: the accelerations are what the builder solves for); the
#: builder substitutes the acceleration's form in the state and input names after the mass
#: solve.
RELATIVE_ACCELERATION = "relative_acceleration"

__all__ = [
    "ElementContribution",
    "ElementStructure",
    "RELATIVE_ACCELERATION",
    "SuspensionElement",
    "Viscous",
    "Transducer",
    "Actuator",
]


@dataclass(frozen=True)
class ElementContribution:
    """What one element adds to the model (forms in the model's state and input names).

    Attributes
    ----------
    force : Form
        Force of the element on the body point [N], positive upwards (extension); the wheel
        feels the opposite force. Excludes the inertance term.
    inertance : float or casadi expression
        Inertance between body point and wheel [kg] (0.0 for none).
    derivatives : dict of str to Form
        Derivatives of the element's own states, keyed by model state name.
    outputs : dict of str to Form
        Outputs under *local* names (``current``, ``transducer_force``, ...); the builder
        prefixes them with the corner's name. They may contain the placeholder
        ``var(name(RELATIVE_ACCELERATION))`` (see :data:`RELATIVE_ACCELERATION`).
    dissipative_force : Form
        The force F whose product with the stroke velocity v is the mean power the element
        absorbs, E[F v] [W]. Conservative parts (inertance) are not in it.
    output_units : dict of str to str
        Units of the outputs whose local names :data:`regenopt.model.OUTPUT_UNITS` does not
        know (a new element's own outputs).
    """

    force: Form
    inertance: Any = 0.0
    derivatives: dict[str, Form] = field(default_factory=dict)
    outputs: dict[str, Form] = field(default_factory=dict)
    dissipative_force: Form = field(default_factory=dict)
    output_units: dict[str, str] = field(default_factory=dict)


@runtime_checkable
class ElementStructure(Protocol):
    """The protocol of an element's structure (frozen, hashable, no parameter values)."""

    kind: str

    def parameter_names(self) -> tuple[str, ...]:
        """Local names of the values :meth:`contribute` reads."""

    def states(self) -> tuple[str, ...]:
        """Local names of the element's states, in model order."""

    def inputs(self) -> tuple[str, ...]:
        """Local names of the element's (deterministic) inputs."""

    def contribute(self, p: Mapping[str, Any], stroke: Form, velocity: Form,
                   name: Callable[[str], str]) -> ElementContribution:
        """The element's forms, from its values ``p``, the stroke [m] and stroke velocity
        [m/s] forms, and ``name`` mapping a local state/input name to the model's."""


@runtime_checkable
class SuspensionElement(Protocol):
    """A parameter object that can sit in a corner (e.g. :class:`regenopt.ViscousDamper`)."""

    name: str

    def element_structure(self) -> ElementStructure:
        """The structure implied by the numeric values (which states exist)."""

    def element_values(self) -> dict[str, float]:
        """Values under the structure's local parameter names."""


@dataclass(frozen=True)
class Viscous:
    """A passive linear viscous damper, force -c v on the body (parameter ``c`` [N s/m])."""

    kind: str = "viscous"

    def parameter_names(self) -> tuple[str, ...]:
        return ("c",)

    def states(self) -> tuple[str, ...]:
        return ()

    def inputs(self) -> tuple[str, ...]:
        return ()

    def contribute(self, p: Mapping[str, Any], stroke: Form, velocity: Form,
                   name: Callable[[str], str]) -> ElementContribution:
        damper = combine((p["c"], velocity))
        return ElementContribution(
            force=combine((-1.0, damper)),
            outputs={"transducer_force": damper},
            dissipative_force=damper,
        )


@dataclass(frozen=True)
class Transducer:
    """An electromagnetic transducer driving its load resistance, with parallel dampers.

    Parameters (local names): ``k_e`` [V s/rad], ``k_t`` [N m/A], ``M`` [rad/m], ``R``,
    ``R_e`` [Ohm], ``c_p``, ``c_0`` [N s/m], and ``L`` [H] with ``inductance``, ``J``
    [kg m^2] with ``inerter``.

    Equations::

        L di/dt = M k_e v - (R + R_e) i            (L > 0; i = M k_e v/(R + R_e) if L = 0)
        F_em = M k_t i,  force on the body -(c_p + c_0) v - F_em,  inertance J M²

    Outputs: ``current`` [A], ``transducer_force`` (F_em, the electromagnetic force only) [N],
    ``emf`` (M k_e v) [V], ``load_voltage`` (R_e i) [V], ``screw_force`` [N] and, with
    ``inerter``, ``inertance_force`` (J M² (a_body point - a_wheel)) [N].

    ``screw_force`` is the total axial force the screw (or rack) carries, positive when it
    resists extension like F_em: the electromagnetic force, the force that accelerates the
    rotor and screw, and the parasitic friction, which act in the screw and bearings::

        F_screw = M k_t i + J M² (a_body point - a_wheel) + c_p v

    ``c_0`` is not in it: it is a separate passive damper in parallel with the transducer, so
    its force does not pass through the screw.
    """

    inductance: bool = False
    inerter: bool = False
    kind: str = "transducer"

    def parameter_names(self) -> tuple[str, ...]:
        names = ("k_e", "k_t", "M", "R", "R_e", "c_p", "c_0")
        return names + (("L",) if self.inductance else ()) + (("J",) if self.inerter else ())

    def states(self) -> tuple[str, ...]:
        return ("current",) if self.inductance else ()

    def inputs(self) -> tuple[str, ...]:
        return ()

    def contribute(self, p: Mapping[str, Any], stroke: Form, velocity: Form,
                   name: Callable[[str], str]) -> ElementContribution:
        total_r = p["R"] + p["R_e"]
        derivatives: dict[str, Form] = {}
        if self.inductance:
            current = var(name("current"))
            derivatives[name("current")] = combine(
                (p["M"] * p["k_e"] / p["L"], velocity), (-total_r / p["L"], current))
        else:
            current = combine((p["M"] * p["k_e"] / total_r, velocity))
        em_force = combine((p["M"] * p["k_t"], current))
        c_par = p["c_p"] + p["c_0"]
        dissipative = combine((c_par, velocity), (1.0, em_force))
        outputs = {
            "current": current,
            "transducer_force": em_force,
            "emf": combine((p["M"] * p["k_e"], velocity)),
            "load_voltage": combine((p["R_e"], current)),
        }
        inertance: Any = 0.0
        screw = combine((1.0, em_force), (p["c_p"], velocity))
        if self.inerter:
            inertance = p["M"] * p["M"] * p["J"]
            outputs["inertance_force"] = combine(
                (inertance, var(name(RELATIVE_ACCELERATION))))
            screw = combine((1.0, screw), (1.0, outputs["inertance_force"]))
        outputs["screw_force"] = screw
        return ElementContribution(
            force=combine((-1.0, dissipative)),
            inertance=inertance,
            derivatives=derivatives,
            outputs=outputs,
            dissipative_force=dissipative,
        )


@dataclass(frozen=True)
class Actuator:
    """An ideal force actuator: input ``actuator_force`` u [N] pushes the body up and the
    wheel down. Its power is not part of the passive power indices (see :mod:`regenopt.lmi`)."""

    kind: str = "actuator"

    def parameter_names(self) -> tuple[str, ...]:
        return ()

    def states(self) -> tuple[str, ...]:
        return ()

    def inputs(self) -> tuple[str, ...]:
        return ("actuator_force",)

    def contribute(self, p: Mapping[str, Any], stroke: Form, velocity: Form,
                   name: Callable[[str], str]) -> ElementContribution:
        return ElementContribution(force=var(name("actuator_force")))
