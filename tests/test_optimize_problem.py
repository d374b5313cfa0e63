"""Problem specification: presets, TOML loading and validation errors (variable part matched)."""

from __future__ import annotations

import math

import pytest

import regenopt as ro
from regenopt.optimize import (
    Constraint,
    DesignProblem,
    Objective,
    Variable,
    get_problem,
    load_problem,
)

REFERENCE_TOML = """
[problem]
name = "from-file"
vehicle = "zuo2013-midsize"
transducer = "ref-ballscrew"
road_class = "C"
speed_mph = 60.0
weighting = "iso2631"

[[variables]]
name = "R_e"
lower = 0.1
upper = 100.0
log = true

[[variables]]
name = "lead"
lower = 0.005
upper = 0.020

[[variables]]
name = "k2"
lower = 10000.0
upper = 40000.0

[[objectives]]
index = "comfort_weighted_rms_m_s2"
reference = 2.0

[[objectives]]
index = "handling_rms"
reference = 0.5

[[objectives]]
index = "power_electrical_W"
sense = "max"
reference = 0.0

[[constraints]]
index = "stroke_rms_m"
factor = 3.0
upper = 0.08
"""


def _problem(**changes):
    base = dict(
        vehicle=ro.get_vehicle("zuo2013-midsize"),
        suspension=ro.get_transducer("ref-ballscrew"),
        road=ro.Road.iso8608_class("C"),
        speed=ro.mph(60),
        variables=(Variable(name="R_e", lower=0.1, upper=100.0, log=True),),
        objectives=(Objective(index="comfort_weighted_rms_m_s2"),
                    Objective(index="power_electrical_W", sense="max")),
    )
    base.update(changes)
    return DesignProblem(**base)


def test_reference_preset_is_the_issue_definition():
    # issue 4, "Reference problem preset zuo2013-regen"
    p = get_problem("zuo2013-regen")
    assert (p.vehicle.m1, p.vehicle.m2, p.vehicle.k1) == (40.0, 362.7, 182087.0)
    assert p.road.convention == "iso8608" and p.road.coefficient == pytest.approx(256e-6)
    assert p.speed == pytest.approx(60 * 0.44704)
    t = p.suspension
    assert (t.k_t, t.k_e, t.R, t.L, t.J, t.c_p, t.c_0) == (0.1, 0.1, 0.5, 2e-3, 3e-5, 150.0, 0.0)
    assert t.lead == pytest.approx(0.010)
    bounds = {v.name: (v.lower, v.upper) for v in p.variables}
    assert bounds == {"R_e": (0.1, 100.0), "lead": (0.005, 0.020), "k2": (10e3, 40e3)}
    assert [o.sense for o in p.objectives] == ["min", "min", "max"]
    assert p.constraints[0].describe() == "3*stroke_rms_m <= 0.08"
    assert p.hypervolume_reference == (2.0, 0.5, 0.0)


