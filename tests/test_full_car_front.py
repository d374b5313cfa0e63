"""The full car's design NLP (formulation ``"reduced"``, which ``"auto"`` takes for it): the
exact wheelbase delay and the indices against the numeric path, the derivatives IPOPT gets
against finite differences, an anchor against an independent scalarised solve, and a
few-point front checked point by point."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from regenopt.optimize import ScalarisedNLP, get_problem, solve_front

PROBLEM = get_problem("zuo2013-full-regen")
DESIGNS = ([0.2, 0.3, 0.9, 0.6], [0.95, 0.1, 0.05, 0.8], [0.5, 0.5, 0.5, 0.5])
KEYS = ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst", "power_electrical_W",
        "front_left.stroke_rms_m", "rear_left.stroke_rms_m", "rear_right.handling_rms",
        "roll_accel_rms_rad_s2", "rear_passenger.comfort_weighted_rms_m_s2")


@pytest.fixture(scope="module")
def nlp() -> ScalarisedNLP:
    return ScalarisedNLP(PROBLEM)


def test_auto_takes_the_reduced_form_for_the_full_car_only(nlp):
    assert nlp.formulation == "reduced" and nlp.delayed
    # the NLP: 4 design variables, t, the epigraph variable, the indices it uses
    assert nlp.n_x == 4 + 1 + 1 + len(nlp.reduced_indices)
    assert set(nlp.reduced_indices) == {
        "driver.comfort_weighted_rms_m_s2", "power_electrical_W", "front_left.stroke_rms_m",
        "rear_left.stroke_rms_m", *(f"{c}.handling_rms" for c in
                                    ("front_left", "front_right", "rear_left", "rear_right"))}
    # only the 22 vehicle states are exponentiated; the 36 filter states follow exactly
    split = nlp.delay_split
    assert len(split.vehicle) == 22 and sum(len(f) for f in split.filters) == 36
    assert ScalarisedNLP(get_problem("zuo2013-half-regen")).formulation == "lyapunov"
    assert ScalarisedNLP(get_problem("zuo2013-regen")).formulation == "lyapunov"


def test_delay_and_indices_agree_with_the_numeric_path(nlp):
    # second method: h2.evaluate (scipy expm of the whole 58-state A, Bartels-Stewart with
    # the library's accuracy checks on the unscaled model)
    for u in DESIGNS:
        x = nlp.covariance_start(u)
        assert nlp.delay_error(x) < 1e-9
        numeric = PROBLEM.evaluate_design(nlp.design_of(u))
        got = nlp.indices(x)
        for key in KEYS:
            assert got[key] == pytest.approx(numeric[key], rel=1e-8), key
        # the NLP's variables y start at these values
        y = x[6:]
        assert y == pytest.approx([numeric[k] for k in nlp.reduced_indices], rel=1e-8)


def test_reduced_derivatives_against_finite_differences(nlp):
    """dy/du and Σ mu_i ∇²y_i against central differences of y and of dy/du (step 1e-5:
    truncation ~1e-10 of the curvature, round-off ~1e-11/1e-5)."""
    ev = nlp._reduced
    h = 1e-5
    rng = np.random.default_rng(7)
    for u in map(np.asarray, DESIGNS[:2]):
        _, J, _ = ev.evaluate(u, order=1)
        J_fd = np.column_stack([(ev.evaluate(u + h * e)[0] - ev.evaluate(u - h * e)[0]) / (2 * h)
                                for e in np.eye(4)])
        assert np.max(np.abs(J - J_fd)) < 1e-6 * np.max(np.abs(J))
        mu = rng.normal(size=ev.ny)
        H = ev.hessian_contraction(u, mu)
        H_fd = np.column_stack([(mu @ ev.evaluate(u + h * e, order=1)[1]
                                 - mu @ ev.evaluate(u - h * e, order=1)[1]) / (2 * h)
                                for e in np.eye(4)])
        assert np.max(np.abs(H - H_fd)) < 1e-5 * np.max(np.abs(H))
        # a wrong sign of the delay's share (the filter part's adjoint) would be seen
        assert np.max(np.abs(H)) > 1e-3


@pytest.fixture(scope="module")
def front(nlp):
    return solve_front(PROBLEM, points=4, nlp=nlp)


def test_power_anchor_equals_an_independent_scalarised_solve(nlp, front):
    """The power anchor (max total power, 3 stroke_rms <= 0.08 m at both axles) against SLSQP
    on regenopt.evaluate with finite-difference gradients, started 0.1 away in every
    variable."""
    anchor = next(p for p in front.points if p.label == "anchor:power_electrical_W")
    u_star = np.array([v.to_unit(anchor.design[v.name]) for v in PROBLEM.variables])

    def values(u):
        return PROBLEM.evaluate_design(nlp.design_of(np.clip(u, 0.0, 1.0)))

    ref = 400.0

    def power(u):
        return -values(u)["power_electrical_W"] / ref

    cons = [{"type": "ineq", "fun": lambda u, k=k: 0.08 - 3 * values(u)[k]}
            for k in ("front_left.stroke_rms_m", "rear_left.stroke_rms_m")]
    start = np.clip(u_star + 0.1 * np.array([1, 1, -1, 1]), 0.0, 1.0)
    res = scipy.optimize.minimize(power, start, method="SLSQP", bounds=[(0, 1)] * 4,
                                  constraints=cons, options={"ftol": 1e-12, "maxiter": 200})
    assert res.success
    assert anchor.objectives["power_electrical_W"] == pytest.approx(-res.fun * ref, rel=1e-7)


def test_few_point_front_is_feasible_and_agrees_with_evaluate(front):
    """Every point against regenopt.evaluate (1e-8) and feasible."""
    assert len(front.points) == 4 and not front.failed
    assert front.statistics["formulation"] == "reduced"
    for p in front.points:
        assert p.model_agreement < 1e-8
        numeric = PROBLEM.evaluate_design(p.design)
        for key, value in p.objectives.items():
            assert value == pytest.approx(numeric[key], rel=1e-8)
        for c in PROBLEM.constraints:
            assert c.factor * numeric[c.index] <= c.upper * (1 + 1e-6)


@pytest.mark.slow
def test_nbi_point_solves_its_subproblem_in_the_full_space_nlp(nlp, front):
    """The NBI point's Pascoletti-Serafini subproblem (min t, f̃(u) - t d <= a) re-solved by
    the "lyapunov" formulation (the 1711 covariance entries and 116 delayed-column entries as
    IPOPT variables, the whole 58-state exponential), started from the point: the same t and
    design to the solver tolerance."""
    point = next(p for p in front.points if p.label == "nbi")
    full = ScalarisedNLP(PROBLEM, formulation="lyapunov")
    stats = front.statistics
    signs = np.array([o.sign for o in PROBLEM.objectives])   # statistics: physical sense
    utopia, nadir = signs * np.array(stats["utopia"]), signs * np.array(stats["nadir"])
    span = nadir - utopia
    a = np.array(point.parameters["reference_point_scaled"])
    d = np.array(point.parameters["direction_scaled"])
    u_star = np.array([v.to_unit(point.design[v.name]) for v in PROBLEM.variables])
    x0 = full.covariance_start(u_star)
    t0 = float(np.max(((full.raw_objectives(x0) - utopia) / span - a) / d))
    x0[full.n_variables] = t0
    sol = full.solve(x0=x0, utopia=utopia, span=span, w_t=1.0, direction=d,
                     objective_upper=a, t_free=True)
    assert sol.success
    assert sol.x[full.n_variables] == pytest.approx(t0, abs=1e-7)
    assert sol.x[:4] == pytest.approx(u_star, abs=1e-5)


def test_schur_solves_agree_with_the_library_lyapunov_solve(nlp):
    """One Schur form for many right-hand sides (the reduced NLP's solver) against
    regenopt.lyapunov.solve_unit (scipy's Bartels-Stewart), A X + X Aᵀ + Q = 0 and its
    transpose, and by residual."""
    from regenopt.lyapunov import SchurLyapunov, solve_unit, stability

    A = nlp._reduced._state(np.asarray(DESIGNS[0]), 0)["A"]
    rng = np.random.default_rng(3)
    Q = rng.normal(size=A.shape)
    Q = Q + Q.T
    schur = SchurLyapunov(A)
    assert schur.stable
    for M, transpose in ((A, False), (A.T, True)):
        X = schur.solve(Q, transpose=transpose)
        ref = solve_unit(M, Q)
        assert np.max(np.abs(X - ref)) < 1e-10 * np.max(np.abs(ref))
        assert np.max(np.abs(M @ X + X @ M.T + Q)) < 1e-10 * np.max(np.abs(M)) * np.max(
            np.abs(X))
    assert not SchurLyapunov(-A).stable
    for M in (A, -A):   # the library's rule, from the Schur form's eigenvalues
        verdict, ref = SchurLyapunov(M).verdict, stability(M)
        assert verdict.stable == ref.stable
        assert verdict.damping_ratio == pytest.approx(ref.damping_ratio, rel=1e-9, abs=1e-12)


def test_reduced_form_of_the_half_car_agrees_with_its_lyapunov_form():
    """The reduced NLP is general: on the half car (one delayed pair, Wk filters at the CG and
    the driver's seat split off) its indices equal regenopt.evaluate and the delayed columns
    scipy expm; "auto" keeps the half car's own NLP."""
    problem = get_problem("zuo2013-half-regen")
    half = ScalarisedNLP(problem, formulation="reduced")
    assert half.delay_split is not None and len(half.delay_split.vehicle) == 10
    for u in DESIGNS[:2]:
        x = half.covariance_start(u)
        assert half.delay_error(x) < 1e-9
        numeric = problem.evaluate_design(half.design_of(u))
        got = half.indices(x)
        for key in ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst",
                    "power_electrical_W", "rear.stroke_rms_m"):
            assert got[key] == pytest.approx(numeric[key], rel=1e-8), key
