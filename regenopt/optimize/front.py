"""Pareto fronts as objects: points, dominance filter, hypervolume, knee, export.

Examples
--------
>>> import numpy as np
>>> pts = np.array([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0], [3.0, 3.0]])
>>> nondominated_mask(pts).tolist()
[True, True, True, False]
>>> hypervolume(pts, [4.0, 4.0])          # 3 + 2 + 1 unit squares
6.0
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import ParameterError
from ..h2 import INDEX_UNITS
from ..io import provenance, write_csv, write_json

__all__ = [
    "FrontPoint",
    "FailedPoint",
    "Front",
    "nondominated_mask",
    "hypervolume",
]


def nondominated_mask(points: Any, *, tol: float = 0.0) -> np.ndarray:
    """Which rows of ``points`` (n, m) are not dominated (all objectives minimised).

    Row a dominates row b when a <= b + tol in every objective and a < b - tol in one.
    Exact duplicates are all kept (none dominates the other).
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2:
        raise ParameterError(f"points must be a 2-D array (n, m); got shape {P.shape}")
    n = P.shape[0]
    keep = np.ones(n, dtype=bool)
    for i in range(n):
        le = np.all(P <= P[i] + tol, axis=1)
        lt = np.any(P < P[i] - tol, axis=1)
        if np.any(le & lt):
            keep[i] = False
    return keep


def _hv2(P: np.ndarray, ref: np.ndarray) -> float:
    """Area dominated by 2-D points P (already inside the reference box)."""
    if P.shape[0] == 0:
        return 0.0
    order = np.argsort(P[:, 0], kind="mergesort")
    area, best_y = 0.0, ref[1]
    xs = P[order, 0]
    ys = P[order, 1]
    for k in range(len(xs)):
        if ys[k] < best_y:
            area += (ref[0] - xs[k]) * (best_y - ys[k])
            best_y = ys[k]
    return float(area)


def hypervolume(points: Any, reference: Sequence[float]) -> float:
    """Exact hypervolume dominated by ``points`` (n, m), m <= 3, up to ``reference``.

    All objectives are minimised; points not strictly better than the reference in every
    objective contribute nothing. For m = 3 the volume is swept along the third objective
    (slices of exact 2-D areas), O(n² log n).

    Parameters
    ----------
    points : array_like, shape (n, m)
    reference : sequence of float, length m
        Reference (anti-ideal) point in the same units.

    Returns
    -------
    float
        Hypervolume in the product of the objectives' units.

    Examples
    --------
    >>> hypervolume([[0.0, 0.0, 0.0]], [1.0, 2.0, 3.0])
    6.0
    >>> hypervolume([[0, 0, 1], [1, 1, 0]], [2, 2, 2])   # 4 + 2 - overlap 1
    5.0
    """
    P = np.asarray(points, dtype=float)
    ref = np.asarray(reference, dtype=float)
    if P.size == 0:
        return 0.0
    P = np.atleast_2d(P)
    m = P.shape[1]
    if ref.shape != (m,):
        raise ParameterError(f"reference must have {m} values; got {ref.shape[0] if ref.ndim else 1}")
    if m > 3:
        raise ParameterError(f"exact hypervolume is implemented for 1 to 3 objectives; got {m}")
    if not np.all(np.isfinite(P)):
        raise ParameterError("points must be finite to compute a hypervolume")
    P = P[np.all(P < ref, axis=1)]
    if P.shape[0] == 0:
        return 0.0
    if m == 1:
        return float(ref[0] - P[:, 0].min())
    if m == 2:
        return _hv2(P, ref)
    order = np.argsort(P[:, 2], kind="mergesort")
    P = P[order]
    volume = 0.0
    for k in range(P.shape[0]):
        z_next = P[k + 1, 2] if k + 1 < P.shape[0] else ref[2]
        depth = z_next - P[k, 2]
        if depth > 0:
            volume += _hv2(P[: k + 1, :2], ref[:2]) * depth
    return float(volume)


