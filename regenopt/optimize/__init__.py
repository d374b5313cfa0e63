"""Multi-objective design optimisation on exact H2 indices (CasADi + IPOPT).

:mod:`~regenopt.optimize.problem` specifies a design problem (variables, objectives,
constraints, operating condition; Python API and TOML); :mod:`~regenopt.optimize.nlp` builds its
scalarised NLP once from the one model builder; :mod:`~regenopt.optimize.pareto` computes
fronts by weighted sums, ε-constraints and NBI / Pascoletti–Serafini;
:mod:`~regenopt.optimize.front` holds the :class:`Front` object (dominance filter,
hypervolume, knee, export); :mod:`~regenopt.optimize.plots` draws it.

Examples
--------
>>> from regenopt.optimize import get_problem, solve_front
>>> front = solve_front(get_problem("zuo2013-regen"), method="nbi", points=6)
>>> len(front.failed), front.nondominated().hypervolume() > 0
(0, True)
"""

from .front import FailedPoint, Front, FrontPoint, hypervolume, nondominated_mask
from .nlp import ScalarisedNLP
from .pareto import METHODS, simplex_grid, solve_front
from .problem import (
    PROBLEM_PRESETS,
    VARIABLE_UNITS,
    Constraint,
    DesignProblem,
    Objective,
    Variable,
    get_problem,
    load_problem,
)

__all__ = [
    "Variable", "Objective", "Constraint", "DesignProblem", "PROBLEM_PRESETS",
    "VARIABLE_UNITS", "get_problem", "load_problem", "ScalarisedNLP", "solve_front", "METHODS",
    "simplex_grid", "Front", "FrontPoint", "FailedPoint", "hypervolume", "nondominated_mask",
]
