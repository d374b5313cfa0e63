"""The H2-optimal active suspension as a bound on the passive and regenerative fronts.

Reference problem: the zuo2013-midsize quarter car on an ISO 8608 class C road at 60 mph,
exact ISO 2631-1 Wk comfort weighting. On the same comfort-handling axes:

* the passive front: non-dominated designs of a brute-force grid over (c, k2), each
  evaluated by :func:`regenopt.h2.evaluate`;
* the regenerative front: the ``ref-ballscrew`` transducer over (R_e, k2) (with its
  inductance, inerter J M² and parasitic damping);
* the active bound: :func:`regenopt.lmi.active_front` on the plant with no passive damper.

Run ``python -m studies.active_bound --out results/active_bound`` (writes
``active_bound.png`` and ``active_bound.json`` through :mod:`regenopt.io`).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..analytic import ideal_quarter_car
from ..errors import RegenoptError
from ..h2 import evaluate
from ..io import provenance, save_figure, write_json
from ..lmi import (active_front, active_plant, bound_figure, bound_table, front_record,
                   weight_sweep)
from ..params import DAMPER_PRESETS, get_transducer, get_vehicle
from ..road import Road
from ..units import mph

__all__ = ["main", "add_arguments", "run_study", "run_from_args", "passive_front",
           "regenerative_front"]

VEHICLE = "zuo2013-midsize"
TRANSDUCER = "ref-ballscrew"
ROAD_CLASS = "C"
SPEED_MPH = 60.0


def _non_dominated(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows not dominated in (comfort, handling), both minimised, sorted by comfort.

    A private stand-in until the optimiser's front object (issue 4) is on main.
    """
    ordered = sorted(rows, key=lambda r: (r["comfort_weighted_rms_m_s2"], r["handling_rms"]))
    out, best = [], np.inf
    for row in ordered:
        if row["handling_rms"] < best:
            best = row["handling_rms"]
            out.append(row)
    return out


