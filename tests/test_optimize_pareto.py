"""The CasADi/IPOPT front: model-path agreement, optimality against brute-force grids,
trade-off rates, lexicographic anchors, failure handling."""

from __future__ import annotations


import numpy as np
import pytest

import regenopt as ro
from regenopt.analytic import optimal_load_resistance
from regenopt.optimize import (
    DesignProblem,
    Objective,
    ScalarisedNLP,
    Variable,
    get_problem,
    solve_front,
)
from regenopt.optimize import nlp as nlp_module
from regenopt.optimize.nlp import RawSolution

CAR = ro.get_vehicle("zuo2013-midsize")
ROAD = ro.Road.iso8608_class("C")


def _small(**changes) -> DesignProblem:
    """Two variables, two objectives, the seed's 3rd-order comfort filter (8 states)."""
    base = dict(
        name="small", vehicle=CAR, suspension=ro.get_transducer("ref-ballscrew"), road=ROAD,
        speed=ro.mph(60), weighting="zuo-nayfeh",
        variables=(Variable(name="R_e", lower=0.5, upper=20.0, log=True),
                   Variable(name="lead", lower=0.005, upper=0.02)),
        objectives=(Objective(index="comfort_weighted_rms_m_s2", reference=3.0),
                    Objective(index="power_electrical_W", sense="max", reference=0.0)),
    )
    base.update(changes)
    return DesignProblem(**base)


def _numeric(problem, design):
    return ro.evaluate(problem.vehicle_for(design), problem.suspension_for(design),
                       problem.road, problem.speed, weighting=problem.weighting).indices()


@pytest.mark.parametrize("formulation", ["lyapunov", "solve"])
def test_casadi_path_agrees_with_numeric_path(formulation):
    # second method: scipy's Bartels-Stewart covariance through the numeric builder
    problem = get_problem("zuo2013-regen")
    nlp = ScalarisedNLP(problem, formulation=formulation)
    u = np.array([0.3, 0.7, 0.2])
    x = nlp.covariance_start(u)
    design = nlp.design_of(u)
    numeric = _numeric(problem, design)
    symbolic = nlp.indices(x)
    for key, value in symbolic.items():
        assert value == pytest.approx(numeric[key], rel=1e-9, abs=1e-14), key
    if formulation == "lyapunov":
        # the exact covariance satisfies the NLP's Lyapunov rows: S has O(1) entries and the
        # scaled A up to ~1e3 1/s (the electrical pole), so this is ~1e-10 relative
        assert np.max(np.abs(nlp.lyapunov_residual(x))) < 1e-6


def test_front_is_not_dominated_by_a_brute_force_grid():
    problem = _small()
    front = solve_front(problem, method="nbi", points=8)
    assert not front.failed
    grid = [(r, l) for r in np.geomspace(0.5, 20.0, 25) for l in np.linspace(0.005, 0.02, 25)]
    G = np.array([[v["comfort_weighted_rms_m_s2"], -v["power_electrical_W"]]
                  for v in (_numeric(problem, {"R_e": r, "lead": l}) for r, l in grid)])
    F = front.minimised()
    tol = 1e-7 * np.abs(F).max(axis=0)
    for f in F:
        # no grid design is better in both objectives (beyond the solver tolerance)
        assert not np.any(np.all(G < f - tol, axis=1))
    # anchors reach at least the grid's best value of each objective
    assert F[:, 0].min() <= G[:, 0].min() + tol[0]
    assert F[:, 1].min() <= G[:, 1].min() + tol[1]
    # and every front point is a converged IPOPT solution checked by the numeric path
    assert all(p.model_agreement < 1e-8 for p in front.points)


def test_tradeoff_rates_match_the_slope_of_the_front():
    # the multipliers' rate dP/dcomfort must match finite differences along the front
    problem = _small()
    front = solve_front(problem, method="nbi", points=24).nondominated()
    pts = sorted((p for p in front.points if not p.label.startswith("anchor")),
                 key=lambda p: p.objectives["comfort_weighted_rms_m_s2"])
    key = "d(power_electrical_W)/d(comfort_weighted_rms_m_s2)"
    checked = 0
    for a, b, c in zip(pts, pts[1:], pts[2:]):
        dc = c.objectives["comfort_weighted_rms_m_s2"] - a.objectives["comfort_weighted_rms_m_s2"]
        dp = c.objectives["power_electrical_W"] - a.objectives["power_electrical_W"]
        assert b.tradeoff[key] == pytest.approx(dp / dc, rel=0.05)
        checked += 1
    assert checked >= 10


