"""Robust vs nominal Pareto front of ``docs/formats/problem-robust.toml`` (issue 13, item 5).

The robust problem: the zuo2013-regen hardware (mid-size car, ref-ballscrew, ISO 8608 class C
at 60 mph; variables R_e, lead, k2) with the tyre stiffness k1 at 0.9/1.0/1.1 x nominal and the
body mass m2 at 362.7 kg or 462.7 kg (six scenarios, weights multiplied); maximise the mean
electrical power, minimise the worst Wk-weighted RMS body acceleration, 3 x the worst RMS stroke
<= 80 mm. The nominal problem: the same with the nominal indices (the nominal car is one of
the scenarios).

Two panels: (a) the nominal objectives — the nominal front and the robust designs evaluated
on the nominal car (no better than the nominal front: the cost of robustness at nominal);
(b) the robust objectives — the robust front and the nominal designs evaluated over the
scenarios (no better than the robust front, where they keep its worst-case stroke limit).

Run ``python -m studies.robust_front`` (writes ``docs/figures/robust_front/``: the figure,
``robust_front.csv`` with one row per design of either front and ``robust_front.json``, the
provenance with the scenarios), or ``--points N --out DIR``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Sequence

from regenopt.io import provenance, save_figure, write_csv
from regenopt.optimize import load_problem, solve_front
from regenopt.plotting import label_axis, new_figure

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "docs" / "formats" / "problem-robust.toml"
OUT = ROOT / "docs" / "figures" / "robust_front"

POWER, COMFORT, STROKE = "power_electrical_W", "comfort_weighted_rms_m_s2", "stroke_rms_m"
ROBUST = {POWER: f"{POWER}_mean", COMFORT: f"{COMFORT}_worst", STROKE: f"{STROKE}_worst"}
COLUMNS = ("front", "label", "R_e", "lead", "k2", POWER, COMFORT, STROKE, ROBUST[POWER],
           ROBUST[COMFORT], ROBUST[STROKE], "robust_feasible")


def nominal_problem(robust):
    """The robust problem with its statistics replaced by the nominal indices."""
    return dataclasses.replace(
        robust, uncertain=(), name="zuo2013-regen-nominal",
        objectives=tuple(dataclasses.replace(o, index=o.base_index) for o in robust.objectives),
        constraints=tuple(dataclasses.replace(c, index=c.base_index)
                          for c in robust.constraints))


def compute(points: int) -> tuple[list[list], dict, dict]:
    """Both fronts, every design evaluated nominally and over the scenarios; the rows, the
    provenance (no timings: the result files change only when the results do) and the solve
    times [s] of each front."""
    robust = load_problem(PROBLEM)
    nominal = nominal_problem(robust)
    rows = []
    timing = {}
    for name, problem in (("nominal", nominal), ("robust", robust)):
        t0 = time.perf_counter()
        front = solve_front(problem, points=points).nondominated()
        timing[name] = time.perf_counter() - t0
        for p in front.points:
            values = robust.evaluate_design(p.design)  # nominal and robust indices
            feasible = 3.0 * values[ROBUST[STROKE]] <= 0.08 * (1 + 1e-6)
            rows.append([name, p.label, p.design["R_e"], p.design["lead"], p.design["k2"],
                         *(values[k] for k in (POWER, COMFORT, STROKE)),
                         *(values[ROBUST[k]] for k in (POWER, COMFORT, STROKE)),
                         bool(feasible)])
    info = provenance(kind="robust_front", problem=robust.describe(),
                      nominal_problem=nominal.describe(), points=points)
    return rows, info, timing


def figure(rows: list[list]):
    fig, axes = new_figure(1, 2, width=5.2, height=4.0)
    col = {name: k for k, name in enumerate(COLUMNS)}
    for ax, (x, y), title in ((axes[0], (POWER, COMFORT), "(a) at the nominal car"),
                              (axes[1], (ROBUST[POWER], ROBUST[COMFORT]),
                               "(b) over the 6 scenarios")):
        for name, style in (("nominal", dict(color="tab:blue", marker="o")),
                            ("robust", dict(color="tab:red", marker="s"))):
            pts = sorted((r[col[x]], r[col[y]], r[col["robust_feasible"]]) for r in rows
                         if r[0] == name)
            own = (name == "nominal") == (ax is axes[0])
            # markers only: a line between the points would be a chord of the front
            ax.plot([p[0] for p in pts], [p[1] for p in pts], ls="none",
                    ms=5 if own else 6, mfc=style["color"] if own else "none",
                    color=style["color"], marker=style["marker"],
                    label=f"{name} front" + ("" if own else " designs"))
            if name == "nominal" and ax is axes[1]:
                bad = [p for p in pts if not p[2]]
                if bad:
                    ax.plot([p[0] for p in bad], [p[1] for p in bad], "x", color="k", ms=7,
                            label="violates the worst-case stroke limit")
        label_axis(ax, x=("mean electrical power" if ax is axes[1] else "electrical power",
                          "W"),
                   y=("worst Wk-weighted RMS acceleration" if ax is axes[1]
                      else "Wk-weighted RMS acceleration", "m/s^2"))
        ax.set_title(title)
        ax.legend(loc="best", fontsize=8)
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.robust_front",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--points", type=int, default=12,
                        help="subproblems of each front (default 12)")
    parser.add_argument("--out", type=Path, default=OUT, help=f"output folder (default {OUT})")
    args = parser.parse_args(argv)
    if args.points < 2:
        parser.error(f"--points must be >= 2; got {args.points}")
    rows, info, seconds = compute(args.points)
    write_csv(args.out / "robust_front.csv", COLUMNS, rows, provenance=info)
    save_figure(figure(rows), args.out / "robust_front.png", dpi=130)
    for name in ("nominal", "robust"):
        best = min(r[6 if name == "nominal" else 9] for r in rows if r[0] == name)
        print(f"{name} front: {sum(r[0] == name for r in rows)} points, "
              f"{seconds[name]:.1f} s, best comfort "
              f"{'(nominal)' if name == 'nominal' else '(worst case)'} {best:.4f} m/s^2")
    print(f"wrote {args.out / 'robust_front.png'} and robust_front.csv/.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
