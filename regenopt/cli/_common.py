"""Options shared by the commands that take a vehicle, a suspension, a road and a speed.

``add_model_options`` declares them; ``resolve_model_inputs`` turns the parsed arguments into
library objects. Commands reuse both, so every command spells and checks them the same way.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from typing import Any, Callable

from ..errors import ParameterError
from ..params import DAMPER_PRESETS, QuarterCar, Transducer, ViscousDamper, get_transducer, get_vehicle
from ..road import ISO8608_CLASSES, Road
from ..units import kmh, mph
from ..weighting import WEIGHTINGS

__all__ = [
    "number",
    "integer",
    "road_class",
    "add_model_options",
    "resolve_model_inputs",
    "ModelInputs",
    "print_json",
    "describe_suspension",
]


def number(unit: str, rule: str = "any") -> Callable[[str], float]:
    """An argparse ``type`` for a finite float with a rule ``"positive"``/``"nonnegative"``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number [{unit}]; got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite [{unit}]; got {text!r}")
        if rule == "positive" and not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0 [{unit}]; got {text!r}")
        if rule == "nonnegative" and not value >= 0:
            raise argparse.ArgumentTypeError(f"must be >= 0 [{unit}]; got {text!r}")
        return value

    parse.__name__ = f"number [{unit}]"
    return parse


