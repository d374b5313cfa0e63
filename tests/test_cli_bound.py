"""``regenopt bound``: JSON points, files, and one-line errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import regenopt as ro
import regenopt.cli.bound
from regenopt.cli import main

from .figure_data import capture_figures, line_starting


def _check_bound_figure(fig, record, c_key, h_key):
    """The bound figure shows the points of bound.json: comfort-handling on the left, RMS
    actuator force and the power the actuator absorbs along the bound on the right."""
    ax, ax2, twin = fig.axes
    pts = sorted(record["points"], key=lambda p: p[c_key])
    comfort = [p[c_key] for p in pts]
    x, y = line_starting(ax, "H2-optimal active bound")
    np.testing.assert_allclose(x, comfort, rtol=1e-12)
    np.testing.assert_allclose(y, [p[h_key] for p in pts], rtol=1e-12)
    # a half car's force: sqrt of the sum over the corners (the axis label says so)
    corners = [k.partition(".")[0] for k in pts[0] if k.endswith(".actuator_force_rms_N")]
    expected = [math.sqrt(sum(p[f"{c}.actuator_force_rms_N"] ** 2 for c in corners))
                if corners else p["actuator_force_rms_N"] for p in pts]
    x, force = line_starting(ax2, "RMS actuator force")
    np.testing.assert_allclose(x, comfort, rtol=1e-12)
    np.testing.assert_allclose(force, expected, rtol=1e-12)
    _, absorbed = line_starting(twin, "mean power absorbed")
    np.testing.assert_allclose(absorbed, [-p["actuator_power_W"] for p in pts], rtol=1e-12)
    return absorbed


def test_bound_json_points(capsys):
    assert main(["bound", "--road", "C", "--speed-mph", "60", "--points", "3", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["solver"] == "CLARABEL" and res["road_convention"] == "iso8608"
    assert len(res["points"]) == 3 and res["rejected"] == []
    car = ro.get_vehicle("zuo2013-midsize")
    for point in res["points"]:
        assert point["status"] == "optimal" and point["accurate"] is True
        # Karnopp: no passive damper, so the actuator absorbs k1 q / 2
        assert point["actuator_power_absorbed_W"] == pytest.approx(
            car.k1 * res["road_intensity_q"] / 2, rel=1e-8)
    comfort = [p["comfort_weighted_rms_m_s2"] for p in res["points"]]
    handling = [p["handling_rms"] for p in res["points"]]
    assert comfort == sorted(comfort) and handling == sorted(handling, reverse=True)


def test_bound_out_writes_figure_and_json(tmp_path, capsys, monkeypatch):
    figures = capture_figures(monkeypatch, regenopt.cli.bound)
    assert main(["bound", "--road", "C", "--speed-mph", "60", "--points", "2", "--damping",
                 "500", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "passive damper c = 500 N s/m" in out
    data = json.loads((tmp_path / "bound.json").read_text())
    assert data["parameters"]["c"] == 500.0
    assert (tmp_path / "bound.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    absorbed = _check_bound_figure(figures["bound.png"], data, "comfort_weighted_rms_m_s2",
                                   "handling_rms")
    # Karnopp: the actuator and the 500 N s/m damper share the road's input k1 q / 2
    car = ro.get_vehicle("zuo2013-midsize")
    passive = np.array([p["power_passive_W"] for p in sorted(
        data["points"], key=lambda p: p["comfort_weighted_rms_m_s2"])])
    np.testing.assert_allclose(absorbed + passive, car.k1 * data["road_intensity_q"] / 2,
                               rtol=1e-6)


@pytest.mark.parametrize("argv, message", [
    (["--force-weight", "0"], r"singular H2 problem: weights.force = 0"),
    (["--voltage-rms-max", "20"], r"--voltage-rms-max needs --transducer"),
])
def test_bound_errors_one_line(argv, message, capsys):
    assert main(["bound", "--road", "C", "--speed-mph", "60", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    import re

    assert re.search(message, err[-1]) and err[-1].startswith("regenopt bound: error:")


@pytest.mark.parametrize("argv, message", [
    (["--stroke-weight", "-1"], "--stroke-weight: must be >= 0 [-]; got '-1'"),
    (["--points", "0"], "--points: must be an integer >= 1; got '0'"),
    (["--points", "x"], "--points: must be an integer >= 1; got 'x'"),
])
def test_bound_parser_error_one_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bound", "--road", "C", "--speed-mph", "60", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err



def test_bound_half_car_json_flat_keys(capsys):
    assert main(["bound", "--vehicle", "zuo2013-half-car", "--road", "C", "--speed-mph", "60",
                 "--points", "3", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["per"] == "vehicle" and res["pade_order"] == 8 and res["rejected"] == []
    car = ro.get_vehicle("zuo2013-half-car")
    assert res["wheelbase_delay_s"] == pytest.approx((car.a + car.b) / ro.mph(60), rel=1e-12)
    assert res["axes"] == ["driver.comfort_weighted_rms_m_s2", "handling_rms_worst"]
    for point in res["points"]:
        assert point["status"] == "optimal" and point["accurate"] is True
        for corner in ("front", "rear"):
            for key in ("handling_rms", "stroke_rms_m", "actuator_force_rms_N",
                        "actuator_power_W"):
                assert isinstance(point[f"{corner}.{key}"], float)
        assert point["weights"]["driver.comfort"] > 0
        assert point["objective_closed_loop"] == pytest.approx(point["objective"], rel=1e-6)
        assert point["actuator_power_W"] == pytest.approx(
            point["front.actuator_power_W"] + point["rear.actuator_power_W"], rel=1e-12)
        assert point["exact_delay"]["objective"] > 0
    comfort = [p["driver.comfort_weighted_rms_m_s2"] for p in res["points"]]
    handling = [p["handling_rms_worst"] for p in res["points"]]
    assert comfort == sorted(comfort) and handling == sorted(handling, reverse=True)


def test_bound_half_car_out_and_table(tmp_path, capsys, monkeypatch):
    figures = capture_figures(monkeypatch, regenopt.cli.bound)
    assert main(["bound", "--vehicle", "zuo2013-half-car", "--road", "C", "--speed-mph", "60",
                 "--points", "1", "--comfort-at", "cg", "--pade-order", "4", "--out",
                 str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "comfort at cg" in out and "order 4" in out and "rear handl." in out
    data = json.loads((tmp_path / "bound.json").read_text())
    assert data["axes"][0] == "comfort_weighted_rms_m_s2" and data["pade_order"] == 4
    assert (tmp_path / "bound.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    _check_bound_figure(figures["bound.png"], data, *data["axes"])


def test_bound_half_car_damping_per_axle(capsys):
    assert main(["bound", "--vehicle", "zuo2013-half-car", "--road", "C", "--speed-mph", "60",
                 "--points", "1", "--damping", "front=500,rear=300", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["parameters"]["front.c"] == 500.0 and res["parameters"]["rear.c"] == 300.0
    point = res["points"][0]
    # the passive dampers' own power (0 without them), per axle
    assert point["front.power_mechanical_W"] > 0 and point["rear.power_mechanical_W"] > 0


@pytest.mark.parametrize("argv, message", [
    (["--damping", "front=500,rear=300"], r"values per corner need a vehicle with corners"),
    (["--pade-order", "4"], r"--pade-order is a half-car option"),
    (["--comfort-at", "driver"], r"--comfort-at is a half-car option"),
    (["--vehicle", "zuo2013-half-car", "--comfort-at", "seat"],
     r"--comfort-at 'seat' is not a location .*allowed: cg, driver"),
])
def test_bound_half_car_options_errors_one_line(argv, message, capsys):
    assert main(["bound", "--road", "C", "--speed-mph", "60", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    import re

    assert re.search(message, err[-1]) and err[-1].startswith("regenopt bound: error:")


# ---- the harvesting bound (issue 12) ----------------------------------------------------

HARVEST = ["bound", "--road", "C", "--speed-mph", "60", "--transducer", "ref-ballscrew",
           "--neglect-inductance", "--quiet"]


def test_bound_json_points_report_bus_power_and_coil_loss(capsys):
    assert main([*HARVEST, "--points", "2", "--self-powered", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["kind"] == "harvest_bound" and res["transducer"]["transducer"] == "ref-ballscrew"
    karnopp = res["karnopp_power_W"]
    assert karnopp == pytest.approx(182087.0 * res["road_intensity_q"] / 2, rel=1e-12)
    for p in res["points"]:
        assert p["power_electrical_W"] >= -1e-6 * karnopp  # self-powered
        # energy balance: the road's k1 q/2 is harvested or lost in the coil or c_p
        assert p["power_electrical_W"] + p["power_coil_loss_W"] + p["power_parasitic_W"] \
            == pytest.approx(karnopp, rel=1e-8)
        assert p["method"] == "riccati" and p["min_power_electrical_W"] == 0.0
        for key in ("comfort_weighted_rms_m_s2", "handling_rms", "actuator_force_rms_N"):
            assert key in p


def test_plain_bound_points_report_bus_power(capsys):
    assert main(["bound", "--road", "C", "--speed-mph", "60", "--points", "2", "--json",
                 "--quiet"]) == 0
    for p in json.loads(capsys.readouterr().out)["points"]:
        # an ideal actuator without coil: its bus power is what it absorbs (k1 q/2 here)
        assert p["power_electrical_W"] == p["actuator_power_absorbed_W"]
        assert p["power_coil_loss_W"] == 0.0 and p["method"] in ("lmi", "riccati")


def test_harvest_front_csv(tmp_path, capsys):
    import pandas as pd

    assert main([*HARVEST, "--points", "2", "--harvest-front", "--power-levels", "3",
                 "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / "harvest_front.csv")
    assert len(table) == 6
    top = json.loads((tmp_path / "bound.json").read_text())["largest_power_electrical_W"]
    assert table["min_power_electrical_W"].max() == pytest.approx(top)
    assert (table["power_electrical_W"] >= table["min_power_electrical_W"]
            - 1e-6 * 123.4).all()
    side = json.loads((tmp_path / "harvest_front.json").read_text())
    assert side["provenance"]["kind"] == "harvest_bound"
    assert "harvest front" in capsys.readouterr().out


def test_zuo_nayfeh_points_solved_by_riccati(capsys):
    # issue 12: CLARABEL ends this sweep 'optimal_inaccurate' at its first point
    assert main(["bound", "--road", "C", "--speed-mph", "60", "--weighting", "zuo-nayfeh",
                 "--stroke-weight", "0.1", "--force-weight", "0.01", "--points", "4",
                 "--json", "--quiet"]) == 0
    points = json.loads(capsys.readouterr().out)["points"]
    assert len(points) == 4 and points[0]["method"] == "riccati"
    for p in points:
        assert p["objective"] == pytest.approx(p["riccati_objective"], rel=1e-6)
        assert p["objective_closed_loop"] == pytest.approx(p["objective"], rel=1e-6)


@pytest.mark.parametrize("argv, message", [
    (["--min-power-electrical", "500"],
     r"--min-power-electrical 500 W is above the largest bus power any controller of "
     r"transducer 'ref-ballscrew' attains here, 93\.75\d* W"),
    (["--harvest-front", "--self-powered"], r"--self-powered and --harvest-front exclude"),
    (["--damping", "100"], r"--damping: not allowed with argument --transducer"),
])
def test_harvest_errors_one_line(argv, message, capsys):
    import re

    try:
        code = main([*HARVEST, "--points", "2", *argv])
    except SystemExit as exc:  # argparse's own conflicts
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(message, err[0]), err


def test_harvest_input_errors(tmp_path, capsys):
    import re

    no_kt = tmp_path / "no-kt.toml"
    no_kt.write_text("[transducer]\nk_e = 0.1\nlead = 0.01\nR = 0.5\n")
    cases = [
        (["--transducer", str(no_kt)], r"missing key 'k_t'"),
        (["--min-power-electrical", "5"], r"--min-power-electrical needs --transducer"),
        (["--vehicle", "zuo2013-half-car", "--transducer", "ref-ballscrew",
          "--neglect-inductance"], r"--transducer is for a quarter car"),
    ]
    for argv, message in cases:
        assert main(["bound", "--road", "C", "--speed-mph", "60", "--points", "2", "--quiet",
                     *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and re.search(message, err[0]), err
    with pytest.raises(SystemExit) as exc:
        main([*HARVEST, "--min-power-electrical", "-1"])
    assert exc.value.code == 2
    assert "--min-power-electrical: must be >= 0 [W]; got '-1'" in capsys.readouterr().err
