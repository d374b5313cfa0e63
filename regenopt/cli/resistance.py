"""``regenopt resistance``: choose the load resistance R_e of an electromagnetic transducer.

One condition (``--road``/``--gd``/``--zuo2013-gr`` with ``--speed*``) or an operating mix
(``--mix FILE.toml``, see :func:`regenopt.resistance.load_mix`); optional limits. Prints the
chosen R_e, its indices and the binding constraint; ``--json`` prints one object; ``--out DIR``
writes the sweep curves, the schedule table and their figures. Exit status 1 when no R_e meets
the limits (the report names the limits that conflict), 2 for bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import warnings
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import ParameterError
from ..h2 import INDEX_UNITS
from ..indices import label_of, specs, unit_of
from ..io import provenance, write_csv, write_json
from ..params import FullCar, HalfCar, Transducer
from ..resistance import (
    COMFORT_AT_CG,
    LIMITS,
    AxleResistanceChoice,
    Limits,
    OperatingMix,
    ResistanceChoice,
    analyse_resistance,
    load_mix,
    schedule_axle_resistances,
    select_axle_resistances,
)
from ..argtypes import integer
from ..sanity import warnings_for
from ._common import (Progress, add_model_options, add_quiet_option, number, print_json,
                      resolve_model_inputs, warn)

#: Limit name -> command-line flag (unit and meaning come from :data:`LIMITS`).
_LIMIT_FLAGS = {
    "comfort": "--max-comfort",
    "handling": "--max-handling",
    "stroke_3sigma": "--max-stroke-3sigma",
    "current_rms": "--max-current-rms",
    "voltage_rms": "--max-voltage-rms",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "resistance",
        help="power-optimal or constrained load resistance of a transducer",
        description="Choose the external load resistance R_e [Ohm] of an electromagnetic "
                    "transducer: maximise the electrical power (per corner) from the exact "
                    "model, under optional limits, at one condition or over an operating mix. "
                    "Exit status 1 if no R_e meets the limits.",
    )
    add_model_options(p, require_road=False, require_speed=False, per_corner=True)
    for action in p._actions:  # shared options that do not apply: hidden, and refused in run
        if action.dest in ("damping", "load_resistance"):
            action.help = argparse.SUPPRESS
    p.add_argument("--mix", metavar="FILE.toml",
                   help="operating mix (roads x speeds with time or distance shares) instead "
                        "of one --road/--speed condition")
    lim = p.add_argument_group("limits (per corner; none by default)")
    for name, flag in _LIMIT_FLAGS.items():
        fld, index, factor, meaning, unit = LIMITS[name]
        how = f" ({factor:g} x {index})" if factor != 1.0 else ""
        lim.add_argument(flag, dest=fld, type=number(unit, "positive"),
                         metavar="VALUE", help=f"upper limit on the {meaning}{how} [{unit}]")
    lim.add_argument("--comfort-at", metavar="POINT",
                     help="half car: where --max-comfort applies, 'cg' or a body point of the "
                          "vehicle (default: driver, if the vehicle has that point)")
    lim.add_argument("--limits-in", choices=("every", "worst"), default="every",
                     help="with --mix: limits hold in every condition or only in the worst "
                          "(largest road intensity) one (default: every)")
    s = p.add_argument_group("search")
    s.add_argument("--r-min", type=number("Ohm", "positive"), metavar="OHMS",
                   help="lower end of the R_e search range [Ohm] (default R/100)")
    s.add_argument("--r-max", type=number("Ohm", "positive"), metavar="OHMS",
                   help="upper end of the R_e search range [Ohm] (default 100 max(R, R_e*))")
    s.add_argument("--n-grid", type=integer(5), metavar="N",
                   help="points of the coarse log sweep of R_e (default 61; a half car: 17 per "
                        "axle, N^2 evaluations per speed)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--out", metavar="DIR",
                   help="write the sweep curves, the schedule table and figures to DIR "
                        "(plain CSV files, each with its provenance in a NAME.json sidecar)")
    add_quiet_option(p)
    p.set_defaults(run=run, out_kind="folder")


def _inputs(args: argparse.Namespace) -> tuple[Any, Transducer, OperatingMix, Limits, Any]:
    if args.damping is not None:
        raise ParameterError("--damping does not apply: resistance chooses the load of a "
                             "--transducer")
    if args.load_resistance is not None:
        raise ParameterError("--load-resistance does not apply: resistance chooses R_e")
    if not args.transducer:
        raise ParameterError("resistance needs --transducer NAME|FILE.toml (e.g. ref-ballscrew)")
    inputs = resolve_model_inputs(args, require_load=False)
    if args.mix is not None:
        if inputs.road is not None or inputs.speed is not None:
            raise ParameterError("give either --mix or one --road/--speed condition, not both")
        mix = load_mix(args.mix)
    else:
        if inputs.road is None or inputs.speed is None:
            raise ParameterError("give a road (--road, --gd or --zuo2013-gr) and a speed "
                                 "(--speed, --speed-kmh or --speed-mph), or --mix FILE.toml")
        mix = OperatingMix.single(inputs.road, inputs.speed)
    limits = Limits(**{LIMITS[n][0]: getattr(args, LIMITS[n][0]) for n in LIMITS})
    bounds = None
    if args.r_min is not None or args.r_max is not None:
        from ..resistance import default_bounds

        if isinstance(inputs.suspension, Transducer):
            lo, hi = default_bounds(inputs.suspension)
            bounds = (args.r_min or lo, args.r_max or hi)
        else:  # one transducer per axle
            bounds = {c: (args.r_min or default_bounds(t)[0], args.r_max or default_bounds(t)[1])
                      for c, t in inputs.suspension.items()}
    suspension = inputs.suspension
    if isinstance(inputs.vehicle, FullCar) and isinstance(suspension, dict):
        # one R_e per axle: both sides of an axle need the same transducer
        per_axle = {}
        for axle in ("front", "rear"):
            left, right = suspension[f"{axle}_left"], suspension[f"{axle}_right"]
            if left != right:
                raise ParameterError(f"--transducer: resistance chooses one R_e per axle of a "
                                     f"full car, so both sides of the {axle} axle need the same "
                                     f"transducer; got {left.name} and {right.name}")
            per_axle[axle] = left
        suspension = per_axle
        if bounds is not None and isinstance(bounds, dict):
            bounds = {axle: bounds[f"{axle}_left"] for axle in ("front", "rear")}
        inputs = dataclasses.replace(inputs, suspension=suspension)
    if args.comfort_at is not None and not isinstance(inputs.vehicle, (HalfCar, FullCar)):
        raise ParameterError(f"--comfort-at applies to a half car (a vehicle with body points); "
                             f"got --comfort-at {args.comfort_at} for a quarter car")
    return inputs, inputs.suspension, mix, limits, bounds


def _sanity(choice: Any, mix: OperatingMix, transducer: Any) -> list[str]:
    """:func:`regenopt.sanity.warnings_for` of every condition of the mix (at the chosen R_e
    when there is one), prefixed with the condition's label for a mix."""
    perfs = list(choice.performances) or [None] * len(mix.conditions)
    out: list[str] = []
    for cond, perf in zip(mix.conditions, perfs):
        lines = warnings_for(perf, road=cond.road, speed=cond.speed, suspension=transducer)
        out += [f"{cond.label}: {m}" if len(mix.conditions) > 1 else m for m in lines]
    return out


