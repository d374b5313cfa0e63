"""Reliability of signals, files, logs and limits (issue 16, items 8-14): a corpus of hostile
inputs, one test per class of failure, many inputs per test.

Each test runs every input of its corpus and fails listing the inputs that went wrong, so one
bad case does not hide the others. The corpora are module-level lists (their sizes are the
counts reported in the closing note). References: a result set is compared byte for byte with
the files on disk before the run (the old set) or with its own manifest (the new set); a log
with a byte-order mark is compared with the same log without it.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

import regenopt
from regenopt.cli import main
from regenopt.errors import ParameterError
from regenopt.io import MANIFEST, result_set, save_figure, write_text
from regenopt.measure import parse_corner_logs, parse_log, read_corner_logs, read_log

ROOT = Path(regenopt.__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "formats.md"


# ---- helpers -------------------------------------------------------------------------------
def _cli(argv: list[str]) -> tuple[int, str, str]:
    """``regenopt ARGV`` in this process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse errors
            code = int(exc.code)
    return code, out.getvalue(), err.getvalue()


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden ones too): relative path -> content."""
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _leftovers(target: Path) -> list[str]:
    """Hidden siblings of ``target`` its writers make (``.NAME.*``: staging, old sets, lock,
    temporary files)."""
    return sorted(p.name for p in target.parent.glob(f".{target.name}.*"))


def _complete_set(folder: Path) -> bool:
    """Whether ``folder`` holds exactly the files its manifest lists, with their sizes."""
    try:
        record = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    listed = {f["name"]: f["bytes"] for f in record["files"]}
    on_disk = {name: len(data) for name, data in _snapshot(folder).items() if name != MANIFEST}
    return record.get("regenopt_result_set") == 1 and listed == on_disk


def _env() -> dict[str, str]:
    """The environment of a child ``python -m regenopt``: this checkout first on the path."""
    paths = [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(paths)}


def _spawn(argv: list[str], **kw: Any) -> subprocess.Popen:
    """``python -m regenopt ARGV`` with SIGINT at its default (a child of a background job may
    inherit SIGINT ignored, and Python then keeps it ignored)."""
    return subprocess.Popen([sys.executable, "-m", "regenopt", *argv], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                            **kw)


def _wait_for_line(proc: subprocess.Popen, fragment: str, timeout: float = 240.0) -> list[str]:
    """Read stderr lines of ``proc`` until one contains ``fragment``; return the lines."""
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            raise AssertionError(f"ended before {fragment!r}: {''.join(lines)[-2000:]}")
        lines.append(line)
        if fragment in line:
            return lines
    raise AssertionError(f"no {fragment!r} within {timeout} s")


def _failures(corpus: list, check: Callable[[Any], str | None]) -> list[str]:
    """Run ``check`` on every input; the messages of those that failed."""
    bad = []
    for case in corpus:
        try:
            problem = check(case)
        except Exception as exc:  # a crash is a failure of that input, not of the test
            problem = f"raised {type(exc).__name__}: {exc}"
        if problem:
            bad.append(f"{case!r}: {problem}")
    return bad


def _log_text(n: int = 2000, fs: float = 100.0, header: str = "time_s,stroke_m",
              jitter_at: int | None = None) -> str:
    t = np.arange(n) / fs
    if jitter_at is not None:
        t[jitter_at:] += 0.3 / fs
    d = 0.01 * np.sin(2 * np.pi * 1.3 * t)
    cols = header.count(",") + 1
    rows = [",".join([repr(float(a))] + [repr(float(b))] * (cols - 1)) for a, b in zip(t, d)]
    return header + "\n" + "\n".join(rows) + "\n"


# ---- item 11: --out '' and --out - -------------------------------------------------------
_BASE = {
    "pareto": ["pareto", "--preset", "zuo2013-regen", "--points", "3"],
    "measure": ["measure", "LOG", "--damping", "1000"],
    "bound": ["bound", "--road", "C", "--speed-mph", "60"],
    "resistance": ["resistance", "--transducer", "ref-ballscrew", "--road", "C",
                   "--speed-mph", "60"],
    "reproduce": ["reproduce", "zuo2013"],
    "simulate": ["simulate", "--road", "C", "--speed", "20", "--duration", "2", "--fs", "100"],
}
_FOLDER_COMMANDS = ["pareto", "measure", "bound", "resistance", "reproduce"]

#: (command, kind of --out, fragment of the one-line error)
OUT_CORPUS: list[tuple[str, str, str]] = (
    [(c, "empty", "--out must not be empty") for c in _BASE]
    + [(c, "blank", "--out must not be empty") for c in ("pareto", "simulate")]
    + [(c, "dash", "writes a folder of files, not standard output") for c in _FOLDER_COMMANDS]
    + [(c, "file", "--out must be a folder") for c in _FOLDER_COMMANDS]
    + [("simulate", "folder", "is a folder; give a file name"),
       ("simulate", "json", "must not end in .json")]
    + [(c, "foreign", "not a regenopt result set") for c in _FOLDER_COMMANDS]
    + [(c, "cwd", "is the current folder or holds it") for c in _FOLDER_COMMANDS]
    + [(c, "parent", "is the current folder or holds it") for c in ("pareto", "measure")]
)


def test_out_paths_refused_with_one_line(tmp_path, monkeypatch):
    """Every --out a command cannot honour is refused before any work: exit 2, one line
    naming --out, nothing written, and a user's folder left exactly as it was."""
    log = tmp_path / "log.csv"
    log.write_text(_log_text())
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)

    def check(case: tuple[str, str, str]) -> str | None:
        command, kind, fragment = case
        base = [log.name if a == "LOG" else a for a in _BASE[command]]
        if command == "measure":
            base[1] = str(log)
        place = tmp_path / f"{command}-{kind}"
        if kind == "file":
            place.write_text("mine")
        elif kind in ("folder", "foreign"):
            place.mkdir()
            (place / "notes.txt").write_text("mine")
        out = {"empty": "", "blank": "  ", "dash": "-", "cwd": ".", "parent": "..",
               "json": str(place) + ".json"}.get(kind, str(place))
        before = _snapshot(tmp_path)
        code, stdout, stderr = _cli([*base, "--out", out])
        lines = stderr.strip().splitlines()
        if code != 2 or len(lines) != 1 or "Traceback" in stderr or stdout:
            return f"exit {code}, stdout {stdout[:80]!r}, stderr {stderr[-300:]!r}"
        if fragment not in lines[0] or "--out" not in lines[0]:
            return f"message {lines[0]!r}"
        if _snapshot(tmp_path) != before:
            return "files changed"
        return None

    bad = _failures(OUT_CORPUS, check)
    assert not bad, "\n".join(bad)


