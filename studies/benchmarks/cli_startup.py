"""Benchmark: what a user waits for on the command line, this checkout against a baseline.

Timed, each as a fresh process, interleaved with the same commands of a baseline checkout
(``--baseline``, e.g. the main branch's worktree, put first on ``PYTHONPATH`` the same way):

* ``python -c pass`` (interpreter start-up, reported separately);
* ``python -c "import regenopt"``;
* ``regenopt evaluate --zuo2013-gr 64e-7 --speed-mph 60 --damping 1388``;
* ``regenopt pareto --preset zuo2013-regen --points 100 --out DIR`` (figures included), and
  the same with ``--workers 2`` (two processes solving the front; a baseline without the
  option shows "-").

The pareto command draws its PNG figures in forked processes that import matplotlib while it
solves (``$REGENOPT_FIGURE_WORKERS``, default 2); the rows "... with
REGENOPT_FIGURE_WORKERS=1" and "=0" run the same command with one figure process and with the
figures drawn in the command's own process after the solve, in the same rounds (this checkout
only). ``--figure-workers N`` sets the variable for the other commands.

Both the wall time and the CPU time of the child process (user + system, from
``resource.getrusage(RUSAGE_CHILDREN)``) are recorded: on a machine shared with other jobs the
wall time includes waiting for a core, the CPU time does not.

Byte code: an installed package runs from compiled ``.pyc`` files (pip compiles them), but with
``PYTHONDONTWRITEBYTECODE=1`` and no ``__pycache__`` (this machine's setting) every run
compiles each regenopt module from source again, 50-100 ms a command. The children therefore
run with a byte-code cache of their own (``PYTHONPYCACHEPREFIX`` in a temporary folder, shared
by both checkouts, nothing written into them) after one untimed run of every command;
``--no-bytecode-cache`` times them as the environment has it.

``--phases N`` also runs the pareto command N times in one process per checkout with a timer
around each of its stages (the library's ``solve_front``, ``save_front_figures`` and
``save_front_html`` where the command's own process calls them; the forking of the figure
processes and the wait for them): wall and CPU time of the command's own process for the
imports, the solve, the figures, the HTML and the rest (the CPU time of the figure processes
is not in it; they also write front.html since issue 15's last round).

Run ``python -m studies.benchmarks.cli_startup --baseline /work/main`` from the repository
root; it prints a table and writes the section "Command-line start-up and end to end" to
``docs/benchmarks.md`` (``--out``).
"""

from __future__ import annotations

import argparse
import datetime
import json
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
    "regenopt pareto --points 100 --workers 2 --out DIR": [
        "-m", "regenopt", "pareto", "--preset", "zuo2013-regen", "--points", "100", "--quiet",
        "--workers", "2", "--out", "{out}"],
    # the design-only NLP (its compiled derivatives cached by the untimed first run)
    "regenopt pareto --points 100 --formulation eliminated --out DIR": [
        "-m", "regenopt", "pareto", "--preset", "zuo2013-regen", "--points", "100", "--quiet",
        "--formulation", "eliminated", "--out", "{out}"],
    "regenopt pareto --points 100 --formulation eliminated --workers 2 --out DIR": [
        "-m", "regenopt", "pareto", "--preset", "zuo2013-regen", "--points", "100", "--quiet",
        "--formulation", "eliminated", "--workers", "2", "--out", "{out}"],
}
COMMANDS["... with REGENOPT_FIGURE_WORKERS=1"] = COMMANDS[
    "regenopt pareto --points 100 --out DIR"]
COMMANDS["... with REGENOPT_FIGURE_WORKERS=0"] = COMMANDS[
    "regenopt pareto --points 100 --out DIR"]
#: Commands run with a variable of their own (only in this checkout: the figure processes are
#: new), against the pareto command's default of 2 figure processes in the same rounds.
COMMAND_ENV = {"... with REGENOPT_FIGURE_WORKERS=1": {"REGENOPT_FIGURE_WORKERS": "1"},
               "... with REGENOPT_FIGURE_WORKERS=0": {"REGENOPT_FIGURE_WORKERS": "0"}}
