"""Control laws of a modulated regenerative load, and the range of loads that realises them.

A controlled regenerative damper is a :class:`regenopt.params.Transducer` whose external load
R_e(t) is changed in time within a :class:`LoadRange` [R_min, R_max] (R_min >= 0, e.g. the
duty cycle of a converter emulating a resistance). Because R_e(t) >= 0, the power delivered to
the load, R_e i², is never negative: the element stays passive whatever the law asks for.

A law here asks for a force f = k · x [N] on the body (positive up) from the transducer's
electromagnetic part, linear in the model state x (:meth:`ForceLaw.request_row`):

=========================  ===================================  ============================
law                        requested force on the body          gain
=========================  ===================================  ============================
:class:`Skyhook`           f = -c_sky v_body                    ``c_sky`` [N s/m]
:class:`Groundhook`        f = +c_ground v_wheel                ``c_ground`` [N s/m]
                           (the wheel feels -c_ground v_wheel)
:class:`StateFeedback`     f = K x over named states (the       ``gain`` [N per state unit]
                           clipped optimal force of an H2
                           state feedback, or any gain)
:class:`StateFeedback`     f = K x, K of the harvest bound      ``harvest`` (from_harvest:
(``harvest``)              (the clipped harvest-optimal force)  the bound's weights)
=========================  ===================================  ============================

The load realises the request as a damper: with v = v_body - v_wheel the suspension velocity
and c(R_e) = M² k_e k_t / (R + R_e) the damping of a load R_e (exact for L = 0, the
quasi-static value for L > 0), the transducer's force on the body is -c v with c in
[c(R_max), c(R_min)]. So the request is met exactly when f v < 0 (dissipative) and
c(R_max) <= -f/v <= c(R_min); otherwise it is clipped: to c(R_max) (the least force) when
f v >= 0, to the nearer end of the range when -f/v lies outside it. The simulation
(:func:`regenopt.simulate.simulate_controlled`) holds the chosen load over each sampling step,
on the ``levels`` loads of the range equally spaced in c (the resolution of the converter).

Examples
--------
>>> from regenopt.control_laws import LoadRange, Skyhook
>>> Skyhook(c_sky=3000.0).describe()
{'law': 'skyhook', 'c_sky_N_s_m': 3000.0}
>>> LoadRange(R_min=0.0, R_max=50.0).levels
256
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

from .errors import ParameterError
from .params import check_number

__all__ = [
    "LoadRange",
    "ForceLaw",
    "Skyhook",
    "Groundhook",
    "StateFeedback",
    "LAWS",
]

#: Default number of loads of a range (an 8-bit duty cycle).
DEFAULT_LEVELS = 256


@dataclass(frozen=True, kw_only=True)
class LoadRange:
    """The loads a converter can emulate: R_e(t) in [R_min, R_max].

    Attributes
    ----------
    R_min : float
        Smallest load [Ohm], >= 0 (0: the coil short-circuited, the largest force).
    R_max : float
        Largest load [Ohm], finite, >= R_min (the least force).
    levels : int
        Number of loads the converter can hold, equally spaced in the damping
        c = M² k_e k_t / (R + R_e) between c(R_max) and c(R_min), both ends included; >= 2
        (a range with R_min = R_max has the one load whatever ``levels`` says).
    """

    R_min: float
    R_max: float
    levels: int = DEFAULT_LEVELS

    def __post_init__(self) -> None:
        check_number("R_min", self.R_min, unit="Ohm", description="smallest load resistance",
                     nonnegative=True)
        check_number("R_max", self.R_max, unit="Ohm", description="largest load resistance",
                     nonnegative=True)
        if not self.R_max >= self.R_min:
            raise ParameterError(f"R_max (largest load resistance) must be >= R_min = "
                                 f"{self.R_min!r} [Ohm]; got {self.R_max!r}")
        if (isinstance(self.levels, bool) or not isinstance(self.levels, (int, np.integer))
                or self.levels < 2):
            raise ParameterError(f"levels (loads the converter can hold) must be an integer "
                                 f">= 2; got {self.levels!r}")

    @property
    def constant(self) -> bool:
        """True if the range holds one load (R_min = R_max)."""
        return self.R_min == self.R_max

    def resistances(self, R: float, k_e: float, k_t: float, M: float) -> np.ndarray:
        """The loads of the range [Ohm], from R_max (least force) to R_min.

        Equally spaced in c(R_e) = M² k_e k_t / (R + R_e) (``R`` the coil resistance [Ohm],
        ``k_e`` [V s/rad], ``k_t`` [N m/A], ``M`` [rad/m]); the ends are R_max and R_min
        exactly. One load if the range is constant.
        """
        if self.constant:
            return np.array([float(self.R_min)])
        gain = M * M * k_e * k_t
        c = np.linspace(gain / (R + self.R_max), gain / (R + self.R_min), int(self.levels))
        out = gain / c - R
        out[0], out[-1] = self.R_max, self.R_min
        return out

    def describe(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"R_min_ohm": float(self.R_min), "R_max_ohm": float(self.R_max),
                "levels": 1 if self.constant else int(self.levels)}


@runtime_checkable
class ForceLaw(Protocol):
    """A law that asks for a force on the body linear in the model state."""

    kind: str

    def request_row(self, states: Sequence[str]) -> np.ndarray:
        """k with the requested force f = k · x [N], over the model's ``states``."""

    def describe(self) -> dict[str, Any]:
        """JSON-ready description: ``law`` and its parameters."""