def test_toml_file_gives_the_same_problem(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(REFERENCE_TOML)
    loaded = load_problem(path)
    preset = get_problem("zuo2013-regen")
    assert loaded.describe() | {"name": ""} == preset.describe() | {"name": ""}
    assert get_problem(str(path)).name == "from-file"


def test_design_substitution_and_start():
    p = get_problem("zuo2013-regen")
    start = p.initial_design()
    # lead 10 mm and k2 = 20053 N/m are inside the bounds; R_e is unset -> log middle
    assert start["lead"] == pytest.approx(0.010)
    assert start["k2"] == pytest.approx(20053.0)
    assert start["R_e"] == pytest.approx(math.sqrt(0.1 * 100.0))
    values = p.design_values({"lead": 0.02, "k2": 3e4, "R_e": 5.0})
    assert values["M"] == pytest.approx(2 * math.pi / 0.02)
    assert p.suspension_for({"lead": 0.02, "R_e": 5.0}).R_e == 5.0
    assert p.vehicle_for({"k2": 3e4}).k2 == 3e4


@pytest.mark.parametrize("kwargs, match", [
    (dict(name="R_x", lower=1, upper=2), "unknown design variable 'R_x'"),
    (dict(name="R_e", lower=5, upper=5), r"empty bounds, lower 5.0 must be < upper 5.0"),
    (dict(name="k2", lower=-1, upper=5), r"lower bound must be > 0 .*got -1.0"),
    (dict(name="c_0", lower=0.0, upper=10, log=True), r"'c_0'.*> 0 for log scaling"),
    (dict(name="c_0", lower=-1.0, upper=10), r"'c_0': lower bound must be >= 0 .*got -1.0"),
    (dict(name="lead", lower="a", upper=1), r"lead lower bound must be a number"),
])
def test_variable_errors(kwargs, match):
    with pytest.raises(ro.ParameterError, match=match):
        Variable(**kwargs)


def test_index_errors():
    with pytest.raises(ro.ParameterError, match="objective index 'comfort' is unknown"):
        Objective(index="comfort")
    with pytest.raises(ro.ParameterError, match="sense must be 'min' or 'max'; got 'up'"):
        Objective(index="handling_rms", sense="up")
    with pytest.raises(ro.ParameterError, match="constraint index 'travel' is unknown"):
        Constraint(index="travel", upper=1.0)
    with pytest.raises(ro.ParameterError, match=r"infeasible bounds, lower 0.2 > upper 0.1"):
        Constraint(index="stroke_rms_m", lower=0.2, upper=0.1)
    with pytest.raises(ro.ParameterError, match="give 'upper' and/or 'lower'"):
        Constraint(index="stroke_rms_m")


def test_problem_errors():
    with pytest.raises(ro.ParameterError, match="'lead' and 'M' exclude each other"):
        _problem(variables=(Variable(name="lead", lower=0.005, upper=0.02),
                            Variable(name="M", lower=100, upper=1000),
                            Variable(name="R_e", lower=0.1, upper=10)))
    with pytest.raises(ro.ParameterError, match="design variable 'R_e' is given more than once"):
        _problem(variables=(Variable(name="R_e", lower=0.1, upper=10),) * 2)
    with pytest.raises(ro.ParameterError, match="R_e is not a design variable"):
        _problem(variables=(Variable(name="k2", lower=1e4, upper=4e4),))
    with pytest.raises(ro.ParameterError, match="'power_electrical_W' needs a transducer"):
        _problem(suspension=ro.ViscousDamper(c=1000.0),
                 variables=(Variable(name="c", lower=100, upper=5000),))
    with pytest.raises(ro.ParameterError, match="1 to 3 objectives; got 4"):
        _problem(objectives=tuple(Objective(index=k) for k in
                                  ("handling_rms", "stroke_rms_m", "force_rms_N",
                                   "current_rms_A")))
    with pytest.raises(ro.ParameterError, match="objective 'stroke_rms_m' has no hypervolume "
                       "'reference' but 'handling_rms' has one"):
        _problem(objectives=(Objective(index="handling_rms", reference=1.0),
                             Objective(index="stroke_rms_m")))


@pytest.mark.parametrize("text, match", [
    ("[problem]\ntransducer='ref-ballscrew'\nroad_class='C'\nspeed=20\ncolour=1\n",
     "unknown key 'colour' in \\[problem\\]"),
    ("[problem]\ntransducer='ref-ballscrew'\nspeed=20\n", "exactly one of road_class, gd"),
    ("[problem]\ntransducer='ref-ballscrew'\nroad_class='C'\nspeed=20\n"
     "[[variables]]\nname='R_e'\nlower=0.1\nupper=10\n"
     "[[objectives]]\nindex='comfort_weighted'\n", "objective index 'comfort_weighted'"),
    ("[problem]\ntransducer='ref-ballscrew'\nroad_class='C'\nspeed=20\n"
     "[[variables]]\nname='R_e'\nlower=0.1\nupper=10\nstep=1\n", "unknown key 'step'"),
    ("[problem\n", "is not valid TOML"),
])
def test_toml_errors(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ro.ParameterError, match=match) as info:
        load_problem(path)
    assert "bad.toml" in str(info.value)


def test_unknown_preset():
    with pytest.raises(ro.ParameterError, match="problem preset 'nope' is unknown"):
        get_problem("nope")