# ---- item 9: a result set is whole ---------------------------------------------------------
def _old_set(target: Path) -> dict[str, bytes]:
    with result_set(target, command="old") as staged:
        for name in ("a.csv", "b.json", "c.png"):
            write_text(staged / name, f"old {name}\n")
        write_text(staged / "sub" / "d.txt", "old d\n")
    return _snapshot(target)


def _boom(exc: BaseException) -> Callable[..., None]:
    def raise_it(*args: Any, **kwargs: Any) -> None:
        raise exc
    return raise_it


def _rename_fails_on(call: int) -> Callable[..., None]:
    calls = []
    real = os.rename

    def rename(a: Any, b: Any) -> None:
        calls.append((a, b))
        if len(calls) == call:
            raise OSError(28, "No space left on device", str(b))
        real(a, b)
    return rename


#: (name, files of the new set, fault: where and what, whether the swap is atomic)
FAULT_CORPUS: list[tuple[str, tuple[str, ...], str, bool]] = [
    ("error before any file", (), "ValueError", True),
    ("error after two files", ("a.csv", "b.json"), "RuntimeError", True),
    ("Ctrl-C after every file", ("a.csv", "b.json", "c.png"), "KeyboardInterrupt", True),
    ("SystemExit inside", ("a.csv",), "SystemExit", True),
    ("manifest cannot be written", ("a.csv", "b.json", "c.png"), "manifest", True),
    ("second rename fails (no exchange)", ("a.csv", "b.json", "c.png"), "rename2", False),
    ("first rename fails (no exchange)", ("a.csv", "b.json", "c.png"), "rename1", False),
    ("complete, exchanged", ("a.csv", "x.csv"), "", True),
    ("complete, two renames", ("a.csv", "x.csv"), "", False),
    ("complete, fewer files than the old set", ("only.csv",), "", True),
]


