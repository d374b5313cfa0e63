"""The PNG figures of ``regenopt pareto`` drawn by forked processes.

One process is forked before the solve: it imports matplotlib (about 0.3 s) on the second
core while the command solves, then waits for the front. :meth:`FigureWorkers.start` sends it
(with the folder, the reference design and the figures split into groups of equal drawing
cost, :func:`regenopt.optimize.plots.split_figures`); with two groups the process forks a
copy of itself (matplotlib already loaded, the front in memory) that draws the second group
while it draws the first, and the command writes the rest (front.csv, front.json, front.html)
meanwhile. :meth:`FigureWorkers.finish` waits and gives the paths in the order of
:func:`regenopt.optimize.plots.save_front_figures`. Each figure is drawn by the same function
as in one process (``save_front_figures(..., only=group)``), so the files are the same.

The folder is the command's staging folder (:func:`regenopt.io.result_set`): it becomes
``--out`` only after :meth:`FigureWorkers.finish` returned; leaving the ``with`` block before
(an error, Ctrl-C) terminates the process, which first kills its copy, and the staging folder
is removed.

``$REGENOPT_FIGURE_WORKERS`` sets how many processes draw: ``0`` draws the figures in the
command's own process after the solve (as without ``fork``, e.g. on Windows), ``1`` or ``2``
(default where ``fork`` exists).
"""

from __future__ import annotations

import functools
import os
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from ..errors import ParameterError, RegenoptError, SolverError
from ..optimize._display import front_figure_names, split_figures
from ..optimize._forked import AVAILABLE, ForkedCall

__all__ = ["ENV", "figure_workers", "FigureWorkers"]

#: The environment variable of the number of figure processes.
ENV = "REGENOPT_FIGURE_WORKERS"


def figure_workers() -> int:
    """The number of forked figure processes: ``$REGENOPT_FIGURE_WORKERS`` (0, 1 or 2;
    default 2), 0 where the platform cannot fork.

    Raises
    ------
    ParameterError
        For another value of the variable.
    """
    text = os.environ.get(ENV, "").strip()
    if text not in ("", "0", "1", "2"):
        raise ParameterError(f"${ENV} must be 0 (the figures drawn in this process), 1 or 2 "
                             f"(forked processes); got {text!r}")
    return (int(text) if text else 2) if AVAILABLE else 0


def _draw(front: Any, folder: str, reference: Any, names: list[str]) -> list[str]:
    from ..optimize.plots import save_front_figures

    return [str(p) for p in save_front_figures(front, folder, reference=reference, only=names)]


class _Copy:
    """A forked copy of this (figure) process that draws ``names``. :meth:`wait` gives its
    paths (or raises what it raised), :meth:`kill` ends it; a SIGTERM to this process kills
    the copy first (the command terminates this process when it stops early), so nothing
    draws into the staging folder once this process is gone."""

    def __init__(self, front: Any, folder: str, reference: Any, names: list[str]) -> None:
        import signal

        read, write = os.pipe()
        # held until each process is ready for them: a SIGTERM here before the handler
        # below would leave the copy drawing, a Ctrl-C in the copy before its ``try`` would
        # run this process's code in it
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT})
        try:
            pid = os.fork()
            if pid == 0:              # the copy: draw, send the outcome, never return
                try:
                    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
                    os.close(read)
                    self._child(write, front, folder, reference, names)
                finally:
                    os._exit(1)
            os.close(write)
            self.pid, self._read, self._reaped = pid, read, False

            def stop(signum: int, frame: Any) -> None:
                self.kill()
                os._exit(128 + signum)

            signal.signal(signal.SIGTERM, stop)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)

    @staticmethod
    def _child(write: int, front: Any, folder: str, reference: Any, names: list[str]) -> None:
        import pickle

        status = 1
        try:
            try:
                outcome: tuple[str, Any] = ("ok", _draw(front, folder, reference, names))
            except Exception as exc:
                outcome = ("error", exc)
            try:
                data = pickle.dumps(outcome)
            except Exception:         # an exception that does not pickle: its text
                data = pickle.dumps(("error", RuntimeError(f"{type(outcome[1]).__name__}: "
                                                           f"{outcome[1]}")))
            with os.fdopen(write, "wb") as out:
                out.write(data)
            status = 0
        finally:
            os._exit(status)

    def wait(self) -> list[str]:
        import pickle

        with os.fdopen(self._read, "rb") as got:
            data = got.read()
        os.waitpid(self.pid, 0)
        self._reaped = True
        if not data:
            raise RuntimeError("the second figure process ended without its figures")
        kind, value = pickle.loads(data)
        if kind == "error":
            raise value
        return value

    def kill(self) -> None:
        import signal

        if not self._reaped:
            self._reaped = True
            try:
                os.kill(self.pid, signal.SIGKILL)
                os.waitpid(self.pid, 0)
            except OSError:
                pass


