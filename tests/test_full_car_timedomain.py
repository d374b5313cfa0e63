"""The full car in the time domain through the CLI: a white-noise run writes a log with four
stroke columns (and roll), and `measure` reads it back per corner; the measured mean power
agrees with the H2 value within the measurement's interval."""

from __future__ import annotations

import json


from regenopt import h2
from regenopt.cli import main
from regenopt.params import VEHICLE_PRESETS, ViscousDamper
from regenopt.road import Road

CAR = VEHICLE_PRESETS["zuo2013-full-car"]


def test_simulate_log_of_the_full_car_is_measured_per_corner(tmp_path, capsys):
    log = tmp_path / "log.csv"
    assert main(["simulate", "--vehicle", "zuo2013-full-car", "--road", "C", "--speed", "27",
                 "--duration", "120", "--fs", "200", "--seed", "3", "--input", "white",
                 "--out", str(log), "--quiet"]) == 0
    capsys.readouterr()
    header = log.read_text().splitlines()[0].split(",")
    for corner in CAR.corner_names:
        assert f"{corner}.stroke_m" in header
    assert "roll_acceleration_rad_s2" in header
    assert main(["measure", str(log), "--damping", "1388", "--json", "--quiet"]) == 0
    res = json.loads(capsys.readouterr().out)
    ref = h2.evaluate(CAR, ViscousDamper(c=1388.0), Road.iso8608_class("C"), 27.0)
    assert set(res["corners"]) == set(CAR.corner_names)
    value, half = res["power_mean_W"], res["power_mean_ci95_W"]
    assert abs(value - ref.indices["power_mechanical_W"]) <= half
    assert half < 0.1 * value
