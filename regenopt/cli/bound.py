"""``regenopt bound``: the H2-optimal active suspension (full-state LMI bound) over weights."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

from ..errors import ParameterError, SolverError
from ..io import save_figure, write_json
from ..lmi import (ObjectiveScales, active_front, active_plant, bound_figure, bound_table,
                   front_record, weight_sweep)
from ..units import to_mph
from ._common import add_model_options, integer, number, print_json, resolve_model_inputs


def add_sweep_options(parser: argparse.ArgumentParser, *, points: int) -> Any:
    """Declare the weight-sweep options of a bound (shared with the active-bound study)."""
    w = parser.add_argument_group("weights of the H2 objective (dimensionless, on "
                                  "(RMS/scale)^2)")
    w.add_argument("--points", type=integer(1), default=points, metavar="N",
                   help=f"points on the bound (default {points})")
    w.add_argument("--handling-ratio", type=number("-", "positive"), nargs=2,
                   default=(3e-3, 5.0), metavar=("LO", "HI"),
                   help="handling/comfort weight ratios swept (log-spaced; default 3e-3 5)")
    w.add_argument("--stroke-weight", type=number("-", "nonnegative"), default=1e-3,
                   help="stroke weight (default 1e-3)")
    w.add_argument("--force-weight", type=number("-", "nonnegative"), default=1e-3,
                   help="actuator force weight (default 1e-3; 0 is singular without a force "
                        "limit)")
    return w


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bound",
        help="H2-optimal active suspension: a convex bound on comfort vs handling",
        description="Full-state H2-optimal feedback of an ideal force actuator between body "
                    "and wheel (LMIs, CLARABEL), swept from comfort- to handling-weighted. "
                    "Per corner, SI units. Every point is rechecked by the core engine; "
                    "an inaccurate solve is an error, never a point of the bound.",
    )
    add_model_options(p)
    for action in p._actions:  # the plant's passive element is a damper, default none
        if action.dest == "damping":
            action.help = ("passive damper in parallel with the actuator [N s/m] (default 0: "
                           "all damping comes from the controller)")
        elif action.dest in ("transducer", "load_resistance"):
            action.help = argparse.SUPPRESS
    w = add_sweep_options(p, points=12)
    w.add_argument("--force-rms-max", type=number("N", "positive"), metavar="N",
                   help="upper limit on the RMS actuator force [N]")
    w.add_argument("--stroke-rms-max", type=number("m", "positive"), metavar="M",
                   help="upper limit on the RMS stroke [m] (e.g. travel / 3)")
    sc = ObjectiveScales()
    w.add_argument("--scales", type=number("SI", "positive"), nargs=4,
                   default=(sc.comfort, sc.handling, sc.stroke, sc.force),
                   metavar=("COMFORT", "HANDLING", "STROKE", "FORCE"),
                   help="RMS scales [m/s^2, -, m, N] (default 1 0.1 0.01 1000)")
    p.add_argument("--skip-inaccurate", action="store_true",
                   help="drop (and list under 'rejected') points whose solve is not accurate "
                        "instead of stopping with an error")
    p.add_argument("--json", action="store_true", help="print the bound's points as one JSON "
                                                       "object")
    p.add_argument("--out", metavar="DIR", help="write bound.json and bound.png into DIR")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if getattr(args, "transducer", None):
        raise ParameterError("bound: the plant's passive element is a viscous damper "
                             "(--damping); --transducer is not supported")
    damping = args.damping if args.damping is not None else 0.0
    inputs = resolve_model_inputs(args, suspension=False)
    plant = active_plant(inputs.vehicle, inputs.road, inputs.speed, damping=damping,
                         weighting=inputs.weighting)
    weights = weight_sweep(args.points, handling_ratio=tuple(args.handling_ratio),
                           stroke=args.stroke_weight, force=args.force_weight)
    scales = ObjectiveScales(comfort=args.scales[0], handling=args.scales[1],
                             stroke=args.scales[2], force=args.scales[3])
    with warnings.catch_warnings():
        if args.skip_inaccurate:
            warnings.simplefilter("ignore", RuntimeWarning)
        solved = active_front(
            plant, weights, scales, force_rms_max=args.force_rms_max,
            stroke_rms_max=args.stroke_rms_max,
            on_inaccurate="warn" if args.skip_inaccurate else "raise",
            progress=lambda k, n, d: print(f"bound: point {k}/{n} {d.status}",
                                           file=sys.stderr))
    designs = [d for d in solved if d.accurate]
    rejected = [{"weights": d.weights.as_dict(), "status": d.status, "solver": d.solver}
                for d in solved if not d.accurate]
    if not designs:
        raise SolverError(solved[0].solver, solved[0].status, "no accurate point on the bound")
    record = front_record(designs, plant)
    record["rejected"] = rejected
    record["vehicle"] = args.vehicle
    record["speed_mph"] = to_mph(inputs.speed)
    if args.out:
        out = Path(args.out)
        write_json(out / "bound.json", record)
        fig = bound_figure(designs, title=f"{args.vehicle}, {inputs.road.label}, "
                                          f"{to_mph(inputs.speed):.0f} mph, c = {damping:g} N s/m")
        save_figure(fig, out / "bound.png")
        print(f"wrote {out / 'bound.json'} and {out / 'bound.png'}", file=sys.stderr)
    if args.json:
        print_json(record)
        return 0
    print(f"H2-optimal active bound, {args.vehicle}, {inputs.road.label}, "
          f"{to_mph(inputs.speed):.1f} mph, q = {float(plant.q):.4e} m^2/s, passive damper "
          f"c = {damping:g} N s/m, per corner")
    print("\n".join(bound_table(designs)))
    for r in rejected:
        print(f"rejected (not accurate, status {r['status']!r}): weights {r['weights']}")
    print("E[u (v2 - v1)] < 0: the actuator absorbs power (u > 0 pushes body up, wheel down)")
    return 0


__all__ = ["register", "run", "add_sweep_options"]