def test_result_set_is_the_old_or_the_new_set(tmp_path, monkeypatch):
    """Whatever fails inside or around the write, the folder is the complete old set or the
    complete new one, and no temporary is left beside it."""
    import regenopt.io as rio

    def check(case: tuple[str, tuple[str, ...], str, bool]) -> str | None:
        name, files, fault, atomic = case
        target = tmp_path / name.replace(" ", "_").replace(",", "").replace("(", "").replace(
            ")", "")
        old = _old_set(target)
        with monkeypatch.context() as m:
            if not atomic:
                m.setattr(rio, "_exchange", lambda a, b: False)
            if fault == "manifest":
                m.setattr(rio, "_manifest", _boom(OSError(5, "Input/output error")))
            if fault.startswith("rename"):
                m.setattr(os, "rename", _rename_fails_on(int(fault[-1])))
            try:
                with result_set(target, command="new") as staged:
                    for f in files:
                        write_text(staged / f, f"new {f}\n")
                    if fault in ("ValueError", "RuntimeError", "KeyboardInterrupt",
                                 "SystemExit"):
                        raise {"ValueError": ValueError, "RuntimeError": RuntimeError,
                               "KeyboardInterrupt": KeyboardInterrupt,
                               "SystemExit": SystemExit}[fault]("fault")
            except (ValueError, RuntimeError, KeyboardInterrupt, SystemExit, OSError) as exc:
                if not fault:
                    return f"raised {exc!r}"
                text = f"{exc} {getattr(exc, 'filename', '')}"
                if ".partial" in text or ".tmp" in text or ".old" in text:
                    return f"the error names a temporary: {text}"
            else:
                if fault:
                    return "no error"
        if _leftovers(target):
            return f"left {_leftovers(target)}"
        now = _snapshot(target)
        if fault:
            return None if now == old else f"old set changed: {sorted(now)}"
        if not _complete_set(target):
            return f"not a complete set: {sorted(now)}"
        want = {f: f"new {f}\n".encode() for f in files}
        got = {k: v for k, v in now.items() if k != MANIFEST}
        return None if got == want else f"files {sorted(got)}"

    bad = _failures(FAULT_CORPUS, check)
    assert not bad, "\n".join(bad)


_KILL_BETWEEN_RENAMES = textwrap.dedent("""
    import os, signal, sys
    import regenopt.io as rio
    from regenopt.io import result_set, write_text
    rio._exchange = lambda a, b: False
    real, calls = os.rename, []
    def rename(a, b):
        calls.append(a)
        if len(calls) == 2:  # the old set is aside, the new one not yet in place
            os.kill(os.getpid(), signal.SIGKILL)
        real(a, b)
    os.rename = rename
    with result_set(sys.argv[1], command="killed") as staged:
        write_text(staged / "a.csv", "new a.csv\\n")
""")


@pytest.mark.slow
def test_sigkill_leaves_the_old_or_the_new_set(tmp_path):
    """SIGKILL while a 400-point front (with figures) is written over a 3-point one, as soon
    as front.csv is in the new set (the issue's reproducer; a writer that replaces the files
    one by one leaves a new front.csv beside the old front.json there) and as soon as the run
    starts; and between the two renames of a system without an atomic exchange: afterwards
    the folder is the complete old or the complete new set, and the next run removes what the
    killed one left."""
    out = tmp_path / "front"
    base = ["pareto", "--preset", "zuo2013-regen", "--quiet"]
    code, _, err = _cli([*base, "--points", "3", "--no-figures", "--out", str(out)])
    assert code == 0, err
    old = _snapshot(out)
    assert _complete_set(out) and {"front.csv", "front.json"} <= set(old)

    def staged(name: str) -> Callable[[], bool]:
        def ready() -> bool:
            try:
                return any(p.name == name
                           for s in tmp_path.glob(".front.*.partial") for p in s.iterdir())
            except FileNotFoundError:  # renamed into place meanwhile: the set is complete
                return True
        return ready

    moments: list[tuple[str, Callable[[], bool]]] = [
        ("run started", lambda: any(tmp_path.glob(".front.*.partial"))),
        ("front.csv written", staged("front.csv")),
    ]

    def check(moment: tuple[str, Callable[[], bool]]) -> str | None:
        _, ready = moment
        proc = _spawn([*base, "--points", "400", "--out", str(out)])
        try:
            while proc.poll() is None and not ready():
                time.sleep(0.002)
        finally:
            proc.kill()  # SIGKILL
            proc.communicate()
        now = _snapshot(out) if out.is_dir() else {}
        if now != old and not _complete_set(out):
            return f"neither the old nor a new set: {sorted(now)}"
        return None

    bad = _failures(moments, check)
    # the killed writers' staging folders are removed by the next run into the same folder
    code, _, err = _cli([*base, "--points", "3", "--out", str(out), "--no-figures"])
    if code != 0 or _leftovers(out) or not _complete_set(out):
        bad.append(f"next run: exit {code}, left {_leftovers(out)}: {err[-300:]}")
    # killed between the two renames: no folder; the next run puts the old set back
    other = tmp_path / "other"
    before = _old_set(other)
    subprocess.run([sys.executable, "-c", _KILL_BETWEEN_RENAMES, str(other)], env=_env(),
                   check=False)
    if other.exists() or not any(p.suffix == ".old" for p in tmp_path.glob(".other.*")):
        bad.append("the kill between the renames did not happen there")
    with contextlib.suppress(RuntimeError):
        with result_set(other, command="next"):
            raise RuntimeError("this run fails: the old set must stay")
    if _snapshot(other) != before or _leftovers(other):
        bad.append(f"old set not restored: {sorted(_snapshot(other))}, {_leftovers(other)}")
    assert not bad, "\n".join(bad)


