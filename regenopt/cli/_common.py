"""Options shared by the commands that take a vehicle, a suspension, a road and a speed.

``add_model_options`` declares them; ``resolve_model_inputs`` turns the parsed arguments into
library objects. Commands reuse both, so every command spells and checks them the same way.

Per-corner values: with ``add_model_options(parser, per_corner=True)`` the suspension options
also take one value per corner, ``--damping front=1200,rear=1000``; the argparse type
:func:`per_corner` parses that form for any option (it wraps the option's own type), and
:func:`corner_values` checks it against the vehicle (every corner given, none for a quarter
car). A command that does not ask for ``per_corner`` keeps its options exactly as they were.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
import sys
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Mapping

from ..argtypes import integer, number
from ..errors import ParameterError
from ..io import result_set
from ..params import (DAMPER_PRESETS, VEHICLE_PRESETS, FullCar, HalfCar, QuarterCar,
                      Transducer, ViscousDamper, get_transducer, get_vehicle)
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
    "CORNER_NAMES",
    "PerCorner",
    "per_corner",
    "corner_values",
    "vehicle_corners",
    "name_or_path",
    "warn",
    "result_output",
]


def road_class(text: str) -> str:
    """An argparse ``type`` for an ISO 8608 road class letter."""
    key = text.strip().upper()
    if key not in ISO8608_CLASSES:
        raise argparse.ArgumentTypeError(f"must be an ISO 8608 class A-H; got {text!r}")
    return key


#: The corner names a per-corner option value may use: the half car's corners (axles of the
#: full car, applying to both sides) and the full car's corners.
CORNER_NAMES: tuple[str, ...] = HalfCar.corner_names + FullCar.corner_names

_CORNER_FORM = re.compile(r"\s*[A-Za-z_][A-Za-z0-9_]*\s*=")


@dataclass(frozen=True)
class PerCorner:
    """An option value given per corner, e.g. ``--damping front=1200,rear=1000``.

    Attributes
    ----------
    items : tuple of (str, value)
        The corners and their parsed values, in the order given.
    text : str
        The text on the command line (for error messages).
    """

    items: tuple[tuple[str, Any], ...]
    text: str

    def as_dict(self) -> dict[str, Any]:
        """Corner -> value."""
        return dict(self.items)


def per_corner(parse: Callable[[str], Any],
               corners: tuple[str, ...] = CORNER_NAMES) -> Callable[[str], Any]:
    """An argparse ``type``: one value for every corner, or ``corner=value`` pairs.

    Parameters
    ----------
    parse : callable
        The argparse type of one value (e.g. ``number("N s/m", "nonnegative")``).
    corners : tuple of str
        The corner names allowed on the left of ``=``.

    Returns
    -------
    callable
        ``text -> value`` (``parse(text)``) when ``text`` does not start with ``name=``;
        otherwise ``text -> PerCorner`` with each value parsed by ``parse``. Whether every
        corner of the vehicle is given is checked later by :func:`corner_values` (the vehicle
        is not known while parsing). A file name that itself starts with ``name=`` is read as
        a corner's value: write it as ``./name=....toml``.

    Examples
    --------
    >>> damping = per_corner(number("N s/m", "nonnegative"))
    >>> damping("1388")
    1388.0
    >>> damping("front=1200, rear=1000").as_dict()
    {'front': 1200.0, 'rear': 1000.0}
    """
    allowed = ", ".join(corners)

    def parse_text(text: str) -> Any:
        if not _CORNER_FORM.match(text):
            return parse(text)
        items: list[tuple[str, Any]] = []
        for part in text.split(","):
            name, sep, value = (x.strip() for x in part.partition("="))
            if not sep or not name:
                raise argparse.ArgumentTypeError(
                    f"{part.strip()!r} in {text!r} is not corner=value; give one value for "
                    f"every corner or corner=value pairs separated by commas (corners: "
                    f"{allowed})")
            if name not in corners:
                raise argparse.ArgumentTypeError(
                    f"unknown corner {name!r} in {text!r}; corners: {allowed}")
            if name in dict(items):
                raise argparse.ArgumentTypeError(f"corner {name!r} is given twice in {text!r}")
            try:
                items.append((name, parse(value)))
            except argparse.ArgumentTypeError as exc:
                raise argparse.ArgumentTypeError(f"{name}={value}: {exc}") from None
        return PerCorner(tuple(items), text)

    parse_text.__name__ = f"{getattr(parse, '__name__', 'value')} or corner=value pairs"
    return parse_text


_per_corner_type = per_corner  # add_model_options' flag ``per_corner`` shadows the name


def name_or_path(text: str) -> str:
    """An argparse ``type`` for a preset name or a file path (not empty)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must be a preset name or a .toml file; got {text!r}")
    return text


