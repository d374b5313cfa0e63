"""The ``"eliminated"`` NLP: the indices as the batch evaluator's eliminated covariance graph
of the design, inlined into the NLP (issue 15 item 2).

References: :meth:`DesignProblem.evaluate_design` (:func:`regenopt.h2.evaluate`, scipy's
Bartels-Stewart on the full model: a second method against the block elimination), central
differences of the NLP's own constraint function, and the front of the default
(``"lyapunov"``) NLP, whose covariance entries are NLP variables with the Lyapunov rows.
The reference problem's NLP is built with ``REGENOPT_CC=none`` (CasADi's virtual machine;
compiling its functions takes 6-12 s); the compiled path is checked on a one-variable
problem, against the same functions uncompiled.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import regenopt as ro
from regenopt.errors import ParameterError
from regenopt.optimize import (DesignProblem, Objective, ScalarisedNLP, Variable, get_problem,
                               load_problem, solve_front)

ROBUST_FILE = Path(__file__).resolve().parents[1] / "docs" / "formats" / "problem-robust.toml"
CAR = ro.get_vehicle("zuo2013-midsize")
ROAD = ro.Road.iso8608_class("C")


@pytest.fixture(scope="module")
def reference():
    """The reference problem and its eliminated NLP (uncompiled)."""
    problem = get_problem("zuo2013-regen")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("REGENOPT_CC", "none")
        nlp = ScalarisedNLP(problem, formulation="eliminated")
    return problem, nlp


def _parameters(nlp: ScalarisedNLP, rng: np.random.Generator) -> np.ndarray:
    """An NLP parameter vector: utopia, span, weights, w_t, direction."""
    m = nlp.n_objectives
    return np.concatenate([rng.normal(size=m), 0.5 + rng.random(m), rng.random(m),
                           [rng.random()], rng.random(m)])


def test_the_nlp_has_only_the_design_and_t(reference):
    problem, nlp = reference
    assert nlp.formulation == "eliminated"
    assert nlp.n_x == len(problem.variables) + 1          # u and t, no covariance entries
    assert nlp.n_g == len(problem.objectives) + len(problem.constraints)
    assert nlp.derivatives.startswith("CasADi (not compiled: compilation disabled")


def test_indices_equal_evaluate_at_random_designs(reference):
    problem, nlp = reference
    rng = np.random.default_rng(152)
    for u in rng.random((12, len(problem.variables))):
        got = nlp.indices(nlp.covariance_start(u))
        ref = problem.evaluate_design(nlp.design_of(u))
        assert set(got) <= set(ref)
        for name, value in got.items():
            if name == "liftoff_probability":   # 1 - erf in CasADi: ~1e-16 absolute
                assert value == pytest.approx(ref[name], rel=1e-9, abs=1e-15), name
            else:
                assert value == pytest.approx(ref[name], rel=1e-9), name


def test_jacobian_and_hessian_against_central_differences(reference):
    problem, nlp = reference
    g = nlp._solver.get_function("nlp_g")
    jac = nlp._solver.get_function("nlp_jac_g")
    grad_f = nlp._solver.get_function("nlp_grad_f")
    hess = nlp._solver.get_function("nlp_hess_l")
    rng = np.random.default_rng(7)
    h = 1e-6
    for _ in range(4):
        x = np.concatenate([0.1 + 0.8 * rng.random(nlp.n_variables), [rng.normal()]])
        p = _parameters(nlp, rng)
        lam = rng.normal(size=nlp.n_g)
        J = np.array(jac(x, p)[1])
        H = np.array(hess(x, p, 1.0, lam))
        H = np.triu(H) + np.triu(H, 1).T

        def lagrangian_gradient(xx):
            return np.array(grad_f(xx, p)[1]).ravel() + np.array(jac(xx, p)[1]).T @ lam

        for k in range(nlp.n_x):
            e = np.zeros(nlp.n_x)
            e[k] = h
            dg = (np.array(g(x + e, p)).ravel() - np.array(g(x - e, p)).ravel()) / (2 * h)
            np.testing.assert_allclose(J[:, k], dg, rtol=1e-6, atol=1e-8 * np.abs(J).max())
            dl = (lagrangian_gradient(x + e) - lagrangian_gradient(x - e)) / (2 * h)
            np.testing.assert_allclose(H[:, k], dl, rtol=1e-5, atol=1e-7 * np.abs(H).max())


def test_ten_point_front_equals_the_default_formulation(reference):
    problem, nlp = reference
    ours = solve_front(problem, method="nbi", points=10, nlp=nlp)
    default = solve_front(problem, method="nbi", points=10)
    assert default.statistics["formulation"] == "lyapunov"
    assert ours.statistics["formulation"] == "eliminated"
    assert not ours.failed and not default.failed
    assert len(ours.points) == len(default.points) >= 10
    for a, b in zip(ours.points, default.points):
        assert a.label == b.label
        assert a.model_agreement <= 1e-6          # checked against the numeric path
        for name, value in b.objectives.items():
            assert a.objectives[name] == pytest.approx(value, rel=1e-6), (a.label, name)


def _one_variable_problem() -> DesignProblem:
    return DesignProblem(
        vehicle=CAR, suspension=ro.ViscousDamper(c=1500.0), road=ROAD, speed=20.0,
        variables=(Variable(name="c", lower=300.0, upper=5000.0),),
        objectives=(Objective(index="comfort_weighted_rms_m_s2"),
                    Objective(index="handling_rms")))


def test_compiled_functions_equal_casadi_and_are_cached(tmp_path, monkeypatch):
    from regenopt.compiled import find_compiler

    if find_compiler()[0] is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("REGENOPT_CACHE_DIR", str(tmp_path))
    problem = _one_variable_problem()
    nlp = ScalarisedNLP(problem, formulation="eliminated")
    assert nlp.derivatives.startswith("compiled with"), nlp.derivatives
    again = ScalarisedNLP(problem, formulation="eliminated")
    assert again.derivatives.startswith("compiled, cached"), again.derivatives
    monkeypatch.setenv("REGENOPT_CC", "none")
    plain = ScalarisedNLP(problem, formulation="eliminated")
    assert plain.derivatives.startswith("CasADi (not compiled")

    import casadi as ca

    rng = np.random.default_rng(3)
    for _ in range(3):
        xv = np.concatenate([0.1 + 0.8 * rng.random(nlp.n_variables), [rng.normal()]])
        p = _parameters(nlp, rng)
        lam = rng.normal(size=nlp.n_g)
        for name in ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
            args = [xv, p] + ([1.0, lam] if name == "nlp_hess_l" else [])
            compiled = nlp._solver.get_function(name)(*args)
            uncompiled = plain._solver.get_function(name)(*args)
            compiled = compiled if isinstance(compiled, (list, tuple)) else [compiled]
            uncompiled = uncompiled if isinstance(uncompiled, (list, tuple)) else [uncompiled]
            for c, u in zip(compiled, uncompiled):
                c, u = np.array(ca.DM(c)), np.array(ca.DM(u))
                np.testing.assert_allclose(c, u, rtol=1e-12, atol=1e-14 * np.abs(u).max())
    a = solve_front(problem, method="nbi", points=5, nlp=nlp)
    b = solve_front(problem, method="nbi", points=5, nlp=plain)
    assert not a.failed and len(a.points) == len(b.points)
    for pa, pb in zip(a.points, b.points):
        assert pa.model_agreement <= 1e-6
        for name, value in pb.objectives.items():
            assert pa.objectives[name] == pytest.approx(value, rel=1e-6)


@pytest.mark.parametrize("make, match", [
    (lambda: (get_problem("zuo2013-half-regen"), {}), r"'eliminated' does not take a HalfCar"),
    (lambda: (load_problem(ROBUST_FILE), {}), r"'eliminated' does not take uncertain"),
    (lambda: (get_problem("zuo2013-regen"), {"eliminate_filter": True}),
     r"'eliminated' does not take eliminate_filter"),
], ids=["half-car", "uncertain", "eliminate_filter"])
def test_refused_where_it_does_not_apply(make, match):
    problem, extra = make()
    with pytest.raises(ParameterError, match=match) as info:
        ScalarisedNLP(problem, formulation="eliminated", **extra)
    if "eliminate_filter" not in extra:
        assert "quarter cars without uncertain parameters" in str(info.value)


def test_cli_refuses_it_for_a_half_car_in_one_line(tmp_path, capsys):
    from regenopt.cli import main

    code = main(["pareto", "--preset", "zuo2013-half-regen", "--formulation", "eliminated",
                 "--points", "5", "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err[-1] == ("regenopt pareto: error: formulation 'eliminated' does not take a "
                       "HalfCar problem; it supports quarter cars without uncertain "
                       "parameters; use 'auto'")
    assert "Traceback" not in "\n".join(err)
    assert not (tmp_path / "out").exists()


def test_split_functions_keeps_the_results(tmp_path):
    """The generated C cut into parts computes what CasADi computes (compiled both ways)."""
    import casadi as ca

    from regenopt.compiled import _compile, find_compiler
    from regenopt.optimize._eliminated import NLP_FLAGS, split_functions

    compiler = find_compiler()[0]
    if compiler is None:
        pytest.skip("no C compiler")
    x = ca.SX.sym("x", 3)
    y = x
    for k in range(40):                       # a straight-line graph of a few hundred steps
        y = ca.vertcat(ca.sin(y[1]) * y[2] + 0.1 * k, y[0] * ca.exp(-y[2] ** 2), y[0] + y[1])
    f = ca.Function("chain", [x], [ca.dot(y, y), ca.hessian(ca.dot(y, y), x)[0]])
    gen = ca.CodeGenerator("chain.c", {"with_header": False, "avoid_stack": True})
    gen.add(f)
    source = gen.dump()
    split = split_functions(source, part=50)
    assert "casadi_f0_part3(arg, res, w);" in split and split != source
    for name, code in (("whole", source), ("split", split)):
        assert _compile(compiler, code, tmp_path / f"{name}.so", NLP_FLAGS) is None
    whole = ca.external("chain", str(tmp_path / "whole.so"))
    parts = ca.external("chain", str(tmp_path / "split.so"))
    for xv in np.random.default_rng(1).normal(size=(5, 3)):
        for a, b, c in zip(f(xv), whole(xv), parts(xv)):
            assert np.array_equal(np.array(b), np.array(c))       # same statements, same order
            np.testing.assert_allclose(np.array(c), np.array(a), rtol=1e-12, atol=1e-300)
