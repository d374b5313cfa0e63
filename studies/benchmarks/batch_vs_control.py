"""Benchmark: all H2 indices for a batch of designs vs python-control's ``norm(sys, 2)``.

The model is the issue-4 reference transducer (``zuo2013-midsize`` car, ``ref-ballscrew``
transducer with L = 2 mH, J = 3e-5 kg m^2, ISO 2631-1 Wk comfort filter, ISO 8608 class C road
at 60 mph). Designs are drawn (seeded) from the reference problem's box: R_e in [0.1, 100] Ohm
(log-uniform), lead in [5, 20] mm (M = 2 pi / lead), k2 in [10, 40] kN/m.

Timed, per design, on this machine and in one run:

* ``regenopt.batch.BatchEvaluator`` called on N designs (all indices), N as given, on each
  path: the compiled kernel (serial and on 2 threads) and the numpy replay (and optionally
  another version of ``regenopt/batch.py``);
* ``control.norm(sys[k, 0], 2)`` per design on ``LinearSystem.to_statespace()`` (systems built
  beforehand, so only the norm is timed), for the comfort output alone and for every output
  the indices are made of;
* ``regenopt.h2.evaluate`` per design (model build, Lyapunov solve, all indices).

A check compares the batch comfort index with the control norm on the timed designs, and
(``--check``, default 10 000) both paths with the per-design reference ``regenopt.h2`` on random
designs that include unstable, near-stiff and over-stiff ones (verdicts and values).

Run ``python -m studies.benchmarks.batch_vs_control`` from the repository root; it prints a
table and writes the section "Batch evaluation vs python-control" to ``docs/benchmarks.md``
(``--out``).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

import regenopt as ro
from regenopt.batch import BatchEvaluator
from regenopt.io import replace_markdown_section
from regenopt.model import assemble, model_parameters, model_structure

SECTION = "Batch evaluation vs python-control"
#: Outputs whose mean squares regenopt.h2.indices_from_covariance reads for a transducer model.
INDEX_OUTPUTS = ("comfort_weighted", "body_acceleration", "tyre_load_ratio", "stroke",
                 "suspension_velocity", "transducer_force", "current", "load_voltage", "emf")


def reference_setup() -> tuple[ro.QuarterCar, ro.Transducer, ro.Road, float]:
    """The issue-4 reference model: car, transducer, road and speed [m/s]."""
    car = ro.get_vehicle("zuo2013-midsize")
    base = ro.get_transducer("ref-ballscrew")
    from regenopt.analytic import optimal_load_resistance

    r_opt = optimal_load_resistance(M=base.M, k_t=base.k_t, R=base.R, c_p=base.c_p)
    return car, base.with_load(r_opt), ro.Road.iso8608_class("C"), ro.mph(60)


def sample_designs(n: int, seed: int) -> dict[str, np.ndarray]:
    """n designs from the reference box: R_e [Ohm], M [rad/m], k2 [N/m]."""
    rng = np.random.default_rng(seed)
    return {
        "R_e": 10 ** rng.uniform(-1.0, 2.0, n),
        "M": 2 * np.pi / rng.uniform(5e-3, 20e-3, n),
        "k2": rng.uniform(1e4, 4e4, n),
    }


def _best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def load_baseline(path: Path) -> type:
    """``BatchEvaluator`` of another version of ``regenopt/batch.py`` (e.g. the main
    branch's), imported as a module of this package so that it uses the same core."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("regenopt._baseline_batch", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"--baseline-batch: cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.BatchEvaluator


def check_designs(n: int, seed: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """n designs for the check against the reference: 75 % from the box (with c_0 in
    [0, 800] N s/m and L in [1e-4, 1e-2] H), 10 % unstable (c_0 in [-4000, -1500] N s/m, a
    third with a negative spring), 8 % near-stiff (L = 1e-11 .. 1e-9 H), 5 % very stiff
    (L = 1e-13 .. 1e-12 H), 2 % over-stiff (L = 1e-20 .. 3e-18 H); and the kind of each."""
    rng = np.random.default_rng(seed)
    kind = rng.choice(5, size=n, p=[0.75, 0.1, 0.08, 0.05, 0.02])
    d = {"R_e": 10 ** rng.uniform(-1, 2, n), "M": 2 * np.pi / rng.uniform(5e-3, 20e-3, n),
         "k2": rng.uniform(1e4, 4e4, n), "c_0": rng.uniform(0, 800, n),
         "L": 10 ** rng.uniform(-4, -2, n)}
    unstable = kind == 1
    d["c_0"][unstable] = rng.uniform(-4000, -1500, unstable.sum())
    flip = unstable & (rng.uniform(size=n) < 0.3)
    d["k2"][flip] = -d["k2"][flip]
    for k, (lo, hi) in ((2, (-11, -9)), (3, (-13, -12)), (4, (-20, -17.5))):
        d["L"][kind == k] = 10 ** rng.uniform(lo, hi, (kind == k).sum())
    return d, kind


def check_paths(structure, values, n: int, seed: int) -> dict[str, object]:
    """Both fast paths against regenopt.h2 (Bartels-Stewart per design) on n designs:
    verdict mismatches and the largest relative difference of any index by spread class."""
    import warnings

    from regenopt import h2, lyapunov

    names = ("R_e", "M", "k2", "c_0", "L")
    designs, _ = check_designs(n, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        results = {b: BatchEvaluator(structure, values, names, backend=b)(designs)
                   for b in ("compiled", "replay")}
        classes = {"spread <= 1e7": 0.0, "1e7 < spread <= 1e12": 0.0,
                   "1e12 < spread <= 1e16": 0.0}
        mismatches = {b: 0 for b in results}
        counts = {"stable": 0, "unstable": 0, "refused (too stiff)": 0}
        between = 0.0
        for j in range(n):
            system = assemble(structure, dict(values, **{k: float(designs[k][j])
                                                         for k in names}))
            verdict = lyapunov.stability(system.A)
            refused = verdict.stable and verdict.spread > lyapunov.SPREAD_LIMIT
            counts["unstable" if not verdict.stable else
                   "refused (too stiff)" if refused else "stable"] += 1
            for b, res in results.items():
                if bool(res.stable[j]) != verdict.stable or bool(res.too_stiff[j]) != refused:
                    mismatches[b] += 1
            if not verdict.stable or refused:
                continue
            ref = h2.indices_from_covariance(system, h2.covariance(system))
            cls = ("spread <= 1e7" if verdict.spread <= 1e7 else "1e7 < spread <= 1e12"
                   if verdict.spread <= lyapunov.SPREAD_WARN else "1e12 < spread <= 1e16")
            for k, v in results["compiled"].indices.items():
                if k == "liftoff_probability" or ref[k] == 0.0:
                    continue
                classes[cls] = max(classes[cls], abs(v[j] - ref[k]) / abs(ref[k]))
                between = max(between, abs(v[j] - results["replay"].indices[k][j])
                              / abs(ref[k]))
    return {"n": n, "seed": seed, "counts": counts, "mismatches": mismatches,
            "worst": classes, "between": between,
            "paths": {b: r.metadata["path"] for b, r in results.items()}}


def run(sizes: Sequence[int], control_designs: int, seed: int,
        repeats: int, baseline: Path | None = None, check: int = 0) -> dict[str, object]:
    """Time the batch paths, python-control and evaluate (and a baseline batch.py);
    per-design times in seconds, every round kept."""
    import control

    loads = [os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")]
    car, tr, road, speed = reference_setup()
    structure = model_structure(car, tr, road, "iso2631")
    values = model_parameters(car, tr, road, speed)
    varying = ("R_e", "M", "k2")

    t0 = time.perf_counter()
    evaluators = {"compiled": BatchEvaluator(structure, values, varying, backend="compiled")}
    build_s = time.perf_counter() - t0
    evaluators["compiled, 2 threads"] = BatchEvaluator(structure, values, varying,
                                                       backend="compiled", threads=2)
    t0 = time.perf_counter()
    evaluators["replay"] = BatchEvaluator(structure, values, varying, backend="replay")
    build_replay_s = time.perf_counter() - t0
    if baseline is not None:
        evaluators["baseline"] = load_baseline(baseline)(structure, values, varying)
    batches = {n: sample_designs(n, seed) for n in sizes}
    for ev in evaluators.values():
        for d in batches.values():
            ev(d)  # warm-up

    designs = sample_designs(control_designs, seed + 1)
    systems = []
    for j in range(control_designs):
        v = dict(values, **{k: float(a[j]) for k, a in designs.items()})
        systems.append(assemble(structure, v).to_statespace())
    rows = {name: systems[0].output_labels.index(name) for name in INDEX_OUTPUTS}
    k_comfort = rows["comfort_weighted"]

    def norms_one() -> list[float]:
        return [control.norm(s[k_comfort, 0], 2) for s in systems]

    def norms_all() -> None:
        for s in systems:
            for k in rows.values():
                control.norm(s[k, 0], 2)

    def per_design_evaluate() -> None:
        for j in range(control_designs):
            t = dataclasses.replace(tr, R_e=float(designs["R_e"][j]), M=float(designs["M"][j]))
            c = dataclasses.replace(car, k2=float(designs["k2"][j]))
            ro.evaluate(c, t, road, speed)

    comfort_control = np.array(norms_one())
    # rounds interleave the methods, so that a changing machine load hits all of them alike;
    # the evaluators take turns in being first (caches cooled by the others)
    batch = {name: {n: [] for n in sizes} for name in evaluators}
    one: list[float] = []
    every: list[float] = []
    evaluate_s: list[float] = []
    order = list(evaluators)
    for r in range(repeats):
        for n, d in batches.items():
            for name in order[r % len(order):] + order[:r % len(order)]:
                ev = evaluators[name]
                batch[name][n].append(_best(lambda d=d, ev=ev: ev(d), 1) / n)
        one.append(_best(norms_one, 1) / control_designs)
        if r < 2:
            every.append(_best(norms_all, 1) / control_designs)
            evaluate_s.append(_best(per_design_evaluate, 1) / control_designs)
        loads.append(os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"))
        print(f"round {r + 1}/{repeats}: " + "; ".join(
            f"{name} " + ", ".join(f"N = {n} {batch[name][n][-1] * 1e6:.2f}" for n in sizes)
            for name in evaluators)
              + f" us/design; control.norm one output {one[-1] * 1e6:.1f} us; load "
              f"{loads[-1]:.1f}", file=sys.stderr)

    check_ev = evaluators["compiled"](designs).indices["comfort_weighted_rms_m_s2"]
    agreement = float(np.max(np.abs(check_ev - comfort_control) / comfort_control))
    mine = evaluators["compiled"](batches[sizes[0]])
    path_agreement = {}
    for name, ev in evaluators.items():
        theirs = ev(batches[sizes[0]])
        path_agreement[name] = max(
            float(np.max(np.abs(mine.indices[k] - theirs.indices[k])
                         / np.maximum(np.abs(theirs.indices[k]), 1e-300)))
            for k in theirs.indices)
    fast = evaluators["compiled"]
    n_out = fast.n_checks + len(fast.index_names)
    return {
        "sizes": list(sizes), "batch": batch, "build_s": build_s,
        "build_replay_s": build_replay_s, "control_one": one,
        "control_all": every, "control_outputs": len(rows), "evaluate": evaluate_s,
        "control_designs": control_designs, "agreement": agreement, "seed": seed,
        "repeats": repeats, "q": values["q"], "R_e_representative": tr.R_e, "loads": loads,
        "baseline": None if baseline is None else str(baseline),
        "path_agreement": path_agreement, "metadata": fast.metadata,
        "n_instructions": fast.n_instructions,
        "bytes_per_design": 8 * (len(varying) + n_out + len(fast.index_names) + 2),
        "check": check_paths(structure, values, check, seed + 2) if check else None,
    }


def _mmm(values: Sequence[float], scale: float = 1e6, fmt: str = ".2f") -> str:
    """min / median / max."""
    import statistics

    return " / ".join(format(v * scale, fmt)
                      for v in (min(values), statistics.median(values), max(values)))


def report(r: dict, command: str) -> str:
    """The markdown section with the command, the machine and the numbers."""
    import casadi

    loads = r["loads"]
    lines = [
        f"## {SECTION}",
        "",
        "All performance indices (`regenopt.h2.INDEX_UNITS`) for a batch of designs of the",
        "reference transducer model (zuo2013-midsize car, ref-ballscrew with L = 2 mH,",
        "J = 3e-5 kg m^2, ISO 2631-1 Wk filter, ISO 8608 class C at 60 mph, "
        f"q = {r['q']:.4g} m^2/s),",
        "designs drawn from the reference box (R_e 0.1-100 Ohm log-uniform, lead 5-20 mm,",
        f"k2 10-40 kN/m; seed {r['seed']}). {r['repeats']} interleaved rounds (2 for the",
        f"{r['control_outputs']}-output norms and evaluate), each cell min / median / max over "
        "the rounds; python-control's norm",
        "is timed alone on prebuilt `LinearSystem.to_statespace()` systems "
        f"({r['control_designs']} designs). Ratios are medians against medians of the same run.",
        "",
        "Command:",
        "",
        "```",
        command,
        "```",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, CasADi {casadi.__version__}; "
        f"{datetime.date.today().isoformat()}; load average (1 min) {min(loads):.1f} to "
        f"{max(loads):.1f} during the run: the machine was shared with other jobs, so the "
        "absolute times are slower than on an idle machine; the ratios are of the same run.",
        "",
        "| method | time per design [us], min / median / max | all indices | "
        + " | ".join(f"compiled N = {n} faster by" for n in r["sizes"]) + " |",
        "|---|---:|---|" + "---:|" * len(r["sizes"]),
    ]
    import statistics

    med = {name: {n: statistics.median(v) for n, v in per.items()}
           for name, per in r["batch"].items()}
    labels = {"compiled": "`BatchEvaluator`, compiled kernel",
              "compiled, 2 threads": "`BatchEvaluator`, compiled kernel, 2 threads",
              "replay": "`BatchEvaluator`, numpy replay (no compiler)",
              "baseline": f"baseline `BatchEvaluator` ({r['baseline']})"}
    for name, per in r["batch"].items():
        for n in r["sizes"]:
            ratio = "" if name == "compiled" else f"{med[name][n] / med['compiled'][n]:.1f}x"
            lines.append(f"| {labels[name]}, N = {n} | {_mmm(per[n])} | yes | "
                         + " | ".join(ratio if m == n else "" for m in r["sizes"]) + " |")
    baselines = [
        ("`control.norm(sys, 2)`, comfort output only", r["control_one"], "no"),
        (f"`control.norm(sys, 2)`, the {r['control_outputs']} outputs of the indices",
         r["control_all"], "mean squares only"),
        ("`regenopt.h2.evaluate`", r["evaluate"], "yes"),
    ]
    for label, t, full in baselines:
        lines.append(f"| {label} | {_mmm(t, fmt='.1f')} | {full} | "
                     + " | ".join(f"{statistics.median(t) / med['compiled'][n]:.0f}x"
                                  for n in r["sizes"]) + " |")
    lines += [
        "",
        "How: `regenopt.batch` writes the covariance of the block-triangular model (road and "
        "vehicle block, cross block, constant comfort-filter block) and the checks of every "
        "design (residuals, stability certificate) as one CasADi expression graph of the "
        f"varying parameters ({r['n_instructions']} instructions), substitutes it into "
        "`regenopt.h2.indices_from_covariance`, and evaluates it for all designs: compiled "
        "(`regenopt.compiled`: C with GCC vector extensions, 8 designs per SIMD operation, "
        "`-O2 -march=native`, cached by graph in `~/.cache/regenopt`), or replayed with one "
        "numpy operation per instruction where no compiler is found; python-control solves "
        "one dense Lyapunov equation per norm.",
        "",
        f"Path that ran: {r['metadata']['path']} ({r['metadata']['detail']}). Building the "
        f"evaluator took {r['build_s']:.2f} s with the kernel compiled or loaded from the cache "
        f"({r['build_replay_s']:.2f} s for the replay alone); compiling a new graph takes "
        "1-4 s once per machine. Memory per design: the inputs, the kernel's "
        f"outputs and the result, {r['bytes_per_design']} bytes; the kernel's work array is "
        "fixed (its work slots x 8 designs x 8 bytes), the replay's grows with the batch "
        "up to 16 384 designs per pass. Largest relative difference between the batch comfort "
        f"index and `control.norm` on the timed designs: {r['agreement']:.1e}; largest "
        "relative difference of any index between the compiled kernel and each other path: "
        + ", ".join(f"{k} {v:.1e}" for k, v in r["path_agreement"].items() if k != "compiled")
        + ".",
        "",
    ]
    c = r.get("check")
    if c:
        lines += [
            f"Check of both paths against `regenopt.h2` (Bartels-Stewart per design) on "
            f"{c['n']} random designs (seed {c['seed']}; box designs with c_0 and L, unstable, "
            "near-stiff, very stiff and over-stiff ones, `check_designs` in the script): "
            + ", ".join(f"{v} {k}" for k, v in c["counts"].items())
            + " by `regenopt.lyapunov.stability`; verdicts (stable, too stiff) differing from "
            "it: " + ", ".join(f"{k} {v}" for k, v in c["mismatches"].items())
            + ". Largest relative difference of any index (lift-off probability excluded) "
            "from the reference, by eigenvalue spread: "
            + "; ".join(f"{k}: {v:.1e}" for k, v in c["worst"].items())
            + f"; between the compiled kernel and the replay: {c['between']:.1e}. Above a "
            "spread of 1e7 the reference itself loses digits (Bartels-Stewart on the model as "
            "built; tests/test_fast_paths.py names designs where it and Bartels-Stewart on the "
            "balanced model differ, and which the batch matches).",
            "",
        ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the table and write it to ``--out``."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.batch_vs_control",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000],
                        help="batch sizes N (default: 1000 10000)")
    parser.add_argument("--control-designs", type=int, default=200,
                        help="designs timed with control.norm and evaluate (default: 200)")
    parser.add_argument("--repeats", type=int, default=9,
                        help="interleaved timing rounds (default: 9)")
    parser.add_argument("--seed", type=int, default=4, help="random seed (default: 4)")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"),
                        help="markdown file whose section to replace (default: docs/benchmarks.md)")
    parser.add_argument("--check", type=int, default=10000,
                        help="designs checked against regenopt.h2 (0: no check; default "
                             "10000)")
    parser.add_argument("--baseline-batch", type=Path, default=None,
                        help="another regenopt/batch.py (e.g. /work/main/regenopt/batch.py) "
                             "to time in the same rounds")
    args = parser.parse_args(argv)
    if min(args.sizes) < 1 or args.control_designs < 1 or args.repeats < 1 or args.check < 0:
        parser.error("--sizes, --control-designs and --repeats must be >= 1, --check >= 0")
    result = run(args.sizes, args.control_designs, args.seed, args.repeats,
                 args.baseline_batch, args.check)
    command = "python -m studies.benchmarks.batch_vs_control " + " ".join(
        argv if argv is not None else sys.argv[1:])
    text = report(result, command.strip())
    print(text)
    replace_markdown_section(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