def _progress(args: argparse.Namespace) -> Progress:
    return Progress("resistance", quiet=args.quiet, unit="conditions")


def run(args: argparse.Namespace) -> int:
    inputs, transducer, mix, limits, bounds = _inputs(args)
    if isinstance(inputs.vehicle, (HalfCar, FullCar)):
        return _run_half_car(args, inputs, transducer, mix, limits, bounds)
    single = len(mix.conditions) == 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        grid = {} if args.n_grid is None else {"n_grid": args.n_grid}
        analysis = analyse_resistance(inputs.vehicle, transducer, mix, limits=limits,
                                      limits_in=args.limits_in, weighting=inputs.weighting,
                                      bounds=bounds, progress=None if single else _progress(args),
                                      **grid)
    sweep, schedule, choice = analysis.sweep, analysis.schedule, analysis.choice
    notes = [str(w.message) for w in caught] + _sanity(choice, mix, transducer)
    result = {**choice.as_dict(), "regenopt_version": __version__, "units": INDEX_UNITS}
    warn("resistance", result, notes)
    if not single:
        result["schedule"] = schedule.as_dict()
    if args.out:
        _write(Path(args.out), args.out_given, sweep, schedule, result)
    if args.json:
        print_json(result)
    else:
        _print(choice, schedule if not single else None)
    return 0 if choice.feasible else 1


