"""Smoke test of ``python -m studies.half_car`` (the half-car numbers of docs/theory.md and
docs/validation.md). The references: the preset's own arithmetic, the decoupling at dynamic
index 1 (two quarter cars), frequency-domain quadrature, the closed form of the vehicle's power;
and the docs' tables, whose numbers must be the ones the study prints."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from studies.half_car import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def output():
    pytest.importorskip("casadi")
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main([]) == 0
    return buffer.getvalue()


def _floats(pattern, text):
    return [float(x) for x in re.findall(pattern, text)]


@pytest.mark.slow
def test_half_car_study_prints_the_documented_numbers(output):
    out = output
    # the preset (regenopt/params.py, docs/theory.md §6)
    assert "front share b/(a+b) = 55.6 %" in out
    assert "body share front 403.00 kg, rear 322.40 kg" in out
    assert "dynamic index I/(m a b) = 0.9190" in out
    assert "driver.comfort_weighted_rms_m_s2" in out and "pitch_accel_rms_rad_s2" in out
    # exact delay covariance: the three-solve form to rounding, quadrature to 1e-8, 3 speeds
    form = _floats(r"e\^\(A tau\)Y form ([0-9.e+-]+);", out)
    assert len(form) == 3 and all(d < 1e-12 for d in form)
    quad = _floats(r"vs quadrature ([0-9.e+-]+) ", out)
    assert len(quad) == 3 and all(d < 1e-8 for d in quad)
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


NUMBER = re.compile(r"^[+\-−]?\d+(\.\d+)?(e[+\-−]?\d+)?$")


def _table_numbers(text):
    """Every table cell of ``text`` that is a plain number (as written)."""
    cells = []
    for line in text.splitlines():
        if line.startswith("|") and not set(line) <= set("|- "):
            cells += [c.strip().replace("−", "-") for c in line.strip("|").split("|")]
    return [c for c in cells if NUMBER.match(c)]


@pytest.mark.slow
def test_docs_half_car_tables_are_the_study_output(output):
    """The numbers of the half-car tables of docs/theory.md (§7-§9) are printed by the study
    (rounding-level values below 1e-9, platform dependent, only by the thresholds above)."""
    theory = (ROOT / "docs" / "theory.md").read_text(encoding="utf-8")
    half = theory[theory.index("## 7. The wheelbase delay"):theory.index("## 10.")]
    numbers = _table_numbers(half)
    assert len(numbers) > 60
    flat = output.replace("−", "-")
    missing = [n for n in numbers if abs(float(n)) >= 1e-9 and n.lstrip("+") not in flat
               and n not in flat]
    # speeds and mph values of the first column are inputs, not results
    missing = [n for n in missing if n not in {"8", "20", "35", "5", "10", "40", "60", "80"}]
    assert not missing, missing
