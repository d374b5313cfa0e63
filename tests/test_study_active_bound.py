"""Smoke test of the active-bound study on a small grid (the real run: 36 x 24 grids)."""

from __future__ import annotations

import json
import subprocess
import sys

from regenopt.studies import active_bound


def test_active_bound_study_small(tmp_path, capsys):
    assert active_bound.main(["--out", str(tmp_path), "--grid", "6", "--points", "4",
                              "--front-points", "5"]) == 0
    data = json.loads((tmp_path / "active_bound.json").read_text())
    assert (tmp_path / "active_bound.png").stat().st_size > 10_000
    bound = data["active_bound"]["points"]
    assert len(bound) == 4 and all(p["accurate"] for p in bound)
    assert data["passive_front"] and data["regenerative_front"]
    assert data["passive_grid_front"] and data["passive_failed"] == []
    limited = data["force_limited_bound"]
    assert limited["force_rms_max_N"] == data["nominal_passive"]["force_rms_N"]
    assert all(p["actuator_force_rms_N"] <= limited["force_rms_max_N"] * (1 + 1e-6)
               for p in limited["points"])
    assert data["road"]["label"] == "ISO 8608 class C"
    assert "road power input k1 q / 2 = 123.40 W" in capsys.readouterr().out


def test_thin_entry_point_help():
    proc = subprocess.run([sys.executable, "-m", "studies.active_bound", "--help"],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and "--points" in proc.stdout


def test_ill_posed_bound_is_one_line_error(tmp_path, capsys):
    assert active_bound.main(["--out", str(tmp_path), "--grid", "2", "--points", "2",
                              "--force-weight", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("active_bound: error: singular H2 problem")
    assert not (tmp_path / "active_bound.json").exists()


def test_active_bound_study_half_car_small(tmp_path, capsys):
    assert active_bound.main(["--half-car", "--out", str(tmp_path), "--grid", "5",
                              "--points", "3"]) == 0
    data = json.loads((tmp_path / "active_bound_half_car.json").read_text())
    assert (tmp_path / "active_bound_half_car.png").stat().st_size > 10_000
    bound = data["active_bound"]["points"]
    assert len(bound) == 3 and all(p["accurate"] for p in bound)
    assert data["axes"] == ["driver.comfort_weighted_rms_m_s2", "handling_rms_worst"]
    assert data["active_bound"]["pade_error"]["max_rel_error"] < 1e-5
    passive = data["passive_grid_front"]
    assert passive and all({"c_front", "c_rear", "front.handling_rms"} <= set(r) for r in passive)
    out = capsys.readouterr().out
    assert f"passive grid front points dominated by a computed bound point: " \
           f"{len(passive)}/{len(passive)}" in out
