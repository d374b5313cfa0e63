"""``regenopt sweep``: every index for a grid or sample of designs x conditions, on Dask.

The sweep file is described in docs/sweep.md (and :func:`regenopt.load_sweep`). The chunks run
on a new ``distributed.LocalCluster`` (``--workers``, ``--threads-per-worker``), on an existing
scheduler (``--scheduler`` or ``DASK_SCHEDULER_ADDRESS``), or in this process without the
``[distributed]`` extra or with ``--workers 0``. Rerunning the same command resumes.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from ..errors import ParameterError
from ._common import Progress, add_quiet_option, integer, print_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="every index for a grid or sample of designs x roads x speeds (Dask)",
        description="Evaluate every index of the registry for every design x condition of a "
                    "sweep file (grid axes, Latin hypercube or Sobol samples, uncertain "
                    "parameters), in chunks on Dask workers; write a Zarr store (chunk by "
                    "chunk), a NetCDF file or a Parquet table. The same command resumes an "
                    "interrupted sweep.",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="sweep file ([sweep] table)")
    p.add_argument("--out", required=True, metavar="RESULT",
                   help="RESULT.zarr (chunked, resumable), RESULT.nc (NetCDF) or "
                        "RESULT.parquet (flat table)")
    p.add_argument("--workers", type=integer(0), default=None, metavar="N",
                   help="workers of a local Dask cluster (default: one per core); 0: run "
                        "in this process")
    p.add_argument("--threads-per-worker", type=integer(1), default=None, metavar="N",
                   help="threads per worker (default 1)")
    p.add_argument("--scheduler", default=os.environ.get("DASK_SCHEDULER_ADDRESS"),
                   metavar="tcp://HOST:8786",
                   help="an existing Dask scheduler (default: $DASK_SCHEDULER_ADDRESS, else "
                        "a local cluster)")
    add_quiet_option(p)
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from .._sweep import load_sweep, sweep

    if not Path(args.spec).is_file():
        raise ParameterError(f"sweep file {args.spec!r} does not exist")
    if args.scheduler and args.workers is not None:
        raise ParameterError("--workers starts a local cluster; it cannot be combined with "
                             f"--scheduler {args.scheduler!r}")
    spec = load_sweep(args.spec)
    reporter = Progress("sweep", quiet=args.quiet, unit="chunks")
    reporter.say(f"{spec.n_designs} designs x {len(spec.conditions)} conditions, chunks of "
                 f"up to {spec.chunk_size} designs")
    t0 = time.perf_counter()
    ds = sweep(spec, args.out, workers=args.workers, threads_per_worker=args.threads_per_worker,
               scheduler=args.scheduler or None, progress=reporter, log=reporter.say)
    seconds = time.perf_counter() - t0
    stable = int(ds["stable"].sum())
    cells = int(ds["stable"].size)
    summary = {"out": str(args.out), "designs": spec.n_designs,
               "conditions": len(spec.conditions), "dims": dict(ds.sizes),
               "variables": list(ds.data_vars), "stable": stable, "evaluated": cells,
               "seconds": seconds}
    if "feasible" in ds:
        summary["feasible"] = int(ds["feasible"].sum())
    if "pareto" in ds:
        summary["pareto"] = int(ds["pareto"].sum())
    if args.json:
        print_json(summary)
        return 0
    dims = ", ".join(f"{k} {v}" for k, v in ds.sizes.items())
    print(f"sweep {spec.name!r}: {cells} design x condition cells ({dims}), {stable} stable"
          + (f", {summary['feasible']} feasible" if "feasible" in summary else "")
          + (f", {summary['pareto']} non-dominated" if "pareto" in summary else "")
          + f", {seconds:.1f} s")
    print(f"wrote {args.out}")
    return 0


__all__ = ["register", "run"]
