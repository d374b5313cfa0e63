"""The H2-optimal active suspension as a bound on the passive and regenerative fronts.

Reference problem: the zuo2013-midsize quarter car on an ISO 8608 class C road at 60 mph,
exact ISO 2631-1 Wk comfort weighting. On the same comfort-handling axes:

* the passive front over (c, k2) and the regenerative front of the ``ref-ballscrew``
  transducer over (R_e, k2) (with its inductance, inerter J M² and parasitic damping), both
  by the optimiser (:func:`regenopt.optimize.solve_front`, NBI) and checked against a
  brute-force grid evaluated by :func:`regenopt.h2.evaluate` (non-dominated filter:
  :func:`regenopt.optimize.nondominated_mask`);
* the active bound: :func:`regenopt.lmi.active_front` on the plant with no passive damper.

Run ``python -m studies.active_bound --out out/active_bound`` (writes
``active_bound.png`` and ``active_bound.json`` through :mod:`regenopt.io`).

With ``--half-car`` the same comparison on the ``zuo2013-half-car`` (:func:`run_half_car`):
the half-car bound (actuators at both axles, comfort at the driver's seat, the wheelbase
delay as Padé preview states, docs/lmi.md) against a brute-force grid of passive half cars
over the front and rear dampers, on the axes driver's comfort and worst-axle handling
(``active_bound_half_car.png`` and ``.json``).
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

__all__ = ["main", "add_arguments", "run_study", "run_from_args", "optimised_front",
           "passive_front", "regenerative_front", "run_half_car"]

VEHICLE = "zuo2013-midsize"
TRANSDUCER = "ref-ballscrew"
ROAD_CLASS = "C"
SPEED_MPH = 60.0


#: Design-variable ranges of the fronts (both with the vehicle's masses and tyre).
C_RANGE = (100.0, 8000.0)  # passive damping c [N s/m]
R_E_RANGE = (0.05, 50.0)  # load resistance R_e [Ohm]
K2_RANGE = (5e3, 8e4)  # suspension spring k2 [N/m]

_AXES = ("comfort_weighted_rms_m_s2", "handling_rms")


def _problem(kind: str, speed: float, road: Road) -> Any:
    """The two-objective (comfort, handling) design problem of the optimiser."""
    from ..optimize import DesignProblem, Objective, Variable

    car = get_vehicle(VEHICLE)
    if kind == "passive":
        suspension: Any = DAMPER_PRESETS[VEHICLE]
        first = Variable(name="c", lower=C_RANGE[0], upper=C_RANGE[1], log=True)
    else:
        suspension = get_transducer(TRANSDUCER).with_load(1.0)  # R_e is a variable
        first = Variable(name="R_e", lower=R_E_RANGE[0], upper=R_E_RANGE[1], log=True)
    return DesignProblem(
        name=f"active-bound-{kind}", vehicle=car, suspension=suspension, road=road,
        speed=speed, weighting="iso2631",
        variables=(first, Variable(name="k2", lower=K2_RANGE[0], upper=K2_RANGE[1], log=True)),
        objectives=(Objective(index=_AXES[0], sense="min", reference=2.0),
                    Objective(index=_AXES[1], sense="min", reference=1.0)),
    )


def optimised_front(kind: str, points: int, speed: float, road: Road
                    ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Passive (c, k2) or regenerative (R_e, k2) front by the optimiser (NBI, IPOPT).

    Returns the non-dominated points (design and every index, sorted by comfort) and the
    failed subproblems (never plotted).
    """
    from ..optimize import solve_front

    front = solve_front(_problem(kind, speed, road), method="nbi", points=points)
    rows = [{**p.design, **{k: v for k, v in p.indices.items()}, "status": p.status}
            for p in front.nondominated().points]
    rows.sort(key=lambda r: (r[_AXES[0]], r[_AXES[1]]))
    print(f"  {kind} front (optimiser, NBI): {len(rows)} points, {len(front.failed)} failed",
          file=sys.stderr)
    return rows, [f.as_dict() for f in front.failed]


