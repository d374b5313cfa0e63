"""``regenopt pareto``: JSON summary, front.csv/front.json columns, one-line errors."""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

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
def test_pareto_errors_are_one_line(argv, match, capsys, tmp_path):
    # its own --out: the default out/pareto of the current folder may hold an older result
    assert main(argv + ["--out", str(tmp_path / "front")]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_pareto_bad_points_is_a_parser_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["pareto", "--preset", "zuo2013-regen", "--points", "1"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "must be an integer >= 2; got '1'" in err and len(err.strip().splitlines()) == 1


HALF_PROBLEM = """[problem]
name = "half-two"
vehicle = "zuo2013-half-car"
transducer = "ref-ballscrew"
road_class = "C"
speed_mph = 60
[[variables]]
name = "front.R_e"
lower = 0.5
upper = 20.0
log = true
[[variables]]
name = "rear.R_e"
lower = 0.5
upper = 20.0
log = true
[[objectives]]
index = "driver.comfort_weighted_rms_m_s2"
[[objectives]]
index = "power_electrical_W"
sense = "max"
[[constraints]]
index = "rear.stroke_rms_m"
factor = 3.0
upper = 0.08
"""


def test_pareto_half_car_problem_file_writes_flat_columns(tmp_path, capsys):
    problem = tmp_path / "half.toml"
    problem.write_text(HALF_PROBLEM)
    out = tmp_path / "o"
    code = main(["pareto", "--problem", str(problem), "--method", "epsilon", "--points", "3",
                 "--out", str(out), "--quiet", "--json", "--no-figures"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["failed_points"] == 0
    text = (out / "front.csv").read_text()
    assert not text.startswith("#")  # a plain CSV: the header is the first line
    try:
        import pandas as pd
    except ImportError:
        rows = list(csv.DictReader(text.splitlines()))
        header = list(rows[0])
    else:
        frame = pd.read_csv(out / "front.csv")
        rows = frame.to_dict("records")
        header = list(frame.columns)
    assert header[:2] == ["front.R_e", "rear.R_e"]
    for key in ("driver.comfort_weighted_rms_m_s2", "power_electrical_W", "handling_rms_worst",
                "front.stroke_rms_m", "rear.power_electrical_W", "pitch_accel_rms_rad_s2"):
        assert key in header
    assert len(rows) == summary["points"]
    for r in rows:
        assert 3 * float(r["rear.stroke_rms_m"]) <= 0.08 + 1e-7
    data = json.loads((out / "front.json").read_text())
    assert data["units"]["front.R_e"] == "Ohm" and data["units"]["handling_rms_worst"] == "-"
    assert data["problem"]["vehicle"]["model"] == "half-car"


def test_pareto_half_car_bad_name_is_one_line(tmp_path, capsys):
    problem = tmp_path / "bad.toml"
    problem.write_text(HALF_PROBLEM.replace('name = "rear.R_e"', 'name = "back.R_e"'))
    assert main(["pareto", "--problem", str(problem), "--out", str(tmp_path / "front")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "design variable 'back.R_e'" in err and "allowed: front.R_e, rear.R_e" in err


def test_epsilon_levels_in_the_objectives_own_sense(tmp_path, capsys):
    """Issue 14, item 14: the ε of a maximised objective (power) is printed and recorded as
    the power it bounds from below (positive watts), not as the solver's -P <= -ε. The
    constraint is active on a front that trades comfort against power, so each point's power
    equals its ε level (IPOPT tolerance)."""
    out = tmp_path / "o"
    problem = Path(__file__).resolve().parents[1] / "docs" / "formats" / "problem.toml"
    assert main(["pareto", "--problem", str(problem), "--method", "epsilon",
                 "--points", "4", "--out", str(out), "--quiet", "--no-figures"]) == 0
    text = capsys.readouterr().out
    data = json.loads((out / "front.json").read_text())
    eps_points = [p for p in data["points"] if "epsilon" in p["parameters"]]
    assert len(eps_points) == 2
    for p in eps_points:
        (level,) = p["parameters"]["epsilon"]
        assert level > 0
        assert p["objectives"]["power_electrical_W"] == pytest.approx(level, rel=1e-4)
        (bound,) = p["parameters"]["epsilon_bounds"]
        assert bound == f"power_electrical_W >= {level:.6g} W"
        assert bound in text
    assert "epsilon constraints of the points: power_electrical_W >= " in text
    assert ">= -" not in text


# ---- issue 15 item 3: --workers, the figures drawn by forked processes -------------------

def _objectives(path):
    import numpy as np

    rows = _csv_rows(path)
    keys = ("comfort_weighted_rms_m_s2", "handling_rms", "power_electrical_W")
    return np.array([[float(r[k]) for k in keys] for r in rows])


def test_pareto_workers_2_gives_the_same_front(tmp_path, capsys):
    """--workers 2 (a forked process solves half of the continuation path): the same points
    as the default serial path, to IPOPT's tolerance (the second half starts from the far
    end, so the warm starts differ; not bit for bit)."""
    import numpy as np

    fronts = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        assert main(["pareto", "--preset", "zuo2013-regen", "--points", "8", "--workers",
                     workers, "--out", str(out), "--quiet", "--no-figures"]) == 0
        fronts.append(_objectives(out / "front.csv"))
    capsys.readouterr()
    serial, parallel = fronts
    assert serial.shape == parallel.shape and len(serial) >= 6
    order = lambda a: a[np.lexsort(a.T[::-1])]  # noqa: E731
    np.testing.assert_allclose(order(parallel), order(serial), rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("value", ["3", "0", "two"])
def test_pareto_bad_workers_is_one_line(value, capsys):
    with pytest.raises(SystemExit) as info:
        main(["pareto", "--preset", "zuo2013-regen", "--workers", value])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--workers" in err[0] and repr(value) in err[0]


def test_forked_figures_are_the_files_drawn_in_one_process(tmp_path, capsys, monkeypatch):
    """The figures and front.html drawn by two forked processes are byte for byte the files
    the command draws itself after the solve ($REGENOPT_FIGURE_WORKERS=0), and the summary
    lists them in the same order."""
    listed = {}
    for workers in ("0", "1", "2"):
        monkeypatch.setenv("REGENOPT_FIGURE_WORKERS", workers)
        out = tmp_path / f"f{workers}"
        assert main(["pareto", "--preset", "zuo2013-regen", "--points", "6", "--out",
                     str(out), "--quiet", "--json"]) == 0
        listed[workers] = [Path(f).name for f in json.loads(capsys.readouterr().out)["files"]]
    assert listed["0"] == listed["1"] == listed["2"]
    pngs = [n for n in listed["0"] if n.endswith(".png")]
    assert len(pngs) == 8 and listed["0"][:2] == ["front.csv", "front.json"]
    from regenopt.optimize.interactive import plotly_available

    html = ["front.html"] if plotly_available() else []
    assert listed["0"][2 + len(pngs):] == html
    for name in [*pngs, *html]:
        reference = (tmp_path / "f0" / name).read_bytes()
        assert (tmp_path / "f1" / name).read_bytes() == reference, name
        assert (tmp_path / "f2" / name).read_bytes() == reference, name


def test_figure_workers_variable_is_checked(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("REGENOPT_FIGURE_WORKERS", "4")
    assert main(["pareto", "--preset", "zuo2013-regen", "--points", "3", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "$REGENOPT_FIGURE_WORKERS must be 0" in err[0] and "'4'" in err[0]
    assert not (tmp_path / "o").exists()


def test_a_failing_figure_process_is_one_line_and_no_result(tmp_path, capsys, monkeypatch):
    """A figure that fails in a forked process: one line naming the error, exit 2, and no
    --out folder (the result set is written whole or not at all)."""
    import regenopt.optimize.plots as plots

    def broken(*args, **kwargs):
        raise ValueError("no room\nfor the colour bar")

    monkeypatch.setattr(plots, "save_front_figures", broken)   # the forked copies have it
    monkeypatch.setenv("REGENOPT_FIGURE_WORKERS", "2")
    out = tmp_path / "o"
    assert main(["pareto", "--preset", "zuo2013-regen", "--points", "4", "--out", str(out),
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["regenopt pareto: error: drawing the figures failed: ValueError: no room "
                   "for the colour bar"]
    time.sleep(1.0)   # no figure process left to write (nor to make a staging folder again)
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_while_the_figures_are_drawn(tmp_path, capsys, monkeypatch):
    """Ctrl-C in the command while its figure processes draw (here: while it writes
    front.json): exit 130, the processes ended, no --out folder."""
    import multiprocessing

    import regenopt.cli.pareto as command

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(command, "write_json", interrupted)
    monkeypatch.setenv("REGENOPT_FIGURE_WORKERS", "2")
    out = tmp_path / "o"
    assert main(["pareto", "--preset", "zuo2013-regen", "--points", "4", "--out", str(out),
                 "--quiet"]) == 130
    assert capsys.readouterr().err.strip().splitlines() == ["regenopt pareto: interrupted"]
    assert multiprocessing.active_children() == []
    time.sleep(1.0)   # the copy drawing the second group was killed with its process
    assert list(tmp_path.iterdir()) == []


def test_pareto_process_does_not_import_matplotlib(tmp_path):
    """With the figures drawn by forked processes, the command's own process never imports
    matplotlib (the processes import it while it solves); plotly's graph objects are never
    imported (front.html is written from a dict)."""
    import subprocess
    import sys

    code = ("import sys; from regenopt.cli import main; "
            f"code = main(['pareto', '--preset', 'zuo2013-regen', '--points', '4', '--out', "
            f"{str(tmp_path / 'o')!r}, '--quiet']); "
            "print([m for m in ('matplotlib', 'plotly.graph_objs._scatter') if m in sys.modules]); "
            "sys.exit(code)")
    env = {**__import__("os").environ, "REGENOPT_FIGURE_WORKERS": "2"}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip().splitlines()[-1] == "[]"
    assert len(list((tmp_path / "o").glob("*.png"))) == 8


def test_no_fork_draws_the_figures_in_the_command(monkeypatch):
    """Where the platform cannot fork, the figures are drawn in the command's own process
    whatever $REGENOPT_FIGURE_WORKERS says; with fork, the variable decides (default 2)."""
    from regenopt.cli import _figures

    monkeypatch.delenv("REGENOPT_FIGURE_WORKERS", raising=False)
    assert _figures.figure_workers() == (2 if _figures.AVAILABLE else 0)
    monkeypatch.setenv("REGENOPT_FIGURE_WORKERS", "1")
    assert _figures.figure_workers() == (1 if _figures.AVAILABLE else 0)
    monkeypatch.setattr(_figures, "AVAILABLE", False)
    assert _figures.figure_workers() == 0
