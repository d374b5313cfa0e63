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
from typing import Any, Sequence

import numpy as np

from ..analytic import ideal_quarter_car
from ..h2 import evaluate
from ..io import provenance, save_figure, write_json
from ..lmi import (active_front, active_plant, bound_figure, bound_table, front_record,
                   weight_sweep)
from ..params import DAMPER_PRESETS, get_transducer, get_vehicle
from ..road import Road
from ..units import mph

__all__ = ["main", "passive_front", "regenerative_front"]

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


def main(argv: Sequence[str] | None = None) -> int:
    """Passive and regenerative fronts and the active bound of the reference problem."""
    parser = argparse.ArgumentParser(prog="python -m studies.active_bound",
                                     description=main.__doc__)
    parser.add_argument("--out", default="results/active_bound", help="output folder")
    parser.add_argument("--grid", type=int, default=36,
                        help="grid points per design variable of the brute-force fronts")
    parser.add_argument("--points", type=int, default=16, help="points on the active bound")
    parser.add_argument("--handling-ratio", type=float, nargs=2, default=(3e-3, 5.0),
                        metavar=("LO", "HI"), help="range of handling/comfort weight ratios")
    parser.add_argument("--stroke-weight", type=float, default=1e-3)
    parser.add_argument("--force-weight", type=float, default=1e-3)
    args = parser.parse_args(argv)

    start = time.perf_counter()
    road = Road.iso8608_class(ROAD_CLASS)
    speed = mph(SPEED_MPH)
    car = get_vehicle(VEHICLE)
    passive = passive_front(args.grid, speed, road)
    regen = regenerative_front(args.grid, speed, road)
    nominal = evaluate(car, DAMPER_PRESETS[VEHICLE], road, speed)

    plant = active_plant(car, road, speed, damping=0.0)
    weights = weight_sweep(args.points, handling_ratio=tuple(args.handling_ratio), stroke=args.stroke_weight,
                           force=args.force_weight)
    bound = active_front(plant, weights, progress=lambda k, n, d: print(
        f"  active bound: {k}/{n} ({d.status}, {d.passes} pass)", file=sys.stderr)
        if k % 4 == 0 or k == n else None)

    xy = lambda rows: [(r["comfort_weighted_rms_m_s2"], r["handling_rms"]) for r in rows]  # noqa: E731
    fig = bound_figure(
        bound,
        fronts={"passive front (c, k2 grid)": xy(passive),
                f"regenerative front ({TRANSDUCER}: R_e, k2 grid)": xy(regen)},
        markers={"nominal passive car (c = 1388 N s/m)":
                 (nominal.comfort_weighted_rms_m_s2, nominal.handling_rms)},
        title=f"{VEHICLE} quarter car, ISO 8608 class {ROAD_CLASS}, {SPEED_MPH:g} mph, exact Wk, "
              f"per corner; bound: no passive damper, weights stroke {args.stroke_weight:g}, "
              f"force {args.force_weight:g}",
    )
    png = save_figure(fig, f"{args.out}/active_bound.png")
    record = provenance(
        study="active_bound",
        vehicle=dataclasses.asdict(car),
        transducer=dataclasses.asdict(get_transducer(TRANSDUCER)),
        road=road.describe(), road_intensity_q=road.intensity(speed), speed_m_s=speed,
        weighting="iso2631", grid=args.grid,
        passive_front=passive, regenerative_front=regen,
        nominal_passive=nominal.as_dict(),
        active_bound=front_record(bound, plant),
    )
    js = write_json(f"{args.out}/active_bound.json", record)

    # Karnopp: the road's mean power input is k1 q / 2 whatever the suspension
    road_power = ideal_quarter_car(car, DAMPER_PRESETS[VEHICLE].c,
                                   road.intensity(speed))["power_mechanical_W"]
    print(f"road power input k1 q / 2 = {road_power:.2f} W per corner "
          f"(q = {road.intensity(speed):.4e} m^2/s)")
    print("\n".join(bound_table(bound)))
    print(f"passive front: {len(passive)} points, comfort {passive[0]['comfort_weighted_rms_m_s2']:.4f}"
          f"..{passive[-1]['comfort_weighted_rms_m_s2']:.4f} m/s^2, handling "
          f"{passive[-1]['handling_rms']:.4f}..{passive[0]['handling_rms']:.4f}")
    print(f"regenerative front: {len(regen)} points, comfort "
          f"{regen[0]['comfort_weighted_rms_m_s2']:.4f}..{regen[-1]['comfort_weighted_rms_m_s2']:.4f}"
          f" m/s^2, handling {regen[-1]['handling_rms']:.4f}..{regen[0]['handling_rms']:.4f}")
    print(f"nominal passive: comfort {nominal.comfort_weighted_rms_m_s2:.4f} m/s^2, handling "
          f"{nominal.handling_rms:.4f}, stroke {1e3 * nominal.stroke_rms_m:.2f} mm")
    print(f"wrote {png} and {js} in {time.perf_counter() - start:.1f} s")
    return 0