def vehicle_corners(vehicle: Any) -> tuple[str, ...]:
    """The corners of ``vehicle``: ``("",)`` for a quarter car, ``("front", "rear")`` for a
    half car (the names :func:`regenopt.model.build_model` takes per corner)."""
    return tuple(getattr(vehicle, "corner_names", ("",)))


def corner_values(value: Any, vehicle: Any, option: str) -> dict[str, Any]:
    """The value of ``option`` at each corner of ``vehicle``.

    Parameters
    ----------
    value : object or PerCorner
        One value for every corner, or a :class:`PerCorner` from :func:`per_corner`.
    vehicle : QuarterCar or HalfCar
    option : str
        The option's name for messages (``"--damping"``).

    Returns
    -------
    dict
        Corner -> value, for every corner of :func:`vehicle_corners` (``""`` for a quarter car).

    Raises
    ------
    ParameterError
        For values per corner on a quarter car, or a corner of the vehicle that has no value.
    """
    corners = vehicle_corners(vehicle)
    if not isinstance(value, PerCorner):
        return {c: value for c in corners}
    if corners == ("",):
        name = getattr(vehicle, "name", "") or "this vehicle"
        raise ParameterError(
            f"{option} {value.text}: values per corner need a vehicle with corners (e.g. "
            f"--vehicle zuo2013-half-car); {name} is a quarter car with one corner: give one "
            f"value")
    given = value.as_dict()
    if set(corners) == set(FullCar.corner_names):
        # an axle's value applies to both of its sides unless a side is given itself
        for axle in ("front", "rear"):
            if axle in given:
                shared = given.pop(axle)
                for side in ("left", "right"):
                    given.setdefault(f"{axle}_{side}", shared)
    unknown = [c for c in given if c not in corners]
    if unknown:
        raise ParameterError(f"{option} {value.text}: unknown corner {unknown[0]!r}; corners: "
                             f"{', '.join(corners)}")
    missing = [c for c in corners if c not in given]
    if missing:
        pairs = ",".join(f"{c}=..." for c in corners)
        raise ParameterError(f"{option} {value.text}: no value for corner {missing[0]!r}; give "
                             f"{pairs} or one value for all corners")
    return {c: given[c] for c in corners}


def add_model_options(
    parser: argparse.ArgumentParser,
    *,
    suspension: bool = True,
    require_road: bool = True,
    require_speed: bool = True,
    per_corner: bool = False,
) -> None:
    """Declare the vehicle, suspension, road, speed and weighting options on ``parser``.

    With ``per_corner=True`` the suspension options (``--damping``, ``--transducer``,
    ``--load-resistance``) also take ``front=...,rear=...`` (see :func:`per_corner`); without
    it they take one value, as they always did.
    """
    g = parser.add_argument_group("vehicle and suspension")
    presets = f" ({', '.join(VEHICLE_PRESETS)})" if per_corner else ""
    g.add_argument("--vehicle", default="zuo2013-midsize", metavar="NAME|FILE.toml",
                   help=f"vehicle preset{presets} or TOML file with a [vehicle] table "
                        "(default: zuo2013-midsize)")
    if suspension:
        damping = number("N s/m", "nonnegative")
        load = number("Ohm", "nonnegative")
        device: Callable[[str], Any] | None = None
        axle = ""
        if per_corner:
            damping, load, device = (_per_corner_type(damping), _per_corner_type(load),
                                     _per_corner_type(name_or_path))
            axle = ("; or per axle: front=VALUE,rear=VALUE (a full car also takes "
                    "front_left=...,rear_right=...)")
        s = g.add_mutually_exclusive_group()
        s.add_argument("--damping", type=damping, metavar="N_s_per_m",
                       help="passive viscous damper coefficient [N s/m] (default: the "
                            f"vehicle preset's nominal damper){axle}")
        s.add_argument("--transducer", type=device, metavar="NAME|FILE.toml",
                       help="electromagnetic transducer preset (ref-ballscrew) or TOML file "
                            f"with a [transducer] table{axle}")
        g.add_argument("--load-resistance", type=load, metavar="OHMS",
                       help=f"external load resistance R_e [Ohm] of the transducer{axle}")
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

    vehicle: QuarterCar | HalfCar
    #: One element for every corner, or (half car, options given per axle) corner -> element.
    suspension: ViscousDamper | Transducer | dict[str, ViscousDamper | Transducer] | None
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