# ---- item 9: two writers -------------------------------------------------------------------
_HOLD = textwrap.dedent("""
    import sys, time
    from regenopt.io import result_set, write_text
    with result_set(sys.argv[1], command="holder") as staged:
        write_text(staged / "holder.txt", "first\\n")
        print("holding", flush=True)
        time.sleep(float(sys.argv[2]))
        write_text(staged / "holder2.txt", "second\\n")
""")


def _holder(target: Path, seconds: float) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(target), str(seconds)],
                            env=_env(), stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "holding"
    return proc


def test_two_writers_never_interleave(tmp_path):
    """A second writer of one --out is refused at once (one line naming the first one's pid)
    while the first holds it, and the first one's set is then whole; a SIGKILLed holder does
    not block the next writer. (Two `regenopt` processes: test_sigint_stops_promptly_with_130.)
    """
    bad: list[str] = []
    target = tmp_path / "shared"
    # in this process: a nested writer of the same path
    with result_set(target, command="outer") as staged:
        write_text(staged / "outer.txt", "x")
        try:
            with result_set(target, command="inner"):
                bad.append("nested writer not refused")
        except ParameterError as exc:
            if f"pid {os.getpid()}" not in str(exc):
                bad.append(f"nested: {exc}")
    # another process holds it: the CLI refuses with one line, the holder's set is whole
    holder = _holder(target, 1.0)
    for argv in (["pareto", "--preset", "zuo2013-regen", "--points", "3"],
                 ["bound", "--road", "C", "--speed-mph", "60"]):
        code, _, err = _cli([*argv, "--out", str(target)])
        if code != 2 or err.count("\n") != 1 or f"pid {holder.pid}" not in err:
            bad.append(f"{argv[0]} while held: exit {code}: {err!r}")
    holder.wait(timeout=60)
    if sorted(_snapshot(target)) != sorted(["holder.txt", "holder2.txt", MANIFEST]):
        bad.append(f"holder's set: {sorted(_snapshot(target))}")
    # a SIGKILLed holder: its lock goes with it
    holder = _holder(target, 60.0)
    holder.kill()
    holder.wait()
    try:
        with result_set(target, command="after") as staged:
            write_text(staged / "after.txt", "x")
    except ParameterError as exc:
        bad.append(f"after a killed holder: {exc}")
    if _leftovers(target) or not _complete_set(target):
        bad.append(f"after a killed holder: {_leftovers(target)}")
    assert not bad, "\n".join(bad)


# ---- item 10: stale temporaries; errors name the user's path -------------------------------
#: (what a killed writer left, mode, whether the next run must remove it)
STALE_CORPUS: list[tuple[str, str, bool]] = [
    (".run.k3j2.partial/front.csv", "folder", True),
    (".run.k3j2.partial/.front.csv.x8.tmp", "folder", True),
    (".run.9f.old/a.csv", "folder", True),
    (".run.lock", "folder", True),
    (".log.csv.ab12.tmp", "file", True),
    (".log.json.cd34.tmp", "file", True),
    (".log.csv.zz.partial/log.csv", "file", True),
    (".other.k3.partial/x", "folder", False),    # another folder's writer
    (".run-2.k3.partial/x", "folder", False),
    (".logs.csv.ab.tmp", "file", False),
    ("run.txt", "folder", False),
]


def test_stale_temporaries_of_the_same_target_are_removed(tmp_path):
    """What a SIGKILLed writer of the same --out left is removed by the next run; what
    belongs to other targets is kept."""
    def check(case: tuple[str, str, bool]) -> str | None:
        leftover, mode, removed = case
        here = tmp_path / f"case{STALE_CORPUS.index(case)}"
        (here / "run").mkdir(parents=True)
        path = here / leftover
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("left by a killed writer")
        target = here / ("run" if mode == "folder" else "log.csv")
        with result_set(target, command="next", single_file=mode == "file") as staged:
            write_text(staged if mode == "file" else staged / "a.csv", "new\n")
        top = here / leftover.split("/")[0]
        if top.exists() == removed:
            return "kept" if removed else "removed"
        return None

    bad = _failures(STALE_CORPUS, check)
    assert not bad, "\n".join(bad)


