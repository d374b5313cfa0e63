"""Benchmark: full-car ``regenopt.evaluate`` against the quarter car's, and a full-car front.

The models: the ``zuo2013-full-car`` preset (isotropic left/right tracks, two seats) and the
``zuo2013-midsize`` quarter car, both with the ``ref-ballscrew`` transducer at R_e = 5 Ohm on
every corner, ISO 2631-1 weighting, ISO 8608 class C at 60 mph. The full car has 58 states
(4 track-filter, 18 mechanical and electrical, 8 + 8 + 8 Wk filters at the CG and the two
seats, 6 + 6 We filters of pitch and roll) and the exact wheelbase delay.

Timed in one run, rounds interleaving the two vehicles: ``regenopt.evaluate`` per call
(min / median / max over ``--repeats`` rounds of ``--calls`` calls); with ``--batch N`` (default
2000) ``regenopt.batch.BatchEvaluator`` per design on N designs with the four R_e varying
(log-uniform 0.1-100 Ohm), the numpy replay and (unless ``--no-compiled``) the compiled kernel
(``backend="compiled"``: compiled once per machine, minutes, then cached), in interleaved
rounds, with the delayed vectors e^{A11 τ} b1 timed alone (these rows with ``mirror=False``:
the full kernel, as before the split); with ``--symmetric N1,N2`` (default 2000,10000) the
left/right symmetric batch, front/rear R_e (log-uniform 0.1-100 Ohm) and k2 (15-30 kN/m) per
axle, the same value on both sides, which goes through the split kernel of the mirror
(:mod:`regenopt.symmetry`), replay and compiled, with its build and compile time; and, with
``--front N``,
the N-point front of the problem preset ``zuo2013-full-regen`` (``regenopt.optimize
.solve_front`` with its default formulation, NLP build included), ``--front-repeats`` times
(wall and CPU time, iterations, hypervolume, the NLP's delay error against scipy expm and its
disagreement with ``regenopt.evaluate``), and with ``--front-levers M`` the same M-point front
by the NLP before (``formulation="lyapunov"``), by ``"reduced"`` with the whole state's
exponential and by ``"reduced"`` with the filter split, in one run. The load average is
recorded: the ratio is the number to compare, the times depend on the machine's load.

Run ``python -m studies.benchmarks.full_car_evaluate [--front 100 --front-levers 10]`` from the
repository root;
it prints the numbers and writes the section "Full car: evaluate and front" of
``docs/benchmarks.md`` (``--out``).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

import regenopt as ro
from regenopt.io import replace_markdown_section

SECTION = "Full car: evaluate and front"
#: Targets of issue 11.
EVALUATE_RATIO_TARGET = 10.0
FRONT_TARGET_S = 15.0
BATCH_TARGET_US = 30.0
CORNERS = ("front_left", "front_right", "rear_left", "rear_right")


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def time_evaluate(calls: int, repeats: int) -> dict[str, list[float]]:
    """Per-call time of evaluate [s], full car and quarter car, interleaved rounds."""
    full, quarter = ro.get_vehicle("zuo2013-full-car"), ro.get_vehicle("zuo2013-midsize")
    tr, road, speed = (ro.get_transducer("ref-ballscrew").with_load(5.0),
                       ro.Road.iso8608_class("C"), ro.mph(60))
    for v in (full, quarter):
        ro.evaluate(v, tr, road, speed)
    out: dict[str, list[float]] = {"full": [], "quarter": []}
    for _ in range(repeats):
        for key, vehicle in (("full", full), ("quarter", quarter)):
            t = time.perf_counter()
            for _ in range(calls):
                ro.evaluate(vehicle, tr, road, speed)
            out[key].append((time.perf_counter() - t) / calls)
    return out


def time_batch(n: int, repeats: int, compiled: bool, seed: int = 11) -> dict[str, object]:
    """Per-design times [s] of the full-car batch (replay, compiled) and of its delayed
    vectors alone, interleaved rounds; build times [s], graph size and paths."""
    from regenopt.batch import BatchEvaluator
    from regenopt.model import model_parameters, model_structure

    car, tr = ro.get_vehicle("zuo2013-full-car"), ro.get_transducer("ref-ballscrew").with_load(5.0)
    road, speed = ro.Road.iso8608_class("C"), ro.mph(60)
    structure = model_structure(car, tr, road, "iso2631")
    values = model_parameters(car, tr, road, speed)
    varying = tuple(f"{c}.R_e" for c in CORNERS)
    rng = np.random.default_rng(seed)
    designs = {k: 10 ** rng.uniform(-1.0, 2.0, n) for k in varying}
    t = time.perf_counter()
    replay = BatchEvaluator(structure, values, varying, backend="replay", mirror=False)
    build = {"replay": time.perf_counter() - t}
    evaluators = {"replay": replay}
    if compiled:
        t = time.perf_counter()
        evaluators["compiled"] = BatchEvaluator(structure, values, varying, backend="compiled",
                                                mirror=False)
        build["compiled"] = time.perf_counter() - t
    times: dict[str, list[float]] = {k: [] for k in evaluators}
    times["delay"] = []
    P = np.vstack([designs[k] for k in varying])
    for ev in evaluators.values():
        ev(designs)   # warm-up
    for _ in range(repeats):
        for key, ev in evaluators.items():
            t = time.perf_counter()
            ev(designs)
            times[key].append((time.perf_counter() - t) / n)
        out = replay._model(P)
        t = time.perf_counter()
        replay._delayed_vectors(out, designs, P)
        times["delay"].append((time.perf_counter() - t) / n)
    return {"times": times, "build": build, "n": n,
            "instructions": replay.n_instructions,
            "detail": {k: ev.metadata["detail"] for k, ev in evaluators.items()}}


def symmetric_designs(n: int, seed: int = 11) -> dict[str, np.ndarray]:
    """n left/right symmetric designs: per axle R_e log-uniform 0.1-100 Ohm and k2 uniform
    15-30 kN/m, the same on both sides."""
    rng = np.random.default_rng(seed)
    designs: dict[str, np.ndarray] = {}
    for axle in ("front", "rear"):
        r_e, k2 = 10 ** rng.uniform(-1.0, 2.0, n), rng.uniform(1.5e4, 3e4, n)
        for side in ("left", "right"):
            designs[f"{axle}_{side}.R_e"], designs[f"{axle}_{side}.k2"] = r_e, k2
    return designs


def time_symmetric_batch(sizes: Sequence[int], repeats: int, compiled: bool
                         ) -> dict[str, object]:
    """Per-design times [s] of the split kernel on symmetric designs (replay, compiled) for
    each N of ``sizes``, interleaved rounds; build times [s] (the compiled one includes the
    compilation unless the kernel was cached), graph sizes and paths."""
    from regenopt.batch import BatchEvaluator
    from regenopt.model import model_parameters, model_structure

    car, tr = ro.get_vehicle("zuo2013-full-car"), ro.get_transducer("ref-ballscrew").with_load(5.0)
    road, speed = ro.Road.iso8608_class("C"), ro.mph(60)
    structure = model_structure(car, tr, road, "iso2631")
    values = model_parameters(car, tr, road, speed)
    varying = tuple(f"{c}.{k}" for c in CORNERS for k in ("R_e", "k2"))
    t = time.perf_counter()
    evaluators = {"replay": BatchEvaluator(structure, values, varying, backend="replay")}
    build = {"replay": time.perf_counter() - t}
    if compiled:
        t = time.perf_counter()
        evaluators["compiled"] = BatchEvaluator(structure, values, varying, backend="compiled")
        build["compiled"] = time.perf_counter() - t
    designs = {n: symmetric_designs(n) for n in sizes}
    times = {(key, n): [] for key in evaluators for n in sizes}
    rows = {}
    for n in sizes:
        for ev in evaluators.values():
            rows[n] = ev(designs[n]).metadata["mirror_rows"]   # warm-up
    for _ in range(repeats):
        for n in sizes:
            for key, ev in evaluators.items():
                t = time.perf_counter()
                ev(designs[n])
                times[key, n].append((time.perf_counter() - t) / n)
    ev = evaluators["replay"]
    return {"times": times, "build": build, "sizes": tuple(sizes), "rows": rows,
            "instructions": ev.n_instructions, "delay_instructions": ev.n_delay_instructions,
            "detail": {k: e.metadata["detail"] for k, e in evaluators.items()}}


def time_front(points: int, formulation: str = "auto", **options: object) -> dict[str, object]:
    """One N-point front of ``zuo2013-full-regen`` (NLP build included): wall and CPU time
    [s], build time [s], the front, its size, its largest delay error (the NLP's delayed
    columns against scipy expm of the whole state) and model disagreement, and the load
    before and after."""
    from regenopt.optimize import ScalarisedNLP, get_problem, solve_front

    problem = get_problem("zuo2013-full-regen")
    load0 = _load()
    t, c = time.perf_counter(), time.process_time()
    nlp = ScalarisedNLP(problem, formulation=formulation, **options)
    build = time.perf_counter() - t
    front = solve_front(problem, points=points, nlp=nlp)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    delay = max(nlp.delay_error(nlp.covariance_start(
        [v.to_unit(p.design[v.name]) for v in problem.variables])) for p in front.points)
    return {"wall": wall, "cpu": cpu, "build": build, "front": front, "nlp": nlp,
            "delay_error": delay, "load": (load0, _load()),
            "agreement": max(p.model_agreement for p in front.points)}


def front_rows(points: int, repeats: int, baseline: int) -> tuple[list[str], list[str]]:
    """Table rows and notes of the front: ``repeats`` N-point fronts with the default
    formulation, and with ``baseline`` > 0 the same ``baseline``-point front by each lever
    in one run (``lyapunov``: the NLP before, the covariance entries and the whole state's
    exponential as IPOPT variables; ``reduced`` without the filter split; ``reduced``)."""
    runs = [time_front(points) for _ in range(repeats)]
    first = runs[0]
    front, nlp = first["front"], first["nlp"]
    st = front.statistics
    walls = [r["wall"] for r in runs]
    met = (("yes" if statistics.median(walls) <= FRONT_TARGET_S else "no") if points >= 100
           else "not this size")
    rows = [
        f"| front of zuo2013-full-regen, {points} points, formulation `{nlp.formulation}` "
        f"(`auto`; NLP build included), {repeats} repeats | wall "
        f"{_spread(walls, 1.0, 's')}, CPU {_spread([r['cpu'] for r in runs], 1.0, 's')} "
        f"(NLP build {statistics.median([r['build'] for r in runs]):.2f} s) | "
        f"<= {FRONT_TARGET_S:g} s for 100: {met} |",
        f"| of it: points solved / failed, IPOPT iterations / solves | {len(front.points)} / "
        f"{len(front.failed)}, {st['iterations']} / {st['solves']} | |",
        f"| hypervolume (ref. 2 m/s^2, 0.5, 0 W), non-dominated points | "
        f"{front.hypervolume():.6f}, {len(front.nondominated().points)} | |",
    ]
    notes = [
        f"Front: NLP of {nlp.n_x} variables and {nlp.n_g} rows; delayed columns from the "
        f"{len(nlp.delay_split.vehicle) if nlp.delay_split else nlp.n_states}-state block, Pade 6 "
        f"with {nlp.delay_squarings} squarings; largest delay error against scipy expm over "
        f"the points {first['delay_error']:.2g}, largest disagreement of objectives and limits "
        f"with `regenopt.evaluate` {first['agreement']:.2g}; load "
        + ", ".join(f"{a:.1f} -> {b:.1f}" for a, b in (r["load"] for r in runs)) + "."]
    if baseline:
        levers = [("lyapunov", "`lyapunov` (the NLP before: 1711 covariance entries and the "
                   "58-state exponential as IPOPT variables)", {}),
                  ("reduced", "`reduced`, 58-state exponential (`split_filters=False`)",
                   {"split_filters": False}),
                  ("reduced", "`reduced`, 22-state exponential and the filter split", {})]
        results = [time_front(baseline, form, **opts) for form, _, opts in levers]
        ref = results[0]
        for (_, label, _), r in zip(levers, results):
            f = r["front"]
            hv = f.hypervolume()
            rows.append(
                f"| {baseline} points, {label} | wall {r['wall']:.3g} s, CPU {r['cpu']:.3g} s "
                f"(build {r['build']:.2f} s; {ref['wall'] / r['wall']:.1f}x the first), "
                f"{f.statistics['iterations']} iterations, hypervolume {hv:.6f} "
                f"({(hv - ref['front'].hypervolume()) / ref['front'].hypervolume():+.2e}), "
                f"{len(f.points)} / {len(f.failed)} points solved / failed | |")
        notes.append("Levers, same run, load " + ", ".join(
            f"{a:.1f} -> {b:.1f}" for a, b in (r["load"] for r in results)) + ".")
    return rows, notes


def _spread(values: Sequence[float], scale: float, unit: str) -> str:
    return (f"{min(values) * scale:.3g} / {statistics.median(values) * scale:.3g} / "
            f"{max(values) * scale:.3g} {unit}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--front", type=int, default=0, metavar="N",
                        help="also time an N-point front of zuo2013-full-regen (0: no)")
    parser.add_argument("--front-repeats", type=int, default=3, metavar="R",
                        help="repeats of the front (default 3)")
    parser.add_argument("--front-levers", type=int, default=0, metavar="M",
                        help="also an M-point front by each formulation (the NLP before, "
                             "reduced without and with the filter split), same run (0: no)")
    parser.add_argument("--batch", type=int, default=2000, metavar="N",
                        help="designs of the batch rows (0: no batch rows; default 2000)")
    parser.add_argument("--no-compiled", action="store_true",
                        help="no compiled batch row (compiling the full car's kernel takes "
                             "minutes, once per machine)")
    parser.add_argument("--symmetric", default="2000,10000", metavar="N1,N2",
                        help="designs of the symmetric (split kernel) batch rows, comma "
                             "separated (0: none; default 2000,10000)")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"))
    args = parser.parse_args(argv)
    load0 = _load()
    times = time_evaluate(args.calls, args.repeats)
    ratios = [f / q for f, q in zip(times["full"], times["quarter"])]
    lines = [
        f"## {SECTION}",
        "",
        f"Measured {datetime.date.today().isoformat()} on {platform.machine()} "
        f"({os.cpu_count()} cores), Python {platform.python_version()}, load average "
        f"{load0:.1f} at the start; `"
        + " ".join(["python -m studies.benchmarks.full_car_evaluate",
                    *(argv if argv is not None else sys.argv[1:])]) + "`.",
        "",
        "| quantity | min / median / max | target |",
        "|---|---|---|",
        f"| `evaluate`, full car (58 states) | {_spread(times['full'], 1e3, 'ms')} | |",
        f"| `evaluate`, quarter car (13 states) | {_spread(times['quarter'], 1e3, 'ms')} | |",
        f"| ratio full / quarter (same round) | {_spread(ratios, 1.0, '')} | "
        f"<= {EVALUATE_RATIO_TARGET:g} |",
    ]
    batch_notes: list[str] = []
    if args.batch:
        b = time_batch(args.batch, args.repeats, not args.no_compiled)
        bt = b["times"]
        lines.append(f"| batch, numpy replay, N = {b['n']} (four R_e) | "
                     f"{_spread(bt['replay'], 1e6, 'us')} per design | |")
        if "compiled" in bt:
            med = statistics.median(bt["compiled"]) * 1e6
            gain = statistics.median(bt["replay"]) / statistics.median(bt["compiled"])
            met = "yes" if med <= BATCH_TARGET_US else "no"
            lines.append(f"| batch, compiled kernel (`backend=\"compiled\"`), N = {b['n']} | "
                         f"{_spread(bt['compiled'], 1e6, 'us')} per design (replay / compiled, "
                         f"medians: {gain:.1f}x) | <= {BATCH_TARGET_US:g} us: {met} |")
        lines.append(f"| of it: the delayed vectors e^(A11 tau) b1 (numpy, "
                     f"`expm_times_batch`) | {_spread(bt['delay'], 1e6, 'us')} per design | |")
        batch_notes.append(
            f"Batch: graph of {b['instructions']} instructions; built in "
            + ", ".join(f"{k} {v:.1f} s" for k, v in b["build"].items())
            + " (" + "; ".join(f"{k}: {v}" for k, v in b["detail"].items()) + ").")
    try:
        sizes = [int(v) for v in args.symmetric.split(",") if int(v) > 0]
    except ValueError:
        parser.error(f"--symmetric must be comma-separated integers; got {args.symmetric!r}")
    if sizes:
        sb = time_symmetric_batch(sizes, args.repeats, not args.no_compiled)
        for n in sb["sizes"]:
            for key in sb["build"]:
                values = sb["times"][key, n]
                med = statistics.median(values) * 1e6
                target = (f"<= {BATCH_TARGET_US:g} us: {'yes' if med <= BATCH_TARGET_US else 'no'}"
                          if key == "compiled" else "")
                lines.append(f"| symmetric batch, split kernel, {key}, N = {n} (front/rear "
                             f"R_e and k2; {sb['rows'][n]}) | {_spread(values, 1e6, 'us')} per "
                             f"design | {target} |")
        batch_notes.append(
            f"Symmetric batch (the mirror split, regenopt.symmetry): graph of "
            f"{sb['instructions']} instructions and {sb['delay_instructions']} of the delayed "
            "vectors (compiled only); built in "
            + ", ".join(f"{k} {v:.1f} s" for k, v in sb["build"].items())
            + " (" + "; ".join(f"{k}: {v}" for k, v in sb["detail"].items()) + ").")
    if args.front:
        rows, notes = front_rows(args.front, args.front_repeats, args.front_levers)
        lines += rows
        batch_notes += notes
    lines += ["", *batch_notes, "", f"Load average at the end: {_load():.1f}."]
    text = "\n".join(lines)
    print(text)
    replace_markdown_section(args.out, text)
    print(f"wrote section {SECTION!r} of {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
