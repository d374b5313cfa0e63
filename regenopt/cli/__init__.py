"""The ``regenopt`` command line. No physics here: every command calls the library.

Each subcommand lives in its own module of this package with two functions,
``register(subparsers)`` and ``run(args) -> int``; :data:`COMMANDS` lists them.
Errors in the input print one line on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import signal
import sys
import threading
from typing import Any, Iterator, Sequence

from ..argtypes import OneLineParser
from ..errors import RegenoptError, caused_by_interrupt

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


#: Whether a Ctrl-C (SIGINT) reached this process during :func:`main`.
_sigint_seen = False


class _WithoutCasadiInterruptLine:
    """``sys.stderr`` once a Ctrl-C came: CasADi's own line on the KeyboardInterrupt it
    caught inside IPOPT's callbacks (``CasADi - <time> WARNING("KeyboardInterruptException")
    [.../ipopt_nlp.cpp:132]``, written through Python's ``sys.stderr`` in pieces) is left
    out, so that the command's last line, ``regenopt <command>: interrupted``, is the only
    one about it; everything else is written through unchanged (a line that starts with
    ``CasADi`` when it is complete)."""

    MARK = 'WARNING("KeyboardInterruptException")'

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self._line: str | None = None     # a CasADi line being written, until its newline

    def write(self, text: str) -> int:
        if self._line is None and not text.startswith("CasADi"):
            return self.stream.write(text)
        line, newline, rest = ((self._line or "") + text).partition("\n")
        self._line = None if newline else line
        if newline:
            if self.MARK not in line:
                self.stream.write(line + newline)
            if rest:
                self.write(rest)
        return len(text)

    def close_line(self) -> None:
        """Write an unfinished line (the block ends)."""
        if self._line:
            self.stream.write(self._line)
        self._line = None

    def flush(self) -> None:
        self.stream.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)


def _on_sigint(signum: int, frame: Any) -> None:
    global _sigint_seen
    _sigint_seen = True
    if not isinstance(sys.stderr, _WithoutCasadiInterruptLine):
        sys.stderr = _WithoutCasadiInterruptLine(sys.stderr)
    raise KeyboardInterrupt


def raise_if_interrupted() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C reached this process while :func:`main` runs,
    also one that compiled code swallowed: CasADi turns a KeyboardInterrupt raised in its
    calls into a failed evaluation, which IPOPT survives (it shortens the step and goes on).
    :class:`regenopt.cli._common.Progress` calls it at every step of a long command."""
    if _sigint_seen:
        raise KeyboardInterrupt


@contextlib.contextmanager
def _sigint_recorded() -> Iterator[None]:
    """:func:`_on_sigint` as the SIGINT handler while the block runs, where Python's own
    handler is installed (not where SIGINT is ignored, e.g. a background job) and only in the
    main thread; the previous handler afterwards (``main`` is also called in-process), and
    ``sys.stderr`` as it was (the handler filters it, :class:`_WithoutCasadiInterruptLine`)."""
    global _sigint_seen
    _sigint_seen = False
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        if isinstance(sys.stderr, _WithoutCasadiInterruptLine):   # as it was before
            sys.stderr.close_line()
            sys.stderr = sys.stderr.stream


#: BLAS threads of a command's process where the environment does not set them. The models
#: are small (at most 58 states): a second OpenBLAS thread (numpy's, and CasADi's own under
#: MUMPS) gains nothing there and spins against the figure processes and the second
#: continuation path. Measured on `regenopt pareto --preset zuo2013-regen --points 100 --out`
#: (6 alternating runs, 2 cores, load 0.8-1.2): 1.58 s median wall, 2.62 s CPU against 1.98 s
#: and 3.32 s, front.csv byte for byte the same (docs/benchmarks.md).
BLAS_THREADS = "1"


def _process_blas_threads() -> None:
    """``OPENBLAS_NUM_THREADS`` := :data:`BLAS_THREADS` unless set, when this process is the
    command (no numpy or CasADi loaded yet, so it takes effect); ``main`` called inside a
    program that has loaded them (a test, a notebook) leaves the environment alone. (The
    library's own ``regenopt.lyapunov._one_blas_thread`` limits numpy's BLAS around some
    calls through threadpoolctl, which does not see CasADi's bundled OpenBLAS.)"""
    if not any(m in sys.modules for m in ("numpy", "casadi", "scipy")):
        os.environ.setdefault("OPENBLAS_NUM_THREADS", BLAS_THREADS)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``regenopt`` with ``argv`` (default: ``sys.argv[1:]``); return the exit status."""
    _process_blas_threads()
    with _sigint_recorded():
        return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        parser = build_parser(argv)   # only the named command's module is imported
        args = parser.parse_args(argv)
        from ._common import result_output
    except (KeyboardInterrupt, ImportError, SystemError, RuntimeError) as exc:
        if not caused_by_interrupt(exc):   # Ctrl-C while the commands are imported
            raise
        print("regenopt: interrupted", file=sys.stderr)
        return 130

    try:
        with result_output(args):  # --out written as a unit (regenopt.io.result_set)
            status = int(args.run(args) or 0)
            raise_if_interrupted()    # a Ctrl-C that compiled code swallowed: no --out
            return status
    except RegenoptError as exc:
        print(f"regenopt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`, which closed early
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
    except (KeyboardInterrupt, ImportError, SystemError, RuntimeError) as exc:
        # Ctrl-C, also one that compiled code turned into another error: the old --out is
        # intact, the new files are removed
        if not caused_by_interrupt(exc):
            raise
        print(f"regenopt {args.command}: interrupted", file=sys.stderr)
        return 130

