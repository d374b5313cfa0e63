"""Benchmark: what a user waits for on the command line, this checkout against a baseline.

Timed, each as a fresh process, interleaved with the same commands of a baseline checkout
(``--baseline``, e.g. the main branch's worktree, put first on ``PYTHONPATH`` the same way):

* ``python -c pass`` (interpreter start-up, reported separately);
* ``python -c "import regenopt"``;
* ``regenopt evaluate --zuo2013-gr 64e-7 --speed-mph 60 --damping 1388``;
* ``regenopt pareto --preset zuo2013-regen --points 100 --out DIR`` (figures included).

Both the wall time and the CPU time of the child process (user + system, from
``resource.getrusage(RUSAGE_CHILDREN)``) are recorded: on a machine shared with other jobs the
wall time includes waiting for a core, the CPU time does not. Run ``python -m
studies.benchmarks.cli_startup --baseline /work/main`` from the repository root; it prints a
table and writes the section "Command-line start-up and end to end" to ``docs/benchmarks.md``
(``--out``).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

from regenopt.io import replace_markdown_section

SECTION = "Command-line start-up and end to end"
COMMANDS = {
    "python -c pass": ["-c", "pass"],
    "import regenopt": ["-c", "import regenopt"],
    "regenopt evaluate": ["-m", "regenopt", "evaluate", "--zuo2013-gr", "64e-7",
                          "--speed-mph", "60", "--damping", "1388"],
    "regenopt pareto --points 100 --out DIR": ["-m", "regenopt", "pareto", "--preset",
                                               "zuo2013-regen", "--points", "100", "--quiet",
                                               "--out", "{out}"],
}
TARGETS = {"regenopt evaluate": 0.4, "regenopt pareto --points 100 --out DIR": 1.5}


def _time(root: Path, args: list[str], out: Path) -> tuple[float, float]:
    """Wall and CPU time [s] of one run of ``python args`` with ``root`` first on the path."""
    env = dict(os.environ, PYTHONPATH=str(root), MPLBACKEND="Agg")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    run = subprocess.run([sys.executable, *[a.format(out=out) for a in args]], env=env,
                         cwd=root, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if run.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed in {root}: {run.stderr.strip()[-400:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def run(repeats: int, baseline: Path | None) -> dict[str, object]:
    """Every command ``repeats`` times, interleaved with the baseline's."""
    roots = {"this checkout": Path.cwd()}
    if baseline is not None:
        roots["baseline"] = baseline.resolve()
    times = {r: {c: {"wall": [], "cpu": []} for c in COMMANDS} for r in roots}
    loads = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            for command, args in COMMANDS.items():
                order = list(roots) if k % 2 == 0 else list(roots)[::-1]
                for name in order:
                    wall, cpu = _time(roots[name], args, Path(tmp) / f"{name}-{k}")
                    times[name][command]["wall"].append(wall)
                    times[name][command]["cpu"].append(cpu)
            loads.append(os.getloadavg()[0])
            print(f"round {k + 1}/{repeats}: " + "; ".join(
                f"{c}: " + ", ".join(f"{n} {times[n][c]['wall'][-1]:.2f} s"
                                     for n in roots) for c in COMMANDS)
                  + f"; load {loads[-1]:.1f}", file=sys.stderr)
    return {"times": times, "loads": loads, "repeats": repeats,
            "baseline": None if baseline is None else str(baseline)}


def _mmm(v: Sequence[float]) -> str:
    return f"{min(v):.2f} / {statistics.median(v):.2f} / {max(v):.2f}"


def report(r: dict, command: str) -> str:
    """The markdown section with the command, the machine and the numbers."""
    times = r["times"]
    names = list(times)
    lines = [
        f"## {SECTION}",
        "",
        "Each command as a fresh process (`MPLBACKEND=Agg`), "
        f"{r['repeats']} interleaved rounds; cells are min / median / max [s], wall time and "
        "the child's CPU time (user + system). Command:",
        "",
        "```",
        command,
        "```",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; {datetime.date.today().isoformat()}; load average "
        f"(1 min) {min(r['loads']):.1f} to {max(r['loads']):.1f} during the run: the machine "
        "was shared with other jobs, so wall times are longer than on an idle machine; the "
        "CPU times are what the command itself costs.",
        "",
        "| command | " + " | ".join(f"{n}: wall | {n}: CPU" for n in names)
        + (" | CPU ratio baseline / this" if "baseline" in names else "") + " | target |",
        "|---|" + "---:|---:|" * len(names) + ("---:|" if "baseline" in names else "")
        + "---|",
    ]
    for c in COMMANDS:
        cells = []
        for n in names:
            cells += [_mmm(times[n][c]["wall"]), _mmm(times[n][c]["cpu"])]
        if "baseline" in names:
            cells.append(f"{statistics.median(times['baseline'][c]['cpu']) / statistics.median(times['this checkout'][c]['cpu']):.2f}x")
        target = TARGETS.get(c)
        cells.append(f"<= {target} s (idle machine)" if target else "")
        lines.append(f"| `{c}` | " + " | ".join(cells) + " |")
    lines.append("")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the table and write it to ``--out``."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.cli_startup",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="rounds (default: 5)")
    parser.add_argument("--baseline", type=Path, default=None,
                        help="another checkout of regenopt (e.g. /work/main) timed alike")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"),
                        help="markdown file whose section to replace (default: docs/benchmarks.md)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    result = run(args.repeats, args.baseline)
    command = "python -m studies.benchmarks.cli_startup " + " ".join(
        argv if argv is not None else sys.argv[1:])
    text = report(result, command.strip())
    print(text)
    replace_markdown_section(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
