"""Issue 14, item 11: absurd but valid inputs get warnings, never silence.

One line each on stderr (``regenopt <cmd>: warning: ...``) and a ``warnings`` list in the JSON;
the rules live in :func:`regenopt.sanity.warnings_for`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from regenopt.cli import main
from regenopt.params import Transducer, ViscousDamper, get_transducer
from regenopt.road import ISO8608_CLASSES, Road
from regenopt.sanity import (DAMPING_MAX, GD_RANGE, LIFTOFF_PROBABILITY_MAX, SPEED_MAX,
                             STROKE_RMS_MAX, warnings_for)

ROOT = Path(__file__).resolve().parents[1]


def _run(*argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "regenopt", *argv], capture_output=True,
                          text=True, env=env, timeout=120)


def test_gd_meant_in_micro_warns_in_a_subprocess():
    """``--gd 256`` (meant as 256e-6 m^3): the Gd(n0) rule names the likely slip, and the
    stroke is 1000 x that of class C (RMS scales with sqrt(q), q with Gd: sqrt(1e6)), far
    above 0.1 m, so the stroke rule fires too; exit 0, the JSON is still one object."""
    bad = _run("evaluate", "--gd", "256", "--speed-mph", "60", "--json")
    good = _run("evaluate", "--gd", "256e-6", "--speed-mph", "60", "--json")
    assert bad.returncode == 0 and good.returncode == 0
    res, ref = json.loads(bad.stdout), json.loads(good.stdout)
    assert res["stroke_rms_m"] == pytest.approx(1000 * ref["stroke_rms_m"], rel=1e-9)
    lines = bad.stderr.splitlines()
    assert lines and all(line.startswith("regenopt evaluate: warning: ") for line in lines)
    assert [line.removeprefix("regenopt evaluate: warning: ") for line in lines] == \
        res["warnings"]
    assert any("Gd(n0) = 256 m^3" in w and "256e-6" in w for w in res["warnings"])
    assert any(w.startswith("RMS suspension stroke") for w in res["warnings"])
    # the plausible input: no warnings at all
    assert good.stderr == "" and "warnings" not in ref


def test_text_output_warns_on_stderr_only():
    done = _run("evaluate", "--road", "C", "--speed", "80", "--damping", "2e5")
    assert done.returncode == 0
    assert "warning" not in done.stdout and "mean power absorbed" in done.stdout
    lines = done.stderr.splitlines()
    assert any("speed 80 m/s" in line for line in lines)
    assert any("damper c = 2e+05 N s/m" in line for line in lines)
    assert all(line.startswith("regenopt evaluate: warning: ") for line in lines)


def test_half_car_names_the_corner(capsys):
    assert main(["evaluate", "--vehicle", "zuo2013-half-car", "--road", "H", "--speed", "30",
                 "--json"]) == 0
    captured = capsys.readouterr()
    res = json.loads(captured.out)
    strokes = [w for w in res["warnings"] if w.startswith("RMS suspension stroke")]
    # one per corner whose stroke is above the limit, named by its corner
    expected = [c for c in ("front", "rear") if res["corners"][c]["stroke_rms_m"] > 0.1]
    assert expected and len(strokes) == len(expected)
    assert all(f"({c})" in w for c, w in zip(expected, strokes))


@pytest.mark.parametrize("argv, command", [
    (["resistance", "--transducer", "ref-ballscrew", "--gd", "256", "--speed-mph", "60",
      "--json"], "resistance"),
    (["simulate", "--road", "C", "--speed", "80", "--duration", "2", "--json"], "simulate"),
])
def test_other_commands_warn_the_same_way(capsys, argv, command):
    assert main(argv) in (0, 1)
    captured = capsys.readouterr()
    res = json.loads(captured.out)
    lines = [line for line in captured.err.splitlines() if "warning" in line]
    assert lines and all(line.startswith(f"regenopt {command}: warning: ") for line in lines)
    assert res["warnings"] and all(any(w in line for line in lines) for w in res["warnings"])


def test_thresholds_are_strict():
    """Each rule fires just above its limit and not at it."""
    assert warnings_for({"stroke_rms_m": STROKE_RMS_MAX}) == []
    assert len(warnings_for({"stroke_rms_m": STROKE_RMS_MAX * 1.001})) == 1
    assert warnings_for({"liftoff_probability": LIFTOFF_PROBABILITY_MAX}) == []
    (line,) = warnings_for({"rear.liftoff_probability": 0.02})
    assert "2 %" in line and "(rear)" in line
    assert warnings_for(speed=SPEED_MAX) == [] and len(warnings_for(speed=70.1)) == 1
    assert warnings_for(suspension=ViscousDamper(c=DAMPING_MAX)) == []
    assert len(warnings_for(suspension={"front": ViscousDamper(c=1e3),
                                        "rear": ViscousDamper(c=2e5)})) == 1
    assert len(warnings_for(suspension=2e5)) == 1
    transducer = get_transducer("ref-ballscrew")
    assert isinstance(transducer, Transducer) and warnings_for(suspension=transducer) == []


def test_gd_range_is_the_iso_classes():
    """A-H geometric means (16e-6 ... 262144e-6 m^3, ISO 8608): every class is silent; just
    outside either end warns; the Zuo convention is converted to Gd(n0) first."""
    assert GD_RANGE == (16e-6, 262144e-6)
    for letter in ISO8608_CLASSES:
        assert warnings_for(road=Road.iso8608_class(letter)) == []
    assert len(warnings_for(road=Road.iso8608(15e-6))) == 1
    assert len(warnings_for(road=Road.iso8608(263000e-6))) == 1
    assert warnings_for(road=Road.zuo2013(64e-7)) == []   # Gd = 64e-7 / (pi 0.01) = 2.0e-4


def test_pareto_warns_per_front():
    """The problem's condition and the front's worst point (any point above a limit)."""
    import dataclasses
    from types import SimpleNamespace

    from regenopt.cli.pareto import _sanity
    from regenopt.optimize import get_problem

    problem = get_problem(str(ROOT / "docs" / "formats" / "problem.toml"))
    assert _sanity(problem, SimpleNamespace(points=[])) == []
    fast = dataclasses.replace(problem, speed=80.0)
    points = [SimpleNamespace(indices={"stroke_rms_m": s, "liftoff_probability": 0.001})
              for s in (0.02, 0.15, 0.12)]
    lines = _sanity(fast, SimpleNamespace(points=points))
    assert lines == ["speed 80 m/s (288 km/h) is above 70 m/s",
                     "at the front's worst point: RMS suspension stroke 0.15 m is above 0.1 m "
                     "(check the road roughness and the suspension)"]
