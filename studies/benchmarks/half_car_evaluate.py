"""Benchmark: half-car ``regenopt.evaluate`` against the quarter car's, and the half-car batch.

The models: the ``zuo2013-half-car`` preset (corners of ``zuo2013-midsize``, a = 1.2 m,
b = 1.5 m, I_pitch = 1200 kg m^2, driver's seat at x = -0.2 m) and the ``zuo2013-midsize``
quarter car, both with the ``ref-ballscrew`` transducer (L = 2 mH, J = 3e-5 kg m^2) at
R_e = 5 Ohm on every corner, ISO 2631-1 Wk comfort weighting, ISO 8608 class C road at 60 mph.
The half car has 26 states (10 mechanical and electrical, 8 + 8 of the two comfort filters)
and the exact wheelbase delay (one matrix exponential per evaluation); the quarter car 13.

Timed, on this machine and in one run (rounds interleave the methods):

* ``regenopt.evaluate`` per call, half car and quarter car (``--calls`` calls per round;
  min / median / max of the per-call time over ``--repeats`` rounds), in two fresh
  interpreters: one BLAS thread (``OPENBLAS_NUM_THREADS=1``) and the threads as inherited;
* ``regenopt.batch.BatchEvaluator`` per design, half car (front and rear R_e and k2 varying,
  the issue's design variables) and quarter car (R_e and k2), N designs per call; the half
  car replayed, compiled, and compiled with ``threads=2``, and its two compiled kernels
  (the delayed vector, the main graph) each alone, with one thread and with two (and the
  CPU time over the wall time of each, which says whether both threads ran);
* with ``--baseline-batch PATH`` (another version of ``regenopt/batch.py``, e.g. the main
  branch's, imported as a module of this package: the same ``regenopt.lyapunov`` and
  ``regenopt.compiled``), its half-car compiled kernels in the same rounds, whole batch and
  main kernel.

Run ``python -m studies.benchmarks.half_car_evaluate`` from the repository root; it prints the
numbers and writes the section "Half car: evaluate and batch" of ``docs/benchmarks.md``
(``--out``).
"""

from __future__ import annotations

import argparse
import dataclasses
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
from regenopt.batch import BatchEvaluator
from regenopt.io import replace_markdown_section
from regenopt.model import model_parameters, model_structure

from regenopt.lyapunov import VECTOR_SQUARINGS

from .batch_vs_control import load_baseline  # another batch.py, same core

SECTION = "Half car: evaluate and batch"
#: Targets of issue 10.
EVALUATE_RATIO_TARGET = 3.0
BATCH_TARGET_US = 10.0


def setup() -> tuple[ro.HalfCar, ro.QuarterCar, ro.Transducer, ro.Road, float]:
    """Half car, quarter car, transducer, road and speed [m/s] of the benchmark."""
    return (ro.get_vehicle("zuo2013-half-car"), ro.get_vehicle("zuo2013-midsize"),
            ro.get_transducer("ref-ballscrew").with_load(5.0), ro.Road.iso8608_class("C"),
            ro.mph(60))


def half_car_designs(n: int, seed: int) -> dict[str, np.ndarray]:
    """n designs: front and rear R_e in [0.1, 100] Ohm (log-uniform), k2 in [10, 40] kN/m."""
    rng = np.random.default_rng(seed)
    return {"front.R_e": 10 ** rng.uniform(-1.0, 2.0, n),
            "rear.R_e": 10 ** rng.uniform(-1.0, 2.0, n),
            "front.k2": rng.uniform(1e4, 4e4, n), "rear.k2": rng.uniform(1e4, 4e4, n)}