def _errors_corpus(tmp: Path) -> list[tuple[str, Callable[[], Any], str]]:
    """(name, action raising OSError or ParameterError, the user's path it must name)."""
    from matplotlib.figure import Figure

    folder = tmp / "adir"
    folder.mkdir()
    busy = tmp / "busy"
    (busy / "log.json").mkdir(parents=True)  # the sidecar's name is taken by a folder
    blocker = tmp / "blocker"
    blocker.write_text("x")

    def inside_set() -> None:
        with result_set(tmp / "set", command="t") as staged:
            (staged / "sub").mkdir()
            write_text(staged / "sub", "x")  # a folder where a file goes

    def sidecar_blocked() -> None:
        code, _, err = _cli(_BASE["simulate"] + ["--out", str(busy / "log.csv"), "--quiet"])
        raise OSError(err)

    def pareto_under_file() -> None:
        code, _, err = _cli(_BASE["pareto"] + ["--out", str(blocker / "front")])
        raise OSError(err)

    return [
        ("write_text into a folder", lambda: write_text(folder, "x"), str(folder)),
        ("save_figure into a folder", lambda: save_figure(Figure(), folder), str(folder)),
        ("a folder in the set", inside_set, str(tmp / "set" / "sub")),
        ("simulate, sidecar is a folder", sidecar_blocked, str(busy / "log.json")),
        ("pareto --out under a file", pareto_under_file, str(blocker)),
        ("simulate --out a folder", lambda: _raise_cli(_BASE["simulate"] + [
            "--out", str(folder)]), str(folder)),
    ]


def _raise_cli(argv: list[str]) -> None:
    raise OSError(_cli(argv)[2])


def test_errors_name_the_users_path_never_a_temporary(tmp_path):
    def check(case: tuple[str, Callable[[], Any], str]) -> str | None:
        _, action, user = case
        try:
            action()
        except (OSError, ParameterError) as exc:
            text = f"{exc} {getattr(exc, 'filename', '') or ''}"
        else:
            return "no error"
        if ".tmp" in text or ".partial" in text or ".old" in text:
            return f"names a temporary: {text}"
        if user not in text and repr(user) not in text:
            return f"does not name {user}: {text}"
        return None

    bad = _failures(_errors_corpus(tmp_path), check)
    assert not bad, "\n".join(bad)


# ---- item 8: Ctrl-C ------------------------------------------------------------------------
#: (command with its old result, the stderr line after which SIGINT is sent)
SIGINT_CORPUS: list[tuple[str, str]] = [
    ("pareto", "subproblems"),
    ("simulate", "simulating"),
]


@pytest.mark.slow
def test_sigint_stops_promptly_with_130(tmp_path):
    """SIGINT while `pareto --points 2000` solves (over a 3-point result) and while `simulate`
    runs 2e6 steps (over an old log): exit 130 within seconds of the signal, one line
    'interrupted', the old result byte for byte, no temporary file. While the child writes,
    a second `regenopt` into the same --out is refused with one line naming the child."""
    def argv(command: str, big: bool) -> tuple[list[str], Path]:
        if command == "pareto":
            out = tmp_path / "front"
            return ["pareto", "--preset", "zuo2013-regen", "--points", "2000" if big else "3",
                    "--no-figures", "--out", str(out)], out
        out = tmp_path / "log.csv"
        return ["simulate", "--road", "C", "--speed", "20", "--fs", "1000" if big else "100",
                "--duration", "2000" if big else "2", "--out", str(out), "--quiet"], out

    def check(case: tuple[str, str]) -> str | None:
        command, line = case
        small, out = argv(command, False)
        code, _, err = _cli(small + ["--quiet"] if command == "pareto" else small)
        if code != 0:
            return f"the old run failed: {err[-300:]}"
        old = _snapshot(out) if out.is_dir() else {
            p.name: p.read_bytes() for p in (out, out.with_suffix(".json"))}
        big, _ = argv(command, True)
        proc = _spawn(big if command == "pareto" else [a for a in big if a != "--quiet"])
        _wait_for_line(proc, line)
        code, _, err = _cli(small)  # a second writer of the same --out, while the child writes
        if code != 2 or f"being written by another regenopt process (pid {proc.pid})" not in err:
            proc.kill()
            return f"second writer: exit {code}: {err[-300:]!r}"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        lines = _wait_for_line(proc, "interrupted", timeout=120)
        prompt = time.monotonic() - sent
        proc.communicate(timeout=120)
        now = _snapshot(out) if out.is_dir() else {
            p.name: p.read_bytes() for p in (out, out.with_suffix(".json"))}
        if proc.returncode != 130:
            return f"exit {proc.returncode}: {''.join(lines)[-300:]}"
        if lines[-1].strip() != f"regenopt {command}: interrupted" or prompt > 30:
            return f"{lines[-1]!r} after {prompt:.1f} s"
        if now != old:
            return "the old result changed"
        if _leftovers(out):
            return f"left {_leftovers(out)}"
        return None

    bad = _failures(SIGINT_CORPUS, check)
    assert not bad, "\n".join(bad)