TARGETS = {"regenopt evaluate": 0.4, "regenopt pareto --points 100 --out DIR": 1.5,
           "regenopt pareto --points 100 --workers 2 --out DIR": 1.5,
           "regenopt pareto --points 100 --formulation eliminated --out DIR": 1.5,
           "regenopt pareto --points 100 --formulation eliminated --workers 2 --out DIR": 1.5}

#: The pareto command in one process, a CPU timer around each stage it calls (by wrapping the
#: library functions where the command looks them up); prints the stage times as JSON.
PHASES_DRIVER = r"""
import functools, importlib, importlib.util, json, os, sys, time
wall, clock = time.perf_counter, time.process_time
w0, t0 = wall(), clock()
import regenopt.cli.pareto
forked = importlib.util.find_spec("regenopt.cli._figures") is not None
here = not forked or os.environ.get("REGENOPT_FIGURE_WORKERS") == "0"
if here:
    import regenopt.optimize.plots    # drawn in this process: wrap it (matplotlib loads here)
# front.html: written by this process where the figures are (or, before the figure process
# wrote it, by this process always)
html_here = here or not hasattr(importlib.import_module("regenopt.cli._figures"), "HTML")
if html_here:
    import regenopt.optimize.interactive
spent = {"imports": [wall() - w0, clock() - t0]}
def timed(module, name, stage):
    module = importlib.import_module(module)
    owner, attr = (module, name) if "." not in name else (getattr(module, name.split(".")[0]),
                                                          name.split(".")[1])
    inner = getattr(owner, attr)
    @functools.wraps(inner)
    def wrapper(*args, **kwargs):
        w, t = wall(), clock()
        try:
            return inner(*args, **kwargs)
        finally:
            old = spent.get(stage, [0.0, 0.0])
            spent[stage] = [old[0] + wall() - w, old[1] + clock() - t]
    setattr(owner, attr, wrapper)
timed("regenopt.cli.pareto", "solve_front", "solve_front")
if "regenopt.optimize.plots" in sys.modules:
    timed("regenopt.optimize.plots", "save_front_figures", "save_front_figures (8 PNG, here)")
if forked and not here:    # (with no figure process, finish draws: the stages above)
    timed("regenopt.cli._figures", "FigureWorkers.__enter__", "fork the figure processes")
    timed("regenopt.cli._figures", "FigureWorkers.finish", "wait for the figure processes")
if html_here:
    timed("regenopt.optimize.interactive", "save_front_html", "save_front_html (plotly)")
w, t = wall(), clock()
status = regenopt.cli.main(sys.argv[1:])
total = [wall() - w, clock() - t]
spent["rest of the command"] = [total[0] - sum(v[0] for k, v in spent.items() if k != "imports"),
                                total[1] - sum(v[1] for k, v in spent.items() if k != "imports")]
print(json.dumps(spent))
sys.exit(status)
"""


def _env(root: Path, cache: Path | None) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(root), MPLBACKEND="Agg")
    if cache is not None:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(cache)
    return env


