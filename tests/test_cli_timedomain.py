"""Tests of ``regenopt simulate`` and ``regenopt measure`` (in-process), and their round trip."""

from __future__ import annotations

import io
import json

import pytest
import scipy.stats

from regenopt.cli import main

ROAD = ["--zuo2013-gr", "64e-7", "--speed-mph", "60"]


def run_json(capsys, argv):
    capsys.readouterr()
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("input_kind", ["profile", "white"])
def test_simulate_then_measure_round_trip(tmp_path, capsys, input_kind):
    """Done-when of issue 6: the mean power measured from a simulated log (derivative,
    zero-phase band-pass, c v²) matches ``regenopt evaluate`` within its confidence interval.

    measure prints the 95 % batch-means interval (20 batches, Student t); the test uses the
    99 % interval of the same batches, t(0.995, 19)/t(0.975, 19) times wider, so that a fixed
    seed is not a 1-in-20 coin toss. (seed 4 with white input lies at 1.2 half-widths of 95 %.)"""
    log = tmp_path / "log.csv"
    sim = run_json(capsys, ["simulate", *ROAD, "--damping", "1388", "--duration", "300",
                            "--fs", "500", "--seed", "4", "--input", input_kind,
                            "--out", str(log), "--json"])
    assert sim["seed"] == 4 and sim["road_convention"] == "zuo2013"
    assert "input_delays_s" not in sim                   # quarter-car files as before
    ev = run_json(capsys, ["evaluate", *ROAD, "--damping", "1388", "--json"])
    me = run_json(capsys, ["measure", str(log), "--damping", "1388", "--json"])
    for key in ("displacement_rms_m", "velocity_rms_m_s", "power_mean_W"):
        assert key in me
    assert me["fs_Hz"] == pytest.approx(500.0)
    half99 = me["power_mean_ci95_W"] * scipy.stats.t.ppf(0.995, 19) / scipy.stats.t.ppf(0.975, 19)
    assert abs(me["power_mean_W"] - ev["power_mechanical_W"]) <= half99
    assert me["velocity_rms_m_s"] == pytest.approx(ev["suspension_velocity_rms_m_s"], rel=0.03)
    assert me["displacement_rms_m"] == pytest.approx(ev["stroke_rms_m"], rel=0.1)
    # the simulator's own time average of the power agrees with the measured one
    sim_power = sim["indices"]["power_mechanical_W"]["time_average"]
    assert me["power_mean_W"] == pytest.approx(sim_power, rel=0.01)


def test_simulate_table_and_pipe_through_stdin(capsys, monkeypatch):
    assert main(["simulate", "--road", "C", "--speed", "20", "--transducer", "ref-ballscrew",
                 "--load-resistance", "2", "--duration", "30", "--fs", "500", "--input",
                 "white", "--out", "-"]) == 0
    captured = capsys.readouterr()
    csv_text = captured.out
    # a plain CSV on stdout; the provenance is one line of the table on stderr
    assert csv_text.startswith("time_s,stroke_m,suspension_velocity_m_s")
    assert "current_A" in csv_text.splitlines()[0]
    prov = [line for line in captured.err.splitlines() if line.startswith("provenance: ")]
    assert len(prov) == 1 and json.loads(prov[0].split(": ", 1)[1])["seed"] == 1
    assert "power_electrical_W" in captured.err and "H2" in captured.err
    monkeypatch.setattr("sys.stdin", io.StringIO(csv_text))
    assert main(["measure", "-", "--damping", "1000"]) == 0
    out = capsys.readouterr().out
    assert "mean power" in out and "<stdin>" in out


def test_measure_figures_and_json_file(tmp_path, capsys):
    log = tmp_path / "log.csv"
    assert main(["simulate", *ROAD, "--duration", "20", "--fs", "200", "--out", str(log)]) == 0
    assert "power_mechanical_W" in capsys.readouterr().out
    out = tmp_path / "figs"
    assert main(["measure", str(log), "--damping", "1388", "--angle-deg", "30", "--out",
                 str(out)]) == 0
    printed = capsys.readouterr().out
    assert "not applied" in printed                   # fs = 200 Hz: high-pass only
    assert "no 1/cos correction" in printed           # stroke_m is vertical
    for name in ("displacement.png", "velocity.png", "power.png", "measure.json"):
        assert (out / name).stat().st_size > 0
    stored = json.loads((out / "measure.json").read_text())
    assert stored["column"] == "stroke_m" and "regenopt_version" in stored


