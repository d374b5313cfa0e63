"""Smoke test of the active-bound study on a small grid (the real run: 36 x 24 grids)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

import regenopt as ro
from regenopt.studies import active_bound

from .figure_data import capture_figures, line_starting


def _xy(rows, x_key, y_key):
    """(x, y) of result rows sorted along x, as the figure draws a front."""
    pts = sorted((r[x_key], r[y_key]) for r in rows)
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


def test_active_bound_study_small(tmp_path, capsys, monkeypatch):
    figures = capture_figures(monkeypatch, active_bound)
    assert active_bound.main(["--out", str(tmp_path), "--grid", "6", "--points", "4",
                              "--front-points", "5"]) == 0
    data = json.loads((tmp_path / "active_bound.json").read_text())
    assert (tmp_path / "active_bound.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the figure shows the numbers of the result file: bound, both fronts, the nominal car
    ax, ax2, twin = figures["active_bound.png"].axes
    c, h = "comfort_weighted_rms_m_s2", "handling_rms"
    bound_rows = data["active_bound"]["points"]
    for prefix, rows in (("H2-optimal active bound", bound_rows),
                         ("passive front", data["passive_front"]),
                         ("regenerative front", data["regenerative_front"]),
                         ("active bound, RMS force", data["force_limited_bound"]["points"])):
        x, y = line_starting(ax, prefix)
        ex, ey = _xy(rows, c, h)
        np.testing.assert_allclose(x, ex, rtol=1e-12, err_msg=prefix)
        np.testing.assert_allclose(y, ey, rtol=1e-12, err_msg=prefix)
    x, y = line_starting(ax, "nominal passive car")
    assert (x[0], y[0]) == (data["nominal_passive"][c], data["nominal_passive"][h])
    # right: RMS actuator force along the bound, and the power it absorbs, which is the road's
    # input k1 q / 2 at every point (Karnopp; no passive damper in the bound's plant)
    x, force = line_starting(ax2, "RMS actuator force")
    np.testing.assert_allclose(force, _xy(bound_rows, c, "actuator_force_rms_N")[1], rtol=1e-12)
    _, absorbed = line_starting(twin, "mean power absorbed")
    k1 = ro.get_vehicle("zuo2013-midsize").k1
    np.testing.assert_allclose(absorbed, k1 * data["road_intensity_q"] / 2, rtol=1e-6)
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


def test_active_bound_study_half_car_small(tmp_path, capsys, monkeypatch):
    figures = capture_figures(monkeypatch, active_bound)
    assert active_bound.main(["--half-car", "--out", str(tmp_path), "--grid", "5",
                              "--points", "3"]) == 0
    data = json.loads((tmp_path / "active_bound_half_car.json").read_text())
    assert (tmp_path / "active_bound_half_car.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax = figures["active_bound_half_car.png"].axes[0]
    c, h = data["axes"]
    for prefix, rows in (("H2-optimal active bound", data["active_bound"]["points"]),
                         ("passive half car", data["passive_grid_front"])):
        x, y = line_starting(ax, prefix)
        ex, ey = _xy(rows, c, h)
        np.testing.assert_allclose(x, ex, rtol=1e-12, err_msg=prefix)
        np.testing.assert_allclose(y, ey, rtol=1e-12, err_msg=prefix)
    x, y = line_starting(ax, "nominal passive car")
    assert (x[0], y[0]) == (data["nominal_passive"][c], data["nominal_passive"][h])
    bound = data["active_bound"]["points"]
    assert len(bound) == 3 and all(p["accurate"] for p in bound)
    assert data["axes"] == ["driver.comfort_weighted_rms_m_s2", "handling_rms_worst"]
    assert data["active_bound"]["pade_error"]["max_rel_error"] < 1e-5
    passive = data["passive_grid_front"]
    assert passive and all({"c_front", "c_rear", "front.handling_rms"} <= set(r) for r in passive)
    out = capsys.readouterr().out
    assert f"passive grid front points dominated by a computed bound point: " \
           f"{len(passive)}/{len(passive)}" in out