def _time(root: Path, args: list[str], out: Path, cache: Path | None, *,
          figure_workers: str | None = None, env: dict[str, str] | None = None
          ) -> tuple[float, float, str]:
    """Wall and CPU time [s] and stdout of one run of ``python args`` with ``root`` first on
    the path."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    env = {**_env(root, cache), **(env or {})}
    if figure_workers is not None and "REGENOPT_FIGURE_WORKERS" not in env:
        env["REGENOPT_FIGURE_WORKERS"] = figure_workers
    run = subprocess.run([sys.executable, *[a.replace("{out}", str(out)) for a in args]],
                         env=env, cwd=root, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if run.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed in {root}: {run.stderr.strip()[-400:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), \
        run.stdout


def _supported(root: Path, args: list[str]) -> bool:
    """Whether the checkout at ``root`` knows every option of ``args`` and the
    ``--formulation`` asked for (``--help`` lists them)."""
    options = [a for a in args if a.startswith("--") and a != "--out"]
    if "pareto" not in args:
        return True
    run = subprocess.run([sys.executable, "-m", "regenopt", "pareto", "--help"],
                         env=_env(root, None), cwd=root, capture_output=True, text=True)
    choices = [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--formulation"]
    return all(o in run.stdout for o in options + choices)


def run(repeats: int, baseline: Path | None, *, bytecode_cache: bool = True,
        phases: int = 0, figure_workers: str | None = None) -> dict[str, object]:
    """Every command ``repeats`` times, interleaved with the baseline's (after one untimed
    run of each with the byte-code cache); the pareto stages ``phases`` times.
    ``figure_workers``: ``$REGENOPT_FIGURE_WORKERS`` of the children (None: as set)."""
    roots = {"this checkout": Path.cwd()}
    if baseline is not None:
        roots["baseline"] = baseline.resolve()
    times = {r: {c: {"wall": [], "cpu": []} for c in COMMANDS} for r in roots}
    skip = {(r, c) for r in roots for c, a in COMMANDS.items()
            if not _supported(roots[r], a) or (r == "baseline" and c in COMMAND_ENV)}
    stages: dict[str, list[dict[str, float]]] = {r: [] for r in roots}
    loads = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "pycache" if bytecode_cache else None
        if cache is not None:
            for command, args in COMMANDS.items():
                for name, root in roots.items():
                    if (name, command) not in skip:
                        _time(root, args, Path(tmp) / f"{name}-warm-up", cache,
                              figure_workers=figure_workers, env=COMMAND_ENV.get(command))
        for k in range(repeats):
            for command, args in COMMANDS.items():
                order = list(roots) if k % 2 == 0 else list(roots)[::-1]
                for name in order:
                    if (name, command) in skip:
                        continue
                    wall, cpu, _ = _time(roots[name], args, Path(tmp) / f"{name}-{k}", cache,
                                         figure_workers=figure_workers,
                                         env=COMMAND_ENV.get(command))
                    times[name][command]["wall"].append(wall)
                    times[name][command]["cpu"].append(cpu)
            loads.append(os.getloadavg()[0])
            print(f"round {k + 1}/{repeats}: " + "; ".join(
                f"{c}: " + ", ".join(f"{n} {times[n][c]['wall'][-1]:.2f} s"
                                     for n in roots if times[n][c]['wall']) for c in COMMANDS)
                  + f"; load {loads[-1]:.1f}", file=sys.stderr)
        pareto = COMMANDS["regenopt pareto --points 100 --out DIR"]
        for k in range(phases):
            for name in (list(roots) if k % 2 == 0 else list(roots)[::-1]):
                _, _, out = _time(roots[name], ["-c", PHASES_DRIVER, *pareto[2:]],
                                  Path(tmp) / f"{name}-phases-{k}", cache,
                                  figure_workers=figure_workers)
                stages[name].append(json.loads(out.strip().splitlines()[-1]))
            loads.append(os.getloadavg()[0])
            print(f"stages {k + 1}/{phases}; load {loads[-1]:.1f}", file=sys.stderr)
    return {"times": times, "stages": stages, "loads": loads, "repeats": repeats,
            "phases": phases, "bytecode_cache": bytecode_cache,
            "figure_workers": figure_workers,
            "baseline": None if baseline is None else str(baseline)}


def _mmm(v: Sequence[float]) -> str:
    if not v:
        return "-"
    return f"{min(v):.2f} / {statistics.median(v):.2f} / {max(v):.2f}"


def _ratio(times: dict, command: str, kind: str) -> str:
    if not (times["baseline"][command][kind] and times["this checkout"][command][kind]):
        return "-"
    ratio = (statistics.median(times["baseline"][command][kind])
             / statistics.median(times["this checkout"][command][kind]))
    return f"{ratio:.2f}x"


def report(r: dict, command: str) -> str:
    """The markdown section with the command, the machine and the numbers."""
    times = r["times"]
    names = list(times)
    compare = "baseline" in names
    code = ("with a byte-code cache of their own, after one untimed run of each command"
            if r["bytecode_cache"] else
            "without a byte-code cache (every regenopt module compiled from source each run)")
    lines = [
        f"## {SECTION}",
        "",
        "Each command as a fresh process (`MPLBACKEND=Agg`"
        + ("" if r.get("figure_workers") is None
           else f", `REGENOPT_FIGURE_WORKERS={r['figure_workers']}`") + "), "
        f"{r['repeats']} interleaved rounds, {code}; cells are min / median / max [s], wall "
        "time and the child's CPU time (user + system). Command:",
        "",
        "```",
        command,
        "```",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; {datetime.date.today().isoformat()}; load average "
        f"(1 min) {min(r['loads']):.1f} to {max(r['loads']):.1f} during the run "
        f"(at the start and after each round: {', '.join(f'{x:.1f}' for x in r['loads'])}); "
        "on a shared machine the wall time includes waiting for a core, the CPU time is what "
        "the command itself costs.",
        "",
        "| command | " + " | ".join(f"{n}: wall | {n}: CPU" for n in names)
        + (" | ratio baseline / this: wall, CPU" if compare else "") + " | target |",
        "|---|" + "---:|---:|" * len(names) + ("---:|" if compare else "") + "---|",
    ]
    for c in COMMANDS:
        cells = []
        for n in names:
            cells += [_mmm(times[n][c]["wall"]), _mmm(times[n][c]["cpu"])]
        if compare:
            cells.append(f"{_ratio(times, c, 'wall')}, {_ratio(times, c, 'cpu')}")
        target = TARGETS.get(c)
        cells.append(f"<= {target} s (idle machine)" if target else "")
        lines.append(f"| `{c}` | " + " | ".join(cells) + " |")
    lines.append("")
    if r["phases"]:
        stages = r["stages"]
        keys = list(dict.fromkeys(k for n in names for s in stages[n] for k in s))
        lines += [
            f"Stages of `regenopt pareto --points 100 --out DIR` in one process ({r['phases']} "
            "runs per checkout, `PHASES_DRIVER` of the script): wall and CPU time [s] of the "
            "command's own process, min / median / max (the figure processes' CPU time is not "
            "in it).",
            "",
            "| stage | " + " | ".join(f"{n}: wall | {n}: CPU" for n in names) + " |",
            "|---|" + "---:|---:|" * len(names),
        ]
        for key in keys:
            cells = []
            for n in names:
                got = [s[key] for s in stages[n] if key in s]
                cells += [_mmm([g[0] for g in got]), _mmm([g[1] for g in got])]
            lines.append(f"| {key} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the table and write it to ``--out``."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.cli_startup",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="rounds (default: 5)")
    parser.add_argument("--baseline", type=Path, default=None,
                        help="another checkout of regenopt (e.g. /work/main) timed alike")
    parser.add_argument("--phases", type=int, default=0, metavar="N",
                        help="also time the stages of the pareto command N times (default 0)")
    parser.add_argument("--figure-workers", choices=("0", "1", "2"), default=None,
                        help="$REGENOPT_FIGURE_WORKERS of the commands (default: as set; "
                             "the command's default is 2); the rows '... with "
                             "REGENOPT_FIGURE_WORKERS=0/1' keep theirs")
    parser.add_argument("--no-bytecode-cache", action="store_true",
                        help="run the children as the environment has it (with "
                             "PYTHONDONTWRITEBYTECODE=1: every module compiled each run)")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"),
                        help="markdown file whose section to replace (default: docs/benchmarks.md)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1; got {args.repeats}")
    if args.phases < 0:
        parser.error(f"--phases must be >= 0; got {args.phases}")
    result = run(args.repeats, args.baseline, bytecode_cache=not args.no_bytecode_cache,
                 phases=args.phases, figure_workers=args.figure_workers)
    command = "python -m studies.benchmarks.cli_startup " + " ".join(
        argv if argv is not None else sys.argv[1:])
    text = report(result, command.strip())
    print(text)
    replace_markdown_section(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