def _state_row(states: Sequence[str], name: str, value: float, law: str) -> np.ndarray:
    if name not in states:
        raise ParameterError(f"the {law} law needs the state {name!r}; the model has "
                             f"{', '.join(states)}")
    row = np.zeros(len(states))
    row[list(states).index(name)] = value
    return row


class _InertialDamper:
    """A damper between one mass and an inertial reference: the gain's field name
    (``_gain``), the velocity state it damps (``_state``) and the sign of the force on the
    body per unit of that velocity (``_sign``)."""

    _gain: ClassVar[str]
    _state: ClassVar[str]
    _sign: ClassVar[float]
    _what: ClassVar[str]
    kind: str

    def __post_init__(self) -> None:
        check_number(self._gain, getattr(self, self._gain), unit="N s/m",
                     description=self._what, positive=True)

    def request_row(self, states: Sequence[str]) -> np.ndarray:
        return _state_row(states, self._state, self._sign * float(getattr(self, self._gain)),
                          self.kind)

    def describe(self) -> dict[str, Any]:
        return {"law": self.kind, f"{self._gain}_N_s_m": float(getattr(self, self._gain))}


@dataclass(frozen=True, kw_only=True)
class Skyhook(_InertialDamper):
    """Skyhook: a damper c_sky between the body and an inertial reference.

    Requested force on the body f = -c_sky v_body (Karnopp, Crosby and Harwood 1974).

    Attributes
    ----------
    c_sky : float
        Skyhook damping [N s/m], > 0.
    """

    _gain = "c_sky"
    _state = "body_velocity"
    _sign = -1.0
    _what = "skyhook damping"
    c_sky: float
    kind: str = "skyhook"


@dataclass(frozen=True, kw_only=True)
class Groundhook(_InertialDamper):
    """Groundhook: a damper c_ground between the wheel and an inertial reference.

    The wheel feels -c_ground v_wheel, so the force on the body is f = +c_ground v_wheel
    (Valášek et al. 1997).

    Attributes
    ----------
    c_ground : float
        Groundhook damping [N s/m], > 0.
    """

    _gain = "c_ground"
    _state = "wheel_velocity"
    _sign = 1.0
    _what = "groundhook damping"
    c_ground: float
    kind: str = "groundhook"