def resolve_suspension(args: argparse.Namespace, *, require_load: bool = True,
                       vehicle: QuarterCar | HalfCar | None = None
                       ) -> ViscousDamper | Transducer | dict[str, ViscousDamper | Transducer]:
    """The damper of ``--damping``, or the transducer of ``--transducer``/``--load-resistance``.

    One element for every corner, unless an option was given per corner (``front=...,
    rear=...``): then a dictionary corner -> element for every corner of ``vehicle`` (default:
    the vehicle of ``--vehicle``).
    """
    transducer = getattr(args, "transducer", None)
    load = getattr(args, "load_resistance", None)
    damping = getattr(args, "damping", None)
    given = (transducer, load, damping)
    if any(isinstance(v, PerCorner) for v in given) and vehicle is None:
        vehicle = get_vehicle(args.vehicle)
    per = any(isinstance(v, PerCorner) for v in given)
    if transducer:
        if not per:
            return _transducer_with_load(transducer, load, require_load, "")
        names = corner_values(transducer, vehicle, "--transducer")
        loads = corner_values(load, vehicle, "--load-resistance")
        return {c: _transducer_with_load(names[c], loads[c], require_load, c) for c in names}
    if load is not None:
        raise ParameterError("--load-resistance needs --transducer")
    if damping is not None:
        if not per:
            return ViscousDamper(c=damping, name="viscous damper")
        return {c: ViscousDamper(c=v, name="viscous damper")
                for c, v in corner_values(damping, vehicle, "--damping").items()}
    if args.vehicle in DAMPER_PRESETS:
        return DAMPER_PRESETS[args.vehicle]
    raise ParameterError(
        f"--vehicle {args.vehicle!r} has no nominal damper: give --damping or --transducer"
    )


def _transducer_with_load(name: str, load: float | None, require_load: bool,
                          corner: str) -> Transducer:
    """The transducer ``name`` with the load ``load`` [Ohm] (if given) at ``corner``."""
    transducer = get_transducer(name)
    if load is not None:
        return transducer.with_load(load)
    if transducer.R_e is None and require_load:
        where = f"; none for corner {corner}" if corner else ""
        raise ParameterError(
            f"--load-resistance is required with --transducer (R_e [Ohm], >= 0{where})"
        )
    return transducer


def resolve_model_inputs(args: argparse.Namespace, *, suspension: bool = True,
                         require_load: bool = True) -> ModelInputs:
    """Turn the shared options into library objects (validated)."""
    vehicle = get_vehicle(args.vehicle)
    road, speed = resolve_road(args), resolve_speed(args)
    if road is not None and speed is not None:
        try:
            road.intensity(speed)   # q from road x speed: refused here naming the options
        except ParameterError as exc:
            given = [f"{flag} {getattr(args, dest):g}" for flag, dest in _ROAD_SPEED_OPTIONS
                     if getattr(args, dest, None) is not None and dest != "road"]
            given += [f"--road {args.road}"] if getattr(args, "road", None) else []
            raise ParameterError(f"{' with '.join(given)}: {exc}") from None
    return ModelInputs(
        vehicle=vehicle,
        suspension=(resolve_suspension(args, require_load=require_load, vehicle=vehicle)
                    if suspension else None),
        road=road,
        speed=speed,
        weighting=args.weighting,
    )


#: The options that give the speed and the road roughness (flag, argparse dest).
_ROAD_SPEED_OPTIONS = (("--speed", "speed"), ("--speed-kmh", "speed_kmh"),
                       ("--speed-mph", "speed_mph"), ("--road", "road"), ("--gd", "gd"),
                       ("--zuo2013-gr", "zuo2013_gr"))


def describe_suspension(suspension: Any) -> dict[str, Any]:
    """Parameters of a suspension element for result files (SI units); for a mapping
    corner -> element, corner -> its parameters."""
    if isinstance(suspension, Mapping):
        return {c: describe_suspension(e) for c, e in suspension.items()}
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