def _write(out: Path, shown: str, sweep: Any, schedule: Any, result: dict) -> None:
    from ..io import save_figure
    from ..resistance_plots import plot_schedule, plot_sweep

    choice: ResistanceChoice = sweep.choice
    record = provenance(command="regenopt resistance", convention=[
        c.road.convention for c in choice.mix.conditions],
        road_intensity_q=[c.intensity for c in choice.mix.conditions])
    comments = [f"regenopt {__version__} resistance; per corner, SI units",
                f"transducer {choice.transducer.name}; vehicle {choice.vehicle.name}",
                "conditions: " + "; ".join(f"{c.label} (q = {c.intensity:.4e} m^2/s, "
                                           f"{c.road.convention})" for c in choice.mix.conditions),
                "worst over the checked conditions for limit curves; mix expectation for "
                "power and efficiency"]
    header, rows = sweep.table()
    write_csv(out / "resistance_sweep.csv", header, rows, comments, provenance=record)
    save_figure(plot_sweep(sweep), out / "resistance_sweep.png")
    header, rows = schedule.table()
    write_csv(out / "resistance_schedule.csv", header, rows, comments, provenance=record)
    if len(choice.mix.conditions) > 1:
        save_figure(plot_schedule(schedule), out / "resistance_schedule.png")
    write_json(out / "resistance.json", {**result, "provenance": record})
    print(f"wrote {shown}/resistance_sweep.csv (+ .json), resistance_sweep.png, "
          "resistance_schedule.csv (+ .json), resistance.json", file=sys.stderr)


