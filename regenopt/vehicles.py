"""Vehicle topologies as data: a body (its degrees of freedom) standing on named corners.

A topology is a small frozen object that tells the model builder (:func:`regenopt.model.assemble`)

* the body's generalised velocities and their inertias (heave; heave and pitch),
* the corners (``""`` for the quarter car, ``"front"`` and ``"rear"`` for the half car), and for
  each the *lever*: the vertical velocity of the body point over the corner as a combination
  of the body velocities,
* the body mass each corner carries statically (for the tyre-load index),
* the delay after which each corner sees the road of the first (the wheelbase delay),
* named body points (seats) whose vertical acceleration is an output.

It holds no numbers: those are values (floats or CasADi symbols) under the names of
:meth:`parameter_names`. A new topology (the full car) is a new class with the same methods.

Sign conventions: heave z up, pitch θ positive nose down; the body point at x [m] ahead of the
centre of gravity moves z - x·θ, so the front axle (x = a) moves z - a·θ and the rear axle
(x = -b) z + b·θ.

Examples
--------
>>> from regenopt.vehicles import HalfCarTopology
>>> top = HalfCarTopology(points=("driver",))
>>> top.corners, top.body_states
(('front', 'rear'), ('heave_velocity', 'pitch_rate'))
>>> top.lever({"a": 1.2, "b": 1.5}, "front")
[1.0, -1.2]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

__all__ = ["QuarterCarTopology", "HalfCarTopology", "corner_name"]


def corner_name(corner: str, local: str) -> str:
    """The model name of a corner's local quantity: ``("front", "k2") -> "front.k2"``; the
    quarter car's single corner ``""`` keeps the local name."""
    return f"{corner}.{local}" if corner else local


@dataclass(frozen=True)
class QuarterCarTopology:
    """One corner carrying the body mass m2 [kg] in heave (the seed's quarter car)."""

    kind: str = "quarter-car"
    corners: tuple[str, ...] = ("",)
    body_states: tuple[str, ...] = ("body_velocity",)
    points: tuple[str, ...] = ()

    def parameter_names(self) -> tuple[str, ...]:
        return ("m2",)

    def inertias(self, p: Mapping[str, Any]) -> list[Any]:
        return [p["m2"]]

    def lever(self, p: Mapping[str, Any], corner: str) -> list[Any]:
        return [1.0]

    def point_lever(self, p: Mapping[str, Any], point: str) -> list[Any]:
        return [1.0]

    def body_share(self, p: Mapping[str, Any], corner: str) -> Any:
        return p["m2"]

    def delay(self, p: Mapping[str, Any], corner: str) -> Any:
        return 0.0

    def body_outputs(self) -> dict[str, list[float]]:
        """Body outputs as coefficients of the body accelerations: name -> row."""
        return {"body_acceleration": [1.0]}


@dataclass(frozen=True)
class HalfCarTopology:
    """Pitch plane: body heave z and pitch θ (m_body [kg], I_pitch [kg m^2] about the CG) on
    a front corner at a [m] ahead of the CG and a rear corner at b [m] behind it.

    Values: ``m_body``, ``I_pitch``, ``a``, ``b``, ``speed`` [m/s] (for the wheelbase delay
    (a + b)/speed of the rear wheel) and ``<point>.x`` [m] for each named point.
    """

    points: tuple[str, ...] = ("driver",)
    kind: str = "half-car"
    corners: tuple[str, ...] = ("front", "rear")
    body_states: tuple[str, ...] = ("heave_velocity", "pitch_rate")

    def parameter_names(self) -> tuple[str, ...]:
        return ("m_body", "I_pitch", "a", "b", "speed") + tuple(f"{pt}.x" for pt in self.points)

    def inertias(self, p: Mapping[str, Any]) -> list[Any]:
        return [p["m_body"], p["I_pitch"]]

    def lever(self, p: Mapping[str, Any], corner: str) -> list[Any]:
        return [1.0, -p["a"]] if corner == "front" else [1.0, p["b"]]

    def point_lever(self, p: Mapping[str, Any], point: str) -> list[Any]:
        return [1.0, -p[f"{point}.x"]]

    def body_share(self, p: Mapping[str, Any], corner: str) -> Any:
        arm = p["b"] if corner == "front" else p["a"]
        return p["m_body"] * arm / (p["a"] + p["b"])

    def delay(self, p: Mapping[str, Any], corner: str) -> Any:
        return 0.0 if corner == "front" else (p["a"] + p["b"]) / p["speed"]

    def body_outputs(self) -> dict[str, list[float]]:
        return {"body_acceleration": [1.0, 0.0], "pitch_acceleration": [0.0, 1.0]}
