"""Benchmark: derivative-based Pareto front (CasADi/IPOPT) against pymoo's NSGA-II.

On the reference problem ``zuo2013-regen`` (three objectives), in one run on one machine:

* regenopt fronts (``solve_front``) with every scalarisation at the same number of points,
  both covariance formulations of the NLP, with and without warm starts;
* NSGA-II (pymoo, population = number of front points) snapshotted at several budgets of
  model evaluations (one evaluation = :func:`regenopt.h2.evaluate` of one design, i.e. one
  Lyapunov solve and all indices);

reporting hypervolume (reference point of the problem), model evaluations and wall time. The
NSGA-II runs a single seeded optimisation and records its feasible non-dominated set when the
evaluation counter passes each budget, which is what a run stopped at that budget returns.

How regenopt counts model evaluations: every IPOPT callback that evaluates the model or its
derivatives (constraint function, its Jacobian, the Hessian of the Lagrangian, plus the
objective and its gradient when the objective contains indices), and one per numeric
cross-check of a front point. ``points_evaluated`` (trial designs, i.e. constraint-function
calls) is reported too.

Run (needs the ``bench`` extra: ``pip install pymoo``)::

    python -m studies.benchmarks.pareto_vs_nsga2 --points 100 --budgets 5000 10000 20000 50000

Results print as a Markdown table and are written to ``--out`` (JSON and CSV, through
:mod:`regenopt.io`).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from typing import Any, Sequence

import numpy as np

from regenopt import __version__
from regenopt.h2 import evaluate
from regenopt.io import provenance, write_csv, write_json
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
                    "method": "NSGA-II (pymoo)", "budget": budget, "points": int(len(nd)),
                    "hypervolume": hypervolume(nd, ref) if len(nd) else 0.0,
                    "hypervolume_pymoo": _pymoo_hv(nd, ref),
                    "model_evaluations": int(n_eval), "points_evaluated": int(n_eval),
                    "seconds": time.perf_counter() - t0,
                    "cpu_seconds": time.process_time() - c0, "failed": 0,
                })
                if progress:
                    r = rows[-1]
                    print(f"  NSGA-II {budget} evaluations: HV {r['hypervolume']:.4f}, "
                          f"{r['seconds']:.1f} s", file=sys.stderr)

    minimize(Reference(), NSGA2(pop_size=pop_size), ("n_eval", max(budgets)), seed=seed,
             callback=Snapshot(), verbose=False)
    return rows


def run_regenopt(problem: DesignProblem, *, points: int, method: str, formulation: str,
                 warm_start: bool, repeats: int, eliminate_filter: bool = False
                 ) -> dict[str, Any]:
    """Best-of-``repeats`` wall time of a front (the NLP build included in the time); the
    row also lists every repeat's wall time (``all_seconds``)."""
    best = None
    times: list[float] = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        c0 = time.process_time()
        nlp = ScalarisedNLP(problem, formulation=formulation,
                            eliminate_filter=eliminate_filter)
        front = solve_front(problem, method=method, points=points, nlp=nlp,
                            warm_start=warm_start)
        seconds = time.perf_counter() - t0
        cpu_seconds = time.process_time() - c0
        nd = front.nondominated()
        ref = np.array([o.sign * o.reference for o in problem.objectives])
        row = {
            "hypervolume_pymoo": _pymoo_hv(nd.minimised(), ref),
            "method": f"regenopt {method}" + ("" if warm_start else " (cold starts)")
                      + ("" if formulation == "lyapunov" else f" [{formulation}]")
                      + (" [filter covariance eliminated]" if eliminate_filter else ""),
            "budget": points, "points": len(nd), "hypervolume": nd.hypervolume(),
            "model_evaluations": front.statistics["model_evaluations"],
            "points_evaluated": front.statistics["points_evaluated"],
            "seconds": seconds, "cpu_seconds": cpu_seconds, "failed": len(front.failed),
            "iterations": front.statistics["iterations"],
        }
        times.append(seconds)
        if best is None or row["seconds"] < best["seconds"]:
            best = row
    best["all_seconds"] = times  # type: ignore[index]
    return best  # type: ignore[return-value]


def markdown(rows: list[dict[str, Any]]) -> str:
    """The results as a Markdown table."""
    head = ("| run | points on front | hypervolume | model evaluations | trial designs "
            "| wall time [s] | CPU time [s] | failed |\n|---|---:|---:|---:|---:|---:|---:|---:|")
    lines = [head]
    for r in rows:
        name = r["method"] + (f" @ {r['budget']} evals" if r["method"].startswith("NSGA")
                              else "")
        lines.append(f"| {name} | {r['points']} | {r['hypervolume']:.4f} | "
                     f"{r['model_evaluations']} | {r['points_evaluated']} | "
                     f"{r['seconds']:.2f} | {r['cpu_seconds']:.2f} | {r['failed']} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="zuo2013-regen")
    parser.add_argument("--points", type=int, default=100)
    parser.add_argument("--budgets", type=int, nargs="+", default=[5000, 10000, 20000, 50000])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5,
                        help="regenopt runs per variant; the fastest is reported (the main "
                             "nbi front is repeated again after NSGA-II)")
    parser.add_argument("--methods", nargs="+",
                        default=["nbi", "nbi-equality", "epsilon", "weighted"])
    parser.add_argument("--no-variants", action="store_true",
                        help="skip the cold-start and 'solve' formulation variants")
    parser.add_argument("--out", default="out/benchmarks/pareto_vs_nsga2")
    args = parser.parse_args(argv)

    problem = get_problem(args.problem)
    rows: list[dict[str, Any]] = []
    for method in args.methods:
        print(f"regenopt {method} ...", file=sys.stderr)
        rows.append(run_regenopt(problem, points=args.points, method=method,
                                 formulation="lyapunov", warm_start=True,
                                 repeats=args.repeats))
    if not args.no_variants:
        print("regenopt nbi variants ...", file=sys.stderr)
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="lyapunov", warm_start=False, repeats=1))
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="lyapunov", warm_start=True, repeats=args.repeats,
                                 eliminate_filter=True))
        rows.append(run_regenopt(problem, points=args.points, method="nbi",
                                 formulation="solve", warm_start=True, repeats=1))
    print(f"NSGA-II, population {args.points} ...", file=sys.stderr)
    rows += run_nsga2(problem, pop_size=args.points, budgets=args.budgets, seed=args.seed)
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

    table = markdown(rows)
    print(table)
    for r in rows:
        if abs(r["hypervolume"] - r["hypervolume_pymoo"]) > 1e-9 * max(1.0, r["hypervolume"]):
            print(f"warning: hypervolume {r['hypervolume']} differs from pymoo's "
                  f"{r['hypervolume_pymoo']} ({r['method']})", file=sys.stderr)
    header = ["method", "budget", "points", "hypervolume", "hypervolume_pymoo",
              "model_evaluations",
              "points_evaluated", "seconds", "cpu_seconds", "failed"]
    meta = provenance(
        benchmark="pareto_vs_nsga2", problem=problem.describe(), seed=args.seed,
        points=args.points, budgets=args.budgets, cpu_count=os.cpu_count(),
        road_convention=problem.road.convention,
        road_intensity_q=problem.road.intensity(problem.speed),
    )
    write_json(f"{args.out}.json", {**meta, "rows": rows, "table_markdown": table})
    write_csv(f"{args.out}.csv", header, [[r[h] for h in header] for r in rows],
              comments=[f"regenopt {__version__} benchmark pareto_vs_nsga2, seed {args.seed}"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
