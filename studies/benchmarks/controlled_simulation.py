"""Throughput of the controlled (modulated-load) simulation (a script, not a test).

Target of issue 12: a 600 s controlled simulation at 1 kHz (6·10⁵ steps) in ≤ 5 s here.

The case is the reference of docs/controlled.md: zuo2013-midsize with the ``ref-ballscrew``
transducer (13 states: 4 mechanical, the coil current, 8 of the ISO 2631 Wk filter), ISO 8608
class C at 20 m/s, white road velocity, skyhook c_sky = 3000 N s/m on a load range [0, 60] Ohm
of 256 levels. Timed, each over ``--repeat`` runs (min / median / max, wall clock):

* ``simulate_controlled``: the 256 level models and their exact discretisations and step-mean
  maps, the random draws, the recursion with the law in the loop;
* ``confidence()`` on that record (20 batches: the exact step means of every batch and load);
* the baseline in the same run: the passive ``simulate_white`` of the same model, 600 s at
  1 kHz, and its ``confidence()`` (the existing code path, no law in the loop).

The first call of a process also loads (or, after an edit of ``regenopt/_modulated.py``, once
compiles) the numba function: timed separately. Without numba (the [fast] extra) the same
recursion runs in Python: timed on ``--python-steps`` steps and scaled linearly. The load
average of the machine is printed at the start and the end (other processes slow every number
down; ratios to the baseline of the same run are the comparable figure).

Run: ``python -m studies.benchmarks.controlled_simulation`` (``--quick`` for a smoke run;
``--update docs/controlled.md`` writes the section "## Performance" there).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from typing import Callable, Sequence

import numpy as np

import regenopt as ro
from regenopt import _modulated
from regenopt.control_laws import LoadRange, Skyhook
from regenopt.simulate import simulate_controlled, simulate_white

__all__ = ["main"]

TARGET_S = 5.0


def timings(fn: Callable[[], object], repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def summary(times: list[float]) -> str:
    return (f"min {min(times):.3f} s, median {statistics.median(times):.3f} s, "
            f"max {max(times):.3f} s")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.controlled_simulation",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per measurement")
    parser.add_argument("--quick", action="store_true", help="60 s instead of 600 s (smoke)")
    parser.add_argument("--python-steps", type=int, default=20_000,
                        help="steps of the timed Python (uncompiled) recursion")
    parser.add_argument("--update", metavar="FILE.md",
                        help="write the section '## Performance' of this Markdown file")
    args = parser.parse_args(argv)
    duration, fs = (60.0 if args.quick else 600.0), 1000.0
    steps = int(duration * fs)
    car = ro.get_vehicle("zuo2013-midsize")
    road = ro.Road.iso8608_class("C")
    system = ro.build_model(car, ro.get_transducer("ref-ballscrew").with_load(5.0), road, 20.0)
    law, load_range = Skyhook(c_sky=3000.0), LoadRange(R_min=0.0, R_max=60.0)
    lines = [f"# controlled simulation benchmark: python {platform.python_version()}, numpy "
             f"{np.__version__}, numba {'yes' if _modulated.COMPILED else 'no'}, "
             f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start; "
             f"{args.repeat} runs each"]
    print(lines[-1])

    def say(text: str) -> None:
        lines.append(text)
        print(text)

    t0 = time.perf_counter()
    simulate_controlled(system, law, load_range, duration=1.0, fs=fs, seed=1)
    say(f"first call of the process (numba load or compile, 1 s record): "
        f"{time.perf_counter() - t0:.2f} s")
    held: dict[str, object] = {}

    def run_controlled() -> None:
        held["sim"] = simulate_controlled(system, law, load_range, duration=duration, fs=fs,
                                          seed=1)

    t_sim = timings(run_controlled, args.repeat)
    t_ci = timings(lambda: held["sim"].confidence(), args.repeat)
    t_total = [a + b for a, b in zip(t_sim, t_ci)]
    say(f"simulate_controlled, {duration:g} s at {fs:g} Hz ({steps:.3g} steps, 256 loads): "
        f"{summary(t_sim)}")
    say(f"  confidence() of the record: {summary(t_ci)}")
    runs_met = sum(t <= TARGET_S for t in t_total)
    say(f"  together: {summary(t_total)}; target <= {TARGET_S:g} s: "
        + ("not run (--quick)" if args.quick else
           f"met by {runs_met} of {len(t_total)} runs, "
           f"{'met' if statistics.median(t_total) <= TARGET_S else 'NOT met'} by the median"))

    def run_passive() -> None:
        held["passive"] = simulate_white(system, duration=duration, fs=fs, seed=1)

    p_sim = timings(run_passive, args.repeat)
    p_ci = timings(lambda: held["passive"].confidence(), args.repeat)
    p_total = [a + b for a, b in zip(p_sim, p_ci)]
    say(f"baseline simulate_white (passive, same model and record length): {summary(p_sim)}; "
        f"with confidence() {summary(p_total)}")
    say(f"  ratio controlled / passive (medians, simulation and intervals): "
        f"{statistics.median(t_total) / statistics.median(p_total):.2f}")
    sim = held["sim"]
    say(f"  record: mean R_e {float(np.mean(sim.load_resistance)):.2f} Ohm, "
        f"{100 * float(np.mean(sim.levels == 0)):.1f} % of steps at R_max")

    n = min(args.python_steps, steps)
    K = n
    states, levels = np.empty((K, 13)), np.empty(K, dtype=np.int64)
    rng = np.random.default_rng(0)
    Phi = np.stack([np.eye(13) * 0.99] * 256)
    G = 1e-3 * rng.standard_normal((256, 13, 6))
    drive = rng.standard_normal((K, 6))
    python = getattr(_modulated.modulated_recursion, "py_func",
                     _modulated.modulated_recursion)
    args_ = (Phi, G, drive, np.ones(13), rng.standard_normal(13), rng.standard_normal(13), 0.0,
             1.0, 255, states, levels)
    t_py = min(timings(lambda: python(*args_), 1)) * steps / K
    compiled = _modulated.modulated_recursion
    t_c = min(timings(lambda: compiled(*args_), 3)) * steps / K
    say(f"the recursion alone, scaled to {steps:.3g} steps (timed on {K}): compiled "
        f"{t_c:.3f} s, in Python (no [fast] extra) {t_py:.1f} s")
    end = f"load average at end {os.getloadavg()[0]:.2f}"
    say(end)
    if args.update:
        from regenopt.io import replace_markdown_section

        command = ("python -m studies.benchmarks.controlled_simulation"
                   + (" --quick" if args.quick else "") + f" --repeat {args.repeat}")
        replace_markdown_section(args.update, "\n".join([
            "## Performance",
            "",
            f"Command: `{command} --update docs/controlled.md` (a script, not a test). "
            "Issue 12's target: a 600 s controlled simulation at 1 kHz in at most 5 s here. "
            "The reference case (skyhook on [0, 60] Ohm, 256 loads, white input, 13 states); "
            "the passive `simulate_white` of the same model is the baseline of the same run. "
            "The verdict counts the runs within the target and judges the median; on a "
            "loaded machine (the load average is printed) the slowest run can exceed it while "
            "the ratio to the baseline stays about 2. Output of the run recorded here:",
            "",
            "```",
            *lines,
            "```",
            "",
        ]))
        print(f"updated {args.update}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
