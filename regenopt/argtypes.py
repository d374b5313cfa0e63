"""argparse ``type`` callables shared by the CLI and the studies' own entry points.

Library code (a study's ``add_arguments``) may declare command-line options, but it must not
import :mod:`regenopt.cli`; the parsers of option values live here instead, and the CLI
re-exports them.

Examples
--------
>>> integer(2)("5")
5
>>> number("Ohm", "positive")("3.5")
3.5
>>> OneLineParser(prog="demo").prog
'demo'
"""

from __future__ import annotations

import argparse
import math
from typing import Callable

__all__ = ["number", "integer", "OneLineParser"]


def number(unit: str, rule: str = "any") -> Callable[[str], float]:
    """An argparse ``type`` for a finite float [``unit``] with a rule.

    Parameters
    ----------
    unit : str
        Unit named in the error message.
    rule : {"any", "positive", "nonnegative"}
    """
    if rule not in ("any", "positive", "nonnegative"):
        raise ValueError(f"rule must be 'any', 'positive' or 'nonnegative'; got {rule!r}")

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number [{unit}]; got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite [{unit}]; got {text!r}")
        if rule == "positive" and not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0 [{unit}]; got {text!r}")
        if rule == "nonnegative" and not value >= 0:
            raise argparse.ArgumentTypeError(f"must be >= 0 [{unit}]; got {text!r}")
        return value

    parse.__name__ = f"number [{unit}]"
    return parse


def integer(minimum: int) -> Callable[[str], int]:
    """An argparse ``type`` for an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be an integer >= {minimum}; got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}; got {text!r}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr, ``PROG: error: ...``, exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")
