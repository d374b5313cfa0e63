"""One function call in a forked process, its result sent back through a pipe.

Used by :func:`regenopt.optimize.solve_front` (``workers=2``) to solve the second half of a
front's continuation path while the calling process solves the first. ``fork`` copies the
built NLP, the anchors and the scaling into the child, so nothing but the result is
transferred (pickled, once, at the end). POSIX only: :data:`AVAILABLE` is False where the
platform has no ``fork``.
"""

from __future__ import annotations

import os
import time
import warnings
from typing import Any, Callable

from ..errors import SolverError

__all__ = ["AVAILABLE", "ForkedCall"]

#: Whether this platform can fork (POSIX).
AVAILABLE = hasattr(os, "fork")


def _child(fn: Callable[[], Any], conn: Any) -> None:
    """Body of the forked process: call ``fn`` and send ("ok", value, start, end, cpu) or
    ("error", exception, start, end, cpu)."""
    start = time.perf_counter()
    cpu = time.process_time()
    try:
        payload: tuple[Any, ...] = ("ok", fn())
    except BaseException as exc:  # sent back and raised again in the parent
        payload = ("error", exc)
    conn.send((*payload, start, time.perf_counter(), time.process_time() - cpu))
    conn.close()


class ForkedCall:
    """Context manager: ``fn()`` runs in a forked child from ``__enter__`` on;
    :meth:`result` waits for its value. Leaving the block before the result (an exception,
    Ctrl-C) terminates the child.

    Timing of the last :meth:`result` (``time.perf_counter`` is the system's monotonic clock,
    the same in both processes): ``fork_seconds`` from the fork call to the child's start,
    ``child_seconds`` the call itself in the child (``child_cpu_seconds`` its CPU time),
    ``transfer_seconds`` from the end of the
    call (or from the moment the parent asked, if later) to the value being unpickled here,
    ``wait_seconds`` the time the parent waited in :meth:`result`.
    """

    def __init__(self, fn: Callable[[], Any]) -> None:
        if not AVAILABLE:
            raise OSError("fork() is not available on this platform")
        self._fn = fn
        self._process: Any = None
        self._conn: Any = None
        self._forked_at = 0.0

    def __enter__(self) -> "ForkedCall":
        import multiprocessing
        import sys

        # the child would flush a copy of anything still buffered here (printed twice)
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
        ctx = multiprocessing.get_context("fork")
        receive, send = ctx.Pipe(duplex=False)
        self._forked_at = time.perf_counter()
        self._process = ctx.Process(target=_child, args=(self._fn, send), daemon=True)
        with warnings.catch_warnings():
            # Python >= 3.12 warns on fork() in a process with other threads; here those are
            # BLAS thread pools, idle between calls and rebuilt by OpenBLAS in the child
            # (its pthread_atfork handlers)
            warnings.filterwarnings("ignore", message=r".*multi-threaded.*fork",
                                    category=DeprecationWarning)
            self._process.start()
        send.close()
        self._conn = receive
        return self

    def result(self) -> tuple[Any, dict[str, float]]:
        """The child's return value and the timing (see the class notes).

        Raises
        ------
        SolverError
            If the child ended without sending a result (killed, out of memory).
        BaseException
            Whatever the call raised in the child, raised again here.
        """
        asked = time.perf_counter()
        try:
            message = self._conn.recv()
        except EOFError:
            self._process.join()
            raise SolverError("ipopt", f"worker exit code {self._process.exitcode}",
                              "the process solving the second half of the front ended "
                              "without a result; rerun with workers=1") from None
        received = time.perf_counter()
        self._process.join()
        kind, value, start, end, cpu = message
        if kind == "error":
            raise value
        return value, {
            "fork_seconds": start - self._forked_at,
            "child_seconds": end - start,
            "child_cpu_seconds": cpu,
            "transfer_seconds": received - max(end, asked),
            "wait_seconds": received - asked,
        }

    def __exit__(self, *exc: Any) -> None:
        if self._process is not None and self._process.is_alive():
            self._process.terminate()
            self._process.join()
        if self._conn is not None:
            self._conn.close()