@dataclass(frozen=True)
class FrontPoint:
    """One solved point of a front (physical SI units throughout).

    Attributes
    ----------
    design : dict
        Design variable -> value (``lead`` in m).
    indices : dict
        Every index of the design under its flat name (:data:`regenopt.h2.INDEX_UNITS` for
        the quarter car; ``front.…``, vehicle and ``driver.…`` indices for the half car), from
        the numeric model path (None where it does not apply).
    objectives : dict
        Objective index -> value.
    constraints : dict
        Constraint text (``3*stroke_rms_m <= 0.08``) -> value of ``factor * index``.
    status : str
        IPOPT return status.
    iterations : int
        IPOPT iterations of the successful solve.
    tradeoff : dict
        ``"d(a)/d(b)"`` -> local rate of change of objective a per unit of objective b along
        the front, others held [unit of a per unit of b]; None where undefined.
    normal : list of float
        Normal of the front in physical objective units (from the Lagrange multipliers).
    constraint_multipliers : dict
        Constraint text -> multiplier in scaled units (0 when inactive).
    label : str
        ``anchor:<index>``, ``nbi``, ``epsilon`` or ``weighted``.
    parameters : dict
        Scalarisation parameters of the solve (reference point, direction, ε, weights).
    model_agreement : float
        Largest relative difference of objectives and constraints between the CasADi path
        and the numeric path.
    attempts : int
        Solves it took (1 = first try).
    """

    design: dict[str, float]
    indices: dict[str, float | None]
    objectives: dict[str, float]
    constraints: dict[str, float]
    status: str
    iterations: int
    tradeoff: dict[str, float | None]
    normal: list[float]
    constraint_multipliers: dict[str, float]
    label: str
    parameters: dict[str, Any] = field(default_factory=dict)
    model_agreement: float = 0.0
    attempts: int = 1

    def __repr__(self) -> str:
        from .problem import VARIABLE_UNITS
        from .._repr import quantities, quantity

        design = ", ".join(quantity(k, v, VARIABLE_UNITS.get(k.rpartition(".")[2], ""))
                           for k, v in self.design.items())
        return (f"FrontPoint({self.label}: {design}; "
                f"{quantities(self.objectives, self.objectives)}; {self.status})")

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "label": self.label, "design": self.design, "objectives": self.objectives,
            "constraints": self.constraints, "indices": self.indices, "status": self.status,
            "iterations": self.iterations, "attempts": self.attempts,
            "tradeoff": self.tradeoff, "normal": self.normal,
            "constraint_multipliers": self.constraint_multipliers,
            "parameters": self.parameters, "model_agreement": self.model_agreement,
        }


@dataclass(frozen=True)
class FailedPoint:
    """A subproblem whose solves all failed (kept out of the front, never plotted).

    Attributes
    ----------
    label : str
    parameters : dict
        Scalarisation parameters.
    status : str
        Status of the last attempt (IPOPT's, or ``model_disagreement`` /
        ``constraint_violated`` from the numeric check).
    attempts : int
    statuses : list of str
        Status of every attempt.
    """

    label: str
    parameters: dict[str, Any]
    status: str
    attempts: int
    statuses: list[str]

    def as_dict(self) -> dict[str, Any]:
        return {"label": self.label, "parameters": self.parameters, "status": self.status,
                "attempts": self.attempts, "statuses": self.statuses}


