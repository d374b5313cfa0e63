"""``regenopt evaluate``: every performance index of one design at one operating condition.

A quarter car gives the per-corner indices; a half car (``--vehicle zuo2013-half-car`` or a
file with ``model = "half-car"``) gives the vehicle indices (totals, heave and pitch at the CG,
worst-corner handling), the per-corner indices of the front and the rear corner, and the
indices at the named body points. Labels and units come from the index registry
(:mod:`regenopt.indices`).
"""

from __future__ import annotations

import argparse
import dataclasses
import warnings
from typing import Any

from .. import __version__
from ..h2 import evaluate
from ..indices import INDEX_UNITS, specs, unit_of
from ..params import FullCar, HalfCar
from ..sanity import warnings_for
from ..units import to_kmh, to_mph
from ._common import (add_model_options, add_quiet_option, describe_suspension, print_json,
                      resolve_model_inputs, vehicle_corners, warn)

#: Corner index -> label, in report order (from the registry; ``regenopt resistance`` uses it).
_LABELS: dict[str, str] = {s.name: s.label for s in specs("corner")}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="performance indices of one design on one road at one speed",
        description="Exact H2 performance indices (SI units) of a quarter car (per corner) or "
                    "a half car (vehicle, per corner and at body points) with passive dampers "
                    "or electromagnetic transducers. For a half car, --damping, --transducer "
                    "and --load-resistance take one value for both axles or front=...,rear=...",
    )
    add_model_options(p, per_corner=True)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    add_quiet_option(p)
    p.set_defaults(run=run)


def _describe_vehicle(vehicle: Any) -> dict[str, Any]:
    """The vehicle's parameters for the JSON (the quarter car's as they always were)."""
    if isinstance(vehicle, FullCar):
        out = {"model": "full-car", "name": vehicle.name}
        out.update({k: getattr(vehicle, k) for k in (
            "m_body", "I_pitch", "I_roll", "a", "b", "track_front", "track_rear",
            "k_arb_front", "k_arb_rear", "road_tracks")})
        out.update({c: dataclasses.asdict(vehicle.corner(c)) for c in vehicle.corner_names})
        out["points"] = {k: list(v) for k, v in vehicle.point_positions.items()}
        return out
    if not isinstance(vehicle, HalfCar):
        return dataclasses.asdict(vehicle)
    return {
        "model": "half-car",
        "name": vehicle.name,
        "m_body": vehicle.m_body,
        "I_pitch": vehicle.I_pitch,
        "a": vehicle.a,
        "b": vehicle.b,
        "front": dataclasses.asdict(vehicle.front),
        "rear": dataclasses.asdict(vehicle.rear),
        "points": vehicle.point_positions,
    }


