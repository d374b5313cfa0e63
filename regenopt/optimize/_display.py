"""What the displays of a front share, without matplotlib or plotly: the axis labels and
units of its indices (from the index registry), the display units of the design variables,
a reference design to mark (:func:`nominal_passive_reference`) and the names of the figures
:func:`regenopt.optimize.plots.save_front_figures` writes (:func:`front_figure_names`, split
into groups of equal drawing cost by :func:`split_figures`).

:mod:`regenopt.optimize.plots` (matplotlib) and :mod:`regenopt.optimize.interactive` (plotly)
both draw from here, and ``regenopt pareto`` evaluates the reference with it before either
library is loaded. The public names are re-exported by :mod:`regenopt.optimize.plots`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..indices import label_of, unit_of
from ..uncertainty import split_robust
from .front import Front

__all__ = ["NOMINAL_PASSIVE_DAMPING", "ReferencePoint", "nominal_passive_reference",
           "front_figure_names", "split_figures"]

_VARIABLE_DISPLAY = {"lead": ("ball-screw lead", "mm", 1e3), "k2": ("spring rate k2", "kN/m", 1e-3),
                     "R_e": ("load resistance R_e", "Ohm", 1.0), "M": ("amplification M",
                                                                      "rad/m", 1.0)}


def _label(index: str, front: Front | None = None) -> tuple[str, str]:
    """Axis label and unit of a flat index name, from the index registry; on a multi-corner
    vehicle's front (per-corner names like ``front.handling_rms`` among its indices) an
    unprefixed total such as ``power_electrical_W`` is the vehicle's."""
    multi = front is not None and bool(front.points) and any(
        "." in k for k in front.points[0].indices) and not front.problem.get("scenarios")
    base, statistic = split_robust(index)
    label = label_of(base, multi_corner=multi)
    if statistic is not None:  # a robust problem's statistic over its scenarios
        label = f"{label}, {statistic} over the scenarios"
    return label, unit_of(base)


#: Damping of the seed's nominal passive car [N s/m] (Zuo & Zhang 2013, section 3).
NOMINAL_PASSIVE_DAMPING = 1388.0


@dataclass(frozen=True)
class ReferencePoint:
    """A design drawn for comparison on the front figures (not a front point).

    Parameters
    ----------
    label : str
        Legend entry.
    indices : mapping of str to float
        Index values by flat name (at least the front's objectives), in the units of the index
        registry.
    """

    label: str
    indices: Mapping[str, float]


def nominal_passive_reference(problem: Any, damping: float = NOMINAL_PASSIVE_DAMPING
                              ) -> ReferencePoint:
    """The nominal passive car: the problem's vehicle (its base design, e.g. k2 = 20053 N/m for
    ``zuo2013-regen``) with a viscous damper of ``damping`` at every corner, on the problem's
    road and speed, evaluated by :func:`regenopt.h2.evaluate`.

    Parameters
    ----------
    problem : DesignProblem
    damping : float
        Passive damping c2 [N s/m] (default: the seed's 1388 N s/m).

    Returns
    -------
    ReferencePoint
        Every index of the passive car by flat name; the electrical indices a viscous damper
        does not have (no machine: electrical power, current, voltage, efficiency) are 0.
    """
    from ..params import ViscousDamper
    from ..errors import ParameterError
    from ..h2 import evaluate

    if not (damping > 0 and np.isfinite(damping)):
        raise ParameterError(f"damping must be a positive finite number [N s/m]; got {damping!r}")
    perf = evaluate(problem.vehicle, ViscousDamper(c=float(damping)), problem.road,
                    problem.speed, weighting=problem.weighting)
    values = perf.indices() if problem.is_quarter_car else perf.flat()
    return ReferencePoint(label=f"nominal passive car (c2 = {damping:g} N s/m)",
                          indices={k: 0.0 if v is None else float(v) for k, v in values.items()})


def _short(index: str, front: Front) -> tuple[str, str]:
    """A short axis label (the part before ':') and the unit of an index."""
    name, unit = _label(index, front)
    return name.split(":")[0], unit


def front_figure_names(front: Front) -> list[str]:
    """The names (without suffix) of the figures :func:`save_front_figures` writes for
    ``front``, in its order."""
    names = front.objective_names
    out = [f"front_{names[i]}__{names[j]}" for i in range(len(names))
           for j in range(i + 1, len(names))]
    if len(names) == 3:
        out += ["front_3d", "front_matrix"]
    out += ["parallel_coordinates", "design_along_front"]
    if any(any(v is not None for v in p.tradeoff.values()) for p in front.points):
        out.append("tradeoff_rates")
    return out


#: Relative drawing cost of each kind of front figure (CPU time of the 100-point
#: ``zuo2013-regen`` front, a 2-D front = 1, each drawn into its blank figure made in
#: advance, :func:`regenopt.optimize.plots.prepare_front_figures`; medians of
#: ``python -m studies.benchmarks.front_figures``, docs/benchmarks.md), and of writing
#: ``front.html`` with plotly's writer already loaded: what :func:`split_figures` balances.
_FIGURE_COST = {"front_3d": 1.35, "front_matrix": 1.95, "parallel_coordinates": 1.4,
                "design_along_front": 1.25, "tradeoff_rates": 0.7, "front.html": 0.8}

#: Up to how many names :func:`split_figures` tries every split into two groups.
_EXACT_SPLIT = 12


def split_figures(names: list[str], parts: int) -> list[list[str]]:
    """``names`` (of :func:`front_figure_names`, and ``"front.html"``) in ``parts`` groups of
    about equal drawing cost (:data:`_FIGURE_COST`), each group in the order of ``names``.

    Two groups of at most :data:`_EXACT_SPLIT` names: of every split, one whose costlier
    group costs least (the two figure processes of ``regenopt pareto`` then finish as close
    together as the costs allow). Otherwise the most costly first, each to the lightest group
    so far.
    """
    cost = [_FIGURE_COST.get(n, 1.0) for n in names]
    if parts == 2 and 1 < len(names) <= _EXACT_SPLIT:
        total = sum(cost)

        def heavier(sides: tuple[int, ...]) -> float:   # the first name in group 0
            one = sum(c for c, side in zip(cost[1:], sides) if side)
            return max(one, total - one)

        sides = (0, *min(itertools.product((0, 1), repeat=len(names) - 1), key=heavier))
        return [[n for n, side in zip(names, sides) if side == k] for k in (0, 1)]
    groups: list[list[str]] = [[] for _ in range(parts)]
    load = [0.0] * parts
    for k in sorted(range(len(names)), key=lambda k: -cost[k]):
        lightest = load.index(min(load))
        groups[lightest].append(names[k])
        load[lightest] += cost[k]
    return [sorted(g, key=names.index) for g in groups]