def _non_dominated(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows not dominated in (comfort, handling), by the optimiser's filter, sorted."""
    from ..optimize import nondominated_mask

    keep = nondominated_mask(np.array([[r[_AXES[0]], r[_AXES[1]]] for r in rows]))
    return sorted((r for r, k in zip(rows, keep) if k), key=lambda r: (r[_AXES[0]], r[_AXES[1]]))


def _grid(values_a: np.ndarray, values_b: np.ndarray, evaluate_one: Any, what: str
          ) -> list[dict[str, Any]]:
    rows = []
    total = len(values_a) * len(values_b)
    for i, a in enumerate(values_a):
        for b in values_b:
            rows.append(evaluate_one(float(a), float(b)))
        if (i + 1) % max(1, len(values_a) // 4) == 0 or i + 1 == len(values_a):
            print(f"  {what} grid: {(i + 1) * len(values_b)}/{total} designs", file=sys.stderr)
    return rows


def passive_front(n: int, speed: float, road: Road) -> list[dict[str, Any]]:
    """Brute-force check: non-dominated designs of an n x (2n/3) grid over c and k2."""
    car = get_vehicle(VEHICLE)

    def one(c: float, k2: float) -> dict[str, Any]:
        p = evaluate(dataclasses.replace(car, k2=k2), DAMPER_PRESETS[VEHICLE].__class__(c=c),
                     road, speed)
        return {"c": c, "k2": k2, **p.indices()}

    return _non_dominated(_grid(np.geomspace(*C_RANGE, n),
                                np.geomspace(*K2_RANGE, max(n * 2 // 3, 2)), one, "passive"))


def regenerative_front(n: int, speed: float, road: Road) -> list[dict[str, Any]]:
    """Brute-force check: non-dominated ref-ballscrew designs over R_e and k2."""
    car = get_vehicle(VEHICLE)
    transducer = get_transducer(TRANSDUCER)

    def one(r_e: float, k2: float) -> dict[str, Any]:
        p = evaluate(dataclasses.replace(car, k2=k2), transducer.with_load(r_e), road, speed)
        return {"R_e": r_e, "k2": k2, **p.indices()}

    return _non_dominated(_grid(np.geomspace(*R_E_RANGE, n),
                                np.geomspace(*K2_RANGE, max(n * 2 // 3, 2)), one,
                                "regenerative"))


def _gap(front: list[dict[str, Any]], grid: list[dict[str, Any]]) -> float:
    """Largest relative handling excess of the optimiser front over the grid front, at equal
    comfort (linear interpolation in the grid front) [-]; < 0 means the optimiser is better."""
    gx = np.array([r[_AXES[0]] for r in grid])
    gy = np.array([r[_AXES[1]] for r in grid])
    worst = -np.inf
    for r in front:
        if gx[0] <= r[_AXES[0]] <= gx[-1]:
            worst = max(worst, r[_AXES[1]] / float(np.interp(r[_AXES[0]], gx, gy)) - 1.0)
    return float(worst)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the study's options (the sweep options are those of ``regenopt bound``)."""
    from ..argtypes import integer, number
    from ..lmi import add_sweep_options

    parser.add_argument("--out", default="out/active_bound", metavar="DIR",
                        help="output folder (default out/active_bound)")
    parser.add_argument("--front-points", type=integer(2), default=30, metavar="N",
                        help="subproblems of each optimiser front (NBI; default 30)")
    parser.add_argument("--grid", type=integer(0), default=36, metavar="N",
                        help="grid points per design variable of the brute-force check of "
                             "the fronts (default 36, k2 gets 2/3 of them; 0: no check)")
    add_sweep_options(parser, points=40)
    parser.add_argument("--half-car", action="store_true",
                        help="the half-car comparison instead (zuo2013-half-car: the bound "
                             "against a grid of passive front/rear dampers; --grid N points "
                             "per damper)")
    parser.add_argument("--force-limit", type=number("N", "nonnegative"), default=None,
                        metavar="N",
                        help="also draw the bound under this RMS actuator force limit [N] "
                             "(default: the nominal passive damper's RMS force; 0: none)")


def run_study(out: str | Path, *, grid: int = 36, points: int = 40,
              handling_ratio: tuple[float, float] = (3e-3, 5.0), stroke_weight: float = 1e-3,
              force_weight: float = 1e-3, force_limit: float | None = None,
              front_points: int = 30) -> dict[str, Any]:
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
    passive, passive_failed = optimised_front("passive", front_points, speed, road)
    regen, regen_failed = optimised_front("regenerative", front_points, speed, road)
    passive_grid = passive_front(grid, speed, road) if grid else []
    regen_grid = regenerative_front(grid, speed, road) if grid else []

    def xy(rows: list[dict[str, Any]]) -> list[tuple[float, float]]:
        return [(r["comfort_weighted_rms_m_s2"], r["handling_rms"]) for r in rows]

    fig = bound_figure(
        bound, annotate_every=max(1, len(bound) // 6),
        fronts={"passive front (c, k2; optimiser)": xy(passive),
                f"regenerative front ({TRANSDUCER}: R_e, k2; optimiser)": xy(regen)},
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
        weighting="iso2631", grid=grid, front_points=front_points,
        front_method="regenopt.optimize.solve_front, NBI (IPOPT)",
        ranges={"c_N_s_m": C_RANGE, "R_e_Ohm": R_E_RANGE, "k2_N_m": K2_RANGE},
        passive_front=passive, regenerative_front=regen,
        passive_failed=passive_failed, regenerative_failed=regen_failed,
        passive_grid_front=passive_grid, regenerative_grid_front=regen_grid,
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
            "force_limit_N": limit, "passive": passive, "passive_grid": passive_grid,
            "regenerative_grid": regen_grid, "failed": passive_failed + regen_failed,
            "regenerative": regen, "nominal": nominal, "road_power_W": road_power,
            "road_intensity_q": road.intensity(speed)}


HALF_CAR = "zuo2013-half-car"


def run_half_car(out: str | Path, *, grid: int = 16, points: int = 12,
                 handling_ratio: tuple[float, float] = (3e-3, 5.0), stroke_weight: float = 1e-3,
                 force_weight: float = 1e-3) -> dict[str, Any]:
    """The half-car bound against passive half cars; writes ``active_bound_half_car.png`` and
    ``.json`` in ``out``.

    Returns
    -------
    dict
        ``figure``, ``json``, ``bound`` (ActiveDesign tuple), ``passive`` (non-dominated grid
        rows: c_front, c_rear and the flat indices), ``nominal`` (flat indices of the preset's
        damper at both axles), ``axes``, ``pade_error``, ``dominated`` (passive front points
        dominated by a bound point).
    """
    from ..lmi import half_car_weight_sweep, bound_axes

    road = Road.iso8608_class(ROAD_CLASS)
    speed = mph(SPEED_MPH)
    car = get_vehicle(HALF_CAR)
    plant = active_plant(car, road, speed, damping=0.0)
    weights = half_car_weight_sweep(points, handling_ratio=tuple(handling_ratio),
                                    stroke=stroke_weight, force=force_weight,
                                    comfort_at=("driver",))
    bound = active_front(plant, weights)
    axes = bound_axes(bound[0])
    damper = DAMPER_PRESETS[HALF_CAR]
    nominal = evaluate(car, damper, road, speed).flat()
    rows = []
    if grid:
        values = np.geomspace(*C_RANGE, grid)
        for cf in values:
            for cr in values:
                perf = evaluate(car, {"front": damper.__class__(c=float(cf)),
                                      "rear": damper.__class__(c=float(cr))}, road, speed)
                rows.append({"c_front": float(cf), "c_rear": float(cr), **perf.flat()})
        print(f"  passive half-car grid: {len(rows)} designs", file=sys.stderr)
    from ..optimize import nondominated_mask

    passive = []
    if rows:
        keep = nondominated_mask(np.array([[r[axes[0]], r[axes[1]]] for r in rows]))
        passive = sorted((r for r, k in zip(rows, keep) if k), key=lambda r: r[axes[0]])
    pts = [(d.indices[axes[0]], d.indices[axes[1]]) for d in bound]
    dominated = sum(any(a <= r[axes[0]] and b <= r[axes[1]] for a, b in pts) for r in passive)
    record = front_record(bound, plant)
    fig = bound_figure(
        bound, annotate_every=max(1, len(bound) // 6),
        fronts={"passive half car (c front, c rear; grid)":
                [(r[axes[0]], r[axes[1]]) for r in passive]} if passive else None,
        markers={f"nominal passive car (c = {damper.c:g} N s/m)":
                 (nominal[axes[0]], nominal[axes[1]])},
        title=f"{HALF_CAR}, ISO 8608 class {ROAD_CLASS}, {SPEED_MPH:g} mph, exact Wk at the "
              f"driver's seat; bound: actuators at both axles, wheelbase delay as Padé order "
              f"{record['pade_order']} (preview)",
    )
    png = save_figure(fig, Path(out) / "active_bound_half_car.png")
    js = write_json(Path(out) / "active_bound_half_car.json", provenance(
        study="active_bound_half_car", vehicle=HALF_CAR, road=road.describe(),
        speed_m_s=speed, weighting="iso2631", grid=grid, c_range_N_s_m=C_RANGE,
        axes=list(axes), passive_grid_front=passive, nominal_passive=nominal,
        active_bound=record))
    return {"figure": png, "json": js, "bound": bound, "passive": passive, "nominal": nominal,
            "axes": axes, "pade_error": record["pade_error"], "dominated": dominated,
            "pade_order": record["pade_order"]}


def _run_half_car_from_args(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    res = run_half_car(args.out, grid=args.grid, points=args.points,
                       handling_ratio=tuple(args.handling_ratio),
                       stroke_weight=args.stroke_weight, force_weight=args.force_weight)
    c_key, h_key = res["axes"]
    print("\n".join(bound_table(res["bound"])))
    err = res["pade_error"]
    print(f"Padé order {res['pade_order']}, error on the passive reference design "
          f"{err['max_rel_error']:.1e} ({err['worst']})")
    nom = res["nominal"]
    print(f"nominal passive: {c_key} {nom[c_key]:.4f}, {h_key} {nom[h_key]:.4f}")
    better = [d for d in res["bound"]
              if d.indices[c_key] <= nom[c_key] and d.indices[h_key] <= nom[h_key]]
    print(f"bound points dominating the nominal passive car: {len(better)}/{len(res['bound'])}")
    if res["passive"]:
        print(f"passive grid front points dominated by a computed bound point: "
              f"{res['dominated']}/{len(res['passive'])}")
    print(f"wrote {res['figure']} and {res['json']} in {time.perf_counter() - start:.1f} s")
    return 0


def run_from_args(args: argparse.Namespace) -> int:
    """Run the study with parsed arguments and print its numbers."""
    if getattr(args, "half_car", False):
        return _run_half_car_from_args(args)
    start = time.perf_counter()
    res = run_study(args.out, grid=args.grid, points=args.points,
                    handling_ratio=tuple(args.handling_ratio),
                    stroke_weight=args.stroke_weight, force_weight=args.force_weight,
                    force_limit=args.force_limit, front_points=args.front_points)
    passive, regen, nominal = res["passive"], res["regenerative"], res["nominal"]
    print(f"road power input k1 q / 2 = {res['road_power_W']:.2f} W per corner "
          f"(q = {res['road_intensity_q']:.4e} m^2/s)")
    print("\n".join(bound_table(res["bound"])))
    for label, rows, grid_rows in (("passive", passive, res["passive_grid"]),
                                   ("regenerative", regen, res["regenerative_grid"])):
        if grid_rows:
            print(f"{label} grid check: {len(grid_rows)} non-dominated grid points; optimiser "
                  f"front handling vs grid front at equal comfort: at most "
                  f"{100 * _gap(rows, grid_rows):+.2f} %")
    for r in res["failed"]:
        print(f"failed front subproblem (not plotted): {r['label']} status {r['status']}")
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
        for label, rows in (("passive", passive), ("regenerative", regen),
                            ("passive grid", res["passive_grid"]),
                            ("regenerative grid", res["regenerative_grid"])):
            if not rows:
                continue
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
    from ..argtypes import OneLineParser

    parser = OneLineParser(prog="python -m studies.active_bound",
                            description=main.__doc__.split("\n")[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run_from_args(args)
    except RegenoptError as exc:
        print(f"active_bound: error: {exc}", file=sys.stderr)
        return 2