def warn(command: str, result: dict[str, Any] | None, messages: Any) -> list[str]:
    """Report warnings the same way in every command.

    One line each on stderr, ``regenopt <command>: warning: ...``, and (when there are any and
    ``result`` is given) the list ``result["warnings"]`` of the JSON, extended without
    repeating a message. Returns the messages (duplicates removed, order kept).
    """
    lines = list(dict.fromkeys(str(m) for m in messages))
    if result is not None and lines:
        old = list(result.get("warnings") or [])
        result["warnings"] = old + [m for m in lines if m not in old]
    for line in lines:
        print(f"regenopt {command}: warning: {line}", file=sys.stderr)
    return lines


@contextlib.contextmanager
def result_output(args: argparse.Namespace) -> Iterator[None]:
    """The ``--out`` of a command as one result set, for the whole run of the command.

    A command declares what its ``--out`` is with ``set_defaults(out_kind=...)``:
    ``"folder"`` (a folder of files) or ``"file-or-stdout"`` (a CSV file and its sidecar, or
    ``-`` for standard output). Inside this context ``args.out`` is where the command
    writes: a fresh staging folder (or the file in it) of :func:`regenopt.io.result_set`,
    which becomes the ``--out`` given when the command returns and is removed when it fails
    or is interrupted (unchanged without ``--out`` or with ``--out -``). Messages name
    ``args.out_given``, the ``--out`` on the command line.

    Raises
    ------
    ParameterError
        For ``--out ''``, ``--out -`` where the command writes a folder, and what
        :func:`regenopt.io.result_set` refuses (a file for a folder, a folder of other files,
        a second writer).
    """
    kind = getattr(args, "out_kind", None)
    text = getattr(args, "out", None)
    args.out_given = text
    if kind is None or text is None:
        yield
        return
    command = " ".join(["regenopt", args.command] + ([args.study] if "study" in args else []))
    if text == "-":
        if kind != "file-or-stdout":
            raise ParameterError(f"--out -: {command} writes a folder of files, not standard "
                                 "output; give a folder" + (" (--json prints the result on "
                                                            "stdout)" if "json" in args else ""))
        yield
        return
    with result_set(text, command=command, single_file=kind != "folder",
                    label="--out") as staged:
        args.out = str(staged)
        try:
            yield
        finally:
            args.out = text


def add_quiet_option(parser: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress on stderr (warnings and errors are still printed)."""
    parser.add_argument("--quiet", action="store_true",
                        help="no progress on stderr (warnings and errors are still printed)")


class Progress:
    """Progress of a long command on stderr: a tqdm bar when stderr is a terminal, plain lines
    ``regenopt CMD: k/n text`` otherwise (at most about ten, plus every unusual status);
    nothing with ``quiet``.

    Call it as ``progress(done, total, text)``; ``say(message)`` prints one plain line.
    """

    def __init__(self, command: str, *, quiet: bool = False, unit: str = "points",
                 stream: Any = None) -> None:
        self.command, self.quiet, self.unit = command, quiet, unit
        self.stream = sys.stderr if stream is None else stream
        self._bar: Any = None
        self._last = -1
        self._use_bar = False
        if not quiet and getattr(self.stream, "isatty", lambda: False)():
            import importlib.util

            self._use_bar = importlib.util.find_spec("tqdm") is not None

    def say(self, message: str) -> None:
        if self.quiet:
            return
        line = f"regenopt {self.command}: {message}"
        if self._bar is not None:
            self._bar.write(line, file=self.stream)
        else:
            print(line, file=self.stream, flush=True)

    def __call__(self, done: int, total: int, text: str = "", *, unusual: bool = False) -> None:
        from . import raise_if_interrupted

        raise_if_interrupted()
        if self.quiet:
            return
        if self._use_bar:
            if self._bar is None:
                from tqdm import tqdm

                self._bar = tqdm(total=total, unit=f" {self.unit}", file=self.stream,
                                 desc=f"regenopt {self.command}", leave=True)
            self._bar.n = done
            if text:
                self._bar.set_postfix_str(text, refresh=False)
            self._bar.refresh()
            if done >= total:
                self._bar.close()
                self._bar = None
            return
        step = max(1, total // 10)
        if done == total or done // step != self._last or unusual:
            self._last = done // step
            tail = f" ({text})" if text else ""
            print(f"regenopt {self.command}: {done}/{total} {self.unit}{tail}", file=self.stream,
                  flush=True)
