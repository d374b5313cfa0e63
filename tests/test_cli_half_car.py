"""``regenopt evaluate`` on the half car: per-axle options, the JSON, the table, bad input.

References: the library's own ``regenopt.evaluate`` (the CLI must add nothing to the physics);
the two equivalent quarter cars of a half car with dynamic index 1 (I_pitch = m_body·a·b),
whose corners decouple exactly (issue 10), evaluated by the quarter-car CLI; the closed form
P_passive = c·E[v²] of a viscous damper, which tells which corner got which damper.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

import regenopt as ro
from regenopt.cli import main
from regenopt.indices import INDEX_UNITS, index_spec, specs
from regenopt.params import Corner, HalfCar, ViscousDamper, get_vehicle
from regenopt.road import Road
from regenopt.units import mph

HALF = ["--vehicle", "zuo2013-half-car"]
ROAD = ["--road", "C", "--speed-mph", "60"]
README = Path(__file__).resolve().parents[1] / "README.md"


def _json(capsys, argv):
    assert main(["evaluate", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _exit_code(argv):
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def _half_car_toml(path: Path, car: HalfCar) -> str:
    lines = ['[vehicle]', 'model = "half-car"']
    lines += [f"{k} = {getattr(car, k)!r}" for k in ("m_body", "I_pitch", "a", "b")]
    for corner in ("front", "rear"):
        c = car.corner(corner)
        lines += [f"[vehicle.{corner}]"] + [f"{k} = {getattr(c, k)!r}"
                                            for k in ("m1", "k1", "k2", "c1")]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _quarter_car_toml(path: Path, car: ro.QuarterCar) -> str:
    path.write_text("[vehicle]\n" + "".join(f"{k} = {getattr(car, k)!r}\n"
                                            for k in ("m1", "m2", "k1", "k2", "c1")))
    return str(path)


# --- the JSON is the library's result ------------------------------------------------------

def test_json_equals_the_library(capsys):
    res = _json(capsys, [*HALF, *ROAD, "--damping", "front=1500,rear=1200"])
    perf = ro.evaluate(get_vehicle("zuo2013-half-car"),
                       {"front": ViscousDamper(c=1500.0), "rear": ViscousDamper(c=1200.0)},
                       Road.iso8608_class("C"), mph(60))
    expected = perf.as_dict()
    for key, value in expected.items():
        assert res[key] == value, key  # same floats: the CLI only formats
    for name in ("power_mechanical_W", "power_electrical_W", "heave_accel_rms_m_s2",
                 "pitch_accel_rms_rad_s2", "comfort_weighted_rms_m_s2", "handling_rms_worst",
                 "efficiency"):
        assert name in res
    assert set(res["corners"]) == {"front", "rear"}
    assert set(res["corners"]["front"]) == set(INDEX_UNITS)
    assert set(res["points"]) == {"driver"}
    assert res["power_electrical_W"] is None and res["efficiency"] is None
    assert res["per"] == "half-car"


def test_json_vehicle_suspension_delay_and_units(capsys):
    res = _json(capsys, [*HALF, *ROAD, "--transducer", "ref-ballscrew",
                         "--load-resistance", "front=5,rear=10"])
    car = res["vehicle"]
    assert (car["model"], car["m_body"], car["I_pitch"], car["a"], car["b"]) == (
        "half-car", 725.4, 1200.0, 1.2, 1.5)
    assert car["front"] == {"m1": 40.0, "k1": 182087.0, "k2": 20053.0, "c1": 0.0}
    assert car["points"] == {"driver": -0.2}
    assert res["suspension"]["front"]["R_e"] == 5.0 and res["suspension"]["rear"]["R_e"] == 10.0
    assert res["suspension"]["front"]["type"] == "transducer"
    assert res["wheelbase_delay_s"] == pytest.approx(2.7 / mph(60), rel=1e-15)
    assert res["speed_m_s"] == pytest.approx(mph(60), rel=1e-15)
    assert res["road_convention"] == "iso8608" and res["road_intensity_q"] > 0
    # units: one per flat index name, from the registry
    units = res["units"]
    assert units["pitch_accel_rms_rad_s2"] == "rad/s^2"
    assert units["front.handling_rms"] == "-" and units["rear.current_rms_A"] == "A"
    assert units["driver.comfort_weighted_rms_m_s2"] == "m/s^2"
    flat = {k for k in res if k in {s.name for s in specs("vehicle")}}
    flat |= {f"{c}.{k}" for c in res["corners"] for k in res["corners"][c]}
    flat |= {f"{p}.{k}" for p in res["points"] for k in res["points"][p]}
    assert set(units) == flat
    assert all(units[k] == index_spec(k).unit for k in units)
    # totals are the corners' sums
    total = sum(res["corners"][c]["power_electrical_W"] for c in ("front", "rear"))
    assert res["power_electrical_W"] == pytest.approx(total, rel=1e-14)


def test_one_value_means_every_corner(capsys):
    one = _json(capsys, [*HALF, *ROAD, "--transducer", "ref-ballscrew", "--load-resistance", "5"])
    per = _json(capsys, [*HALF, *ROAD, "--transducer", "front=ref-ballscrew,rear=ref-ballscrew",
                         "--load-resistance", "front=5,rear=5"])
    for key in ("power_electrical_W", "pitch_accel_rms_rad_s2", "corners", "points"):
        assert one[key] == per[key]
    default = _json(capsys, [*HALF, *ROAD])  # the preset's nominal damper on both axles
    given = _json(capsys, [*HALF, *ROAD, "--damping", "1388"])
    assert default["corners"] == given["corners"]
    assert default["suspension"]["rear"]["c"] == 1388.0


def test_per_axle_dampings_reach_their_corners(capsys):
    res = _json(capsys, [*HALF, *ROAD, "--damping", "front=2000,rear=800"])
    for corner, c in (("front", 2000.0), ("rear", 800.0)):
        idx = res["corners"][corner]
        # a viscous damper dissipates c E[v^2]
        assert idx["power_passive_W"] == pytest.approx(
            c * idx["suspension_velocity_rms_m_s"] ** 2, rel=1e-12)
        assert res["suspension"][corner]["c"] == c
    swapped = _json(capsys, [*HALF, *ROAD, "--damping", "rear=800,front=2000"])
    assert swapped["corners"] == res["corners"]  # the order of the pairs does not matter


# --- dynamic index 1: two quarter cars --------------------------------------------------------

# Tyre damping c1 only with the damper: with an inerter (the transducer's J M^2) c1 feeds white
# road velocity through to the body, so at the rear the body acceleration is infinite, and at
# the front the decoupling is exact only up to round-off (D ~ 1e-18, which h2 treats as a
# feed-through: reported to the lead).
@pytest.mark.parametrize("suspension, per_corner, rear_c1", [
    (["--damping", "front=1500,rear=1100"],
     {"front": ["--damping", "1500"], "rear": ["--damping", "1100"]}, 30.0),
    (["--transducer", "ref-ballscrew", "--load-resistance", "front=4,rear=12"],
     {"front": ["--transducer", "ref-ballscrew", "--load-resistance", "4"],
      "rear": ["--transducer", "ref-ballscrew", "--load-resistance", "12"]}, 0.0),
])
def test_decoupled_half_car_corners_equal_the_quarter_car_cli(capsys, tmp_path, suspension,
                                                              per_corner, rear_c1):
    base = get_vehicle("zuo2013-half-car")
    car = HalfCar(m_body=base.m_body, I_pitch=base.m_body * base.a * base.b, a=base.a, b=base.b,
                  front=Corner(m1=38.0, k1=190000.0, k2=21000.0),
                  rear=Corner(m1=45.0, k1=175000.0, k2=26000.0, c1=rear_c1))
    assert car.dynamic_index == pytest.approx(1.0, rel=1e-15)
    half = _json(capsys, ["--vehicle", _half_car_toml(tmp_path / "half.toml", car), *ROAD,
                          *suspension])
    compared = 0
    for corner, quarter in car.equivalent_quarter_cars().items():
        path = _quarter_car_toml(tmp_path / f"{corner}.toml", quarter)
        qc = _json(capsys, ["--vehicle", path, *ROAD, *per_corner[corner]])
        assert qc["per"] == "corner"
        for key in INDEX_UNITS:
            got = half["corners"][corner][key]
            if got is None:  # no comfort filter per corner on a half car; electrical of a damper
                assert key == "comfort_weighted_rms_m_s2" or qc[key] is None
                continue
            assert got == pytest.approx(qc[key], rel=1e-10, abs=1e-300), (corner, key)
            compared += 1
    assert compared >= 2 * 8


# --- the table -----------------------------------------------------------------------------

def test_table_labels_units_and_delay(capsys):
    assert main(["evaluate", *HALF, *ROAD, "--transducer", "ref-ballscrew",
                 "--load-resistance", "front=5,rear=10"]) == 0
    out = capsys.readouterr().out
    res = _json(capsys, [*HALF, *ROAD, "--transducer", "ref-ballscrew",
                         "--load-resistance", "front=5,rear=10"])
    assert f"wheelbase delay: tau = (a + b)/V = {2.7 / mph(60):.4g} s" in out
    lines = out.splitlines()
    for s in specs("vehicle"):
        row = [ln for ln in lines if ln.startswith(s.label + "  ")]
        if res.get(s.name) is None:   # roll and the We-weighted rotations: full car only
            assert s.name in ("roll_accel_rms_rad_s2", "pitch_weighted_rms_rad_s2",
                              "roll_weighted_rms_rad_s2") and not row
            continue
        assert len(row) == 1, s.name
        value, unit = row[0][len(s.label):].split()
        assert float(value) == pytest.approx(res[s.name], rel=1e-4) and unit == s.unit
    header = next(ln for ln in lines if ln.startswith("index (per corner)"))
    assert header.split()[-3:] == ["front", "rear", "unit"]
    for s in specs("corner"):
        row = [ln for ln in lines if ln.startswith(s.label + "  ")]
        if res["corners"]["front"][s.name] is None:
            assert not row
            continue
        front, rear, unit = row[0][len(s.label):].split()
        assert float(front) == pytest.approx(res["corners"]["front"][s.name], rel=1e-4)
        assert float(rear) == pytest.approx(res["corners"]["rear"][s.name], rel=1e-4)
        assert unit == s.unit
    assert "at the point driver (0.2 m behind the CG)" in out
    assert f"four-wheel mean electrical power: {2 * res['power_electrical_W']:.4g} W" in out


def _readout_blocks(text: str) -> list[tuple[str, str]]:
    """(command, printed output) of each README block that starts with ``$ regenopt evaluate``."""
    return re.findall(r"```\n\$ (regenopt evaluate[^\n]*)\n(.*?)```", text, flags=re.S)


def test_readme_half_car_example_is_what_the_command_prints(capsys):
    blocks = [b for b in _readout_blocks(README.read_text()) if "half-car" in b[0]]
    assert blocks, "README has no '$ regenopt evaluate --vehicle zuo2013-half-car' block"
    for command, printed in blocks:
        assert main(command.split()[1:]) == 0
        assert capsys.readouterr().out == printed, command


def test_readme_half_car_file_is_the_preset(tmp_path):
    text = re.search(r"```toml\n# sedan.toml\n(.*?)```", README.read_text(), flags=re.S).group(1)
    path = tmp_path / "sedan.toml"
    path.write_text(text)
    car, preset = get_vehicle(str(path)), get_vehicle("zuo2013-half-car")
    assert car == HalfCar(**{**preset.__dict__, "name": "sedan"})


# --- bad input: one line, exit 2 -----------------------------------------------------------

_HALF_TOML = """[vehicle]
model = "half-car"
m_body = 725.4
I_pitch = 1200.0
a = 1.2
b = 1.5
[vehicle.front]
m1 = 40.0
k1 = 182087.0
k2 = 20053.0
[vehicle.rear]
m1 = 40.0
k1 = 182087.0
k2 = 20053.0
"""


@pytest.mark.parametrize("argv, fragment", [
    (["--damping", "front=1000,rear=1200"],
     "--damping front=1000,rear=1200: values per corner need a vehicle with corners"),
    (["--transducer", "ref-ballscrew", "--load-resistance", "front=5,rear=3"],
     "--load-resistance front=5,rear=3: values per corner need a vehicle with corners"),
    ([*HALF, "--damping", "front=1000"], "--damping front=1000: no value for corner 'rear'"),
    ([*HALF, "--damping", "middle=1000,rear=3"],
     "argument --damping: unknown corner 'middle' in 'middle=1000,rear=3'; corners: front, rear"),
    ([*HALF, "--damping", "front=abc,rear=1"],
     "argument --damping: front=abc: must be a number [N s/m]; got 'abc'"),
    ([*HALF, "--damping", "front=1,rear=-1"],
     "argument --damping: rear=-1: must be >= 0 [N s/m]; got '-1'"),
    ([*HALF, "--damping", "front=1,front=2"], "corner 'front' is given twice"),
    ([*HALF, "--damping", "front=1,rear"], "'rear' in 'front=1,rear' is not corner=value"),
    ([*HALF, "--transducer", "ref-ballscrew", "--load-resistance", "front=5"],
     "--load-resistance front=5: no value for corner 'rear'"),
    ([*HALF, "--transducer", "front=ref-ballscrew,rear=ref-ballscrew"],
     "--load-resistance is required with --transducer (R_e [Ohm], >= 0; none for corner front)"),
    ([*HALF, "--transducer", "front=ref-ballscrew,rear=nope", "--load-resistance", "5"],
     "transducer preset 'nope' is unknown"),
    ([*HALF, "--transducer", "front=,rear=ref-ballscrew", "--load-resistance", "5"],
     "argument --transducer: front=: must be a preset name or a .toml file"),
    ([*HALF, "--load-resistance", "front=5,rear=3"], "--load-resistance needs --transducer"),
])
def test_bad_per_axle_options_one_line_exit_2(capsys, argv, fragment):
    assert _exit_code(["evaluate", "--road", "C", "--speed", "20", *argv]) == 2
    err = capsys.readouterr().err
    assert fragment in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("edit, fragment", [
    (lambda t: t[:t.index("[vehicle.rear]")], "missing table [vehicle.rear]"),
    (lambda t: t.replace("a = 1.2", "a = -1.2"), "a (CG to front axle) must be > 0 [m]; got -1.2"),
    (lambda t: t.replace("b = 1.5", "bb = 1.5"), "unknown key 'bb' in [vehicle]"),
    (lambda t: t.replace("m_body = 725.4", "m2 = 725.4"),
     "unknown key 'm2' in [vehicle]; allowed: m_body, I_pitch, a, b"),
    (lambda t: t.replace("[vehicle.front]\nm1 = 40.0", "[vehicle.front]\nm1 = 40.0\nmm = 1"),
     "unknown key 'mm' in [vehicle.front]; allowed: m1, k1, k2, c1"),
    (lambda t: t.replace("[vehicle.rear]\nm1 = 40.0\n", "[vehicle.rear]\n"),
     "missing key 'm1'"),
    (lambda t: t.replace('"half-car"', '"space-car"'), "model must be one of"),
    (lambda t: t.replace('"half-car"', '"full-car"'), "missing key 'I_roll'"),
])
def test_bad_half_car_file_one_line_exit_2(capsys, tmp_path, edit, fragment):
    path = tmp_path / "car.toml"
    path.write_text(edit(_HALF_TOML))
    code = _exit_code(["evaluate", "--vehicle", str(path), "--road", "C", "--speed", "20",
                       "--damping", "front=1000,rear=1200"])
    err = capsys.readouterr().err
    assert code == 2
    assert fragment in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_subprocess_per_axle_errors_are_one_line():
    for argv, fragment in [
        (["--damping", "front=1000,rear=1200"], "values per corner need a vehicle with corners"),
        ([*HALF, "--damping", "front=abc,rear=1"], "front=abc: must be a number [N s/m]"),
    ]:
        proc = subprocess.run([sys.executable, "-m", "regenopt", "evaluate", "--road", "C",
                               "--speed", "20", *argv], capture_output=True, text=True)
        assert proc.returncode == 2 and proc.stdout == ""
        assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1
        assert fragment in proc.stderr


def test_half_car_file_evaluates_like_the_preset(capsys, tmp_path):
    path = tmp_path / "sedan.toml"
    path.write_text(_HALF_TOML + "[vehicle.points]\ndriver = -0.2\n")
    from_file = _json(capsys, ["--vehicle", str(path), *ROAD, "--damping", "1388"])
    preset = _json(capsys, [*HALF, *ROAD, "--damping", "1388"])
    assert from_file["corners"] == preset["corners"] and from_file["points"] == preset["points"]
    assert from_file["vehicle"]["name"] == "sedan"
    assert math.isfinite(from_file["pitch_accel_rms_rad_s2"])


def test_quarter_car_json_keys_unchanged(capsys):
    res = _json(capsys, [*ROAD, "--transducer", "ref-ballscrew", "--load-resistance", "5"])
    assert set(res) == {*INDEX_UNITS, "road_convention", "road_intensity_q", "speed_m_s",
                        "weighting", "road_label", "per", "road", "speed_mph", "vehicle",
                        "suspension", "units", "regenopt_version",
                        "road_cutoff_rad_s"}   # issue 14 item 15: the cutoff echoed
    assert res["units"] == INDEX_UNITS and res["per"] == "corner"
    assert set(res["vehicle"]) == {"m1", "m2", "k1", "k2", "c1", "name"}