def _print(choice: ResistanceChoice, schedule: Any) -> None:
    t = choice.transducer
    print(f"vehicle {choice.vehicle.name}; transducer {t.name}: k_e = {t.k_e:g} V s/rad, "
          f"k_t = {t.k_t:g} N m/A, M = {t.M:.4g} rad/m, R = {t.R:g} Ohm, L = {t.L:g} H, "
          f"J M^2 = {t.inertance:.3g} kg, c_p = {t.c_p:g} N s/m, c_0 = {t.c_0:g} N s/m")
    for c in choice.mix.conditions:
        print(f"condition: {c.label} (convention {c.road.convention}, q = {c.intensity:.4e} "
              f"m^2/s)")
    print()
    print(choice.summary())
    if choice.feasible and len(choice.performances) == 1:
        perf = choice.performance
        print()
        corner = specs("corner")
        width = max(len(s.label) for s in corner)
        for spec in corner:
            value = getattr(perf, spec.name)
            if value is not None:
                print(f"{spec.label:<{width}}  {value:>12.5g}  {spec.unit}")
    for name, value, limit, cond in choice.limit_values:
        print(f"limit {name}: {value:.5g} <= {limit:g} {LIMITS[name][4]}"
              + (f" (worst: {cond})" if len(choice.mix.conditions) > 1 else ""))
    if schedule is not None:
        print()
        print(f"{'condition':<34} {'share':>6} {'R_e [Ohm]':>10} {'P_e [W]':>9} "
              f"{'fixed P_e':>9}  binding")
        header, rows = schedule.table()
        for r in rows:
            rv = f"{r[6]:10.4g}" if r[6] is not None else f"{'-':>10}"
            pv = f"{r[7]:9.4g}" if r[7] is not None else f"{'-':>9}"
            fv = f"{r[11]:9.4g}" if r[11] is not None else f"{'-':>9}"
            print(f"{r[0]:<34} {r[4]:6.3f} {rv} {pv} {fv}  {r[9] or '-'}")
        if schedule.gain_W is not None:
            print(f"scheduled: {schedule.scheduled_power_W:.5g} W, fixed: "
                  f"{schedule.fixed_power_W:.5g} W, gain {schedule.gain_W:.4g} W "
                  f"({100 * schedule.gain_fraction:.3g} %) per corner; energy "
                  f"{schedule.scheduled_energy_per_km_Wh:.4g} vs "
                  f"{schedule.fixed_energy_per_km_Wh:.4g} Wh/km")