@dataclass(frozen=True, kw_only=True)
class StateFeedback:
    """A state feedback f = K x on named states, clipped by the load (e.g. an H2 optimum).

    Attributes
    ----------
    gain : tuple of float
        K [N per state unit], one entry per name of ``states``.
    states : tuple of str
        The states K multiplies (model names: ``body_velocity``, ``comfort_filter_0``, ...);
        a state of the simulated model that is not named (the coil current) gets 0.
    kind : str
        Name of the law in reports (``"lqr"`` for the clipped H2-optimal force).
    source : mapping, optional
        Where the gain comes from (JSON-ready: the weights of the synthesis, a file name).
    """

    gain: tuple[float, ...]
    states: tuple[str, ...]
    kind: str = "lqr"
    source: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        gain = tuple(float(g) for g in np.asarray(self.gain, dtype=float).reshape(-1))
        states = tuple(str(s) for s in self.states)
        if len(gain) != len(states) or not gain:
            raise ParameterError(f"gain must have one entry per state: got {len(gain)} "
                                 f"entries for {len(states)} states")
        if not all(math.isfinite(g) for g in gain):
            raise ParameterError(f"gain must be finite [N per state unit]; got {gain}")
        if len(set(states)) != len(states):
            raise ParameterError(f"states must be distinct; got {states}")
        object.__setattr__(self, "gain", gain)
        object.__setattr__(self, "states", states)

    @classmethod
    def from_design(cls, design: Any, *, kind: str = "lqr",
                    source: Mapping[str, Any] | None = None) -> "StateFeedback":
        """The law of an :class:`regenopt.lmi.ActiveDesign` (one actuator): f = u = K x.

        The actuator force u of :func:`regenopt.lmi.h2_state_feedback` pushes the body up,
        as f does; synthesise it on ``active_plant(..., damping=c_p + c_0)`` so that the
        parallel dampers of the transducer are part of the plant, as they are here.
        """
        gain = np.asarray(design.gain, dtype=float)
        if gain.ndim != 1:
            raise ParameterError("a StateFeedback law drives one transducer: the design must "
                                 f"have one actuator; got a gain of shape {gain.shape}")
        return cls(gain=tuple(gain), states=tuple(design.states), kind=kind, source=source)

    @classmethod
    def from_harvest(cls, plant: Any, weights: Any, scales: Any = None, *,
                     min_power_W: float = 0.0) -> "StateFeedback":
        """The clipped harvest-optimal law: the gain of
        :func:`regenopt.lmi.harvest_optimal_gain` on ``plant`` (a
        :func:`regenopt.lmi.harvest_plant` of the same car and transducer).

        Sign convention: the bound's force u = K x is the transducer's electromagnetic force
        on the body, positive up (coil current i = -u/(M k_t)); the force f a law asks of the
        load is the same force with the same sign, so f = u and K maps onto the simulated
        model's states by name. The simulated model's coil current (L > 0) is not a state of
        the bound's plant (``neglect_inductance=True``) and gets 0.

        Parameters
        ----------
        plant : LinearSystem
            :func:`regenopt.lmi.harvest_plant`.
        weights : regenopt.lmi.ActiveWeights
            Weights of the bound's objective.
        scales : regenopt.lmi.ObjectiveScales, optional
            Scales of the objective (default ``ObjectiveScales()``).
        min_power_W : float
            Least bus power of the bound [W], >= 0 (default 0: the self-powered bound).
        """
        from .lmi import ObjectiveScales, harvest_optimal_gain

        if (plant.metadata.get("harvest") or {}).get("control") == "converter_voltage":
            raise ParameterError("the harvest law asks a force of the load; its plant must be "
                                 "the L = 0 one (harvest_plant(..., neglect_inductance=True)), "
                                 "not the one with the coil inductance as a state, whose gain "
                                 "is a converter voltage")
        scales = ObjectiveScales() if scales is None else scales
        gain = harvest_optimal_gain(plant, weights, scales, min_power_W=min_power_W)
        return cls(gain=tuple(gain), states=tuple(plant.states), kind="harvest", source={
            "synthesis": "regenopt.lmi.harvest_optimal_gain", "weights": weights.as_dict(),
            "min_power_electrical_W": float(min_power_W),
            "transducer": plant.metadata["harvest"]["transducer"],
            "inductance_neglected": plant.metadata["harvest"]["inductance_neglected"]})

    def request_row(self, states: Sequence[str]) -> np.ndarray:
        missing = [s for s in self.states if s not in states]
        if missing:
            raise ParameterError(f"the {self.kind} gain is over states the model does not have: "
                                 f"{', '.join(missing)}; the model has {', '.join(states)}")
        row = np.zeros(len(states))
        index = {s: i for i, s in enumerate(states)}
        for name, g in zip(self.states, self.gain):
            row[index[name]] = g
        return row

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"law": self.kind,
                               "gain": dict(zip(self.states, self.gain)),
                               "gain_unit": "N per state unit"}
        if self.source is not None:
            out["gain_source"] = dict(self.source)
        return out


#: The laws by name (``--control``).
LAWS: dict[str, type] = {"skyhook": Skyhook, "groundhook": Groundhook, "lqr": StateFeedback,
                         "harvest": StateFeedback}
