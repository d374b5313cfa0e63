"""Issue 14, item 12: no abbreviated flags, and an unknown flag gets the nearest one."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import pytest

from regenopt.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]


def _parsers(parser: argparse.ArgumentParser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _parsers(sub)


def _error(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err   # one line
    return err.strip()


def test_every_parser_refuses_abbreviations():
    parsers = list(_parsers(build_parser()))
    assert len(parsers) > 8   # regenopt, its commands and the studies of reproduce
    assert all(p.allow_abbrev is False for p in parsers), [p.prog for p in parsers
                                                           if p.allow_abbrev]


def test_abbreviated_damping_is_an_error(capsys):
    """``--damp 1000`` was silently ``--damping 1000``."""
    err = _error(capsys, ["evaluate", "--road", "C", "--speed", "20", "--damp", "1000"])
    assert err == ("regenopt evaluate: error: unrecognized argument --damp; "
                   "did you mean --damping?")


@pytest.mark.parametrize("argv, flag, near", [
    (["evaluate", "--road", "C", "--speed-mhp", "60"], "--speed-mhp", "--speed-mph"),
    (["evaluate", "--road", "C", "--speed-mph=60", "--load-resistence", "3"],
     "--load-resistence", "--load-resistance"),
    (["pareto", "--preset", "x", "--point", "5"], "--point", "--points"),
    (["bound", "--road", "C", "--speed", "20", "--force-rms-mx", "500"], "--force-rms-mx",
     "--force-rms-max"),
    (["--verison"], "--verison", "--version"),
])
def test_unknown_flag_names_the_command_and_the_nearest_flag(capsys, argv, flag, near):
    err = _error(capsys, argv)
    command = "regenopt" if argv[0].startswith("-") else f"regenopt {argv[0]}"
    assert err == f"{command}: error: unrecognized argument {flag}; did you mean {near}?"


def test_unknown_flag_of_a_study(capsys):
    err = _error(capsys, ["reproduce", "zuo2013", "--no-figurse"])
    assert err.startswith("regenopt reproduce zuo2013: error: unrecognized argument "
                          "--no-figurse")


def test_nothing_near_points_to_help(capsys):
    err = _error(capsys, ["evaluate", "--road", "C", "--speed", "20", "--zzzzzz"])
    assert err == ("regenopt evaluate: error: unrecognized argument --zzzzzz; see "
                   "regenopt evaluate --help")


def test_in_a_subprocess_before_a_missing_required_option():
    """The typo is reported even though the speed it was meant to give is then missing."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "regenopt", "evaluate", "--road", "C",
                           "--speed-mhp", "60"], capture_output=True, text=True, env=env,
                          timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == ("regenopt evaluate: error: unrecognized argument --speed-mhp; "
                           "did you mean --speed-mph?\n")
