"""The optimiser on the half car: problem names, the NLP's exact wheelbase delay against the
numeric path, a few-point front, and the decoupled half car (dynamic index 1) against the
quarter car."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import regenopt as ro
from regenopt.optimize import (
    Constraint,
    DesignProblem,
    Objective,
    ScalarisedNLP,
    Variable,
    get_problem,
    load_problem,
    solve_front,
)

HALF = ro.get_vehicle("zuo2013-half-car")
ROAD = ro.Road.iso8608_class("C")
TRANSDUCER = ro.get_transducer("ref-ballscrew")


def _half(**changes) -> DesignProblem:
    base = dict(
        vehicle=HALF, suspension=TRANSDUCER, road=ROAD, speed=ro.mph(60),
        variables=(Variable(name="front.R_e", lower=0.1, upper=100.0, log=True),
                   Variable(name="rear.R_e", lower=0.1, upper=100.0, log=True)),
        objectives=(Objective(index="driver.comfort_weighted_rms_m_s2"),
                    Objective(index="power_electrical_W", sense="max")),
    )
    base.update(changes)
    return DesignProblem(**base)


def test_preset_is_the_issue_definition():
    p = get_problem("zuo2013-half-regen")
    assert p.variable_names == ("front.R_e", "front.k2", "rear.R_e", "rear.k2")
    assert p.objective_indices == ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst",
                                   "power_electrical_W")
    assert [c.describe() for c in p.constraints] == ["3*front.stroke_rms_m <= 0.08",
                                                     "3*rear.stroke_rms_m <= 0.08"]
    assert p.speed == pytest.approx(ro.mph(60))
    # the design substitution reaches the right corner only
    values = p.design_values({"front.R_e": 2.0, "rear.k2": 3e4})
    assert values["front.R_e"] == 2.0 and values["rear.R_e"] != 2.0
    assert values["rear.k2"] == 3e4 and values["front.k2"] == HALF.front.k2
    assert p.vehicle_for({"rear.k2": 3e4}).rear.k2 == 3e4
    assert p.suspension_for({"front.R_e": 2.0, "rear.R_e": 7.0})["rear"].R_e == 7.0


@pytest.mark.parametrize("changes, match", [
    (dict(variables=(Variable(name="middle.R_e", lower=1, upper=2),)),
     r"design variable 'middle.R_e': the half car's corners are front, rear; allowed: "
     r"front.R_e, rear.R_e"),
    (dict(variables=(Variable(name="R_e", lower=1, upper=2),)),
     r"design variable 'R_e': the half car's corners are front, rear; allowed: front.R_e"),
    (dict(objectives=(Objective(index="handling_rms"),)),
     r"objective index 'handling_rms' is not an index of this half car; allowed: .*"
     r"front.handling_rms"),
    (dict(objectives=(Objective(index="handling_rms_worst", sense="max"),)),
     r"'handling_rms_worst' is a maximum over the corners: it can only be minimised"),
    (dict(constraints=(Constraint(index="handling_rms_worst", lower=0.1),)),
     r"'handling_rms_worst' is a maximum over the corners"),
    (dict(suspension={"front": TRANSDUCER.with_load(5.0), "rear": ro.ViscousDamper(c=1000.0)},
          variables=(Variable(name="rear.R_e", lower=1, upper=2),)),
     r"design variable 'rear.R_e' needs a transducer; the suspension at corner 'rear' is a "
     r"passive damper"),
])
def test_half_car_name_errors_are_one_line(changes, match):
    with pytest.raises(ro.ParameterError, match=match) as info:
        _half(**changes)
    assert "\n" not in str(info.value)


def test_prefixed_names_on_a_quarter_car_and_unknown_indices():
    with pytest.raises(ro.ParameterError, match=r"'front.R_e': a quarter car has no corner "
                                                 r"prefix; allowed: R_e"):
        DesignProblem(vehicle=ro.get_vehicle("zuo2013-midsize"), suspension=TRANSDUCER,
                      road=ROAD, speed=20.0,
                      variables=(Variable(name="front.R_e", lower=1, upper=2),),
                      objectives=(Objective(index="handling_rms"),))
    with pytest.raises(ro.ParameterError, match=r"objective index 'front.comfort' is unknown"):
        Objective(index="front.comfort")


HALF_TOML = """
[problem]
name = "half-file"
vehicle = "zuo2013-half-car"
road_class = "C"
speed_mph = 60.0

