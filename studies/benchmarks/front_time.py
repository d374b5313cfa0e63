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

``--formulations NLP ...`` times NLPs of this checkout against each other in the same way
(:data:`FORMULATIONS`: ``lyapunov``, ``eliminated`` with its compiled functions,
``eliminated-uncompiled`` with ``REGENOPT_CC=none``; ratios against the first NLP), with the
NLP build of the first front of a process; ``--cold-cache`` gives the processes a new, empty
``$REGENOPT_CACHE_DIR``, so that the untimed first process of each NLP reports the cold build
(batch graph built, functions compiled). Issue 15 item 2, docs/benchmarks.md.

Two replays of the IPOPT calls of one front of this checkout instead (in this process):
``--solver-variants`` (each call with other ``nlpsol``/IPOPT options) and ``--stacked K ...``
(the subproblems K per IPOPT call in one block-diagonal NLP, :func:`replay_stacked`; issue 15
item 2, measured and not taken, docs/benchmarks.md).

Run::

    python -m studies.benchmarks.front_time --trees /work/main . --rounds 5 --repeats 3
    python -m studies.benchmarks.front_time --stacked 2 4 8 16 --repeats 7
    python -m studies.benchmarks.front_time --formulations lyapunov eliminated \
        eliminated-uncompiled --workers 1 2 --rounds 4 --repeats 3 --cold-cache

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


#: The NLPs ``--formulations`` times: keyword arguments of ``ScalarisedNLP`` (none: the
#: checkout's default NLP) and environment variables of their processes.
FORMULATIONS: dict[str, tuple[dict[str, Any], dict[str, str]]] = {
    "default": ({}, {}),
    "lyapunov": ({"formulation": "lyapunov"}, {}),
    "eliminated": ({"formulation": "eliminated"}, {}),
    # without a compiler: the NLP's functions in CasADi's virtual machine
    "eliminated-uncompiled": ({"formulation": "eliminated"}, {"REGENOPT_CC": "none"}),
}


def _child(points: int, workers: int, repeats: int, problem_name: str,
           formulation: str = "default") -> list[dict[str, Any]]:
    """Fronts timed in this process (the first one included)."""
    from regenopt.optimize import ScalarisedNLP, get_problem, solve_front

    problem = get_problem(problem_name)
    out = []
    for _ in range(repeats + 1):
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        t0, c0 = time.perf_counter(), time.process_time()
        t_build = time.perf_counter()
        nlp = ScalarisedNLP(problem, **FORMULATIONS[formulation][0])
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
            "solves": stats["solves"], "failed": len(front.failed),
            "derivatives": getattr(nlp, "derivatives", "CasADi"),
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


def record_front(problem_name: str, points: int) -> tuple[dict[str, Any], dict[str, Any],
                                                         list[dict[str, np.ndarray]], Any]:
    """The IPOPT calls of one ``nbi`` front of this checkout, recorded: the NLP given to
    ``nlpsol`` (``{x, p, f, g}``) and its options, the inputs of every call in order (starts,
    multipliers, parameters, bounds) and the front."""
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
    front = solve_front(problem, method="nbi", points=points, nlp=nlp)
    return captured["nlp"], captured["opts"], calls, front


