"""Robust fronts of ``regenopt pareto`` (issue 13, item 5): scenario copies of the model in the
NLP, statistics over the scenarios as objectives and limits.

References: every robust value is recomputed here from :func:`regenopt.evaluate` at each
scenario's vehicle (built with ``dataclasses.replace`` in this file, not by the problem) and
combined with the formulas written out below (mean Σ w f, std sqrt(Σ w f² − mean²), worst
max/min); the scenario weights are the products of the file's normalised weights.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import regenopt as ro
from regenopt.cli import main
from regenopt.errors import ParameterError
from regenopt.optimize import ScalarisedNLP, load_problem, solve_front

ROOT = Path(__file__).resolve().parents[1]
ROBUST_FILE = ROOT / "docs" / "formats" / "problem-robust.toml"

# the scenario values and weights of docs/formats/problem-robust.toml, as written there
K1 = ((163878.3, 0.25), (182087.0, 0.5), (200295.7, 0.25))
M2 = ((362.7, 0.6), (462.7, 0.4))

TWO_VARIABLES = """
[problem]
name = "{name}"
vehicle = "zuo2013-midsize"
transducer = "ref-ballscrew"
road_class = "C"
speed_mph = 60.0
{uncertain}

[[variables]]
name = "R_e"
lower = 0.5
upper = 20.0
log = true

[[variables]]
name = "lead"
lower = 0.005
upper = 0.02

[[objectives]]
index = "power_electrical_W{power}"
sense = "max"

[[objectives]]
index = "comfort_weighted_rms_m_s2{comfort}"

[[constraints]]
index = "stroke_rms_m{stroke}"
factor = 3.0
upper = 0.08
"""


def _problem(tmp_path: Path, name: str, uncertain: str = "", power: str = "",
             comfort: str = "", stroke: str = "", **replace: str):
    text = TWO_VARIABLES.format(name=name, uncertain=uncertain, power=power,
                                comfort=comfort, stroke=stroke)
    for old, new in replace.items():
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return load_problem(path)


def _scenario_indices(problem, design, k1, m2):
    """regenopt.evaluate at one scenario, built independently of the problem's code."""
    vehicle = dataclasses.replace(ro.get_vehicle("zuo2013-midsize"), k1=k1, m2=m2,
                                  k2=design.get("k2", 20053.0))
    transducer = ro.get_transducer("ref-ballscrew")
    transducer = dataclasses.replace(transducer, R_e=design["R_e"],
                                     M=2.0 * math.pi / design["lead"])
    return ro.evaluate(vehicle, transducer, ro.Road.iso8608_class("C"), ro.mph(60.0)).indices()


@pytest.fixture(scope="module")
def robust_front():
    problem = load_problem(ROBUST_FILE)
    return problem, solve_front(problem, points=4)


def test_the_file_gives_its_scenarios_exactly(robust_front):
    problem, _ = robust_front
    scenarios = problem.scenarios()
    expected = [((k, m), wk * wm) for k, wk in K1 for m, wm in M2]
    assert len(scenarios) == 6
    for s, ((k, m), w) in zip(scenarios, expected):
        assert s.values == {"k1": k, "m2": m}
        assert s.weight == pytest.approx(w, rel=1e-15)
    assert sum(s.weight for s in scenarios) == pytest.approx(1.0, rel=1e-15)


def test_robust_objectives_recomputed_by_evaluate_at_each_scenario(robust_front):
    problem, front = robust_front
    assert len(front) == 4 and not front.failed
    for point in front.points:
        power, comfort, stroke, weights = [], [], [], []
        for (k, wk) in K1:
            for (m, wm) in M2:
                idx = _scenario_indices(problem, point.design, k, m)
                power.append(idx["power_electrical_W"])
                comfort.append(idx["comfort_weighted_rms_m_s2"])
                stroke.append(idx["stroke_rms_m"])
                weights.append(wk * wm)
        mean_power = sum(w * p for w, p in zip(weights, power))
        assert point.objectives["power_electrical_W_mean"] == pytest.approx(mean_power,
                                                                            rel=1e-8)
        assert point.objectives["comfort_weighted_rms_m_s2_worst"] == pytest.approx(
            max(comfort), rel=1e-8)
        # the worst-case limit holds in every scenario (3 sigma stroke <= 80 mm)
        assert max(3.0 * s for s in stroke) <= 0.08 * (1 + 1e-6)
        assert point.constraints["3*stroke_rms_m_worst <= 0.08"] == pytest.approx(
            3.0 * max(stroke), rel=1e-8)
        # the per-scenario indices of the point
        for j, c in enumerate(comfort):
            assert point.indices[f"scenario{j + 1}.comfort_weighted_rms_m_s2"] == \
                pytest.approx(c, rel=1e-8)