#: IPOPT statuses: interrupted ones end the front, a failure is retried from the next start.
STATUS_CORPUS: list[tuple[str, bool]] = [
    ("NonIpopt_Exception_Thrown", True),
    ("User_Requested_Stop", True),
    ("Infeasible_Problem_Detected", False),
]


def test_an_interrupted_ipopt_solve_is_not_retried(monkeypatch):
    """CasADi consumes the KeyboardInterrupt and IPOPT returns a status: the front must stop
    there (KeyboardInterrupt), where a real failure is retried from the next start."""
    import dataclasses

    from regenopt.optimize import get_problem, solve_front
    from regenopt.optimize.nlp import ScalarisedNLP

    real = ScalarisedNLP.solve
    problem = get_problem("zuo2013-regen")
    plain: list[int] = []

    def count(self: Any, **kw: Any) -> Any:
        plain.append(1)
        return real(self, **kw)

    monkeypatch.setattr(ScalarisedNLP, "solve", count)
    solve_front(problem, points=6)  # the solves of the front without a fault

    def check(case: tuple[str, bool]) -> str | None:
        status, interrupted = case
        calls: list[str] = []

        def solve(self: Any, **kw: Any) -> Any:
            sol = real(self, **kw)
            calls.append(sol.status)
            if len(calls) == 5:  # the second subproblem after the anchors
                return dataclasses.replace(sol, status=status, success=False)
            return sol

        monkeypatch.setattr(ScalarisedNLP, "solve", solve)
        try:
            front = solve_front(problem, points=6)
        except KeyboardInterrupt:
            return None if interrupted and len(calls) == 5 else f"stopped after {len(calls)}"
        finally:
            monkeypatch.setattr(ScalarisedNLP, "solve", real)
        if interrupted:
            return f"not stopped: {len(front)} points, {len(calls)} solves"
        return None if len(calls) > len(plain) else f"not retried: {len(calls)} solves"

    bad = _failures(STATUS_CORPUS, check)
    assert not bad, "\n".join(bad)


# ---- items 12, 13: logs --------------------------------------------------------------------
BOM = "\ufeff"
_PLAIN = _log_text()
_CORNERS = _log_text(header="time_s,front.stroke_m,rear.stroke_m")

#: (name, text or bytes, fs, column or "corners", None for a log that must read like the same
#: log without its BOM, or the fragment of the refusal)
LOG_CORPUS: list[tuple[str, str | bytes, float | None, str | None, str | None]] = [
    ("BOM, header first", BOM + _PLAIN, None, None, None),
    ("BOM, comment first", BOM + "# a comment\n" + _PLAIN, None, None, None),
    ("BOM, CRLF", BOM + _PLAIN.replace("\n", "\r\n"), None, None, None),
    ("BOM, --fs agreeing", BOM + _PLAIN, 100.0, None, None),
    ("BOM, no time_s, --fs", BOM + _log_text(header="stroke_mm,x_m"), 100.0, None, None),
    ("BOM, shock_mm", BOM + _log_text(header="time_s,shock_mm"), None, None, None),
    ("BOM, per corner", BOM + _CORNERS, None, "corners", None),
    ("BOM, --column", BOM + _log_text(header="time_s,stroke_m,other_m"), None, "other_m",
     None),
    ("time_s twice", _log_text(header="time_s,stroke_m,time_s"), None, None,
     "column 'time_s' appears twice"),
    ("stroke_m twice", _log_text(header="time_s,stroke_m,stroke_m"), None, None,
     "column 'stroke_m' appears twice"),
    ("a corner twice", _log_text(header="time_s,front.stroke_m,front.stroke_m"), None,
     "corners", "column 'front.stroke_m' appears twice"),
    ("an unused column twice", _log_text(header="time_s,stroke_m,temp_C,temp_C"), None, None,
     "column 'temp_C' appears twice"),
    ("twice after stripping", _log_text(header="time_s,stroke_m, time_s"), None, None,
     "appears twice"),
    ("BOM and time_s twice", BOM + _log_text(header="time_s,stroke_m,time_s"), 100.0, None,
     "column 'time_s' appears twice"),
    ("non-uniform", _log_text(jitter_at=500), None, None, "non-uniform sampling at line 502"),
    ("non-uniform, --fs", _log_text(jitter_at=500), 100.0, None, "non-uniform sampling"),
    ("BOM, non-uniform, --fs", BOM + _log_text(jitter_at=500), 100.0, None,
     "non-uniform sampling"),
    ("per corner non-uniform, --fs", _log_text(header="time_s,front.stroke_m,rear.stroke_m",
                                               jitter_at=700), 100.0, "corners",
     "non-uniform sampling"),
    ("--fs disagreeing", BOM + _PLAIN, 200.0, None, "disagrees with the time_s column"),
    ("latin-1 comment", b"# caf\xe9\n" + _PLAIN.encode(), None, None, "not UTF-8"),
    ("UTF-16", _PLAIN.encode("utf-16"), None, None, "not UTF-8"),
    ("latin-1 per corner", b"# \xb5m\n" + _CORNERS.encode(), None, "corners", "not UTF-8"),
]


