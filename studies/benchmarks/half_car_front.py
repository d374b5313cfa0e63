"""Benchmark: the 100-point three-objective half-car front (issue 10), NLP build included.

The problem is the preset ``zuo2013-half-regen``: the half car ``zuo2013-half-car`` on an
ISO 8608 class C road at 60 mph with ``ref-ballscrew`` transducers at both axles; variables
front/rear R_e and k2; minimise the Wk-weighted RMS acceleration at the driver's seat and the
worst axle's RMS dynamic/static tyre load (epigraph variable), maximise the total electrical
power; 3·stroke_rms <= 0.08 m per axle. The rear wheel sees the front road (a + b)/V later;
the NLP carries the delayed impulse response g = e^{Aτ} b_f through a Padé-6 scaling-and-
squaring exponential (:func:`regenopt.lyapunov.expm_casadi`).

Reported per repeat: wall time of ``ScalarisedNLP`` + ``solve_front`` (min/median/max over the
repeats), the load average before and after, solved and failed points, IPOPT iterations; and
the accuracy of the NLP's delay term at every front point:

* ``delay error``: max |g_NLP - g_exact| / max |g_exact| against :func:`scipy.linalg.expm`;
* ``index error``: the largest relative difference of the objectives and constraints between
  the NLP and :func:`regenopt.h2.evaluate` (exact delay) at the point's design.

Run::

    python -m studies.benchmarks.half_car_front --points 100 --repeats 3

and the numbers go into the section "Half-car Pareto front" of docs/benchmarks.md
(:func:`regenopt.io.replace_markdown_section`; ``--no-write`` to only print).
"""

from __future__ import annotations

import os

# small dense products (26 x 26) in the delay exponential: one BLAS thread is faster on the
# shared 2-core machine (a study script, not library code; an explicit setting wins)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from regenopt.io import replace_markdown_section  # noqa: E402
from regenopt.optimize import ScalarisedNLP, get_problem, solve_front  # noqa: E402

HEADING = "## Half-car Pareto front"
TARGET_SECONDS = 5.0


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def run_once(points: int) -> dict[str, Any]:
    """One front with its NLP build; timings and the delay-term accuracy at every point."""
    problem = get_problem("zuo2013-half-regen")
    load_before = _load()
    t0 = time.perf_counter()
    c0 = time.process_time()
    nlp = ScalarisedNLP(problem)
    t_build = time.perf_counter() - t0
    front = solve_front(problem, points=points, nlp=nlp)
    seconds = time.perf_counter() - t0
    cpu_seconds = time.process_time() - c0
    load_after = _load()
    delay_errors = []
    for p in front.points:
        u = [v.to_unit(p.design[v.name]) for v in problem.variables]
        delay_errors.append(nlp.delay_error(nlp.covariance_start(u)))
    agreements = [p.model_agreement for p in front.points]
    return {
        "seconds": seconds, "cpu_seconds": cpu_seconds, "build_seconds": t_build, "load_before": load_before,
        "load_after": load_after, "solved": len(front.points), "failed": len(front.failed),
        "failed_statuses": sorted({f.status for f in front.failed}),
        "iterations": front.statistics["iterations"], "solves": front.statistics["solves"],
        "nondominated": len(front.nondominated()),
        "hypervolume": front.nondominated().hypervolume(),
        "delay_error_max": float(np.max(delay_errors)) if delay_errors else float("nan"),
        "delay_error_median": float(np.median(delay_errors)) if delay_errors else float("nan"),
        "index_error_max": float(np.max(agreements)) if agreements else float("nan"),
        "index_error_median": float(np.median(agreements)) if agreements else float("nan"),
        "squarings": nlp.delay_squarings, "delay_norm": nlp.delay_norm,
        "n_x": nlp.n_x, "n_g": nlp.n_g,
    }


