"""Issue 14, item 8: the README's synopses list exactly the flags of the parsers.

A synopsis is a line of a fenced block of README.md that starts with ``regenopt <command>``
(not ``$ regenopt``, which are example runs) and its continuation lines; every ``--flag`` of
the command's parser (hidden ones and ``--help`` aside) must appear in it and nothing else, and
``--flag a|b|c`` must list exactly the flag's choices.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from regenopt.cli import build_parser

README = Path(__file__).resolve().parents[1] / "README.md"
_FLAG = re.compile(r"(?<![\w-])--[a-z0-9][a-z0-9-]*")
_CHOICES = re.compile(r"(?<![\w-])(--[a-z0-9][a-z0-9-]*) ([a-z0-9][a-z0-9-]*(?:\|[a-z0-9][a-z0-9-]*)+)")


def _leaves(parser: argparse.ArgumentParser, words: tuple[str, ...] = ()):
    """(command words, parser) of every command that has no subcommands."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield words, parser
    for action in subs:
        for name, sub in action.choices.items():
            yield from _leaves(sub, (*words, name))


def _flags(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {s: a for a in parser._actions for s in a.option_strings
            if s.startswith("--") and s not in ("--help", "--version")
            and a.help != argparse.SUPPRESS}


def _synopses(text: str) -> dict[tuple[str, ...], str]:
    """Command words -> synopsis text, from the fenced blocks of ``text``."""
    parser = build_parser()
    out: dict[tuple[str, ...], str] = {}
    for block in re.findall(r"^```[a-z]*\n(.*?)^```", text, flags=re.S | re.M):
        current: tuple[str, ...] | None = None
        for line in block.splitlines():
            if line.startswith("regenopt "):
                words, node = [], parser
                for token in line.split()[1:]:
                    subs = [a for a in node._actions
                            if isinstance(a, argparse._SubParsersAction)]
                    if not subs or token not in subs[0].choices:
                        break
                    node = subs[0].choices[token]
                    words.append(token)
                current = tuple(words)
                assert current not in out, f"two synopses of regenopt {' '.join(current)}"
                out[current] = line
            elif current is not None and line.startswith(" "):
                out[current] += "\n" + line
            else:
                current = None
    return out


SYNOPSES = _synopses(README.read_text())
LEAVES = dict(_leaves(build_parser()))


def test_every_command_has_a_synopsis():
    assert set(SYNOPSES) == set(LEAVES)


@pytest.mark.parametrize("words", sorted(LEAVES), ids=" ".join)
def test_synopsis_lists_exactly_the_parsers_flags(words):
    flags = _flags(LEAVES[words])
    written = set(_FLAG.findall(SYNOPSES[words]))
    assert sorted(set(flags) - written) == [], "flags missing from the README"
    assert sorted(written - set(flags)) == [], "README flags the parser does not have"
    for flag, choices in _CHOICES.findall(SYNOPSES[words]):
        assert flags[flag].choices is not None, flag
        assert set(choices.split("|")) == {str(c) for c in flags[flag].choices}, flag


def test_the_check_can_fail():
    """A synopsis without a flag, or with an invented one, is caught."""
    text = ("```\nregenopt bound --points N\n               [--json] --bogus\n```\n")
    (words, synopsis), = _synopses(text).items()
    assert words == ("bound",)
    written = set(_FLAG.findall(synopsis))
    assert "--out" in set(_flags(LEAVES[words])) - written
    assert written - set(_flags(LEAVES[words])) == {"--bogus"}
