"""Issue 14 item 13: progress on stderr for long commands, a tqdm bar on a terminal, plain lines
otherwise, and ``--quiet`` on every command."""

from __future__ import annotations

import io

import pytest

from regenopt.cli import build_parser, main
from regenopt.cli._common import Progress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_plain_lines_when_not_a_terminal_and_nothing_when_quiet():
    out = io.StringIO()
    progress = Progress("pareto", unit="subproblems", stream=out)
    for k in range(1, 101):
        progress(k, 100, "Solve_Succeeded")
    progress(50, 100, "Infeasible_Problem_Detected", unusual=True)
    lines = out.getvalue().splitlines()
    # about ten lines for 100 steps, plus every unusual status, all in the one format
    assert 9 <= len(lines) <= 12
    assert lines[-2] == "regenopt pareto: 100/100 subproblems (Solve_Succeeded)"
    assert lines[-1].endswith("(Infeasible_Problem_Detected)")
    quiet = io.StringIO()
    q = Progress("pareto", quiet=True, stream=quiet)
    q(1, 2, "x")
    q.say("hello")
    assert quiet.getvalue() == ""


def test_a_bar_on_a_terminal():
    pytest.importorskip("tqdm")
    term = _Terminal()
    progress = Progress("bound", stream=term)
    for k in range(1, 6):
        progress(k, 5, "optimal")
    text = term.getvalue()
    assert "regenopt bound" in text and "5/5" in text and "\r" in text   # a redrawn bar


def test_every_command_takes_quiet():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        if name == "reproduce":
            p = next(a for a in p._actions if a.dest not in ("help",) and
                     getattr(a, "choices", None)).choices["zuo2013"]
        assert "--quiet" in p._option_string_actions, name


def test_bound_progress_and_quiet(capsys):
    args = ["bound", "--road", "C", "--speed-mph", "60", "--points", "3", "--json"]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "regenopt bound: 3/3 points (optimal)" in err
    assert main(args + ["--quiet"]) == 0
    assert capsys.readouterr().err == ""
