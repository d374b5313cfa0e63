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
:meth:`parameter_names`. A new topology is a new class with the same methods; the full car
(:class:`FullCarTopology`) adds optional ones the builder asks for where they exist (a
topology without them has no couplings, every stroke a state, one road track and no weighted
rotations):

* :meth:`~FullCarTopology.couplings`: springs between corners (anti-roll bars),
* :attr:`~FullCarTopology.dependent_stroke`: a corner whose stroke is not a state but follows
  from the others (four body points on a rigid plane have one relation among them),
* :attr:`~FullCarTopology.road_tracks`: the left/right road track model
  (:mod:`regenopt.tracks`), with :meth:`~FullCarTopology.axle` and
  :meth:`~FullCarTopology.side` of each corner; single-track vehicles have none,
* :meth:`~FullCarTopology.rotational_outputs`: body rotations weighted by ISO 2631-1 We.

Sign conventions: heave z up, pitch θ positive nose down, roll φ positive left side up; the
body point at x [m] ahead of the centre of gravity and y [m] left of the centre line moves
z - x·θ + y·φ, so the front axle (x = a) moves z - a·θ and the rear axle (x = -b) z + b·θ.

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

__all__ = ["QuarterCarTopology", "HalfCarTopology", "FullCarTopology", "FULL_CAR_CORNERS",
           "corner_name"]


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




#: The corners of the full car, in the order of the model's states.
FULL_CAR_CORNERS = ("front_left", "front_right", "rear_left", "rear_right")


@dataclass(frozen=True)
class FullCarTopology:
    """Body heave z, pitch θ and roll φ (m_body [kg], I_pitch, I_roll [kg m^2] about the CG) on
    four corners: front_left/front_right at x = a, y = ±track_front/2, rear_left/rear_right at
    x = -b, y = ±track_rear/2 (y positive to the left).

    Values: ``m_body``, ``I_pitch``, ``I_roll``, ``a``, ``b``, ``track_front``,
    ``track_rear``, ``k_arb_front``, ``k_arb_rear`` [N/m] (anti-roll bars), ``speed`` [m/s]
    and ``<point>.x``, ``<point>.y`` [m] of each named point.

    Attributes
    ----------
    points : tuple of str
        Named body points (seats).
    road_tracks : str
        Left/right road model (:data:`regenopt.tracks.TRACK_MODELS`).

    Notes
    -----
    The four body points over the wheels lie on the body plane, so their elevations P satisfy
    (P_fl - P_fr)/track_front = (P_rl - P_rr)/track_rear (= φ). With P = z1 + z2 + x0 (tyre
    deflection, stroke, road elevation) the rear-right stroke is therefore not a state: it is
    z2_rr = (z1 + z2)_rl - z1_rr + Δ_r - (track_rear/track_front)((z1 + z2)_fl - (z1 + z2)_fr
    + Δ_f), with Δ the road's cross level x0_left - x0_right at each axle
    (:mod:`regenopt.tracks`). Keeping it as a state would add a mode at λ = 0.

    An anti-roll bar of wheel rate k_arb acts on the difference of the strokes of an axle: it
    stores ½ k_arb (z2_left - z2_right)² and adds -k_arb (z2_left - z2_right) to the left
    suspension force (the opposite to the right one).
    """

    points: tuple[str, ...] = ("driver", "rear_passenger")
    road_tracks: str = "isotropic"
    kind: str = "full-car"
    corners: tuple[str, ...] = FULL_CAR_CORNERS
    body_states: tuple[str, ...] = ("heave_velocity", "pitch_rate", "roll_rate")
    dependent_stroke: str = "rear_right"

    def parameter_names(self) -> tuple[str, ...]:
        names = ("m_body", "I_pitch", "I_roll", "a", "b", "track_front", "track_rear",
                 "k_arb_front", "k_arb_rear", "speed")
        return names + tuple(f"{pt}.{c}" for pt in self.points for c in ("x", "y"))

    def inertias(self, p: Mapping[str, Any]) -> list[Any]:
        return [p["m_body"], p["I_pitch"], p["I_roll"]]

    def axle(self, corner: str) -> str:
        """``"front"`` or ``"rear"``."""
        return corner.split("_", 1)[0]

    def side(self, corner: str) -> str:
        """``"left"`` or ``"right"``."""
        return corner.split("_", 1)[1]

    def position(self, p: Mapping[str, Any], corner: str) -> tuple[Any, Any]:
        """x ahead of the CG and y left of the centre line of the corner [m]."""
        front = self.axle(corner) == "front"
        x = p["a"] if front else -p["b"]
        half = 0.5 * (p["track_front"] if front else p["track_rear"])
        return x, (half if self.side(corner) == "left" else -half)

    def lever(self, p: Mapping[str, Any], corner: str) -> list[Any]:
        x, y = self.position(p, corner)
        return [1.0, -x, y]

    def point_lever(self, p: Mapping[str, Any], point: str) -> list[Any]:
        return [1.0, -p[f"{point}.x"], p[f"{point}.y"]]

    def body_share(self, p: Mapping[str, Any], corner: str) -> Any:
        arm = p["b"] if self.axle(corner) == "front" else p["a"]
        return 0.5 * p["m_body"] * arm / (p["a"] + p["b"])

    def delay(self, p: Mapping[str, Any], corner: str) -> Any:
        return 0.0 if self.axle(corner) == "front" else (p["a"] + p["b"]) / p["speed"]

    def couplings(self, p: Mapping[str, Any]) -> list[tuple[str, str, Any]]:
        """Anti-roll bars: (left corner, right corner, wheel rate [N/m])."""
        return [("front_left", "front_right", p["k_arb_front"]),
                ("rear_left", "rear_right", p["k_arb_rear"])]

    def body_outputs(self) -> dict[str, list[float]]:
        return {"body_acceleration": [1.0, 0.0, 0.0], "pitch_acceleration": [0.0, 1.0, 0.0],
                "roll_acceleration": [0.0, 0.0, 1.0]}

    def rotational_outputs(self) -> tuple[str, ...]:
        """Body rotations weighted for comfort (ISO 2631-1 We): pitch and roll."""
        return ("pitch_acceleration", "roll_acceleration")

    def mirror(self, corner: str) -> str:
        """The corner the mirror y -> -y maps ``corner`` to (``front_left`` <->
        ``front_right``, ``rear_left`` <-> ``rear_right``): :mod:`regenopt.symmetry`."""
        other = {"left": "right", "right": "left"}[self.side(corner)]
        return f"{self.axle(corner)}_{other}"

    def mirror_odd_states(self) -> tuple[str, ...]:
        """Body velocities that change sign under the mirror y -> -y: the roll rate (heave
        and pitch are even)."""
        return ("roll_rate",)
