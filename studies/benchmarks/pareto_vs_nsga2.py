"""Benchmark: derivative-based Pareto front (CasADi/IPOPT) against pymoo's NSGA-II.

On the reference problem ``zuo2013-regen`` (three objectives), in one run on one machine:

* regenopt fronts (``solve_front``) with every scalarisation at the same number of points,
  both covariance formulations of the NLP, with and without warm starts;
* NSGA-II (pymoo, population = number of front points) snapshotted at several budgets of
  model evaluations (one evaluation = :func:`regenopt.h2.evaluate` of one design, i.e. one
  Lyapunov solve and all indices);

reporting hypervolume (reference point of the problem), model evaluations and wall time. Each
NSGA-II run is one seeded optimisation that records its feasible non-dominated set when the
evaluation counter passes each budget, which is what a run stopped at that budget returns.
NSGA-II is a stochastic method: its hypervolume at a budget differs from seed to seed, so it
is run once per seed of ``--seeds`` and reported as min / median / max over the seeds (the
seeds named), and the ratios against regenopt (hypervolume, wall time) with the same spread.
regenopt's fronts are deterministic (the same hypervolume in every run); only their wall
times vary with the machine's load.

How regenopt counts model evaluations: every IPOPT callback that evaluates the model or its
derivatives (constraint function, its Jacobian, the Hessian of the Lagrangian, plus the
objective and its gradient when the objective contains indices), and one per numeric
cross-check of a front point. ``points_evaluated`` (trial designs, i.e. constraint-function
calls) is reported too.

Run (needs the ``bench`` extra: ``pip install pymoo``)::

    python -m studies.benchmarks.pareto_vs_nsga2 --points 100 --budgets 5000 10000 20000 50000 \
        --seeds 1 2 3 4 5

Results print as Markdown tables and are written to ``--out`` (JSON and CSV, through
:mod:`regenopt.io`); ``--update docs/benchmarks.md`` also rewrites the tables of its section
"Pareto front vs NSGA-II" (through :func:`regenopt.io.replace_markdown_section`; the prose
subsections after the tables are kept as they are).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from typing import Any, Sequence

import numpy as np

from regenopt.h2 import evaluate
from regenopt.io import provenance, replace_markdown_section, write_csv, write_json
from regenopt.optimize import ScalarisedNLP, get_problem, hypervolume, nondominated_mask, solve_front
from regenopt.optimize.problem import DesignProblem


def _design_metrics(problem: DesignProblem, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimised objectives and constraint values (<= 0 feasible) of box position ``u``."""
    design = {v.name: float(v.from_unit(float(uk))) for v, uk in zip(problem.variables, u)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        perf = evaluate(problem.vehicle_for(design), problem.suspension_for(design),
                        problem.road, problem.speed, weighting=problem.weighting).indices()
    f = np.array([o.sign * perf[o.index] for o in problem.objectives])
    g = []
    for c in problem.constraints:
        value = c.factor * perf[c.index]
        if c.upper is not None:
            g.append(value - c.upper)
        if c.lower is not None:
            g.append(c.lower - value)
    return f, np.array(g)


def _pymoo_hv(F: np.ndarray, ref: np.ndarray) -> float:
    """Second opinion on the hypervolume: pymoo's own indicator (independent code)."""
    from pymoo.indicators.hv import HV

    return float(HV(ref_point=ref)(np.asarray(F, dtype=float))) if len(F) else 0.0


def run_nsga2(problem: DesignProblem, *, pop_size: int, budgets: Sequence[int], seed: int,
              progress: bool = True) -> list[dict[str, Any]]:
    """One seeded NSGA-II run; hypervolume, evaluations and time at each budget."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback
    from pymoo.core.problem import ElementwiseProblem
    from pymoo.optimize import minimize

    n_con = sum((c.upper is not None) + (c.lower is not None) for c in problem.constraints)
    ref = np.array([o.sign * o.reference for o in problem.objectives])

    class Reference(ElementwiseProblem):
        def __init__(self) -> None:
            super().__init__(n_var=len(problem.variables), n_obj=len(problem.objectives),
                             n_ieq_constr=n_con, xl=0.0, xu=1.0)

        def _evaluate(self, x: np.ndarray, out: dict, *args: Any, **kwargs: Any) -> None:
            f, g = _design_metrics(problem, x)
            out["F"] = f
            out["G"] = g

    rows: list[dict[str, Any]] = []
    pending = sorted(budgets)
    t0 = time.perf_counter()
    c0 = time.process_time()

    class Snapshot(Callback):
        def notify(self, algorithm: Any) -> None:
            n_eval = algorithm.evaluator.n_eval
            while pending and n_eval >= pending[0]:
                budget = pending.pop(0)
                pop = algorithm.pop
                F = pop.get("F")
                CV = pop.get("CV").ravel()
                feas = F[CV <= 0.0]
                nd = feas[nondominated_mask(feas)] if len(feas) else feas
                rows.append({
                    "method": "NSGA-II (pymoo)", "seed": seed, "budget": budget, "points": int(len(nd)),
                    "hypervolume": hypervolume(nd, ref) if len(nd) else 0.0,
                    "hypervolume_pymoo": _pymoo_hv(nd, ref),
                    "model_evaluations": int(n_eval), "points_evaluated": int(n_eval),
                    "seconds": time.perf_counter() - t0,
                    "cpu_seconds": time.process_time() - c0, "failed": 0,
                })
                if progress:
                    r = rows[-1]
                    print(f"  NSGA-II seed {seed}, {budget} evaluations: HV {r['hypervolume']:.4f}, "
                          f"{r['seconds']:.1f} s", file=sys.stderr)

    minimize(Reference(), NSGA2(pop_size=pop_size), ("n_eval", max(budgets)), seed=seed,
             callback=Snapshot(), verbose=False)
    return rows


def _front_row(problem: DesignProblem, *, points: int, method: str, formulation: str,
               warm_start: bool, eliminate_filter: bool = False, workers: int = 1
               ) -> dict[str, Any]:
    """One timed front (the NLP build included); CPU time of both processes with
    ``workers=2``."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    nlp = ScalarisedNLP(problem, formulation=formulation, eliminate_filter=eliminate_filter)
    front = solve_front(problem, method=method, points=points, nlp=nlp,
                        warm_start=warm_start, workers=workers)
    seconds = time.perf_counter() - t0
    parallel = front.statistics["parallel"]
    cpu_seconds = time.process_time() - c0 + parallel.get("child_cpu_seconds", 0.0)
    nd = front.nondominated()
    ref = np.array([o.sign * o.reference for o in problem.objectives])
    return {
        "hypervolume_pymoo": _pymoo_hv(nd.minimised(), ref),
        "method": f"regenopt {method}" + ("" if warm_start else " (cold starts)")
                  + ("" if formulation == "lyapunov" else f" [{formulation}]")
                  + (" [filter covariance eliminated]" if eliminate_filter else "")
                  + (f", {workers} workers" if workers > 1 else ""),
        "budget": points, "points": len(nd), "hypervolume": nd.hypervolume(),
        "model_evaluations": front.statistics["model_evaluations"],
        "points_evaluated": front.statistics["points_evaluated"],
        "seconds": seconds, "cpu_seconds": cpu_seconds, "failed": len(front.failed),
        "iterations": front.statistics["iterations"], "parallel": parallel,
        "feasible": _all_feasible(problem, front),
    }


def _all_feasible(problem: DesignProblem, front: Any) -> bool:
    """Whether every point of ``front`` meets every constraint on the numeric path (the
    solver's slack, 1e-6 relative)."""
    for p in front.points:
        for c in problem.constraints:
            value = c.factor * p.indices[c.index]
            slack = 1e-6 * max(1.0, abs(value))
            if (c.upper is not None and value > c.upper + slack) or (
                    c.lower is not None and value < c.lower - slack):
                return False
    return True


def run_regenopt(problem: DesignProblem, *, points: int, method: str, formulation: str,
                 warm_start: bool, repeats: int, eliminate_filter: bool = False,
                 workers: int = 1) -> dict[str, Any]:
    """Best-of-``repeats`` wall time of a front (the NLP build included in the time); the
    row also lists every repeat's wall time (``all_seconds``)."""
    best = None
    times: list[float] = []
    for _ in range(repeats):
        row = _front_row(problem, points=points, method=method, formulation=formulation,
                         warm_start=warm_start, eliminate_filter=eliminate_filter,
                         workers=workers)
        times.append(row["seconds"])
        if best is None or row["seconds"] < best["seconds"]:
            best = row
    best["all_seconds"] = times  # type: ignore[index]
    return best  # type: ignore[return-value]


def interleaved_workers(problem: DesignProblem, *, points: int, repeats: int
                        ) -> dict[str, Any]:
    """The ``nbi`` front serially (``workers=1``, the baseline) and with ``workers=2``,
    alternately ``repeats`` times each, so that both see the same load; per repeat the
    ratio of their wall times, and the load average before each pair."""
    serial: list[dict[str, Any]] = []
    parallel: list[dict[str, Any]] = []
    loads: list[float] = []
    for _ in range(repeats):
        loads.append(os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"))
        serial.append(_front_row(problem, points=points, method="nbi",
                                 formulation="lyapunov", warm_start=True))
        parallel.append(_front_row(problem, points=points, method="nbi",
                                   formulation="lyapunov", warm_start=True, workers=2))
    loads.append(os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"))
    ratio = [p["seconds"] / s["seconds"] for s, p in zip(serial, parallel)]
    return {
        "repeats": repeats, "load_average": loads,
        "serial_seconds": [r["seconds"] for r in serial],
        "serial_cpu_seconds": [r["cpu_seconds"] for r in serial],
        "workers2_seconds": [r["seconds"] for r in parallel],
        "workers2_cpu_seconds": [r["cpu_seconds"] for r in parallel],
        "ratio_workers2_to_serial": ratio,
        "fork_seconds": [r["parallel"].get("fork_seconds") for r in parallel],
        "transfer_seconds": [r["parallel"].get("transfer_seconds") for r in parallel],
        "wait_seconds": [r["parallel"].get("wait_seconds") for r in parallel],
        "serial_hypervolume": serial[0]["hypervolume"],
        "workers2_hypervolume": [r["hypervolume"] for r in parallel],
        "serial_points": serial[0]["points"],
        "workers2_points": [r["points"] for r in parallel],
        "all_feasible": all(r["feasible"] for r in serial + parallel),
    }


def workers_markdown(w: dict[str, Any]) -> str:
    """The interleaved serial / two-worker timing as a Markdown table (min / median / max
    over the repeats)."""
    def mmm(values: Sequence[float], fmt: str = ".3f") -> str:
        lo, med, hi = _spread(values)
        return f"{lo:{fmt}} / {med:{fmt}} / {hi:{fmt}}"

    hv = w["workers2_hypervolume"]
    rel = max(abs(h / w["serial_hypervolume"] - 1.0) for h in hv)
    loads = ", ".join(f"{v:.2f}" for v in w["load_average"])
    return "\n".join([
        f"`regenopt nbi`, {w['repeats']} repeats each, serial and two-worker fronts "
        f"alternately (load average before each pair and at the end: {loads}); "
        "min / median / max:",
        "",
        "| front | wall time [s] | CPU time [s] (both processes) | points | hypervolume |",
        "|---|---:|---:|---:|---:|",
        f"| serial (`workers=1`, as main) | {mmm(w['serial_seconds'])} | "
        f"{mmm(w['serial_cpu_seconds'])} | {w['serial_points']} | "
        f"{w['serial_hypervolume']:.6f} |",
        f"| two continuation paths (`workers=2`) | {mmm(w['workers2_seconds'])} | "
        f"{mmm(w['workers2_cpu_seconds'])} | {min(w['workers2_points'])}-"
        f"{max(w['workers2_points'])} | {min(hv):.6f} (relative difference <= {rel:.1e}) |",
        "",
        f"Ratio of the wall times, two workers / serial, same pair: "
        f"{mmm(w['ratio_workers2_to_serial'])}; fork to child start "
        f"{mmm([1e3 * v for v in w['fork_seconds']], '.1f')} ms, result transfer "
        f"{mmm([1e3 * v for v in w['transfer_seconds']], '.1f')} ms; every point of every "
        f"front feasible: {'yes' if w['all_feasible'] else 'NO'}.",
    ])


def markdown(rows: list[dict[str, Any]]) -> str:
    """The results as a Markdown table (one row per regenopt run and per NSGA-II seed and
    budget)."""
    head = ("| run | points on front | hypervolume | model evaluations | trial designs "
            "| wall time [s] | CPU time [s] | failed |\n|---|---:|---:|---:|---:|---:|---:|---:|")
    lines = [head]
    for r in rows:
        name = r["method"] + (f" seed {r['seed']} @ {r['budget']} evals"
                              if r["method"].startswith("NSGA") else "")
        lines.append(f"| {name} | {r['points']} | {r['hypervolume']:.4f} | "
                     f"{r['model_evaluations']} | {r['points_evaluated']} | "
                     f"{r['seconds']:.2f} | {r['cpu_seconds']:.2f} | {r['failed']} |")
    return "\n".join(lines)


def _spread(values: Sequence[float]) -> tuple[float, float, float]:
    """(min, median, max) of ``values``."""
    v = np.asarray(values, dtype=float)
    return float(v.min()), float(np.median(v)), float(v.max())


def nsga2_spread(rows: list[dict[str, Any]], reference: dict[str, Any] | None
                 ) -> list[dict[str, Any]]:
    """Per budget: min / median / max over the NSGA-II seeds of the hypervolume and wall time,
    and of the ratios against the ``reference`` regenopt row (its hypervolume divided by
    NSGA-II's; NSGA-II's wall time divided by the reference's best wall time and by its
    slowest repeat)."""
    out = []
    nsga = [r for r in rows if r["method"].startswith("NSGA")]
    for budget in sorted({r["budget"] for r in nsga}):
        at = [r for r in nsga if r["budget"] == budget]
        entry: dict[str, Any] = {
            "budget": budget, "seeds": [r["seed"] for r in at],
            "hypervolume": _spread([r["hypervolume"] for r in at]),
            "seconds": _spread([r["seconds"] for r in at]),
            "model_evaluations": _spread([r["model_evaluations"] for r in at]),
        }
        if reference is not None:
            slowest = max(reference.get("all_seconds", [reference["seconds"]]))
            entry["hypervolume_ratio"] = _spread([reference["hypervolume"] / r["hypervolume"]
                                                  for r in at])
            entry["time_ratio"] = _spread([r["seconds"] / reference["seconds"] for r in at])
            entry["time_ratio_slowest_repeat"] = _spread([r["seconds"] / slowest for r in at])
            entry["evaluation_ratio"] = _spread([r["model_evaluations"]
                                                 / reference["model_evaluations"] for r in at])
        out.append(entry)
    return out


def spread_markdown(spread: list[dict[str, Any]], reference_name: str = "regenopt nbi") -> str:
    """The NSGA-II spread over seeds (and the ratios against ``reference_name``) as a
    Markdown table; every cell is ``median (min-max)``."""
    def cell(t: tuple[float, float, float], fmt: str) -> str:
        lo, med, hi = t
        return f"{med:{fmt}} ({lo:{fmt}}-{hi:{fmt}})"

    lines = ["| NSGA-II budget [evals] | seeds | hypervolume | wall time [s] "
             f"| hypervolume ratio {reference_name} / NSGA-II "
             f"| wall-time ratio NSGA-II / {reference_name} (best; slowest repeat) |",
             "|---:|---|---:|---:|---:|---:|"]
    for e in spread:
        seeds = ", ".join(str(s) for s in e["seeds"])
        ratio = (cell(e["hypervolume_ratio"], ".4f") if "hypervolume_ratio" in e else "-")
        times = (f"{cell(e['time_ratio'], '.1f')}; {cell(e['time_ratio_slowest_repeat'], '.1f')}"
                 if "time_ratio" in e else "-")
        lines.append(f"| {e['budget']} | {seeds} | {cell(e['hypervolume'], '.4f')} | "
                     f"{cell(e['seconds'], '.2f')} | {ratio} | {times} |")
    return "\n".join(lines)


SECTION = "## Pareto front vs NSGA-II"
_TABLES_START = "<!-- pareto_vs_nsga2 tables: written by the benchmark, do not edit -->"
_TABLES_END = "<!-- end of pareto_vs_nsga2 tables -->"


def update_section(path: str, rows: list[dict[str, Any]], table: str, spread_table: str,
                   args: argparse.Namespace, extra: str = "") -> None:
    """Replace the generated tables (between the two markers) of the section ``SECTION`` of
    ``path``, keeping its prose; the whole section is written back through
    :func:`regenopt.io.replace_markdown_section`."""
    import platform
    import re
    from pathlib import Path

    import casadi

    text = Path(path).read_text(encoding="utf-8")
    m = re.search(rf"^{re.escape(SECTION)}\n.*?(?=^## |\Z)", text, re.S | re.M)
    if m is None or _TABLES_START not in m.group(0) or _TABLES_END not in m.group(0):
        raise SystemExit(f"{path}: no section {SECTION!r} with the table markers "
                         f"{_TABLES_START!r} ... {_TABLES_END!r}")
    section = m.group(0)
    head, rest = section.split(_TABLES_START, 1)
    _, tail = rest.split(_TABLES_END, 1)
    try:
        from importlib.metadata import version
        pymoo_version = version("pymoo")
    except Exception:  # pragma: no cover - pymoo is needed to get here
        pymoo_version = "?"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    generated = (
        f"{_TABLES_START}\n"
        f"Run of {time.strftime('%Y-%m-%d', time.gmtime())}: {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, CasADi {casadi.__version__}, "
        f"pymoo {pymoo_version}, load average {load:.2f} at the end; `--points {args.points} "
        f"--budgets {' '.join(map(str, args.budgets))} --seeds "
        f"{' '.join(map(str, args.seeds))} --repeats {args.repeats}`.\n\n"
        f"{table}\n\n"
        "NSGA-II over its seeds, and the ratios against `regenopt nbi` (the same front in "
        "every run: its hypervolume does not vary; its wall time is the best of its repeats, "
        "and in brackets against the slowest repeat); each cell is median (min-max) over the "
        "seeds:\n\n"
        f"{spread_table}\n"
        + (f"\n{extra}\n" if extra else "")
        + f"{_TABLES_END}")
    replace_markdown_section(path, head + generated + tail)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="zuo2013-regen")
    parser.add_argument("--points", type=int, default=100)
    parser.add_argument("--budgets", type=int, nargs="+", default=[5000, 10000, 20000, 50000])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5],
                        help="one NSGA-II run per seed (default 1 2 3 4 5)")
    parser.add_argument("--repeats", type=int, default=5,
                        help="regenopt runs per variant; the fastest is reported (the main "
                             "nbi front is repeated again after NSGA-II)")
    parser.add_argument("--methods", nargs="+",
                        default=["nbi", "nbi-equality", "epsilon", "weighted"])
    parser.add_argument("--no-variants", action="store_true",
                        help="skip the cold-start and 'solve' formulation variants")
    parser.add_argument("--no-workers", action="store_true",
                        help="skip the two-worker front (solve_front(workers=2)) and its "
                             "interleaved timing against the serial front")
    parser.add_argument("--eliminated", action="store_true",
                        help="also the nbi front with formulation='eliminated' (its compiled "
                             "derivatives cached: compiled once, untimed) serially and with "
                             "two workers, and NSGA-II against the two-worker one")
    parser.add_argument("--out", default="out/benchmarks/pareto_vs_nsga2")
    parser.add_argument("--update", metavar="FILE.md",
                        help="rewrite the tables of the section 'Pareto front vs NSGA-II' of "
                             "this Markdown file (e.g. docs/benchmarks.md)")
    args = parser.parse_args(argv)

    problem = get_problem(args.problem)
    rows: list[dict[str, Any]] = []
    for method in args.methods:
        print(f"regenopt {method} ...", file=sys.stderr)
        rows.append(run_regenopt(problem, points=args.points, method=method,
                                 formulation="lyapunov", warm_start=True,
                                 repeats=args.repeats))
    two = None
    if "nbi" in args.methods and not args.no_workers:
        print("regenopt nbi, 2 workers ...", file=sys.stderr)
        two = len(rows)
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="lyapunov", warm_start=True,
                                 repeats=args.repeats, workers=2))
    fast = None
    if args.eliminated:
        print("regenopt nbi [eliminated] (compiling its derivatives once) ...", file=sys.stderr)
        ScalarisedNLP(problem, formulation="eliminated")     # the compile, not timed
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="eliminated", warm_start=True,
                                 repeats=args.repeats))
        fast = len(rows)
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="eliminated", warm_start=True,
                                 repeats=args.repeats, workers=2))
    if not args.no_variants:
        print("regenopt nbi variants ...", file=sys.stderr)
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="lyapunov", warm_start=False, repeats=1))
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="lyapunov", warm_start=True, repeats=args.repeats,
                                 eliminate_filter=True))
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="solve", warm_start=True, repeats=1))
    for seed in args.seeds:
        print(f"NSGA-II, population {args.points}, seed {seed} ...", file=sys.stderr)
        rows += run_nsga2(problem, pop_size=args.points, budgets=args.budgets, seed=seed)
    # time the main front again after NSGA-II, so that a load spike from other jobs during
    # the first repeats does not decide its best-of time
    if "nbi" in args.methods:
        print("regenopt nbi again ...", file=sys.stderr)
        first = rows[args.methods.index("nbi")]
        again = run_regenopt(problem, points=args.points, method="nbi", formulation="lyapunov",
                             warm_start=True, repeats=args.repeats)
        times = first["all_seconds"] + again["all_seconds"]
        if again["seconds"] < first["seconds"]:
            rows[args.methods.index("nbi")] = again
        rows[args.methods.index("nbi")]["all_seconds"] = times
    workers_table = ""
    workers = None
    two_spread: list[dict[str, Any]] = []
    if two is not None:
        print("regenopt nbi, 2 workers again ...", file=sys.stderr)
        again = run_regenopt(problem, points=args.points, method="nbi", formulation="lyapunov",
                             warm_start=True, repeats=args.repeats, workers=2)
        times = rows[two]["all_seconds"] + again["all_seconds"]
        if again["seconds"] < rows[two]["seconds"]:
            rows[two] = again
        rows[two]["all_seconds"] = times
        print("regenopt nbi, serial and 2 workers alternately ...", file=sys.stderr)
        workers = interleaved_workers(problem, points=args.points, repeats=args.repeats)
        two_spread = nsga2_spread(rows, rows[two])
        workers_table = (workers_markdown(workers) + "\n\nNSGA-II against `regenopt nbi, 2 "
                         "workers` (as above):\n\n"
                         + spread_markdown(two_spread, "regenopt nbi, 2 workers"))

    if fast is not None:
        name = "regenopt nbi [eliminated], 2 workers"
        workers_table += (("\n\n" if workers_table else "") + f"NSGA-II against `{name}` "
                          "(as above):\n\n" + spread_markdown(nsga2_spread(rows, rows[fast]),
                                                              name))
    table = markdown(rows)
    reference = rows[args.methods.index("nbi")] if "nbi" in args.methods else None
    spread = nsga2_spread(rows, reference)
    spread_table = spread_markdown(spread)
    print(table)
    print()
    print(spread_table)
    if workers_table:
        print()
        print(workers_table)
    for r in rows:
        if abs(r["hypervolume"] - r["hypervolume_pymoo"]) > 1e-9 * max(1.0, r["hypervolume"]):
            print(f"warning: hypervolume {r['hypervolume']} differs from pymoo's "
                  f"{r['hypervolume_pymoo']} ({r['method']})", file=sys.stderr)
    header = ["method", "seed", "budget", "points", "hypervolume", "hypervolume_pymoo",
              "model_evaluations",
              "points_evaluated", "seconds", "cpu_seconds", "failed"]
    meta = provenance(
        benchmark="pareto_vs_nsga2", problem=problem.describe(), seeds=args.seeds,
        points=args.points, budgets=args.budgets, cpu_count=os.cpu_count(),
        road_convention=problem.road.convention,
        road_intensity_q=problem.road.intensity(problem.speed),
    )
    write_json(f"{args.out}.json", {**meta, "rows": rows, "nsga2_spread": spread,
                                    "workers": workers, "nsga2_spread_workers2": two_spread,
                                    "workers_table_markdown": workers_table,
                                    "table_markdown": table,
                                    "spread_table_markdown": spread_table})
    # no sidecar: NAME.json beside NAME.csv is the results file above (it holds the provenance)
    write_csv(f"{args.out}.csv", header, [[r.get(h, "") for h in header] for r in rows])
    if args.update:
        update_section(args.update, rows, table, spread_table, args, workers_table)
        print(f"updated {args.update}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
