"""``regenopt measure``: statistics of a measured (or simulated) suspension displacement log."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from ..io import not_utf8, provenance, save_figure, write_json
from ..measure import (
    DEFAULT_BAND,
    LOW_FS_WARNING_HZ,
    combined_power,
    parse_corner_logs,
    parse_log,
    plot_displacement,
    plot_power,
    plot_psd,
    plot_velocity,
    process,
    read_corner_logs,
    read_log,
)
from ._common import add_quiet_option, number, print_json, warn

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "measure",
        help="RMS displacement, velocity and mean dissipated power from a displacement log",
        description="The seed's section 4 pipeline: velocity by spectral differentiation "
                    "(gain exact up to fs/2), 4th-order "
                    "Butterworth band-pass 0.1-100 Hz without phase distortion, 1/cos(theta) "
                    "mounting-angle correction, RMS values and mean power c v^2. The log is a "
                    "CSV file with a header naming the columns with their units: time_s "
                    "(optional) and one of stroke_m, stroke_mm (vertical) or shock_m, shock_mm "
                    "(along the shock absorber); '#' lines are comments. A half-car log "
                    "(regenopt simulate --vehicle zuo2013-half-car) has one column per corner, "
                    "front.stroke_m and rear.stroke_m: each corner is reported with its own "
                    "damping, and the total mean power with its interval. Below fs = "
                    f"{LOW_FS_WARNING_HZ:g} Hz (10 x a 15 Hz wheel hop) a warning line on "
                    "stderr (and a 'warnings' list in the JSON) says the velocity above fs/2 "
                    "is missing.",
    )
    p.add_argument("log", metavar="LOG.csv", help="the CSV log ('-' reads stdin)")
    p.add_argument("--fs", type=number("Hz", "positive"), metavar="HZ",
                   help="sampling frequency [Hz] (required without a time_s column)")
    p.add_argument("--angle-deg", type=number("deg", "nonnegative"), default=0.0, metavar="DEG",
                   help="angle of the shock absorber to the vertical [deg] (default 0); a "
                        "shock_* column is multiplied by 1/cos(angle)")
    p.add_argument("--damping", type=damping_option, required=True,
                   metavar="N_s_per_m",
                   help="damping coefficient for the power [N s/m]; for a per-corner log "
                        "one value for every corner or front=C,rear=C")
    p.add_argument("--damping-axis", choices=("vertical", "shock"), default="vertical",
                   help="axis of --damping: vertical (quarter-car c, default) or along the "
                        "shock (c_vertical = c cos^2(angle))")
    p.add_argument("--column", metavar="NAME",
                   help="displacement column (default: the one of stroke_m, stroke_mm, "
                        "shock_m, shock_mm present, or every corner's front.stroke_m, "
                        "rear.stroke_m, ...)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="DIR",
                   help="write displacement.png, velocity.png, power.png (cf. seed Figs. 15-17; "
                        "per corner front.displacement.png, ...) and measure.json into DIR")
    add_quiet_option(p)
    p.set_defaults(run=run, out_kind="folder")


_number = number("N s/m", "nonnegative")


def damping_option(text: str) -> float | dict[str, float]:
    """``--damping``: one coefficient [N s/m], or ``front=C,rear=C`` per corner."""
    if "=" not in text:
        try:
            return _number(text)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(
                f"must be a number [N s/m] >= 0 or corner=value pairs like "
                f"front=1388,rear=1200; got {text!r}") from None
    out: dict[str, float] = {}
    for part in text.split(","):
        corner, sep, value = part.partition("=")
        corner = corner.strip()
        if not sep or not corner:
            raise argparse.ArgumentTypeError(
                f"must be a number [N s/m] or corner=value pairs like front=1388,rear=1200; "
                f"got {text!r}")
        if corner in out:
            raise argparse.ArgumentTypeError(f"corner {corner!r} given twice in {text!r}")
        try:
            out[corner] = _number(value.strip())
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"{corner}: {exc}") from None
    return out


def _corner_dampings(damping: float | dict[str, float], corners: list[str]) -> dict[str, float]:
    if not isinstance(damping, dict):
        return {c: damping for c in corners}
    unknown = [c for c in damping if c not in corners]
    missing = [c for c in corners if c not in damping]
    if unknown or missing:
        problem = (f"corner {unknown[0]!r} is not in the log" if unknown
                   else f"no value for corner {missing[0]!r}")
        raise ParameterError(f"--damping: {problem}; the log's corners are "
                             f"{', '.join(corners)} (give one value for all, or each)")
    return dict(damping)


def _stdin_text() -> str:
    """Standard input as UTF-8 text (a byte-order mark dropped); not UTF-8 is refused."""
    raw = getattr(sys.stdin, "buffer", None)  # None: a text stream put in place of stdin
    try:
        return raw.read().decode("utf-8-sig") if raw is not None else sys.stdin.read()
    except UnicodeDecodeError as exc:
        raise not_utf8("<stdin>", exc) from None


def run(args: argparse.Namespace) -> int:
    text = _stdin_text() if args.log == "-" else None
    source = "<stdin>" if text is not None else args.log
    if args.column is None:
        if text is None:
            logs = read_corner_logs(args.log, fs=args.fs)
        else:
            logs = parse_corner_logs(text, fs=args.fs, source=source)
        if list(logs) != [""]:
            return _run_corners(args, logs)
        log = logs[""]
    elif text is not None:
        log = parse_log(text, fs=args.fs, column=args.column, source=source)
    else:
        log = read_log(args.log, fs=args.fs, column=args.column)
    if isinstance(args.damping, dict):
        raise ParameterError(f"--damping per corner ({', '.join(args.damping)}) needs a log "
                             f"with per-corner columns (front.stroke_m, ...); column "
                             f"{log.column} is one displacement: give one value")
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
    warn("measure", result, list(m.warnings))
    if args.out:
        out = Path(args.out)  # the result set, renamed to --out when the command ends
        save_figure(plot_displacement(m), out / "displacement.png")
        save_figure(plot_velocity(m), out / "velocity.png")
        save_figure(plot_power(m), out / "power.png")
        save_figure(plot_psd(m), out / "psd.png")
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
        print(f"\nfigures and measure.json written to {args.out_given}")
    return 0


def _run_corners(args: argparse.Namespace, logs: dict[str, Any]) -> int:
    """A log with one displacement column per corner (a half car): each with its damping."""
    corners = list(logs)
    damping = _corner_dampings(args.damping, corners)
    results = {c: process(log.displacement, log.fs, damping=damping[c],
                          angle_deg=args.angle_deg, damping_axis=args.damping_axis,
                          measured_axis=log.axis)
               for c, log in logs.items()}
    total, total_half = combined_power(list(results.values()))
    first = next(iter(logs.values()))
    result = provenance(
        command="measure", source=first.source, band_Hz=list(DEFAULT_BAND),
        power_mean_W=total, power_mean_ci95_W=total_half,
        corners={c: {"column": logs[c].column, "axis": logs[c].axis, **m.as_dict()}
                 for c, m in results.items()})
    notes = []
    vertical = [logs[c].column for c in corners if logs[c].axis == "vertical"]
    if vertical and args.angle_deg:
        notes.append(f"column(s) {', '.join(vertical)} are vertical: no 1/cos correction "
                     "applied; the angle only converts a shock-axis damping")
    filters = {m.filter for m in results.values()}
    notes += [f for f in filters if "not applied" in f]
    if notes:
        result["notes"] = notes
    warn("measure", result, list(dict.fromkeys(w for m in results.values() for w in m.warnings)))
    if args.out:
        out = Path(args.out)
        for c, m in results.items():
            save_figure(plot_displacement(m), out / f"{c}.displacement.png")
            save_figure(plot_velocity(m), out / f"{c}.velocity.png")
            save_figure(plot_power(m), out / f"{c}.power.png")
            save_figure(plot_psd(m), out / f"{c}.psd.png")
        write_json(out / "measure.json", result)
    if args.json:
        print_json(result)
        return 0
    m0 = next(iter(results.values()))
    print(f"log {first.source}: {len(corners)} corners ({', '.join(corners)}), "
          f"{m0.displacement.size} samples at {m0.fs:g} Hz ({m0.displacement.size / m0.fs:g} s)")
    print(f"filter: {m0.filter}")
    print(f"angle {m0.angle_deg:g} deg")
    print()
    width = max(12, *(len(c) for c in corners))
    print(f"{'corner':<{width}} {'column':<16} {'damping':>10} {'RMS disp.':>10} "
          f"{'RMS vel.':>9} {'mean power':>11} {'± 95%':>8}")
    print(f"{'':<{width}} {'':<16} {'[N s/m]':>10} {'[mm]':>10} {'[m/s]':>9} {'[W]':>11} "
          f"{'[W]':>8}")
    for c, m in results.items():
        print(f"{c:<{width}} {logs[c].column:<16} {m.damping_vertical:>10.5g} "
              f"{1e3 * m.displacement_rms_m:>10.4g} {m.velocity_rms_m_s:>9.4g} "
              f"{m.power_mean_W:>11.4g} {m.power_mean_ci_W:>8.3g}")
    print(f"{'total':<{width}} {'':<16} {'':>10} {'':>10} {'':>9} {total:>11.4g} "
          f"{total_half:>8.3g}")
    if not math.isfinite(total):
        print("note: the total power is not finite")
    for note in notes:
        print(f"note: {note}")
    if args.out:
        print(f"\nfigures and measure.json written to {args.out_given}")
    return 0