def test_lexicographic_anchor_with_ideal_transducer():
    # L = 0, J = 0: the transducer is a damper and P_e/(k1 q/2) depends on R_e only (closed
    # form), not on k2, so the power optimum is not unique in k2; the lexicographic anchor
    # then takes the comfort-best k2 (lowest spring rate).
    t = ro.Transducer.from_lead(lead=0.01, k_e=0.1, k_t=0.1, R=0.5, c_p=150.0)
    problem = _small(
        suspension=t,
        variables=(Variable(name="R_e", lower=0.5, upper=50.0, log=True),
                   Variable(name="k2", lower=10e3, upper=40e3)),
    )
    front = solve_front(problem, method="nbi", points=4)
    anchor = next(p for p in front.points if p.label == "anchor:power_electrical_W")
    comfort = next(p for p in front.points if p.label == "anchor:comfort_weighted_rms_m_s2")
    # the flat direction is detected (zero reduced-Hessian eigenvalue); the comfort optimum
    # is unique and needs no second stage
    assert anchor.parameters["lexicographic"] is True
    assert comfort.parameters["lexicographic"] is False
    r_star = optimal_load_resistance(M=t.M, k_t=t.k_t, R=t.R, c_p=t.c_p)
    # the second stage may trade ~1e-8 of power (HOLD_TOL plus IPOPT's tol 1e-8 on the held
    # row) for comfort; P/P* = 1 - 0.1 (dR/R)^2 near R*, so R_e moves by up to ~3e-4
    assert anchor.design["R_e"] == pytest.approx(r_star, rel=1e-3)
    best = _numeric(problem, {"R_e": r_star, "k2": 20e3})["power_electrical_W"]
    assert anchor.objectives["power_electrical_W"] >= best * (1 - 1e-7)
    comfort_k2 = [_numeric(problem, {"R_e": r_star, "k2": k})["comfort_weighted_rms_m_s2"]
                  for k in np.linspace(10e3, 40e3, 7)]
    assert anchor.objectives["comfort_weighted_rms_m_s2"] <= min(comfort_k2) * (1 + 1e-6)


@pytest.mark.parametrize("method", ["epsilon", "weighted", "nbi-equality"])
def test_other_scalarisations_give_optimal_points(method):
    problem = _small()
    front = solve_front(problem, method=method, points=6).nondominated()
    nbi = solve_front(problem, method="nbi", points=12).nondominated()
    assert len(front) >= 3
    # every point lies on the NBI front: no NBI point dominates it noticeably
    F, G = front.minimised(), nbi.minimised()
    tol = 1e-5 * np.abs(G).max(axis=0)
    for f in F:
        assert not np.any(np.all(G < f - tol, axis=1))


def test_failed_solves_are_retried_then_reported(monkeypatch):
    calls = {"n": 0}
    original = nlp_module.ScalarisedNLP.solve

    def flaky(self, **kwargs):
        sol = original(self, **kwargs)
        if not np.any(np.asarray(kwargs["utopia"]) != 0.0):
            return sol  # anchors are solved in start-value units (utopia 0): leave them
        calls["n"] += 1
        # fail the first try of the first subproblem and all four tries of the second
        if calls["n"] in (1, 3, 4, 5, 6):
            return RawSolution(x=sol.x * np.nan, lam_x=sol.lam_x, lam_g=sol.lam_g,
                               status="Restoration_Failed", success=False,
                               iterations=sol.iterations, model_evaluations=1,
                               points_evaluated=1)
        return sol

    monkeypatch.setattr(nlp_module.ScalarisedNLP, "solve", flaky)
    front = solve_front(_small(), method="nbi", points=4)
    assert len(front.failed) == 1
    bad = front.failed[0]
    assert bad.status == "Restoration_Failed" and bad.attempts == 4
    assert bad.statuses == ["Restoration_Failed"] * 4
    assert len(front.points) == 3  # two anchors + the retried subproblem
    retried = [p for p in front.points if not p.label.startswith("anchor")]
    assert retried[0].attempts == 2
    assert all(np.isfinite(list(p.objectives.values())).all() for p in front.points)


def test_infeasible_problem_raises_solver_error():
    problem = _small(constraints=(ro.optimize.Constraint(index="stroke_rms_m", upper=1e-5),))
    with pytest.raises(ro.SolverError, match="anchor of 'comfort_weighted_rms_m_s2' failed"):
        solve_front(problem, method="nbi", points=4)


def test_bad_arguments():
    with pytest.raises(ro.ParameterError, match="method must be one of .*got 'genetic'"):
        solve_front(_small(), method="genetic")
    with pytest.raises(ro.ParameterError, match="points must be an integer >= 2 .*got 1"):
        solve_front(_small(), points=1)
    with pytest.raises(ro.ParameterError, match="formulation must be one of auto, lyapunov, solve, "
                                                "reduced, eliminated; got 'dense'"):
        ScalarisedNLP(_small(), formulation="dense")


def test_amplification_and_parallel_damper_as_variables():
    # M [rad/m] directly (instead of lead) and c_0 [N s/m] from 0 (linear scaling)
    problem = _small(variables=(Variable(name="M", lower=300.0, upper=1200.0),
                                Variable(name="c_0", lower=0.0, upper=2000.0),
                                Variable(name="R_e", lower=0.5, upper=20.0, log=True)))
    front = solve_front(problem, method="nbi", points=5)
    assert not front.failed and len(front.points) == 5
    for p in front.points:
        assert 300.0 - 1e-6 <= p.design["M"] <= 1200.0 + 1e-6
        assert -1e-6 <= p.design["c_0"] <= 2000.0 + 1e-6
        # the numeric check used the same substitution: c_0 reaches the passive-power index
        assert p.indices["power_passive_W"] == pytest.approx(
            p.design["c_0"] * p.indices["suspension_velocity_rms_m_s"] ** 2, rel=1e-9,
            abs=1e-9)
