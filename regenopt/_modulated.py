"""The recursion of a sampled-data system whose dynamics a control law switches each step.

Kept in a module of its own so that numba's on-disk cache of the compiled function (keyed on
this file) survives edits of :mod:`regenopt.simulate`. With the [fast] extra (numba) the
function is compiled on first use; without it the same function runs in Python.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["modulated_recursion", "COMPILED"]


def _no_compiler(*args: Any, **kwargs: Any) -> Any:
    """Stand-in for :func:`numba.njit` without the [fast] extra: the function runs as is."""
    return lambda function: function


try:
    from numba import njit as _njit
    COMPILED = True
except ImportError:  # pragma: no cover - exercised where numba is not installed
    _njit = _no_compiler
    COMPILED = False


@_njit(cache=True)
def modulated_recursion(Phi: np.ndarray, G: np.ndarray, drive: np.ndarray, x0: np.ndarray,
                        request: np.ndarray, velocity: np.ndarray, c_min: float,
                        inv_step: float, top: int, states: np.ndarray,
                        levels: np.ndarray) -> np.ndarray:
    """x[k+1] = Φ_j x[k] + G_j e[k] with the level j = j(x[k]) chosen by a force law.

    Parameters
    ----------
    Phi, G : numpy.ndarray
        Transition and drive matrices of every level, (N, n, n) and (N, n, r).
    drive : numpy.ndarray
        e[k], (K, r).
    x0 : numpy.ndarray
        x[0], (n,).
    request, velocity : numpy.ndarray
        f = request · x is the force the law asks for on the body [N], v = velocity · x the
        suspension velocity [m/s], (n,) each.
    c_min, inv_step : float
        The damping of level j is c_min + j/inv_step [N s/m].
    top : int
        N - 1.
    states, levels : numpy.ndarray
        Filled with x[0..K-1], (K, n), and the level of every step, (K,).

    Returns
    -------
    numpy.ndarray
        x[K].

    Notes
    -----
    The damping c = -f/v realises the request if f v < 0; the level is the nearest to it,
    clipped to 0..top, and 0 (the least force) when f v >= 0.
    """
    n = x0.shape[0]
    r = drive.shape[1]
    x = x0.copy()
    nxt = np.empty(n)
    for k in range(drive.shape[0]):
        f = 0.0
        v = 0.0
        for i in range(n):
            states[k, i] = x[i]
            f += request[i] * x[i]
            v += velocity[i] * x[i]
        j = 0
        if top > 0 and f * v < 0.0:
            t = (-f / v - c_min) * inv_step
            if t >= top:
                j = top
            elif t > 0.0:
                j = int(t + 0.5)
        levels[k] = j
        for i in range(n):
            acc = 0.0
            for m in range(n):
                acc += Phi[j, i, m] * x[m]
            for m in range(r):
                acc += G[j, i, m] * drive[k, m]
            nxt[i] = acc
        for i in range(n):
            x[i] = nxt[i]
    return x