def quarter_car_designs(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"R_e": 10 ** rng.uniform(-1.0, 2.0, n), "k2": rng.uniform(1e4, 4e4, n)}


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def time_evaluate(calls: int, repeats: int) -> dict[str, list[float]]:
    """Per-call time of evaluate, half car and quarter car, interleaved rounds [s]."""
    half, quarter, tr, road, speed = setup()
    ro.evaluate(half, tr, road, speed)
    ro.evaluate(quarter, tr, road, speed)

    def per_call(vehicle: object) -> float:
        t = time.perf_counter()
        for _ in range(calls):
            ro.evaluate(vehicle, tr, road, speed)
        return (time.perf_counter() - t) / calls

    out: dict[str, list[float]] = {"half": [], "quarter": [], "loads": [_load()]}
    for _ in range(repeats):
        out["half"].append(per_call(half))
        out["quarter"].append(per_call(quarter))
        out["loads"].append(_load())
    return out


def evaluate_in_child(calls: int, repeats: int, blas_threads: str | None) -> dict:
    """:func:`time_evaluate` in a fresh interpreter, with ``OPENBLAS_NUM_THREADS`` (and
    ``OMP_NUM_THREADS``) set to ``blas_threads`` or inherited (None): the BLAS thread count
    can only be chosen before numpy is imported, and on a loaded 2-core machine OpenBLAS's
    threads slow the 26 x 26 half-car solves several times over."""
    import json
    import subprocess

    env = dict(os.environ)
    if blas_threads is not None:
        env["OPENBLAS_NUM_THREADS"] = env["OMP_NUM_THREADS"] = blas_threads
    done = subprocess.run(
        [sys.executable, "-m", "studies.benchmarks.half_car_evaluate", "--child-evaluate",
         "--calls", str(calls), "--repeats", str(repeats)],
        env=env, capture_output=True, text=True, check=True)
    result = json.loads(done.stdout)
    result["blas_threads"] = env.get("OPENBLAS_NUM_THREADS", "default")
    return result