def _result(args: argparse.Namespace) -> tuple[dict, list[str]]:
    inputs = resolve_model_inputs(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        perf = evaluate(inputs.vehicle, inputs.suspension, inputs.road, inputs.speed,
                        weighting=inputs.weighting)
    notes = [str(w.message) for w in caught]
    notes += warnings_for(perf, road=inputs.road, speed=inputs.speed,
                          suspension=inputs.suspension)
    if not isinstance(inputs.vehicle, (HalfCar, FullCar)):
        result = {
            **perf.as_dict(),
            "per": "corner",
            "road": inputs.road.describe(),
            "road_cutoff_rad_s": inputs.road.cutoff,
            "speed_mph": to_mph(inputs.speed),
            "vehicle": dataclasses.asdict(inputs.vehicle),
            "suspension": describe_suspension(inputs.suspension),
            "units": INDEX_UNITS,
            "regenopt_version": __version__,
        }
        return result, notes
    suspension = inputs.suspension
    if not isinstance(suspension, dict):
        suspension = {c: suspension for c in vehicle_corners(inputs.vehicle)}
    result = {
        **perf.as_dict(),
        "per": "full-car" if isinstance(inputs.vehicle, FullCar) else "half-car",
        "road": inputs.road.describe(),
        "road_cutoff_rad_s": inputs.road.cutoff,
        "speed_mph": to_mph(inputs.speed),
        "wheelbase_delay_s": inputs.vehicle.wheelbase / inputs.speed,
        "vehicle": _describe_vehicle(inputs.vehicle),
        "suspension": describe_suspension(suspension),
        "units": {name: unit_of(name) for name in perf.flat()},
        "regenopt_version": __version__,
    }
    return result, notes


def _describe_element(susp: dict[str, Any]) -> str:
    if susp["type"] == "transducer":
        return (f"transducer {susp['name']}: R_e = {susp['R_e']:g} Ohm, M = {susp['M']:.4g} "
                f"rad/m (lead {1e3 * susp['lead']:.3g} mm), L = {susp['L']:g} H, "
                f"J M^2 = {susp['inertance']:.3g} kg, c_p = {susp['c_p']:g} N s/m")
    return f"passive damper c = {susp['c']:g} N s/m"


def _print_condition(result: dict[str, Any]) -> None:
    v = result["speed_m_s"]
    print(f"road: {result['road_label']} (convention {result['road_convention']}), "
          f"q = {result['road_intensity_q']:.4e} m^2/s, low-frequency cutoff omega0 = "
          f"{result['road_cutoff_rad_s']:g} rad/s")
    print(f"speed: {v:.3f} m/s = {to_kmh(v):.1f} km/h = {result['speed_mph']:.1f} mph; "
          f"comfort weighting {result['weighting']}")


def _print_quarter_car(result: dict[str, Any], args: argparse.Namespace) -> None:
    print(f"vehicle {result['vehicle']['name'] or args.vehicle}; "
          f"{_describe_element(result['suspension'])}")
    _print_condition(result)
    print()
    width = max(len(s) for s in _LABELS.values())
    print(f"{'index (per corner)':<{width}}  {'value':>12}  unit")
    for key, label in _LABELS.items():
        value = result[key]
        if value is None:
            continue
        print(f"{label:<{width}}  {value:>12.5g}  {INDEX_UNITS[key]}")
    print()
    print(f"four-wheel mean power absorbed: {4 * result['power_mechanical_W']:.4g} W")
    if isinstance(result.get("power_electrical_W"), float):
        print(f"four-wheel mean electrical power: {4 * result['power_electrical_W']:.4g} W")


def _cell(value: float | None) -> str:
    return f"{value:>12.5g}" if value is not None else f"{'-':>12}"


def _print_vehicle(result: dict[str, Any], args: argparse.Namespace) -> None:
    """The table of a multi-corner vehicle (half car, full car)."""
    car = result["vehicle"]
    corners = tuple(result["corners"])
    full = len(corners) == 4
    if full:
        print(f"vehicle {car['name'] or args.vehicle} (full car: m_body = {car['m_body']:g} kg, "
              f"I_pitch = {car['I_pitch']:g} kg m^2, I_roll = {car['I_roll']:g} kg m^2, "
              f"a = {car['a']:g} m, b = {car['b']:g} m, tracks {car['track_front']:g}/"
              f"{car['track_rear']:g} m)")
        print(f"road tracks: {car['road_tracks']} (left/right model, regenopt.tracks)")
    else:
        print(f"vehicle {car['name'] or args.vehicle} (half car: m_body = {car['m_body']:g} "
              f"kg, I_pitch = {car['I_pitch']:g} kg m^2, a = {car['a']:g} m, "
              f"b = {car['b']:g} m)")
    described = {c: _describe_element(result["suspension"][c]) for c in corners}
    if len(set(described.values())) == 1:
        print(f"suspension (every corner): {described[corners[0]]}")
    else:
        for c in corners:
            print(f"suspension {c}: {described[c]}")
    _print_condition(result)
    print(f"wheelbase delay: tau = (a + b)/V = {result['wheelbase_delay_s']:.4g} s")
    print()
    vehicle_specs = [s for s in specs("vehicle") if result.get(s.name) is not None]
    corner_specs = [s for s in specs("corner")
                    if any(result["corners"][c][s.name] is not None for c in corners)]
    point_specs = [s for s in specs("point")
                   if any(v[s.name] is not None for v in result["points"].values())]
    labels = ([s.label for s in vehicle_specs] + [s.label for s in corner_specs]
              + [s.label for s in point_specs])
    width = max(len(s) for s in labels)
    print(f"{'index (full car)' if full else 'index (half car)':<{width}}  {'value':>12}  unit")
    for s in vehicle_specs:
        print(f"{s.label:<{width}}  {result[s.name]:>12.5g}  {s.unit}")
    print()
    header = "  ".join(f"{c:>12}" for c in corners)
    print(f"{'index (per corner)':<{width}}  {header}  unit")
    for s in corner_specs:
        cells = "  ".join(_cell(result["corners"][c][s.name]) for c in corners)
        print(f"{s.label:<{width}}  {cells}  {s.unit}")
    for point, values in result["points"].items():
        x = car["points"][point]
        y = None
        if full:
            x, y = x
        where = f"{abs(x):g} m {'ahead of' if x >= 0 else 'behind'} the CG"
        if y is not None:
            where += f", {abs(y):g} m {'left' if y >= 0 else 'right'} of the centre line"
        print()
        print(f"{f'at the point {point} ({where})':<{width}}  {'value':>12}  unit")
        for s in point_specs:
            print(f"{s.label:<{width}}  {_cell(values[s.name])}  {s.unit}")
    if full:
        return
    print()
    print(f"four-wheel mean power absorbed: {2 * result['power_mechanical_W']:.4g} W")
    if isinstance(result.get("power_electrical_W"), float):
        print(f"four-wheel mean electrical power: {2 * result['power_electrical_W']:.4g} W")


def run(args: argparse.Namespace) -> int:
    result, notes = _result(args)
    warn("evaluate", result, notes)
    if args.json:
        print_json(result)
        return 0
    if result["per"] == "corner":
        _print_quarter_car(result, args)
    else:
        _print_vehicle(result, args)
    return 0


__all__ = ["register", "run"]
