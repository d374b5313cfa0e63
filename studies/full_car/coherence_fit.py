"""The rational isotropic coherence: recompute x_c and its fit error, and draw the fit.

``python -m studies.full_car.coherence_fit [--out DIR]`` prints the minimax x_c of
ρ(x) = 1/(1 + (x/x_c)²) against the published coherence γ(x) = x K1(x) of two parallel tracks
of an isotropic road (Dodds & Robson 1973; :func:`regenopt.tracks.isotropic_coherence`) over
x = 2π n B in [1e-3, 1e2], its largest error and where the error peaks, and the same for the
rounded constants of :mod:`regenopt.tracks` (``ISOTROPIC_XC``, ``ISOTROPIC_FIT_ERROR``), which
must be these numbers to their printed digits (``tests/test_study_full_car.py``). With
``--out DIR`` it writes ``DIR/coherence_fit.png`` (docs/figures/full_car/ holds the copy the
docs show).

The minimax is found on a logarithmic grid of 20 001 points (ratio 1.00058 between
neighbours, so a peak of |ρ - γ| is resolved to about 1e-7 of its value) by bounded scalar
minimisation of the largest error over x_c in [0.5, 3]; the optimum equioscillates: the error
reaches its maximum with opposite signs at two x.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import scipy.optimize
from matplotlib.figure import Figure

from regenopt.io import save_figure
from regenopt.tracks import ISOTROPIC_FIT_ERROR, ISOTROPIC_XC, isotropic_coherence

__all__ = ["CoherenceFit", "fit", "fit_error", "figure", "main", "X_RANGE"]

#: The range of x = 2π n B [-] the fit is made over.
X_RANGE = (1e-3, 1e2)
_GRID = np.logspace(np.log10(X_RANGE[0]), np.log10(X_RANGE[1]), 20001)


@dataclass(frozen=True)
class CoherenceFit:
    """A rational coherence 1/(1 + (x/x_c)²) and its error against x K1(x).

    Attributes
    ----------
    x_c : float
        The corner of the rational coherence [-].
    max_error : float
        max over the grid of |ρ(x) - x K1(x)| [-].
    peaks : tuple of (float, float)
        (x, ρ(x) - x K1(x)) at the local maxima of |ρ - γ|, in increasing x.
    """

    x_c: float
    max_error: float
    peaks: tuple[tuple[float, float], ...]


def fit_error(x_c: float, x: np.ndarray = _GRID) -> np.ndarray:
    """ρ(x) - x K1(x) for the rational coherence with corner ``x_c`` [-]."""
    return 1.0 / (1.0 + (x / x_c) ** 2) - isotropic_coherence(x)


def _evaluate(x_c: float) -> CoherenceFit:
    err = fit_error(x_c)
    mag = np.abs(err)
    inner = np.flatnonzero((mag[1:-1] > mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
    return CoherenceFit(x_c=float(x_c), max_error=float(mag.max()),
                        peaks=tuple((float(_GRID[i]), float(err[i])) for i in inner))


def fit() -> CoherenceFit:
    """The minimax x_c over :data:`X_RANGE`."""
    res = scipy.optimize.minimize_scalar(lambda xc: float(np.max(np.abs(fit_error(xc)))),
                                         bounds=(0.5, 3.0), method="bounded",
                                         options={"xatol": 1e-10})
    if not res.success:
        raise RuntimeError(f"minimax fit of x_c did not converge: {res.message}")
    return _evaluate(float(res.x))


def figure(result: CoherenceFit) -> Figure:
    """x K1(x), the rational model and their difference against x = 2π n B (log axis)."""
    fig = Figure(figsize=(7.0, 5.0))
    top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    x = _GRID
    top.semilogx(x, isotropic_coherence(x), "k-", lw=2,
                 label="x K1(x): isotropic road (Dodds & Robson 1973)")
    top.semilogx(x, 1.0 / (1.0 + (x / result.x_c) ** 2), "C1--", lw=1.5,
                 label=f"1/(1 + (x/x_c)²), x_c = {result.x_c:.4f}")
    top.set_ylabel("coherence of the left and right tracks [-]")
    top.legend(loc="lower left")
    top.grid(True, which="both", alpha=0.3)
    bottom.semilogx(x, fit_error(result.x_c), "C1-")
    for sign in (1, -1):
        bottom.axhline(sign * result.max_error, color="0.5", lw=0.8, ls=":")
    bottom.set_ylabel("model - x K1(x) [-]")
    bottom.set_xlabel("x = 2π n B (n wavenumber [cycles/m], B track width [m])")
    bottom.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"Rational isotropic coherence: minimax error {result.max_error:.4f}")
    return fig


def report(result: CoherenceFit) -> list[str]:
    """The printed lines of the fit and of the library's rounded constants."""
    used = _evaluate(ISOTROPIC_XC)
    peaks = ", ".join(f"x = {x:.3f}: {e:+.5f}" for x, e in result.peaks)
    return [
        f"minimax over x in [{X_RANGE[0]:g}, {X_RANGE[1]:g}] (20001 log points): "
        f"x_c = {result.x_c:.6f}, max |rho - x K1(x)| = {result.max_error:.6f}",
        f"  local maxima of |rho - x K1(x)|: {peaks}",
        f"  printed digits: x_c = {result.x_c:.4f}, max error = {result.max_error:.3f}",
        f"regenopt.tracks: ISOTROPIC_XC = {ISOTROPIC_XC}, ISOTROPIC_FIT_ERROR = "
        f"{ISOTROPIC_FIT_ERROR}; the error with x_c = {ISOTROPIC_XC} is {used.max_error:.6f}",
        f"x_c = 1 (the cross level's variance of x K1(x), docs/theory.md §11) would have the "
        f"error {_evaluate(1.0).max_error:.6f}",
    ]


def main(argv: Sequence[str] | None = None) -> int:
    """Print the minimax fit of the isotropic coherence; with --out, write its figure."""
    parser = argparse.ArgumentParser(prog="python -m studies.full_car.coherence_fit",
                                     description=main.__doc__)
    parser.add_argument("--out", type=Path, default=None,
                        help="directory for coherence_fit.png (default: no figure)")
    args = parser.parse_args(argv)
    result = fit()
    for line in report(result):
        print(line)
    if args.out is not None:
        path = args.out / "coherence_fit.png"
        save_figure(figure(result), path, dpi=110)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
