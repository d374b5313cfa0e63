"""The harvesting gap: the passive regenerative front against the harvest bound of the same
hardware.

Reference problem ``zuo2013-regen`` (the zuo2013-midsize quarter car, ISO 8608 class C,
60 mph, the ``ref-ballscrew`` transducer; variables R_e, lead, k2; objectives comfort,
handling, electrical power; 3 RMS stroke <= 80 mm). For every point of its front
(:func:`regenopt.optimize.solve_front`, NBI) the bound asks: with that point's lead and spring
and the controller free (any causal law driving the coil current), how much bus power can be
delivered at no worse comfort, handling and stroke? That is
:func:`regenopt.lmi.max_harvest_power` with the point's RMS comfort, tyre load and stroke as
caps (the harvest LMI); the gap is that power minus the point's R_e E[i²].

The inductance L = 2 mH of the transducer is neglected in the bound (``neglect_inductance``):
the L = 0 bound is still a bound for the hardware with L (docs/lmi.md, "Coil inductance").

Run ``python -m studies.harvest_gap --out docs/figures/harvest_gap`` (writes
``harvest_gap.png``, ``harvest_gap.csv`` with its sidecar JSON; ``--update docs/lmi.md``
rewrites the section "The harvesting gap" of that page with the table).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import RegenoptError
from ..io import replace_markdown_section, save_figure, write_csv
from ..lmi import harvest_plant, karnopp_power, max_harvest_power

__all__ = ["main", "gap_rows", "gap_figure", "gap_table", "GAP_COLUMNS", "PROBLEM"]

PROBLEM = "zuo2013-regen"

#: Columns of the gap table (CSV), in order.
GAP_COLUMNS = ("R_e", "lead", "k2", "comfort_weighted_rms_m_s2", "handling_rms",
               "stroke_rms_m", "power_electrical_W", "power_coil_loss_W",
               "bound_power_electrical_W",
               "bound_power_coil_loss_W", "gap_W", "bound_method", "bound_status")

#: The problem's constraint indices and the plant outputs whose RMS they limit.
_CAP_OUTPUT = {"stroke_rms_m": "stroke"}


def _caps(point: Any, problem: Any) -> dict[str, float]:
    """RMS caps of the bound at a front point: its comfort and handling, and the problem's
    limits (3 stroke_rms <= 0.08 m: stroke <= 0.0267 m; the bound may use that travel)."""
    caps = {"comfort_weighted": float(point.indices["comfort_weighted_rms_m_s2"]),
            "tyre_load_ratio": float(point.indices["handling_rms"])}
    for c in problem.constraints:
        if c.index not in _CAP_OUTPUT or c.upper is None or c.lower is not None:
            raise RegenoptError(f"harvest gap: constraint {c.describe()!r} is not an upper "
                                "limit on an RMS the bound can cap")
        caps[_CAP_OUTPUT[c.index]] = c.upper / c.factor
    return caps


def gap_rows(points: int = 20, *, progress: Any = None) -> tuple[list[dict[str, Any]], Any]:
    """The front of ``zuo2013-regen`` and, per point, the harvest bound of its hardware.

    Parameters
    ----------
    points : int
        Subproblems of the NBI front (>= 3).
    progress : callable, optional
        ``progress(k, n)`` after each bound.

    Returns
    -------
    rows : list of dict
        One per non-dominated front point, sorted by comfort: :data:`GAP_COLUMNS`.
    problem : DesignProblem
    """
    from ..optimize import get_problem, solve_front

    problem = get_problem(PROBLEM)
    front = solve_front(problem, method="nbi", points=points).nondominated()
    base = problem.suspension
    rows = []
    ordered = sorted(front.points, key=lambda p: p.indices["comfort_weighted_rms_m_s2"])
    for k, point in enumerate(ordered):
        design = point.design
        vehicle = dataclasses.replace(problem.vehicle, k2=float(design["k2"]))
        transducer = dataclasses.replace(base, M=2.0 * math.pi / float(design["lead"]))
        plant = harvest_plant(vehicle, transducer, problem.road, problem.speed,
                              weighting=problem.weighting, neglect_inductance=True)
        # scaled by the point's load as a damper (the L = 0 equivalent: stabilising)
        c_eq = dataclasses.replace(transducer, R_e=float(design["R_e"])).equivalent_damping
        c_v = np.asarray(plant.C)[plant.output_index("suspension_velocity")]
        top = max_harvest_power(plant, output_caps=_caps(point, problem),
                                initial_gain=-c_eq * c_v[None, :])
        passive_power = float(point.indices["power_electrical_W"])
        rows.append({"R_e": float(design["R_e"]), "lead": float(design["lead"]),
                     "k2": float(design["k2"]),
                     "comfort_weighted_rms_m_s2": float(point.indices[
                         "comfort_weighted_rms_m_s2"]),
                     "handling_rms": float(point.indices["handling_rms"]),
                     "stroke_rms_m": float(point.indices["stroke_rms_m"]),
                     "power_electrical_W": passive_power,
                     "power_coil_loss_W": float(point.indices["power_coil_loss_W"]),
                     "bound_power_electrical_W": top.power_electrical_W,
                     "bound_power_coil_loss_W": top.power_coil_loss_W,
                     "gap_W": top.power_electrical_W - passive_power,
                     "bound_method": top.method, "bound_status": top.status,
                     "karnopp_power_W": karnopp_power(plant)})
        if progress is not None:
            progress(k + 1, len(ordered))
    return rows, problem


def gap_figure(rows: Sequence[dict[str, Any]], *, title: str = "") -> Any:
    """Left: the passive regenerative front in comfort and handling, each point coloured by
    its electrical power. Right: electrical power of each front point and the bound of its
    hardware at the same comfort, handling and stroke limit, against comfort (markers only:
    the front is a surface in three objectives, its points are not ordered by comfort).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..indices import label_of, unit_of
    from ..plotting import label_axis, new_figure

    if not rows:
        raise RegenoptError("gap_figure() needs at least one row")
    comfort = np.array([r["comfort_weighted_rms_m_s2"] for r in rows])
    handling = np.array([r["handling_rms"] for r in rows])
    passive = np.array([r["power_electrical_W"] for r in rows])
    bound = np.array([r["bound_power_electrical_W"] for r in rows])
    fig, (ax, ax2) = new_figure(1, 2, width=5.6, height=4.4)
    sc = ax.scatter(comfort, handling, c=passive, cmap="viridis", s=22, zorder=2,
                    label="passive regenerative front (zuo2013-regen)")
    fig.colorbar(sc, ax=ax, location="top", shrink=0.85,
                 label=f"{label_of('power_electrical_W')} [W]")
    label_axis(ax, x=(label_of("comfort_weighted_rms_m_s2"),
                      unit_of("comfort_weighted_rms_m_s2")),
               y=(label_of("handling_rms"), unit_of("handling_rms")))
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    ax2.plot(comfort, passive, "o", ms=4, color="C0", label="passive load R_e (front point)")
    ax2.plot(comfort, bound, "D", ms=4, color="C3",
             label="bound: any controller, same lead and spring,\n"
                   "comfort, handling and stroke no worse")
    ax2.vlines(comfort, passive, bound, color="C3", alpha=0.35, lw=1.0)
    label_axis(ax2, x=(label_of("comfort_weighted_rms_m_s2"),
                       unit_of("comfort_weighted_rms_m_s2")),
               y=("mean electrical power to the bus", "W"))
    ax2.set_ylim(0.0, None)
    ax2.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def gap_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Markdown table of the gap (one row per front point)."""
    lines = ["| R_e [Ω] | lead [mm] | k2 [kN/m] | comfort [m/s²] | handling [-] | "
             "stroke [mm] | P_e passive [W] | coil loss passive [W] | P_bus bound [W] | "
             "coil loss at bound [W] | gap [W] | gap [%] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pct = 100.0 * r["gap_W"] / r["power_electrical_W"] if r["power_electrical_W"] > 0 \
            else math.inf
        lines.append(f"| {r['R_e']:.3g} | {1e3 * r['lead']:.2f} | {1e-3 * r['k2']:.2f} | "
                     f"{r['comfort_weighted_rms_m_s2']:.4f} | {r['handling_rms']:.4f} | "
                     f"{1e3 * r['stroke_rms_m']:.2f} | {r['power_electrical_W']:.2f} | "
                     f"{r['power_coil_loss_W']:.2f} | "
                     f"{r['bound_power_electrical_W']:.2f} | "
                     f"{r['bound_power_coil_loss_W']:.2f} | {r['gap_W']:.2f} | {pct:.0f} |")
    return lines


def _section(rows: Sequence[dict[str, Any]], points: int, seconds: float) -> str:
    gaps = [r["gap_W"] for r in rows]
    worst = max(rows, key=lambda r: r["gap_W"])
    return "\n".join([
        "## The harvesting gap",
        "",
        "Generated by `python -m studies.harvest_gap --out docs/figures/harvest_gap "
        f"--points {points} --update docs/lmi.md` ({seconds:.0f} s here). Every non-dominated "
        f"point of the `zuo2013-regen` front (NBI, {points} subproblems) against the "
        "harvest bound of the same hardware — its lead and spring, the `ref-ballscrew` coil, "
        "c_p and J, the controller free — at no worse comfort, handling and RMS stroke than "
        "the point's (the stroke capped at the problem's 80 mm / 3): "
        "`regenopt.lmi.max_harvest_power(plant, output_caps=...)`, the harvest LMI. The "
        "inductance (2 mH) is neglected in the bound, which still bounds the hardware with "
        "it (see \"Coil inductance\"). The gap is what a controller could add to the bus "
        f"over the passive load: {min(gaps):.1f}–{max(gaps):.1f} W along this front; "
        f"{sum(g < 1.0 for g in gaps)} of {len(gaps)} points are within 1 W of the bound. "
        f"The largest gap, {worst['gap_W']:.1f} W, is at R_e = {worst['R_e']:.3g} Ω (lead "
        f"{1e3 * worst['lead']:.1f} mm), a load small against the coil's R = 0.5 Ω, where "
        f"the passive load loses {worst['power_coil_loss_W']:.1f} W in the coil; the bound's "
        f"controller meets the same comfort, handling and stroke losing "
        f"{worst['bound_power_coil_loss_W']:.1f} W. With R_e >= 2 Ω (R_e/R >= 4) the gap is "
        f"at most {max([r['gap_W'] for r in rows if r['R_e'] >= 2.0], default=0.0):.1f} W: "
        "there the passive load is close to the best any controller of its hardware does.",
        "",
        "![harvest gap](figures/harvest_gap/harvest_gap.png)",
        "",
        *gap_table(rows),
        "",
    ])


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (``python -m studies.harvest_gap``)."""
    ap = argparse.ArgumentParser(prog="python -m studies.harvest_gap",
                                 description="The passive regenerative front of zuo2013-regen "
                                             "against the harvest bound of its hardware.")
    ap.add_argument("--points", type=int, default=20,
                    help="NBI subproblems of the front (default 20)")
    ap.add_argument("--out", metavar="DIR", help="write harvest_gap.png and harvest_gap.csv")
    ap.add_argument("--update", metavar="FILE.md",
                    help="rewrite the section 'The harvesting gap' of this Markdown file")
    args = ap.parse_args(argv)
    if args.points < 3:
        print(f"harvest_gap: error: --points must be >= 3; got {args.points}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        rows, problem = gap_rows(args.points, progress=lambda k, n: print(
            f"  bound {k}/{n}", file=sys.stderr))
    except RegenoptError as exc:
        print(f"harvest_gap: error: {exc}", file=sys.stderr)
        return 2
    seconds = time.perf_counter() - t0
    print("\n".join(gap_table(rows)))
    if args.out:
        out = Path(args.out)
        fig = gap_figure(rows, title=f"{PROBLEM}: {problem.road.describe()['label']}, 60 mph; "
                                     "passive front vs the harvest bound of each point's "
                                     "hardware")
        save_figure(fig, out / "harvest_gap.png")
        write_csv(out / "harvest_gap.csv", list(GAP_COLUMNS),
                  [[r[c] for c in GAP_COLUMNS] for r in rows],
                  provenance={"problem": problem.describe() if hasattr(problem, "describe")
                              else PROBLEM, "points": args.points,
                              "karnopp_power_W": rows[0]["karnopp_power_W"],
                              "bound": "regenopt.lmi.max_harvest_power with output_caps "
                                       "(comfort_weighted, tyre_load_ratio, stroke)",
                              "inductance": "neglected in the bound (L = 0 bound)"})
        print(f"wrote {out / 'harvest_gap.png'} and {out / 'harvest_gap.csv'}",
              file=sys.stderr)
    if args.update:
        replace_markdown_section(args.update, _section(rows, args.points, seconds))
        print(f"updated {args.update}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