[problem.front]
transducer = "ref-ballscrew"

[problem.rear]
damping = 1500.0

[[variables]]
name = "front.R_e"
lower = 0.1
upper = 100.0
log = true

[[variables]]
name = "rear.k2"
lower = 10000.0
upper = 40000.0

[[objectives]]
index = "driver.comfort_weighted_rms_m_s2"

[[objectives]]
index = "handling_rms_worst"

[[constraints]]
index = "rear.stroke_rms_m"
factor = 3.0
upper = 0.08
"""


def test_half_car_problem_file(tmp_path):
    path = tmp_path / "half.toml"
    path.write_text(HALF_TOML)
    p = load_problem(path)
    assert isinstance(p.suspension_of("rear"), ro.ViscousDamper)
    assert p.variable_names == ("front.R_e", "rear.k2")
    bad = tmp_path / "bad.toml"
    bad.write_text(HALF_TOML.replace('index = "handling_rms_worst"', 'index = "handling"'))
    with pytest.raises(ro.ParameterError, match=r"bad.toml.*objective index 'handling' is "
                                                r"unknown") as info:
        load_problem(bad)
    assert "\n" not in str(info.value)
    quarter = tmp_path / "quarter.toml"
    quarter.write_text(HALF_TOML.replace('"zuo2013-half-car"', '"zuo2013-midsize"'))
    with pytest.raises(ro.ParameterError, match=r"key 'front' in \[problem\] .* needs a half "
                                                r"car"):
        load_problem(quarter)


def test_nlp_delay_and_indices_agree_with_numeric_path():
    # second method: h2.evaluate (scipy expm for e^{A tau}, Bartels-Stewart covariance)
    problem = get_problem("zuo2013-half-regen")
    nlp = ScalarisedNLP(problem)
    assert nlp.delayed and nlp.n_epigraph == 1
    for u in ([0.2, 0.3, 0.9, 0.6], [0.95, 0.1, 0.05, 0.8]):
        x = nlp.covariance_start(u)
        assert nlp.delay_error(x) < 1e-9
        numeric = problem.evaluate_design(nlp.design_of(u))
        symbolic = nlp.indices(x)
        for key in ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst",
                    "power_electrical_W", "front.stroke_rms_m", "rear.stroke_rms_m",
                    "pitch_accel_rms_rad_s2"):
            assert symbolic[key] == pytest.approx(numeric[key], rel=1e-9), key
        # the exact covariance satisfies the NLP's Lyapunov rows
        # (S is O(1), the scaled A reaches ~4e4 1/s (electrical pole at R_e = 70 Ohm): 1e-10
        # relative)
        assert np.max(np.abs(nlp.lyapunov_residual(x))) < 1e-5


@pytest.mark.slow
def test_few_point_half_car_front_solves_and_agrees():
    problem = get_problem("zuo2013-half-regen")
    front = solve_front(problem, points=5)
    assert not front.failed
    assert {p.status for p in front.points} == {"Solve_Succeeded"}
    for point in front.points:
        numeric = problem.evaluate_design(point.design)
        for o in problem.objectives:
            assert point.objectives[o.index] == pytest.approx(numeric[o.index], rel=1e-12)
        assert point.model_agreement < 1e-6
        assert 3 * numeric["front.stroke_rms_m"] <= 0.08 * (1 + 1e-6)


def test_decoupled_half_car_reproduces_the_quarter_car_optimum():
    # closed-form check: with I_pitch = m_body a b the body's pitch and heave decouple and each
    # corner is a quarter car with body mass m_body b/(a+b) (front), whatever the delay; so
    # front-corner objectives over front-corner variables have the quarter car's optimum
    car = dataclasses.replace(HALF, I_pitch=HALF.m_body * HALF.a * HALF.b)
    quarter = ro.QuarterCar(m1=HALF.front.m1, m2=car.body_share("front"), k1=HALF.front.k1,
                            k2=HALF.front.k2)
    common = dict(road=ROAD, speed=ro.mph(60), suspension=TRANSDUCER.with_load(5.0))
    variables = [("R_e", 0.1, 100.0, True), ("k2", 10e3, 40e3, False)]
    half = DesignProblem(
        vehicle=car, **common,
        variables=tuple(Variable(name=f"front.{n}", lower=lo, upper=hi, log=g)
                        for n, lo, hi, g in variables),
        objectives=(Objective(index="front.handling_rms"),),
        constraints=(Constraint(index="front.stroke_rms_m", factor=3.0, upper=0.05),))
    qc = DesignProblem(
        vehicle=quarter, **common,
        variables=tuple(Variable(name=n, lower=lo, upper=hi, log=g)
                        for n, lo, hi, g in variables),
        objectives=(Objective(index="handling_rms"),),
        constraints=(Constraint(index="stroke_rms_m", factor=3.0, upper=0.05),))
    results = []
    for problem in (half, qc):
        nlp = ScalarisedNLP(problem)
        sol = nlp.solve(x0=nlp.start_vector(), utopia=[0.0], span=[1.0], weights=[1.0])
        assert sol.status == "Solve_Succeeded"
        results.append((nlp.design_of(sol.x[:2]), nlp.raw_objectives(sol.x)[0]))
    (d_half, f_half), (d_qc, f_qc) = results
    assert f_half == pytest.approx(f_qc, rel=1e-7)
    assert d_half["front.R_e"] == pytest.approx(d_qc["R_e"], rel=1e-5)
    assert d_half["front.k2"] == pytest.approx(d_qc["k2"], rel=1e-5)


def test_delay_exponential_derivatives():
    # second methods: scipy's expm for the value, central differences for the Jacobian, the
    # forward-over-forward second derivatives for the reverse-mode Hessian contraction
    import scipy.linalg

    nlp = ScalarisedNLP(get_problem("zuo2013-half-regen"))
    delay = nlp._delay
    u = np.array([0.3, 0.6, 0.8, 0.2])
    G, J, H = delay._evaluate(u, 2)
    A = delay.A_fun(u)[0].full()
    exact = scipy.linalg.expm(A * delay.pairs[0][1]) @ delay.B[:, 0]
    assert np.max(np.abs(G - exact)) < 1e-10 * np.max(np.abs(exact))
    # central differences of the exact exponential (those of the Padé chain itself carry
    # its ~1e-12 rounding divided by h)
    def exact_of(uu):
        return scipy.linalg.expm(delay.A_fun(uu)[0].full() * delay.pairs[0][1]) @ delay.B[:, 0]

    h = 1e-5
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        fd = (exact_of(u + e) - exact_of(u - e)) / (2 * h)
        assert np.max(np.abs(fd - J[:, k])) < 1e-6 * np.max(np.abs(J[:, k]))
    mu = np.random.default_rng(3).normal(size=G.size)
    reference = np.einsum("i,ikl->kl", mu, H)
    delay.evaluate(u + 0.01, 1)  # a Jacobian chain cached at another point is not reused
    assert np.allclose(delay.hessian_contraction(u, mu), reference, rtol=1e-12,
                       atol=1e-12 * np.max(np.abs(reference)))
    delay.evaluate(u, 1)  # ... and at the same point it is
    assert np.allclose(delay.hessian_contraction(u, mu), reference, rtol=1e-12,
                       atol=1e-12 * np.max(np.abs(reference)))