def integer(minimum: int) -> Callable[[str], int]:
    """An argparse ``type`` for an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be an integer >= {minimum}; got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}; got {text!r}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def road_class(text: str) -> str:
    """An argparse ``type`` for an ISO 8608 road class letter."""
    key = text.strip().upper()
    if key not in ISO8608_CLASSES:
        raise argparse.ArgumentTypeError(f"must be an ISO 8608 class A-H; got {text!r}")
    return key


def add_model_options(
    parser: argparse.ArgumentParser,
    *,
    suspension: bool = True,
    require_road: bool = True,
    require_speed: bool = True,
) -> None:
    """Declare the vehicle, suspension, road, speed and weighting options on ``parser``."""
    g = parser.add_argument_group("vehicle and suspension")
    g.add_argument("--vehicle", default="zuo2013-midsize", metavar="NAME|FILE.toml",
                   help="vehicle preset or TOML file with a [vehicle] table "
                        "(default: zuo2013-midsize)")
    if suspension:
        s = g.add_mutually_exclusive_group()
        s.add_argument("--damping", type=number("N s/m", "nonnegative"), metavar="N_s_per_m",
                       help="passive viscous damper coefficient [N s/m] (default: the "
                            "vehicle preset's nominal damper)")
        s.add_argument("--transducer", metavar="NAME|FILE.toml",
                       help="electromagnetic transducer preset (ref-ballscrew) or TOML file "
                            "with a [transducer] table")
        g.add_argument("--load-resistance", type=number("Ohm", "nonnegative"), metavar="OHMS",
                       help="external load resistance R_e [Ohm] of the transducer")
    r = parser.add_argument_group("road (one of)")
    roads = r.add_mutually_exclusive_group(required=require_road)
    roads.add_argument("--road", type=road_class, metavar="CLASS",
                       help="ISO 8608 class A-H at its geometric mean Gd(n0)")
    roads.add_argument("--gd", type=number("m^3", "positive"), metavar="VALUE",
                       help="ISO 8608 displacement PSD Gd(n0) at n0 = 0.1 cycle/m [m^3]")
    roads.add_argument("--zuo2013-gr", type=number("m^3", "positive"), metavar="VALUE",
                       help="the seed paper's convention, q = 2 pi Gr V (e.g. 16e-7, 64e-7)")
    r.add_argument("--road-cutoff", type=number("rad/s", "nonnegative"), default=0.0,
                   metavar="RAD_S", help="low-frequency cutoff omega0 of the road [rad/s] "
                                         "(default 0)")
    v = parser.add_argument_group("speed (one of)")
    speeds = v.add_mutually_exclusive_group(required=require_speed)
    speeds.add_argument("--speed", type=number("m/s", "positive"), metavar="M_S",
                        help="vehicle speed [m/s]")
    speeds.add_argument("--speed-kmh", type=number("km/h", "positive"), metavar="KMH",
                        help="vehicle speed [km/h]")
    speeds.add_argument("--speed-mph", type=number("mph", "positive"), metavar="MPH",
                        help="vehicle speed [mph]")
    parser.add_argument("--weighting", choices=WEIGHTINGS, default="iso2631",
                        help="comfort weighting: exact ISO 2631-1 Wk or the seed's "
                             "Zuo-Nayfeh fit (default: iso2631)")


@dataclass(frozen=True)
class ModelInputs:
    """What the shared options resolve to."""

    vehicle: QuarterCar
    suspension: ViscousDamper | Transducer | None
    road: Road | None
    speed: float | None
    weighting: str


def resolve_road(args: argparse.Namespace) -> Road | None:
    """The road of ``--road``/``--gd``/``--zuo2013-gr`` (None if none was given)."""
    if args.road is not None:
        return Road.iso8608_class(args.road, cutoff=args.road_cutoff)
    if args.gd is not None:
        return Road.iso8608(args.gd, cutoff=args.road_cutoff)
    if args.zuo2013_gr is not None:
        return Road.zuo2013(args.zuo2013_gr, cutoff=args.road_cutoff)
    return None


def resolve_speed(args: argparse.Namespace) -> float | None:
    """The speed in m/s from ``--speed``/``--speed-kmh``/``--speed-mph``."""
    if args.speed is not None:
        return args.speed
    if args.speed_kmh is not None:
        return kmh(args.speed_kmh)
    if args.speed_mph is not None:
        return mph(args.speed_mph)
    return None


def resolve_suspension(args: argparse.Namespace, *, require_load: bool = True
                       ) -> ViscousDamper | Transducer:
    """The damper of ``--damping``, or the transducer of ``--transducer``/``--load-resistance``."""
    if getattr(args, "transducer", None):
        transducer = get_transducer(args.transducer)
        if args.load_resistance is not None:
            return transducer.with_load(args.load_resistance)
        if transducer.R_e is None and require_load:
            raise ParameterError(
                "--load-resistance is required with --transducer (R_e [Ohm], >= 0)"
            )
        return transducer
    if getattr(args, "load_resistance", None) is not None:
        raise ParameterError("--load-resistance needs --transducer")
    if getattr(args, "damping", None) is not None:
        return ViscousDamper(c=args.damping, name="viscous damper")
    if args.vehicle in DAMPER_PRESETS:
        return DAMPER_PRESETS[args.vehicle]
    raise ParameterError(
        f"--vehicle {args.vehicle!r} has no nominal damper: give --damping or --transducer"
    )


def resolve_model_inputs(args: argparse.Namespace, *, suspension: bool = True,
                         require_load: bool = True) -> ModelInputs:
    """Turn the shared options into library objects (validated)."""
    return ModelInputs(
        vehicle=get_vehicle(args.vehicle),
        suspension=resolve_suspension(args, require_load=require_load) if suspension else None,
        road=resolve_road(args),
        speed=resolve_speed(args),
        weighting=args.weighting,
    )


def describe_suspension(suspension: ViscousDamper | Transducer) -> dict[str, Any]:
    """Parameters of a suspension element for result files (SI units)."""
    if isinstance(suspension, Transducer):
        return {"type": "transducer", "name": suspension.name, "k_e": suspension.k_e,
                "k_t": suspension.k_t, "M": suspension.M, "lead": suspension.lead,
                "R": suspension.R, "R_e": suspension.R_e, "L": suspension.L,
                "J": suspension.J, "inertance": suspension.inertance,
                "c_p": suspension.c_p, "c_0": suspension.c_0}
    return {"type": "viscous_damper", "name": suspension.name, "c": suspension.c}


def print_json(obj: Any) -> None:
    """Print exactly one JSON object on stdout (non-finite numbers as strings)."""

    def clean(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    json.dump(clean(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")