def replay_solver_variants(problem_name: str, points: int, repeats: int,
                           variants: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The IPOPT calls of one front (inputs recorded: starts, multipliers, parameters,
    bounds) replayed with each solver variant, alternately ``repeats`` times: CPU time of
    all calls (min / median / max, and relative to the NLP's own options in the same
    round), IPOPT iterations, and the largest change of any solution entry. The variants run
    in a new random order every round; the NLP's own options run twice, the second copy
    (``control``) measuring the noise of the comparison."""
    import casadi as ca

    nlp_dict, opts, calls, _ = record_front(problem_name, points)
    # the NLP's own options twice: the second copy shows the noise of the comparison
    named = {"NLP's own options": {}, **variants, "NLP's own options (control)": {}}
    solvers = {}
    for k, (name, extra) in enumerate(named.items()):
        solvers[name] = ca.nlpsol(f"variant{k}", "ipopt", nlp_dict, {**opts, **extra})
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


def stacked_solver(nlp_dict: dict[str, Any], opts: dict[str, Any], k: int, name: str, *,
                   mapped: bool = False) -> Any:
    """``k`` subproblems in one IPOPT call: the NLP's own ``{x, p, f, g}`` as one CasADi
    function, called on ``k`` symbolic copies of its variables and parameters (SX, inlined:
    a block-diagonal NLP), the objective the sum of the ``k`` objectives, the rows those of
    each copy; built with the NLP's own ``nlpsol`` options. ``mapped``: the function's
    ``map`` over ``k`` columns of MX symbols instead (not inlined; CasADi's MX derivatives)."""
    import casadi as ca

    x, p = nlp_dict["x"], nlp_dict["p"]
    if not isinstance(x, ca.SX) or "hess_lag" in opts:
        raise SystemExit("--stacked needs an NLP that is one SX graph (no callback "
                         "derivatives: the quarter car without an input delay)")
    one = ca.Function("one_subproblem", [x, p], [nlp_dict["f"], nlp_dict["g"]])
    nx, npar = x.shape[0], p.shape[0]
    if mapped:
        Xm, Pm = ca.MX.sym("X", nx, k), ca.MX.sym("P", npar, k)
        f, g = one.map(k)(Xm, Pm)
        return ca.nlpsol(name, "ipopt", {"x": ca.vec(Xm), "p": ca.vec(Pm), "f": ca.sum2(f),
                                         "g": ca.vec(g)}, opts)
    X, P = ca.SX.sym("X", nx * k), ca.SX.sym("P", npar * k)
    fs, gs = zip(*(one(X[j * nx:(j + 1) * nx], P[j * npar:(j + 1) * npar]) for j in range(k)))
    return ca.nlpsol(name, "ipopt", {"x": X, "p": P, "f": ca.sum1(ca.vertcat(*fs)),
                                     "g": ca.vertcat(*gs)}, opts)


#: CasADi's timers of the NLP callbacks (``solver.stats()``).
CALLBACK_TIMERS = ("t_wall_nlp_f", "t_wall_nlp_g", "t_wall_nlp_grad_f", "t_wall_nlp_jac_g",
                   "t_wall_nlp_hess_l")


def replay_stacked(problem_name: str, points: int, repeats: int, sizes: Sequence[int], *,
                   mapped: bool = False) -> dict[str, Any]:
    """The subproblems of one front (after the anchors; inputs recorded: the warm starts and
    multipliers of the nearest solved neighbour, parameters, bounds) replayed one per IPOPT
    call and ``k`` per call (:func:`stacked_solver`, consecutive subproblems of the path in
    waves of ``k``, a short last wave in a stack of its own size) for every ``k`` of
    ``sizes``, in a new random order every round, ``repeats`` rounds. Per variant and round:
    the stacks' build time, wall and CPU time per point with and without the build, their
    ratio to the one-per-call replay of the same round, iterations per call, the NLP
    callbacks' share, and the largest difference of each block's solution (every entry;
    the objective, relative) from the one-per-call solve of the same subproblem. A stacked
    call that fails has its blocks re-solved one per call (timed with it). ``mapped``: the
    stacks of :func:`stacked_solver` with ``mapped=True``."""
    import casadi as ca

    from regenopt.optimize import get_problem
    from regenopt.optimize.nlp import IPOPT_SUCCESS

    nlp_dict, opts, calls, front = record_front(problem_name, points)
    m = len(get_problem(problem_name).objectives)
    n_sub = points - m
    if front.failed or any(p.attempts != 1 for p in front.points) or \
            front.statistics["solves"] != len(calls):
        raise SystemExit("--stacked needs a front whose every point was solved at the first "
                         "attempt (the recorded calls are then the anchors and the subproblems)")
    subs = calls[len(calls) - n_sub:]
    nx, ng = nlp_dict["x"].shape[0], nlp_dict["g"].shape[0]
    for c in subs:  # no multipliers (an anchor's neighbour) = zeros, as CasADi passes them
        c.setdefault("lam_x0", np.zeros(nx))
        c.setdefault("lam_g0", np.zeros(ng))
    one = ca.Function("one_subproblem", [nlp_dict["x"], nlp_dict["p"]], [nlp_dict["f"]])
    solo = ca.nlpsol("solo", "ipopt", nlp_dict, opts)
    variants = [1, *sizes]  # 1: the front's own one call per subproblem
    rows: dict[int, dict[str, list[Any]]] = {
        k: {key: [] for key in ("build", "wall", "cpu", "wall_per_block_iteration",
                                "wall_total", "cpu_total", "callbacks", "iterations", "calls",
                                "failed", "x_diff", "f_diff")}
        for k in variants}
    # the one-per-call solutions (untimed), against which every block is compared
    reference = [np.array(solo(**c)["x"]).ravel() for c in subs]
    rng = np.random.default_rng(0)
    loads = [os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")]
    for r in range(repeats):
        for k in [variants[i] for i in rng.permutation(len(variants))]:
            stat = rows[k]
            t0, c0 = time.perf_counter(), time.process_time()
            if k == 1:
                stacks = {1: solo}
            else:
                sizes_here = {k, n_sub % k} - {0}
                stacks = {s: stacked_solver(nlp_dict, opts, s, f"stack{s}_{r}", mapped=mapped)
                          for s in sizes_here}
            build = time.perf_counter() - t0
            t1, c1 = time.perf_counter(), time.process_time()
            xs, its, callbacks, failed, block_its = [], [], 0.0, 0, 0
            for start in range(0, n_sub, k):
                wave = subs[start:start + k]
                solver = stacks[len(wave)]
                sol = solver(**{key: np.concatenate([c[key].ravel() for c in wave])
                                for key in wave[0]})
                st = solver.stats()
                its.append(int(st["iter_count"]))
                block_its += its[-1] * len(wave)
                callbacks += sum(float(st.get(t, 0.0)) for t in CALLBACK_TIMERS)
                x = np.array(sol["x"]).ravel().reshape(len(wave), nx)
                if st["return_status"] not in IPOPT_SUCCESS and k > 1:
                    failed += 1
                    x = np.array([np.array(solo(**c)["x"]).ravel() for c in wave])
                xs.extend(x)
            wall, cpu = time.perf_counter() - t1, time.process_time() - c1
            cpu_total = time.process_time() - c0
            del stacks, solver  # freed untimed (a solver's destruction takes milliseconds)
            x_diff = max(float(np.max(np.abs(a - b))) for a, b in zip(xs, reference))
            f_diff = max(abs(float(one(a, c["p"])) - float(one(b, c["p"])))
                         / max(abs(float(one(b, c["p"]))), 1e-12)
                         for a, b, c in zip(xs, reference, subs))
            for key, value in (("build", build), ("wall", wall / n_sub), ("cpu", cpu / n_sub),
                               ("wall_per_block_iteration", wall / block_its),
                               ("wall_total", (build + wall) / n_sub),
                               ("cpu_total", cpu_total / n_sub),
                               ("callbacks", callbacks / n_sub), ("iterations", its),
                               ("calls", len(its)), ("failed", failed), ("x_diff", x_diff),
                               ("f_diff", f_diff)):
                stat[key].append(value)
        loads.append(os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"))
    for k in variants:
        for key, base in (("wall_total", "wall"), ("cpu_total", "cpu")):
            rows[k][f"ratio_{key}"] = (np.array(rows[k][key]) / np.array(rows[1][base])).tolist()
    return {"subproblems": n_sub, "repeats": repeats, "load": loads,
            "graph": "MX map" if mapped else "SX inlined",
            "rows": [{"k": k, **rows[k]} for k in variants]}


def stacked_markdown(result: dict[str, Any]) -> str:
    """The stacked replay as a Markdown table (min / median / max over the rounds)."""
    loads = result["load"]
    lines = [f"{result['subproblems']} subproblems of one front, stacks {result['graph']}, "
             f"{result['repeats']} rounds, load average {min(loads):.2f}-{max(loads):.2f}:", "",
             "| subproblems per IPOPT call | stack build [s] | wall per point, build included "
             "[ms] | wall / one per call | CPU per point, build included [ms] "
             "| CPU / one per call | wall per point, solves only [ms] | CPU / one per call, solves "
             "only | wall per iteration and "
             "subproblem [ms] | NLP callbacks per point [ms] | IPOPT calls | iterations per "
             "call | largest change of a solution entry (objective, relative) | failed calls |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    base = np.asarray(next(r for r in result["rows"] if r["k"] == 1)["cpu"])
    for r in result["rows"]:
        ms = (lambda v: _spread(1e3 * np.asarray(v)))
        its = np.asarray(r["iterations"][0])
        lines.append(
            f"| {r['k']} | {_spread(r['build']) if r['k'] > 1 else '-'} | "
            f"{ms(r['wall_total'])} | {_spread(r['ratio_wall_total'])} | {ms(r['cpu_total'])} | "
            f"{_spread(r['ratio_cpu_total'])} | {ms(r['wall'])} | "
            f"{_spread(np.asarray(r['cpu']) / base)} | {ms(r['wall_per_block_iteration'])} | {ms(r['callbacks'])} | "
            f"{r['calls'][0]} | {its.min()} / {np.median(its):g} / {its.max()} | "
            f"{max(r['x_diff']):.1e} ({max(r['f_diff']):.1e}) | {max(r['failed'])} |")
    return "\n".join(lines)


def _spread(values: Sequence[float]) -> str:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return "-"
    return f"{v.min():.3f} / {np.median(v):.3f} / {v.max():.3f}"


def run(trees: Sequence[str], *, points: int, workers: Sequence[int], rounds: int,
        repeats: int, problem: str, formulations: Sequence[str] = ("default",),
        cold_cache: bool = False) -> dict[str, Any]:
    """Every (tree, workers, formulation) variant in a fresh process, alternately,
    ``rounds`` times. ``cold_cache``: the processes use a new, empty
    ``$REGENOPT_CACHE_DIR``, and the untimed first process of each variant reports its NLP
    build (with the batch graph built, and compiled functions compiled) as the cold one."""
    import tempfile

    script = str(Path(__file__).resolve())
    runs: dict[str, list[list[dict[str, Any]]]] = {}
    cold: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:

        def front(tree: str, w: int, count: int, form: str) -> list[dict[str, Any]]:
            # a byte-code cache of each checkout's own, as an installed package has (this
            # machine sets PYTHONDONTWRITEBYTECODE=1: every module compiled in every run)
            env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()),
                       PYTHONPYCACHEPREFIX=str(Path(tmp) / str(trees.index(tree))),
                       **FORMULATIONS[form][1])
            if cold_cache:
                env["REGENOPT_CACHE_DIR"] = str(Path(tmp) / f"cache{trees.index(tree)}")
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            done = subprocess.run(
                [sys.executable, script, "--child", "--points", str(points), "--workers",
                 str(w), "--repeats", str(count), "--problem", problem,
                 *(["--formulations", form] if form != "default" else [])],
                env=env, capture_output=True, text=True, cwd=Path(tree).resolve())
            if done.returncode != 0:
                raise SystemExit(f"front in {tree} failed:\n{done.stderr}")
            return json.loads(done.stdout)

        for tree in trees:  # untimed: fills the byte-code, batch-graph and kernel caches
            for form in formulations:
                cold[f"{tree}|{form}"] = front(tree, 1, 0, form)[0]["build"]
        for _ in range(rounds):
            for w in workers:
                for tree in trees:
                    for form in formulations:
                        runs.setdefault(f"{tree}|{w}|{form}", []).append(
                            front(tree, w, repeats, form))
    rows = []
    for key, per_round in runs.items():
        tree, w, form = key.split("|")
        base = runs[f"{trees[0]}|{w}|{formulations[0]}"]
        later = [f for r in per_round for f in r[1:]]
        ratio = [f["wall"] / b["wall"] for r, br in zip(per_round, base)
                 for f, b in zip(r[1:], br[1:])]
        first_ratio = [r[0]["wall"] / br[0]["wall"] for r, br in zip(per_round, base)]
        rows.append({
            "tree": tree, "workers": int(w), "formulation": form,
            "cold_build": cold[f"{tree}|{form}"],
            "first_build": [r[0]["build"] for r in per_round],
            "first_wall": [r[0]["wall"] for r in per_round],
            "first_ratio_to_first_tree": first_ratio,
            "wall": [f["wall"] for f in later], "cpu": [f["cpu"] for f in later],
            "ratio_to_first_tree": ratio,
            "build": [f["build"] for f in later], "solver": [f["solver"] for f in later],
            "checks": [f["checks"] for f in later],
            "hypervolume": per_round[0][0]["hypervolume"],
            "points": per_round[0][0]["points"], "iterations": per_round[0][0]["iterations"],
            "solves": sorted({f.get("solves") for r in per_round for f in r}, key=str),
            "failed": sorted({f.get("failed") for r in per_round for f in r}, key=str),
            "derivatives": per_round[0][0].get("derivatives", "CasADi"),
            "load": [f["load"] for r in per_round for f in r],
        })
    return {"rows": rows, "rounds": rounds, "repeats": repeats, "points": points,
            "trees": list(trees), "workers": list(workers),
            "formulations": list(formulations), "cold_cache": cold_cache}


def markdown(result: dict[str, Any]) -> str:
    """The runs as a Markdown table (min / median / max); with ``--formulations`` one row
    per (checkout, workers, NLP), the ratios against the first NLP of the first checkout in
    the same round, and the NLP builds of the first front of a process and the cold one."""
    forms = result.get("formulations", ["default"])
    base = f"`{result['trees'][0]}`" if forms == ["default"] else forms[0]
    columns: list[tuple[str, Any]] = [
        ("checkout", lambda r: f"`{r['tree']}`"), ("workers", lambda r: str(r["workers"]))]
    if forms != ["default"]:
        columns += [("NLP", lambda r: r["formulation"]),
                    ("NLP build, cold [s]", lambda r: f"{r['cold_build']:.3f}"),
                    ("NLP build, first of a process [s]", lambda r: _spread(r["first_build"]))]
    columns.append(("first front of a process, wall [s]", lambda r: _spread(r["first_wall"])))
    if forms != ["default"]:
        columns.append((f"first front / {base}",
                        lambda r: _spread(r["first_ratio_to_first_tree"])))
    columns += [
        ("later fronts, wall [s]", lambda r: _spread(r["wall"])),
        ("CPU [s]", lambda r: _spread(r["cpu"])),
        (f"wall / {base}", lambda r: _spread(r["ratio_to_first_tree"])),
        ("NLP build [s]", lambda r: _spread(r["build"])),
        ("IPOPT solves [s]", lambda r: _spread(r["solver"])),
        ("numeric checks [s]", lambda r: _spread(r["checks"])),
        ("hypervolume (points, iterations)",
         lambda r: f"{r['hypervolume']:.10f} ({r['points']}, {r['iterations']})")]
    if forms != ["default"]:
        columns.append(("solves (failed)", lambda r: "/".join(map(str, r["solves"]))
                        + f" ({'/'.join(map(str, r['failed']))})"))
    columns.append(("load", lambda r: f"{min(r['load']):.2f}-{max(r['load']):.2f}"))
    lines = ["| " + " | ".join(name for name, _ in columns) + " |",
             "|" + "|".join("---" if name in ("checkout", "NLP") else "---:"
                            for name, _ in columns) + "|"]
    for r in result["rows"]:
        lines.append("| " + " | ".join(cell(r) for _, cell in columns) + " |")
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
    parser.add_argument("--stacked", type=int, nargs="+", metavar="K",
                        help="instead: replay the subproblems of one front of this checkout "
                             "K per IPOPT call (a block-diagonal NLP) against one per call "
                             "(--repeats rounds)")
    parser.add_argument("--stacked-map", action="store_true",
                        help="with --stacked: the stacks as CasADi map over MX symbols "
                             "instead of K inlined SX copies")
    parser.add_argument("--formulations", nargs="+", choices=tuple(FORMULATIONS),
                        default=["default"],
                        help="NLPs to time against each other (ratios against the first), "
                             "each in its own processes, alternately")
    parser.add_argument("--cold-cache", action="store_true",
                        help="processes use a new, empty REGENOPT_CACHE_DIR (the untimed "
                             "first process of each variant gives the cold NLP build)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.stacked is not None and any(k < 2 for k in args.stacked):
        parser.error(f"--stacked: every K must be an integer >= 2; got {args.stacked}")
    if args.child:
        (w,) = args.workers
        (form,) = args.formulations
        print(json.dumps(_child(args.points, w, args.repeats, args.problem, form)))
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

    if args.stacked:
        result = replay_stacked(args.problem, args.points, args.repeats, args.stacked,
                                mapped=args.stacked_map)
        table = stacked_markdown(result)
        print(table)
        meta = provenance(benchmark="front_time --stacked", problem=args.problem)
        write_json(f"{args.out}-stacked.json", {**meta, **result, "table_markdown": table})
        return 0

    result = run(args.trees, points=args.points, workers=args.workers, rounds=args.rounds,
                 repeats=args.repeats, problem=args.problem,
                 formulations=args.formulations, cold_cache=args.cold_cache)
    table = markdown(result)
    print(table)
    meta = provenance(benchmark="front_time", problem=args.problem, cpu_count=os.cpu_count())
    write_json(f"{args.out}.json", {**meta, **result, "table_markdown": table})
    header = ["tree", "workers", "formulation", "wall_median", "cpu_median", "ratio_median",
              "first_wall_median", "hypervolume", "points", "iterations"]
    write_csv(f"{args.out}.csv", header, [
        [r["tree"], r["workers"], r["formulation"], float(np.median(r["wall"])),
         float(np.median(r["cpu"])), float(np.median(r["ratio_to_first_tree"])),
         float(np.median(r["first_wall"])), r["hypervolume"], r["points"], r["iterations"]]
        for r in result["rows"]])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
