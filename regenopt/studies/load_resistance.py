"""Load-resistance study: the reference ball-screw transducer on ISO roads A-D at 30-80 mph.

Run ``python -m studies.load_resistance [--out DIR] [--quick]``. It writes to ``DIR``
(default ``out/load_resistance``):

``inductance.csv``, ``inductance.png``
    The power-optimal R_e of the exact model against the coil inductance L (class C, 60 mph),
    with the L = 0 closed form √(R² + R M² k_e k_t/(c_p + c_0)) for reference.
``schedule.csv``, ``schedule.png``
    The best R_e in every condition under the design limits (a converter's schedule), the
    best single fixed R_e for the whole grid (equal time shares) and the power each gives.
``sweep_worst.png``, ``sweep_worst.csv``
    Indices against R_e for the whole grid (limited indices: worst condition), feasible band.
``infeasible.json``
    What happens in the roughest, fastest condition when the limits tighten to 3σ stroke
    <= 60 mm and RMS current <= 20 A: no R_e meets both, and the report says so.
``summary.json``
    The key numbers, the limits, every condition's road convention and intensity q.

Design limits (per corner; assumptions of this study, edit with the options): 3σ stroke
<= 80 mm (±80 mm of travel), RMS current <= 25 A (continuous rating of a 0.1 N m/A machine of
this class), RMS load voltage <= 48 V (a 48 V converter input).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Sequence

from .. import __version__
from ..argtypes import OneLineParser
from ..io import provenance, save_figure, write_csv, write_json
from ..params import TRANSDUCER_PRESETS, VEHICLE_PRESETS
from ..resistance import (
    Limits,
    OperatingMix,
    analyse_resistance,
    closed_form_resistance,
    inductance_departure,
    select_load_resistance,
)
from ..resistance_plots import plot_inductance, plot_schedule, plot_sweep
from ..road import Road
from ..units import mph

__all__ = ["main", "add_arguments", "run_from_args", "DEFAULT_LIMITS"]

#: The study's design limits (see module notes).
DEFAULT_LIMITS = Limits(max_stroke_3sigma=0.080, max_current_rms=25.0, max_voltage_rms=48.0)

_INDUCTANCES_MH = (0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the study's options on ``parser``."""
    parser.add_argument("--out", default="out/load_resistance", help="output folder")
    parser.add_argument("--classes", default="ABCD", help="ISO 8608 classes (default ABCD)")
    parser.add_argument("--speeds-mph", type=float, nargs="+",
                        default=[30.0, 40.0, 50.0, 60.0, 70.0, 80.0], help="speeds [mph]")
    parser.add_argument("--max-stroke-3sigma", type=float,
                        default=DEFAULT_LIMITS.max_stroke_3sigma, help="[m]")
    parser.add_argument("--max-current-rms", type=float, default=DEFAULT_LIMITS.max_current_rms,
                        help="[A]")
    parser.add_argument("--max-voltage-rms", type=float, default=DEFAULT_LIMITS.max_voltage_rms,
                        help="[V]")
    parser.add_argument("--quick", action="store_true",
                        help="small grid (classes B, D; 30 and 80 mph; fewer L) for smoke tests")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study from the command line; return 0."""
    parser = OneLineParser(prog="python -m studies.load_resistance",
                           description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run_from_args(parser.parse_args(argv))


def run_from_args(args: argparse.Namespace) -> int:
    """Run the study from parsed :func:`add_arguments` options; return 0."""
    out = Path(args.out)
    classes = "BD" if args.quick else args.classes.upper()
    speeds = [30.0, 80.0] if args.quick else args.speeds_mph
    inductances = (0.0, 2.0, 20.0) if args.quick else _INDUCTANCES_MH
    n_grid = 31 if args.quick else 61
    n_sweep = 61 if args.quick else 121

    car = VEHICLE_PRESETS["zuo2013-midsize"]
    transducer = TRANSDUCER_PRESETS["ref-ballscrew"]
    limits = Limits(max_stroke_3sigma=args.max_stroke_3sigma,
                    max_current_rms=args.max_current_rms, max_voltage_rms=args.max_voltage_rms)
    r_cf = closed_form_resistance(transducer)
    _log(f"transducer {transducer.name}: L = {transducer.L:g} H, closed-form R_e*(L = 0) = "
         f"{r_cf:.6g} Ohm")

    # 1. inductance: how far the exact optimum moves from the L = 0 closed form
    _log("1/3 power-optimal R_e against the coil inductance (class C, 60 mph)")
    dep = inductance_departure(car, transducer, Road.iso8608_class("C"), mph(60.0),
                               [1e-3 * x for x in inductances], n_grid=n_grid)
    write_csv(out / "inductance.csv",
              ["inductance_H", "optimal_load_resistance_ohm", "optimal_power_W",
               "closed_form_ohm", "power_at_closed_form_W", "relative_shift",
               "power_loss_fraction"],
              [[float(a), float(b), float(c), dep.closed_form_ohm, float(d), float(e), float(f)]
               for a, b, c, d, e, f in zip(dep.inductance_H, dep.optimal_ohm,
                                           dep.optimal_power_W, dep.power_at_closed_form_W,
                                           dep.relative_shift, dep.power_loss_fraction)],
              comments=[f"regenopt {__version__} load-resistance study; per corner",
                        f"{transducer.name} with L varied; zuo2013-midsize; ISO 8608 class C "
                        f"60 mph (q = {dep.condition.intensity:.6e} m^2/s); weighting none"])
    save_figure(plot_inductance(dep), out / "inductance.png")

    # 2. grid of conditions: fixed and scheduled R_e under the limits
    mix = OperatingMix.grid(list(classes), [mph(v) for v in speeds], name="ISO A-D grid")
    _log(f"2/3 {len(mix.conditions)} conditions ({classes} x {len(speeds)} speeds), "
         "equal time shares")
    analysis = analyse_resistance(car, transducer, mix, limits=limits, n=n_sweep, n_grid=n_grid,
                                  progress=lambda k, n, lab: _log(f"  [{k}/{n}] {lab}"))
    sweep, schedule, fixed = analysis.sweep, analysis.schedule, analysis.choice
    header, rows = schedule.table()
    comments = [f"regenopt {__version__} load-resistance study; per corner, SI units",
                f"{transducer.name} on zuo2013-midsize; limits: 3 sigma stroke <= "
                f"{limits.max_stroke_3sigma} m, current <= {limits.max_current_rms} A, "
                f"voltage <= {limits.max_voltage_rms} V; ISO 8608 convention; iso2631 weighting"]
    write_csv(out / "schedule.csv", header, rows, comments=comments)
    save_figure(plot_schedule(schedule), out / "schedule.png")
    h, r = sweep.table()
    write_csv(out / "sweep_worst.csv", h, r, comments=comments)
    save_figure(plot_sweep(sweep, title=f"ISO 8608 classes {', '.join(classes)}, "
                                        f"{speeds[0]:g}-{speeds[-1]:g} "
                                        "mph: mean power, worst-condition limits"),
                out / "sweep_worst.png")

    # 3. an infeasible set of limits: the report names the conflict
    _log("3/3 infeasible case: tighter stroke and current limits in the roughest, fastest "
         "condition")
    worst = max(mix.conditions, key=lambda c: c.intensity)
    tight = replace(limits, max_stroke_3sigma=0.060, max_current_rms=20.0)
    infeasible = select_load_resistance(car, transducer, worst.road, worst.speed, limits=tight,
                                        n_grid=n_grid)
    write_json(out / "infeasible.json", {**infeasible.as_dict(), "provenance": provenance(
        study="load_resistance", convention=worst.road.convention,
        road_intensity_q=worst.intensity)})

    summary = {
        "closed_form_load_resistance_ohm_L0": r_cf,
        "inductance": {"L_H": dep.inductance_H.tolist(), "optimal_ohm": dep.optimal_ohm.tolist(),
                       "relative_shift": dep.relative_shift.tolist(),
                       "power_loss_fraction": dep.power_loss_fraction.tolist()},
        "fixed": {k: fixed.as_dict()[k] for k in (
            "load_resistance_ohm", "power_electrical_W", "efficiency", "binding_constraint",
            "binding_condition", "feasible", "energy_per_km_Wh", "unconstrained")},
        "schedule": schedule.as_dict(),
        "infeasible_case": {"condition": worst.label, "limits": tight.describe(),
                            "feasible": infeasible.feasible,
                            "conflicting_limits": [list(s) for s in
                                                   infeasible.conflicting_limits]},
        "limits": limits.describe(),
        "mix": mix.describe(),
        "provenance": provenance(study="load_resistance", vehicle="zuo2013-midsize",
                                 transducer=transducer.name, convention="iso8608",
                                 weighting="iso2631"),
    }
    write_json(out / "summary.json", summary)

    print(f"closed form (L = 0): R_e* = {r_cf:.6g} Ohm")
    for L, ro_, sh, loss in zip(dep.inductance_H, dep.optimal_ohm, dep.relative_shift,
                                dep.power_loss_fraction):
        lost = f"{100 * loss:.2e} %" if abs(loss) > 1e-12 else "0 (to rounding)"
        print(f"  L = {1e3 * L:5.1f} mH: exact R_e* = {ro_:.6g} Ohm ({100 * sh:+.3f} %), "
              f"power lost using the closed form {lost}")
    print(fixed.summary())
    if schedule.gain_W is not None:
        print(f"schedule over {len(mix.conditions)} conditions: {schedule.scheduled_power_W:.4g} W "
              f"vs fixed {schedule.fixed_power_W:.4g} W per corner: gain {schedule.gain_W:.3g} W "
              f"({100 * schedule.gain_fraction:.3g} %)")
    print(f"infeasible case ({worst.label}, stroke 3 sigma <= 60 mm, current <= 20 A): "
          "conflicting limits "
          + "; ".join(" + ".join(s) for s in infeasible.conflicting_limits))
    print(f"wrote {out}/")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
