"""Exceptions raised by regenopt.

Every error the library raises on purpose derives from :class:`RegenoptError`, so a caller
(or the command line) can tell a bad input or a failed solve from a bug.
"""

from __future__ import annotations

__all__ = ["RegenoptError", "ParameterError", "ModelError", "SolverError",
           "caused_by_interrupt"]


class RegenoptError(Exception):
    """Base class of every error raised on purpose by regenopt."""


class ParameterError(RegenoptError, ValueError):
    """An input value is out of its allowed range or of the wrong kind.

    The message names the parameter, the value given and what is allowed.
    """


class ModelError(RegenoptError, ValueError):
    """A model cannot be assembled or is ill-posed (e.g. unstable)."""


class SolverError(RegenoptError, RuntimeError):
    """A numerical solver did not succeed.

    Parameters
    ----------
    solver : str
        Name of the solver (``"ipopt"``, ``"clarabel"`` ...).
    status : str
        The status the solver returned.
    hint : str, optional
        What the user can try next.
    """

    def __init__(self, solver: str, status: str, hint: str = "") -> None:
        self.solver = solver
        self.status = status
        self.hint = hint
        msg = f"{solver} failed with status {status!r}"
        if hint:
            msg += f"; {hint}"
        super().__init__(msg)


def caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is a Ctrl-C, also one that compiled code caught and turned into
    another error: numpy's import into an ImportError caused by the KeyboardInterrupt, an
    extension that returns with the interrupt pending into a SystemError caused by it,
    CasADi into a RuntimeError whose message ends in "KeyboardInterrupt"."""
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt) or (
                isinstance(cause, RuntimeError)
                and str(cause).rstrip().endswith("KeyboardInterrupt")):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False
