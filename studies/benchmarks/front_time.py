"""Benchmark: wall and CPU time of the reference front, against other checkouts in the same run.

The 100-point ``nbi`` front of ``zuo2013-regen`` (NLP build included), serially and with
``solve_front(workers=2)``, each timed in fresh processes: one process per checkout (``--trees``,
e.g. ``/work/main .`` to compare a branch with main), per number of workers and per round,
alternately, so that every variant sees the same load; each checkout with a byte-code cache
of its own in a temporary folder (as an installed package has), filled by one untimed
process first. Each process solves ``--repeats + 1``
fronts: the first one of a process (which loads the batch graph of the numeric checks from
the disk cache, :func:`regenopt.batch.cached_evaluator`) is reported apart from the later
ones. Reported: min / median / max of the wall and CPU times (CPU of both processes with two
workers), the ratio of every later front to the first tree's in the same round, the split of
a front into the NLP build, the IPOPT solves and the numeric checks (``solver_seconds`` and
``check_seconds`` of ``Front.statistics``, where the checkout has them), the hypervolume,
points and IPOPT iterations, and the load average around each process.

Run::

    python -m studies.benchmarks.front_time --trees /work/main . --rounds 5 --repeats 3

Results print as a Markdown table and are written to ``--out`` (JSON and CSV, through
:mod:`regenopt.io`).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np


def _child(points: int, workers: int, repeats: int, problem_name: str) -> list[dict[str, Any]]:
    """Fronts timed in this process (the first one included)."""
    from regenopt.optimize import ScalarisedNLP, get_problem, solve_front

    problem = get_problem(problem_name)
    out = []
    for _ in range(repeats + 1):
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        t0, c0 = time.perf_counter(), time.process_time()
        t_build = time.perf_counter()
        nlp = ScalarisedNLP(problem)
        build = time.perf_counter() - t_build
        front = solve_front(problem, method="nbi", points=points, nlp=nlp, workers=workers)
        wall = time.perf_counter() - t0
        stats = front.statistics
        nd = front.nondominated()
        out.append({
            "wall": wall,
            "cpu": time.process_time() - c0 + stats["parallel"].get("child_cpu_seconds", 0.0),
            "build": build, "solver": stats.get("solver_seconds"),
            "checks": stats.get("check_seconds"), "hypervolume": nd.hypervolume(),
            "points": len(nd), "iterations": stats["iterations"], "load": load,
        })
    return out


#: Solver variants replayed by ``--solver-variants``: CasADi ``nlpsol`` options (plain keys)
#: and IPOPT options (``ipopt.`` prefix), each on top of the NLP's own options.
SOLVER_VARIANTS: dict[str, dict[str, Any]] = {
    "calc_lam_p false": {"calc_lam_p": False},
    "calc_lam_p, record_time false": {"calc_lam_p": False, "record_time": False},
    "bound_consistency false": {"bound_consistency": False},
    "fast_step_computation yes": {"ipopt.fast_step_computation": "yes"},
    "mumps_pivot_order 0 (AMD)": {"ipopt.mumps_pivot_order": 0},
    "mumps_pivot_order 2 (AMF)": {"ipopt.mumps_pivot_order": 2},
    "no MUMPS scaling": {"ipopt.mumps_scaling": 0, "ipopt.mumps_permuting_scaling": 0},
    "max_soc 0": {"ipopt.max_soc": 0},
    "nlp_scaling_method none": {"ipopt.nlp_scaling_method": "none"},
    "mu_init 1e-6": {"ipopt.mu_init": 1e-6},
    "mu_oracle loqo": {"ipopt.mu_oracle": "loqo"},
    "quality_function_max_section_steps 2": {"ipopt.quality_function_max_section_steps": 2},
    "linear_solver spral": {"ipopt.linear_solver": "spral"},
}


def replay_solver_variants(problem_name: str, points: int, repeats: int,
                           variants: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The IPOPT calls of one front (inputs recorded: starts, multipliers, parameters,
    bounds) replayed with each solver variant, alternately ``repeats`` times: CPU time of
    all calls (min / median / max, and relative to the NLP's own options in the same
    round), IPOPT iterations, and the largest change of any solution entry. The variants run
    in a new random order every round; the NLP's own options run twice, the second copy
    (``control``) measuring the noise of the comparison."""
    import casadi as ca

    from regenopt.optimize import ScalarisedNLP, get_problem, solve_front

    problem = get_problem(problem_name)
    captured: dict[str, Any] = {}
    nlpsol = ca.nlpsol

    def capture(name: str, plugin: str, nlp: Any, opts: dict[str, Any]) -> Any:
        captured.update(nlp=nlp, opts=dict(opts))
        return nlpsol(name, plugin, nlp, opts)

    ca.nlpsol = capture
    try:
        nlp = ScalarisedNLP(problem)
    finally:
        ca.nlpsol = nlpsol
    calls: list[dict[str, np.ndarray]] = []
    solver = nlp._solver

    class Recorder:
        def __call__(self, **args: Any) -> Any:
            calls.append({k: np.array(v, dtype=float) for k, v in args.items()})
            return solver(**args)

        def __getattr__(self, name: str) -> Any:
            return getattr(solver, name)

    nlp._solver = Recorder()
    solve_front(problem, method="nbi", points=points, nlp=nlp)
    # the NLP's own options twice: the second copy shows the noise of the comparison
    named = {"NLP's own options": {}, **variants, "NLP's own options (control)": {}}
    solvers = {}
    for k, (name, extra) in enumerate(named.items()):
        solvers[name] = nlpsol(f"variant{k}", "ipopt", captured["nlp"],
                               {**captured["opts"], **extra})
    cpu: dict[str, list[float]] = {name: [] for name in named}
    iterations: dict[str, int] = {}
    x: dict[str, np.ndarray] = {}
    rng = np.random.default_rng(0)
    for _ in range(repeats):
        for k in rng.permutation(len(solvers)):  # a new order every round
            name = list(solvers)[k]
            variant = solvers[name]
            c0, n, xs = time.process_time(), 0, []
            for args in calls:
                sol = variant(**args)
                n += int(variant.stats().get("iter_count", 0))
                xs.append(np.array(sol["x"]).ravel())
            cpu[name].append(time.process_time() - c0)
            iterations[name], x[name] = n, np.array(xs)
    base = np.array(cpu["NLP's own options"])
    return [{"variant": name, "options": named[name], "cpu": cpu[name],
             "ratio": (np.array(cpu[name]) / base).tolist(), "iterations": iterations[name],
             "max_change": float(np.max(np.abs(x[name] - x["NLP's own options"]))),
             "calls": len(calls)} for name in named]


