"""Pareto fronts by scalarisation: weighted sum, ε-constraint, NBI / Pascoletti–Serafini.

The driver builds one :class:`~regenopt.optimize.nlp.ScalarisedNLP`, solves the anchors
(individual optima, in epigraph form), checks each for uniqueness (a zero eigenvalue of the
Hessian of the Lagrangian on the null space of the active constraints) and, where the
optimum is not unique — with L = 0 the electrical power does not depend on k2 at all —
solves a lexicographic second stage (the other objectives minimised with the anchor's
objective held at its optimum). It then scales the objectives by the anchor/nadir range of
the payoff table and re-solves the same NLP for each scalarisation parameter, warm-started
(primal and dual) from the solved neighbour nearest in parameter space.

Methods
-------
``"nbi"``
    Pascoletti–Serafini, the inequality form of Normal Boundary Intersection: minimise t
    subject to f̃(u) <= a + t d with a = Φβ on the convex hull of the individual minima (CHIM)
    and d the NBI quasi-normal Φ·1 (pointing away from the utopia point). Reaches thin
    attainable surfaces that the equality form misses.
``"nbi-equality"``
    Das & Dennis' equality form f̃(u) = a + t d (same a, d).
``"epsilon"``
    Minimise the first objective with upper bounds ε on the others, on a grid of ε in
    [utopia, nadir].
``"weighted"``
    Weighted sums on a simplex grid of weights (misses non-convex parts of a front).

Each point's Lagrange multipliers give the normal of the front; turned into physical units
they are the local trade-off rates (e.g. W of electrical power per m/s^2 of comfort).

References
----------
Das, I., Dennis, J. E. (1998). Normal-boundary intersection. SIAM J. Optim. 8(3), 631-657.
Pascoletti, A., Serafini, P. (1984). Scalarizing vector optimization problems.
J. Optim. Theory Appl. 42(4), 499-524.
Eichfelder, G. (2008). Adaptive Scalarization Methods in Multiobjective Optimization.
Springer.
"""

from __future__ import annotations

import itertools
import math
import time
import warnings
from typing import Any, Callable, Literal

import numpy as np

from ..errors import ParameterError
from ._forked import AVAILABLE as _FORK_AVAILABLE, ForkedCall as _ForkedCall
from .front import FailedPoint, Front, FrontPoint
from .nlp import RawSolution, ScalarisedNLP
from .problem import DesignProblem

__all__ = ["solve_front", "METHODS", "simplex_grid"]

METHODS = ("nbi", "nbi-equality", "epsilon", "weighted")

#: Relative slack of an anchor's own objective in its lexicographic second stage. Near a
#: smooth optimum a slack ε lets the design move by about √ε, so it is kept small.
HOLD_TOL = 1e-9

#: A front normal component below this fraction of the largest counts as zero: the rate per
#: unit of that objective is then undefined (None), e.g. on an edge where its row is inactive.
RATE_TOL = 1e-6

#: An anchor's optimum counts as not unique (and gets a lexicographic second stage) when the
#: smallest eigenvalue of its reduced Hessian is below this fraction of the largest.
UNIQUE_TOL = 1e-6

#: Largest relative difference allowed between the CasADi and numeric indices of a point.
AGREEMENT_TOL = 1e-6

Progress = Callable[[int, int, str], None]

#: IPOPT statuses of a solve stopped by SIGINT (Ctrl-C). CasADi checks for Python signals
#: while it evaluates the NLP's functions and, on SIGINT, throws inside IPOPT
#: ("NonIpopt_Exception_Thrown"; "User_Requested_Stop" from the iteration callback) and
#: returns normally, having consumed the KeyboardInterrupt. regenopt's NLPs have no Python
#: callbacks, so nothing else throws there: these statuses end the front instead of counting
#: as a failed attempt to retry.
INTERRUPTED = ("NonIpopt_Exception_Thrown", "User_Requested_Stop")