def run(calls: int, repeats: int, sizes: Sequence[int], seed: int, compiled: bool = True,
        baseline: Path | None = None) -> dict[str, object]:
    """Time evaluate (per call, in child processes) and the batch (per design) [s]."""
    half, quarter, tr, road, speed = setup()
    loads = [_load()]
    t0 = time.perf_counter()
    half_ev = BatchEvaluator(model_structure(half, tr, road, "iso2631"),
                             model_parameters(half, tr, road, speed),
                             ("front.R_e", "rear.R_e", "front.k2", "rear.k2"), backend="replay")
    build_half = time.perf_counter() - t0
    t0 = time.perf_counter()
    quarter_ev = BatchEvaluator(model_structure(quarter, tr, road, "iso2631"),
                                model_parameters(quarter, tr, road, speed), ("R_e", "k2"))
    build_quarter = time.perf_counter() - t0
    # the compiled kernels of the half car's graphs (what backend="auto" compiles at the first
    # batch of 2000 designs), compiled once per machine (cached), so the build time is the
    # compilation or the cache load
    t0 = time.perf_counter()
    half_c = BatchEvaluator(model_structure(half, tr, road, "iso2631"),
                            model_parameters(half, tr, road, speed),
                            ("front.R_e", "rear.R_e", "front.k2", "rear.k2"),
                            backend="compiled") if compiled else None
    build_half_c = time.perf_counter() - t0
    # the same kernels (cached by now) splitting a batch over two threads
    half_c2 = BatchEvaluator(model_structure(half, tr, road, "iso2631"),
                             model_parameters(half, tr, road, speed),
                             ("front.R_e", "rear.R_e", "front.k2", "rear.k2"),
                             backend="compiled", threads=2) if compiled else None
    half_base = (load_baseline(baseline)(model_structure(half, tr, road, "iso2631"),
                                         model_parameters(half, tr, road, speed),
                                         ("front.R_e", "rear.R_e", "front.k2", "rear.k2"),
                                         backend="compiled")
                 if compiled and baseline is not None else None)
    half_b = {n: half_car_designs(n, seed) for n in sizes}
    quarter_b = {n: quarter_car_designs(n, seed) for n in sizes}
    for n in sizes:   # warm-up
        half_ev(half_b[n])
        quarter_ev(quarter_b[n])

    def per_design(ev: BatchEvaluator, d: dict[str, np.ndarray], n: int) -> float:
        t = time.perf_counter()
        ev(d)
        return (time.perf_counter() - t) / n

    cpu: dict[str, list[float]] = {}

    def timed(key: str, fn: object, n: int) -> float:
        """Wall time of ``fn()`` per design [s]; its CPU time over its wall time goes to
        ``cpu[key]`` (about 2 where two threads ran side by side)."""
        c, t = time.process_time(), time.perf_counter()
        fn()
        wall = time.perf_counter() - t
        cpu.setdefault(key, []).append((time.process_time() - c) / wall)
        return wall / n

    def delay_per_design(ev: BatchEvaluator, d: dict[str, np.ndarray], n: int,
                         key: str = "delay") -> float:
        """The delayed vectors e^{A11 τ} b1 alone (compiled graph or numpy) [s per design]."""
        P = np.vstack([d[k] for k in ev.varying])
        out = ev._model(P)
        return timed(key, lambda: ev._delayed_vectors(out, d, P), n)

    def main_per_design(ev: BatchEvaluator, d: dict[str, np.ndarray], n: int,
                        key: str = "main") -> float:
        """The main kernel alone (parameters and g1 -> checks and indices) [s per design]."""
        P = np.vstack([d[k] for k in ev.varying])
        G = ev._delayed_vectors(ev._model(P), d, P)
        return timed(key, lambda: ev._fast(P, G), n)

    def robust_per_design(ev: BatchEvaluator, d: dict[str, np.ndarray], n: int) -> float:
        """The robust path's recomputation of the designs the fast path hands over, per design
        of the whole batch [s]."""
        P = np.vstack([d[k] for k in ev.varying])
        G = ev._delayed_vectors(ev._model(P), d, P)
        checks = ev._fast(P, G)[0]
        stable, certain, redo = ev._verdicts(checks)
        idx = np.flatnonzero(redo | ~certain)
        certified = (certain & stable & (checks[1] <= ev.RESIDUAL_TOLERANCE))[idx]
        t = time.perf_counter()
        if idx.size:      # as BatchEvaluator.__call__ does
            ev._robust(ev._model(P[:, idx]), np.arange(idx.size), certified)
        return (time.perf_counter() - t) / n

    evaluate_runs = [evaluate_in_child(calls, repeats, "1"),
                     evaluate_in_child(calls, repeats, None)]
    for e in evaluate_runs:
        loads += e["loads"]
        print(f"evaluate, BLAS threads {e['blas_threads']}: half "
              f"{min(e['half']) * 1e3:.3f} ms, quarter {min(e['quarter']) * 1e3:.3f} ms (best)",
              file=sys.stderr)
    b_half: dict[int, list[float]] = {n: [] for n in sizes}
    b_quarter: dict[int, list[float]] = {n: [] for n in sizes}
    b_half_c: dict[int, list[float]] = {n: [] for n in sizes}
    b_half_c2: dict[int, list[float]] = {n: [] for n in sizes}
    delay_numpy: list[float] = []
    delay_graph: list[float] = []
    main_kernel: list[float] = []
    delay_graph_2: list[float] = []
    main_kernel_2: list[float] = []
    robust: list[float] = []
    b_base: dict[int, list[float]] = {n: [] for n in sizes}
    main_base: list[float] = []
    big = max(sizes)
    for r in range(repeats):
        for n in sizes:
            b_half[n].append(per_design(half_ev, half_b[n], n))
            b_quarter[n].append(per_design(quarter_ev, quarter_b[n], n))
            if half_c is not None:
                b_half_c[n].append(per_design(half_c, half_b[n], n))
                b_half_c2[n].append(per_design(half_c2, half_b[n], n))
            if half_base is not None:
                b_base[n].append(per_design(half_base, half_b[n], n))
        delay_numpy.append(delay_per_design(half_ev, half_b[big], big, "delay numpy"))
        if half_c is not None:
            delay_graph.append(delay_per_design(half_c, half_b[big], big))
            main_kernel.append(main_per_design(half_c, half_b[big], big))
            delay_graph_2.append(delay_per_design(half_c2, half_b[big], big, "delay 2"))
            main_kernel_2.append(main_per_design(half_c2, half_b[big], big, "main 2"))
            robust.append(robust_per_design(half_c, half_b[big], big))
        if half_base is not None:
            main_base.append(main_per_design(half_base, half_b[big], big, "main baseline"))
        loads.append(_load())
        print(f"round {r + 1}/{repeats}: batch "
              + ", ".join(f"N = {n}: half {b_half[n][-1] * 1e6:.1f}, quarter "
                          f"{b_quarter[n][-1] * 1e6:.2f} us/design" for n in sizes),
              file=sys.stderr)

    # squarings of the batched expm of the delayed vector (as in regenopt.batch._expm_times)
    d = half_b[max(sizes)]
    out = half_ev._model(np.vstack([d[k] for k in half_ev.varying]))
    A11 = np.zeros((half_ev.n1, half_ev.n1, out[0].shape[1]))
    A11[half_ev._a11_at] = out[0]
    delay = out[half_ev._mo["delays"]][1] - out[half_ev._mo["delays"]][0]
    scale = half_ev._balance
    norm = (np.abs(A11 * (scale[None, :] / scale[:, None])[:, :, None]).sum(axis=0).max(axis=0)
            * delay)
    squarings = np.ceil(np.log2(np.maximum(norm, 0.5) / 0.5))
    # squarings run per SIMD vector of the compiled kernel: the most among its designs, the
    # designs ordered by their counts in windows (regenopt.compiled.Iteration), the last
    # VECTOR_SQUARINGS on the vector (every design scaled by at least 2^VECTOR_SQUARINGS)
    from regenopt import compiled as _compiled

    lanes, window = _compiled.LANES, _compiled._WINDOW * _compiled.LANES
    # (the kernel's degree-7 approximant: its own target)
    from regenopt.lyapunov import PADE7_TARGET

    steps = np.maximum(np.ceil(np.log2(np.maximum(norm, PADE7_TARGET) / PADE7_TARGET)),
                       VECTOR_SQUARINGS) - VECTOR_SQUARINGS
    block_steps = [float(np.max(np.sort(steps[w:w + window])[b:b + lanes]))
                   for w in range(0, steps.size, window)
                   for b in range(0, min(window, steps.size - w), lanes)]
    steps_per_design = float(np.mean(block_steps))
    it = half_ev._delay_function
    delay_per_design_instr = it.n_instructions(steps_per_design)

    # designs the fast path hands to the robust path (residual, certificate, amplification)
    P = np.vstack([d[k] for k in half_ev.varying])
    checks, _ = half_ev._fast(P, half_ev._delayed_vectors(out, d, P))
    _, certain, redo = half_ev._verdicts(checks)
    recomputed = int(np.sum(redo | ~certain))

    # the numbers agree: batch vs evaluate on a few designs (half car, exact delay)
    check = half_car_designs(5, seed + 1)
    got = half_ev(check)
    worst = 0.0
    for j in range(5):
        car = dataclasses.replace(
            half, front=dataclasses.replace(half.front, k2=float(check["front.k2"][j])),
            rear=dataclasses.replace(half.rear, k2=float(check["rear.k2"][j])))
        susp = {"front": dataclasses.replace(tr, R_e=float(check["front.R_e"][j])),
                "rear": dataclasses.replace(tr, R_e=float(check["rear.R_e"][j]))}
        ref = ro.evaluate(car, susp, road, speed).flat()
        for k, v in got.indices.items():
            if not k.endswith("liftoff_probability") and ref[k] != 0.0:
                worst = max(worst, abs(v[j] - ref[k]) / abs(ref[k]))
    return {"calls": calls, "repeats": repeats, "sizes": list(sizes), "seed": seed,
            "evaluate": evaluate_runs,
            "batch_half": b_half, "batch_quarter": b_quarter, "loads": loads,
            "batch_half_compiled": b_half_c, "build_half_compiled": build_half_c,
            "batch_half_compiled_2": b_half_c2, "main_kernel": main_kernel, "robust": robust,
            "delay_graph_2": delay_graph_2, "main_kernel_2": main_kernel_2,
            "cpu_per_wall": {k: statistics.median(v) for k, v in cpu.items()},
            "baseline": None if half_base is None else str(baseline),
            "batch_half_baseline": b_base, "main_baseline": main_base,
            "n_instructions_baseline": None if half_base is None else half_base.n_instructions,
            "delay_parts": (it.init.n_instructions(), it.step.n_instructions(),
                            it.finish.n_instructions()),
            "steps_per_design": steps_per_design,
            "delay_per_design_instructions": delay_per_design_instr,
            "paths": {"half": half_ev(half_b[sizes[0]]).metadata["path"],
                      "half_compiled": "not timed (--no-compiled)" if half_c is None
                      else half_c.metadata["detail"],
                      "quarter": quarter_ev(quarter_b[sizes[0]]).metadata["path"]},
            "build_half": build_half, "build_quarter": build_quarter,
            "n_instructions_half": half_ev.n_instructions,
            "n_instructions_quarter": quarter_ev.n_instructions, "agreement": worst,
            "n_delay_instructions_half": half_ev.n_delay_instructions,
            "breakdown": half_ev.instruction_breakdown(),
            "delay_numpy": delay_numpy, "delay_graph": delay_graph, "recomputed": recomputed,
            "auto_limit": BatchEvaluator.AUTO_COMPILE_INSTRUCTIONS,
            "squarings": (int(squarings.min()), int(np.median(squarings)),
                          int(squarings.max()))}


