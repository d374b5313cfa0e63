"""The scalarised NLP of a design problem: built once with CasADi, re-solved with IPOPT.

The model comes from the one model builder, :func:`regenopt.model.assemble` with
``backend="casadi"``, with the design variables substituted as symbols, and the indices from
:func:`regenopt.h2.indices_from_covariance` with a symbolic covariance. Every scalarisation is
the same NLP with different parameter values and bounds::

    minimise    w·f̃(u) + w_t t
    over        u in [0, 1]^n (box position of the design), t, covariance entries S
    subject to  e_lo <= f̃_i(u) - t d_i <= e_hi        (objective rows)
                g_lo <= factor_k · index_k(u) <= g_hi  (index constraints)
                t_c >= corner index c                 (epigraph rows of a corner maximum)
                A X + X Aᵀ + q Q = 0,  X = D S D      (Lyapunov rows, formulation "lyapunov")
                G - E(u) = 0                          (delay rows, models with an input delay)

with f̃_i = (sign_i · f_i − utopia_i)/range_i the scaled objectives (sign −1 for a maximised
one). Weighted sum: w = weights, t fixed at 0. ε-constraint: w = unit vector, upper bounds ε on
the other rows. Pascoletti–Serafini (the inequality form of NBI): w = 0, w_t = 1, d the
direction, e_hi = reference point a. Equality NBI: the same with e_lo = e_hi = a.

Q is the unit-intensity right-hand side of the system's noise description (never an assumed
single input ``B[:, 0]``), as :func:`regenopt.lyapunov.noise_intensity` defines it: b bᵀ for
the quarter car; for the half car B_f B_fᵀ + B_r B_rᵀ + g B_rᵀ + B_r gᵀ with g = e^{Aτ} B_f
the front impulse response after the wheelbase delay τ = (a + b)/V. The columns g (scaled
states) are NLP variables G with the rows G = E(u), E the Padé-6 scaling-and-squaring
approximant of :func:`regenopt.lyapunov.expm_casadi` with the squarings chosen from the
largest ‖A_s τ‖₁ over the design box (x :data:`DELAY_NORM_MARGIN`), evaluated with its exact
first and second derivatives by :class:`DelayExponential`; its error against the exact
numeric path (:func:`scipy.linalg.expm`) is :meth:`ScalarisedNLP.delay_error` and is printed
in ``docs/benchmarks.md``. A corner maximum (``handling_rms_worst``) is an epigraph variable
t_c ≥ every corner's value (smooth), valid since it is only minimised or bounded above.

Four formulations of the covariance (measured in ``docs/benchmarks.md``); ``"auto"`` (the
default) takes ``"reduced"`` for models with more than :data:`REDUCED_STATES` states (the
full car) and ``"lyapunov"`` otherwise (the quarter and half car):

``"lyapunov"``
    the n(n+1)/2 entries of the symmetric covariance are NLP variables and the Lyapunov
    equation is a block of equality constraints (IPOPT's sparse factorisation sees the
    block-triangular vehicle → filter structure);
``"solve"``
    X is a linear solve of the vectorised Lyapunov equation inside an MX graph; the NLP has
    only the design variables (fewer iterations, but each is far more expensive);
``"reduced"``
    the indices the problem uses are NLP variables y with the rows y − Y(u) = 0, Y computed
    per design by :class:`regenopt.optimize._reduced.ReducedIndices`: the same Lyapunov rows
    and index formulas, solved numerically (Bartels–Stewart on the scaled A_s, one Schur
    form per design), with exact first derivatives (one more Lyapunov solve per design
    variable) and the exact Hessian contraction (one adjoint Lyapunov solve and a
    forward-over-reverse product of the SX graph). For the full car the delayed columns
    are exponentiated only on the 22 vehicle states; their part in the 36 weighting-filter
    states follows exactly in the filters' constant eigenbasis
    (:func:`regenopt.optimize._reduced.filter_split`). IPOPT then factorises a KKT system of
    a few dozen rows instead of thousands (58 states: 1711 covariance entries). Not with
    uncertain parameters;
``"eliminated"``
    the indices as the batch evaluator's eliminated covariance graph of the design
    (:mod:`regenopt.optimize._eliminated`: the symbolic block elimination of the Lyapunov
    equation from the same builder, the registry's formulas; the graph of
    :func:`regenopt.batch.cached_evaluator`, cached on disk), inlined into the NLP, which
    then has only the design variables, t and the epigraph variables (4 variables and 4 rows
    for the reference problem, against 95). Its gradient, constraint Jacobian and Hessian of
    the Lagrangian (CasADi's exact AD of that graph) are compiled to C with the system
    compiler once per problem and machine (6-12 s on 2 busy cores, then cached on disk like
    the batch's kernels; :attr:`ScalarisedNLP.derivatives` says which ran): in CasADi's
    virtual machine they cost as much as the 91 Lyapunov rows save. Without a compiler
    (``$REGENOPT_CC=none``) CasADi evaluates them. Quarter cars without uncertain
    parameters only.

X is scaled by the numeric covariance of the start design, ``X = D S D`` with D the RMS of
each state there, so that the entries of S are of order one although the states' magnitudes
differ by six orders.

A robust problem (``DesignProblem.uncertain``, quarter car) adds one copy of the model per
scenario s (:meth:`DesignProblem.scenarios`: the same builder, CasADi backend, the design
symbols shared, the scenario's parameters substituted; each copy's covariance scaled by its
own start covariance and, in the ``"lyapunov"`` formulation, its entries NLP variables with
their own Lyapunov rows). The statistics over the scenarios (weights w_s) are smooth
expressions of the copies, so IPOPT keeps exact first and second derivatives:
``INDEX_mean`` = Σ w_s f_s, ``INDEX_std`` = sqrt(Σ w_s (f_s − mean)²) (smooth where > 0; a
std that is 0 at the start design is refused), ``INDEX_worst`` an epigraph variable r with
rows r − f_s >= 0 (a maximum; f_s − r >= 0 for the minimum of a maximised index), valid since
the problem only minimises it or bounds it above (maximises / bounds below). The nominal copy
stays (its indices are reported and may be objectives too).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Mapping, Sequence

import numpy as np
import scipy.linalg

from .. import lyapunov
from ..errors import ModelError, ParameterError, caused_by_interrupt
from ..h2 import indices_from_covariance
from ..model import assemble
from ..vehicles import corner_name
from ..uncertainty import robust_value, worst_is_maximum
from ._eliminated import compiled_derivatives, eliminated_graph, eliminated_indices
from ._reduced import ReducedIndices, filter_split
from .problem import DesignProblem, corner_maximum_of

__all__ = ["ScalarisedNLP", "RawSolution", "IPOPT_SUCCESS", "DELAY_NORM_MARGIN",
           "FORMULATIONS", "REDUCED_STATES"]

#: The covariance formulations of :class:`ScalarisedNLP`.
FORMULATIONS = ("auto", "lyapunov", "solve", "reduced", "eliminated")

#: ``formulation="auto"`` takes ``"reduced"`` for models with more states than this (the
#: full car, 58), ``"lyapunov"`` otherwise (the quarter car, 13, and the half car, 26, keep
#: the NLP they had; docs/benchmarks.md).
REDUCED_STATES = 40

#: Safety factor on the largest ‖A_s τ‖₁ seen over the design box when choosing the squarings
#: of the delay exponential (each factor 2 costs one more squaring).
DELAY_NORM_MARGIN = 1.25


#: IPOPT return statuses that count as a solved point.
IPOPT_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class RawSolution:
    """What one IPOPT solve returned (box positions, not physical units).

    Attributes
    ----------
    x : numpy.ndarray
        Full primal vector (box position u, t, covariance entries).
    lam_x, lam_g : numpy.ndarray
        Multipliers of the variable bounds and of the constraint rows (CasADi sign: > 0 at an
        active upper bound).
    status : str
        IPOPT return status.
    success : bool
    iterations : int
    model_evaluations : int
        NLP callbacks that evaluate the model or its derivatives in this solve (see
        :meth:`ScalarisedNLP.solve`).
    points_evaluated : int
        Evaluations of the constraint function (one per trial design).
    parameters : numpy.ndarray
        The NLP parameter vector of the solve.
    fixed : numpy.ndarray
        Which primal variables had equal bounds (t outside the NBI forms).
    """

    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    status: str
    success: bool
    iterations: int
    model_evaluations: int
    points_evaluated: int
    parameters: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fixed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


class ScalarisedNLP:
    """One CasADi/IPOPT NLP for every scalarisation of ``problem`` (built once).

    Parameters
    ----------
    problem : DesignProblem
    formulation : {"auto", "lyapunov", "solve", "reduced", "eliminated"}
        Covariance as constrained NLP variables, as a linear solve in the graph, solved
        numerically per design, or the batch evaluator's eliminated graph of the design with
        compiled derivatives (module notes); ``"auto"`` takes ``"reduced"`` above
        :data:`REDUCED_STATES` states, ``"lyapunov"`` otherwise.
    ipopt_options : mapping, optional
        Extra IPOPT options (``{"tol": 1e-10}``), without the ``ipopt.`` prefix.
    delay_margin : float, optional
        Safety factor on the largest ‖A_s τ‖₁ over the design box when choosing the
        squarings of the delay exponential (models with an input delay only).
    delay_hessian : bool, optional
        Include the second derivatives of the delay exponential in the Hessian of the
        Lagrangian (default True; without them the half-car front took twice the IPOPT
        iterations and 2.4x the time, docs/benchmarks.md).
    eliminate_filter : bool, optional
        Eliminate the covariance of the comfort filter (a constant block driven by the
        vehicle) exactly, through the constant inverse of its Lyapunov operator, instead of
        keeping its entries as NLP variables. Default False: with the ISO 2631-1 filter the
        elimination takes the covariance variables from 91 to 55 but densifies the Hessian,
        and was measured slower (docs/benchmarks.md).
    split_filters : bool, optional
        ``"reduced"`` with an input delay: exponentiate only the vehicle block and take the
        weighting filters' part of the delayed columns from their eigenbasis (default True;
        False: the Padé exponential of the whole state, as the other formulations).

    Attributes
    ----------
    derivatives : str
        How IPOPT's functions are evaluated: ``"CasADi"`` (its virtual machine); for
        ``"eliminated"`` the compiled library and whether it was compiled now or found in
        the cache, or why it was not compiled.

    Raises
    ------
    ParameterError
        For an unknown ``formulation``, or one that does not apply to the problem
        (``"reduced"`` or ``"eliminated"`` with uncertain parameters, ``"eliminated"``
        elsewhere than on a quarter car).

    Examples
    --------
    >>> from regenopt.optimize import get_problem, ScalarisedNLP
    >>> nlp = ScalarisedNLP(get_problem("zuo2013-regen"))
    >>> nlp.n_objectives, nlp.n_states
    (3, 13)
    """

    def __init__(self, problem: DesignProblem, *,
                 formulation: Literal["auto", "lyapunov", "solve", "reduced",
                                      "eliminated"] = "auto",
                 ipopt_options: Mapping[str, Any] | None = None,
                 eliminate_filter: bool = False,
                 delay_margin: float = DELAY_NORM_MARGIN,
                 delay_hessian: bool = True,
                 split_filters: bool = True) -> None:
        import casadi as ca

        if formulation not in FORMULATIONS:
            raise ParameterError(f"formulation must be one of {', '.join(FORMULATIONS)}; "
                                 f"got {formulation!r}")
        self.problem = problem
        nv = len(problem.variables)
        m = len(problem.objectives)
        self.n_objectives = m
        self.n_variables = nv
        self.n_constraints = len(problem.constraints)
        structure = problem.structure()

        # ---- start design and covariance scaling (numeric path of the same builder) -------
        self.u_start = np.array([v.to_unit(problem.initial_design()[v.name])
                                 for v in problem.variables])
        start_values = problem.design_values(problem.initial_design())
        start_system = assemble(structure, start_values, backend="numpy")
        X0 = lyapunov.covariance(start_system)
        self._scale = np.sqrt(np.maximum(np.diag(X0), 1e-300))
        n = X0.shape[0]
        self.n_states = n
        self.states = start_system.states
        noise = start_system.noise
        self._noise_cols = list(start_system.noise_columns)
        self.delays = tuple(float(d) for d in noise.delays)
        self._delay_pairs = lyapunov.delayed_pairs(noise)
        self.delayed = bool(self._delay_pairs)
        if eliminate_filter and (len(self._noise_cols) != 1 or self.delayed):
            raise ParameterError("eliminate_filter needs a model with one undelayed noise "
                                 "input (the quarter car)")
        if formulation == "auto":
            formulation = ("reduced" if n > REDUCED_STATES and not problem.uncertain
                           and not eliminate_filter else "lyapunov")
        if formulation == "reduced" and (problem.uncertain or eliminate_filter):
            raise ParameterError("formulation 'reduced' does not take uncertain parameters "
                                 "or eliminate_filter; use 'lyapunov'")
        self.formulation = formulation
        reduced = formulation == "reduced"
        eliminated = formulation == "eliminated"
        self._batch = eliminated_graph(problem, eliminate_filter) if eliminated else None

        # ---- epigraph variables of corner maxima (handling_rms_worst) ----------------------
        used = [o.index for o in problem.objectives] + [c.index for c in problem.constraints]
        self.epigraph = tuple(dict.fromkeys(k for k in used if corner_maximum_of(k)))
        ne = len(self.epigraph)
        self.n_epigraph = ne

        # ---- variables -------------------------------------------------------------------
        SYM = ca.MX if formulation == "solve" else ca.SX
        u = SYM.sym("u", nv)
        t = SYM.sym("t")
        eps = SYM.sym("e", ne)
        design = {v.name: v.from_unit(u[k], exp=ca.exp) for k, v in enumerate(problem.variables)}
        system = assemble(structure, problem.design_values(design), backend="casadi")
        D = ca.diag(ca.DM(self._scale))
        Dinv = ca.diag(ca.DM(1.0 / self._scale))
        A_s = Dinv @ system.A @ D
        B_full = Dinv @ system.B
        # the delayed impulse responses e^{A_s d} b_j (scaled states) enter as symbols G of
        # the core graph; outside it they are the Padé expm of A_s (see _delay_columns)
        G = SYM.sym("G", n, len(self._delay_pairs))
        delayed = {pair: G[:, k] for k, pair in enumerate(self._delay_pairs)}
        if len(self._noise_cols) == 1 and not self.delayed:
            B_s = Dinv @ system.B[:, self._noise_cols[0]]
            Q_s = B_s @ B_s.T
        else:
            B_s = None
            Q_s = lyapunov.noise_rhs(B_full, noise, self._noise_cols, delayed)
        pairs = [(i, j) for j in range(n) for i in range(j, n)]
        filt = (self._constant_block(system, n)
                if formulation == "lyapunov" and eliminate_filter else [])
        self.eliminated_states = tuple(self.states[k] for k in filt)
        if eliminated:
            # the indices as the batch evaluator's eliminated covariance graph of the design
            # (one SX graph, inlined: exact derivatives by CasADi's AD, no S variables)
            lyap_rows = SYM(0, 1)
            x = ca.vertcat(u, t, eps)
            self._S_start = np.zeros(0)
            self._pairs = []
        elif formulation in ("lyapunov", "reduced"):
            free = [(i, j) for i, j in pairs if not (i in filt and j in filt)]
            S_entries = SYM.sym("S", len(free))
            S = SYM(n, n)
            for k, (i, j) in enumerate(free):
                S[i, j] = S_entries[k]
                S[j, i] = S_entries[k]
            if filt:
                self._fill_constant_block(S, A_s, B_s, system.q, filt)
            residual = A_s @ S + S @ A_s.T + system.q * Q_s
            lyap_rows = ca.vertcat(*[residual[i, j] for i, j in free])
            x = ca.vertcat(u, t, eps, S_entries)
            corr0 = X0 / np.outer(self._scale, self._scale)
            self._pairs = free
            self._S_start = np.array([corr0[i, j] for i, j in free])
        else:
            eye = ca.DM.eye(n)
            K = ca.kron(eye, A_s) + ca.kron(A_s, eye)
            vec_s = ca.solve(K, -system.q * ca.vec(Q_s))
            S = ca.reshape(vec_s, n, n)
            S = 0.5 * (S + S.T)
            lyap_rows = SYM(0, 1)
            x = ca.vertcat(u, t, eps)
            self._S_start = np.zeros(0)
            self._pairs = []
        if eliminated:
            indices = eliminated_indices(self._batch, problem.design_values(design))
        else:
            indices = indices_from_covariance(system, D @ S @ D, backend="casadi")
        if reduced:
            # the NLP sees only the indices it uses, as variables y (see below); the
            # covariance entries and the Lyapunov rows go to the numeric evaluator
            lyap_full = lyap_rows
            lyap_rows = SYM(0, 1)
            x = ca.vertcat(u, t, eps)
            self._S_start = np.zeros(0)
            self._pairs = []
            full_indices = indices
            needed = tuple(dict.fromkeys(
                name for item in used
                for name in ([corner_name(c, corner_maximum_of(item))
                              for c in system.structure.topology.corners]
                             if corner_maximum_of(item) else [item])))
            y = SYM.sym("y", len(needed))
            indices = {k: y[i] for i, k in enumerate(needed)}
            for name in self.epigraph:
                indices[name] = ca.mmax(ca.vertcat(*[
                    indices[corner_name(c, corner_maximum_of(name))]
                    for c in system.structure.topology.corners]))
            x = ca.vertcat(x, y)
            self.reduced_indices = needed
        # a robust problem: one covariance copy per scenario (its variables and Lyapunov rows
        # appended), the statistics and the scenarios' indices added to ``indices``
        scen_x, scen_rows, robust_epi, robust_smooth = self._scenario_copies(
            structure, design, start_values, indices, SYM, eliminate_filter)
        x = ca.vertcat(x, scen_x)
        lyap_rows = ca.vertcat(lyap_rows, scen_rows)
        self.index_names = tuple(full_indices if reduced else indices)
        self._start_indices = indices_from_covariance(start_system, X0)

        # ---- parameters: utopia, range, weights, w_t, direction --------------------------
        p = SYM.sym("p", 3 * m + 1 + m)
        utopia, span, weights = p[0:m], p[m:2 * m], p[2 * m:3 * m]
        w_t, direction = p[3 * m], p[3 * m + 1:4 * m + 1]
        # smooth form: a corner maximum is its epigraph variable e >= every corner's value
        smooth = {**indices, **robust_smooth}
        epi_rows = list(robust_epi)
        corner_names = system.structure.topology.corners
        for k, name in enumerate(self.epigraph):
            smooth[name] = eps[k]
            local = corner_maximum_of(name)
            epi_rows += [eps[k] - indices[corner_name(c, local)] for c in corner_names]
        epi_rows = ca.vertcat(*epi_rows) if epi_rows else SYM(0, 1)
        raw_obj = ca.vertcat(*[o.sign * indices[o.index] for o in problem.objectives])
        smooth_obj = ca.vertcat(*[o.sign * smooth[o.index] for o in problem.objectives])
        scaled = (smooth_obj - utopia) / span
        obj_rows = scaled - t * direction
        con_rows = ca.vertcat(*[c.factor * smooth[c.index] for c in problem.constraints]) \
            if problem.constraints else SYM(0, 1)
        f = ca.dot(weights, scaled) + w_t * t
        g = ca.vertcat(obj_rows, con_rows, epi_rows, lyap_rows)
        self._n_lyap = lyap_rows.shape[0]
        self._n_epi_rows = epi_rows.shape[0]
        index_vec = ca.vertcat(*indices.values())

        self.delay_squarings = 0
        self.delay_split = None
        self._n_tied = 0   # rows V - F(u) = 0 of callback variables (G or y)
        hess_lag = jac_g = None
        if self.delayed:
            # The delayed impulse responses G = e^{A_s d} b_j: the Padé-6 scaling-and-squaring
            # approximant of lyapunov.expm_casadi, evaluated with its exact first and second
            # derivatives in u by DelayExponential (numpy forward mode; CasADi's MX
            # derivatives of the same chain were measured ~5x slower).
            noise_B = ca.horzcat(*[B_full[:, c] for c in self._noise_cols])
            if ca.jacobian(ca.vec(noise_B), u).nnz() > 0:
                raise ParameterError("a design variable changes the noise input matrix B "
                                     "(e.g. tyre damping); not supported with an input delay")
            B_num = np.array(ca.evalf(ca.substitute(B_full, u, ca.DM(self.u_start))))
            # "reduced": only the vehicle block is exponentiated, the filters' part of the
            # delayed columns follows exactly (_reduced.filter_split)
            self.delay_split = filter_split(
                A_s, B_num[:, [self._noise_cols[j] for j, _ in self._delay_pairs]],
                [d for _, d in self._delay_pairs]) if reduced and split_filters else None
            block = (list(self.delay_split.vehicle) if self.delay_split is not None
                     else list(range(n)))
            A_d = A_s[block, block] if self.delay_split is not None else A_s
            self.delay_squarings = self._choose_squarings(structure, delay_margin, block)
            dA = ca.jacobian(ca.vec(A_d), u)
            A_fun = ca.Function("regenopt_state_matrix", [u],
                                [A_d, dA, ca.jacobian(ca.vec(dA), u)])
            self._delay = lyapunov.DelayExponential(A_fun, B_num[block][:, self._noise_cols],
                                           [(self._noise_cols.index(self._noise_cols[j]), d)
                                            for j, d in self._delay_pairs],
                                           self.delay_squarings)
            E_cb, JE_cb, HE_cb = _delay_callbacks(self._delay)
            self._callbacks = (E_cb, JE_cb, HE_cb)
            self._G_of_u = E_cb
        if reduced:
            # the indices y the NLP uses are variables with the rows y - Y(u) = 0, Y the
            # numeric covariance and its sensitivities (regenopt.optimize._reduced)
            self._reduced = ReducedIndices(u, S_entries, ca.vec(G), lyap_full, A_s,
                                           ca.vertcat(*[full_indices[k] for k in needed]),
                                           ca.vertcat(*full_indices.values()),
                                           self._delay if self.delayed else None,
                                           self.delay_split if self.delayed else None)
            Y_cb, JY_cb, HY_cb = _delay_callbacks(self._reduced, "reduced_indices")
            self._reduced_callbacks = (Y_cb, JY_cb, HY_cb)
            self._n_tied = len(needed)
            x, p, f, g, (raw_obj, index_vec, lyap_rows), hess_lag, jac_g = _callback_rows(
                x, p, f, g, [raw_obj, index_vec, lyap_rows], nv, x.shape[0] - len(needed),
                (Y_cb, JY_cb, HY_cb), second_order=True)
        elif self.delayed:
            # G are NLP variables (appended to x) with the equality rows G - E(u) = 0. The
            # model, the Lyapunov rows and the indices stay one SX graph; the Jacobian and the
            # Hessian of the Lagrangian are that graph's plus E's (a dense n·k x nv and
            # nv x nv block).
            nk = n * len(self._delay_pairs)
            self._n_tied = nk
            x, p, f, g, (raw_obj, index_vec, lyap_rows), hess_lag, jac_g = _callback_rows(
                ca.vertcat(x, ca.vec(G)), p, f, g, [raw_obj, index_vec, lyap_rows], nv,
                x.shape[0], self._callbacks, second_order=delay_hessian)
        if self.delayed and not reduced:
            self._G = ca.Function("delay_columns_at", [x], [self._G_of_u(x[:nv])])

        opts = {
            "print_time": False,
            "show_eval_warnings": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-8,
            "ipopt.max_iter": 100,
            # measured on the reference front (docs/benchmarks.md): primal-dual warm starts
            # from the neighbour with the adaptive barrier update take ~5 iterations a point
            "ipopt.mu_strategy": "adaptive",
            "ipopt.warm_start_init_point": "yes",
            # keep the design exactly inside its bounds (IPOPT relaxes them by 1e-8 else)
            "ipopt.bound_relax_factor": 0.0,
        }
        self.ipopt_options = dict(ipopt_options or {})
        for key, value in self.ipopt_options.items():
            opts[f"ipopt.{key}"] = value
        #: whether solves accept the neighbour's multipliers (IPOPT warm_start_init_point)
        self.warm_start_duals = opts["ipopt.warm_start_init_point"] == "yes"
        if hess_lag is not None:
            opts["hess_lag"] = hess_lag
            opts["jac_g"] = jac_g
        self.derivatives = "CasADi"
        if eliminated:
            functions, detail = compiled_derivatives(x, p, f, g)
            if functions is not None:
                opts.update(grad_f=functions["nlp_grad_f"], jac_g=functions["nlp_jac_g"],
                            hess_lag=functions["nlp_hess_l"])
                self.derivatives = detail
            else:
                self.derivatives = f"CasADi (not compiled: {detail})"
        self._solver = ca.nlpsol("regenopt_front", "ipopt", {"x": x, "p": p, "f": f, "g": g},
                                 opts)
        self._raw_objectives = ca.Function("raw_objectives", [x], [raw_obj])
        self._indices = ca.Function("indices", [x], [index_vec])
        self._residual = ca.Function("lyapunov_residual", [x], [lyap_rows])
        self.n_x = x.shape[0]
        self.n_g = g.shape[0]
        self._cons_lb = np.array([-np.inf if c.lower is None else c.lower
                                  for c in problem.constraints])
        self._cons_ub = np.array([np.inf if c.upper is None else c.upper
                                  for c in problem.constraints])

    # ---- the wheelbase delay ---------------------------------------------------------------
    def _scaled_numeric(self, structure: Any, u: Sequence[float]) -> tuple[np.ndarray,
                                                                            np.ndarray]:
        """Scaled numeric A_s = D⁻¹ A D and B_s = D⁻¹ B at box position ``u``."""
        values = self.problem.design_values(self.design_of(u))
        system = assemble(structure, values, backend="numpy")
        Dinv = 1.0 / self._scale
        return (Dinv[:, None] * np.asarray(system.A) * self._scale[None, :],
                Dinv[:, None] * np.asarray(system.B))

    def _choose_squarings(self, structure: Any, margin: float,
                          block: Sequence[int] | None = None) -> int:
        """Squarings of the Padé-6 exponential: from the largest ‖A_s d‖₁ over the start
        design and the corners of the design box (at most 64 of them), times ``margin``
        (A_s restricted to the states ``block`` where given)."""
        import itertools

        nv = self.n_variables
        designs = [self.u_start, np.full(nv, 0.5)]
        if nv <= 6:
            designs += [np.array(c, float) for c in itertools.product((0.0, 1.0), repeat=nv)]
        else:
            designs += [np.zeros(nv), np.ones(nv)]
        d_max = max(d for _, d in self._delay_pairs)
        norm = 0.0
        for uu in designs:
            try:
                A_s, _ = self._scaled_numeric(structure, uu)
            except ModelError:
                continue
            if block is not None:
                A_s = A_s[np.ix_(block, block)]
            norm = max(norm, float(np.linalg.norm(A_s * d_max, 1)))
        self.delay_norm = norm
        return lyapunov.squarings_for(margin * norm)

    def _delay_columns(self, A_s: Any, B_s: Any) -> Any:
        """The columns e^{A_s d} b_j of every delayed pair (CasADi, Padé 6, squarings as
        chosen), as one n x k matrix."""
        import casadi as ca

        cols = []
        cache: dict[float, Any] = {}
        for j, d in self._delay_pairs:
            if d not in cache:
                cache[d] = lyapunov.expm_casadi(A_s * d, squarings=self.delay_squarings)
            cols.append(ca.mtimes(cache[d], B_s[:, self._noise_cols[j]]))
        return ca.horzcat(*cols)

    def delay_error(self, x: np.ndarray) -> float:
        """Largest relative error of the NLP's delayed impulse responses e^{A_s d} b_j
        (Padé 6, scaling and squaring) against :func:`scipy.linalg.expm` at primal ``x``
        (0 for a model without delays): max |g - g_exact| / max |g_exact| over the columns."""
        if not self.delayed:
            return 0.0
        A_s, B_s = self._scaled_numeric(self.problem.structure(), x[: self.n_variables])
        G = (self._reduced.delayed_columns(x[: self.n_variables])
             if self.formulation == "reduced" else np.array(self._G(x)))
        G = G.reshape(-1, order="F").reshape((self.n_states, len(self._delay_pairs)),
                                              order="F")
        worst = 0.0
        for k, (j, d) in enumerate(self._delay_pairs):
            exact = scipy.linalg.expm(A_s * d) @ B_s[:, self._noise_cols[j]]
            worst = max(worst, float(np.max(np.abs(G[:, k] - exact))
                                     / max(np.max(np.abs(exact)), 1e-300)))
        return worst

    # ---- scenario copies (robust problems) -------------------------------------------------
    def _scenario_copies(self, structure: Any, design: Mapping[str, Any],
                         start_values: Mapping[str, float], indices: dict[str, Any], SYM: Any,
                         eliminate_filter: bool) -> tuple[Any, Any, list[Any], dict[str, Any]]:
        """The model once per scenario of a robust problem (the same builder, CasADi backend,
        each covariance scaled by its own start covariance), and the robust statistics.

        Returns the scenario variables (covariance entries per scenario in the
        ``"lyapunov"`` formulation, then one epigraph variable r per ``_worst`` index), their
        Lyapunov rows, the epigraph rows (r - f_s >= 0 for a maximum over the scenarios,
        f_s - r >= 0 for a minimum) and the smooth stand-ins {robust name: r}. ``indices``
        gains ``scenarioK.INDEX`` and every robust name (mean Σ w_s f_s, std
        sqrt(Σ w_s (f_s - mean)²), worst the exact max/min of the f_s)."""
        import casadi as ca

        problem = self.problem
        self.scenarios = problem.scenarios()
        self._scenario_data: list[tuple[dict[str, float], np.ndarray]] = []
        self.robust_variables: tuple[tuple[str, bool], ...] = ()
        if not self.scenarios:
            return SYM(0, 1), SYM(0, 1), [], {}
        if self.delayed or len(self._noise_cols) != 1 or eliminate_filter:
            raise ParameterError("uncertain parameters need a model with one undelayed noise "
                                 "input (the quarter car) and eliminate_filter=False")
        entries, rows = [], []
        per: dict[str, list[Any]] = {k: [] for k in problem.robust_indices}
        for scenario in self.scenarios:
            change = problem.scenario_values(scenario)
            X0 = lyapunov.covariance(assemble(structure, {**start_values, **change},
                                              backend="numpy"))
            scale = np.sqrt(np.maximum(np.diag(X0), 1e-300))
            self._scenario_data.append((change, scale))
            system = assemble(structure, {**problem.design_values(design), **change},
                              backend="casadi")
            X, s_entries, s_rows = self._covariance_copy(system, scale, SYM, scenario.label)
            entries.append(s_entries)
            rows.append(s_rows)
            values = indices_from_covariance(system, X, backend="casadi")
            for k in per:
                per[k].append(values[k])
                indices[f"{scenario.label}.{k}"] = values[k]
        weights = [s.weight for s in self.scenarios]
        extreme = (lambda v, maximum: (ca.mmax if maximum else ca.mmin)(ca.vertcat(*v)))
        smooth: dict[str, Any] = {}
        epi: list[Any] = []
        worst: list[tuple[str, bool]] = []
        r_vars = []
        for item in list(problem.objectives) + list(problem.constraints):
            if item.statistic is None or item.index in indices:
                continue
            maximum = worst_is_maximum(item.base_index)
            f = per[item.base_index]
            indices[item.index] = robust_value(item.statistic, f, weights, maximum=maximum,
                                               sqrt=ca.sqrt, worst=extreme)
            if item.statistic == "worst":
                r = SYM.sym(f"r_{item.index}")
                r_vars.append(r)
                smooth[item.index] = r
                epi += [(r - fs) if maximum else (fs - r) for fs in f]
                worst.append((item.index, maximum))
        self.robust_variables = tuple(worst)
        start = self._scenario_start(self.u_start)
        if start is None:
            raise ModelError("the start design is unstable in a scenario")
        self._scenario_x0 = start
        self._check_spread(start)
        return ca.vertcat(*entries, *r_vars), ca.vertcat(*rows), epi, smooth

    def _covariance_copy(self, system: Any, scale: np.ndarray, SYM: Any, label: str
                         ) -> tuple[Any, Any, Any]:
        """The covariance X = D S D of one scenario's model (one undelayed noise input):
        S as NLP variables with the Lyapunov rows (``"lyapunov"``), or a linear solve."""
        import casadi as ca

        n = scale.size
        D = ca.diag(ca.DM(scale))
        Dinv = ca.diag(ca.DM(1.0 / scale))
        A_s = Dinv @ system.A @ D
        b = Dinv @ system.B[:, system.noise_columns[0]]
        Q_s = b @ b.T
        if self.formulation != "lyapunov":
            eye = ca.DM.eye(n)
            K = ca.kron(eye, A_s) + ca.kron(A_s, eye)
            S = ca.reshape(ca.solve(K, -system.q * ca.vec(Q_s)), n, n)
            return D @ (0.5 * (S + S.T)) @ D, SYM(0, 1), SYM(0, 1)
        pairs = [(i, j) for j in range(n) for i in range(j, n)]
        entries = SYM.sym(f"S_{label}", len(pairs))
        S = SYM(n, n)
        for k, (i, j) in enumerate(pairs):
            S[i, j] = entries[k]
            S[j, i] = entries[k]
        residual = A_s @ S + S @ A_s.T + system.q * Q_s
        return D @ S @ D, entries, ca.vertcat(*[residual[i, j] for i, j in pairs])

    def _scenario_start(self, u: Sequence[float]) -> np.ndarray | None:
        """The scenario variables at box position ``u`` from each scenario's exact covariance
        (None when a scenario is unstable there); empty for a nominal problem."""
        if not self.scenarios:
            return np.zeros(0)
        problem = self.problem
        values = problem.design_values(self.design_of(u))
        structure = problem.structure()
        parts: list[np.ndarray] = []
        per: dict[str, list[float]] = {k: [] for k in problem.robust_indices}
        for change, scale in self._scenario_data:
            system = assemble(structure, {**values, **change}, backend="numpy")
            try:
                X = lyapunov.covariance(system)
            except ModelError:
                return None
            if self.formulation == "lyapunov":
                corr = X / np.outer(scale, scale)
                n = scale.size
                parts.append(np.array([corr[i, j] for j in range(n) for i in range(j, n)]))
            numeric = indices_from_covariance(system, X)
            for k in per:
                per[k].append(float(numeric[k]))
        self._start_spread = per
        r = [max(per[name[: name.rindex("_worst")]]) if maximum else
             min(per[name[: name.rindex("_worst")]]) for name, maximum in self.robust_variables]
        return np.concatenate(parts + [np.array(r, dtype=float)])

    def _check_spread(self, start: np.ndarray) -> None:
        """Refuse an ``INDEX_std`` that is 0 at the start design: the uncertain parameters do
        not change that index, and sqrt is not differentiable at 0."""
        weights = np.array([s.weight for s in self.scenarios])
        for item in list(self.problem.objectives) + list(self.problem.constraints):
            if item.statistic != "std":
                continue
            f = np.array(self._start_spread[item.base_index])
            mean = float(weights @ f)
            if not float(weights @ (f - mean) ** 2) > (1e-12 * max(abs(mean), 1e-300)) ** 2:
                raise ParameterError(
                    f"{item.index!r} is 0 at the start design: the uncertain parameters do "
                    f"not change {item.base_index} (and its standard deviation is not "
                    "differentiable there); use INDEX_mean or INDEX_worst")

    # ---- block structure -------------------------------------------------------------------
    @staticmethod
    def _constant_block(system: Any, n: int) -> list[int]:
        """States of a trailing block that nothing else depends on and whose own dynamics
        are constant (the comfort weighting filter): A[other, block] = 0, A[block, block]
        numeric. Their covariance is eliminated exactly (see :meth:`_fill_constant_block`)."""
        block = [k for k, name in enumerate(system.states) if name.startswith("comfort_filter")]
        if not block:
            return []
        others = [k for k in range(n) if k not in block]
        A = system.A
        for i in others:
            for j in block:
                if not A[i, j].is_zero():
                    return []
        for i in block:
            for j in block:
                if not A[i, j].is_constant():
                    return []
        return block

    @staticmethod
    def _fill_constant_block(S: Any, A_s: Any, B_s: Any, q: Any, block: list[int]) -> None:
        """Write the covariance of the constant block into S as an exact linear function of
        the cross covariance: A_ff S_ff + S_ff A_ffᵀ + (A_fo S_of + S_fo A_foᵀ + q b_f b_fᵀ) = 0
        with the constant operator of A_ff inverted once, numerically."""
        import casadi as ca

        n = S.shape[0]
        others = [k for k in range(n) if k not in block]
        nb = len(block)
        A_ff = np.array(ca.DM(ca.evalf(A_s[block, block])))
        eye = np.eye(nb)
        K_inv = np.linalg.inv(np.kron(eye, A_ff) + np.kron(A_ff, eye))
        A_fo = A_s[block, others]
        S_of = S[others, block]
        b_f = B_s[block]
        Q = A_fo @ S_of + S_of.T @ A_fo.T + q * (b_f @ b_f.T)
        S_ff = ca.reshape(-(ca.DM(K_inv) @ ca.vec(Q)), nb, nb)
        for a, i in enumerate(block):
            for b, j in enumerate(block):
                if b >= a:
                    value = 0.5 * (S_ff[a, b] + S_ff[b, a])
                    S[i, j] = value
                    S[j, i] = value

    # ---- helpers ---------------------------------------------------------------------------
    def _epigraph_start(self, indices: Mapping[str, float]) -> list[float]:
        return [float(indices[name]) for name in self.epigraph]

    def start_vector(self, u: Sequence[float] | None = None) -> np.ndarray:
        """A primal start: box position ``u`` (default the start design), t = 0, the
        epigraph variables and the covariance of the start design."""
        uu = self.u_start if u is None else np.asarray(u, dtype=float)
        e = self._epigraph_start(self._start_indices)
        sc = self._scenario_x0 if self.scenarios else np.zeros(0)
        if self.formulation == "reduced":
            y = self._reduced.evaluate(uu)[0]
            if not np.all(np.isfinite(y)):
                y = np.array([self._start_indices[k] for k in self.reduced_indices])
            return np.concatenate([uu, [0.0], e, y])
        if self.formulation == "lyapunov":
            return np.concatenate([uu, [0.0], e, self._S_start, sc, self._delay_start(uu)])
        return np.concatenate([uu, [0.0], e, sc, self._delay_start(uu)])

    def covariance_start(self, u: Sequence[float]) -> np.ndarray:
        """A primal start at box position ``u`` with that design's exact covariance (and its
        corner maxima as the epigraph variables)."""
        design = self.design_of(u)
        values = self.problem.design_values(design)
        system = assemble(self.problem.structure(), values, backend="numpy")
        try:
            X = lyapunov.covariance(system)
        except ModelError:
            return self.start_vector(u)
        e = self._epigraph_start(indices_from_covariance(system, X)) if self.epigraph else []
        if self.formulation == "reduced":
            y = self._reduced.evaluate(np.asarray(u, dtype=float))[0]
            if not np.all(np.isfinite(y)):
                return self.start_vector(u)
            return np.concatenate([np.asarray(u, dtype=float), [0.0], e, y])
        gs = self._delay_start(u)
        sc = self._scenario_start(u)
        if sc is None:
            return self.start_vector(u)
        if self.formulation != "lyapunov":
            return np.concatenate([np.asarray(u, dtype=float), [0.0], e, sc, gs])
        corr = X / np.outer(self._scale, self._scale)
        s = np.array([corr[i, j] for i, j in self._pairs])
        return np.concatenate([np.asarray(u, dtype=float), [0.0], e, s, sc, gs])

    def _delay_start(self, u: Sequence[float]) -> np.ndarray:
        """The delay variables G at box position ``u`` (the NLP's own exponential)."""
        if not self.delayed:
            return np.zeros(0)
        return np.array(self._G_of_u(np.asarray(u, dtype=float))).ravel()

    def design_of(self, u: Sequence[float]) -> dict[str, float]:
        """Physical design {variable: value [SI]} of box position ``u``, clipped to the
        bounds (IPOPT may end a relative 1e-8 outside them)."""
        return {v.name: float(v.from_unit(min(1.0, max(0.0, float(uk)))))
                for v, uk in zip(self.problem.variables, u)}

    def raw_objectives(self, x: np.ndarray) -> np.ndarray:
        """sign_i · f_i at primal vector ``x`` (CasADi path)."""
        return np.array(self._raw_objectives(x)).ravel()

    def lyapunov_residual(self, x: np.ndarray) -> np.ndarray:
        """Scaled Lyapunov residual rows D⁻¹(A X + X Aᵀ + q B Bᵀ)D⁻¹ at ``x`` (empty for the
        ``"solve"`` formulation)."""
        return np.array(self._residual(x)).ravel()

    def indices(self, x: np.ndarray) -> dict[str, float]:
        """Every index at primal vector ``x`` through the CasADi path (for cross-checks)."""
        if self.formulation == "reduced":
            # the numeric covariance of the design (the NLP's y are these, solved)
            values = self._reduced.all_indices(np.asarray(x, dtype=float)[: self.n_variables])
            if values is None:
                raise ModelError("the design is not asymptotically stable (its covariance "
                                 "does not exist)")
        else:
            values = np.array(self._indices(x)).ravel()
        return dict(zip(self.index_names, (float(v) for v in values)))

    # ---- solve -----------------------------------------------------------------------------
    def solve(
        self,
        *,
        x0: np.ndarray,
        utopia: Sequence[float],
        span: Sequence[float],
        weights: Sequence[float] | None = None,
        w_t: float = 0.0,
        direction: Sequence[float] | None = None,
        objective_lower: Sequence[float] | None = None,
        objective_upper: Sequence[float] | None = None,
        t_free: bool = False,
        lam_x0: np.ndarray | None = None,
        lam_g0: np.ndarray | None = None,
    ) -> RawSolution:
        """Solve the NLP for one set of parameter values.

        Parameters
        ----------
        x0 : numpy.ndarray
            Primal start (:meth:`start_vector`, or a neighbour's solution).
        utopia, span : sequence of float
            Scaling of the objectives: f̃ = (sign·f − utopia)/span.
        weights, w_t : weights of the scaled objectives and of t.
        direction : sequence of float, optional
            d of the objective rows (default 0).
        objective_lower, objective_upper : sequence of float, optional
            Bounds e_lo, e_hi of the objective rows (default unbounded).
        t_free : bool
            Let t vary (Pascoletti–Serafini / NBI); otherwise t = 0.
        lam_x0, lam_g0 : numpy.ndarray, optional
            Multipliers of a neighbour (warm start).

        Returns
        -------
        RawSolution
            ``model_evaluations`` counts every call of the constraint function, its Jacobian
            and the Hessian of the Lagrangian (they all contain the model), plus the objective
            and its gradient when a weight is nonzero (then the objective contains indices).
        """
        m = self.n_objectives
        weights = np.zeros(m) if weights is None else np.asarray(weights, dtype=float)
        direction = np.zeros(m) if direction is None else np.asarray(direction, dtype=float)
        p = np.concatenate([np.asarray(utopia, float), np.asarray(span, float), weights,
                            [w_t], direction])
        lo = np.full(m, -np.inf) if objective_lower is None else np.asarray(objective_lower,
                                                                            float)
        hi = np.full(m, np.inf) if objective_upper is None else np.asarray(objective_upper,
                                                                           float)
        lbg = np.concatenate([lo, self._cons_lb, np.zeros(self._n_epi_rows),
                              np.zeros(self._n_lyap + self._n_tied)])
        ubg = np.concatenate([hi, self._cons_ub, np.full(self._n_epi_rows, np.inf),
                              np.zeros(self._n_lyap + self._n_tied)])
        nv = self.n_variables
        lbx = np.full(self.n_x, -np.inf)
        ubx = np.full(self.n_x, np.inf)
        lbx[:nv], ubx[:nv] = 0.0, 1.0
        if not t_free:
            lbx[nv] = ubx[nv] = 0.0
        args: dict[str, Any] = dict(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        if lam_x0 is not None and lam_g0 is not None:
            args.update(lam_x0=lam_x0, lam_g0=lam_g0)
        try:
            sol = self._solver(**args)
        except RuntimeError as exc:   # Ctrl-C in CasADi's call outside IPOPT's iterations
            if caused_by_interrupt(exc):
                raise KeyboardInterrupt("CasADi's nlpsol call was interrupted") from None
            raise
        stats = self._solver.stats()
        status = str(stats.get("return_status", "unknown"))
        calls = (stats.get("n_call_nlp_g", 0) + stats.get("n_call_nlp_jac_g", 0)
                 + stats.get("n_call_nlp_hess_l", 0))
        if np.any(weights != 0.0):
            calls += stats.get("n_call_nlp_f", 0) + stats.get("n_call_nlp_grad_f", 0)
        x = np.array(sol["x"]).ravel()
        success = status in IPOPT_SUCCESS and bool(np.all(np.isfinite(x)))
        return RawSolution(
            x=x, lam_x=np.array(sol["lam_x"]).ravel(), lam_g=np.array(sol["lam_g"]).ravel(),
            status=status, success=success, iterations=int(stats.get("iter_count", 0)),
            model_evaluations=int(calls), points_evaluated=int(stats.get("n_call_nlp_g", 0)),
            parameters=p, fixed=lbx == ubx,
        )

    def reduced_hessian_eigenvalues(self, sol: RawSolution, *, active_tol: float = 1e-8
                                    ) -> np.ndarray:
        """Eigenvalues of the Hessian of the Lagrangian on the null space of the active
        constraints at a solution (empty when the active set leaves no free direction).

        A (numerically) zero eigenvalue means the optimum is not unique to second order:
        some design direction keeps every active constraint and the objective unchanged.
        Costs one Hessian and one Jacobian evaluation.
        """
        import casadi as ca

        hess = self._solver.get_function("nlp_hess_l")
        jac = self._solver.get_function("nlp_jac_g")
        H = np.array(ca.DM(hess(sol.x, sol.parameters, 1.0, sol.lam_g)))
        H = np.triu(H)
        H = H + H.T - np.diag(np.diag(H))
        J = np.array(ca.DM(jac(sol.x, sol.parameters)[1]))
        scale = max(1.0, float(np.max(np.abs(sol.lam_g), initial=0.0)))
        n_open = self.n_objectives + self.n_constraints + self._n_epi_rows
        rows = [J[r] for r in range(J.shape[0])
                if r >= n_open or abs(sol.lam_g[r]) > active_tol * scale]
        for k in range(self.n_x):
            if (sol.fixed.size and sol.fixed[k]) or (
                    k < self.n_variables and abs(sol.lam_x[k]) > active_tol * scale):
                e = np.zeros(self.n_x)
                e[k] = 1.0
                rows.append(e)
        A = np.array(rows)
        # one BLAS thread: threaded OpenBLAS takes 0.1-0.7 s for this 100 x 100 SVD on a busy
        # machine (measured under load 16; milliseconds on one thread)
        with lyapunov._one_blas_thread():
            _, sv, Vt = np.linalg.svd(A)
            rank = int(np.sum(sv > 1e-10 * sv[0])) if sv.size else 0
            Z = Vt[rank:].T
            if Z.shape[1] == 0:
                return np.zeros(0)
            return np.linalg.eigvalsh(Z.T @ H @ Z)

    def objective_multipliers(self, sol: RawSolution) -> np.ndarray:
        """Multipliers of the objective rows (≥ 0 at an active upper bound)."""
        return sol.lam_g[: self.n_objectives].copy()

    def constraint_multipliers(self, sol: RawSolution) -> np.ndarray:
        """Multipliers of the index-constraint rows."""
        m = self.n_objectives
        return sol.lam_g[m: m + self.n_constraints].copy()


def _callback_rows(x_sx: Any, p: Any, f: Any, g: Any, extra: Sequence[Any], nv: int,
                   n_plain: int, callbacks: tuple[Any, Any, Any], *, second_order: bool
                   ) -> tuple[Any, Any, Any, Any, list[Any], Any, Any]:
    """The NLP with the variables V = x_sx[n_plain:] tied to a numeric function F of the
    design u = x_sx[:nv] by the rows V - F(u) = 0 (F, dF/du and Σ mu_i ∇²F_i the three
    ``callbacks``), the rest of the problem one SX graph in x_sx.

    Returns the MX primal and parameter symbols, f, g (the SX rows, then V - F(u)), the
    ``extra`` SX expressions of x_sx as MX, and the functions of the Hessian of the
    Lagrangian (upper triangle) and of the Jacobian of g for IPOPT. ``second_order`` False
    leaves F's second derivatives out of that Hessian.
    """
    import casadi as ca

    F_cb, JF_cb, HF_cb = callbacks
    nk = x_sx.shape[0] - n_plain
    core = ca.Function("regenopt_core", [x_sx, p], [f, g])
    aux = ca.Function("regenopt_indices", [x_sx], list(extra))
    n_core = g.shape[0]
    sigma = ca.SX.sym("sigma")
    lam_core = ca.SX.sym("lam_core", n_core)
    H_core = ca.hessian(sigma * f + ca.dot(lam_core, g), x_sx)[0]
    hess_core = ca.Function("regenopt_core_hess", [x_sx, p, sigma, lam_core], [H_core])
    xm = ca.MX.sym("x", x_sx.shape[0])
    pm = ca.MX.sym("p", p.shape[0])
    f_m, g_m = core(xm, pm)
    F_m = F_cb(xm[:nv])
    g_m = ca.vertcat(g_m, xm[n_plain:] - F_m)
    extra_m = aux(xm)
    extra_m = list(extra_m) if isinstance(extra_m, (list, tuple)) else [extra_m]
    lf = ca.MX.sym("lam_f")
    lg = ca.MX.sym("lam_g", n_core + nk)
    sel = ca.vertcat(ca.DM.eye(nv), ca.DM(xm.shape[0] - nv, nv))
    H = hess_core(xm, pm, lf, lg[:n_core])
    if second_order:
        H = H - ca.mtimes([sel, HF_cb(xm[:nv], lg[n_core:]), sel.T])
    hess_lag = ca.Function("nlp_hess_l", [xm, pm, lf, lg], [ca.triu(H)],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    J_core = ca.Function("regenopt_core_jac", [x_sx, p], [ca.jacobian(g, x_sx)])
    J_rows = ca.horzcat(-JF_cb(xm[:nv], F_m), ca.DM(nk, n_plain - nv), ca.DM.eye(nk))
    jac_g = ca.Function("nlp_jac_g", [xm, pm], [g_m, ca.vertcat(J_core(xm, pm), J_rows)],
                        ["x", "p"], ["g", "jac_g_x"])
    return xm, pm, f_m, g_m, extra_m, hess_lag, jac_g


def _delay_callbacks(delay: Any, name: str | None = None) -> tuple[Any, Any, Any]:
    """CasADi functions u -> G, u -> dG/du and (u, mu) -> Σ mu_i ∇²G_i of ``delay`` (a
    :class:`~regenopt.lyapunov.DelayExponential`, or with ``name`` any object with ``nv``,
    ``ny``, ``evaluate(u, order)`` and ``hessian_contraction(u, mu)``: the
    :class:`~regenopt.optimize._reduced.ReducedIndices`)."""
    import casadi as ca

    nv = delay.nv
    nk = delay.n * len(delay.pairs) if name is None else delay.ny
    names = (("delay_jacobian", "delay_columns", "delay_hessian") if name is None else
             (f"{name}_jacobian", name, f"{name}_hessian"))

    class _Jacobian(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct(names[0], {"enable_fd": False})

        def get_n_in(self) -> int:
            return 2

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(nv, 1) if i == 0 else ca.Sparsity.dense(nk, 1)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(nk, nv)

        def eval(self, args: Any) -> Any:
            return [ca.DM(delay.evaluate(np.array(args[0]), order=1)[1])]

    class _Value(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct(names[1], {"enable_fd": False})

        def get_n_in(self) -> int:
            return 1

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(nv, 1)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(nk, 1)

        def eval(self, args: Any) -> Any:
            return [ca.DM(delay.evaluate(np.array(args[0]), order=0)[0])]

        def has_jacobian(self) -> bool:
            return True

        def get_jacobian(self, name: str, inames: Any, onames: Any, opts: Any) -> Any:
            # keep every Jacobian CasADi asks for alive as long as this callback
            jac = _Jacobian()
            self._jacobians = getattr(self, "_jacobians", []) + [jac]
            return jac

    class _Hessian(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct(names[2], {"enable_fd": False})

        def get_n_in(self) -> int:
            return 2

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(nv, 1) if i == 0 else ca.Sparsity.dense(nk, 1)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(nv, nv)

        def eval(self, args: Any) -> Any:
            return [ca.DM(delay.hessian_contraction(np.array(args[0]), np.array(args[1])))]

    return _Value(), _Jacobian(), _Hessian()
