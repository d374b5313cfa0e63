"""Benchmark: all H2 indices for a batch of designs vs python-control's ``norm(sys, 2)``.

The model is the issue-4 reference transducer (``zuo2013-midsize`` car, ``ref-ballscrew``
transducer with L = 2 mH, J = 3e-5 kg m^2, ISO 2631-1 Wk comfort filter, ISO 8608 class C road
at 60 mph). Designs are drawn (seeded) from the reference problem's box: R_e in [0.1, 100] Ohm
(log-uniform), lead in [5, 20] mm (M = 2 pi / lead), k2 in [10, 40] kN/m.

Timed, per design, on this machine and in one run:

* ``regenopt.batch.BatchEvaluator`` called on N designs (all indices), N as given;
* ``control.norm(sys[k, 0], 2)`` per design on ``LinearSystem.to_statespace()`` (systems built
  beforehand, so only the norm is timed), for the comfort output alone and for every output
  the indices are made of;
* ``regenopt.h2.evaluate`` per design (model build, Lyapunov solve, all indices).

A check compares the batch comfort index with the control norm on the timed designs.

Run ``python -m studies.benchmarks.batch_vs_control`` from the repository root; it prints a
table and writes the section "Batch evaluation vs python-control" to ``docs/benchmarks.md``
(``--out``).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import math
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


def run(sizes: Sequence[int], control_designs: int, seed: int,
        repeats: int, baseline: Path | None = None) -> dict[str, object]:
    """Time the three methods (and a baseline batch.py); per-design times in seconds."""
    import control

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    car, tr, road, speed = reference_setup()
    structure = model_structure(car, tr, road, "iso2631")
    values = model_parameters(car, tr, road, speed)

    t0 = time.perf_counter()
    evaluator = BatchEvaluator(structure, values, ("R_e", "M", "k2"))
    build_s = time.perf_counter() - t0
    batches = {n: sample_designs(n, seed) for n in sizes}
    for d in batches.values():
        evaluator(d)  # warm-up
    base_ev = None
    if baseline is not None:
        base_ev = load_baseline(baseline)(structure, values, ("R_e", "M", "k2"))
        for d in batches.values():
            base_ev(d)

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
    # each method's best round counts
    batch = {n: math.inf for n in sizes}
    base = {n: math.inf for n in sizes}
    one = every = evaluate_s = math.inf
    for r in range(repeats):
        for n, d in batches.items():
            # the evaluator timed first in a round meets caches cooled by the other methods:
            # with a baseline, the two take turns
            pair = [(evaluator, batch)] + ([] if base_ev is None else [(base_ev, base)])
            for ev, best in (pair if r % 2 == 0 else pair[::-1]):
                best[n] = min(best[n], _best(lambda d=d, ev=ev: ev(d), 1) / n)
        one = min(one, _best(norms_one, 1) / control_designs)
        if r < 2:
            every = min(every, _best(norms_all, 1) / control_designs)
            evaluate_s = min(evaluate_s, _best(per_design_evaluate, 1) / control_designs)
        print(f"round {r + 1}/{repeats}: batch "
              + ", ".join(f"N = {n} {batch[n] * 1e6:.2f}" for n in sizes)
              + f" us/design; control.norm one output {one * 1e6:.1f}, {len(rows)} outputs "
              f"{every * 1e6:.1f}; evaluate {evaluate_s * 1e6:.1f} us/design"
              + ("" if base_ev is None else "; baseline batch " + ", ".join(
                  f"N = {n} {base[n] * 1e6:.2f}" for n in sizes)), file=sys.stderr)

    check = evaluator(designs).indices["comfort_weighted_rms_m_s2"]
    agreement = float(np.max(np.abs(check - comfort_control) / comfort_control))
    baseline_agreement = None
    if base_ev is not None:
        mine, theirs = evaluator(batches[sizes[0]]), base_ev(batches[sizes[0]])
        baseline_agreement = max(
            float(np.max(np.abs(mine.indices[k] - theirs.indices[k])
                         / np.maximum(np.abs(theirs.indices[k]), 1e-300)))
            for k in theirs.indices)
    return {
        "sizes": list(sizes), "batch": batch, "build_s": build_s, "control_one": one,
        "control_all": every, "control_outputs": len(rows), "evaluate": evaluate_s,
        "control_designs": control_designs, "agreement": agreement, "seed": seed,
        "repeats": repeats, "q": values["q"], "R_e_representative": tr.R_e, "load": load,
        "baseline": None if base_ev is None else str(baseline), "baseline_batch": base,
        "baseline_agreement": baseline_agreement,
    }


def report(r: dict, command: str) -> str:
    """The markdown section with the command, the machine and the numbers."""
    lines = [
        f"## {SECTION}",
        "",
        "All performance indices (`regenopt.h2.INDEX_UNITS`) for a batch of designs of the",
        "reference transducer model (zuo2013-midsize car, ref-ballscrew with L = 2 mH,",
        "J = 3e-5 kg m^2, ISO 2631-1 Wk filter, ISO 8608 class C at 60 mph, "
        f"q = {r['q']:.4g} m^2/s),",
        "designs drawn from the reference box (R_e 0.1-100 Ohm log-uniform, lead 5-20 mm,",
        f"k2 10-40 kN/m; seed {r['seed']}). Best of {r['repeats']} interleaved rounds (2 for the",
        f"{r['control_outputs']}-output norms and evaluate); python-control's norm",
        "is timed alone on prebuilt `LinearSystem.to_statespace()` systems "
        f"({r['control_designs']} designs).",
        "",
        "Command:",
        "",
        "```",
        command,
        "```",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}; "
        f"{datetime.date.today().isoformat()}; load average {r['load']:.1f} when it started "
        "(other processes share the cores; all methods timed in the same run).",
        "",
        "| method | time per design [us] | all indices | "
        + " | ".join(f"batch N = {n} faster by" for n in r["sizes"]) + " |",
        "|---|---:|---|" + "---:|" * len(r["sizes"]),
    ]
    for n in r["sizes"]:
        lines.append(f"| `BatchEvaluator`, N = {n} | {r['batch'][n] * 1e6:.2f} | yes | "
                     + " | ".join("" for _ in r["sizes"]) + " |")
    if r.get("baseline"):
        for n in r["sizes"]:
            lines.append(f"| baseline `BatchEvaluator` ({r['baseline']}), N = {n} | "
                         f"{r['baseline_batch'][n] * 1e6:.2f} | yes | "
                         + " | ".join("" for _ in r["sizes"]) + " |")
    baselines = [
        ("`control.norm(sys, 2)`, comfort output only", r["control_one"], "no"),
        (f"`control.norm(sys, 2)`, the {r['control_outputs']} outputs of the indices",
         r["control_all"], "mean squares only"),
        ("`regenopt.h2.evaluate`", r["evaluate"], "yes"),
    ]
    for label, t, full in baselines:
        lines.append(f"| {label} | {t * 1e6:.1f} | {full} | "
                     + " | ".join(f"{t / r['batch'][n]:.0f}x" for n in r["sizes"]) + " |")
    lines += [
        "",
        "How: `regenopt.batch` writes the covariance of the block-triangular model (road and "
        "vehicle block, cross block, constant comfort-filter block) as one CasADi expression "
        "graph of the varying parameters, substitutes it into "
        "`regenopt.h2.indices_from_covariance` and evaluates the graph for all designs with one "
        "numpy operation per instruction; python-control solves one dense Lyapunov equation per "
        "norm.",
        "",
        "The evaluator's representative design (it fixes the elimination order) is the preset "
        "with R_e = regenopt.analytic.optimal_load_resistance(...) = "
        f"{r['R_e_representative']:.3g} Ohm. Building the evaluator (once per "
        f"model structure and set of varying parameters) took {r['build_s']:.2f} s. Largest "
        "relative difference between the batch comfort index and `control.norm` on the timed "
        f"designs: {r['agreement']:.1e}.",
        "",
    ]
    if r.get("baseline"):
        lines += [
            f"Baseline: the `BatchEvaluator` of `{r['baseline']}`, timed in the same rounds on "
            "the same designs; largest relative difference of any index between the two: "
            f"{r['baseline_agreement']:.1e}.",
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
    parser.add_argument("--baseline-batch", type=Path, default=None,
                        help="another regenopt/batch.py (e.g. /work/main/regenopt/batch.py) "
                             "to time in the same rounds")
    args = parser.parse_args(argv)
    if min(args.sizes) < 1 or args.control_designs < 1 or args.repeats < 1:
        parser.error("--sizes, --control-designs and --repeats must be >= 1")
    result = run(args.sizes, args.control_designs, args.seed, args.repeats,
                 args.baseline_batch)
    command = "python -m studies.benchmarks.batch_vs_control " + " ".join(
        argv if argv is not None else sys.argv[1:])
    text = report(result, command.strip())
    print(text)
    replace_markdown_section(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