def test_logs_bom_duplicates_sampling_encoding(tmp_path):
    """A BOM is read (the log gives exactly what it gives without one); duplicate column
    names, non-uniform sampling (also with --fs) and bytes that are not UTF-8 are refused
    with one line naming the file."""
    def read(path: Path, fs: float | None, column: str | None) -> dict[str, Any]:
        if column == "corners":
            return {c: (log.displacement, log.fs) for c, log in
                    read_corner_logs(path, fs=fs).items()}
        log = read_log(path, fs=fs, column=column)
        return {"": (log.displacement, log.fs)}

    def check(case: tuple) -> str | None:
        name, content, fs, column, fragment = case
        path = tmp_path / f"{LOG_CORPUS.index(case)}.csv"
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_bytes(content.encode("utf-8"))
        try:
            got = read(path, fs, column)
        except ParameterError as exc:
            if fragment is None:
                return f"refused: {exc}"
            if fragment not in str(exc) or str(path) not in str(exc) or "\n" in str(exc):
                return f"message {exc}"
            return None
        if fragment is not None:
            return "accepted"
        plain = tmp_path / f"{LOG_CORPUS.index(case)}-plain.csv"
        plain.write_text(content.removeprefix(BOM), encoding="utf-8")
        want = read(plain, fs, column)
        same = want.keys() == got.keys() and all(
            np.array_equal(want[k][0], got[k][0]) and want[k][1] == got[k][1] for k in want)
        return None if same else "differs from the log without BOM"

    bad = _failures(LOG_CORPUS, check)
    # the text API and standard input read a BOM the same way
    text = BOM + _PLAIN
    if not np.array_equal(parse_log(text).displacement, parse_log(_PLAIN).displacement):
        bad.append("parse_log with a BOM")
    if list(parse_corner_logs(BOM + _CORNERS)) != ["front", "rear"]:
        bad.append("parse_corner_logs with a BOM")
    assert not bad, "\n".join(bad)


def test_not_utf8_names_the_file(tmp_path, monkeypatch):
    """Every input file (log, standard input, vehicle, transducer, problem, mix): a file that
    is not UTF-8 gives one line naming it."""
    latin = b"# \xe9\n"
    files = {
        "log.csv": latin + _PLAIN.encode(),
        "car.toml": latin + b"[vehicle]\nm1 = 40.0\n",
        "device.toml": latin + b"[transducer]\nk_e = 1.0\n",
        "problem.toml": latin + b"[problem]\nname = 'x'\n",
        "mix.toml": latin + b"[mix]\nroads = ['C']\n",
    }
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    p = {n: str(tmp_path / n) for n in files}
    corpus = [
        (["measure", p["log.csv"], "--damping", "1000"], p["log.csv"]),
        (["measure", "-", "--damping", "1000"], "<stdin>"),
        (["evaluate", "--vehicle", p["car.toml"], "--road", "C", "--speed", "20"],
         p["car.toml"]),
        (["evaluate", "--transducer", p["device.toml"], "--load-resistance", "3", "--road",
          "C", "--speed", "20"], p["device.toml"]),
        (["pareto", "--problem", p["problem.toml"], "--out", str(tmp_path / "o")],
         p["problem.toml"]),
        (["resistance", "--transducer", "ref-ballscrew", "--mix", p["mix.toml"]], p["mix.toml"]),
    ]

    def check(case: tuple[list[str], str]) -> str | None:
        argv, named = case
        monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(files["log.csv"])))
        code, _, err = _cli(argv)
        if code != 2 or err.count("\n") != 1 or "not UTF-8" not in err or named not in err:
            return f"exit {code}: {err!r}"
        return None

    bad = _failures(corpus, check)
    assert not bad, "\n".join(bad)


