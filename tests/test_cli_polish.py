"""Issue 14, item 15: LICENSE, default output folders, help text, echoed road cutoff."""

from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

import pytest

from regenopt.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_license_file_matches_pyproject():
    text = (ROOT / "LICENSE").read_text()
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert pyproject["project"]["license"]["text"] == "BSD-3-Clause"
    assert text.startswith("BSD 3-Clause License")
    assert "Copyright (c) 2026, regenopt developers" in text
    assert "Neither the name of the copyright holder" in text   # clause 3


def test_active_bound_writes_to_the_ignored_out_folder():
    from regenopt.studies import active_bound

    parser = argparse.ArgumentParser()
    active_bound.add_arguments(parser)
    out = parser.parse_args([]).out
    assert Path(out).parts[0] == "out"
    assert "out/" in (ROOT / ".gitignore").read_text().splitlines()


def test_simulate_help_shows_a_plain_percent(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "with a 95 % batch" in text and "%%" not in text


def test_evaluate_echoes_the_road_cutoff(capsys):
    assert main(["evaluate", "--road", "C", "--speed-mph", "60", "--road-cutoff", "0.5"]) == 0
    text = capsys.readouterr().out
    assert "low-frequency cutoff omega0 = 0.5 rad/s" in text.splitlines()[1]
    assert main(["evaluate", "--road", "C", "--speed-mph", "60", "--road-cutoff", "0.5",
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["road_cutoff_rad_s"] == 0.5 == res["road"]["cutoff_rad_s"]
    assert main(["evaluate", "--vehicle", "zuo2013-half-car", "--road", "C", "--speed-mph",
                 "60", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["road_cutoff_rad_s"] == 0.0