def _mmm(values: Sequence[float], scale: float, fmt: str) -> str:
    return " / ".join(format(v * scale, fmt) for v in
                      (min(values), statistics.median(values), max(values)))


def report(r: dict, command: str) -> str:
    """The markdown section with the command, the machine and the numbers."""
    lines = [
        f"## {SECTION}",
        "",
        "`regenopt.evaluate` of the `zuo2013-half-car` preset (26 states, exact wheelbase "
        "delay) against the `zuo2013-midsize` quarter car (13 states), both with "
        "`ref-ballscrew` (L = 2 mH, J = 3e-5 kg m^2) at R_e = 5 Ohm on every corner, Wk "
        "weighting, ISO 8608 class C at 60 mph; and `regenopt.batch.BatchEvaluator` per "
        "design for both (half car: front and rear R_e in 0.1-100 Ohm log-uniform and k2 in "
        f"10-40 kN/m; quarter car: R_e and k2; seed {r['seed']}). {r['repeats']} interleaved "
        f"rounds, {r['calls']} `evaluate` calls per round; min / median / max over the rounds. "
        "`evaluate` is timed in two fresh interpreters, one with one BLAS thread "
        "(`OPENBLAS_NUM_THREADS=1`) and one with the BLAS threads as inherited.",
        "",
        "Command:",
        "",
        "```",
        command,
        "```",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}; "
        f"{datetime.date.today().isoformat()}; load average (1 min) "
        f"{min(r['loads']):.1f}-{max(r['loads']):.1f} during the run (other processes share "
        "the cores).",
        "",
        "| what | min / median / max | target | met |",
        "|---|---:|---|---|",
    ]
    for e in r["evaluate"]:
        ratios = [h / q for h, q in zip(e["half"], e["quarter"])]
        best_ratio = min(e["half"]) / min(e["quarter"])
        tag = f"BLAS threads: {e['blas_threads']}"
        lines += [
            f"| `evaluate`, half car [ms per call] ({tag}) | {_mmm(e['half'], 1e3, '.3f')} | | |",
            f"| `evaluate`, quarter car [ms per call] ({tag}) | "
            f"{_mmm(e['quarter'], 1e3, '.3f')} | | |",
            f"| ratio half / quarter per round ({tag}) | {_mmm(ratios, 1.0, '.2f')} | "
            f"<= {EVALUATE_RATIO_TARGET:g}x | "
            f"{'yes' if best_ratio <= EVALUATE_RATIO_TARGET else 'no'} (best times: "
            f"{best_ratio:.2f}x) |",
        ]
    for n in r["sizes"]:
        lines.append(f"| batch, half car, numpy replay (`backend=\"replay\"`), N = {n} "
                     f"[us per design] | {_mmm(r['batch_half'][n], 1e6, '.1f')} | | |")
        lines.append(f"| batch, quarter car (`auto`: {r['paths']['quarter']}), N = {n} "
                     f"[us per design] | {_mmm(r['batch_quarter'][n], 1e6, '.2f')} | | |")
        c = r["batch_half_compiled"][n]
        if not c:
            continue
        med = statistics.median(c) * 1e6
        met = (f"{'yes' if med <= BATCH_TARGET_US else 'no'}; {'yes' if med <= 1.0 else 'no'}"
               if n >= 10000 else "")
        lines.append(f"| batch, half car, compiled kernels (what `auto` runs), N = {n} "
                     f"[us per design] | {_mmm(c, 1e6, '.2f')} | <= {BATCH_TARGET_US:g} us "
                     f"(issue 10); <= 1 us (issue 15) | {met} (replay / compiled, medians: "
                     f"{statistics.median(r['batch_half'][n]) / statistics.median(c):.0f}x) |")
        c2 = r["batch_half_compiled_2"][n]
        med2 = statistics.median(c2) * 1e6
        lines.append(f"| batch, half car, compiled kernels, `threads=2`, N = {n} "
                     f"[us per design] | {_mmm(c2, 1e6, '.2f')} | <= 1 us (issue 15) | "
                     f"{'yes' if med2 <= 1.0 and n >= 10000 else 'no'} (1 thread / 2 threads, "
                     f"medians: {statistics.median(c) / statistics.median(c2):.2f}x) |")
        cb = r["batch_half_baseline"][n]
        if cb:
            lines.append(f"| batch, half car, compiled kernels of the baseline `batch.py` "
                         f"({r['baseline']}), N = {n} [us per design] | {_mmm(cb, 1e6, '.2f')} "
                         f"| | (baseline / this, medians: "
                         f"{statistics.median(cb) / statistics.median(c):.2f}x) |")
    big = max(r["sizes"])
    lines.append(f"| of it: the delayed vectors e^(A11 tau) b1, numpy "
                 f"(`expm_times_batch`), N = {big} [us per design] | "
                 f"{_mmm(r['delay_numpy'], 1e6, '.2f')} | | |")
    cpu = r["cpu_per_wall"]
    if r["delay_graph"]:
        gain = statistics.median(r["delay_numpy"]) / statistics.median(r["delay_graph"])
        med = statistics.median
        lines.append(f"| of it: the delayed vectors, compiled kernel (`expm_times_iteration`), "
                     f"N = {big} [us per design] | {_mmm(r['delay_graph'], 1e6, '.2f')} | | "
                     f"(numpy / kernel, medians: {gain:.0f}x; CPU / wall {cpu['delay']:.2f}) |")
        lines.append(f"| of it: the delayed vectors, compiled kernel, `threads=2`, N = {big} "
                     f"[us per design] | {_mmm(r['delay_graph_2'], 1e6, '.2f')} | | (1 thread / "
                     f"2 threads, medians: {med(r['delay_graph']) / med(r['delay_graph_2']):.2f}"
                     f"x; CPU / wall {cpu['delay 2']:.2f}) |")
        lines.append(f"| of it: the main kernel (checks and indices from the parameters and "
                     f"g1; {r['n_instructions_half']} instructions), N = {big} [us per design] | "
                     f"{_mmm(r['main_kernel'], 1e6, '.2f')} | | (CPU / wall {cpu['main']:.2f}) |")
        lines.append(f"| of it: the main kernel, `threads=2`, N = {big} [us per design] | "
                     f"{_mmm(r['main_kernel_2'], 1e6, '.2f')} | | (1 thread / 2 threads, "
                     f"medians: {med(r['main_kernel']) / med(r['main_kernel_2']):.2f}x; CPU / "
                     f"wall {cpu['main 2']:.2f}) |")
        if r["main_baseline"]:
            lines.append(f"| of it: the main kernel of the baseline `batch.py` "
                         f"({r['n_instructions_baseline']} instructions), N = {big} [us per "
                         f"design] | {_mmm(r['main_baseline'], 1e6, '.2f')} | | (baseline / "
                         f"this, medians: {med(r['main_baseline']) / med(r['main_kernel']):.2f}"
                         "x) |")
        lines.append(f"| of it: the robust path's recomputation of the {r['recomputed']} "
                     f"designs handed over (per design, `regenopt.lyapunov`), N = {big} [us "
                     f"per design of the batch] | {_mmm(r['robust'], 1e6, '.2f')} | | |")
    sq = r["squarings"]
    init, step, finish = r["delay_parts"]
    lines += [
        "",
        f"Building the evaluators took {r['build_half']:.1f} s (half car, replay) and "
        f"{r['build_quarter']:.2f} s (quarter car), the half car's compiled kernels "
        f"{r['build_half_compiled']:.1f} s ({r['paths']['half_compiled']}); the default "
        f"`auto` compiles graphs of at most {r['auto_limit']} instructions at the first batch "
        f"of 2000 designs, the half car's included; quarter car {r['paths']['quarter']}. The "
        f"half car's graph has {r['n_instructions_half']} instructions; the kernel of its "
        f"delayed vectors has {init} (the Padé approximant of the 10 x 10 vehicle block), "
        f"then {step} per squaring, run in a loop, and {finish} for the last "
        f"{VECTOR_SQUARINGS} squarings done on the vector ({2 ** VECTOR_SQUARINGS} products "
        "with it); "
        f"{sq[0]} / {sq[1]} / {sq[2]} squarings needed by numpy's degree-6 approximant, min / "
        "median / max on these designs (the electrical poles, (R + R_e)/L up to 5e4 1/s, "
        "times τ = 0.1 s), about one fewer by the kernel's degree 7 (the same four products); its "
        f"loop runs {r['steps_per_design']:.2f} squarings per design on average (the most "
        "among the 8 designs of a SIMD vector, the designs ordered by their counts in windows "
        "of 64): "
        f"{r['delay_per_design_instructions']:.0f} "
        "instructions per design (16 masked squarings for every design before: 42 596); the "
        "quarter car's "
        f"{r['n_instructions_quarter']}. {r['recomputed']} of the {big} designs are recomputed "
        "by the robust path (per design, `regenopt.lyapunov`; with the amplification check of "
        "the delayed vector's filter part in the model's units instead of the balanced "
        "coordinates, 7: a filter pole near a vehicle pole, rear R_e near 0.1 Ohm, their batch "
        "results within 5e-11 of `regenopt.h2`). Largest relative difference "
        "of the half-car batch from `regenopt.evaluate` on 5 designs (lift-off probability "
        f"excluded): {r['agreement']:.1e}.",
        "",
    ]
    lines += breakdown_table(r)
    return "\n".join(lines)


