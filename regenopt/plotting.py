"""Figure helpers shared by studies and commands (matplotlib, Agg-safe, no ``plt.show()``).

Use :func:`new_figure` for a consistent style, :func:`label_axis` for "quantity [unit]" labels,
:func:`add_mph_axis` for a secondary speed axis, and :func:`regenopt.io.save_figure` to write.

Examples
--------
>>> fig, ax = new_figure()
>>> label_axis(ax, x=("speed", "m/s"), y=("RMS stroke", "mm"))
>>> ax.get_xlabel()
'speed [m/s]'
>>> import matplotlib.pyplot as plt; plt.close(fig)
"""

from __future__ import annotations

from typing import Any

import matplotlib

if matplotlib.get_backend().lower() not in {"agg", "pdf", "svg", "ps", "cairo"}:
    try:  # library code never needs a screen
        import matplotlib.pyplot as _plt

        if not _plt.get_fignums():
            matplotlib.use("Agg")
    except Exception:  # pragma: no cover - depends on the environment
        pass

import matplotlib.pyplot as plt

from .units import MPH

__all__ = ["STYLE", "new_figure", "label_axis", "add_mph_axis", "LINESTYLES"]

#: rcParams applied to every regenopt figure.
STYLE: dict[str, Any] = {
    "figure.dpi": 110,
    "savefig.dpi": 150,
    "savefig.bbox": "tight",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "font.size": 10,
    "legend.frameon": False,
    "lines.linewidth": 1.6,
}

#: Line styles of the seed paper: dashed = good road, solid = average road.
LINESTYLES = {"good": "--", "average": "-"}


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = 5.5, height: float = 3.8,
               **kwargs: Any) -> tuple[Any, Any]:
    """A figure and axes in the regenopt style (size in inches per panel row/column)."""
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows),
                               constrained_layout=True, **kwargs)
    for a in (ax.flat if hasattr(ax, "flat") else [ax]):
        a.grid(True, alpha=0.3)
        a.spines["top"].set_visible(False)
        a.spines["right"].set_visible(False)
    return fig, ax


def label_axis(ax: Any, *, x: tuple[str, str] | None = None,
               y: tuple[str, str] | None = None) -> None:
    """Label axes as ``quantity [unit]``; unit ``"-"`` means dimensionless."""
    if x is not None:
        ax.set_xlabel(f"{x[0]} [{x[1]}]" if x[1] else x[0])
    if y is not None:
        ax.set_ylabel(f"{y[0]} [{y[1]}]" if y[1] else y[0])


def add_mph_axis(ax: Any, *, base: str = "m/s") -> Any:
    """Add a top axis in mph to an axis whose x is speed in ``base`` ("m/s" or "km/h")."""
    factor = MPH if base == "m/s" else MPH * 3.6
    secax = ax.secondary_xaxis("top", functions=(lambda v: v / factor, lambda v: v * factor))
    secax.set_xlabel("speed [mph]")
    return secax