def _grid(values_a: np.ndarray, values_b: np.ndarray, evaluate_one: Any, what: str
          ) -> list[dict[str, Any]]:
    rows = []
    total = len(values_a) * len(values_b)
    for i, a in enumerate(values_a):
        for b in values_b:
            rows.append(evaluate_one(float(a), float(b)))
        if (i + 1) % max(1, len(values_a) // 4) == 0 or i + 1 == len(values_a):
            print(f"  {what}: {(i + 1) * len(values_b)}/{total} designs", file=sys.stderr)
    return rows


def passive_front(n: int, speed: float, road: Road) -> list[dict[str, Any]]:
    """Non-dominated passive designs of an n x n grid over c [N s/m] and k2 [N/m]."""
    car = get_vehicle(VEHICLE)

    def one(c: float, k2: float) -> dict[str, Any]:
        p = evaluate(dataclasses.replace(car, k2=k2), DAMPER_PRESETS[VEHICLE].__class__(c=c),
                     road, speed)
        return {"c": c, "k2": k2, **p.indices()}

    return _non_dominated(_grid(np.geomspace(100.0, 8000.0, n),
                                np.geomspace(5e3, 8e4, max(n * 2 // 3, 2)), one, "passive"))


def regenerative_front(n: int, speed: float, road: Road) -> list[dict[str, Any]]:
    """Non-dominated ref-ballscrew designs of an n x n grid over R_e [Ohm] and k2 [N/m]."""
    car = get_vehicle(VEHICLE)
    transducer = get_transducer(TRANSDUCER)

    def one(r_e: float, k2: float) -> dict[str, Any]:
        p = evaluate(dataclasses.replace(car, k2=k2), transducer.with_load(r_e), road, speed)
        return {"R_e": r_e, "k2": k2, **p.indices()}

    return _non_dominated(_grid(np.geomspace(0.05, 50.0, n),
                                np.geomspace(5e3, 8e4, max(n * 2 // 3, 2)), one,
                                "regenerative"))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the study's options (the sweep options are those of ``regenopt bound``)."""
    from ..cli._common import number
    from ..cli.bound import add_sweep_options, integer

    parser.add_argument("--out", default="results/active_bound", metavar="DIR",
                        help="output folder (default results/active_bound)")
    parser.add_argument("--grid", type=integer(2), default=36, metavar="N",
                        help="grid points per design variable of the brute-force fronts "
                             "(default 36; k2 gets 2/3 of them)")
    add_sweep_options(parser, points=40)
    parser.add_argument("--force-limit", type=number("N", "nonnegative"), default=None,
                        metavar="N",
                        help="also draw the bound under this RMS actuator force limit [N] "
                             "(default: the nominal passive damper's RMS force; 0: none)")


def run_study(out: str | Path, *, grid: int = 36, points: int = 40,
              handling_ratio: tuple[float, float] = (3e-3, 5.0), stroke_weight: float = 1e-3,
              force_weight: float = 1e-3, force_limit: float | None = None
              ) -> dict[str, Any]:
    """Compute the fronts and the bound, write ``active_bound.png`` and ``.json`` in ``out``.

    Returns
    -------
    dict
        ``figure`` and ``json`` paths, ``bound`` (ActiveDesign tuple), ``passive`` and
        ``regenerative`` front rows, ``nominal`` (Performance) and ``road_power_W`` [W].
    """
    road = Road.iso8608_class(ROAD_CLASS)
    speed = mph(SPEED_MPH)
    car = get_vehicle(VEHICLE)
    plant = active_plant(car, road, speed, damping=0.0)
    weights = weight_sweep(points, handling_ratio=tuple(handling_ratio), stroke=stroke_weight,
                           force=force_weight)
    bound = active_front(plant, weights, progress=lambda k, n, d: print(
        f"  active bound: {k}/{n} ({d.status}, {d.passes} pass)", file=sys.stderr)
        if k % 4 == 0 or k == n else None)
    nominal = evaluate(car, DAMPER_PRESETS[VEHICLE], road, speed)
    limit = nominal.force_rms_N if force_limit is None else force_limit
    limited: tuple = ()
    if limit > 0:  # the same sweep with no force weight and the RMS force capped
        capped = [dataclasses.replace(w, force=0.0) for w in weights]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            solved = active_front(plant, capped, force_rms_max=limit, on_inaccurate="warn")
        limited = tuple(d for d in solved if d.accurate)
        print(f"  force-limited bound: {len(limited)}/{len(solved)} accurate points "
              f"(RMS force <= {limit:.0f} N)", file=sys.stderr)
    passive = passive_front(grid, speed, road)
    regen = regenerative_front(grid, speed, road)

    def xy(rows: list[dict[str, Any]]) -> list[tuple[float, float]]:
        return [(r["comfort_weighted_rms_m_s2"], r["handling_rms"]) for r in rows]

    fig = bound_figure(
        bound, annotate_every=max(1, len(bound) // 6),
        fronts={"passive front (c, k2 grid)": xy(passive),
                f"regenerative front ({TRANSDUCER}: R_e, k2 grid)": xy(regen)},
        markers={"nominal passive car (c = 1388 N s/m)":
                 (nominal.comfort_weighted_rms_m_s2, nominal.handling_rms)},
        limited={f"active bound, RMS force <= {limit:.0f} N (the nominal damper's)": limited}
        if limited else None,
        title=f"{VEHICLE} quarter car, ISO 8608 class {ROAD_CLASS}, {SPEED_MPH:g} mph, "
              f"exact Wk, per corner; bound: no passive damper, weights stroke "
              f"{stroke_weight:g}, force {force_weight:g}",
    )
    png = save_figure(fig, Path(out) / "active_bound.png")
    record = provenance(
        study="active_bound",
        vehicle=dataclasses.asdict(car),
        transducer=dataclasses.asdict(get_transducer(TRANSDUCER)),
        road=road.describe(), road_intensity_q=road.intensity(speed), speed_m_s=speed,
        weighting="iso2631", grid=grid,
        passive_front=passive, regenerative_front=regen,
        nominal_passive=nominal.as_dict(),
        active_bound=front_record(bound, plant),
        force_limited_bound=(front_record(limited, plant) | {"force_rms_max_N": limit}
                             if limited else None),
    )
    js = write_json(Path(out) / "active_bound.json", record)
    # Karnopp: the road's mean power input is k1 q / 2 whatever the suspension
    road_power = ideal_quarter_car(car, DAMPER_PRESETS[VEHICLE].c,
                                   road.intensity(speed))["power_mechanical_W"]
    return {"figure": png, "json": js, "bound": bound, "limited": limited,
            "force_limit_N": limit, "passive": passive,
            "regenerative": regen, "nominal": nominal, "road_power_W": road_power,
            "road_intensity_q": road.intensity(speed)}


def run_from_args(args: argparse.Namespace) -> int:
    """Run the study with parsed arguments and print its numbers."""
    start = time.perf_counter()
    res = run_study(args.out, grid=args.grid, points=args.points,
                    handling_ratio=tuple(args.handling_ratio),
                    stroke_weight=args.stroke_weight, force_weight=args.force_weight,
                    force_limit=args.force_limit)
    passive, regen, nominal = res["passive"], res["regenerative"], res["nominal"]
    print(f"road power input k1 q / 2 = {res['road_power_W']:.2f} W per corner "
          f"(q = {res['road_intensity_q']:.4e} m^2/s)")
    print("\n".join(bound_table(res["bound"])))
    for label, rows in (("passive", passive), ("regenerative", regen)):
        print(f"{label} front: {len(rows)} points, comfort "
              f"{rows[0]['comfort_weighted_rms_m_s2']:.4f}.."
              f"{rows[-1]['comfort_weighted_rms_m_s2']:.4f} m/s^2, handling "
              f"{rows[-1]['handling_rms']:.4f}..{rows[0]['handling_rms']:.4f}")
    if res["limited"]:
        lim = res["limited"]
        c = [d.indices["comfort_weighted_rms_m_s2"] for d in lim]
        h = [d.indices["handling_rms"] for d in lim]
        print(f"force-limited bound (RMS force <= {res['force_limit_N']:.1f} N): {len(lim)} "
              f"points, comfort {min(c):.4f}..{max(c):.4f} m/s^2, handling "
              f"{min(h):.4f}..{max(h):.4f}, mean actuator power "
              f"{min(d.actuator_power_W for d in lim):.3f}.."
              f"{max(d.actuator_power_W for d in lim):.3f} W")
    for what, designs in (("bound", res["bound"]),
                          (f"force-limited bound (<= {res['force_limit_N']:.0f} N)",
                           res["limited"])):
        if not designs:
            continue
        pts = [(d.indices["comfort_weighted_rms_m_s2"], d.indices["handling_rms"])
               for d in designs]
        for label, rows in (("passive", passive), ("regenerative", regen)):
            hit = sum(any(a <= r["comfort_weighted_rms_m_s2"] and b <= r["handling_rms"]
                          for a, b in pts) for r in rows)
            print(f"{label} front points dominated by a computed {what} point: "
                  f"{hit}/{len(rows)}")
    better = [d for d in res["limited"]
              if d.indices["comfort_weighted_rms_m_s2"] <= nominal.comfort_weighted_rms_m_s2
              and d.indices["handling_rms"] <= nominal.handling_rms]
    if better:
        print(f"nominal passive car dominated by {len(better)} force-limited bound points, "
              f"RMS stroke {1e3 * min(d.indices['stroke_rms_m'] for d in better):.2f}.."
              f"{1e3 * max(d.indices['stroke_rms_m'] for d in better):.2f} mm")
    print(f"nominal passive: comfort {nominal.comfort_weighted_rms_m_s2:.4f} m/s^2, handling "
          f"{nominal.handling_rms:.4f}, stroke {1e3 * nominal.stroke_rms_m:.2f} mm")
    print(f"wrote {res['figure']} and {res['json']} in {time.perf_counter() - start:.1f} s")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Passive and regenerative fronts and the active bound of the reference problem.

    Returns the exit status (2 with a one-line message for bad input or a failed solve).
    """
    from ..cli import _OneLineParser

    parser = _OneLineParser(prog="python -m studies.active_bound",
                            description=main.__doc__.split("\n")[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run_from_args(args)
    except RegenoptError as exc:
        print(f"active_bound: error: {exc}", file=sys.stderr)
        return 2
