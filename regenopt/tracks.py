"""Left and right road tracks: the road inputs of a vehicle with two wheel tracks.

A single-track vehicle (quarter car, half car) sees one road: a white road *velocity* per
corner (ISO 8608 with waviness w = 2: one-sided elevation PSD Gd(n) = Gd(n0)(n/n0)^-2, white
velocity of intensity q = 2π²·Gd(n0)·n0²·V), the rear corner the front's road τ = (a + b)/V
later. A full car has a left and a right track. Three models are offered
(:data:`TRACK_MODELS`), each recorded in every result:

``"correlated"``
    Both tracks are the same profile (coherence 1): one white source per axle, the rear
    delayed.
``"independent"``
    Two independent profiles of the same class (coherence 0): two white sources. With w = 2
    the cross level x_left - x_right is then a random walk, and the body's warp relative to
    the road a delayed difference of it: no finite state vector describes it, so this model
    needs a road cutoff ω0 > 0 (``Road(..., cutoff=...)``), which makes every elevation a
    state.
``"isotropic"`` (default)
    The coherence of an isotropic road surface. For an isotropic surface whose tracks have
    waviness w = 2 the coherence (normalised real cross-spectrum) of two parallel tracks B
    apart is γ(x) = x K1(x), x = 2π n B (Dodds & Robson 1973, "The description of road
    surface roughness", J. Sound Vib. 31(2):175-183; Kamash & Robson 1978, J. Sound Vib.
    57(1):89-100), :func:`isotropic_coherence`. It is realised exactly in state space by
    its rational approximation ρ(x) = 1/(1 + (x/x_c)²) with x_c = :data:`ISOTROPIC_XC`
    (minimax fit; |ρ - γ| <= :data:`ISOTROPIC_FIT_ERROR` for every x), as a common and a
    difference track::

        v_left = v_c + v_d,  v_right = v_c - v_d,
        v_c = H_c w_c,  H_c(s) = (1 + sT/√2)/(1 + sT)   (|H_c|² = (1 + ρ)/2)
        v_d = H_d w_d,  H_d(s) = (sT/√2)/(1 + sT)       (|H_d|² = (1 - ρ)/2)

    with w_c, w_d independent white sources of intensity q and T = B/(V x_c). Since
    |H_c|² + |H_d|² = 1 each track keeps the ISO velocity PSD exactly, and their
    cross-spectrum is |H_c|² - |H_d|² = ρ; the H2 analysis is exact for ρ. Two states per
    axle: ``track_common`` (u, with v_c = w_c/√2 + (1 - 1/√2) u) and ``track_difference``
    (y, the half cross level: x_left - x_right = 2y, v_d = ẏ). The rear axle has its own
    copies driven by the sources delayed by τ.

B is the front track width: the rear wheels are taken to run in the front wheels' tracks
(exact for equal track widths).

Examples
--------
>>> from regenopt.tracks import isotropic_coherence, model_coherence
>>> round(float(isotropic_coherence(1.0)), 4), round(float(model_coherence("isotropic", 1.0)), 4)
(0.6019, 0.583)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .errors import ParameterError
from .forms import Form, combine, var
from .vehicles import corner_name

__all__ = ["TRACK_MODELS", "ISOTROPIC_XC", "ISOTROPIC_FIT_ERROR", "isotropic_coherence",
           "model_coherence", "TrackInputs", "track_inputs", "check_track_model",
           "needs_cutoff_message", "MIRROR_ODD_STATES"]

TRACK_MODELS = ("isotropic", "correlated", "independent")

#: x_c of the rational isotropic coherence 1/(1 + (x/x_c)²): the minimax fit to x K1(x)
#: over x in [1e-3, 1e2] (``studies/full_car/coherence_fit.py`` recomputes it).
ISOTROPIC_XC = 1.1825
#: The largest |ρ(x) - x K1(x)| of that fit (equioscillation at x ≈ 1.45 and x ≈ 4.74).
ISOTROPIC_FIT_ERROR = 0.033

_SQRT_HALF = 1.0 / math.sqrt(2.0)

#: Local names of the track states that change sign under the mirror y -> -y (the half cross
#: level of the isotropic model); every other track state is even (:mod:`regenopt.symmetry`).
MIRROR_ODD_STATES = ("track_difference",)


def check_track_model(model: str) -> str:
    """``model`` if it is one of :data:`TRACK_MODELS`, else a ParameterError."""
    if model not in TRACK_MODELS:
        raise ParameterError(f"road_tracks must be one of {', '.join(TRACK_MODELS)}; got "
                             f"{model!r}")
    return model


def isotropic_coherence(x: Any) -> np.ndarray:
    """The published coherence x K1(x) of two tracks of an isotropic w = 2 surface.

    Parameters
    ----------
    x : float or array
        2π n B: wavenumber n [cycles/m] times the track distance B [m] times 2π [-], >= 0.
    """
    import scipy.special

    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):
        out = np.where(x > 0, x * scipy.special.k1(np.where(x > 0, x, 1.0)), 1.0)
    return out


def model_coherence(model: str, x: Any) -> np.ndarray:
    """The coherence the state-space model of ``model`` realises at x = 2π n B [-]."""
    check_track_model(model)
    x = np.asarray(x, dtype=float)
    if model == "correlated":
        return np.ones_like(x)
    if model == "independent":
        return np.zeros_like(x)
    return 1.0 / (1.0 + (x / ISOTROPIC_XC) ** 2)


@dataclass(frozen=True)
class TrackInputs:
    """What the road contributes to a model before the optional cutoff.

    Attributes
    ----------
    channels, sources, delays : tuple
        Noise input names, their white source and delay [s] (see
        :class:`regenopt.model.NoiseInputs`).
    n_sources : int
        Number of independent white sources (intensity q each).
    states : tuple of str
        Shaping-filter states.
    derivatives : mapping
        Their derivatives as linear forms.
    velocity : mapping of corner to Form
        The track velocity under each corner.
    cross_level : mapping of axle to Form or None
        x_left - x_right at each axle as a form of states (None where it is not a finite
        state combination); empty for a single-track vehicle.
    """

    channels: tuple[str, ...]
    sources: tuple[int, ...]
    delays: tuple[Any, ...]
    n_sources: int
    states: tuple[str, ...]
    derivatives: Mapping[str, Form]
    velocity: Mapping[str, Form]
    cross_level: Mapping[str, Form | None]


def track_inputs(topology: Any, p: Mapping[str, Any]) -> TrackInputs:
    """The road inputs of ``topology`` with values ``p`` (floats or CasADi symbols)."""
    model = getattr(topology, "road_tracks", None)  # optional: single track by default
    corners = tuple(topology.corners)
    if model is None:
        channels = tuple(corner_name(c, "w") for c in corners)
        return TrackInputs(channels=channels, sources=tuple(0 for _ in corners),
                           delays=tuple(topology.delay(p, c) for c in corners), n_sources=1,
                           states=(), derivatives={},
                           velocity={c: var(w) for c, w in zip(corners, channels)},
                           cross_level={})
    check_track_model(model)
    axles: list[str] = []
    for c in corners:
        if topology.axle(c) not in axles:
            axles.append(topology.axle(c))
    first = {a: next(c for c in corners if topology.axle(c) == a) for a in axles}
    delay = {a: topology.delay(p, first[a]) for a in axles}
    if model == "correlated":
        return TrackInputs(
            channels=tuple(f"{a}.w" for a in axles), sources=tuple(0 for _ in axles),
            delays=tuple(delay[a] for a in axles), n_sources=1, states=(), derivatives={},
            velocity={c: var(f"{topology.axle(c)}.w") for c in corners},
            cross_level={a: {} for a in axles})
    if model == "independent":
        side_source = {"left": 0, "right": 1}
        return TrackInputs(
            channels=tuple(corner_name(c, "w") for c in corners),
            sources=tuple(side_source[topology.side(c)] for c in corners),
            delays=tuple(topology.delay(p, c) for c in corners), n_sources=2, states=(),
            derivatives={}, velocity={c: var(corner_name(c, "w")) for c in corners},
            cross_level={a: None for a in axles})
    # isotropic: a common and a difference track per axle, T = B/(V x_c)
    rate = p["speed"] * ISOTROPIC_XC / p["track_front"]  # 1/T [1/s]
    channels, sources, delays, states = [], [], [], []
    derivatives: dict[str, Form] = {}
    common: dict[str, Form] = {}
    difference: dict[str, Form] = {}
    cross: dict[str, Form | None] = {}
    for a in axles:
        wc, wd = f"{a}.w_common", f"{a}.w_difference"
        u, y = f"{a}.track_common", f"{a}.track_difference"
        channels += [wc, wd]
        sources += [0, 1]
        delays += [delay[a], delay[a]]
        states += [u, y]
        derivatives[u] = combine((-rate, var(u)), (rate, var(wc)))
        derivatives[y] = combine((-rate, var(y)), (_SQRT_HALF, var(wd)))
        common[a] = combine((_SQRT_HALF, var(wc)), (1.0 - _SQRT_HALF, var(u)))
        difference[a] = derivatives[y]
        cross[a] = combine((2.0, var(y)))
    velocity = {}
    for c in corners:
        a = topology.axle(c)
        sign = 1.0 if topology.side(c) == "left" else -1.0
        velocity[c] = combine((1.0, common[a]), (sign, difference[a]))
    return TrackInputs(channels=tuple(channels), sources=tuple(sources), delays=tuple(delays),
                       n_sources=2, states=tuple(states), derivatives=derivatives,
                       velocity=velocity, cross_level=cross)


def needs_cutoff_message(model: str) -> str:
    """Why a model without a road cutoff cannot be analysed with ``model`` tracks."""
    return (f"road_tracks = {model!r} needs a road cutoff omega0 > 0 [rad/s] (e.g. "
            "--road-cutoff 0.1): with independent random-walk tracks (ISO 8608, w = 2) the "
            "road's cross level drifts without bound and the body's warp has no finite "
            "state description; or use road_tracks = 'isotropic' or 'correlated'")
