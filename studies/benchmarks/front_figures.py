"""Benchmark: CPU time of each figure ``regenopt pareto`` draws, this checkout against a
baseline (issue 15 item 3).

The 100-point ``nbi`` front of ``zuo2013-regen`` (its non-dominated points, as the command
draws them) and the nominal passive car are computed once, here, and pickled. Each checkout
then draws in fresh processes (``--rounds`` per checkout, alternately, so that both see the
same load; the checkout first on ``PYTHONPATH``, with a byte-code cache of its own), as the
command's figure process does: after one untimed pass, ``--repeats`` times each

* every figure alone, ``save_front_figures(front, DIR, reference=..., only=[name],
  blanks=...)`` into the blank figures of :func:`regenopt.optimize.plots.prepare_front_figures`
  (made untimed before each call; a checkout without them makes the figures while drawing);
* all eight PNG figures in one call (the three 2-D fronts share one figure there);
* each of the two groups of ``split_figures(names + ["front.html"], 2)`` of that checkout
  (what the two figure processes of ``regenopt pareto`` draw after the solve), front.html
  included (``save_front_html``, plotly loaded by the untimed pass) where the group has it;

timed by the process's CPU time (``time.process_time``). Reported: min / median over all
repeats of all rounds, the ratio of the baseline's median to this checkout's, the size of
each PNG and the load average around each process.

``--command-rounds N`` also times the whole command ``regenopt pareto --preset
zuo2013-regen --points 100 --quiet --out DIR`` N times per checkout as fresh processes,
alternately (wall and CPU time of the child, with the helpers of
:mod:`studies.benchmarks.cli_startup`: byte-code cache, one untimed run each first).

Run from the repository root, with a baseline checkout (e.g. main's files extracted by
``git archive main regenopt | tar -x -C /tmp/base``)::

    python -m studies.benchmarks.front_figures --baseline /tmp/base --rounds 3 --repeats 5
    python -m studies.benchmarks.front_figures --baseline /tmp/base --command-rounds 10

It prints a table and writes the section "Front figures: drawing time (issue 15 item 3)" of
``docs/benchmarks.md`` (``--out``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pickle
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

from regenopt.io import replace_markdown_section

from .cli_startup import _env, _time

SECTION = "Front figures: drawing time (issue 15 item 3)"
PRESET = "zuo2013-regen"
#: The command ``--command-rounds`` times (as :mod:`studies.benchmarks.cli_startup` runs it).
COMMAND = ["-m", "regenopt", "pareto", "--preset", PRESET, "--points", "100", "--quiet",
           "--out", "{out}"]

#: What each child process runs: argv = pickle, folder, repeats; prints one JSON line.
DRIVER = r"""
import json, pickle, sys, time
from pathlib import Path
import matplotlib.backends.backend_agg  # noqa: F401  (the PNG canvas, loaded untimed)
from regenopt.optimize import plots
from regenopt.optimize._display import front_figure_names, split_figures
front, reference, objectives, variables = pickle.loads(Path(sys.argv[1]).read_bytes())
folder, repeats = Path(sys.argv[2]), int(sys.argv[3])
try:
    from regenopt.optimize.interactive import plotly_available, save_front_html
    html = plotly_available()
except ImportError:
    html = False
names = front_figure_names(front)
prepare = getattr(plots, "prepare_front_figures", None)
groups = split_figures([*names, "front.html"], 2)
tasks = {name: [name] for name in names}
tasks["all 8 PNG figures, one call"] = list(names)
for k, group in enumerate(groups):
    tasks[f"group {k + 1} of 2"] = group

def draw(task):
    pngs = [n for n in task if n != "front.html"]
    kwargs = {} if prepare is None else {"blanks": prepare(objectives, variables)}
    t = time.process_time()
    if pngs:
        plots.save_front_figures(front, folder, reference=reference, only=pngs, **kwargs)
    if "front.html" in task and html:
        save_front_html(front, folder / "front.html", reference=reference)
    return time.process_time() - t

times = {task: [] for task in tasks}
for k in range(repeats + 1):          # the first pass untimed (first use of each path)
    for task, members in tasks.items():
        spent = draw(members)
        if k:
            times[task].append(spent)
