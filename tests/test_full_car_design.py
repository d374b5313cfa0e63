"""Full-car designs: per-axle variables (left = right) in problems, one R_e per axle in
`resistance`, and the CLI's per-axle and per-corner values."""

from __future__ import annotations

import dataclasses
import json

import pytest

from regenopt import h2
from regenopt.cli import main
from regenopt.errors import ParameterError
from regenopt.optimize import DesignProblem, Objective, Variable, get_problem
from regenopt.params import TRANSDUCER_PRESETS, VEHICLE_PRESETS
from regenopt.resistance import OperatingMix, select_axle_resistances
from regenopt.road import Road
from regenopt.units import mph

CAR = VEHICLE_PRESETS["zuo2013-full-car"]
T = TRANSDUCER_PRESETS["ref-ballscrew"]


def test_axle_variables_set_both_sides_and_equal_the_numeric_path():
    p = get_problem("zuo2013-full-regen")
    design = {"front.R_e": 4.0, "front.k2": 21000.0, "rear.R_e": 7.0, "rear.k2": 18000.0}
    values = p.design_values(design)
    assert values["front_left.R_e"] == values["front_right.R_e"] == 4.0
    assert values["rear_left.k2"] == values["rear_right.k2"] == 18000.0
    got = p.evaluate_design(design)
    # second path: the explicit per-corner vehicle and suspension
    car = CAR
    for c, k2 in (("front_left", 21000.0), ("front_right", 21000.0), ("rear_left", 18000.0),
                  ("rear_right", 18000.0)):
        car = dataclasses.replace(car, **{c: dataclasses.replace(car.corner(c), k2=k2)})
    susp = {c: T.with_load(4.0 if c.startswith("front") else 7.0) for c in car.corner_names}
    ref = h2.evaluate(car, susp, Road.iso8608_class("C"), mph(60)).flat()
    for key in p.objective_indices:
        assert got[key] == pytest.approx(ref[key], rel=1e-12)


def test_corner_variables_override_and_double_setting_is_refused():
    base = dict(vehicle=CAR, suspension=T, road=Road.iso8608_class("C"), speed=mph(60),
                objectives=(Objective(index="power_electrical_W", sense="max"),))
    p = DesignProblem(variables=(Variable(name="front_left.R_e", lower=1, upper=10),
                                 Variable(name="front_right.R_e", lower=1, upper=10),
                                 Variable(name="rear.R_e", lower=1, upper=10)), **base)
    values = p.design_values({"front_left.R_e": 2.0, "front_right.R_e": 3.0, "rear.R_e": 5.0})
    assert (values["front_left.R_e"], values["front_right.R_e"]) == (2.0, 3.0)
    assert values["rear_left.R_e"] == values["rear_right.R_e"] == 5.0
    with pytest.raises(ParameterError, match="'front.R_e' and 'front_left.R_e' both set R_e "
                                             "at corner 'front_left'"):
        DesignProblem(variables=(Variable(name="front.R_e", lower=1, upper=10),
                                 Variable(name="front_left.R_e", lower=1, upper=10),
                                 Variable(name="rear.R_e", lower=1, upper=10)), **base)
    with pytest.raises(ParameterError, match="the full car's corners are front_left"):
        DesignProblem(variables=(Variable(name="middle.R_e", lower=1, upper=10),), **base)


def test_axle_resistances_of_a_symmetric_car_on_correlated_tracks_are_the_half_cars():
    """Correlated tracks, equal sides: the full car is two half cars, so its per-axle optimum
    is the half car's and its power twice the half car's (second method: the half-car path)."""
    car = dataclasses.replace(CAR, road_tracks="correlated")
    mix = OperatingMix.single(Road.iso8608_class("C"), mph(60))
    full = select_axle_resistances(car, T, mix, n_grid=9)
    half = select_axle_resistances(car.half_car(), T, mix, n_grid=9)
    for axle in ("front", "rear"):
        assert full.load_resistance_ohm[axle] == pytest.approx(half.load_resistance_ohm[axle],
                                                                rel=1e-5)
    assert full.power_electrical_W == pytest.approx(2 * half.power_electrical_W, rel=1e-9)
    assert set(full.corner_power_electrical_W) == set(car.corner_names)


def test_cli_resistance_and_evaluate_take_axle_and_corner_values(capsys):
    road = ["--road", "C", "--speed-mph", "60"]
    assert main(["resistance", "--vehicle", "zuo2013-full-car", "--transducer",
                 "ref-ballscrew", *road, "--n-grid", "5", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res["load_resistance_ohm"]) == {"front", "rear"}
    assert main(["evaluate", "--vehicle", "zuo2013-full-car", "--transducer", "ref-ballscrew",
                 "--load-resistance", "front=4,rear_left=6,rear_right=7", *road, "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["per"] == "full-car" and ev["vehicle"]["road_tracks"] == "isotropic"
    assert [ev["suspension"][c]["R_e"] for c in CAR.corner_names] == [4.0, 4.0, 6.0, 7.0]
    assert ev["power_electrical_W"] == pytest.approx(
        sum(ev["corners"][c]["power_electrical_W"] for c in CAR.corner_names), rel=1e-12)
