"""``regenopt bound``: the H2-optimal active suspension (full-state LMI bound) over weights."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import warnings
from pathlib import Path
from typing import Any

from ..errors import ParameterError, SolverError
from ..io import save_figure, write_csv, write_json
from ..lmi import (PADE_ERROR_TARGET, RICCATI_SOLVER, ObjectiveScales, active_front,
                   active_plant, add_sweep_options, bound_figure, bound_table, front_record,
                   full_car_weight_sweep, half_car_weight_sweep, harvest_csv, harvest_front,
                   harvest_record, harvest_plant, harvest_state_feedback, harvest_table,
                   max_harvest_power, weight_sweep)
from ..params import FullCar, HalfCar, get_transducer
from ..tracks import TRACK_MODELS
from ..units import to_mph
from ..sanity import warnings_for
from ._common import (Progress, add_model_options, add_quiet_option, corner_values, integer,
                      number, print_json, resolve_model_inputs, warn)


#: RMS converter-voltage limit [V] of the harvest bound with the coil inductance as a state
#: when --voltage-rms-max is not given: a converter on a 48 V bus imposes |v_c| <= 48 V, so
#: its RMS voltage is at most 48 V and every controller of it lies within this bound.
DEFAULT_VOLTAGE_RMS_MAX_V = 48.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bound",
        help="H2-optimal active suspension: a convex bound on comfort vs handling",
        description="Full-state H2-optimal feedback of an ideal force actuator between body "
                    "and wheel (LMIs, CLARABEL), swept from comfort- to handling-weighted. "
                    "Per corner for a quarter car; for a half car an actuator at each axle, "
                    "the wheelbase delay as a Padé approximant (preview states), comfort at "
                    "--comfort-at, handling, stroke and force weights at both axles; for a "
                    "full car the same at the four corners (left/right road tracks of "
                    "--track-model; without force or stroke limits solved by the Riccati "
                    "equation). SI units. Every point is rechecked by the core engine; an "
                    "inaccurate solve is an error, never a point of the bound.",
    )
    add_model_options(p, per_corner=True)
    for action in p._actions:  # the plant's passive element is a damper, default none
        if action.dest == "damping":
            action.help = ("passive damper in parallel with the actuator [N s/m] (default 0: "
                           "all damping comes from the controller); half car: one value for "
                           "both axles or front=C,rear=C; full car: also per corner, "
                           "front_left=C,...")
        elif action.dest == "transducer":
            action.help = ("transducer preset (ref-ballscrew) or TOML file: the controller "
                           "drives its coil current (force M k_t i) or, with L > 0, its "
                           "converter voltage (the current a state), the bound counts its "
                           "coil loss R i^2 and its parasitic damping and inertance "
                           "(quarter car; replaces --damping)")
        elif action.dest == "load_resistance":
            action.help = argparse.SUPPRESS
    w = add_sweep_options(p, points=12)
    w.add_argument("--force-rms-max", type=number("N", "positive"), metavar="N",
                   help="upper limit on the RMS actuator force [N] (half car: at each axle; "
                        "full car: at each corner, solved by the SDP, about a minute a point)")
    w.add_argument("--stroke-rms-max", type=number("m", "positive"), metavar="M",
                   help="upper limit on the RMS stroke [m] (e.g. travel / 3; half car: at each "
                        "axle; full car: at each corner)")
    h = p.add_argument_group("half car and full car")
    h.add_argument("--comfort-at", nargs="+", metavar="LOC",
                   help="where the comfort weight applies: cg and/or body points of the "
                        "vehicle (default: driver if the vehicle has that point, else cg)")
    h.add_argument("--pade-order", type=integer(0), metavar="N",
                   help="order of the Padé approximant of the wheelbase delay (default: the "
                        "smallest even order >= 4 whose error on a passive reference design "
                        f"is <= {PADE_ERROR_TARGET:g}; docs/lmi.md)")
    h.add_argument("--track-model", choices=TRACK_MODELS, metavar="MODEL",
                   help="full car: left/right road tracks, one of "
                        f"{', '.join(TRACK_MODELS)} (default: the vehicle's road_tracks; "
                        "independent needs --road-cutoff)")
    sc = ObjectiveScales()
    w.add_argument("--scales", type=number("SI", "positive"), nargs=4,
                   default=(sc.comfort, sc.handling, sc.stroke, sc.force),
                   metavar=("COMFORT", "HANDLING", "STROKE", "FORCE"),
                   help="RMS scales [m/s^2, -, m, N] (default 1 0.1 0.01 1000)")
    e = p.add_argument_group("harvesting (with --transducer; docs/lmi.md)")
    e.add_argument("--min-power-electrical", type=number("W", "nonnegative"), metavar="W",
                   help="least mean power delivered to the electrical bus, P_bus = "
                        "-(k_e/k_t) E[u (v2 - v1)] - R E[i^2] >= W [W]")
    e.add_argument("--self-powered", action="store_true",
                   help="the self-powered bound: P_bus >= 0 (no net energy from the bus)")
    e.add_argument("--harvest-front", action="store_true",
                   help="sweep W from 0 to the largest attainable bus power at every weight "
                        "(--power-levels); with --out writes harvest_front.csv and its "
                        "sidecar JSON")
    e.add_argument("--power-levels", type=integer(2), default=6, metavar="N",
                   help="bus-power levels of --harvest-front, 0 ... largest (default 6)")
    e.add_argument("--neglect-inductance", action="store_true",
                   help="for a transducer with coil inductance L > 0, compute the L = 0 "
                        "bound (the controller commands the current), which still bounds it "
                        "(docs/lmi.md); default: L is a plant state and the converter "
                        "voltage the input")
    e.add_argument("--voltage-rms-max", type=number("V", "positive"), metavar="V",
                   help="upper limit on the RMS converter voltage at the coil terminals [V]; "
                        "with L as a state (L > 0, no --neglect-inductance) default "
                        f"{DEFAULT_VOLTAGE_RMS_MAX_V:g} V (a converter on a "
                        f"{DEFAULT_VOLTAGE_RMS_MAX_V:g} V bus imposes at most that voltage, "
                        "so at most that RMS); with L = 0 no limit unless given")
    p.add_argument("--skip-inaccurate", action="store_true",
                   help="drop (and list under 'rejected') points whose solve is not accurate "
                        "instead of stopping with an error")
    p.add_argument("--json", action="store_true", help="print the bound's points as one JSON "
                                                       "object")
    p.add_argument("--out", metavar="DIR", help="write bound.json and bound.png into DIR")
    add_quiet_option(p)
    p.set_defaults(run=run, out_kind="folder")


def run(args: argparse.Namespace) -> int:
    harvest_flags = [flag for flag, on in (
        ("--min-power-electrical", args.min_power_electrical is not None),
        ("--self-powered", args.self_powered), ("--harvest-front", args.harvest_front),
        ("--neglect-inductance", args.neglect_inductance),
        ("--voltage-rms-max", args.voltage_rms_max is not None)) if on]
    if getattr(args, "transducer", None):
        return _run_harvest(args)
    if harvest_flags:
        raise ParameterError(f"bound: {harvest_flags[0]} needs --transducer NAME|FILE (the "
                             "harvesting bound counts the transducer's coil loss)")
    inputs = resolve_model_inputs(args, suspension=False)
    full = isinstance(inputs.vehicle, FullCar)
    half = full or isinstance(inputs.vehicle, HalfCar)
    if args.track_model is not None:
        if not full:
            raise ParameterError(f"bound: --track-model is a full-car option (vehicle "
                                 f"{args.vehicle!r} has one road track)")
        inputs = dataclasses.replace(inputs, vehicle=dataclasses.replace(
            inputs.vehicle, road_tracks=args.track_model))
    damping: Any = corner_values(args.damping if args.damping is not None else 0.0,
                                 inputs.vehicle, "--damping")
    if not half or len(set(damping.values())) == 1:
        damping = next(iter(damping.values()))
    notes = warn("bound", None, warnings_for(road=inputs.road, speed=inputs.speed,
                                             suspension=damping))
    c_text = (f"{damping:g} N s/m" if not isinstance(damping, dict) else
              ", ".join(f"{c} {v:g}" for c, v in damping.items()) + " N s/m")
    if not half:
        for flag, value in (("--comfort-at", args.comfort_at), ("--pade-order", args.pade_order)):
            if value is not None:
                raise ParameterError(f"bound: {flag} is a half-car option (and a full-car "
                                     f"one; vehicle {args.vehicle!r} is a quarter car)")
        plant = active_plant(inputs.vehicle, inputs.road, inputs.speed, damping=damping,
                             weighting=inputs.weighting)
        weights: Any = weight_sweep(args.points, handling_ratio=tuple(args.handling_ratio),
                                    stroke=args.stroke_weight, force=args.force_weight)
    else:
        points = inputs.vehicle.point_positions
        comfort_at = args.comfort_at or (["driver"] if "driver" in points else ["cg"])
        allowed = ["cg", *points]
        for loc in comfort_at:
            if loc not in allowed:
                raise ParameterError(f"bound: --comfort-at {loc!r} is not a location of "
                                     f"vehicle {args.vehicle!r}; allowed: {', '.join(allowed)}")
        if args.comfort_at and inputs.weighting is None:
            raise ParameterError("bound: --comfort-at needs a comfort weighting")
        plant = active_plant(inputs.vehicle, inputs.road, inputs.speed, damping=damping,
                             weighting=inputs.weighting,
                             pade_order=args.pade_order)
        sweep = full_car_weight_sweep if full else half_car_weight_sweep
        weights = sweep(args.points, handling_ratio=tuple(args.handling_ratio),
                        stroke=args.stroke_weight, force=args.force_weight,
                        comfort_at=tuple(dict.fromkeys(comfort_at)))
    # the full car's SDP (40 to 70 states, four actuators) takes minutes a point: without
    # limits its optimum is the Riccati solution (about a second); with limits only the SDP
    unlimited = args.force_rms_max is None and args.stroke_rms_max is None
    method = "riccati" if full and unlimited else "auto"
    scales = ObjectiveScales(comfort=args.scales[0], handling=args.scales[1],
                             stroke=args.scales[2], force=args.scales[3])
    reporter = Progress("bound", quiet=args.quiet)
    with warnings.catch_warnings(record=True) as caught:   # one line each, never raw
        warnings.simplefilter("always")
        if args.skip_inaccurate:
            warnings.simplefilter("ignore", RuntimeWarning)
        solved = active_front(
            plant, weights, scales, force_rms_max=args.force_rms_max,
            stroke_rms_max=args.stroke_rms_max, method=method,
            on_inaccurate="warn" if args.skip_inaccurate else "raise",
            progress=lambda k, n, d: reporter(k, n, d.status,
                                              unusual=d.status != "optimal"))
    notes += [m for m in warn("bound", None, [str(w.message) for w in caught])
              if m not in notes]
    designs = [d for d in solved if d.accurate]
    rejected = [{"weights": d.weights.as_dict(), "status": d.status, "solver": d.solver}
                for d in solved if not d.accurate]
    if not designs:
        raise SolverError(solved[0].solver, solved[0].status, "no accurate point on the bound")
    record = _described(front_record(designs, plant), args, inputs, notes)
    record["rejected"] = rejected
    if args.out:
        out = Path(args.out)  # the result set, renamed to --out when the command ends
        write_json(out / "bound.json", record)
        fig = bound_figure(designs, title=f"{args.vehicle}, {inputs.road.label}, "
                                          f"{to_mph(inputs.speed):.0f} mph, c = {c_text}"
                                          + (f", Padé order {record['pade_order']}" if half
                                             else "")
                                          + (f", {record['road_tracks']} tracks" if full
                                             else ""))
        save_figure(fig, out / "bound.png")
        shown = Path(args.out_given)
        print(f"wrote {shown / 'bound.json'} and {shown / 'bound.png'}", file=sys.stderr)
    if args.json:
        print_json(record)
        return 0
    where = "per corner" if not half else (
        f"{'full car, ' + record['road_tracks'] + ' tracks' if full else 'half car'}, "
        f"comfort at {', '.join(loc for loc, _ in weights[0].comfort)}, wheelbase delay "
        f"{record['wheelbase_delay_s']:.4f} s as a Padé approximant of order "
        f"{record['pade_order']} (preview)")
    print(f"H2-optimal active bound, {args.vehicle}, {inputs.road.label}, "
          f"{to_mph(inputs.speed):.1f} mph, q = {float(plant.q):.4e} m^2/s, passive damper "
          f"c = {c_text}, {where}")
    print("\n".join(bound_table(designs)))
    for r in rejected:
        print(f"rejected (not accurate, status {r['status']!r}): weights {r['weights']}")
    print("E[u (v2 - v1)] < 0: the actuator absorbs power (u > 0 pushes body up, wheel down)")
    methods = sorted({d.method for d in designs})
    if full:
        print("solved by " + " and ".join(
            f"{m} ({RICCATI_SOLVER if m == 'riccati' else designs[0].solver})"
            for m in methods) + " (JSON: method of each point)")
    if half:
        err = record["pade_error"]
        print(f"Padé error (order {record['pade_order']}) on a passive reference design "
              f"(dampers sqrt(k2 m_b)): {err['max_rel_error']:.1e} relative "
              f"({err['worst']}); docs/lmi.md")
        exact = [d for d in designs if d.objective_exact_preview is not None]
        if exact:
            gap = max(abs(d.objective - d.objective_exact_preview) / d.objective_exact_preview
                      for d in exact)
            print(f"bound objective vs the exact optimum with the delay (no Padé, "
                  f"objective_exact_preview): at most {100 * gap:.2f} % apart")
        worst = max(abs(d.objective_exact_delay - d.objective) / d.objective for d in designs)
        print(f"the same controllers with the exact delay (a preview controller that measures "
              f"the front road): objective up to {100 * worst:.2f} % above the bound's "
              "(JSON: exact_delay)")
    return 0


def _described(record: dict[str, Any], args: argparse.Namespace, inputs: Any,
               notes: list[str]) -> dict[str, Any]:
    """The record with the vehicle, the speed in mph and the plausibility warnings."""
    record["vehicle"] = args.vehicle
    record["speed_mph"] = to_mph(inputs.speed)
    if notes:
        record["warnings"] = notes
    return record


def _run_harvest(args: argparse.Namespace) -> int:
    """``regenopt bound --transducer``: the harvesting bound (quarter car)."""
    exclusive = [flag for flag, on in (
        ("--min-power-electrical", args.min_power_electrical is not None),
        ("--self-powered", args.self_powered), ("--harvest-front", args.harvest_front)) if on]
    if len(exclusive) > 1:
        raise ParameterError(f"bound: {exclusive[0]} and {exclusive[1]} exclude each other")
    for flag, value in (("--damping", args.damping), ("--load-resistance",
                                                      args.load_resistance),
                        ("--comfort-at", args.comfort_at), ("--pade-order", args.pade_order),
                        ("--track-model", args.track_model)):
        if value is not None:
            raise ParameterError(f"bound: {flag} does not apply with --transducer (its c_p "
                                 "and c_0 are the plant's damping; the controller replaces "
                                 "the load; quarter car only)")
    if args.skip_inaccurate:
        raise ParameterError("bound: --skip-inaccurate does not apply with --transducer (every "
                             "harvest point is exact or an error)")
    inputs = resolve_model_inputs(args, suspension=False)
    if isinstance(inputs.vehicle, (HalfCar, FullCar)):
        raise ParameterError(f"bound: --transducer is for a quarter car; vehicle "
                             f"{args.vehicle!r} is a "
                             f"{'full' if isinstance(inputs.vehicle, FullCar) else 'half'} car")
    transducer = get_transducer(args.transducer)
    plant = harvest_plant(inputs.vehicle, transducer, inputs.road, inputs.speed,
                          weighting=inputs.weighting,
                          neglect_inductance=args.neglect_inductance)
    inductance = float(plant.metadata["harvest"]["inductance_H"])
    voltage = args.voltage_rms_max
    if voltage is None and inductance > 0:
        voltage = DEFAULT_VOLTAGE_RMS_MAX_V
    notes = warn("bound", None, warnings_for(road=inputs.road, speed=inputs.speed))
    weights = weight_sweep(args.points, handling_ratio=tuple(args.handling_ratio),
                           stroke=args.stroke_weight, force=args.force_weight)
    scales = ObjectiveScales(comfort=args.scales[0], handling=args.scales[1],
                             stroke=args.scales[2], force=args.scales[3])
    limits = {"force_rms_max": args.force_rms_max, "stroke_rms_max": args.stroke_rms_max,
              "voltage_rms_max": voltage}
    reporter = Progress("bound", quiet=args.quiet)
    largest = max_harvest_power(plant, **limits, weights=weights[0], scales=scales)
    minimum = 0.0 if args.self_powered else args.min_power_electrical
    if minimum is not None and minimum > largest.power_electrical_W:
        raise ParameterError(
            f"bound: --min-power-electrical {minimum:g} W is above the largest bus power any "
            f"controller of transducer {transducer.name!r} attains here, "
            f"{largest.power_electrical_W:.6g} W")
    if args.harvest_front:
        designs = list(harvest_front(plant, weights, scales, levels=args.power_levels,
                                     progress=lambda k, n, d: reporter(k, n, d.method),
                                     **limits))
    else:
        designs = []
        for k, w in enumerate(weights):
            designs.append(harvest_state_feedback(plant, w, scales, min_power_W=minimum,
                                                  largest=largest, **limits))
            reporter(k + 1, len(weights), designs[-1].method)
    record = _described(harvest_record(designs, plant, largest), args, inputs, notes)
    record["inductance_H"] = inductance
    record["voltage_rms_max_V"] = voltage
    if args.out:
        out = Path(args.out)
        written = [write_json(out / "bound.json", record)]
        if args.harvest_front:
            header, rows = harvest_csv(designs)
            written.append(write_csv(out / "harvest_front.csv", header, rows,
                                     provenance={k: v for k, v in record.items()
                                                 if k != "points"}))
        print("wrote " + ", ".join(str(Path(args.out_given) / Path(f).name) for f in written),
              file=sys.stderr)
    if args.json:
        print_json(record)
        return 0
    what = ("harvest front" if args.harvest_front else "self-powered bound"
            if args.self_powered else f"bound with P_bus >= {minimum:g} W"
            if minimum is not None else "bound (bus power reported)")
    coil = (f" (L = {1e3 * inductance:g} mH as a state)" if inductance > 0 else
            " (L neglected)" if transducer.L > 0 else "")
    print(f"Harvesting {what}, {args.vehicle}, transducer {transducer.name!r}{coil}, "
          f"{inputs.road.label}, {to_mph(inputs.speed):.1f} mph, q = {float(plant.q):.4e} "
          f"m^2/s; road power k1 q/2 = {record['karnopp_power_W']:.2f} W, largest bus power "
          f"{largest.power_electrical_W:.2f} W")
    print("\n".join(harvest_table(designs)))
    if voltage is not None:
        volts = [d.indices["voltage_rms_V"] for d in designs]
        print(f"RMS converter voltage <= {voltage:g} V: {min(volts):.2f} ... {max(volts):.2f} V "
              f"along these points ({largest.indices['voltage_rms_V']:.2f} V at the largest "
              "bus power)")
    print("P_bus > 0: delivered to the bus; < 0: drawn from it (an active suspension)")
    return 0


__all__ = ["register", "run", "add_sweep_options"]