def report(runs: list[dict[str, Any]], points: int) -> str:
    """The Markdown section of docs/benchmarks.md."""
    secs = [r["seconds"] for r in runs]
    cpu = [r["cpu_seconds"] for r in runs]
    first = runs[0]
    median = sorted(secs)[len(secs) // 2]
    if median <= TARGET_SECONDS:
        met = "met (median)"
    elif min(secs) <= TARGET_SECONDS:
        met = f"met by the fastest repeat only (median {median:.1f} s)"
    else:
        met = "NOT met"
    before = ", ".join(f"{r['load_before']:.2f}" for r in runs)
    after = ", ".join(f"{r['load_after']:.2f}" for r in runs)
    lines = [
        HEADING,
        "",
        f"`python -m studies.benchmarks.half_car_front --points {points} --repeats "
        f"{len(runs)}` (issue 10): the preset `zuo2013-half-regen` (half car `zuo2013-half-car`, "
        "ISO C, 60 mph, `ref-ballscrew` at both axles; variables front/rear R_e and k2; "
        "objectives driver's-seat comfort (min), worst-axle handling (min, epigraph variable), "
        "total electrical power (max); 3·stroke_rms ≤ 0.08 m per axle), NBI, NLP build "
        "included.",
        "",
        f"python {platform.python_version()}, {os.cpu_count()} cores, OPENBLAS_NUM_THREADS="
        f"{os.environ.get('OPENBLAS_NUM_THREADS')}, load average {before} before the repeats, "
        f"{after} after (the machine is shared: a load of L on 2 cores leaves this process "
        "about 2/L of a core).",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| wall time, min / median / max over {len(runs)} repeats | {min(secs):.1f} / "
        f"{statistics.median(secs):.1f} / {max(secs):.1f} s (NLP build "
        f"{statistics.median(r['build_seconds'] for r in runs):.2f} s) |",
        f"| CPU time of the process, min / median / max | {min(cpu):.1f} / "
        f"{statistics.median(cpu):.1f} / {max(cpu):.1f} s |",
        f"| target ≤ {TARGET_SECONDS:g} s (wall) | {met} |",
        f"| points solved / failed (first repeat) | {first['solved']} / {first['failed']} "
        f"{'(' + ', '.join(first['failed_statuses']) + ')' if first['failed'] else ''}|",
        f"| non-dominated points, hypervolume (ref. 2 m/s², 0.5, 0 W) | {first['nondominated']}, "
        f"{first['hypervolume']:.6g} |",
        f"| IPOPT iterations / solves | {first['iterations']} / {first['solves']} |",
        f"| NLP size | {first['n_x']} variables, {first['n_g']} rows |",
        f"| delay exponential | Padé 6, {first['squarings']} squarings (largest ‖A_s τ‖₁ over "
        f"the box corners {first['delay_norm']:.4g}, margin 1.25) |",
        f"| delay error max / median over the points: max\\|g − g_exact\\|/max\\|g_exact\\| vs "
        f"scipy expm | {max(r['delay_error_max'] for r in runs):.2e} / "
        f"{first['delay_error_median']:.2e} |",
        f"| index error max / median: objectives and limits, NLP vs `regenopt.h2.evaluate` "
        f"(relative) | {max(r['index_error_max'] for r in runs):.2e} / "
        f"{first['index_error_median']:.2e} |",
        "",
        "How the delay enters: g = e^{A_s τ} b_f (scaled states) is 26 NLP variables with the "
        "rows g − E(u) = 0; E is the Padé-6 scaling-and-squaring approximant of "
        "`lyapunov.expm_casadi`, evaluated with its exact first derivatives (forward mode) and "
        "the Hessian contraction Σ μ_i ∇²E_i (forward-over-reverse through the squarings and "
        "the Padé stage, the forward chain reused from the Jacobian at the same point) in "
        "numpy (`regenopt.optimize.nlp.DelayExponential`); the model, Lyapunov rows and "
        "indices stay one SX graph. Where the time goes (cProfile of one 100-point front, "
        "load ≈ 3.6, before the Padé stage went reverse too): the E chain ≈ 40 % (its Hessian "
        "contraction then ≈ 1.9 ms a call, 818 calls), IPOPT with MUMPS and the SX functions ≈ 40 %, the rest the Python driver and "
        "the numeric checks (`h2.evaluate` of every point). History on this machine, same "
        "problem: CasADi MX derivatives of `expm_casadi` in the graph 59-88 s (load 8-10); "
        "numpy forward-over-forward second derivatives 12-25 s (load 6-7); forward-over-reverse "
        "through the squarings only, CPU 5.3-5.7 s (load ≈ 4); the present chain as in the "
        "table. Dropping "
        "E's second derivatives (`delay_hessian=False`) doubles the IPOPT iterations (12 "
        "points: 454 against 219) and the time. The quarter car (no delay) keeps its pure-SX "
        "NLP and the timings above.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.half_car_front",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[2] / "docs"
                                             / "benchmarks.md"))
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    runs = []
    for k in range(args.repeats):
        r = run_once(args.points)
        print(f"repeat {k + 1}: {r['seconds']:.2f} s (CPU {r['cpu_seconds']:.2f} s), "
              f"{r['solved']} solved, {r['failed']} "
              f"failed, delay error {r['delay_error_max']:.2e}, index error "
              f"{r['index_error_max']:.2e}, load {r['load_before']:.2f}", file=sys.stderr)
        runs.append(r)
    text = report(runs, args.points)
    print(text)
    if not args.no_write:
        replace_markdown_section(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
