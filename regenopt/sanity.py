"""Warnings for absurd but valid inputs and results (one place for the rules).

Every command of the CLI passes its results through :func:`warnings_for` and prints each message
as one line, ``regenopt <cmd>: warning: ...``, and lists them under ``warnings`` in its JSON. The
rules flag values that are allowed but almost certainly a mistake (a unit slip such as
``--gd 256`` meant as 256e-6 m^3) or a design far outside the linear model's validity:

============================  ==========================================================
RMS suspension stroke         above :data:`STROKE_RMS_MAX` = 0.1 m
wheel lift-off probability    above :data:`LIFTOFF_PROBABILITY_MAX` = 1 %
vehicle speed                 above :data:`SPEED_MAX` = 70 m/s (252 km/h)
road Gd(n0)                   outside the geometric means of ISO 8608 classes A-H,
                              16e-6 ... 262144e-6 m^3
damping                       above :data:`DAMPING_MAX` = 1e5 N s/m (viscous damper ``c``,
                              transducer parasitic ``c_p``)
============================  ==========================================================

Examples
--------
>>> from regenopt.road import Road
>>> for line in warnings_for({"stroke_rms_m": 0.5}, road=Road.iso8608(256.0), speed=27.0):
...     print(line)
road Gd(n0) = 256 m^3 is outside the ISO 8608 classes A-H (geometric means 1.6e-05 ... 0.262 m^3); did you mean 256e-6 m^3?
RMS suspension stroke 0.5 m is above 0.1 m (check the road roughness and the suspension)
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping

from .road import ISO8608_CLASSES, Road

__all__ = ["warnings_for", "STROKE_RMS_MAX", "LIFTOFF_PROBABILITY_MAX", "SPEED_MAX",
           "DAMPING_MAX", "GD_RANGE"]

#: RMS suspension stroke above which a result is flagged [m].
STROKE_RMS_MAX = 0.1
#: Wheel lift-off probability above which a result is flagged [-].
LIFTOFF_PROBABILITY_MAX = 0.01
#: Vehicle speed above which an input is flagged [m/s].
SPEED_MAX = 70.0
#: Damping coefficient above which an input is flagged [N s/m].
DAMPING_MAX = 1e5
#: Range of ISO 8608 Gd(n0) outside which a road is flagged: the geometric means of classes A
#: and H [m^3].
GD_RANGE = (min(ISO8608_CLASSES.values()), max(ISO8608_CLASSES.values()))


def _flat(indices: Any) -> dict[str, Any]:
    """Flat index name -> value of a Performance, VehiclePerformance or mapping."""
    if indices is None:
        return {}
    if hasattr(indices, "flat"):
        return dict(indices.flat())
    if hasattr(indices, "indices") and callable(indices.indices):
        return dict(indices.indices())
    return dict(indices)


def _number(value: Any) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _where(name: str) -> str:
    prefix, _, _ = name.rpartition(".")
    return f" ({prefix})" if prefix else ""


def _dampings(suspension: Any) -> Iterable[tuple[str, str, float]]:
    """(corner, parameter, value [N s/m]) of every damping coefficient of ``suspension``."""
    if suspension is None:
        return
    plain = _number(suspension) if isinstance(suspension, (int, float)) else None
    if plain is not None:
        yield "", "damping", plain
        return
    if isinstance(suspension, Mapping):
        for corner, element in suspension.items():
            for _, what, value in _dampings(element):
                yield str(corner), what, value
        return
    for attr, what in (("c", "damper c"), ("c_p", "transducer parasitic damping c_p")):
        value = _number(getattr(suspension, attr, None))
        if value is not None:
            yield "", what, value


def warnings_for(indices: Any = None, road: Road | None = None, speed: float | None = None,
                 suspension: Any = None) -> list[str]:
    """Messages for absurd but valid inputs and results (empty when all is plausible).

    Parameters
    ----------
    indices : Performance, VehiclePerformance or mapping, optional
        Results: flat index name -> value (any ``*stroke_rms_m`` and ``*liftoff_probability``
        is checked, per corner on a half car).
    road : Road, optional
        Checked against the ISO 8608 A-H range of Gd(n0) [m^3].
    speed : float, optional
        Vehicle speed [m/s].
    suspension : ViscousDamper, Transducer, float or mapping corner -> element, optional
        Its damping coefficients [N s/m] are checked (a float is a damping coefficient).

    Returns
    -------
    list of str
        One message per finding, without a trailing period: road, speed, damping, then the
        indices in the order of ``indices``.
    """
    out: list[str] = []
    if road is not None:
        gd = road.Gd_n0
        low, high = GD_RANGE
        if not low <= gd <= high:
            hint = ""
            if gd > high and low <= gd * 1e-6 <= high:
                hint = f"; did you mean {gd:g}e-6 m^3?"
            out.append(f"road Gd(n0) = {gd:.4g} m^3 is outside the ISO 8608 classes A-H "
                       f"(geometric means {low:.3g} ... {high:.3g} m^3){hint}")
    v = _number(speed)
    if v is not None and v > SPEED_MAX:
        out.append(f"speed {v:.4g} m/s ({3.6 * v:.4g} km/h) is above {SPEED_MAX:g} m/s")
    for corner, what, value in _dampings(suspension):
        if value > DAMPING_MAX:
            where = f" ({corner})" if corner else ""
            out.append(f"{what} = {value:.4g} N s/m{where} is above {DAMPING_MAX:.0e} N s/m")
    flat = _flat(indices)
    for name, value in flat.items():
        x = _number(value)
        if x is None:
            continue
        base = name.rpartition(".")[2]
        if base == "stroke_rms_m" and x > STROKE_RMS_MAX:
            out.append(f"RMS suspension stroke {x:.4g} m{_where(name)} is above "
                       f"{STROKE_RMS_MAX:g} m (check the road roughness and the suspension)")
        elif base == "liftoff_probability" and x > LIFTOFF_PROBABILITY_MAX:
            out.append(f"wheel lift-off probability {100 * x:.3g} %{_where(name)} is above "
                       f"{100 * LIFTOFF_PROBABILITY_MAX:g} % (the linear tyre model does not "
                       f"hold when the wheel leaves the road)")
    return out
