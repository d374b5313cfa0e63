"""Every CSV that regenopt writes opens with plain ``pandas.read_csv`` (issue 14, item 6).

Each test reads a written file with ``pandas.read_csv(path)`` and no options, and checks the
columns and the number of rows against what the writer was given (its sidecar ``NAME.json``
states both, and the provenance that used to be ``#`` lines).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from regenopt.cli import main

pd = pytest.importorskip("pandas")


def _plain(path: Path, columns: list[str] | None = None, rows: int | None = None):
    """``pandas.read_csv(path)`` as is; the header is the first line, every row is data."""
    text = path.read_text()
    assert not text.startswith("#") and "\n#" not in text, path.name
    frame = pd.read_csv(path)
    assert not any(str(c).startswith("Unnamed") for c in frame.columns), list(frame.columns)
    if columns is not None:
        assert list(frame.columns) == columns
    if rows is not None:
        assert len(frame) == rows
    return frame


def _sidecar(path: Path, frame) -> dict:
    """The sidecar names the CSV, its columns and its row count, as pandas read them."""
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["file"] == path.name
    assert side["columns"] == list(frame.columns) and side["rows"] == len(frame)
    assert side["provenance"]["regenopt_version"]
    return side


def test_simulate_log_quarter_car(tmp_path, capsys):
    log = tmp_path / "log.csv"
    # 2 s at 100 Hz: 200 samples (white input: no road column)
    assert main(["simulate", "--road", "C", "--speed", "20", "--duration", "2", "--fs", "100",
                 "--input", "white", "--seed", "4", "--out", str(log)]) == 0
    assert "provenance to" in capsys.readouterr().out
    frame = _plain(log, ["time_s", "stroke_m", "suspension_velocity_m_s", "tyre_deflection_m",
                         "body_acceleration_m_s2"], 200)
    assert frame["time_s"].iloc[1] == pytest.approx(0.01)
    side = _sidecar(log, frame)
    assert side["provenance"]["seed"] == 4 and side["provenance"]["command"] == "simulate"
    # measure reads the new log and its sidecar
    from regenopt.measure import read_corner_logs, read_log

    m = read_log(log)
    assert m.fs == pytest.approx(100.0) and m.displacement.size == 200
    assert m.displacement == pytest.approx(frame["stroke_m"].to_numpy(), rel=1e-11)
    assert m.provenance == side["provenance"] and m.comments == ()
    assert read_corner_logs(log)[""].provenance == side["provenance"]


def test_simulate_log_half_car(tmp_path, capsys):
    log = tmp_path / "half.csv"
    assert main(["simulate", "--vehicle", "zuo2013-half-car", "--road", "C", "--speed", "20",
                 "--duration", "1", "--fs", "100", "--batches", "4", "--out", str(log),
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["log_provenance"] == str(tmp_path / "half.json")
    frame = _plain(log, rows=100)
    assert list(frame.columns[:5]) == ["time_s", "front.road_m", "rear.road_m",
                                       "front.stroke_m", "front.suspension_velocity_m_s"]
    assert "rear.stroke_m" in frame.columns and "pitch_acceleration_rad_s2" in frame.columns
    side = _sidecar(log, frame)
    assert side["provenance"]["input_delays_s"]["rear.w"] > 0
    from regenopt.measure import read_corner_logs

    logs = read_corner_logs(log)
    assert set(logs) == {"front", "rear"}
    assert logs["rear"].provenance["vehicle"] == side["provenance"]["vehicle"]


def test_simulate_stdout_is_plain_and_json_out_is_refused(tmp_path, capsys):
    assert main(["simulate", "--road", "C", "--speed", "20", "--duration", "1", "--fs", "50",
                 "--input", "white", "--batches", "4", "--out", "-"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0].startswith("time_s,stroke_m,") and len(lines) == 1 + 50
    assert "provenance: {" in captured.err
    assert main(["simulate", "--road", "C", "--speed", "20", "--out",
                 str(tmp_path / "log.json")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "must not end in .json" in err and "Traceback" not in err
    assert not any(tmp_path.iterdir())


def test_measure_still_reads_an_older_log_with_hash_lines(tmp_path):
    """A log as ``regenopt simulate`` wrote it before: the provenance as one ``#`` JSON line."""
    from regenopt.measure import read_log

    t = np.arange(400) / 200.0
    body = "\n".join(f"{ti:.12g},{0.003 * np.sin(2 * np.pi * 1.5 * ti):.12g}" for ti in t)
    old = tmp_path / "old.csv"
    old.write_text('# {"regenopt_version": "0.1.0", "command": "simulate", "seed": 7}\n'
                   "time_s,stroke_m\n" + body + "\n")
    m = read_log(old)
    assert m.fs == pytest.approx(200.0) and m.displacement.size == 400
    assert m.provenance == {"regenopt_version": "0.1.0", "command": "simulate", "seed": 7}
    # a foreign NAME.json beside a measured log is not taken for a provenance
    (tmp_path / "old.json").write_text('{"operator": "someone"}')
    assert read_log(old).provenance["seed"] == 7
    plain = tmp_path / "plain.csv"
    plain.write_text("time_s,stroke_m\n" + body + "\n")
    assert read_log(plain).provenance is None


