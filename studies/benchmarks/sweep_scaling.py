"""Benchmark: ``regenopt sweep`` on a Dask LocalCluster, and how it would scale to a cluster.

The model: ``zuo2013-midsize`` with the ``ref-ballscrew`` transducer (L = 2 mH, J = 3e-5 kg m^2:
13 states with the ISO 2631-1 Wk filter), ISO 8608 class C at 60 mph, one condition; a grid
of R_e (log, 0.5-50 Ohm) x lead (5-20 mm) x k2 (10-40 kN/m), every index of the registry per
design, written to a Zarr store chunk by chunk. Measured, in one run, on this machine:

* **end to end**: ``--designs`` designs (default 1e7) with ``--workers`` worker processes
  (default 2), chunks of ``--chunk`` designs (default 1e5): the cluster's start, the sweep
  (every chunk evaluated and written into the store by its worker, the chunk's
  non-dominated designs sent to this process), the non-dominated subset of two objectives
  merged, the store closed;
* **parallel efficiency 1 -> 2 workers**: the same sweep of ``--efficiency-designs`` designs
  (default 1e7) on 1 and on 2 worker processes, clusters already started and warm
  (evaluators built, one untimed sweep run): E = T1 / (2 T2);
* **per-chunk overhead**: about 200 chunks of 50 designs on 1 warm worker against the same
  sweep in this process (no Dask), divided by the number of chunks;
* **memory per worker**: the peak resident set of each worker process after the
  ``--efficiency-designs`` sweep and after the end-to-end one (``resource.getrusage``, which
  includes the ~150 MB of the imported libraries: the same for 10x the designs when it is
  bounded by the chunk) and the peak allocation of evaluating one chunk in this process
  (``tracemalloc``);
* **chunk size**: the time per design of the ``--efficiency-designs`` sweep in this process
  for each of ``--chunk-sizes`` (what the default ``chunk_size`` was chosen by);
* **scheduler throughput**: tasks per second of the scheduler on empty tasks (``--tasks``,
  default 2000), the number to size a 10^9-design sweep on a cluster:
  chunks = 1e9 / chunk; its scheduling takes chunks / (tasks per second).

Run ``python -m studies.benchmarks.sweep_scaling`` from the repository root; it prints the
numbers and writes the section "Sweep on Dask" of ``docs/benchmarks.md`` (``--out``); the
defaults take about 2 minutes on 2 idle cores. The machine is shared: the load average is
recorded at the start and at the end, and every repeated time is given as min / median / max.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import resource
import shutil
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any, Sequence

import numpy as np

import regenopt as ro
from regenopt._sweep._run import PIECE, WORKER_MALLOC_ENV, local_cluster
from regenopt._sweep._spec import DEFAULT_CHUNK
from regenopt.io import replace_markdown_section

SECTION = "Sweep on Dask"
#: Targets of issue 13.
END_TO_END_TARGET_S = 40.0
EFFICIENCY_TARGET = 0.8


def spec_for(designs: int, chunk: int) -> dict[str, Any]:
    """A grid of about ``designs`` designs: R_e x lead x k2 (1000 R_e values per 1e7)."""
    n_r = max(2, round((designs / 1e4) ** (1 / 3) * 10))
    rest = max(1, round(designs / n_r))
    n_l = max(1, int(round(rest ** 0.5)))
    n_k = max(1, rest // n_l)
    return {"transducer": "ref-ballscrew", "roads": ["C"], "speeds_mph": [60],
            "chunk_size": chunk,
            "axes": {"R_e": {"start": 0.5, "stop": 50.0, "num": n_r, "scale": "log"},
                     "lead": {"start": 0.005, "stop": 0.02, "num": n_l},
                     "k2": {"start": 10e3, "stop": 40e3, "num": n_k}},
            "objectives": [{"index": "comfort_weighted_rms_m_s2"},
                           {"index": "power_electrical_W"}]}


def timed_sweep(spec: dict[str, Any], out: Path, **kwargs: Any) -> tuple[float, Any]:
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    ds = ro.sweep(spec, out, **kwargs)
    return time.perf_counter() - t0, ds


def worker_memory(client: Any) -> list[float]:
    """Peak resident set of each worker process [MB]."""
    return sorted(v / 1024 for v in client.run(
        lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss).values())


def scheduler_rate(client: Any, tasks: int) -> float:
    """Empty tasks per second through the scheduler (submit to last result)."""
    from distributed import wait

    def nothing(i: int) -> int:
        return i

    client.gather(client.map(nothing, range(50), pure=False))  # warm
    t0 = time.perf_counter()
    wait(client.map(nothing, range(tasks), pure=False))
    return tasks / (time.perf_counter() - t0)


def chunk_bytes(chunk: int) -> float:
    """Peak Python/numpy allocation of evaluating one chunk of ``chunk`` designs (outputs,
    designs, the evaluator's pieces) in this process, per design [bytes]."""
    from regenopt._sweep._run import evaluate_block, make_plan
    from regenopt._sweep._spec import sweep_spec

    spec = sweep_spec(**spec_for(chunk, chunk))
    plan, _ = make_plan(spec)
    evaluate_block(plan, 0)
    tracemalloc.start()
    evaluate_block(plan, 0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / (np.prod(plan.chunk_shape) or 1)


def note(text: str) -> None:
    """One measurement as soon as it is made (a stopped run keeps what it measured)."""
    print(f"[{time.strftime('%H:%M:%S')} load {os.getloadavg()[0]:.1f}] {text}", flush=True)


def _warm_worker(plan: Any) -> None:
    import zarr  # noqa: F401  (the workers write the store)

    from regenopt._sweep._run import _evaluator

    _evaluator(plan)


def warm(client: Any, spec: dict[str, Any]) -> None:
    """Build the sweep's evaluator on every worker and import zarr there (what the first
    chunk of a run pays)."""
    from regenopt._sweep._run import make_plan
    from regenopt._sweep._spec import sweep_spec

    plan, _ = make_plan(sweep_spec(**spec))
    client.run(_warm_worker, plan)


def chunk_times(designs: int, sizes: Sequence[int], tmp: Path) -> dict[int, float]:
    """Seconds per design of a sweep of ``designs`` in this process, per chunk size."""
    out = {}
    for size in sizes:
        spec = spec_for(designs, size)
        timed_sweep(spec, tmp / "chunks.zarr", workers=0)  # the evaluator built
        t, ds = timed_sweep(spec, tmp / "chunks.zarr", workers=0)
        out[size] = t / int(ds["stable"].size)
        note(f"in this process, chunks of {size}: {out[size] * 1e6:.2f} us per design")
    return out


def run(designs: int, eff_designs: int, chunk: int, workers: int, tasks: int,
        repeats: int, small_chunks: int = 200, chunk_sizes: Sequence[int] = ()
        ) -> dict[str, Any]:
    import distributed

    load0 = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix="sweep-bench-"))
    res: dict[str, Any] = {"load_start": load0, "chunk": chunk, "workers": workers}
    try:
        # in this process: the per-chunk baseline and the bytes per design
        eff_spec = spec_for(eff_designs, chunk)
        timed_sweep(eff_spec, tmp / "serial.zarr", workers=0)  # the evaluator built
        serial = [timed_sweep(eff_spec, tmp / "serial.zarr", workers=0)[0]
                  for _ in range(repeats)]
        n_eff = int(np.prod([a["num"] for a in eff_spec["axes"].values()]))
        res["eff_designs"] = n_eff
        res["serial"] = serial
        note(f"in this process, {n_eff} designs: {serial} s")
        res["bytes_per_design"] = chunk_bytes(chunk)
        res["chunk_times"] = chunk_times(eff_designs, chunk_sizes, tmp)
        # 1 and 2 workers, warm clusters
        times: dict[int, list[float]] = {}
        for n in (1, 2):
            with local_cluster(n) as cluster, \
                    distributed.Client(cluster) as client:
                warm(client, eff_spec)
                # one untimed sweep on the new cluster: the first run of its workers pays
                # what warm() does not (opening the store, the first writes)
                timed_sweep(eff_spec, tmp / f"w{n}.zarr", client=client)
                times[n] = [timed_sweep(eff_spec, tmp / f"w{n}.zarr", client=client)[0]
                            for _ in range(repeats)]
                note(f"{n} worker(s), {n_eff} designs: {times[n]} s")
                if n == 1:
                    small = spec_for(small_chunks * 50, 50)
                    warm(client, small)
                    res["small_dask"] = [timed_sweep(small, tmp / "s1.zarr",
                                                     client=client)[0]
                                         for _ in range(repeats)]
                    res["small_serial"] = [timed_sweep(small, tmp / "s0.zarr", workers=0)[0]
                                           for _ in range(repeats)]
                    res["small_chunks"] = int(-(-np.prod(
                        [a["num"] for a in small["axes"].values()]) // 50))
                if n == 2:
                    res["worker_mb_eff"] = worker_memory(client)
                    res["tasks_per_s"] = scheduler_rate(client, tasks)
                    note(f"scheduler: {res['tasks_per_s']:.0f} empty tasks/s")
        res["times"] = times
        # end to end, the cluster's start included
        big = spec_for(designs, chunk)
        t0 = time.perf_counter()
        with local_cluster(workers) as cluster, \
                distributed.Client(cluster) as client:
            t_up = time.perf_counter() - t0
            t_sweep, ds = timed_sweep(big, tmp / "big.zarr", client=client)
            res["worker_mb"] = worker_memory(client)
        res["end_to_end"] = time.perf_counter() - t0
        note(f"end to end: {res['end_to_end']:.1f} s (sweep {t_sweep:.1f} s)")
        res["cluster_start"] = t_up
        res["sweep_only"] = t_sweep
        res["designs"] = int(ds["stable"].size)
        res["chunks"] = int(-(-res["designs"] // chunk))
        res["pareto"] = int(ds["pareto"].sum())
        res["store_mb"] = sum(f.stat().st_size for f in (tmp / "big.zarr").rglob("*")
                              if f.is_file()) / 2**20
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    res["load_end"] = os.getloadavg()
    return res


def report(r: dict[str, Any], command: str) -> str:
    def mmm(xs: Sequence[float]) -> str:
        return f"{min(xs):.2f} / {statistics.median(xs):.2f} / {max(xs):.2f}"

    t1, t2 = statistics.median(r["times"][1]), statistics.median(r["times"][2])
    eff = t1 / (2 * t2)
    overhead = (statistics.median(r["small_dask"]) - statistics.median(r["small_serial"])
                ) / r["small_chunks"]
    per_design_2 = t2 / r["eff_designs"]
    rate = r["tasks_per_s"]
    e2e_ok = "meets" if r["end_to_end"] <= END_TO_END_TARGET_S else "misses"
    eff_ok = "meets" if eff >= EFFICIENCY_TARGET else "misses"
    chunks_1e9 = 1e9 / r["chunk"]
    sizes = sorted(r["chunk_times"])
    if len(sizes) >= 2:  # time per design = a + b / chunk: b is the fixed cost of a chunk
        A = np.column_stack([np.ones(len(sizes)), 1.0 / np.array(sizes, dtype=float)])
        a, b = np.linalg.lstsq(A, np.array([r["chunk_times"][c] for c in sizes]),
                               rcond=None)[0]
        fit = (f"; fitted: {a * 1e6:.2f} us per design + {b * 1e3:.0f} ms per chunk "
               f"(the Zarr writes of its variables, the evaluator's calls)")
    else:
        fit = ""
    per_chunk = " / ".join(f"{r['chunk_times'][c] * 1e6:.2f}" for c in sizes)
    import dask
    import xarray
    import zarr

    versions = (f"dask/distributed {dask.__version__}, zarr {zarr.__version__}, xarray "
                f"{xarray.__version__}")
    cores = os.cpu_count() or 1
    busy = max(r["load_start"][0], r["load_end"][0]) > cores
    caveat = ([f"The load average was above the {cores} cores: the other jobs took most of "
               "them, so the times are longer than on idle cores and the parallel efficiency "
               "measures what share of a core the second worker got, not how the sweep "
               "scales (its tasks share nothing but the plan, sent once).", ""]
              if busy else [])
    lines = [
        f"## {SECTION}",
        "",
        f"`{command}` ({datetime.date.today().isoformat()}; python "
        f"{platform.python_version()}, numpy {np.__version__}, {versions}, "
        f"{os.cpu_count()} cores shared "
        f"with other jobs, load average {r['load_start'][0]:.2f} at the start and "
        f"{r['load_end'][0]:.2f} at the end). The reference transducer model (ref-ballscrew, "
        "13 states with the Wk filter) on class C at 60 mph, a grid R_e x lead x k2, every "
        f"index of the registry per design, Zarr store, chunks of {r['chunk']} designs, "
        "LocalCluster worker processes with one thread each, started as `regenopt sweep` starts "
        "them (`regenopt._sweep._run.local_cluster`: glibc "
        + ", ".join(f"`{k}={v}`" for k, v in WORKER_MALLOC_ENV.items())
        + " in the workers, instead of Dask's `MALLOC_TRIM_THRESHOLD_=65536`).",
        "",
        "| quantity | value | target (issue 13) |",
        "|---|---|---|",
        f"| end to end, {r['designs']:.3g} designs x 1 condition, {r['workers']} workers "
        f"(cluster start {r['cluster_start']:.1f} s + sweep {r['sweep_only']:.1f} s) | "
        f"{r['end_to_end']:.1f} s | <= {END_TO_END_TARGET_S:g} s: {e2e_ok} |",
        f"| sweep of {r['eff_designs']:.3g} designs: in this process / 1 worker / 2 workers "
        f"(min / median / max of {len(r['serial'])}) | {mmm(r['serial'])} s / "
        f"{mmm(r['times'][1])} s / {mmm(r['times'][2])} s | |",
        f"| parallel efficiency 1 -> 2 workers, T1 / (2 T2) (medians) | {eff:.2f} | "
        f">= {EFFICIENCY_TARGET:g}: {eff_ok} |",
        f"| time per design on 2 workers (wall) | {per_design_2 * 1e6:.1f} us | |",
        f"| Dask overhead per chunk: {r['small_chunks']} chunks of 50 designs on 1 worker "
        f"minus in this process ({mmm(r['small_dask'])} s vs {mmm(r['small_serial'])} s), "
        f"per chunk | {overhead * 1e3:.1f} ms | stated |",
        f"| peak resident set per worker after the {r['eff_designs']:.3g}-design sweep / after "
        f"the {r['designs']:.3g}-design sweep (same chunks) | "
        f"{', '.join(f'{m:.0f}' for m in r['worker_mb_eff'])} MB / "
        f"{', '.join(f'{m:.0f}' for m in r['worker_mb'])} MB | bounded by the chunk |",
        f"| peak allocation of evaluating one chunk of {r['chunk']} designs (tracemalloc) | "
        f"{r['bytes_per_design'] * r['chunk'] / 2**20:.0f} MB "
        f"({r['bytes_per_design']:.0f} bytes per design) | |",
        f"| scheduler throughput, empty tasks | {rate:.0f} tasks/s | stated |",
        *([f"| time per design in this process by chunk size ({', '.join(map(str, sizes))}"
           f"{fit}) | "
           f"{per_chunk} us | |"]
          if sizes else []),
        f"| Zarr store of the {r['designs']:.3g}-design sweep | {r['store_mb']:.0f} MB | |",
        "",
        f"Memory: a worker holds one chunk at a time: {r['bytes_per_design']:.0f} bytes per "
        f"design x {r['chunk']} designs = {r['bytes_per_design'] * r['chunk'] / 2**20:.0f} MB "
        "above the imported libraries, whatever the size of the sweep (compare the resident "
        f"sets after the two sweep sizes above); the evaluator runs on at most {PIECE} "
        "evaluations at a time, so with uncertain parameters a chunk's outputs grow with its "
        "designs x 5 (the robust statistics), not with the samples. Each worker writes its "
        "chunks into the Zarr store itself and sends back only the chunk's non-dominated "
        "designs; the client merges those fronts at the end.",
        "",
        *caveat,
        f"Scaling to a cluster: a 10^9-design sweep in chunks of {r['chunk']} is "
        f"{chunks_1e9:.0f} tasks, {chunks_1e9 / rate:.1f} s of scheduling at the measured "
        f"{rate:.0f} tasks/s, against {1e9 * per_design_2 * 2 / 3600:.1f} core-hours of "
        "evaluation at the per-core rate measured here: the scheduler is not the limit; "
        "W workers take about that many core-hours / W. The store grows by "
        f"{r['store_mb'] * 2**20 / r['designs']:.0f} bytes per design (all indices, "
        "compressed, Blosc LZ4), written by the workers: "
        f"{r['store_mb'] * 2**20 / r['designs'] * 1e9 / 2**30:.0f} GiB for 10^9 designs.",
        "",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the table and write it to ``--out``."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.sweep_scaling",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=float, default=1e7,
                        help="designs of the end-to-end sweep (default 1e7)")
    parser.add_argument("--efficiency-designs", type=float, default=1e7,
                        help="designs of the 1- and 2-worker sweeps (default 1e7, the size "
                             "of the issue's end-to-end target; 1e6 shows the fixed costs "
                             "of a sweep of 10 chunks)")
    parser.add_argument("--chunk", type=int, default=DEFAULT_CHUNK,
                        help=f"designs per chunk (default {DEFAULT_CHUNK}, the sweep file's)")
    parser.add_argument("--chunk-sizes", type=int, nargs="*", default=[20000, 100000, 500000],
                        help="chunk sizes timed in this process (default 20000 100000 500000)")
    parser.add_argument("--workers", type=int, default=2,
                        help="workers of the end-to-end sweep (default 2)")
    parser.add_argument("--tasks", type=int, default=2000,
                        help="empty tasks for the scheduler's rate (default 2000)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="repeats of the efficiency sweeps (default 3)")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"),
                        help="markdown file whose section to replace (default: "
                             "docs/benchmarks.md)")
    args = parser.parse_args(argv)
    if min(args.designs, args.efficiency_designs, args.chunk, args.workers, args.tasks,
           args.repeats, *args.chunk_sizes) < 1:
        parser.error("every size must be >= 1")
    result = run(int(args.designs), int(args.efficiency_designs), args.chunk, args.workers,
                 args.tasks, args.repeats, chunk_sizes=args.chunk_sizes)
    command = "python -m studies.benchmarks.sweep_scaling " + " ".join(
        argv if argv is not None else sys.argv[1:])
    text = report(result, command.strip())
    print(text)
    replace_markdown_section(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