def _serve(jobs: Any) -> list[str]:
    """Body of the figure process: import matplotlib, wait for (front, folder, reference,
    groups of figure names), draw the first group (a forked copy the second, if any); nothing
    when the command sends no front. A Ctrl-C is the command's to handle (this process gets
    it too, as one of the terminal's foreground group): ignored here, the command terminates
    this process when it stops."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import matplotlib.backends.backend_agg  # noqa: F401  (the PNG canvas, needed anyway)

    from ..optimize import plots  # noqa: F401  (while the command solves)

    try:
        front, folder, reference, groups = jobs.recv()
    except EOFError:
        return []
    copies = [_Copy(front, folder, reference, group) for group in groups[1:]]
    try:
        paths = _draw(front, folder, reference, groups[0])
        for copy in copies:
            paths += copy.wait()
    finally:
        for copy in copies:           # after an error here: no copy left drawing
            copy.kill()
    return paths


class FigureWorkers:
    """Context manager: with ``n`` >= 1, the forked figure process from ``__enter__`` on,
    drawing in ``n`` processes (see the module notes); leaving the block terminates it if
    still running. ``n`` = 0: nothing (the command draws the figures itself)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self._stack = ExitStack()
        self._send: Any = None
        self._call: ForkedCall | None = None
        self._names: list[str] = []

    def __enter__(self) -> "FigureWorkers":
        if self.n:
            import multiprocessing

            receive, send = multiprocessing.get_context("fork").Pipe(duplex=False)
            with ExitStack() as stack:
                stack.callback(send.close)
                self._call = stack.enter_context(ForkedCall(functools.partial(_serve,
                                                                              receive)))
                receive.close()        # the child has its copy
                self._send = send
                self._stack = stack.pop_all()
        return self

    def start(self, front: Any, folder: str | Path, reference: Any) -> None:
        """Send the front: its figures are drawn into ``folder``."""
        self._names = front_figure_names(front)
        try:
            self._send.send((front, str(folder), reference, split_figures(self._names,
                                                                          self.n)))
        except OSError as exc:        # BrokenPipeError: the process is gone
            raise RegenoptError(f"the figure process ended before the front was sent "
                                f"({type(exc).__name__}); ${ENV}=0 draws them in this "
                                f"process") from None

    def finish(self) -> list[Path]:
        """Wait for the drawing; the paths of the figures in the order of
        :func:`regenopt.optimize.plots.save_front_figures`.

        Raises
        ------
        RegenoptError
            In one line, when drawing a figure failed (the error named) or a process ended
            without its figures.
        """
        if self._call is None:
            return []
        try:
            drawn, _ = self._call.result()
        except SolverError as exc:   # what ForkedCall raises for a child gone silently
            raise RegenoptError(f"the figure process ended without its figures "
                                f"({exc.status}); ${ENV}=0 draws them in this "
                                f"process") from None
        except Exception as exc:
            raise RegenoptError(f"drawing the figures failed: {type(exc).__name__}: "
                                f"{' '.join(str(exc).split())}") from None
        order = {name: k for k, name in enumerate(self._names)}
        return sorted((Path(p) for p in drawn), key=lambda p: order[p.stem])

    def __exit__(self, *exc: Any) -> None:
        self._stack.close()