def test_resistance_sweep_and_schedule(tmp_path, capsys):
    from regenopt.resistance import SWEEP_CURVES

    assert main(["resistance", "--transducer", "ref-ballscrew", "--road", "C", "--speed-mph",
                 "60", "--max-current-rms", "5", "--json", "--out", str(tmp_path)]) == 0
    result = json.loads(capsys.readouterr().out)
    sweep = _plain(tmp_path / "resistance_sweep.csv",
                   ["load_resistance_ohm", *SWEEP_CURVES, "feasible"], 121)  # default n = 121
    assert set(sweep["feasible"]) <= {0, 1}
    side = _sidecar(tmp_path / "resistance_sweep.csv", sweep)
    assert any("ref-ballscrew" in line for line in side["notes"])
    schedule = _plain(tmp_path / "resistance_schedule.csv", rows=1)  # one condition
    assert schedule["load_resistance_ohm"][0] == pytest.approx(result["load_resistance_ohm"],
                                                               rel=1e-12)
    _sidecar(tmp_path / "resistance_schedule.csv", schedule)


def test_resistance_mix_schedule_labels_with_commas(tmp_path, capsys):
    mix = tmp_path / "mix.toml"
    mix.write_text('[mix]\nroads = ["B", "D"]\nspeeds_mph = [40, 80]\n')
    assert main(["resistance", "--transducer", "ref-ballscrew", "--mix", str(mix),
                 "--max-stroke-3sigma", "0.08", "--n-grid", "9", "--out", str(tmp_path / "out")]
                ) == 0  # not tmp_path: it holds mix.toml, and --out is replaced as a whole
    capsys.readouterr()
    frame = _plain(tmp_path / "out" / "resistance_schedule.csv", rows=4)  # 2 roads x 2 speeds
    assert frame["condition"].tolist()[-1] == "ISO 8608 class D, 80 mph"


def test_resistance_half_car_grid(tmp_path, capsys):
    assert main(["resistance", "--vehicle", "zuo2013-half-car", "--transducer",
                 "ref-ballscrew", "--road", "C", "--speed-mph", "60", "--max-stroke-3sigma",
                 "0.045", "--n-grid", "5", "--json", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    grid = _plain(tmp_path / "resistance_grid.csv",
                  ["front_load_resistance_ohm", "rear_load_resistance_ohm",
                   "power_electrical_W", "feasible"], 25)  # 5 x 5
    _sidecar(tmp_path / "resistance_grid.csv", grid)


def test_pareto_front_csv(tmp_path, capsys):
    out = tmp_path / "front"
    assert main(["pareto", "--preset", "zuo2013-regen", "--method", "nbi", "--points", "4",
                 "--out", str(out), "--json", "--no-figures", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    data = json.loads((out / "front.json").read_text())
    variables = [v["name"] for v in data["problem"]["variables"]]
    frame = _plain(out / "front.csv", rows=summary["points"])
    assert list(frame.columns[:len(variables)]) == variables
    assert list(frame.columns[-3:]) == ["status", "iterations", "label"]
    assert set(frame.columns[len(variables):-3]) == set(data["units"]) - set(variables)


def test_zuo2013_speed_sweeps_and_sensitivity(tmp_path):
    """The writers ``regenopt reproduce zuo2013 --out`` calls, on a small grid."""
    import regenopt.studies.zuo2013 as z

    for convention in z.CONVENTIONS:
        sweep = z.speed_sweep(convention, z.speed_grid(3))
        path = z._sweep_csv(tmp_path / f"speed_sweep_{convention}.csv", sweep)
        keys = list(sweep.values["good"])
        frame = _plain(path, ["speed_m_s", "speed_mph"] + [f"{r}_{k}" for r in z.ROADS
                                                           for k in ["q_m2_s", *keys]], 3)
        assert frame["speed_mph"].iloc[-1] == pytest.approx(100.0)
        assert _sidecar(path, frame)["provenance"]["convention"] == convention
    ratios = np.linspace(0.5, 2.0, 4)
    sens = {p: z.sensitivity(p, ratios) for p in ("k1", "m2")}
    path = z._sensitivity_csv(tmp_path / "sensitivity.csv", sens)
    keys = list(sens["k1"].normalised)
    frame = _plain(path, ["parameter", "ratio"] + [f"{k}_normalised" for k in keys], 2 * 4)
    assert frame["parameter"].tolist() == ["k1"] * 4 + ["m2"] * 4
    _sidecar(path, frame)


def test_load_resistance_study_csvs(tmp_path):
    """The study writes its tables with the same writer: plain CSV and a sidecar each."""
    from regenopt.studies.load_resistance import main as study

    assert study(["--quick", "--out", str(tmp_path)]) == 0
    for name in ("inductance.csv", "schedule.csv", "sweep_worst.csv"):
        path = tmp_path / name
        frame = _plain(path)
        side = json.loads(path.with_suffix(".json").read_text())
        assert side["file"] == name and side["columns"] == list(frame.columns)
        assert side["rows"] == len(frame) > 0 and side["notes"]