def _spread(values: Sequence[float]) -> str:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return "-"
    return f"{v.min():.3f} / {np.median(v):.3f} / {v.max():.3f}"


def run(trees: Sequence[str], *, points: int, workers: Sequence[int], rounds: int,
        repeats: int, problem: str) -> dict[str, Any]:
    """Every (tree, workers) variant in a fresh process, alternately, ``rounds`` times."""
    import tempfile

    script = str(Path(__file__).resolve())
    runs: dict[str, list[list[dict[str, Any]]]] = {}
    with tempfile.TemporaryDirectory() as tmp:

        def front(tree: str, w: int, count: int) -> list[dict[str, Any]]:
            # a byte-code cache of each checkout's own, as an installed package has (this
            # machine sets PYTHONDONTWRITEBYTECODE=1: every module compiled in every run)
            env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()),
                       PYTHONPYCACHEPREFIX=str(Path(tmp) / str(trees.index(tree))))
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            done = subprocess.run(
                [sys.executable, script, "--child", "--points", str(points), "--workers",
                 str(w), "--repeats", str(count), "--problem", problem],
                env=env, capture_output=True, text=True, cwd=Path(tree).resolve())
            if done.returncode != 0:
                raise SystemExit(f"front in {tree} failed:\n{done.stderr}")
            return json.loads(done.stdout)

        for tree in trees:  # untimed: fills the byte-code and batch-graph caches
            front(tree, 1, 0)
        for _ in range(rounds):
            for w in workers:
                for tree in trees:
                    runs.setdefault(f"{tree}|{w}", []).append(front(tree, w, repeats))
    rows = []
    for key, per_round in runs.items():
        tree, w = key.split("|")
        base = runs[f"{trees[0]}|{w}"]
        later = [f for r in per_round for f in r[1:]]
        ratio = [f["wall"] / b["wall"] for r, br in zip(per_round, base)
                 for f, b in zip(r[1:], br[1:])]
        rows.append({
            "tree": tree, "workers": int(w),
            "first_wall": [r[0]["wall"] for r in per_round],
            "wall": [f["wall"] for f in later], "cpu": [f["cpu"] for f in later],
            "ratio_to_first_tree": ratio,
            "build": [f["build"] for f in later], "solver": [f["solver"] for f in later],
            "checks": [f["checks"] for f in later],
            "hypervolume": per_round[0][0]["hypervolume"],
            "points": per_round[0][0]["points"], "iterations": per_round[0][0]["iterations"],
            "load": [f["load"] for r in per_round for f in r],
        })
    return {"rows": rows, "rounds": rounds, "repeats": repeats, "points": points,
            "trees": list(trees), "workers": list(workers)}