def test_robust_front_is_no_better_than_the_nominal_one(robust_front):
    """Provable with the nominal design among the scenarios (k1 = 182087, m2 = 362.7):
    worst_s f_s(x) >= f_nominal(x) at every design, and the robust feasible set lies in the
    nominal one, so min_x worst comfort >= min_x nominal comfort; and every robust design
    is feasible for the nominal problem."""
    problem, front = robust_front
    nominal_problem = dataclasses.replace(
        problem, uncertain=(), name="nominal",
        objectives=tuple(dataclasses.replace(o, index=o.base_index) for o in problem.objectives),
        constraints=tuple(dataclasses.replace(c, index=c.base_index)
                          for c in problem.constraints))
    nominal = solve_front(nominal_problem, points=2)
    best_nominal = min(p.objectives["comfort_weighted_rms_m_s2"] for p in nominal.points)
    best_robust = min(p.objectives["comfort_weighted_rms_m_s2_worst"] for p in front.points)
    assert best_robust >= best_nominal * (1 - 1e-6)
    for point in front.points:
        at_nominal = _scenario_indices(problem, point.design, 182087.0, 362.7)
        assert point.objectives["comfort_weighted_rms_m_s2_worst"] >= \
            at_nominal["comfort_weighted_rms_m_s2"] * (1 - 1e-12)
        assert 3.0 * at_nominal["stroke_rms_m"] <= 0.08 * (1 + 1e-6)
        assert point.indices["comfort_weighted_rms_m_s2"] == pytest.approx(
            at_nominal["comfort_weighted_rms_m_s2"], rel=1e-10)


def test_one_nominal_scenario_gives_the_nominal_front(tmp_path):
    one = """
[problem.uncertain.k1]
distribution = "scenarios"
values = [182087.0]
"""
    robust = _problem(tmp_path, "one", one, power="_mean", comfort="_worst", stroke="_worst")
    nominal = _problem(tmp_path, "nominal")
    a, b = solve_front(robust, points=4), solve_front(nominal, points=4)
    assert len(a) == len(b) == 4
    names = (("power_electrical_W_mean", "power_electrical_W"),
             ("comfort_weighted_rms_m_s2_worst", "comfort_weighted_rms_m_s2"))
    # each anchor's own optimum is well determined by IPOPT (tol 1e-8)
    for j, (r, n) in enumerate(names):
        assert a.points[j].objectives[r] == pytest.approx(b.points[j].objectives[n], rel=1e-7)
    # the other values lie where the optimum is flat (a change of the design by d changes the
    # optimised objective by O(d^2)); measured agreement 3e-5 in the objectives, 1.3e-4 in R_e
    # at the power anchor: the same front to the solver's accuracy
    for p, q in zip(a.points, b.points):
        assert p.label.replace("_mean", "").replace("_worst", "") == q.label
        for r, n in names:
            assert p.objectives[r] == pytest.approx(q.objectives[n], rel=1e-4)
        for k in ("R_e", "lead"):
            assert p.design[k] == pytest.approx(q.design[k], rel=1e-3)


def test_std_and_sampled_scenarios_at_the_start_design(tmp_path):
    """A uniform k1 drawn uncertain_samples times (numpy default_rng(seed).uniform, weight
    1/n each); the NLP's mean and std of the comfort at the start design against evaluate."""
    table = """uncertain_samples = 3
uncertain_seed = 7
[problem.uncertain.k1]
distribution = "uniform"
relative = 0.1
"""
    problem = _problem(tmp_path, "std", table, power="_mean", comfort="_std")
    draws = np.random.default_rng(7).uniform(0.9 * 182087.0, 1.1 * 182087.0, 3)
    scenarios = problem.scenarios()
    assert [s.values["k1"] for s in scenarios] == pytest.approx(draws, rel=1e-15)
    assert [s.weight for s in scenarios] == pytest.approx([1 / 3] * 3, rel=1e-15)
    nlp = ScalarisedNLP(problem)
    x = nlp.covariance_start(nlp.u_start)
    values = nlp.indices(x)
    design = nlp.design_of(nlp.u_start)
    comfort = np.array([_scenario_indices(problem, design, k, 362.7)
                        ["comfort_weighted_rms_m_s2"] for k in draws])
    power = np.array([_scenario_indices(problem, design, k, 362.7)["power_electrical_W"]
                      for k in draws])
    std = math.sqrt(np.mean(comfort ** 2) - np.mean(comfort) ** 2)
    assert values["comfort_weighted_rms_m_s2_std"] == pytest.approx(std, rel=1e-6)
    assert values["power_electrical_W_mean"] == pytest.approx(np.mean(power), rel=1e-8)
    # the numeric path (problem.evaluate_design) agrees with the NLP's
    numeric = problem.evaluate_design(design)
    assert numeric["comfort_weighted_rms_m_s2_std"] == pytest.approx(std, rel=1e-6)


