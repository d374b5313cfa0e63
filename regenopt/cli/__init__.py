"""The ``regenopt`` command line. No physics here: every command calls the library.

Each subcommand lives in its own module of this package with two functions,
``register(subparsers)`` and ``run(args) -> int``; :data:`COMMANDS` lists them.
Errors in the input print one line on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from ..argtypes import OneLineParser
from ..errors import RegenoptError

__all__ = ["main", "COMMANDS"]

#: Subcommand modules, in the order ``regenopt --help`` lists them.
COMMANDS: tuple[str, ...] = ("evaluate", "reproduce", "resistance", "simulate", "measure",
                             "pareto", "bound", "sweep")


#: One-line argparse errors (``regenopt: error: ...``, exit 2); defined in the library.
_OneLineParser = OneLineParser


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser with every subcommand registered, or only the one ``argv`` names.

    Each subcommand's module imports what its command needs (CasADi, cvxpy, matplotlib,
    scipy.signal ...): registering only the named command keeps ``regenopt evaluate`` from
    importing the others. Without a command name (``regenopt --help``, a misspelt command)
    all are registered, so the help and the suggestions list every command.
    """
    parser = _OneLineParser(
        prog="regenopt",
        description="Design regenerative (energy-harvesting) vehicle suspension dampers.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"regenopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_OneLineParser)
    sub.required = True
    first = next((a for a in argv if not a.startswith("-")), None) if argv else None
    for name in (first,) if first in COMMANDS else COMMANDS:
        module = importlib.import_module(f".{name}", __name__)
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``regenopt`` with ``argv`` (default: ``sys.argv[1:]``); return the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser(argv)   # only the named command's module is imported
        args = parser.parse_args(argv)
    except KeyboardInterrupt:  # Ctrl-C while the commands are imported
        print("regenopt: interrupted", file=sys.stderr)
        return 130
    from ._common import result_output

    try:
        with result_output(args):  # --out written as a unit (regenopt.io.result_set)
            return int(args.run(args) or 0)
    except RegenoptError as exc:
        print(f"regenopt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`, which closed early
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except UnicodeDecodeError as exc:
        print(f"regenopt {args.command}: error: an input file is not UTF-8 text ({exc.reason} "
              f"at byte {exc.start})", file=sys.stderr)
        return 2
    except OSError as exc:  # a path that cannot be read or written (--out, input files)
        where = f": {exc.filename!r}" if exc.filename else ""
        print(f"regenopt {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: the old --out is intact, the new files are removed
        print(f"regenopt {args.command}: interrupted", file=sys.stderr)
        return 130
