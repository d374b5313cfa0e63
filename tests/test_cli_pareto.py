"""``regenopt pareto``: JSON summary, front.csv/front.json columns, one-line errors."""

from __future__ import annotations

import csv
import json

import pytest

from regenopt.cli import main
from regenopt.h2 import INDEX_UNITS


def _csv_rows(path):
    lines = [l for l in path.read_text().splitlines() if not l.startswith("#")]
    return list(csv.DictReader(lines))


def test_pareto_json_summary_and_files(tmp_path, capsys):
    out = tmp_path / "front"
    code = main(["pareto", "--preset", "zuo2013-regen", "--method", "nbi", "--points", "8",
                 "--out", str(out), "--json", "--no-figures"])
    captured = capsys.readouterr()
    assert code == 0
    summary = json.loads(captured.out)
    for key in ("points", "hypervolume", "hypervolume_reference", "seconds",
                "model_evaluations", "failed_points"):
        assert key in summary
    assert summary["failed_points"] == 0 and summary["points"] >= 6
    assert summary["hypervolume_reference"] == [2.0, 0.5, 0.0]
    assert summary["hypervolume"] > 0 and summary["model_evaluations"] > 0
    assert "subproblems" in captured.err  # progress on stderr
    rows = _csv_rows(out / "front.csv")
    assert len(rows) == summary["points"]
    header = list(rows[0])
    assert header[:3] == ["R_e", "lead", "k2"]
    assert set(INDEX_UNITS) <= set(header) and "status" in header
    for r in rows:
        assert 0.005 - 1e-9 <= float(r["lead"]) <= 0.020 + 1e-9  # SI: metres
        assert 3 * float(r["stroke_rms_m"]) <= 0.08 + 1e-7
        assert r["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    data = json.loads((out / "front.json").read_text())
    assert data["problem"]["name"] == "zuo2013-regen"
    assert data["road_convention"] == "iso8608" and data["road_intensity_q"] > 0
    assert "d(power_electrical_W)/d(comfort_weighted_rms_m_s2)" in data["points"][3]["tradeoff"]
    assert data["hypervolume"] == pytest.approx(summary["hypervolume"])


def test_pareto_problem_file_and_figures(tmp_path, capsys):
    problem = tmp_path / "two.toml"
    problem.write_text(
        "[problem]\nname='two'\ntransducer='ref-ballscrew'\nroad_class='C'\nspeed_mph=60\n"
        "weighting='zuo-nayfeh'\n"
        "[[variables]]\nname='R_e'\nlower=0.5\nupper=20.0\nlog=true\n"
        "[[objectives]]\nindex='comfort_weighted_rms_m_s2'\n"
        "[[objectives]]\nindex='power_electrical_W'\nsense='max'\n")
    code = main(["pareto", "--problem", str(problem), "--method", "epsilon", "--points", "5",
                 "--out", str(tmp_path / "o"), "--quiet"])
    out = capsys.readouterr().out
    assert code == 0
    assert "problem 'two'" in out and "knee:" in out
    pngs = sorted(p.name for p in (tmp_path / "o").glob("*.png"))
    assert "front_comfort_weighted_rms_m_s2__power_electrical_W.png" in pngs
    assert "design_along_front.png" in pngs and "tradeoff_rates.png" in pngs


@pytest.mark.parametrize("argv, match", [
    (["pareto", "--preset", "nope"], "problem preset 'nope' is unknown"),
    (["pareto", "--problem", "missing.toml"], "--problem file 'missing.toml' does not exist"),
])
def test_pareto_errors_are_one_line(argv, match, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_pareto_bad_points_is_a_parser_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["pareto", "--preset", "zuo2013-regen", "--points", "1"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "must be an integer >= 2; got '1'" in err and len(err.strip().splitlines()) == 1