def simplex_grid(m: int, count: int) -> np.ndarray:
    """About ``count`` points β on the unit simplex of dimension m (β >= 0, Σβ = 1).

    A Das–Dennis lattice with the smallest number of divisions that gives at least ``count``
    points, thinned to exactly ``count`` by farthest-point sampling that keeps the vertices.
    """
    if m == 1:
        return np.ones((1, 1))
    h = 1
    while math.comb(h + m - 1, m - 1) < count:
        h += 1
    lattice = np.array([c for c in itertools.product(range(h + 1), repeat=m) if sum(c) == h],
                       dtype=float) / h
    return _farthest_subset(lattice, count, keep=np.eye(m))


def _farthest_subset(points: np.ndarray, count: int, keep: np.ndarray | None = None
                     ) -> np.ndarray:
    """``count`` rows of ``points`` chosen greedily far apart (rows of ``keep`` first)."""
    if points.shape[0] <= count:
        return points
    chosen: list[int] = []
    if keep is not None:
        for row in keep:
            chosen.append(int(np.argmin(np.linalg.norm(points - row, axis=1))))
    if not chosen:
        chosen.append(0)
    dist = np.min(np.linalg.norm(points[:, None, :] - points[None, chosen, :], axis=2), axis=1)
    while len(chosen) < count:
        k = int(np.argmax(dist))
        chosen.append(k)
        dist = np.minimum(dist, np.linalg.norm(points - points[k], axis=1))
    chosen = sorted(set(chosen), key=chosen.index)
    return points[np.array(chosen)]


def _order_path(keys: np.ndarray, start: np.ndarray) -> list[int]:
    """A boustrophedon (snake) path through the grid ``keys`` for continuation: rows of the
    first coordinate, alternately ascending and descending in the second, beginning at the
    row nearest ``start``."""
    if keys.shape[0] == 0:
        return []
    levels = np.round(keys[:, 0], 9)
    rows = sorted(set(levels.tolist()), key=lambda v: abs(v - float(start[0])))
    rows = sorted(rows, reverse=bool(rows[0] > np.median(levels)))
    order: list[int] = []
    for r, level in enumerate(rows):
        members = [i for i in range(keys.shape[0]) if levels[i] == level]
        second = keys[members, 1] if keys.shape[1] > 1 else np.zeros(len(members))
        ranked = [members[k] for k in np.argsort(second, kind="mergesort")]
        order += ranked[::-1] if r % 2 else ranked
    return order