#: What each part of the main graph is (``BatchEvaluator.instruction_breakdown``).
PART_LABELS = {
    "model": "model entries (A11, B1, q, A21, delays) from the parameters",
    "X11": "X11: sparse elimination of the 55-unknown Lyapunov system (balanced)",
    "P": "P (stability certificate): its second right-hand side",
    "vehicle residuals": "residuals of X11 and P",
    "shifted solves": "8 shifted solves with A11ᵀ ± λ_i I (4 filter poles, complex)",
    "shifted residuals": "their residuals (first column each)",
    "g2": "g2: the delayed vector's filter part (ω per pole)",
    "filter block": "γ_f = X21 c_fᵀ and the X22 entries read",
    "indices": "the registry's index formulas on X",
    "checks": "checks: peaks, relative residuals, amplification, LDLᵀ of P, norms",
}


def breakdown_table(r: dict) -> list[str]:
    """The instructions per design by part: the main graph's and the delay kernel's."""
    parts = dict(r["breakdown"])
    total = parts.pop("total")
    init, step, finish = r["delay_parts"]
    steps = r["steps_per_design"]
    delay = r["delay_per_design_instructions"]
    whole = total + delay
    lines = ["Instructions per design by part (`BatchEvaluator.instruction_breakdown`: each part "
             "counted as what it adds to the graph of the parts before it, with CasADi's "
             "common subexpressions as in the graph that runs; the delay kernel's by its "
             "three functions)."]
    timed = r["batch_half_compiled"].get(max(r["sizes"])) or []
    if timed:
        rate = whole / (statistics.median(timed) * 1e6)
        lines[-1] += (f" At the rate of the whole batch measured above ({rate:.0f} instructions "
                      f"per design per us, the robust recomputations included), 1 us allows "
                      f"about {rate:.0f} instructions per design against the {whole:.0f} here: "
                      f"{whole / rate:.1f}x too many.")
    lines += ["", "| part | instructions | share of the design |", "|---|---:|---:|"]
    for name, count in parts.items():
        lines.append(f"| main: {PART_LABELS.get(name, name)} | {count} | "
                     f"{count / whole:.1%} |")
    lines.append(f"| main kernel, as run (its outputs included) | {total} | {total / whole:.1%} |")
    lines += [f"| delay: Padé approximant of degree 7 (scaling, 4 products, the solve) | {init} | "
              f"{init / whole:.1%} |",
              f"| delay: {steps:.2f} squarings in the loop, {step} each | {steps * step:.0f} | "
              f"{steps * step / whole:.1%} |",
              f"| delay: the last {VECTOR_SQUARINGS} squarings on the vector "
              f"({2 ** VECTOR_SQUARINGS} products) | {finish} | {finish / whole:.1%} |",
              f"| whole design | {whole:.0f} | 100% |", ""]
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the table and write it to ``--out``."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.half_car_evaluate",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=100,
                        help="evaluate calls per round (default: 100)")
    parser.add_argument("--repeats", type=int, default=7,
                        help="interleaved timing rounds (default: 7)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[10000],
                        help="batch sizes N (default: 10000)")
    parser.add_argument("--seed", type=int, default=10, help="random seed (default: 10)")
    parser.add_argument("--no-compiled", action="store_true",
                        help="do not time the half car's compiled kernels (compiling them "
                             "takes about half a minute, once per machine)")
    parser.add_argument("--baseline-batch", type=Path, default=None,
                        help="another regenopt/batch.py (e.g. the main branch's) whose half-car "
                             "compiled kernels are timed in the same rounds")
    parser.add_argument("--child-evaluate", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"),
                        help="markdown file whose section to replace (default: docs/benchmarks.md)")
    args = parser.parse_args(argv)
    if args.calls < 1 or args.repeats < 1 or min(args.sizes) < 1:
        parser.error("--calls, --repeats and --sizes must be >= 1")
    if args.child_evaluate:
        import json

        print(json.dumps(time_evaluate(args.calls, args.repeats)))
        return 0
    result = run(args.calls, args.repeats, args.sizes, args.seed, not args.no_compiled,
                 args.baseline_batch)
    command = "python -m studies.benchmarks.half_car_evaluate " + " ".join(
        argv if argv is not None else sys.argv[1:])
    text = report(result, command.strip())
    print(text)
    replace_markdown_section(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
