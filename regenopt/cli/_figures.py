"""The PNG figures and front.html of ``regenopt pareto`` drawn by forked processes.

One process is forked before the solve. On the second core, while the command solves, it
imports matplotlib (about 0.3 s), evaluates the reference design the figures mark
(:func:`regenopt.optimize._display.nominal_passive_reference` of the problem) and loads
plotly's HTML writer (a first ``plotly.io.to_html``: its modules and plotly.js), then waits
for the front. :meth:`FigureWorkers.start` sends it (with the folder and the figures and
``front.html`` split into groups of equal cost, :func:`regenopt.optimize._display.split_figures`);
with two groups the process forks a copy of itself (all that already loaded, the front in
memory) that draws the second group while it draws the first, and the command writes
front.csv and front.json meanwhile. :meth:`FigureWorkers.finish` waits and gives the paths
of the PNG figures in the order of :func:`regenopt.optimize.plots.save_front_figures` and
that of front.html (None without plotly). Each file is written by the same function as in
one process (``save_front_figures(..., only=group)``, ``save_front_html``), so the files are
the same.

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

__all__ = ["ENV", "HTML", "figure_workers", "FigureWorkers"]

#: The environment variable of the number of figure processes.
ENV = "REGENOPT_FIGURE_WORKERS"
#: The interactive front's file, drawn with the PNG figures (a name of their groups).
HTML = "front.html"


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


def _draw(front: Any, folder: str, reference: Any, names: list[str], blanks: Any = None
          ) -> list[str | None]:
    """The files of ``names`` (figure names and :data:`HTML`), in that order; None for
    front.html when plotly is not installed. ``blanks``: figures made in advance
    (:func:`regenopt.optimize.plots.prepare_front_figures`)."""
    from ..optimize.plots import save_front_figures

    pngs = [n for n in names if n != HTML]
    paths: list[str | None] = [str(p) for p in save_front_figures(
        front, folder, reference=reference, only=pngs, blanks=blanks)] if pngs else []
    if HTML in names:
        from ..optimize.interactive import plotly_available, save_front_html

        paths.append(str(save_front_html(front, Path(folder) / HTML, reference=reference))
                     if plotly_available() else None)
    return paths


class _Copy:
    """A forked copy of this (figure) process that draws ``names``. :meth:`wait` gives its
    paths (or raises what it raised), :meth:`kill` ends it; a SIGTERM to this process kills
    the copy first (the command terminates this process when it stops early), so nothing
    draws into the staging folder once this process is gone."""

    def __init__(self, front: Any, folder: str, reference: Any, names: list[str],
                 blanks: Any) -> None:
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
                    self._child(write, front, folder, reference, names, blanks)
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
    def _child(write: int, front: Any, folder: str, reference: Any, names: list[str],
               blanks: Any) -> None:
        import pickle

        status = 1
        try:
            try:
                outcome: tuple[str, Any] = ("ok", _draw(front, folder, reference, names,
                                                        blanks))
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


def _prepare(problem: Any) -> tuple[Any, Any]:
    """What the figure process does while the command solves: load matplotlib and the
    figure module, make the blank figures of the problem's front
    (:func:`regenopt.optimize.plots.prepare_front_figures`, about 0.17 s), load plotly's
    HTML writer (its first call loads its modules and plotly.js: about 0.1 s), and evaluate
    :func:`_reference` of ``problem``. Returns (reference, blanks); (None, None) for no
    problem."""
    import matplotlib.backends.backend_agg  # noqa: F401  (the PNG canvas, needed anyway)

    from ..optimize import plots
    from ..optimize.interactive import plotly_available

    blanks = None if problem is None else plots.prepare_front_figures(
        list(problem.objective_indices), list(problem.variable_names))
    if plotly_available():
        import plotly.io

        plotly.io.to_html({"data": [], "layout": {}}, validate=False, include_plotlyjs=True,
                          full_html=True)
    return _reference(problem), blanks


def _reference(problem: Any) -> Any:
    """The design the figures mark: the nominal passive car of ``problem``; None for a
    robust problem (its objectives are statistics over scenarios, which the nominal car
    does not have)."""
    from ..optimize._display import nominal_passive_reference

    return None if problem is None or problem.uncertain else nominal_passive_reference(problem)


def _serve(jobs: Any, problem: Any) -> list[str | None]:
    """Body of the figure process: :func:`_prepare`, wait for (front, folder, groups of
    figure names), draw the first group (a forked copy the second, if any); nothing when the
    command sends no front. An error of :func:`_prepare` is raised once the front came (the
    command is then sending, not solving). A Ctrl-C is the command's to handle (this process
    gets it too, as one of the terminal's foreground group): ignored here, the command
    terminates this process when it stops."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        (reference, blanks), failed = _prepare(problem), None
    except Exception as exc:
        reference, blanks, failed = None, None, exc
    try:
        front, folder, groups = jobs.recv()
    except EOFError:
        return []
    if failed is not None:
        raise failed
    copies = [_Copy(front, folder, reference, group, blanks) for group in groups[1:]]
    try:
        paths = _draw(front, folder, reference, groups[0], blanks)
        for copy in copies:
            paths += copy.wait()
    finally:
        for copy in copies:           # after an error here: no copy left drawing
            copy.kill()
    return paths


