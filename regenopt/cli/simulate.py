"""``regenopt simulate``: time-domain simulation of one design, beside its H2 prediction."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import sys
import time
import warnings
from typing import Any

from .. import __version__
from ..errors import ModelError, ParameterError
from ..h2 import evaluate
from ..indices import unit_of
from ..io import json_ready, provenance, sidecar_path
from ..model import build_model
from ..profile import synthesize_profile, synthesize_tracks
from ..control_laws import DEFAULT_LEVELS, LAWS, LoadRange, StateFeedback
from ..lmi import ActiveWeights, active_plant, h2_state_feedback, harvest_plant
from ..params import QuarterCar, get_transducer
from ..simulate import (COMPILED_RECURSION, delay_steps, format_log, simulate_controlled,
                        simulate_road, simulate_white, write_log)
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
                    "front wheel's road (a+b)/V later, or full car on a left and a right track "
                    "of its road_tracks coherence model), driven by a synthesised road profile "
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
    c = p.add_argument_group(
        "control (a modulated load: --transducer on a quarter car)",
        "The load R_e(t) follows a control law within --load-range, held over each step "
        "1/fs on --load-levels loads equally spaced in damping; the law's force is clipped "
        "to what the load can realise (never active: R_e >= 0). The indices are compared "
        "with the passive load of the same mean R_e (H2).")
    c.add_argument("--control", choices=tuple(LAWS),
                   help="control law of the load: skyhook (f = -c_sky v_body), groundhook "
                        "(f = +c_ground v_wheel), lqr (f = K x, the clipped H2-optimal force), "
                        "harvest (f = K x, the clipped gain of the harvest bound at "
                        "--min-power-electrical, default 0: self-powered, "
                        "regenopt.lmi.harvest_optimal_gain with --control-weights, the coil "
                        "inductance neglected in the synthesis)")
    c.add_argument("--control-gain", metavar="N_s_per_m|GAIN.json",
                   help=f"skyhook: c_sky [N s/m] (default {_DEFAULT_GAINS['skyhook']:g}); "
                        f"groundhook: c_ground [N s/m] (default "
                        f"{_DEFAULT_GAINS['groundhook']:g}); lqr: a JSON file "
                        '{"states": [...], "gain": [...]} [N per state unit] over the model\'s '
                        "states (default: regenopt.lmi.h2_state_feedback with "
                        "--control-weights, the transducer's c_p + c_0 in parallel)")
    c.add_argument("--control-weights", type=number("-", "nonnegative"), nargs=4,
                   metavar=("COMFORT", "HANDLING", "STROKE", "FORCE"),
                   help="lqr without a gain file, or harvest: weights [-] of the synthesis "
                        "(scales "
                        "1 m/s^2, 0.1, 0.01 m, 1000 N; default 1 1 1 1)")
    c.add_argument("--min-power-electrical", type=number("W", "nonnegative"), metavar="W",
                   help="harvest: least mean bus power of the bound whose gain the law uses "
                        "[W] (default 0, the self-powered bound; as in regenopt bound)")
    c.add_argument("--load-range", type=number("Ohm", "nonnegative"), nargs=2,
                   metavar=("RMIN", "RMAX"),
                   help="loads the converter can hold, R_min <= R_e(t) <= R_max [Ohm] "
                        "(required with --control; --load-resistance is then the nominal "
                        "load whose covariance starts the run, default the load of mid-range "
                        "damping)")
    c.add_argument("--load-levels", type=integer(2), default=DEFAULT_LEVELS, metavar="N",
                   help=f"loads of the range (converter resolution; default {DEFAULT_LEVELS})")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    add_quiet_option(p)
    p.set_defaults(run=run, out_kind="file-or-stdout")


#: Default gains of the heuristic laws [N s/m] (the reference case of docs/controlled.md).
_DEFAULT_GAINS = {"skyhook": 3000.0, "groundhook": 2000.0}


def _control_setup(args: argparse.Namespace) -> Any:
    """Check the control options; set the nominal load. Returns the load range or None."""
    given = [flag for flag, value in (("--control-gain", args.control_gain),
                                      ("--control-weights", args.control_weights),
                                      ("--min-power-electrical", args.min_power_electrical),
                                      ("--load-range", args.load_range)) if value is not None]
    if args.control is None:
        if given:
            raise ParameterError(f"{given[0]} needs --control (skyhook, groundhook, lqr or "
                                 "harvest)")
        return None
    if not args.transducer:
        raise ParameterError(f"--control {args.control} needs --transducer (the load of a "
                             "transducer is modulated)")
    if args.load_range is None:
        raise ParameterError(f"--control {args.control} needs --load-range RMIN RMAX [Ohm]")
    if args.control_weights is not None and (args.control not in ("lqr", "harvest")
                                             or args.control_gain):
        raise ParameterError("--control-weights is for --control lqr without --control-gain "
                             "or --control harvest")
    if args.min_power_electrical is not None and args.control != "harvest":
        raise ParameterError(f"--min-power-electrical is for --control harvest (the power "
                             f"level of the bound's gain); --control {args.control} has none")
    if args.control == "harvest" and args.control_gain is not None:
        raise ParameterError("--control-gain is not for --control harvest (its gain is the "
                             "harvest bound's; give --control-weights, or --control lqr with "
                             "a gain file)")
    r_min, r_max = args.load_range
    if not r_max >= r_min:
        raise ParameterError(f"--load-range: RMAX must be >= RMIN [Ohm]; got {r_min:g} "
                             f"{r_max:g}")
    load_range = LoadRange(R_min=r_min, R_max=r_max, levels=args.load_levels)
    if args.load_resistance is None and isinstance(args.transducer, str):
        t = get_transducer(args.transducer)
        gain = t.M ** 2 * t.k_e * t.k_t
        middle = 0.5 * (gain / (t.R + r_max) + gain / (t.R + r_min))
        args.load_resistance = gain / middle - t.R
    return load_range


def _control_law(args: argparse.Namespace, inputs: Any) -> Any:
    """The law of --control / --control-gain / --control-weights."""
    law_type = LAWS[args.control]
    if args.control in _DEFAULT_GAINS:
        if args.control_gain is None:
            value = _DEFAULT_GAINS[args.control]
        else:
            try:
                value = number("N s/m", "positive")(args.control_gain)
            except argparse.ArgumentTypeError as exc:
                raise ParameterError(f"--control-gain: {exc}") from None
        return (law_type(c_sky=value) if args.control == "skyhook"
                else law_type(c_ground=value))
    if args.control_gain is not None:
        try:
            with open(args.control_gain, encoding="utf-8") as handle:
                data = json.load(handle)
            states, gain = data["states"], data["gain"]
        except OSError as exc:
            raise ParameterError(f"--control-gain {args.control_gain}: lqr takes a JSON file "
                                 f"of the gain; cannot read it ({exc.strerror})") from None
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"--control-gain {args.control_gain}: expected a JSON object "
                                 f'{{"states": [...], "gain": [...]}}; {exc}') from None
        return StateFeedback(gain=gain, states=states, source={"file": args.control_gain})
    w = args.control_weights or (1.0, 1.0, 1.0, 1.0)
    weights = ActiveWeights(comfort=w[0], handling=w[1], stroke=w[2], force=w[3])
    t = inputs.suspension
    if args.control == "harvest":
        plant = harvest_plant(inputs.vehicle, t, inputs.road, inputs.speed,
                              weighting=inputs.weighting, neglect_inductance=True)
        level = args.min_power_electrical or 0.0
        try:
            return StateFeedback.from_harvest(plant, weights, min_power_W=level)
        except ParameterError as exc:  # a power above the largest: name the flag
            raise ParameterError(f"--min-power-electrical {level:g} W: {exc}") from None
    plant = active_plant(inputs.vehicle, inputs.road, inputs.speed, damping=t.c_p + t.c_0,
                         weighting=inputs.weighting)
    design = h2_state_feedback(plant, weights)
    return StateFeedback.from_design(design, source={
        "synthesis": "regenopt.lmi.h2_state_feedback", "weights": weights.as_dict(),
        "parallel_damping_N_s_m": t.c_p + t.c_0, "status": design.status})


#: Fewest steps a simulation may have (the profile synthesis needs 16 samples).
_MIN_STEPS = 16
#: Most steps a simulation may have (13 states x 8 bytes x 2e8 steps ~ 21 GB would not fit).
_MAX_STEPS = 10**8


def run(args: argparse.Namespace) -> int:
    load_range = _control_setup(args)
    inputs = resolve_model_inputs(args)
    if load_range is not None and not isinstance(inputs.vehicle, QuarterCar):
        raise ParameterError(f"--control {args.control} needs a quarter car; --vehicle "
                             f"{args.vehicle!r} is a {type(inputs.vehicle).__name__}")
    with warnings.catch_warnings(record=True) as caught:   # one line each, never raw
        warnings.simplefilter("always")
        system = build_model(inputs.vehicle, inputs.suspension, inputs.road, inputs.speed,
                             weighting=inputs.weighting)
        law = _control_law(args, inputs) if load_range is not None else None
        perf = evaluate(inputs.vehicle, inputs.suspension, inputs.road, inputs.speed,
                        weighting=inputs.weighting)
    notes = [str(w.message) for w in caught]
    notes += warnings_for(perf, road=inputs.road, speed=inputs.speed,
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
    if law is not None and not COMPILED_RECURSION and n > 100_000:
        warn("simulate", None, ["the controlled recursion runs in Python (thousands of times "
                                "slower): install the [fast] extra (numba) to compile it"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if args.input == "white":
            if law is None:
                sim = simulate_white(system, duration=args.duration, fs=args.fs,
                                     seed=args.seed)
            else:
                sim = simulate_controlled(system, law, load_range, duration=args.duration,
                                          fs=args.fs, seed=args.seed)
            profile_info = None
        else:
            spacing = inputs.speed / args.fs
            tracks = getattr(system.structure.topology, "road_tracks", None)
            if tracks is None:
                profile = synthesize_profile(inputs.road, length=n * spacing, spacing=spacing,
                                             seed=args.seed, speed=inputs.speed)
            else:  # left and right tracks of the car's own track model
                profile = synthesize_tracks(inputs.road, length=n * spacing, spacing=spacing,
                                            seed=args.seed, speed=inputs.speed,
                                            road_tracks=tracks,
                                            track_width=float(system.parameters["track_front"]))
            sim = (simulate_road(system, profile) if law is None
                   else simulate_controlled(system, law, load_range, profile=profile))
            profile_info = profile.describe()
        elapsed = time.perf_counter() - started
        ci = sim.confidence(n_batches=args.batches)
    bad = [k for k, (value, half) in ci.items() if not (math.isfinite(value)
                                                         and math.isfinite(half))]
    if bad:   # the same rule as evaluate: finite results or one line naming the cause
        raise ModelError(
            f"the simulated {bad[0]} (or its confidence interval) overflows double precision: "
            f"the road intensity q = {float(system.q):.3g} m^2/s (road roughness x speed) is "
            "too large for the time-domain recursion")
    notes += warn("simulate", None, [str(w.message) for w in caught])
    predicted = perf.flat() if multi_corner else perf.indices()
    control = None
    if law is not None:  # no H2 of the controlled design: the passive load of its mean R_e
        control = sim.describe()
        mean_load = control["load_resistance_mean_ohm"]
        reference = evaluate(inputs.vehicle, inputs.suspension.with_load(mean_load),
                             inputs.road, inputs.speed, weighting=inputs.weighting).indices()
        control["passive_at_mean_load"] = {"R_e_ohm": mean_load, "indices": reference}
        control["nominal_load_ohm"] = float(inputs.suspension.R_e)
        predicted = reference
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
    if control is not None:
        record["control"] = control
    if multi_corner:  # the wheelbase delay of each noise channel (not in quarter-car files)
        record["input_delays_s"] = {c: float(d) for c, d in
                                    zip(system.noise.channels, system.noise.delays)}
        if args.input == "white":
            record["input_delay_steps"] = dict(zip(system.noise.channels,
                                                   delay_steps(system, args.fs)))
    rows = {}
    reference_key = "h2" if control is None else "h2_passive_at_mean_load"
    for key, (value, half) in ci.items():
        rows[key] = {"time_average": value, "ci95_half_width": half,
                     reference_key: predicted.get(key), "unit": unit_of(key)}
    out_stream = sys.stdout
    if args.out == "-":
        sys.stdout.write(format_log(sim))  # plain CSV: the provenance goes to stderr
        out_stream = sys.stderr
    elif args.out:
        write_log(sim, args.out, provenance=record)  # staged: renamed to --out at the end
    if args.json:
        result = {**record, "indices": rows, "elapsed_s": elapsed, "log": args.out_given,
                  "log_provenance": (str(sidecar_path(args.out_given))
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
        if profile.road_tracks is not None:
            p(f"left and right tracks of coherence model {profile.road_tracks!r} (track "
              f"distance {profile.track_width:g} m); the rear wheels on the same tracks")
        if multi_corner:
            p(f"the rear wheel drives the same profile {wheelbase:g} m (a + b) behind the "
              f"front, i.e. {wheelbase / inputs.speed:.4g} s later")
    elif multi_corner:
        p(f"rear input = front input delayed by {wheelbase / inputs.speed:.4g} s = "
          f"{delay_steps(system, args.fs)[-1]} steps, exactly")
    if control is not None:
        p(f"control: {args.control} "
          + ", ".join(f"{k} = {v:g}" for k, v in law.describe().items()
                      if isinstance(v, float))
          + f"; load R_e(t) in [{load_range.R_min:g}, {load_range.R_max:g}] Ohm on "
          f"{control['load_range']['levels']} levels, mean "
          f"{control['load_resistance_mean_ohm']:.4g} Ohm ({100 * control['fraction_at_R_max']:.1f} % of steps at R_max, "
          f"{100 * control['fraction_at_R_min']:.1f} % at R_min); last column: the passive "
          "load of the same mean R_e (H2)")
    p()
    width = 40 if multi_corner else 30
    head = "index" if multi_corner else "index (per corner)"
    third = "H2" if control is None else "passive, mean R_e"
    p(f"{head:<{width}} {'time average':>13} {'± 95% CI':>11} {third:>17}  unit")
    for key, row in rows.items():
        h2 = row[reference_key]
        p(f"{key:<{width}} {row['time_average']:>13.6g} {row['ci95_half_width']:>11.3g} "
          f"{h2 if h2 is not None else float('nan'):>{17 if control else 13}.6g}  "
          f"{row['unit']}")
    if args.out and args.out != "-":
        p(f"\nlog written to {args.out_given}, provenance to {sidecar_path(args.out_given)}")
    return 0
