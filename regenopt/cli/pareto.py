"""``regenopt pareto``: a Pareto front of a design problem (CasADi/IPOPT, exact H2 indices)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from ..io import write_json
from ..optimize import METHODS, PROBLEM_PRESETS, get_problem, solve_front
from ..optimize.nlp import FORMULATIONS
from ..sanity import warnings_for
from ._common import Progress, add_quiet_option, integer, print_json, warn
from ._figures import ENV as FIGURE_ENV, FigureWorkers, figure_workers


#: Most subproblems ``--points`` accepts (docs/formats.md, "Limits"): the non-dominated filter,
#: the hypervolume and the knee compare every pair of points. Measured on 2 shared cores
#: (zuo2013-regen, nbi): 1000 points 14 s of solves + 4 s after them, 2000 points 36 s + 18 s;
#: 100000 points would need days.
MAX_POINTS = 2000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pareto",
        help="Pareto front of a multi-objective design problem",
        description="Solve a multi-objective design problem (comfort, handling, harvested "
                    "power ...) with IPOPT on exact H2 indices: anchors first, then one "
                    "re-solved NLP per front point. Writes front.csv, front.json and figures.",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--problem", metavar="FILE.toml", help="problem definition file")
    src.add_argument("--preset", metavar="NAME",
                     help=f"problem preset ({', '.join(PROBLEM_PRESETS)})")
    p.add_argument("--method", choices=METHODS, default="nbi",
                   help="scalarisation: nbi (Pascoletti-Serafini inequality form), "
                        "nbi-equality, epsilon, weighted (default: nbi)")
    p.add_argument("--points", type=integer(2, MAX_POINTS, "the time grows with the square of "
                                                        "the points: see --help"),
                   default=50, metavar="N",
                   help="number of front subproblems including the anchors (default 50, at "
                        f"most {MAX_POINTS}: filtering the front and its hypervolume compare "
                        "every pair of points, so the time grows with the square of N; 2000 "
                        "points take about a minute on 2 cores, 100000 would take days)")
    p.add_argument("--out", default="out/pareto", metavar="DIR",
                   help="output folder (default out/pareto)")
    p.add_argument("--formulation", choices=FORMULATIONS, default="auto",
                   help="covariance in the NLP: constrained variables ('lyapunov'), a "
                        "linear solve in the graph ('solve'), solved numerically per "
                        "design with IPOPT seeing only the indices ('reduced'), or the "
                        "batch evaluator's eliminated graph of the design, its derivatives "
                        "compiled with the C compiler once per problem and machine (6-12 s "
                        "on 2 busy cores), then cached ('eliminated': quarter cars without "
                        "uncertain parameters); default 'auto': 'reduced' for models over 40 "
                        "states (the full car), 'lyapunov' otherwise")
    p.add_argument("--no-warm-start", action="store_true",
                   help="start every point from the start design instead of a neighbour")
    p.add_argument("--workers", type=integer(1, 2, "the front has two continuation paths"),
                   default=1, metavar="N",
                   help="processes solving the front: 1 (default) or 2 (a forked process "
                        "solves half of the continuation path; the same points to the "
                        "solver's tolerance)")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the figures (PNG and front.html); they are drawn by forked "
                        f"processes while the front is solved, ${FIGURE_ENV}=0 draws them "
                        "after the solve in this process")
    add_quiet_option(p)
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(run=run, out_kind="folder")


def _own_sense(parameters: dict[str, Any], problem: Any) -> dict[str, Any]:
    """The scalarisation parameters with the ε levels in each objective's own sense and unit.

    The solver bounds sign * index <= ε (sign -1 for a maximised objective), so for
    ``power_electrical_W`` it records ε = -91.5; this returns ``epsilon`` = [91.5] and
    ``epsilon_bounds`` = ["power_electrical_W >= 91.5 W"] (the constraint of that subproblem).
    """
    eps = parameters.get("epsilon")
    if eps is None:
        return dict(parameters)
    objectives = problem.objectives[1:]
    own = [o.sign * float(e) for o, e in zip(objectives, eps)]
    bounds = [f"{o.index} {'<=' if o.sense == 'min' else '>='} {v:.6g}"
              + (f" {o.unit}" if o.unit != "-" else "") for o, v in zip(objectives, own)]
    return {**parameters, "epsilon": own, "epsilon_bounds": bounds}


def _sanity(problem: Any, front: Any) -> list[str]:
    """:func:`regenopt.sanity.warnings_for` of the problem's condition and base design, and of
    the front's worst value of each index (a warning when any point is absurd)."""
    worst: dict[str, float] = {}
    for point in front.points:
        for name, value in point.indices.items():
            if isinstance(value, (int, float)) and (name not in worst or value > worst[name]):
                worst[name] = float(value)
    lines = warnings_for(road=problem.road, speed=problem.speed, suspension=problem.suspension)
    return lines + [f"at the front's worst point: {m}" for m in warnings_for(worst)]


