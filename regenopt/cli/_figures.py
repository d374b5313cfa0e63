"""The PNG figures of ``regenopt pareto`` drawn by forked processes.

The processes are forked before the solve: each imports matplotlib (about 0.3 s) on the
second core while the command solves, then waits for the front. :meth:`FigureWorkers.start`
sends it (with the folder and the reference design) and each process draws its group of
figures (:func:`regenopt.optimize.plots.split_figures`: equal drawing cost) into the folder
while the command writes the rest (front.csv, front.json, front.html);
:meth:`FigureWorkers.finish` waits for them and gives the paths in the order of
:func:`regenopt.optimize.plots.save_front_figures`. Each figure is drawn by the same function
as in one process (``save_front_figures(..., only=group)``), so the files are the same.

The folder is the command's staging folder (:func:`regenopt.io.result_set`): it becomes
``--out`` only after :meth:`FigureWorkers.finish` returned; leaving the ``with`` block before
(an error, Ctrl-C) terminates the processes, and the staging folder is removed.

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


def _serve(jobs: Any) -> list[str]:
    """Body of a figure process: import matplotlib, wait for (front, folder, reference,
    names) and draw those figures; nothing when the command sends no front."""
    import matplotlib.backends.backend_agg  # noqa: F401  (the PNG canvas, needed anyway)

    from ..optimize.plots import save_front_figures   # while the command solves

    try:
        front, folder, reference, names = jobs.recv()
    except EOFError:
        return []
    return [str(p) for p in save_front_figures(front, folder, reference=reference, only=names)]


class FigureWorkers:
    """Context manager: ``n`` forked figure processes from ``__enter__`` on (see the module
    notes); leaving the block terminates any still running."""

    def __init__(self, n: int) -> None:
        self.n = n
        self._stack = ExitStack()
        self._workers: list[tuple[Any, ForkedCall]] = []
        self._names: list[str] = []

    def __enter__(self) -> "FigureWorkers":
        import multiprocessing

        ctx = multiprocessing.get_context("fork")
        with ExitStack() as stack:
            for _ in range(self.n):
                receive, send = ctx.Pipe(duplex=False)
                stack.callback(send.close)
                call = stack.enter_context(ForkedCall(functools.partial(_serve, receive)))
                receive.close()        # the child has its copy
                self._workers.append((send, call))
            self._stack = stack.pop_all()
        return self

    def start(self, front: Any, folder: str | Path, reference: Any) -> None:
        """Send the front: each process draws its group of the figures into ``folder``."""
        self._names = front_figure_names(front)
        for (send, _), group in zip(self._workers, split_figures(self._names, self.n)):
            send.send((front, str(folder), reference, group))

    def finish(self) -> list[Path]:
        """Wait for the processes; the paths of the figures in the order of
        :func:`regenopt.optimize.plots.save_front_figures`.

        Raises
        ------
        RegenoptError
            In one line, when drawing a figure failed in a process (the error named) or a
            process ended without a result.
        """
        paths: list[Path] = []
        for _, call in self._workers:
            try:
                drawn, _ = call.result()
            except SolverError as exc:   # what ForkedCall raises for a child gone silently
                raise RegenoptError(f"a figure process ended without its figures "
                                    f"({exc.status}); ${ENV}=0 draws them in this "
                                    f"process") from None
            except Exception as exc:
                raise RegenoptError(f"drawing the figures failed: {type(exc).__name__}: "
                                    f"{' '.join(str(exc).split())}") from None
            paths += [Path(p) for p in drawn]
        order = {name: k for k, name in enumerate(self._names)}
        return sorted(paths, key=lambda p: order[p.stem])

    def __exit__(self, *exc: Any) -> None:
        self._stack.close()