@pytest.mark.parametrize("kwargs, match", [
    (dict(comfort="_q90", uncertain="[problem.uncertain.k1]\ndistribution = 'scenarios'\n"
                                     "values = [1.8e5, 1.9e5]"),
     "a quantile is not a smooth function .* allowed suffixes: _mean, _std, _worst"),
    (dict(comfort="_worst"), "needs \\[problem.uncertain\\] parameters"),
    (dict(power="_worst", uncertain="[problem.uncertain.k1]\ndistribution = 'scenarios'\n"
                                    "values = [1.8e5, 1.9e5]",
          **{'sense = "max"': 'sense = "min"'}),
     "worst case of power_electrical_W is its minimum .* can only be maximised"),
    (dict(stroke="_worst", uncertain="[problem.uncertain.k1]\ndistribution = 'scenarios'\n"
                                     "values = [1.8e5, 1.9e5]",
          **{"upper = 0.08": "lower = 0.001"}),
     "can only be bounded by 'upper'"),
    (dict(uncertain="[problem.uncertain.R_e]\ndistribution = 'scenarios'\nvalues = [1.0]"),
     "'R_e' is a design variable and uncertain"),
    (dict(uncertain="[problem.uncertain.tyre]\ndistribution = 'scenarios'\nvalues = [1.0]"),
     "unknown uncertain parameter 'tyre'; allowed: m1, m2, k1"),
    (dict(uncertain="uncertain_samples = 65\n[problem.uncertain.k1]\n"
                    "distribution = 'normal'\nrelative_std = 0.1"),
     "give 65 scenarios; at most 64"),
    (dict(uncertain="[problem.uncertain.m2]\ndistribution = 'normal'\nstd = 4000.0"),
     "m2 .* must be > 0 \\[kg\\]"),
])
def test_bad_robust_problems_are_one_line(tmp_path, kwargs, match):
    with pytest.raises(ParameterError, match=match) as info:
        _problem(tmp_path, "bad", **kwargs)
    assert "\n" not in str(info.value)


def test_a_half_car_with_uncertain_parameters_is_refused(tmp_path):
    path = tmp_path / "half.toml"
    text = (ROOT / "docs" / "formats" / "problem-half-car.toml").read_text()
    path.write_text(text + "\n[problem.uncertain.m_body]\ndistribution = 'scenarios'\n"
                           "values = [700.0, 800.0]\n")
    with pytest.raises(ParameterError, match="need a model without an input delay"):
        load_problem(path)


def test_cli_robust_front_records_the_scenarios(tmp_path, capsys):
    out = tmp_path / "robust"
    assert main(["pareto", "--problem", str(ROBUST_FILE), "--points", "3", "--out", str(out),
                 "--no-figures", "--quiet"]) == 0
    table = pd.read_csv(out / "front.csv")
    for column in ("power_electrical_W_mean", "comfort_weighted_rms_m_s2_worst",
                   "stroke_rms_m_worst", "scenario6.stroke_rms_m"):
        assert column in table.columns
    data = json.loads((out / "front.json").read_text())
    scenarios = data["problem"]["scenarios"]
    assert [s["values"] for s in scenarios][:2] == [{"k1": 163878.3, "m2": 362.7},
                                                  {"k1": 163878.3, "m2": 462.7}]
    assert data["problem"]["uncertain_seed"] == 0
    assert data["units"]["comfort_weighted_rms_m_s2_worst"] == "m/s^2"
    assert data["units"]["scenario1.power_electrical_W"] == "W"
    row = table.iloc[0]
    worst = max(row[f"scenario{j}.comfort_weighted_rms_m_s2"] for j in range(1, 7))
    assert row["comfort_weighted_rms_m_s2_worst"] == pytest.approx(worst, rel=1e-12)


def test_cli_quantile_problem_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "q.toml"
    path.write_text(ROBUST_FILE.read_text().replace('"comfort_weighted_rms_m_s2_worst"',
                                                    '"comfort_weighted_rms_m_s2_q90"'))
    assert main(["pareto", "--problem", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "comfort_weighted_rms_m_s2_q90" in err and "_mean, _std, _worst" in err


def test_study_robust_front_small(tmp_path, capsys):
    from studies import robust_front

    assert robust_front.main(["--points", "3", "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / "robust_front.csv")
    assert list(table.columns) == list(robust_front.COLUMNS)
    assert set(table["front"]) == {"nominal", "robust"}
    robust = table[table["front"] == "robust"]
    assert robust["robust_feasible"].all()
    # the robust designs at the nominal car: feasible there (the nominal car is a scenario)
    assert (3.0 * robust["stroke_rms_m"] <= 0.08 * (1 + 1e-6)).all()
    side = json.loads((tmp_path / "robust_front.json").read_text())
    assert len(side["provenance"]["problem"]["scenarios"]) == 6
    assert (tmp_path / "robust_front.png").stat().st_size > 10_000


def test_solve_formulation_gives_the_same_robust_anchors(tmp_path):
    """The scenario copies as linear solves in the graph (formulation "solve") against the
    constrained covariance entries ("lyapunov"): the same anchor optima."""
    two = "[problem.uncertain.k1]\ndistribution = 'scenarios'\nvalues = [1.7e5, 1.95e5]"
    problem = _problem(tmp_path, "two", two, power="_mean", comfort="_worst", stroke="_worst")
    a = solve_front(problem, points=2, formulation="solve")
    b = solve_front(problem, points=2)
    for j, o in enumerate(problem.objectives):
        assert a.points[j].objectives[o.index] == pytest.approx(
            b.points[j].objectives[o.index], rel=1e-7)