class FigureWorkers:
    """Context manager: with ``n`` >= 1, the forked figure process from ``__enter__`` on,
    preparing for ``problem`` (None: no blank figures, no reference design marked) and then
    drawing in ``n`` processes (see the module notes);
    leaving the block terminates it if still running. ``n`` = 0: no process, the files are
    written in this process by :meth:`finish`."""

    def __init__(self, n: int, problem: Any = None) -> None:
        self.n = n
        self._problem = problem
        self._stack = ExitStack()
        self._send: Any = None
        self._call: ForkedCall | None = None
        self._names: list[str] = []
        self._front: tuple[Any, str] | None = None

    def __enter__(self) -> "FigureWorkers":
        if self.n:
            import multiprocessing

            receive, send = multiprocessing.get_context("fork").Pipe(duplex=False)
            with ExitStack() as stack:
                stack.callback(send.close)
                self._call = stack.enter_context(ForkedCall(functools.partial(
                    _serve, receive, self._problem)))
                receive.close()        # the child has its copy
                self._send = send
                self._stack = stack.pop_all()
        return self

    def start(self, front: Any, folder: str | Path) -> None:
        """Send the front: its figures and front.html are drawn into ``folder`` (with
        ``n`` = 0: kept for :meth:`finish`)."""
        self._names = front_figure_names(front)
        if not self.n:
            self._front = (front, str(folder))
            return
        try:
            self._send.send((front, str(folder), split_figures([*self._names, HTML], self.n)))
        except OSError as exc:        # BrokenPipeError: the process is gone
            raise RegenoptError(f"the figure process ended before the front was sent "
                                f"({type(exc).__name__}); ${ENV}=0 draws them in this "
                                f"process") from None

    def finish(self) -> tuple[list[Path], Path | None]:
        """Wait for the drawing (``n`` = 0: draw here); the paths of the PNG figures in the
        order of :func:`regenopt.optimize.plots.save_front_figures`, and that of front.html
        (None: plotly is not installed).

        Raises
        ------
        RegenoptError
            In one line, when drawing a figure failed (the error named) or a process ended
            without its figures.
        """
        if self._call is None:
            if self._front is None:
                return [], None
            front, folder = self._front
            drawn = _draw(front, folder, _reference(self._problem), [*self._names, HTML])
        else:
            drawn = self._result(self._call)
        html = next((Path(p) for p in drawn if p is not None and Path(p).name == HTML), None)
        order = {name: k for k, name in enumerate(self._names)}
        return sorted((Path(p) for p in drawn if p is not None and Path(p).name != HTML),
                      key=lambda p: order[p.stem]), html

    @staticmethod
    def _result(call: ForkedCall) -> list[str | None]:
        """What the figure process ``call`` returned (:meth:`finish`)."""
        try:
            drawn, _ = call.result()
        except SolverError as exc:   # what ForkedCall raises for a child gone silently
            raise RegenoptError(f"the figure process ended without its figures "
                                f"({exc.status}); ${ENV}=0 draws them in this "
                                f"process") from None
        except Exception as exc:
            raise RegenoptError(f"drawing the figures failed: {type(exc).__name__}: "
                                f"{' '.join(str(exc).split())}") from None
        return drawn

    def __exit__(self, *exc: Any) -> None:
        self._stack.close()
