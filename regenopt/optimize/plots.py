"""Figures of a Pareto front: 2-D fronts, a 3-D front, design variables and trade-off rates.

Every function takes a :class:`~regenopt.optimize.front.Front` (its feasible points only —
failed subproblems are never drawn) and returns ``(fig, ax)``; write with
:func:`regenopt.io.save_figure`.

Examples
--------
>>> from regenopt.optimize import get_problem, solve_front
>>> from regenopt.optimize.plots import plot_front_2d
>>> front = solve_front(get_problem("zuo2013-regen"), points=6).nondominated()
>>> fig, ax = plot_front_2d(front, "comfort_weighted_rms_m_s2", "power_electrical_W")
>>> ax.get_xlabel()
'ride comfort: Wk-weighted RMS body acceleration [m/s^2]'
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..h2 import INDEX_UNITS
from ..indices import label_of, unit_of
from ..io import save_figure
from ..plotting import label_axis, new_figure
from .front import Front, FrontPoint

__all__ = [
    "INDEX_LABELS",
    "plot_front_2d",
    "plot_front_3d",
    "plot_design_along_front",
    "plot_tradeoff_rates",
    "save_front_figures",
]

#: Axis labels of the indices most used as objectives.
INDEX_LABELS: dict[str, str] = {
    "comfort_weighted_rms_m_s2": "ride comfort: Wk-weighted RMS body acceleration",
    "body_accel_rms_m_s2": "RMS body acceleration",
    "handling_rms": "road handling: RMS dynamic/static tyre load",
    "liftoff_probability": "wheel lift-off probability",
    "stroke_rms_m": "RMS suspension stroke",
    "power_electrical_W": "electrical power at the load",
    "power_mechanical_W": "mechanical power absorbed",
    "efficiency": "harvesting efficiency",
    "current_rms_A": "RMS coil current",
    "force_rms_N": "RMS transducer force",
}

_VARIABLE_DISPLAY = {"lead": ("ball-screw lead", "mm", 1e3), "k2": ("spring rate k2", "kN/m", 1e-3),
                     "R_e": ("load resistance R_e", "Ohm", 1.0), "M": ("amplification M",
                                                                      "rad/m", 1.0)}


def _label(index: str) -> tuple[str, str]:
    """Axis label and unit of a flat index name (quarter-car labels above; others, e.g.
    ``front.stroke_rms_m`` or ``handling_rms_worst``, from the index registry)."""
    if index in INDEX_LABELS:
        return INDEX_LABELS[index], INDEX_UNITS[index]
    return label_of(index), unit_of(index)


def _values(front: Front, index: str) -> np.ndarray:
    return np.array([p.indices[index] for p in front.points], dtype=float)


def _mark(ax: Any, point: FrontPoint | None, x: str, y: str, label: str) -> None:
    if point is not None:
        ax.plot([point.indices[x]], [point.indices[y]], marker="*", ms=13, ls="none",
                color="tab:red", label=label)


def plot_front_2d(front: Front, x: str, y: str, *, color: str | None = None,
                  highlight: FrontPoint | None = None, ax: Any = None) -> tuple[Any, Any]:
    """Scatter of index ``y`` against index ``x`` over the front, optionally coloured by a
    third index and with one point (e.g. the knee) highlighted."""
    fig, ax = (ax.figure, ax) if ax is not None else new_figure()
    X, Y = _values(front, x), _values(front, y)
    if color is not None:
        sc = ax.scatter(X, Y, c=_values(front, color), cmap="viridis", s=18,
                        label=f"front ({front.method}, {len(front)} points)")
        bar = fig.colorbar(sc, ax=ax)
        name, unit = _label(color)
        bar.set_label(f"{name} [{unit}]")
    else:
        ax.plot(X, Y, "o", ms=4, label=f"front ({front.method}, {len(front)} points)")
    anchors = [p for p in front.points if p.label.startswith("anchor")]
    if anchors:
        ax.plot([p.indices[x] for p in anchors], [p.indices[y] for p in anchors], "s",
                mfc="none", ms=9, color="k", label="anchors")
    _mark(ax, highlight, x, y, "knee")
    label_axis(ax, x=_label(x), y=_label(y))
    ax.legend(loc="best")
    return fig, ax


def plot_front_3d(front: Front, *, highlight: FrontPoint | None = None) -> tuple[Any, Any]:
    """The three-objective front in 3-D, coloured by the third objective."""
    import matplotlib
    from matplotlib.figure import Figure

    from ..plotting import STYLE

    names = front.objective_names
    if len(names) != 3:
        from ..errors import ParameterError

        raise ParameterError(f"a 3-D front needs 3 objectives; this front has {len(names)}")
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(6.5, 5.2))
        ax = fig.add_subplot(projection="3d")
    V = [_values(front, k) for k in names]
    sc = ax.scatter(V[0], V[1], V[2], c=V[2], cmap="viridis", s=16,
                    label=f"front ({front.method}, {len(front)} points)")
    if highlight is not None:
        ax.scatter([highlight.indices[names[0]]], [highlight.indices[names[1]]],
                   [highlight.indices[names[2]]],
                   marker="*", s=160, color="tab:red", label="knee")
    for setter, k in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), names):
        name, unit = _label(k)
        setter(f"{name.split(':')[0]} [{unit}]")
    bar = fig.colorbar(sc, ax=ax, shrink=0.7, pad=0.1)
    bar.set_label(f"{_label(names[2])[0]} [{_label(names[2])[1]}]")
    ax.legend(loc="upper left")
    return fig, ax


def plot_design_along_front(front: Front, along: str | None = None) -> tuple[Any, Any]:
    """Each design variable against one objective (default: the first) over the front."""
    along = along or front.objective_names[0]
    names = front.variable_names
    fig, axes = new_figure(len(names), 1, height=2.4, sharex=True)
    axes = np.atleast_1d(axes)
    X = _values(front, along)
    order = np.argsort(X)
    for ax, name in zip(axes, names):
        bounds = next(v for v in front.problem["variables"] if v["name"] == name)
        label, unit, factor = _VARIABLE_DISPLAY.get(name, (name, bounds["unit"], 1.0))
        values = np.array([p.design[name] for p in front.points]) * factor
        ax.plot(X[order], values[order], "o", ms=3, label=label)
        for b in (bounds["lower"], bounds["upper"]):
            ax.axhline(b * factor, color="0.6", lw=0.8, ls=":")
        if bounds["log"]:
            ax.set_yscale("log")
        label_axis(ax, y=(label, unit))
        ax.legend(loc="best")
    label_axis(axes[-1], x=_label(along))
    return fig, axes


def plot_tradeoff_rates(front: Front, rate: str | None = None, along: str | None = None
                        ) -> tuple[Any, Any]:
    """A trade-off rate d(a)/d(b) (from the Lagrange multipliers) along the front.

    ``rate`` defaults to the rate of the last objective per unit of the first (for the
    reference problem: W of electrical power per m/s^2 of comfort).
    """
    names = front.objective_names
    rate = rate or f"d({names[-1]})/d({names[0]})"
    along = along or names[0]
    a, b = rate[2:].split(")/d(")
    b = b.rstrip(")")
    pts = [p for p in front.points if p.tradeoff.get(rate) is not None
           and not p.label.startswith("anchor")]
    fig, ax = new_figure()
    X = np.array([p.indices[along] for p in pts])
    Y = np.array([p.tradeoff[rate] for p in pts])
    order = np.argsort(X)
    short = lambda k: _label(k)[0].split(":")[0]  # noqa: E731
    ax.plot(X[order], Y[order], "o", ms=4,
            label=f"d({short(a)})/d({short(b)}), {front.method} front")
    if len(Y) and np.all(Y > 0):
        ax.set_yscale("log")  # rates span decades along a front
    label_axis(ax, x=_label(along), y=("trade-off rate", f"{unit_of(a)} per {unit_of(b)}"))
    ax.legend(loc="best")
    return fig, ax


def save_front_figures(front: Front, folder: str | Path, *, fmt: str = "png") -> list[Path]:
    """Write every front figure to ``folder``; return the paths."""
    folder = Path(folder)
    names = front.objective_names
    knee = front.knee() if len(front) else None
    paths = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            third = next((k for k in names if k not in (names[i], names[j])), None)
            fig, _ = plot_front_2d(front, names[i], names[j], color=third, highlight=knee)
            paths.append(save_figure(fig, folder / f"front_{names[i]}__{names[j]}.{fmt}"))
    if len(names) == 3:
        fig, _ = plot_front_3d(front, highlight=knee)
        paths.append(save_figure(fig, folder / f"front_3d.{fmt}"))
    fig, _ = plot_design_along_front(front)
    paths.append(save_figure(fig, folder / f"design_along_front.{fmt}"))
    if any(any(v is not None for v in p.tradeoff.values()) for p in front.points):
        fig, _ = plot_tradeoff_rates(front)
        paths.append(save_figure(fig, folder / f"tradeoff_rates.{fmt}"))
    return paths