sizes = {n: (folder / f"{n}.png").stat().st_size for n in names}
print(json.dumps({"times": times, "sizes": sizes, "groups": groups, "html": html}))
"""


def _solve(path: Path, points: int) -> None:
    """The front (non-dominated points) and the reference it is drawn with, pickled."""
    from regenopt.optimize import get_problem, solve_front
    from regenopt.optimize._display import nominal_passive_reference

    problem = get_problem(PRESET)
    front = solve_front(problem, points=points).nondominated()
    path.write_bytes(pickle.dumps((front, nominal_passive_reference(problem),
                                   list(problem.objective_indices),
                                   list(problem.variable_names))))


def run(baseline: Path | None, *, rounds: int, repeats: int, points: int = 100,
        command_rounds: int = 0) -> dict[str, Any]:
    """Both checkouts' drawing times (and the command's with ``command_rounds``)."""
    roots = {"this checkout": Path.cwd()}
    if baseline is not None:
        roots["baseline"] = baseline.resolve()
    result: dict[str, Any] = {"roots": {k: str(v) for k, v in roots.items()}, "rounds": rounds,
                              "repeats": repeats, "points": points, "loads": [],
                              "draws": {n: [] for n in roots},
                              "command": {n: {"wall": [], "cpu": []} for n in roots},
                              "command_rounds": command_rounds}
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "front.pkl"
        _solve(data, points)
        cache = Path(tmp) / "pycache"
        result["loads"].append(os.getloadavg()[0])
        for k in range(rounds):
            for name in (list(roots) if k % 2 == 0 else list(roots)[::-1]):
                folder = Path(tmp) / f"{name}-{k}"
                folder.mkdir()
                run_ = subprocess.run([sys.executable, "-c", DRIVER, str(data), str(folder),
                                       str(repeats)], env=_env(roots[name], cache),
                                      cwd=roots[name], capture_output=True, text=True)
                if run_.returncode != 0:
                    raise SystemExit(f"drawing failed in {roots[name]}: "
                                     f"{run_.stderr.strip()[-600:]}")
                result["draws"][name].append(json.loads(run_.stdout.strip().splitlines()[-1]))
                result["loads"].append(os.getloadavg()[0])
            print(f"round {k + 1}/{rounds}: load {result['loads'][-1]:.1f}", file=sys.stderr)
        if command_rounds:
            for name, root in roots.items():     # untimed: the byte-code cache, compiled NLP
                _time(root, COMMAND, Path(tmp) / f"{name}-warm-up", cache)
            for k in range(command_rounds):
                for name in (list(roots) if k % 2 == 0 else list(roots)[::-1]):
                    wall, cpu, _ = _time(roots[name], COMMAND, Path(tmp) / f"{name}-c{k}",
                                         cache)
                    result["command"][name]["wall"].append(wall)
                    result["command"][name]["cpu"].append(cpu)
                result["loads"].append(os.getloadavg()[0])
                print(f"command round {k + 1}/{command_rounds}: " + ", ".join(
                    f"{n} {result['command'][n]['wall'][-1]:.2f} s" for n in roots)
                    + f"; load {result['loads'][-1]:.1f}", file=sys.stderr)
    return result


def _pooled(result: dict[str, Any], name: str, task: str) -> list[float]:
    return [t for draw in result["draws"][name] for t in draw["times"].get(task, [])]


def _mm(values: Sequence[float]) -> str:
    """min / median [s]."""
    return "-" if not values else f"{min(values):.3f} / {statistics.median(values):.3f}"


def report(result: dict[str, Any], argv: Sequence[str]) -> str:
    """The markdown section: the command, the machine, the table."""
    names = list(result["draws"])
    compare = "baseline" in names
    first = result["draws"]["this checkout"][0]
    tasks = list(first["times"])
    loads = result["loads"]
    lines = [
        f"## {SECTION}",
        "",
        f"CPU time [s] of drawing the figures of the {result['points']}-point `{PRESET}` front "
        "(its non-dominated points) in the figure process's way (into the blank figures made "
        "in advance), min / median over "
        f"{result['rounds']} fresh processes per checkout x {result['repeats']} repeats, "
        "alternating; the groups are each checkout's own `split_figures` of the 8 PNGs and "
        "front.html (the two figure processes of `regenopt pareto`). Command:",
        "",
        "```",
        "python -m studies.benchmarks.front_figures " + " ".join(argv),
        "```",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}; {datetime.date.today().isoformat()}; load average "
        f"(1 min) {min(loads):.1f} to {max(loads):.1f} (at the start and after each "
        f"process: {', '.join(f'{x:.1f}' for x in loads)}). On a shared machine a process "
        "slowed by other jobs takes more CPU time too (caches, a shared core): the medians "
        "include such rounds, the minimum is the steadier comparison.",
        "",
        "| figure | " + " | ".join(f"{n}: min / median" for n in names)
        + (" | baseline / this: mins, medians" if compare else "")
        + " | PNG " + " / ".join(names) + " [kB] |",
        "|---|" + "---:|" * len(names) + ("---:|" if compare else "") + "---:|",
    ]
    for task in tasks:
        cells = [_mm(_pooled(result, n, task)) for n in names]
        if compare:
            this, base = _pooled(result, "this checkout", task), _pooled(result, "baseline", task)
            cells.append(f"{min(base) / min(this):.2f}x, "
                         f"{statistics.median(base) / statistics.median(this):.2f}x"
                         if this and base else "-")
        sizes = [result["draws"][n][0]["sizes"].get(task) for n in names]
        cells.append(" / ".join("" if s is None else f"{s / 1000:.0f}" for s in sizes)
                     if any(s is not None for s in sizes) else "")
        label = f"`{task}`" if task in first["sizes"] else task
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append("")
    for n in names:
        groups = result["draws"][n][0]["groups"]
        lines.append(f"Groups of {n}: " + "; ".join(
            f"{k + 1}: {', '.join(g)}" for k, g in enumerate(groups)) + ".")
    lines.append("")
    if result["command_rounds"]:
        cmd = result["command"]
        lines += [
            f"The whole command `regenopt pareto --preset {PRESET} --points 100 --out DIR` as a "
            f"fresh process, {result['command_rounds']} alternating rounds after one untimed run "
            "each (byte-code cache), wall and CPU time of the child [s], min / median / max:",
            "",
            "| checkout | wall | CPU |",
            "|---|---:|---:|",
        ]
        for n in names:
            w, c = cmd[n]["wall"], cmd[n]["cpu"]
            lines.append(f"| {n} | {min(w):.2f} / {statistics.median(w):.2f} / {max(w):.2f} | "
                         f"{min(c):.2f} / {statistics.median(c):.2f} / {max(c):.2f} |")
        if compare:
            ratio = (statistics.median(cmd["baseline"]["wall"])
                     / statistics.median(cmd["this checkout"]["wall"]))
            lines += ["", f"Ratio of the medians, baseline / this checkout: {ratio:.2f}x (wall)."]
        lines.append("")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the table and write it to ``--out``."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.front_figures",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, default=None,
                        help="another checkout of regenopt (its regenopt/ first on the path)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="fresh drawing processes per checkout (default 3)")
    parser.add_argument("--repeats", type=int, default=5,
                        help="timed repeats of each figure per process (default 5)")
    parser.add_argument("--points", type=int, default=100, help="front points (default 100)")
    parser.add_argument("--command-rounds", type=int, default=0, metavar="N",
                        help="also time the whole pareto command N times per checkout")
    parser.add_argument("--out", type=Path, default=Path("docs/benchmarks.md"),
                        help="markdown file whose section to replace (default: "
                             "docs/benchmarks.md)")
    args = parser.parse_args(argv)
    for flag in ("rounds", "repeats", "points"):
        if getattr(args, flag) < 1:
            parser.error(f"--{flag} must be at least 1; got {getattr(args, flag)}")
    if args.command_rounds < 0:
        parser.error(f"--command-rounds must be 0 or more; got {args.command_rounds}")
    if args.baseline is not None and not (args.baseline / "regenopt").is_dir():
        parser.error(f"--baseline must be a checkout with a regenopt/ folder; got "
                     f"{str(args.baseline)!r}")
    result = run(args.baseline, rounds=args.rounds, repeats=args.repeats, points=args.points,
                 command_rounds=args.command_rounds)
    text = report(result, sys.argv[1:] if argv is None else list(argv))
    print(text)
    replace_markdown_section(args.out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