def test_measure_warns_below_ten_times_the_wheel_hop(tmp_path, capsys):
    """Issue 14, item 1: a log at 100 Hz (< 150 Hz = 10 x a 15 Hz wheel hop) gets one warning
    line on stderr and a ``warnings`` list in the JSON, per-corner logs one for the whole log;
    a 200 Hz log none. The numbers on stdout are not touched by the warning."""
    quarter = tmp_path / "q100.csv"
    assert main(["simulate", *ROAD, "--duration", "20", "--fs", "100", "--out",
                 str(quarter)]) == 0
    capsys.readouterr()
    assert main(["measure", str(quarter), "--damping", "1388"]) == 0
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("regenopt measure: warning: fs = 100 Hz is below 150 Hz")
    assert "warning" not in captured.out and "mean power" in captured.out
    me = run_json(capsys, ["measure", str(quarter), "--damping", "1388", "--json"])
    assert len(me["warnings"]) == 1 and me["warnings"][0].startswith("fs = 100 Hz")
    assert me["derivative"].startswith("spectral")
    half = tmp_path / "h100.csv"
    assert main(["simulate", *HALF, "--duration", "20", "--fs", "100", "--out", str(half)]) == 0
    me = run_json(capsys, ["measure", str(half), "--damping", "1388", "--json"])
    assert set(me["corners"]) == {"front", "rear"} and len(me["warnings"]) == 1
    ok = tmp_path / "q200.csv"
    assert main(["simulate", *ROAD, "--duration", "20", "--fs", "200", "--out", str(ok)]) == 0
    capsys.readouterr()
    assert main(["measure", str(ok), "--damping", "1388", "--json"]) == 0
    captured = capsys.readouterr()
    assert "warnings" not in json.loads(captured.out) and captured.err == ""


