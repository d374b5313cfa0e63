"""``regenopt simulate``: time-domain simulation of one design, beside its H2 prediction."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import sys
import time

from .. import __version__
from ..errors import ParameterError
from ..h2 import evaluate
from ..indices import unit_of
from ..io import json_ready, provenance, sidecar_path
from ..model import build_model
from ..profile import synthesize_profile
from ..simulate import delay_steps, format_log, simulate_road, simulate_white, write_log
from ..sanity import warnings_for
from ..units import to_mph
from ._common import (Progress, add_model_options, add_quiet_option, describe_suspension,
                      integer, number, print_json, resolve_model_inputs, warn)

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate one design in time and compare the time averages with the H2 indices",
        description="Exact-discretisation time-domain simulation of the vehicle (the same "
                    "model as 'evaluate': quarter car, or half car with the rear wheel on the "
                    "front wheel's road (a+b)/V later), driven by a synthesised road profile "
                    "(default) or by white road velocity. Prints every index as a time average "
                    "with a 95 % batch-means confidence interval beside the H2 prediction.",
    )
    add_model_options(p, per_corner=True)
    s = p.add_argument_group("simulation")
    s.add_argument("--duration", type=number("s", "positive"), default=600.0, metavar="SECONDS",
                   help="simulated time [s] (default 600)")
    s.add_argument("--fs", type=number("Hz", "positive"), default=1000.0, metavar="HZ",
                   help="sampling frequency [Hz] (default 1000); a profile is synthesised at "
                        "spacing V/fs")
    s.add_argument("--seed", type=integer(0), default=1, metavar="N",
                   help="seed of the random generator (default 1)")
    s.add_argument("--input", choices=("profile", "white"), default="profile",
                   help="road input: a synthesised profile driven at constant speed "
                        "(first-order hold on displacement; the rear wheel of a half car on the "
                        "same profile a+b behind) or white road velocity (exact Van Loan "
                        "covariance; on a half car the delay (a+b)/V must be a whole number of "
                        "steps 1/fs); default profile")
    s.add_argument("--batches", type=integer(2), default=20, metavar="B",
                   help="batches of the confidence intervals (default 20)")
    s.add_argument("--out", metavar="LOG.csv",
                   help="write the log (time_s, stroke_m, ...; per corner front.stroke_m, "
                        "rear.stroke_m, ... on a half car) to this plain CSV file and its "
                        "provenance (seed, road, vehicle, design) to the sidecar LOG.json "
                        "beside it; '-' writes the CSV to stdout and the table, with the "
                        "provenance as one 'provenance: {...}' line, to stderr (no sidecar)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    add_quiet_option(p)
    p.set_defaults(run=run, out_kind="file-or-stdout")


#: Fewest steps a simulation may have (the profile synthesis needs 16 samples).
_MIN_STEPS = 16
#: Most steps a simulation may have (13 states x 8 bytes x 2e8 steps ~ 21 GB would not fit).
_MAX_STEPS = 10**8


def run(args: argparse.Namespace) -> int:
    inputs = resolve_model_inputs(args)
    system = build_model(inputs.vehicle, inputs.suspension, inputs.road, inputs.speed,
                         weighting=inputs.weighting)
    perf = evaluate(inputs.vehicle, inputs.suspension, inputs.road, inputs.speed,
                    weighting=inputs.weighting)
    notes = warnings_for(perf, road=inputs.road, speed=inputs.speed,
                         suspension=inputs.suspension)
    started = time.perf_counter()
    n = int(round(args.duration * args.fs))
    # checked before any work or progress output, naming the options
    if n < _MIN_STEPS:
        raise ParameterError(f"--duration x --fs gives {n} steps; at least {_MIN_STEPS} are "
                             f"needed (got --duration {args.duration:g} s, --fs {args.fs:g} Hz)")
    if n > _MAX_STEPS:
        raise ParameterError(f"--duration x --fs gives {n:.3g} steps; at most {_MAX_STEPS:.0e} "
                             f"fit in memory here (got --duration {args.duration:g} s, "
                             f"--fs {args.fs:g} Hz)")
    if args.out and args.out != "-":
        try:
            sidecar_path(args.out)
        except ValueError as exc:
            raise ParameterError(f"--out: {exc}") from None
    if args.batches > n // 8:
        raise ParameterError(f"--batches must be <= {n // 8} (8 steps per batch at least) for "
                             f"{n} steps; got {args.batches}")
    multi_corner = len(system.structure.topology.corners) > 1
    wheelbase = inputs.speed * max(float(d) for d in system.noise.delays)
    if args.input == "white" and system.noise.delayed:
        try:
            delay_steps(system, args.fs)
        except ParameterError as exc:
            raise ParameterError(f"--input white --fs {args.fs:g}: {exc}") from None
    if args.input == "profile" and not n * inputs.speed / args.fs > wheelbase:
        raise ParameterError(f"--duration x speed gives a profile of {n * inputs.speed / args.fs:g}"
                             f" m, not longer than the wheelbase {wheelbase:g} m; give a longer "
                             "--duration")
    warn("simulate", None, notes)
    Progress("simulate", quiet=args.quiet).say(f"simulating {n} steps ({args.input} input) ...")
    if args.input == "white":
        sim = simulate_white(system, duration=args.duration, fs=args.fs, seed=args.seed)
        profile_info = None
    else:
        spacing = inputs.speed / args.fs
        profile = synthesize_profile(inputs.road, length=n * spacing, spacing=spacing,
                                     seed=args.seed, speed=inputs.speed)
        sim = simulate_road(system, profile)
        profile_info = profile.describe()
    elapsed = time.perf_counter() - started
    ci = sim.confidence(n_batches=args.batches)
    predicted = perf.flat() if multi_corner else perf.indices()
    record = provenance(
        command="simulate",
        input=args.input,
        seed=args.seed,
        duration_s=sim.duration,
        fs_Hz=args.fs,
        road=inputs.road.describe(),
        road_convention=inputs.road.convention,
        road_intensity_q=float(system.q),
        speed_m_s=inputs.speed,
        weighting=inputs.weighting,
        vehicle=dataclasses.asdict(inputs.vehicle),
        suspension=describe_suspension(inputs.suspension),
        profile=profile_info,
    )
    if multi_corner:  # the wheelbase delay of each noise channel (not in quarter-car files)
        record["input_delays_s"] = {c: float(d) for c, d in
                                    zip(system.noise.channels, system.noise.delays)}
        if args.input == "white":
            record["input_delay_steps"] = dict(zip(system.noise.channels,
                                                   delay_steps(system, args.fs)))
    rows = {}
    for key, (value, half) in ci.items():
        rows[key] = {"time_average": value, "ci95_half_width": half, "h2": predicted.get(key),
                     "unit": unit_of(key)}
    out_stream = sys.stdout
    if args.out == "-":
        sys.stdout.write(format_log(sim))  # plain CSV: the provenance goes to stderr
        out_stream = sys.stderr
    elif args.out:
        write_log(sim, args.out_dir, provenance=record)  # renamed to --out at the end
    if args.json:
        result = {**record, "indices": rows, "elapsed_s": elapsed, "log": args.out,
                  "log_provenance": (str(sidecar_path(args.out))
                                     if args.out and args.out != "-" else None),
                  "regenopt_version": __version__}
        if notes:
            result["warnings"] = notes
        if args.out == "-":
            with contextlib.redirect_stdout(sys.stderr):
                print_json(result)
        else:
            print_json(result)
        return 0
    p = lambda *a: print(*a, file=out_stream)  # noqa: E731
    if args.out == "-":
        p(f"provenance: {json.dumps(json_ready(record))}")
    p(f"road: {inputs.road.label} (convention {inputs.road.convention}), "
      f"q = {float(system.q):.4e} m^2/s; speed {inputs.speed:.3f} m/s "
      f"({to_mph(inputs.speed):.1f} mph)")
    p(f"{args.input} input, {sim.n_samples} samples at {args.fs:g} Hz "
      f"({sim.duration:g} s), seed {args.seed}; simulated in {elapsed:.2f} s")
    if args.input == "profile":
        p(f"profile spacing {profile_info['spacing_m']:.4g} m: content up to "
          f"{0.5 * args.fs:g} Hz; one period of the profile is driven, so the averages "
          "differ from H2 by the band limit, not by chance (intervals are conservative)")
        if multi_corner:
            p(f"the rear wheel drives the same profile {wheelbase:g} m (a + b) behind the "
              f"front, i.e. {wheelbase / inputs.speed:.4g} s later")
    elif multi_corner:
        p(f"rear input = front input delayed by {wheelbase / inputs.speed:.4g} s = "
          f"{delay_steps(system, args.fs)[-1]} steps, exactly")
    p()
    width = 40 if multi_corner else 30
    head = "index" if multi_corner else "index (per corner)"
    p(f"{head:<{width}} {'time average':>13} {'± 95% CI':>11} {'H2':>13}  unit")
    for key, row in rows.items():
        h2 = row["h2"]
        p(f"{key:<{width}} {row['time_average']:>13.6g} {row['ci95_half_width']:>11.3g} "
          f"{h2 if h2 is not None else float('nan'):>13.6g}  {row['unit']}")
    if args.out and args.out != "-":
        p(f"\nlog written to {args.out}, provenance to {sidecar_path(args.out)}")
    return 0
