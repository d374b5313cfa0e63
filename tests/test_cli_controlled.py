"""``regenopt simulate --control``: the modulated load from the command line (in-process).

References: the library run of :func:`regenopt.simulate.simulate_controlled` with the same
seed (the CLI only calls it), the passive ``regenopt simulate`` of the same seed for a
constant load range, and the exact H2 ``evaluate`` of the passive load of the same mean R_e.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

import regenopt as ro
from regenopt.cli import main
from regenopt.control_laws import LoadRange, Skyhook
from regenopt.simulate import simulate_controlled

BASE = ["simulate", "--road", "C", "--speed", "20", "--transducer", "ref-ballscrew",
        "--input", "white", "--duration", "40", "--fs", "500", "--seed", "3", "--quiet"]


def run_json(capsys, argv):
    capsys.readouterr()
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_skyhook_json_reports_the_law_and_matches_the_library(capsys):
    out = run_json(capsys, [*BASE, "--load-resistance", "5", "--control", "skyhook",
                            "--control-gain", "2500", "--load-range", "0", "60",
                            "--load-levels", "128", "--json"])
    control = out["control"]
    assert control["law"] == "skyhook" and control["c_sky_N_s_m"] == 2500.0
    assert control["load_range"] == {"R_min_ohm": 0.0, "R_max_ohm": 60.0, "levels": 128}
    assert control["nominal_load_ohm"] == 5.0
    system = ro.build_model(ro.get_vehicle("zuo2013-midsize"),
                            ro.get_transducer("ref-ballscrew").with_load(5.0),
                            ro.Road.iso8608_class("C"), 20.0)
    sim = simulate_controlled(system, Skyhook(c_sky=2500.0),
                              LoadRange(R_min=0.0, R_max=60.0, levels=128), duration=40.0,
                              fs=500.0, seed=3)
    ci = sim.confidence()
    for key in ("comfort_weighted_rms_m_s2", "power_electrical_W", "stroke_rms_m"):
        row = out["indices"][key]
        assert row["time_average"] == pytest.approx(ci[key][0], rel=1e-12)
        assert row["ci95_half_width"] == pytest.approx(ci[key][1], rel=1e-12)
        assert "h2" not in row                                   # no H2 of a controlled design
    mean_load = control["load_resistance_mean_ohm"]
    assert mean_load == pytest.approx(float(sim.load_resistance.mean()), rel=1e-12)
    passive = ro.evaluate(ro.get_vehicle("zuo2013-midsize"),
                          ro.get_transducer("ref-ballscrew").with_load(mean_load),
                          ro.Road.iso8608_class("C"), 20.0)
    assert out["indices"]["handling_rms"]["h2_passive_at_mean_load"] == pytest.approx(
        passive.handling_rms, rel=1e-12)


def test_constant_load_range_prints_the_passive_numbers(capsys):
    passive = run_json(capsys, [*BASE, "--load-resistance", "5", "--json"])
    held = run_json(capsys, [*BASE, "--load-resistance", "5", "--control", "groundhook",
                             "--load-range", "5", "5", "--json"])
    assert held["control"]["load_range"]["levels"] == 1
    # the same record (tests/test_simulate_controlled.py: states to round-off); its indices
    # are the step means, the passive ones the point samples: two estimators of the same
    # mean, apart by a fraction of the interval (most for the efficiency, a ratio whose
    # interval is narrow)
    for key, row in passive["indices"].items():
        ours = held["indices"][key]
        assert abs(ours["time_average"] - row["time_average"]) <= 0.5 * row["ci95_half_width"]


def test_lqr_gain_file_table_and_log(tmp_path, capsys):
    gain = tmp_path / "gain.json"
    gain.write_text(json.dumps({"states": ["body_velocity", "wheel_velocity"],
                                "gain": [-1500.0, 1500.0]}))
    log = tmp_path / "log.csv"
    assert main([*BASE, "--control", "lqr", "--control-gain", str(gain), "--load-range", "0",
                 "80", "--out", str(log)]) == 0
    text = capsys.readouterr().out
    assert "control: lqr" in text and "passive, mean R_e" in text
    frame = pd.read_csv(log)
    assert "current_A" in frame.columns and len(frame) == 20000
    sidecar = json.loads(log.with_suffix(".json").read_text())
    law = sidecar["provenance"]["control"]
    assert law["gain"] == {"body_velocity": -1500.0, "wheel_velocity": 1500.0}
    assert law["gain_source"] == {"file": str(gain)}
    # default nominal load: mid-range damping between 0 and 80 Ohm
    t = ro.get_transducer("ref-ballscrew")
    g = t.M ** 2 * t.k_e * t.k_t
    assert law["nominal_load_ohm"] == pytest.approx(
        g / (0.5 * (g / (t.R + 80.0) + g / t.R)) - t.R)


def test_lqr_default_gain_comes_from_the_h2_synthesis(capsys):
    out = run_json(capsys, [*BASE, "--control", "lqr", "--control-weights", "1", "2", "1", "1",
                            "--load-range", "0", "60", "--json"])
    source = out["control"]["gain_source"]
    assert source["synthesis"] == "regenopt.lmi.h2_state_feedback"
    assert source["weights"]["handling"] == 2.0 and source["parallel_damping_N_s_m"] == 150.0
    assert "comfort_filter_0" in out["control"]["gain"]


@pytest.mark.parametrize("extra, message", [
    (["--control", "skyhook"], "--control skyhook needs --load-range RMIN RMAX [Ohm]"),
    (["--load-range", "0", "60"], "--load-range needs --control"),
    (["--control", "skyhook", "--load-range", "60", "0"],
     "--load-range: RMAX must be >= RMIN [Ohm]; got 60 0"),
    (["--control", "skyhook", "--load-range", "0", "60", "--control-gain", "-3"],
     "--control-gain: must be > 0 [N s/m]; got '-3'"),
    (["--control", "lqr", "--load-range", "0", "60", "--control-gain", "nofile.json"],
     "--control-gain nofile.json: lqr takes a JSON file"),
    (["--control", "groundhook", "--load-range", "0", "60", "--control-weights", "1", "1",
      "1", "1"], "--control-weights is for --control lqr without --control-gain"),
    (["--control", "skyhook", "--load-range", "0", "-1"], "must be >= 0 [Ohm]; got '-1'"),
    (["--control", "skyhook", "--load-range", "0", "60", "--load-levels", "1"],
     "--load-levels"),
])
def test_bad_control_input_is_one_line_and_exit_2(capsys, extra, message):
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        code = main([*BASE, *extra])
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0]


def test_control_needs_a_transducer_on_a_quarter_car(capsys):
    for argv in (["simulate", "--road", "C", "--speed", "20", "--damping", "1000", "--control",
                  "skyhook", "--load-range", "0", "60"],
                 ["simulate", "--road", "C", "--speed", "20", "--vehicle", "zuo2013-half-car",
                  "--transducer", "ref-ballscrew", "--control", "skyhook", "--load-range", "0",
                  "60"]):
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and ("needs --transducer" in err or "quarter car" in err)
