"""Smoke test of ``python -m studies.half_car`` (the half-car numbers of docs/theory.md and
docs/validation.md). The references: the preset's own arithmetic, the decoupling at dynamic
index 1 (two quarter cars), frequency-domain quadrature, the closed form of the vehicle's power."""

from __future__ import annotations

import re

import pytest

from studies.half_car import main


def _floats(pattern, text):
    return [float(x) for x in re.findall(pattern, text)]


def test_half_car_study_prints_the_documented_numbers(capsys):
    pytest.importorskip("casadi")
    assert main(["--quick"]) == 0
    out = capsys.readouterr().out
    # the preset (regenopt/params.py, docs/theory.md §6)
    assert "front share b/(a+b) = 55.6 %" in out
    assert "body share front 403.00 kg, rear 322.40 kg" in out
    assert "dynamic index I/(m a b) = 0.9190" in out
    assert "driver.comfort_weighted_rms_m_s2" in out and "pitch_accel_rms_rad_s2" in out
    # exact delay covariance: the three-solve form to rounding, quadrature to 1e-8
    assert all(d < 1e-12 for d in _floats(r"e\^\(A tau\)Y form ([0-9.e+-]+);", out))
    quad = _floats(r"vs quadrature ([0-9.e+-]+) ", out)
    assert quad and all(d < 1e-8 for d in quad)
    # dynamic index 1 equals two quarter cars
    dec = _floats(r"speeds 5, 20, 35 m/s: ([0-9.e+-]+)", out)
    assert len(dec) == 2 and all(d < 1e-9 for d in dec)
    # Karnopp: not for the coupled body (a few 1e-3), exact at index 1; closed form = Lyapunov
    rows = re.findall(r"^\s+([0-9.]+)\s+0\.\d{4}\s+[0-9.]+\s+[0-9.]+\s+([+-][0-9.e+-]+)\s+"
                      r"([0-9.e+-]+)\s+([+-][0-9.e+-]+)$", out, flags=re.M)
    assert len(rows) == 5
    for _, coupled, closed, index1 in rows:
        assert 1e-4 < abs(float(coupled)) < 1e-2
        assert float(closed) < 1e-10 and abs(float(index1)) < 1e-10
    assert "four-corner mechanical 494.34 W, electrical 371.69 W" in out
    # CasADi Padé exponential against scipy
    errs = _floats(r"expm rel. error ([0-9.e+-]+),", out)
    assert len(errs) == 6 and max(errs) < 1e-10
    assert _floats(r"builder, largest \|difference\| of A, B, C, D: ([0-9.e+-]+)", out)[0] < 1e-10
