"""``regenopt measure``: statistics of a measured (or simulated) suspension displacement log."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..io import provenance, save_figure, write_json
from ..measure import (
    DEFAULT_BAND,
    parse_log,
    plot_displacement,
    plot_power,
    plot_velocity,
    process,
    read_log,
)
from ._common import number, print_json

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "measure",
        help="RMS displacement, velocity and mean dissipated power from a displacement log",
        description="The seed's section 4 pipeline: velocity by differentiation, 4th-order "
                    "Butterworth band-pass 0.1-100 Hz without phase distortion, 1/cos(theta) "
                    "mounting-angle correction, RMS values and mean power c v^2. The log is a "
                    "CSV file with a header naming the columns with their units: time_s "
                    "(optional) and one of stroke_m, stroke_mm (vertical) or shock_m, shock_mm "
                    "(along the shock absorber); '#' lines are comments.",
    )
    p.add_argument("log", metavar="LOG.csv", help="the CSV log ('-' reads stdin)")
    p.add_argument("--fs", type=number("Hz", "positive"), metavar="HZ",
                   help="sampling frequency [Hz] (required without a time_s column)")
    p.add_argument("--angle-deg", type=number("deg", "nonnegative"), default=0.0, metavar="DEG",
                   help="angle of the shock absorber to the vertical [deg] (default 0); a "
                        "shock_* column is multiplied by 1/cos(angle)")
    p.add_argument("--damping", type=number("N s/m", "nonnegative"), required=True,
                   metavar="N_s_per_m", help="damping coefficient for the power [N s/m]")
    p.add_argument("--damping-axis", choices=("vertical", "shock"), default="vertical",
                   help="axis of --damping: vertical (quarter-car c, default) or along the "
                        "shock (c_vertical = c cos^2(angle))")
    p.add_argument("--column", metavar="NAME",
                   help="displacement column (default: the one of stroke_m, stroke_mm, "
                        "shock_m, shock_mm present)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR",
                   help="write displacement.png, velocity.png, power.png (cf. seed Figs. 15-17) "
                        "and measure.json into DIR")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.log == "-":
        log = parse_log(sys.stdin.read(), fs=args.fs, column=args.column, source="<stdin>")
    else:
        log = read_log(args.log, fs=args.fs, column=args.column)
    m = process(log.displacement, log.fs, damping=args.damping, angle_deg=args.angle_deg,
                damping_axis=args.damping_axis, measured_axis=log.axis)
    result = provenance(command="measure", source=log.source, column=log.column,
                        axis=log.axis, band_Hz=list(DEFAULT_BAND), **m.as_dict())
    notes = []
    if log.axis == "vertical" and args.angle_deg:
        notes.append(f"column {log.column} is vertical: no 1/cos correction applied; the angle "
                     "only converts a shock-axis damping")
    if "not applied" in m.filter:
        notes.append(m.filter)
    if notes:
        result["notes"] = notes
    if args.out:
        out = Path(args.out)
        save_figure(plot_displacement(m), out / "displacement.png")
        save_figure(plot_velocity(m), out / "velocity.png")
        save_figure(plot_power(m), out / "power.png")
        write_json(out / "measure.json", result)
    if args.json:
        print_json(result)
        return 0
    print(f"log {log.source}: column {log.column} ({log.axis}), {m.displacement.size} samples at "
          f"{m.fs:g} Hz ({m.displacement.size / m.fs:g} s)")
    print(f"filter: {m.filter}")
    print(f"angle {m.angle_deg:g} deg; damping {m.damping_vertical:g} N s/m (vertical)")
    print()
    print(f"RMS displacement          {1e3 * m.displacement_rms_m:10.4g} mm")
    print(f"peak-to-peak displacement {1e3 * m.displacement_peak_to_peak_m:10.4g} mm")
    print(f"RMS velocity              {m.velocity_rms_m_s:10.4g} m/s")
    print(f"peak velocity             {m.velocity_peak_m_s:10.4g} m/s")
    print(f"mean power                {m.power_mean_W:10.4g} W  (± {m.power_mean_ci_W:.3g} W, "
          "95% batch means)")
    print(f"RMS power                 {m.power_rms_W:10.4g} W")
    print(f"peak power                {m.power_peak_W:10.4g} W")
    for note in notes:
        print(f"note: {note}")
    if args.out:
        print(f"\nfigures and measure.json written to {args.out}")
    return 0