# ---- item 13: negative numbers -------------------------------------------------------------
_ROAD = ["--road", "C", "--speed", "20"]
#: (arguments before the option, option, the rule its message states)
_NUMERIC_OPTIONS: list[tuple[list[str], str, str]] = [
    (["evaluate", "--speed", "20"], "--gd", "must be > 0"),
    (["evaluate", "--speed", "20"], "--zuo2013-gr", "must be > 0"),
    (["evaluate", "--road", "C"], "--speed", "must be > 0"),
    (["evaluate", "--road", "C"], "--speed-kmh", "must be > 0"),
    (["evaluate", "--road", "C"], "--speed-mph", "must be > 0"),
    (["evaluate", *_ROAD], "--damping", "must be >= 0"),
    (["evaluate", *_ROAD], "--road-cutoff", "must be >= 0"),
    (["evaluate", *_ROAD, "--transducer", "ref-ballscrew"], "--load-resistance",
     "must be >= 0"),
    (["simulate", *_ROAD], "--duration", "must be > 0"),
    (["simulate", *_ROAD], "--fs", "must be > 0"),
    (["measure", "LOG", "--damping", "1000"], "--fs", "must be > 0"),
    (["measure", "LOG", "--damping", "1000"], "--angle-deg", "must be >= 0"),
    (["measure", "LOG"], "--damping", ">= 0"),
    (["resistance", "--transducer", "ref-ballscrew", *_ROAD], "--r-min", "must be > 0"),
    (["pareto", "--preset", "zuo2013-regen"], "--points", "must be an integer"),
]
_NEGATIVE_VALUES = ["-1e-4", "-1E5", "-2.5e+3", "-.5e1", "-1", "-0.25", "-inf", "-nan"]
NUMBER_CORPUS: list[tuple[list[str], str, str, str]] = [
    (before, option, value, rule) for before, option, rule in _NUMERIC_OPTIONS
    for value in _NEGATIVE_VALUES]


def test_negative_numbers_reach_the_options_rule():
    """`--gd -1e-4` (any notation of a negative number) is the option's value: the message
    says what the value must be, never argparse's 'expected one argument'."""
    def check(case: tuple[list[str], str, str, str]) -> str | None:
        before, option, value, rule = case
        rules = (rule, "must be finite") if value in ("-inf", "-nan") else (rule,)
        code, _, err = _cli([*before, option, value])
        line = err.strip()
        if code != 2 or "\n" in line or "expected one argument" in line:
            return f"exit {code}: {err!r}"
        if option not in line or not any(r in line for r in rules) or repr(value) not in line:
            return f"message {line!r}"
        return None

    bad = _failures(NUMBER_CORPUS, check)
    # a negative entry inside a list option, and the scale options of bound
    code, _, err = _cli(["bound", "--road", "C", "--speed-mph", "60", "--scales", "1", "-1e-3",
                         "1", "1"])
    if code != 2 or "must be > 0" not in err or "'-1e-3'" not in err:
        bad.append(f"bound --scales: {err!r}")
    assert not bad, "\n".join(bad)


# ---- item 14: limits -----------------------------------------------------------------------
POINTS_CORPUS: list[tuple[str, bool]] = [("2", True), ("2000", True), ("2001", False),
                                         ("100000", False), ("1000000000000", False)]


def test_pareto_points_have_a_documented_maximum():
    """--points above the maximum is refused at once (naming it and why), the maximum is the
    one --help and docs/formats.md state."""
    from regenopt.cli import build_parser
    from regenopt.cli.pareto import MAX_POINTS

    def check(case: tuple[str, bool]) -> str | None:
        value, ok = case
        if ok:
            args = build_parser().parse_args(["pareto", "--preset", "zuo2013-regen",
                                              "--points", value])
            return None if args.points == int(value) else f"parsed {args.points}"
        code, _, err = _cli(["pareto", "--preset", "zuo2013-regen", "--points", value])
        want = f"--points: must be an integer <= {MAX_POINTS}"
        return None if code == 2 and want in err and "square" in err else f"{code}: {err!r}"

    bad = _failures(POINTS_CORPUS, check)
    _, help_text, _ = _cli(["pareto", "--help"])
    if f"at most {MAX_POINTS}" not in " ".join(help_text.split()):
        bad.append("--help does not state the maximum")
    if f"at most N = {MAX_POINTS} subproblems" not in DOCS.read_text():
        bad.append("docs/formats.md does not state the maximum")
    assert not bad, "\n".join(bad)

