"""``regenopt evaluate``: every performance index of one design at one operating condition."""

from __future__ import annotations

import argparse
import dataclasses
import warnings

from .. import __version__
from ..h2 import INDEX_UNITS, evaluate
from ..units import to_kmh, to_mph
from ._common import add_model_options, describe_suspension, print_json, resolve_model_inputs

_LABELS = {
    "comfort_weighted_rms_m_s2": "ride comfort: weighted RMS body acceleration",
    "body_accel_rms_m_s2": "unweighted RMS body acceleration",
    "handling_rms": "road handling: RMS dynamic/static tyre load",
    "liftoff_probability": "wheel lift-off probability P(|eta| >= 1)",
    "stroke_rms_m": "RMS suspension stroke",
    "suspension_velocity_rms_m_s": "RMS suspension velocity",
    "power_mechanical_W": "mean power absorbed by the suspension",
    "power_electrical_W": "mean electrical power at the load",
    "power_coil_loss_W": "mean coil (copper) loss",
    "power_parasitic_W": "mean parasitic loss",
    "power_passive_W": "mean power in the passive damper",
    "efficiency": "harvesting efficiency P_e / P_mech",
    "current_rms_A": "RMS coil current",
    "voltage_rms_V": "RMS load voltage",
    "emf_rms_V": "RMS back-EMF",
    "force_rms_N": "RMS damper/transducer force",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="performance indices of one design on one road at one speed",
        description="Exact H2 performance indices (per corner, SI units) of a quarter car "
                    "with a passive damper or an electromagnetic transducer.",
    )
    add_model_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(run=run)


def _result(args: argparse.Namespace) -> tuple[dict, list[str]]:
    inputs = resolve_model_inputs(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        perf = evaluate(inputs.vehicle, inputs.suspension, inputs.road, inputs.speed,
                        weighting=inputs.weighting)
    result = {
        **perf.as_dict(),
        "per": "corner",
        "road": inputs.road.describe(),
        "speed_mph": to_mph(inputs.speed),
        "vehicle": dataclasses.asdict(inputs.vehicle),
        "suspension": describe_suspension(inputs.suspension),
        "units": INDEX_UNITS,
        "regenopt_version": __version__,
    }
    return result, [str(w.message) for w in caught]


def run(args: argparse.Namespace) -> int:
    result, notes = _result(args)
    if args.json:
        if notes:
            result["warnings"] = notes
        print_json(result)
        return 0
    susp = result["suspension"]
    if susp["type"] == "transducer":
        what = (f"transducer {susp['name']}: R_e = {susp['R_e']:g} Ohm, M = {susp['M']:.4g} "
                f"rad/m (lead {1e3 * susp['lead']:.3g} mm), L = {susp['L']:g} H, "
                f"J M^2 = {susp['inertance']:.3g} kg, c_p = {susp['c_p']:g} N s/m")
    else:
        what = f"passive damper c = {susp['c']:g} N s/m"
    v = result["speed_m_s"]
    print(f"vehicle {result['vehicle']['name'] or args.vehicle}; {what}")
    print(f"road: {result['road_label']} (convention {result['road_convention']}), "
          f"q = {result['road_intensity_q']:.4e} m^2/s")
    print(f"speed: {v:.3f} m/s = {to_kmh(v):.1f} km/h = {result['speed_mph']:.1f} mph; "
          f"comfort weighting {result['weighting']}")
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
    for note in notes:
        print(f"warning: {note}")
    return 0


__all__ = ["register", "run"]
