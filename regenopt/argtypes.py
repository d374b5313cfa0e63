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
import difflib
import math
import re
import sys
from typing import Any, Callable, Sequence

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


def integer(minimum: int, maximum: int | None = None, why: str = "") -> Callable[[str], int]:
    """An argparse ``type`` for an integer >= ``minimum`` (and <= ``maximum``, if given).

    ``why`` (the reason for the maximum) is added to the message of a value above it.

    Examples
    --------
    >>> integer(2, 10, "ten is plenty")("11")
    Traceback (most recent call last):
    argparse.ArgumentTypeError: must be an integer <= 10 (ten is plenty); got '11'
    """
    rule = f"an integer >= {minimum}" + (f" and <= {maximum}" if maximum is not None else "")

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {rule}; got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}; got {text!r}")
        if maximum is not None and value > maximum:
            reason = f" ({why})" if why else ""
            raise argparse.ArgumentTypeError(
                f"must be an integer <= {maximum}{reason}; got {text!r}")
        return value

    parse.__name__ = rule
    return parse


#: A negative number as text: -1, -1.5, -.5, -1e-4, -2.5E+3, -inf, -nan.
_NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)$",
                              re.IGNORECASE)


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr, ``PROG: error: ...``, exit 2.

    Abbreviated flags are refused (``allow_abbrev=False`` unless given: ``--damp`` is not
    ``--damping``), and an unknown flag names the (sub)command and the nearest known flag::

        regenopt evaluate: error: unrecognized argument --speed-mhp; did you mean --speed-mph?

    Subparsers made with ``add_subparsers(parser_class=OneLineParser)`` behave the same.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        # a negative number in any notation is an option's value, not a flag, so that
        # `--gd -1e-4` reaches the option's type ("must be > 0") instead of argparse's
        # "expected one argument" (argparse's own pattern knows only -1 and -1.5)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")

    def _subcommands(self) -> list[argparse._SubParsersAction]:
        return [a for a in self._actions if isinstance(a, argparse._SubParsersAction)]

    def _check_flags(self, args: Sequence[str]) -> None:
        """Refuse the first unknown ``--flag`` of ``args`` (the part before a subcommand, for
        a parser that has subcommands) with the nearest known flags."""
        has_sub = bool(self._subcommands())
        for token in args:
            if token == "--" or (has_sub and not token.startswith("-")):
                return
            if not token.startswith("--"):
                continue
            flag = token.split("=", 1)[0]
            if flag in self._option_string_actions:
                continue
            known = [f for f in self._option_string_actions if f.startswith("--")]
            near = difflib.get_close_matches(flag, known, n=1, cutoff=0.6)
            hint = f"; did you mean {near[0]}?" if near else (
                f"; see {self.prog} --help")
            self.error(f"unrecognized argument {flag}{hint}")

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None
                         ) -> tuple[argparse.Namespace, list[str]]:
        arg_list = sys.argv[1:] if args is None else list(args)
        self._check_flags(arg_list)
        return super().parse_known_args(arg_list, namespace)

    def parse_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                   namespace: argparse.Namespace | None = None) -> argparse.Namespace:
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            # name the deepest subcommand chosen (``regenopt evaluate``), not the top parser
            parser: OneLineParser = self
            while True:
                subs = parser._subcommands()
                chosen = [a.choices.get(getattr(ns, a.dest, None) or "") for a in subs]
                chosen = [c for c in chosen if isinstance(c, OneLineParser)]
                if not chosen:
                    break
                parser = chosen[0]
            parser.error(f"unrecognized arguments: {' '.join(extras)}")
        return ns