def markdown(result: dict[str, Any]) -> str:
    """The runs as a Markdown table (min / median / max)."""
    lines = ["| checkout | workers | first front of a process, wall [s] | later fronts, wall [s] "
             f"| CPU [s] | wall / `{result['trees'][0]}` | NLP build [s] | IPOPT solves [s] "
             "| numeric checks [s] | hypervolume (points, iterations) | load |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in result["rows"]:
        loads = r["load"]
        lines.append(
            f"| `{r['tree']}` | {r['workers']} | {_spread(r['first_wall'])} | "
            f"{_spread(r['wall'])} | {_spread(r['cpu'])} | {_spread(r['ratio_to_first_tree'])} "
            f"| {_spread(r['build'])} | {_spread(r['solver'])} | {_spread(r['checks'])} | "
            f"{r['hypervolume']:.10f} ({r['points']}, {r['iterations']}) | "
            f"{min(loads):.2f}-{max(loads):.2f} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trees", nargs="+", default=["."],
                        help="checkouts to compare (each on PYTHONPATH of its processes); "
                             "ratios are against the first")
    parser.add_argument("--points", type=int, default=100)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=3,
                        help="fronts per process after its first")
    parser.add_argument("--problem", default="zuo2013-regen")
    parser.add_argument("--out", default="out/benchmarks/front_time")
    parser.add_argument("--solver-variants", action="store_true",
                        help="instead: replay the IPOPT calls of one front of this checkout "
                             "with each of SOLVER_VARIANTS (--repeats rounds)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        (w,) = args.workers
        print(json.dumps(_child(args.points, w, args.repeats, args.problem)))
        return 0
    from regenopt.io import provenance, write_csv, write_json

    if args.solver_variants:
        load = [os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")]
        rows = replay_solver_variants(args.problem, args.points, args.repeats,
                                      SOLVER_VARIANTS)
        load.append(os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"))
        lines = [f"{rows[0]['calls']} IPOPT calls of one front, {args.repeats} alternating "
                 f"rounds, load average {load[0]:.2f} before, {load[1]:.2f} after:", "",
                 "| variant | CPU [s] | CPU / NLP's own options | iterations "
                 "| largest change of a solution entry |", "|---|---:|---:|---:|---:|"]
        for r in rows:
            lines.append(f"| {r['variant']} | {_spread(r['cpu'])} | {_spread(r['ratio'])} | "
                         f"{r['iterations']} | {r['max_change']:.1e} |")
        table = "\n".join(lines)
        print(table)
        meta = provenance(benchmark="front_time --solver-variants", problem=args.problem)
        write_json(f"{args.out}-solver.json", {**meta, "rows": rows, "load": load,
                                               "table_markdown": table})
        return 0

    result = run(args.trees, points=args.points, workers=args.workers, rounds=args.rounds,
                 repeats=args.repeats, problem=args.problem)
    table = markdown(result)
    print(table)
    meta = provenance(benchmark="front_time", problem=args.problem, cpu_count=os.cpu_count())
    write_json(f"{args.out}.json", {**meta, **result, "table_markdown": table})
    header = ["tree", "workers", "wall_median", "cpu_median", "ratio_median", "first_wall_median",
              "hypervolume", "points", "iterations"]
    write_csv(f"{args.out}.csv", header, [
        [r["tree"], r["workers"], float(np.median(r["wall"])), float(np.median(r["cpu"])),
         float(np.median(r["ratio_to_first_tree"])), float(np.median(r["first_wall"])),
         r["hypervolume"], r["points"], r["iterations"]] for r in result["rows"]])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