class _Driver:
    """State of one front computation (the NLP, the scaling, the solved points)."""

    def __init__(self, problem: DesignProblem, nlp: ScalarisedNLP,
                 progress: Progress | None) -> None:
        self.problem = problem
        self.nlp = nlp
        self.progress = progress
        self.model_evaluations = 0
        self.points_evaluated = 0
        self.iterations = 0
        self.solves = 0
        self.numeric_evaluations = 0
        self.solver_seconds = 0.0  # wall time in the NLP solves
        self.check_seconds = 0.0  # wall time in the numeric cross-checks
        #: the problem's batch evaluator (fetched at the first batch of checks; False: none)
        self.batch: Any = None

    def run(self, **kwargs: Any) -> RawSolution:
        t0 = time.perf_counter()
        sol = self.nlp.solve(**kwargs)
        self.solver_seconds += time.perf_counter() - t0
        if sol.status in INTERRUPTED:  # Ctrl-C inside IPOPT: stop, do not retry the point
            raise KeyboardInterrupt(f"IPOPT stopped with status {sol.status}")
        self.model_evaluations += sol.model_evaluations
        self.points_evaluated += sol.points_evaluated
        self.iterations += sol.iterations
        self.solves += 1
        return sol

    def numeric_checks(self, sols: list[RawSolution]) -> list[tuple[dict[str, Any],
                                                                   dict[str, float], float,
                                                                   str | None]]:
        """Per solution: its design, its indices through the numeric path, the largest
        relative difference from the NLP's indices, and a violation status (None if it
        passes). All designs are evaluated at once (:meth:`DesignProblem.evaluate_designs`:
        one batch for the quarter car, the reference path for any design the batch does not
        settle), independently of the NLP."""
        problem = self.problem
        designs = [self.nlp.design_of(sol.x[: self.nlp.n_variables]) for sol in sols]
        if not designs:
            return []
        t0 = time.perf_counter()
        if len(designs) >= problem.BATCH_MIN_DESIGNS:
            self.fetch_batch()
        self.numeric_evaluations += len(designs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            evaluated = problem.evaluate_designs(designs, batch=self.batch)
        names = [o.index for o in problem.objectives] + [c.index for c in problem.constraints]
        out = []
        for sol, design, numeric in zip(sols, designs, evaluated):
            if isinstance(numeric, Exception):
                out.append((design, {}, math.inf, f"model_error: {numeric}"))
                continue
            symbolic = self.nlp.indices(sol.x)
            worst = 0.0
            for k in names:
                a, b = numeric[k], symbolic[k]
                worst = max(worst, abs(a - b) / max(abs(a), 1e-12))
            out.append((design, numeric, worst, self._violation(numeric, worst)))
        self.check_seconds += time.perf_counter() - t0
        return out

    def fetch_batch(self) -> None:
        """Get the problem's batch evaluator for the checks, once (False: there is none)."""
        if self.batch is None:
            batch = self.problem.batch_evaluator()
            self.batch = False if batch is None else batch

    def numeric_check(self, sol: RawSolution) -> tuple[dict[str, Any], dict[str, float], float,
                                                        str | None]:
        """:meth:`numeric_checks` of one solution."""
        return self.numeric_checks([sol])[0]

    def _violation(self, numeric: dict[str, Any], worst: float) -> str | None:
        """The check's verdict: disagreement of the two paths, or a violated constraint."""
        if not worst <= AGREEMENT_TOL:
            return "model_disagreement"
        for c in self.problem.constraints:
            value = c.factor * numeric[c.index]
            slack = 1e-6 * max(1.0, abs(value))
            if (c.upper is not None and value > c.upper + slack) or (
                    c.lower is not None and value < c.lower - slack):
                return "constraint_violated"
        return None


def _nearest(points: np.ndarray, key: np.ndarray) -> int:
    """Row of ``points`` nearest ``key`` (Euclidean; the first of equally near rows), with
    each distance computed as ``np.linalg.norm`` computes it (sqrt of the dot product), so
    that ties on a lattice break as they always did."""
    d = points - key
    return int(np.argmin(np.sqrt((d[:, None, :] @ d[:, :, None]).ravel())))


def _tradeoff(problem: DesignProblem, normal_scaled: np.ndarray, span: np.ndarray
              ) -> tuple[list[float], dict[str, float | None]]:
    """Physical normal ν and rates d f_i / d f_j = −ν_j/ν_i (others held)."""
    signs = np.array([o.sign for o in problem.objectives])
    nu = normal_scaled * signs / span
    rates: dict[str, float | None] = {}
    big = max(float(np.max(np.abs(normal_scaled))), 1e-300)
    for i, oi in enumerate(problem.objectives):
        for j, oj in enumerate(problem.objectives):
            if i == j:
                continue
            key = f"d({oi.index})/d({oj.index})"
            rates[key] = (float(-nu[j] / nu[i]) if abs(normal_scaled[i]) > RATE_TOL * big
                          else None)
    return [float(v) for v in nu], rates


def solve_front(
    problem: DesignProblem,
    *,
    method: Literal["nbi", "nbi-equality", "epsilon", "weighted"] = "nbi",
    points: int = 50,
    formulation: Literal["auto", "lyapunov", "solve", "reduced", "eliminated"] = "auto",
    warm_start: bool = True,
    progress: Progress | None = None,
    nlp: ScalarisedNLP | None = None,
    workers: int = 1,
) -> Front:
    """Compute a Pareto front of ``problem``.

    Parameters
    ----------
    problem : DesignProblem
        Two or three objectives.
    method : {"nbi", "nbi-equality", "epsilon", "weighted"}
        Scalarisation (see the module notes); ``"nbi"`` is the Pascoletti–Serafini form.
    points : int
        Number of subproblems including the anchors (>= number of objectives).
    formulation : {"auto", "lyapunov", "solve", "reduced", "eliminated"}
        Covariance formulation of the NLP (ignored when ``nlp`` is given; see
        :class:`~regenopt.optimize.nlp.ScalarisedNLP`).
    warm_start : bool
        Start each subproblem from its solved neighbour (else from the start design).
    progress : callable, optional
        ``progress(done, total, status)`` after each subproblem.
    nlp : ScalarisedNLP, optional
        A prebuilt NLP of the same problem (re-solved, not rebuilt).
    workers : {1, 2}
        2: split the subproblems into two independent continuation paths (the two halves
        of the path, each warm-started from the anchors and its own points) and solve the
        second in a forked process (POSIX ``fork``; serial where there is none, said in
        ``statistics["parallel"]``, with the fork and transfer times). The points agree
        with the serial front to the solver tolerance, not bit for bit (other warm starts).
        It gains only where a second core is free, and it forks: not from a process whose
        other Python threads may hold locks (a threaded server, a Dask worker).

    Returns
    -------
    Front
        All solved points (dominated ones included; see :meth:`Front.nondominated`) and the
        failed subproblems with their statuses. ``statistics`` holds ``seconds``,
        ``model_evaluations`` (NLP callbacks containing the model, plus one per numeric
        check), ``points_evaluated`` (trial designs), ``iterations``, ``solves``,
        ``solver_seconds`` and ``check_seconds`` (wall time in the NLP solves and in the
        numeric cross-checks, summed over both processes with ``workers=2``),
        ``formulation`` and ``derivatives`` (how the NLP's functions ran:
        :attr:`ScalarisedNLP.derivatives`).

    Raises
    ------
    ParameterError
        For an unknown method, too few points, fewer than two objectives, or ``workers``
        not 1 or 2.
    SolverError
        If an anchor cannot be solved from any start.
    """
    from ..errors import SolverError

    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    m = len(problem.objectives)
    if m < 2:
        raise ParameterError(f"a Pareto front needs 2 or 3 objectives; got {m}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < m:
        raise ParameterError(f"points must be an integer >= {m} (the anchors); got {points!r}")
    if isinstance(workers, bool) or workers not in (1, 2):
        raise ParameterError(f"workers must be 1 or 2; got {workers!r}")
    t_start = time.perf_counter()
    nlp = nlp or ScalarisedNLP(problem, formulation=formulation)
    drv = _Driver(problem, nlp, progress)
    dual = nlp.warm_start_duals
    total = int(points)  # anchors (with their second stage, if any) + subproblems

    # ---- anchors -------------------------------------------------------------------------
    x_start = nlp.covariance_start(nlp.u_start)
    raw0 = nlp.raw_objectives(x_start)
    scale0 = np.where(np.abs(raw0) > 1e-12, np.abs(raw0), 1.0)
    zero = np.zeros(m)
    anchors: list[tuple[RawSolution, int]] = []
    done = 0
    for k in range(m):
        w = np.eye(m)[k]
        corners = [np.full(nlp.n_variables, 0.5),
                   *(np.asarray(c, float)
                     for c in itertools.product((0.2, 0.8), repeat=nlp.n_variables))]
        starts = [lambda: x_start, *(lambda c=c: nlp.covariance_start(c) for c in corners)]
        first = None
        statuses = []
        for attempt, make_start in enumerate(starts, start=1):
            # epigraph form: minimise t subject to f̃_k <= t (the objective is then free of
            # the model, which only the constraint rows evaluate)
            upper = np.full(m, np.inf)
            upper[k] = 0.0
            x0 = make_start()
            x0 = x0.copy()
            x0[nlp.n_variables] = float(nlp.raw_objectives(x0)[k] / scale0[k])
            sol = drv.run(x0=x0, utopia=zero, span=scale0, w_t=1.0, direction=w,
                          objective_upper=upper, t_free=True)
            statuses.append(sol.status)
            if sol.success:
                first = (sol, attempt)
                break
        if first is None:
            raise SolverError("ipopt", statuses[-1],
                              f"anchor of {problem.objectives[k].index!r} failed from "
                              f"{len(starts)} starts ({', '.join(statuses)}); check bounds "
                              "and constraints")
        sol1, attempts = first
        # lexicographic second stage where the optimum is not unique: hold objective k at
        # its optimum and minimise the others (e.g. with L = 0 the electrical power does
        # not depend on k2, so its optimum is a whole segment of designs)
        eig = nlp.reduced_hessian_eigenvalues(sol1)
        drv.model_evaluations += 2
        unique = eig.size == 0 or float(eig.min()) > UNIQUE_TOL * max(1e-12, float(
            np.abs(eig).max()))
        lexicographic = False
        chosen = sol1
        if not unique:
            f_k = float(nlp.raw_objectives(sol1.x)[k] / scale0[k])
            upper = np.full(m, np.inf)
            upper[k] = f_k + HOLD_TOL * max(1.0, abs(f_k))
            x2 = sol1.x.copy()
            x2[nlp.n_variables] = 0.0
            sol2 = drv.run(x0=x2, utopia=zero, span=scale0, weights=1.0 - w,
                           objective_upper=upper)
            if sol2.success:
                lexicographic, chosen = True, sol2
        anchors.append((chosen, attempts, lexicographic))
        done += 1
        if progress:
            progress(done, total, f"anchor {problem.objectives[k].index}: {sol1.status}")

    payoff = np.array([nlp.raw_objectives(s.x) for s, _, _ in anchors])  # row j = anchor j
    utopia = np.diag(payoff).copy()
    nadir = payoff.max(axis=0)
    span = nadir - utopia
    span = np.where(span > 1e-9 * np.maximum(1.0, np.abs(utopia)), span,
                    np.maximum(1.0, np.abs(utopia)) * 1e-3)
    phi = ((payoff - utopia) / span).T  # column j = scaled anchor j

    # ---- subproblems ---------------------------------------------------------------------
    n_sub = int(points) - m
    if method in ("nbi", "nbi-equality", "weighted"):
        grid = simplex_grid(m, n_sub + m)
        grid = np.array([b for b in grid if np.max(b) < 1.0 - 1e-12])[:n_sub] if n_sub else \
            np.zeros((0, m))
        keys = grid
        anchor_keys = np.eye(m)
    else:  # epsilon on the objectives 2..m
        if m == 2:
            eps = np.linspace(0.0, 1.0, n_sub + 2)[1:-1].reshape(-1, 1)
        else:
            k_side = max(2, int(math.ceil(math.sqrt(n_sub))))
            lin = np.linspace(0.0, 1.0, k_side + 2)[1:-1]
            full = np.array(list(itertools.product(lin, repeat=m - 1)))
            eps = _farthest_subset(full, n_sub) if n_sub else np.zeros((0, m - 1))
        keys = eps[:n_sub]
        anchor_keys = ((payoff - utopia) / span)[:, 1:]
    direction = phi @ np.ones(m)
    direction = np.maximum(direction, 0.1 * np.max(direction)) if np.max(direction) > 0 \
        else np.ones(m)
    direction = direction / np.linalg.norm(direction)

    solved_keys: list[np.ndarray] = [anchor_keys[j] for j in range(m)]
    solved_x: list[np.ndarray] = [s.x for s, _, _ in anchors]
    solved_lam: list[tuple[np.ndarray, np.ndarray] | None] = [None] * m

    def subproblem(key: np.ndarray) -> tuple[dict[str, Any], dict[str, Any]]:
        if method in ("nbi", "nbi-equality"):
            a = phi @ key
            args = dict(w_t=1.0, direction=direction, objective_upper=a, t_free=True)
            if method == "nbi-equality":
                args["objective_lower"] = a
            return args, {"beta": key.tolist(), "reference_point_scaled": a.tolist(),
                          "direction_scaled": direction.tolist()}
        if method == "weighted":
            return dict(weights=key), {"weights": key.tolist()}
        upper = np.concatenate([[np.inf], key])
        return (dict(weights=np.eye(m)[0], objective_upper=upper),
                {"epsilon_scaled": key.tolist(),
                 "epsilon": (utopia[1:] + key * span[1:]).tolist()})

    def with_t(x0: np.ndarray, args: dict[str, Any]) -> np.ndarray:
        if not args.get("t_free"):
            x = x0.copy()
            x[nlp.n_variables] = 0.0
            return x
        f = (nlp.raw_objectives(x0) - utopia) / span
        x = x0.copy()
        x[nlp.n_variables] = float(np.max((f - args["objective_upper"]) / direction))
        return x

    def solve_path(path: list[int], report: Progress | None, done: int
                   ) -> list[tuple[Any, ...] | FailedPoint]:
        """Solve the subproblems ``path`` in order, each warm-started from the solved point
        nearest in parameter space (the anchors and this path's own points), then check all
        of them at once on the numeric path; a point that fails its check goes on with its
        next starts, each checked on its own (as a failed solve does)."""
        keys_seen = list(solved_keys)
        x_seen = list(solved_x)
        lam_seen = list(solved_lam)

        def solve_from(starts: list[Callable[[], np.ndarray]], tried: int, near: int,
                       args: dict[str, Any], statuses: list[str]
                       ) -> tuple[RawSolution | None, int]:
            """The first successful solve from ``starts[tried:]``, and its attempt number;
            the statuses of the failed ones are appended to ``statuses``."""
            for attempt in range(tried + 1, len(starts) + 1):
                lam = lam_seen[near] if (attempt == 1 and warm_start and dual) else None
                extra = {} if lam is None else {"lam_x0": lam[0], "lam_g0": lam[1]}
                sol = drv.run(x0=with_t(starts[attempt - 1](), args), utopia=utopia,
                              span=span, **args, **extra)
                if sol.success:
                    return sol, attempt
                statuses.append(sol.status)
            return None, len(starts)

        pending = []
        for idx in path:
            key = keys[idx]
            args, params = subproblem(key)
            near = _nearest(np.asarray(keys_seen), key)
            starts: list[Callable[[], np.ndarray]] = []
            if warm_start:
                starts.append(lambda near=near: x_seen[near])
            starts += [lambda: x_start,
                       lambda: nlp.covariance_start(np.full(nlp.n_variables, 0.5))]
            if warm_start:
                nearest_anchor = int(np.argmin([np.linalg.norm(key - anchor_keys[j])
                                                for j in range(m)]))
                starts.append(lambda j=nearest_anchor: anchors[j][0].x)
            statuses: list[str] = []
            sol, attempt = solve_from(starts, 0, near, args, statuses)
            pending.append((args, params, starts, near, statuses, sol, attempt))
            if sol is not None:
                keys_seen.append(key)
                x_seen.append(sol.x)
                lam_seen.append((sol.lam_x, sol.lam_g))
            done += 1
            if report:
                report(done, total, statuses[-1] if sol is None else sol.status)
        checks = iter(drv.numeric_checks([e[5] for e in pending if e[5] is not None]))
        out: list[tuple[Any, ...] | FailedPoint] = []
        for args, params, starts, near, statuses, sol, attempt in pending:
            check = next(checks) if sol is not None else None
            while sol is not None and check is not None and check[3] is not None:
                statuses.append(check[3])
                sol, attempt = solve_from(starts, attempt, near, args, statuses)
                check = drv.numeric_check(sol) if sol is not None else None
            if sol is None:
                out.append(FailedPoint(label=method, parameters=params, status=statuses[-1],
                                       attempts=len(statuses), statuses=statuses))
            else:
                out.append((sol, method, params, attempt, check))
        return out

    order = _order_path(keys, anchor_keys[0]) if len(keys) else []
    parallel: dict[str, Any] = {"workers": 1}
    if workers == 2 and len(order) >= 4 and _FORK_AVAILABLE:
        # two independent continuation paths: the first half of the snake from its start
        # here, the second half from its far end in a forked process
        half = (len(order) + 1) // 2
        first, second = order[:half], order[half:][::-1]
        counters = ("model_evaluations", "points_evaluated", "iterations", "solves",
                    "numeric_evaluations", "solver_seconds", "check_seconds")
        drv.fetch_batch()  # before the fork: both processes check with the same evaluator

        def child() -> tuple[list[tuple[Any, ...] | FailedPoint], dict[str, float]]:
            before = {k: getattr(drv, k) for k in counters}
            out = solve_path(second, None, 0)
            return out, {k: getattr(drv, k) - before[k] for k in counters}

        with _ForkedCall(child) as call:
            results = solve_path(first, progress, done)
            (second_results, counts), timing = call.result()
        for k, v in counts.items():
            setattr(drv, k, getattr(drv, k) + v)
        done += len(first)
        for entry in second_results[::-1]:
            done += 1
            if progress:
                progress(done, total, entry.status if isinstance(entry, FailedPoint)
                         else entry[0].status)
        results += second_results[::-1]
        parallel = {"workers": 2, **timing}
    else:
        if workers == 2:
            parallel["serial_because"] = ("no fork() on this platform" if not _FORK_AVAILABLE
                                          else "fewer than 4 subproblems")
        results = solve_path(order, progress, done)
        done += len(order)

    # ---- assemble the front --------------------------------------------------------------
    front_points: list[FrontPoint] = []
    failed: list[FailedPoint] = []
    anchor_checks = drv.numeric_checks([s for s, _, _ in anchors])
    entries: list[tuple[Any, ...] | FailedPoint] = [
        (s, f"anchor:{problem.objectives[j].index}", {"anchor": j, "lexicographic": lex}, a,
         check) for j, ((s, a, lex), check) in enumerate(zip(anchors, anchor_checks))] + results
    for entry in entries:
        if isinstance(entry, FailedPoint):
            failed.append(entry)
            continue
        sol, label, params, attempts, (design, numeric, agreement, bad) = entry
        if bad is not None:
            failed.append(FailedPoint(label=label, parameters=params, status=bad,
                                      attempts=attempts, statuses=[bad]))
            continue
        lam = nlp.objective_multipliers(sol)
        if label.startswith("anchor"):
            # anchors were solved in units of the start values: weights (stage 2: the others;
            # stage 1: the anchor's own) plus the multipliers, rescaled to the front's span
            # (stage 1 is the epigraph form, without weights)
            own = np.eye(m)[params["anchor"]]
            w = 1.0 - own if params["lexicographic"] else np.zeros(m)
            normal = (w + lam) * span / scale0
        elif method == "weighted":
            normal = np.asarray(params["weights"]) + lam
        elif method == "epsilon":
            normal = np.eye(m)[0] + lam
        else:
            normal = lam
        nu, rates = _tradeoff(problem, normal, span)
        cmult = nlp.constraint_multipliers(sol)
        front_points.append(FrontPoint(
            design=design,
            indices=numeric,
            objectives={o.index: float(numeric[o.index]) for o in problem.objectives},
            constraints={c.describe(): float(c.factor * numeric[c.index])
                         for c in problem.constraints},
            status=sol.status,
            iterations=sol.iterations,
            tradeoff=rates,
            normal=nu,
            constraint_multipliers={c.describe(): float(cmult[i])
                                    for i, c in enumerate(problem.constraints)},
            label=label,
            parameters=params,
            model_agreement=float(agreement),
            attempts=attempts,
        ))
    seconds = time.perf_counter() - t_start
    stats = {
        "seconds": seconds,
        "model_evaluations": drv.model_evaluations + drv.numeric_evaluations,
        "nlp_model_callbacks": drv.model_evaluations,
        "numeric_checks": drv.numeric_evaluations,
        "points_evaluated": drv.points_evaluated,
        "iterations": drv.iterations,
        "solves": drv.solves,
        "solver_seconds": drv.solver_seconds,
        "check_seconds": drv.check_seconds,
        "subproblems": int(points),
        "formulation": nlp.formulation,
        "derivatives": nlp.derivatives,
        "warm_start": warm_start,
        "utopia": [float(s * u) for s, u in zip((o.sign for o in problem.objectives), utopia)],
        "nadir": [float(s * u) for s, u in zip((o.sign for o in problem.objectives), nadir)],
        "direction_scaled": direction.tolist(),
        "parallel": parallel,
    }
    return Front(problem=problem.describe(), points=tuple(front_points), failed=tuple(failed),
                 method=method, statistics=stats)
