"""docs/formats.md: every example loads with the library's own loader, and the page lists every
key the loaders accept (issue 14, item 7)."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from regenopt.cli import main
from regenopt.errors import ParameterError
from regenopt.measure import DISPLACEMENT_COLUMNS, read_corner_logs, read_log
from regenopt.optimize.problem import (_PROBLEM_KEYS, VARIABLE_UNITS, Constraint, Objective,
                                       Variable, load_problem)
from regenopt.params import Corner, HalfCar, QuarterCar, Transducer, load_transducer, load_vehicle
from regenopt.resistance import _CONDITION_KEYS, _MIX_KEYS, load_mix

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "formats.md"
EXAMPLES = ROOT / "docs" / "formats"


def _doc() -> str:
    return DOC.read_text(encoding="utf-8")


def _section(title: str) -> str:
    """The text of the ``## title`` section of docs/formats.md."""
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", _doc(), re.S | re.M)
    assert m, f"no section '## {title}' in docs/formats.md"
    return m.group(1)


def _listed(section: str, keys) -> list[str]:
    """The keys not written as `key` (a table cell or inline code) in ``section``."""
    return [k for k in keys if f"`{k}`" not in section]


def test_every_example_file_is_on_the_page_and_exists():
    linked = set(re.findall(r"\(formats/([\w.-]+)\)", _doc()))
    on_disk = {p.name for p in EXAMPLES.iterdir()}
    assert linked == on_disk


def test_vehicle_examples_load():
    q = load_vehicle(EXAMPLES / "vehicle-quarter-car.toml")
    assert isinstance(q, QuarterCar) and q.name == "midsize-quarter"
    assert (q.m1, q.m2, q.k1, q.k2, q.c1) == (40.0, 362.7, 182087.0, 20053.0, 0.0)
    h = load_vehicle(EXAMPLES / "vehicle-half-car.toml")
    assert isinstance(h, HalfCar) and h.wheelbase == pytest.approx(2.7)
    assert h.rear == Corner(m1=45.0, k1=182087.0, k2=22000.0)
    assert h.point_positions == {"driver": -0.2, "rear_passenger": -1.0}
    f = load_vehicle(EXAMPLES / "vehicle-full-car.toml")   # the preset written out
    from regenopt.params import VEHICLE_PRESETS

    assert f == VEHICLE_PRESETS["zuo2013-full-car"]


def test_vehicle_keys_documented():
    text = _section("Vehicle")
    from regenopt.params import FullCar

    keys = {"model"} | {f.name for cls in (QuarterCar, HalfCar, FullCar, Corner)
                        for f in dataclasses.fields(cls)}
    tables = {"front", "rear", "points", *FullCar.corner_names}
    keys -= tables  # documented as the tables [vehicle.front] ...
    assert _listed(text, sorted(keys)) == []
    for table in sorted(tables):
        assert f"`[vehicle.{table}]`" in text, table


def test_transducer_example_loads_and_keys_documented():
    t = load_transducer(EXAMPLES / "transducer.toml")
    assert t.M == pytest.approx(2 * np.pi / 0.010, rel=1e-15)  # from lead = 10 mm
    assert (t.R, t.R_e, t.L, t.J, t.c_p) == (0.5, 3.0, 2e-3, 3e-5, 150.0)
    keys = [f.name for f in dataclasses.fields(Transducer)] + ["lead"]
    assert _listed(_section("Transducer"), keys) == []


def test_problem_examples_load():
    p = load_problem(EXAMPLES / "problem.toml")
    assert p.variable_names == ("R_e", "lead") and p.hypervolume_reference == (2.0, 0.0)
    assert p.constraints[0].describe() == "3*stroke_rms_m <= 0.08"
    h = load_problem(EXAMPLES / "problem-half-car.toml")
    assert isinstance(h.vehicle, HalfCar) and h.variable_names == ("front.R_e", "rear.c")
    assert isinstance(h.suspension_of("front"), Transducer)
    assert h.suspension_of("rear").c == 1388.0
    assert h.objective_indices[-1] == "power_electrical_W"