def _run_half_car(args: argparse.Namespace, inputs: Any, transducer: Any, mix: OperatingMix,
                  limits: Limits, bounds: Any) -> int:
    """One R_e per axle (no sweep: the search is two-dimensional); with a mix, a schedule."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        choice = select_axle_resistances(inputs.vehicle, transducer, mix, limits=limits,
                                         limits_in=args.limits_in, weighting=inputs.weighting,
                                         comfort_at=args.comfort_at, bounds=bounds,
                                         n_grid=17 if args.n_grid is None else args.n_grid)
        schedule = None
        if len(mix.conditions) > 1:
            schedule = schedule_axle_resistances(
                inputs.vehicle, transducer, mix, limits=limits, weighting=inputs.weighting,
                comfort_at=args.comfort_at, bounds=bounds, n_grid=choice.n_grid,
                fixed=choice if args.limits_in == "every" else None, progress=_progress(args))
    notes = [str(w.message) for w in caught] + _sanity(choice, mix, transducer)
    result = {**choice.as_dict(), "regenopt_version": __version__, "units": INDEX_UNITS}
    warn("resistance", result, notes)
    if schedule is not None:
        result["schedule"] = schedule.as_dict()
    if args.out:
        _write_half_car(Path(args.out), args.out_given, choice, result)
    if args.json:
        print_json(result)
    else:
        _print_half_car(choice)
        if schedule is not None:
            _print_axle_schedule(schedule)
    return 0 if choice.feasible else 1


def _write_half_car(out: Path, shown: str, choice: AxleResistanceChoice, result: dict
                    ) -> None:
    from ..io import save_figure
    from ..resistance_plots import plot_axle_map

    record = provenance(command="regenopt resistance", convention=[
        c.road.convention for c in choice.mix.conditions],
        road_intensity_q=[c.intensity for c in choice.mix.conditions])
    front, rear = choice.transducers
    kind = choice.vehicle.topology().kind.replace("-", " ")
    comments = [f"regenopt {__version__} resistance; {kind}, one R_e per axle, SI units",
                f"vehicle {choice.vehicle.name}; transducers " + ", ".join(
                    f"{c} {t.name}" for c, t in choice.transducers.items()),
                "coarse grid of the search: expected total electrical power and whether every "
                "limit holds (per corner; comfort at "
                + ("the CG" if choice.comfort_at == COMFORT_AT_CG else choice.comfort_at) + ")"]
    rf, rr = choice.grid_ohm
    rows = [[float(rf[i]), float(rr[j]), float(choice.grid_power_W[i, j]),
             int(choice.grid_feasible[i, j])] for i in range(len(rf)) for j in range(len(rr))]
    write_csv(out / "resistance_grid.csv",
              [f"{front}_load_resistance_ohm", f"{rear}_load_resistance_ohm",
               "power_electrical_W", "feasible"], rows, comments, provenance=record)
    save_figure(plot_axle_map(choice), out / "resistance_grid.png")
    write_json(out / "resistance.json", {**result, "provenance": record})
    print(f"wrote {shown}/resistance_grid.csv (+ .json), resistance_grid.png, resistance.json",
          file=sys.stderr)


def _print_axle_schedule(schedule: Any) -> None:
    front, rear = schedule.fixed.transducers
    print()
    print(f"{'condition':<34} {'share':>6} {'R_e ' + front:>10} {'R_e ' + rear:>10} "
          f"{'P_e [W]':>9} {'fixed P_e':>9}  binding")
    for r in schedule.as_dict()["table"]:
        pair = r["load_resistance_ohm"]
        rf = f"{pair[front]:10.4g}" if pair else f"{'-':>10}"
        rr = f"{pair[rear]:10.4g}" if pair else f"{'-':>10}"
        pv = f"{r['power_electrical_W']:9.4g}" if r["power_electrical_W"] is not None \
            else f"{'-':>9}"
        fv = f"{r['fixed_load_power_W']:9.4g}" if r["fixed_load_power_W"] is not None \
            else f"{'-':>9}"
        print(f"{r['condition']:<34} {r['time_share']:6.3f} {rf} {rr} {pv} {fv}  "
              f"{r['binding_constraint'] or '-'}")
    if schedule.gain_W is not None:
        print(f"scheduled: {schedule.scheduled_power_W:.5g} W, fixed: "
              f"{schedule.fixed_power_W:.5g} W, gain {schedule.gain_W:.4g} W "
              f"({100 * schedule.gain_fraction:.3g} %), both axles; energy "
              f"{schedule.scheduled_energy_per_km_Wh:.4g} vs "
              f"{schedule.fixed_energy_per_km_Wh:.4g} Wh/km")


def _print_half_car(choice: AxleResistanceChoice) -> None:
    if isinstance(choice.vehicle, FullCar):
        print(f"vehicle {choice.vehicle.name} (full car, road tracks "
              f"{choice.vehicle.road_tracks}; one R_e per axle, both sides)")
    else:
        print(f"vehicle {choice.vehicle.name} (half car, dynamic index "
              f"{choice.vehicle.dynamic_index:.4g})")
    for c, t in choice.transducers.items():
        print(f"{c} transducer {t.name}: k_e = {t.k_e:g} V s/rad, k_t = {t.k_t:g} N m/A, "
              f"M = {t.M:.4g} rad/m, R = {t.R:g} Ohm, L = {t.L:g} H, J M^2 = "
              f"{t.inertance:.3g} kg, c_p = {t.c_p:g} N s/m, c_0 = {t.c_0:g} N s/m")
    for c in choice.mix.conditions:
        print(f"condition: {c.label} (convention {c.road.convention}, q = {c.intensity:.4e} "
              f"m^2/s)")
    print()
    print(choice.summary())
    if choice.feasible and len(choice.performances) == 1:
        flat = choice.performance.flat()
        names = [k for k, v in flat.items() if v is not None]
        labels = {k: label_of(k, multi_corner=True) for k in names}
        width = max(len(s) for s in labels.values())
        print()
        for k in names:
            print(f"{labels[k]:<{width}}  {flat[k]:>12.5g}  {unit_of(k)}")
    for name, value, limit, cond in choice.limit_values:
        unit = LIMITS[name.rsplit(".", 1)[-1]][4]
        print(f"limit {name}: {value:.5g} <= {limit:g} {unit}"
              + (f" (worst: {cond})" if len(choice.mix.conditions) > 1 else ""))


__all__ = ["register", "run"]