@dataclass(frozen=True)
class Front:
    """A Pareto front of a design problem.

    Attributes
    ----------
    problem : dict
        :meth:`DesignProblem.describe` of the problem.
    points : tuple of FrontPoint
        Solved points (anchors first); may include dominated ones, see :meth:`nondominated`.
    failed : tuple of FailedPoint
    method : str
    statistics : dict
        ``seconds``, ``model_evaluations``, ``points_evaluated``, ``iterations``, ``solves``.
    """

    problem: dict[str, Any]
    points: tuple[FrontPoint, ...]
    failed: tuple[FailedPoint, ...] = ()
    method: str = ""
    statistics: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        from .._repr import _unit

        spans = []
        for name in self.objective_names:
            values = [p.objectives[name] for p in self.points if name in p.objectives]
            unit = _unit(name)
            span = f"{min(values):.4g}..{max(values):.4g}" if values else "-"
            spans.append(f"{name} {span}" + (f" {unit}" if unit else ""))
        name = self.problem.get("name") if isinstance(self.problem, Mapping) else None
        head = f"{name!r}, " if name else ""
        method = f"{self.method}, " if self.method else ""
        return (f"Front({head}{method}{len(self.points)} points, {len(self.failed)} failed: "
                f"{'; '.join(spans)})")

    # ---- basic views -----------------------------------------------------------------------
    @property
    def objective_names(self) -> tuple[str, ...]:
        return tuple(o["index"] for o in self.problem["objectives"])

    @property
    def variable_names(self) -> tuple[str, ...]:
        return tuple(v["name"] for v in self.problem["variables"])

    @property
    def senses(self) -> tuple[str, ...]:
        return tuple(o["sense"] for o in self.problem["objectives"])

    def __len__(self) -> int:
        return len(self.points)

    def objective_array(self) -> np.ndarray:
        """Objectives of the points, (n, m), in their own units and senses."""
        names = self.objective_names
        return np.array([[p.objectives[k] for k in names] for p in self.points], dtype=float
                        ).reshape(len(self.points), len(names))

    def design_array(self) -> np.ndarray:
        """Design variables of the points, (n, n_variables) [SI]."""
        names = self.variable_names
        return np.array([[p.design[k] for k in names] for p in self.points], dtype=float
                        ).reshape(len(self.points), len(names))

    def minimised(self) -> np.ndarray:
        """Objectives turned into minimised ones (maximised ones negated), (n, m)."""
        signs = np.array([1.0 if s == "min" else -1.0 for s in self.senses])
        return self.objective_array() * signs

    # ---- filtering and measures ------------------------------------------------------------
    def nondominated(self, *, rtol: float = 1e-9) -> "Front":
        """The front without dominated points and without duplicates (relative ``rtol``)."""
        if not self.points:
            return self
        F = self.minimised()
        scale = np.maximum(np.ptp(F, axis=0), 1e-300)
        G = F / scale
        keep = nondominated_mask(G, tol=rtol)
        chosen: list[int] = []
        for i in np.flatnonzero(keep):
            if all(np.max(np.abs(G[i] - G[j])) > rtol for j in chosen):
                chosen.append(int(i))
        return Front(problem=self.problem, points=tuple(self.points[i] for i in chosen),
                     failed=self.failed, method=self.method, statistics=self.statistics)

    def hypervolume(self, reference: Sequence[float] | None = None) -> float:
        """Exact hypervolume of the points up to ``reference`` (objective units and senses).

        ``reference`` defaults to the problem's ``hypervolume_reference``. Maximised
        objectives are negated internally, so the reference value of, e.g., electrical power
        is a minimum power (0 W).
        """
        ref = reference if reference is not None else self.problem.get("hypervolume_reference")
        if ref is None:
            raise ParameterError("no hypervolume reference: give one or set 'reference' on "
                                 "every objective of the problem")
        signs = np.array([1.0 if s == "min" else -1.0 for s in self.senses])
        if not self.points:
            return 0.0
        return hypervolume(self.minimised(), np.asarray(ref, dtype=float) * signs)

    def knee(self) -> FrontPoint:
        """The knee: the point farthest on the good side of the hyperplane through the
        extreme points of the (normalised) front; the point nearest the ideal point when that
        hyperplane is degenerate.

        Raises
        ------
        ParameterError
            If the front is empty.
        """
        if not self.points:
            raise ParameterError("the front has no points")
        F = self.minimised()
        lo, hi = F.min(axis=0), F.max(axis=0)
        G = (F - lo) / np.where(hi > lo, hi - lo, 1.0)
        m = G.shape[1]
        extremes = G[np.argmin(G, axis=0)] if m > 1 else G
        score = None
        if m > 1:
            try:
                normal = np.linalg.solve(extremes, np.ones(m))
                if np.all(np.isfinite(normal)) and np.linalg.norm(normal) > 0:
                    score = (1.0 - G @ normal) / np.linalg.norm(normal)
            except np.linalg.LinAlgError:
                score = None
        if score is None:
            score = -np.linalg.norm(G, axis=1)
        return self.points[int(np.argmax(score))]

    def nearest(self, target: Mapping[str, float]) -> FrontPoint:
        """The point nearest to ``target`` {objective index or design variable: value}.

        Distances are measured with every named quantity normalised by its range on the
        front; quantities not named are ignored.
        """
        if not self.points:
            raise ParameterError("the front has no points")
        if not target:
            raise ParameterError("target must name at least one objective or variable")
        cols, goal = [], []
        for key, value in target.items():
            if key in self.objective_names:
                cols.append(np.array([p.objectives[key] for p in self.points]))
            elif key in self.variable_names:
                cols.append(np.array([p.design[key] for p in self.points]))
            else:
                raise ParameterError(
                    f"target {key!r} is neither an objective ({', '.join(self.objective_names)})"
                    f" nor a design variable ({', '.join(self.variable_names)})")
            goal.append(float(value))
        V = np.column_stack(cols)
        span = np.ptp(V, axis=0)
        span = np.where(span > 0, span, 1.0)
        d = np.linalg.norm((V - np.array(goal)) / span, axis=1)
        return self.points[int(np.argmin(d))]

    # ---- export ----------------------------------------------------------------------------
    @property
    def index_units(self) -> dict[str, str]:
        """Unit of every index column, by flat name: the quarter car's :data:`INDEX_UNITS`,
        or the problem's own (``front.stroke_rms_m``, ``handling_rms_worst`` ...)."""
        if self.problem.get("vehicle", {}).get("model") == "half-car" or \
                "scenarios" in self.problem:  # a robust problem: its statistics, per scenario
            return dict(self.problem["index_units"])
        return dict(INDEX_UNITS)

    def csv_header(self) -> list[str]:
        return [*self.variable_names, *self.index_units, "status", "iterations", "label"]

    def csv_rows(self) -> list[list[Any]]:
        rows = []
        names = list(self.index_units)
        for p in self.points:
            idx = [p.indices.get(k) for k in names]
            rows.append([*(p.design[k] for k in self.variable_names),
                         *("" if v is None else float(v) for v in idx),
                         p.status, p.iterations, p.label])
        return rows

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per point: design variables [SI], every index under its flat name
        (as ``regenopt evaluate --json``), solver status. A plain CSV (no comment lines, so
        ``pandas.read_csv(path)`` reads it as is); the road, speed, units and provenance are
        in :meth:`to_json`'s ``problem`` and ``units``."""
        return write_csv(path, self.csv_header(), self.csv_rows())

    def as_dict(self) -> dict[str, Any]:
        """Everything: problem, points (with trade-off rates), failed points, statistics."""
        return provenance(
            kind="pareto_front",
            method=self.method,
            problem=self.problem,
            road_convention=self.problem["road"]["convention"],
            road_intensity_q=self.problem["road_intensity_q"],
            units={**{v["name"]: v["unit"] for v in self.problem["variables"]},
                   **self.index_units},
            statistics=self.statistics,
            points=[p.as_dict() for p in self.points],
            failed_points=[f.as_dict() for f in self.failed],
        )

    def to_json(self, path: str | Path) -> Path:
        """Write :meth:`as_dict` as JSON."""
        return write_json(path, self.as_dict())