def run(args: argparse.Namespace) -> int:
    if args.problem is not None and not Path(args.problem).is_file():
        raise ParameterError(f"--problem file {args.problem!r} does not exist")
    problem = get_problem(args.problem if args.problem is not None else args.preset)
    if len(problem.objectives) < 2:
        raise ParameterError(f"a Pareto front needs 2 or 3 objectives; problem "
                             f"{problem.name!r} has {len(problem.objectives)}")
    out = Path(args.out)  # the result set, renamed to --out when the command ends
    reporter = Progress("pareto", quiet=args.quiet, unit="subproblems")

    def progress(done: int, total: int, status: str) -> None:
        reporter(done, total, status, unusual=not status.startswith("Solve"))

    t0 = time.perf_counter()
    figures = not args.no_figures
    with FigureWorkers(figure_workers() if figures else 0, problem) as drawers:
        reporter.say(f"problem {problem.name!r}, method {args.method}, {args.points} points")
        if args.formulation == "eliminated":
            reporter.say("formulation eliminated: its derivatives are compiled to C once per "
                         "problem and machine (6-12 s), then loaded from the cache")
        front = solve_front(problem, method=args.method, points=args.points,
                            formulation=args.formulation, warm_start=not args.no_warm_start,
                            workers=args.workers, progress=progress)
        nd = front.nondominated()
        figures = figures and bool(len(nd))
        if figures:
            drawers.start(nd, out)   # drawn while this process writes the rest
        notes = warn("pareto", None, _sanity(problem, nd))
        reference = problem.hypervolume_reference
        hv = nd.hypervolume() if reference is not None else None
        files = [nd.to_csv(out / "front.csv")]
        data = nd.as_dict()
        for key in ("points", "failed_points"):
            for item in data.get(key) or []:
                if isinstance(item.get("parameters"), dict):
                    item["parameters"] = _own_sense(item["parameters"], problem)
        data["dominated_or_duplicate_points"] = len(front) - len(nd)
        if notes:
            data["warnings"] = notes
        data["hypervolume"] = hv
        data["hypervolume_reference"] = reference
        knee = nd.knee() if len(nd) else None
        data["knee"] = knee.as_dict() if knee else None
        files.append(write_json(out / "front.json", data))
        if figures:
            pngs, html = drawers.finish()
            files += pngs
            if html is not None:
                files.append(html)
            else:
                from ..optimize.interactive import INSTALL_HINT

                print(f"regenopt pareto: {INSTALL_HINT}", file=sys.stderr)
    stats = front.statistics
    summary = {
        "problem": problem.name,
        "method": args.method,
        "points": len(nd),
        "solved_points": len(front),
        "failed_points": len(front.failed),
        "failures": [{"label": f.label, "status": f.status, "statuses": f.statuses,
                      "parameters": _own_sense(f.parameters, problem)} for f in front.failed],
        "hypervolume": hv,
        "hypervolume_reference": reference,
        "objectives": list(problem.objective_indices),
        "seconds": stats["seconds"],
        "total_seconds": time.perf_counter() - t0,
        "model_evaluations": stats["model_evaluations"],
        "points_evaluated": stats["points_evaluated"],
        "iterations": stats["iterations"],
        "solves": stats["solves"],
        "knee": {"design": knee.design, "objectives": knee.objectives} if knee else None,
        "files": [str(Path(args.out_given) / Path(f).relative_to(out)) for f in files],
    }
    if notes:
        summary["warnings"] = notes
    if args.json:
        print_json(summary)
        return 0
    print(f"problem {problem.name!r}: {len(nd)} points on the front ({args.method}), "
          f"{len(front.failed)} failed, {stats['seconds']:.2f} s, "
          f"{stats['model_evaluations']} model evaluations")
    if hv is not None:
        print(f"hypervolume {hv:.6g} (reference {reference})")
    if knee:
        design = ", ".join(f"{k} = {v:.4g}" for k, v in knee.design.items())
        objs = ", ".join(f"{k} = {v:.4g}" for k, v in knee.objectives.items())
        print(f"knee: {design}; {objs}")
    levels = [_own_sense(p.parameters, problem)["epsilon_bounds"] for p in nd.points
              if "epsilon" in p.parameters]
    if levels:
        print("epsilon constraints of the points: " + "; ".join(", ".join(b) for b in levels))
    for f in front.failed:
        params = _own_sense(f.parameters, problem)
        shown = ", ".join(params["epsilon_bounds"]) if "epsilon_bounds" in params else params
        print(f"failed: {f.label} {shown} status {f.status}")
    print(f"wrote {len(files)} files to {args.out_given}")
    return 0


__all__ = ["register", "run"]