def test_problem_keys_documented():
    text = _section("Design problem (`--problem`)")
    corner_tables = ("front", "rear", "front_left", "front_right", "rear_left", "rear_right")
    keys = [k for k in _PROBLEM_KEYS if k not in corner_tables]
    for cls in (Variable, Objective, Constraint):
        keys += [f.name for f in dataclasses.fields(cls)]
    assert _listed(text, keys) == []
    assert "`[problem.front]`, `[problem.rear]`" in text
    assert ("`[problem.front_left]`, `[problem.front_right]`, `[problem.rear_left]`, "
            "`[problem.rear_right]`") in text
    for name, unit in VARIABLE_UNITS.items():  # the variable table is VARIABLE_UNITS itself
        assert f"| `{name}` | {unit} |" in text, name


def test_reference_on_one_objective_is_one_line_exit_2(tmp_path, capsys):
    """The reference is a point: on some objectives only it is refused, naming the one
    without (docs/formats.md, [[objectives]])."""
    text = (EXAMPLES / "problem.toml").read_text()
    one = text.replace('reference = 0.0                    # [W]\n', '')
    assert one != text
    path = tmp_path / "one.toml"
    path.write_text(one)
    with pytest.raises(ParameterError, match="objective 'power_electrical_W' has no "
                                             "hypervolume 'reference'"):
        load_problem(path)
    assert main(["pareto", "--problem", str(path), "--points", "3", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "give 'reference' for every objective, or for none" in err
    assert not (tmp_path / "o").exists()
    # none at all: no hypervolume, the problem loads
    path.write_text(re.sub(r"reference = [\d.]+ .*\n", "", text))
    assert load_problem(path).hypervolume_reference is None


def test_mix_examples_load():
    m = load_mix(EXAMPLES / "mix-conditions.toml")
    assert [c.label for c in m.conditions][:2] == ["town", "motorway"]
    assert m.time_shares() == pytest.approx([0.5, 0.3, 0.2])
    assert m.conditions[0].speed == pytest.approx(40 / 3.6)
    assert m.conditions[2].road.cutoff == 0.5 and m.conditions[0].road.cutoff == 0.0
    g = load_mix(EXAMPLES / "mix-grid.toml")
    assert len(g.conditions) == 4 * 3 and g.share == "distance"
    assert g.conditions[0].weight == pytest.approx(0.2 * 0.3)
    study = load_mix(ROOT / "studies" / "load_resistance" / "mix-commute.toml")
    assert len(study.conditions) == 24


def test_mix_keys_documented():
    text = _section("Operating mix (`--mix`)")
    assert _listed(text, _MIX_KEYS) == [] and _listed(text, _CONDITION_KEYS) == []


def test_log_examples_load_with_measure_and_pandas():
    log = read_log(EXAMPLES / "log.csv")
    assert log.fs == pytest.approx(200.0) and log.column == "stroke_mm"
    assert log.displacement.size == 2100 and np.ptp(log.displacement) < 0.011  # mm -> m
    corners = read_corner_logs(EXAMPLES / "log-half-car.csv")
    assert set(corners) == {"front", "rear"} and corners["rear"].fs == pytest.approx(200.0)
    pd = pytest.importorskip("pandas")
    for name in ("log.csv", "log-half-car.csv"):
        frame = pd.read_csv(EXAMPLES / name)
        assert len(frame) == 2100 and frame.columns[0] == "time_s"
    text = _section("Displacement log (`regenopt measure`)")
    assert _listed(text, ["time_s", *DISPLACEMENT_COLUMNS]) == []


def test_measure_cli_reads_the_example_logs(capsys):
    assert main(["measure", str(EXAMPLES / "log.csv"), "--damping", "1388", "--json"]) == 0
    assert '"column": "stroke_mm"' in capsys.readouterr().out
    assert main(["measure", str(EXAMPLES / "log-half-car.csv"), "--damping",
                 "front=1388,rear=1500", "--json"]) == 0
    assert '"rear.stroke_m"' in capsys.readouterr().out