@pytest.mark.parametrize("argv, message", [
    (["measure", "{tmp}/missing.csv", "--damping", "1"], "cannot read log"),
    (["measure", "{tmp}/bad.csv", "--damping", "1"], "line 3, column 'stroke_m'"),
])
def test_errors_are_one_line_exit_2(tmp_path, capsys, argv, message):
    (tmp_path / "bad.csv").write_text("time_s,stroke_m\n0,0\n0.001,x\n")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("argv, message", [
    (["simulate", *ROAD, "--duration", "-5"], "--duration"),
    (["simulate", *ROAD, "--batches", "1"], "--batches: must be an integer >= 2; got '1'"),
])
def test_parser_errors_are_one_line(capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


# --- the half car ---------------------------------------------------------------------------

HALF = ["--vehicle", "zuo2013-half-car", "--road", "C", "--speed", "20"]


def test_half_car_simulate_then_measure_round_trip(tmp_path, capsys):
    """``regenopt simulate --vehicle zuo2013-half-car`` writes per-corner columns that
    ``regenopt measure`` reads back, each corner with its damper; the measured mean powers
    agree with the exact delay covariance's (regenopt.h2.evaluate, flat names) within the 99 %
    interval of the same batches, per corner and in total."""
    import regenopt as ro

    log = tmp_path / "half.csv"
    sim = run_json(capsys, ["simulate", *HALF, "--damping", "1388", "--duration", "200",
                            "--fs", "500", "--seed", "3", "--out", str(log), "--json"])
    h2 = ro.evaluate(ro.get_vehicle("zuo2013-half-car"), ro.ViscousDamper(c=1388.0),
                     ro.Road.iso8608_class("C"), 20.0).flat()
    rows = sim["indices"]
    keys = ("front.handling_rms", "rear.handling_rms", "pitch_accel_rms_rad_s2",
            "power_mechanical_W", "driver.comfort_weighted_rms_m_s2")
    # the printed 95 % half-widths widened to a Bonferroni family level of 99 % over the keys
    family = scipy.stats.t.ppf(1 - 0.01 / len(keys) / 2, 19) / scipy.stats.t.ppf(0.975, 19)
    for key in keys:
        assert rows[key]["h2"] == pytest.approx(h2[key], rel=1e-12)
        assert abs(rows[key]["time_average"] - h2[key]) <= rows[key]["ci95_half_width"] * family
    assert rows["pitch_accel_rms_rad_s2"]["unit"] == "rad/s^2"
    header = [line for line in log.read_text().splitlines() if not line.startswith("#")][0]
    assert header.startswith("time_s,front.road_m,rear.road_m,front.stroke_m,")
    assert "rear.stroke_m" in header and "pitch_acceleration_rad_s2" in header
    me = run_json(capsys, ["measure", str(log), "--damping", "1388", "--json"])
    assert set(me["corners"]) == {"front", "rear"}
    widen = scipy.stats.t.ppf(0.995, 19) / scipy.stats.t.ppf(0.975, 19)
    for corner in ("front", "rear"):
        m = me["corners"][corner]
        assert m["column"] == f"{corner}.stroke_m"
        assert abs(m["power_mean_W"] - h2[f"{corner}.power_mechanical_W"]) <= (
            m["power_mean_ci95_W"] * widen)
        assert m["velocity_rms_m_s"] == pytest.approx(
            h2[f"{corner}.suspension_velocity_rms_m_s"], rel=0.03)
    assert abs(me["power_mean_W"] - h2["power_mechanical_W"]) <= me["power_mean_ci95_W"] * widen
    # each corner with its own damper: the power scales with c for the same velocity trace
    me2 = run_json(capsys, ["measure", str(log), "--damping", "front=1388,rear=694", "--json"])
    assert me2["corners"]["rear"]["power_mean_W"] == pytest.approx(
        0.5 * me["corners"]["rear"]["power_mean_W"], rel=1e-12)
    assert me2["corners"]["front"] == me["corners"]["front"]
    # one corner by name is the single-column pipeline
    one = run_json(capsys, ["measure", str(log), "--damping", "1388", "--column",
                            "rear.stroke_m", "--json"])
    assert one["power_mean_W"] == me["corners"]["rear"]["power_mean_W"]


def test_half_car_white_input_on_whole_steps(capsys):
    """tau = 2.7 m / 20 m/s = 0.135 s = 27 steps at 200 Hz: exact, and says so."""
    assert main(["simulate", *HALF, "--duration", "20", "--fs", "200", "--input",
                 "white"]) == 0
    out = capsys.readouterr().out
    assert "delayed by 0.135 s = 27 steps, exactly" in out
    assert "pitch_accel_rms_rad_s2" in out and "front.handling_rms" in out


def test_quarter_car_log_columns_unchanged(capsys):
    assert main(["simulate", *ROAD, "--duration", "2", "--fs", "100", "--out", "-"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ("time_s,road_m,stroke_m,suspension_velocity_m_s,tyre_deflection_m,"
                        "body_acceleration_m_s2")


@pytest.mark.parametrize("argv, message", [
    (["simulate", *HALF, "--input", "white", "--fs", "500", "--duration", "10"],
     "--input white --fs 500: white road input with the wheelbase delay needs whole steps: "
     "channel rear.w is delayed by 0.135 s, i.e. 67.5 steps at fs = 500 Hz; use fs = "
     "496.296 Hz or 503.704 Hz (N/delay), or a road profile input"),
    (["simulate", *HALF, "--duration", "0.1", "--fs", "200", "--batches", "2"],
     "not longer than the wheelbase 2.7 m"),
    (["measure", "{half}", "--damping", "front=1388"], "no value for corner 'rear'"),
    (["measure", "{half}", "--damping", "front=1,rear=1,middle=1"],
     "corner 'middle' is not in the log"),
    (["measure", "{quarter}", "--damping", "front=1,rear=1"],
     "needs a log with per-corner columns"),
    (["measure", "{half}", "--damping", "front"], "corner=value pairs"),
])
def test_half_car_errors_are_one_line_exit_2(tmp_path, capsys, argv, message):
    half = tmp_path / "half.csv"
    half.write_text("time_s,front.stroke_m,rear.stroke_m\n"
                    + "".join(f"{k / 100:g},0,0\n" for k in range(200)))
    quarter = tmp_path / "quarter.csv"
    quarter.write_text("time_s,stroke_m\n" + "".join(f"{k / 100:g},0\n" for k in range(200)))
    argv = [a.replace("{half}", str(half)).replace("{quarter}", str(quarter)) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:                       # argparse type errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_half_car_per_axle_dampers(capsys):
    """``--damping front=...,rear=...`` (the shared per-axle options): each corner its own
    damper in the model, the provenance and the H2 column."""
    import regenopt as ro

    sim = run_json(capsys, ["simulate", *HALF, "--damping", "front=1388,rear=1000",
                            "--duration", "20", "--fs", "200", "--json"])
    assert sim["suspension"]["rear"]["c"] == 1000.0 and sim["suspension"]["front"]["c"] == 1388.0
    assert sim["input_delays_s"] == {"front.w": 0.0, "rear.w": pytest.approx(0.135, rel=1e-12)}
    h2 = ro.evaluate(ro.get_vehicle("zuo2013-half-car"),
                     {"front": ro.ViscousDamper(c=1388.0), "rear": ro.ViscousDamper(c=1000.0)},
                     ro.Road.iso8608_class("C"), 20.0).flat()
    for key in ("rear.power_mechanical_W", "pitch_accel_rms_rad_s2"):
        assert sim["indices"][key]["h2"] == pytest.approx(h2[key], rel=1e-12)
    assert main(["simulate", *ROAD, "--damping", "front=1388,rear=1000", "--duration", "20"]) == 2
    err = capsys.readouterr().err
    assert "quarter car" in err and err.count("\n") == 1
