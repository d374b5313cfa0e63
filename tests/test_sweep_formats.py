"""docs/formats.md "Sweep": the example docs/formats/sweep.toml loads and runs, and the page
lists every key the sweep loader reads (regenopt/_sweep/_spec.py)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import regenopt as ro
from regenopt._sweep import _spec
from regenopt.uncertainty import DISTRIBUTION_KEYS

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs" / "formats" / "sweep.toml"


def _section() -> str:
    text = (ROOT / "docs" / "formats.md").read_text(encoding="utf-8")
    m = re.search(r"^## Sweep \(`regenopt sweep`\)\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert m, "no section '## Sweep (`regenopt sweep`)' in docs/formats.md"
    return m.group(1)


def test_every_key_of_the_loader_is_on_the_page():
    section = _section()
    keys = set(_spec._SWEEP_KEYS) - {"front", "rear"}
    keys |= set(_spec._AXIS_KEYS) | set(_spec._SAMPLE_KEYS) | set(_spec._SAMPLE_AXIS_KEYS)
    keys |= set(_spec._UNCERTAIN_OPTIONS) | set(_spec._LIMIT_KEYS) | set(_spec._OBJECTIVE_KEYS)
    keys |= {k for ks in DISTRIBUTION_KEYS.values() for k in ks}
    keys |= set(_spec._AXLE_KEYS)
    missing = sorted(k for k in keys if f"`{k}`" not in section)
    assert missing == []
    for table in ("[sweep.front]", "[sweep.rear]", "[sweep.axes.NAME]", "[sweep.sample]",
                  "[sweep.sample.axes.NAME]", "[sweep.uncertain]", "[[sweep.limits]]",
                  "[[sweep.objectives]]", "[sweep.uncertain.road]"):
        assert f"`{table}`" in section, table
    for distribution in DISTRIBUTION_KEYS:
        assert f'`"{distribution}"`' in section, distribution
    # the default chunk size the page states is the loader's
    assert f"| {_spec.DEFAULT_CHUNK} / (`samples` + 1" in section


def test_every_key_of_the_page_is_read_by_the_loader():
    # the first column of every table of the section: keys the loader must accept
    section = _section()
    cells = re.findall(r"^\| `([^`]+)`", section, re.M)
    known = (set(_spec._SWEEP_KEYS) | set(_spec._AXIS_KEYS) | set(_spec._SAMPLE_KEYS)
             | set(_spec._SAMPLE_AXIS_KEYS) | set(_spec._UNCERTAIN_OPTIONS)
             | set(_spec._LIMIT_KEYS) | set(_spec._OBJECTIVE_KEYS)
             | {k for ks in DISTRIBUTION_KEYS.values() for k in ks}
             | {"[sweep.front]"})
    assert cells and sorted(set(cells) - known) == []


def test_the_example_loads_and_runs():
    spec = ro.load_sweep(EXAMPLE)
    assert spec.name == "lead-load-screen"
    assert [a.name for a in spec.axes] == ["R_e", "lead"]
    assert spec.axes[0].values == pytest.approx([1.0, np.sqrt(40.0), 40.0], rel=1e-12)
    assert spec.axes[1].values == (0.005, 0.01, 0.02)
    assert (spec.sample.method, spec.sample.n, spec.sample.seed) == ("sobol", 4, 1)
    assert spec.sample.axes == (("k2", 15e3, 30e3, "linear"),)
    assert [(u.name, u.distribution) for u in spec.uncertain] == [
        ("m2", "normal"), ("k1", "uniform"), ("c_p", "scenarios")]
    car = ro.get_vehicle("zuo2013-midsize")
    m2, k1, c_p = spec.uncertain
    assert (m2.a, m2.b) == (car.m2, pytest.approx(0.05 * car.m2, rel=1e-15))
    assert (k1.a, k1.b) == (pytest.approx(0.9 * car.k1), pytest.approx(1.1 * car.k1))
    assert c_p.weights == (0.25, 0.5, 0.25)
    assert (spec.uncertain_samples, spec.quantile, spec.chunk_size) == (8, 0.9, 2000)
    assert [lim.describe() for lim in spec.limits] == ["3*stroke_rms_m_worst <= 0.08",
                                                       "1 <= power_electrical_W"]
    assert [(o.output.name, o.sense) for o in spec.objectives] == [
        ("comfort_weighted_rms_m_s2_q90", "min"), ("power_electrical_W_mean", "max")]
    assert [c[0] for c in spec.conditions] == [
        f"{r}, {v:g} m/s" for r in "BC" for v in (ro.mph(30), ro.mph(60))]
    ds = ro.sweep(spec, workers=0)
    assert dict(ds.sizes) == {"R_e": 3, "lead": 3, "design": 4, "road": 2, "speed": 2,
                              "sample": 8}
    assert {"comfort_weighted_rms_m_s2_q90", "power_electrical_W_mean", "feasible",
            "pareto"} <= set(ds.data_vars)
    # the robust mean is the mean over the draws of the single-design evaluation
    cell = ds.isel(R_e=1, lead=0, design=2, road=1, speed=0)
    tr = ro.get_transducer("ref-ballscrew")
    powers = []
    for a, b, c in zip(ds.uncertain_m2.values, ds.uncertain_k1.values,
                       ds.uncertain_c_p.values):
        v = ro.QuarterCar(m1=car.m1, m2=float(a), k1=float(b), k2=float(cell.k2))
        t = ro.Transducer.from_lead(lead=0.005, k_e=tr.k_e, k_t=tr.k_t, R=tr.R,
                                    R_e=float(cell.R_e), L=tr.L, J=tr.J, c_p=float(c),
                                    c_0=tr.c_0)
        powers.append(ro.evaluate(v, t, ro.Road.iso8608_class("C"), ro.mph(30))
                      .power_electrical_W)
    assert float(cell.power_electrical_W_mean) == pytest.approx(np.mean(powers), rel=1e-10)
