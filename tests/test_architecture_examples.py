"""The code of docs/architecture.md runs, and what it builds is right.

The blocks are executed from the page itself (so the doc cannot drift from the test), in order,
in one namespace. References: Karnopp's k1 q/2 (closed form, docs/theory.md §3); the transducer
with inductance, which is exactly a series spring-damper (second method, derived on the page);
the quarter car with m2 = m_body/2, which a heave-only body on two identical wheels in one
track equals by symmetry.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import regenopt as ro
from regenopt.errors import ParameterError
from regenopt.indices import REGISTRY

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"
ROAD = ro.Road.iso8608_class("C")
SPEED = 20.0


@pytest.fixture(scope="module")
def page():
    blocks = re.findall(r"^```python\n(.*?)^```", DOC.read_text(encoding="utf-8"),
                        flags=re.S | re.M)
    assert len(blocks) == 6
    namespace: dict = {}
    try:
        for block in blocks:
            exec(compile(block, str(DOC), "exec"), namespace)
        yield namespace
    finally:
        REGISTRY.pop("corner:stroke_3sigma_m", None)
        assert "corner:stroke_3sigma_m" not in REGISTRY   # nothing left registered


def test_example_element_obeys_karnopp(page):
    quarter = ro.get_vehicle("zuo2013-midsize")
    for k_s, c in ((60e3, 1388.0), (5e3, 400.0), (1e6, 3000.0)):
        perf = ro.evaluate(quarter, page["SeriesSpringDamper"](k_s=k_s, c=c), ROAD, SPEED)
        assert perf.power_mechanical_W == pytest.approx(quarter.k1 * ROAD.intensity(SPEED) / 2,
                                                        rel=1e-10)
    system = ro.build_model(quarter, page["relaxation"], ROAD, SPEED)
    assert "damper_stroke" in system.states


@pytest.mark.parametrize("vehicle", ["zuo2013-midsize", "zuo2013-half-car"])
def test_example_element_is_the_transducer_with_inductance(page, vehicle):
    car = ro.get_vehicle(vehicle)
    t = ro.Transducer(k_e=0.1, k_t=0.12, M=628.3, R=0.5, R_e=4.0, L=2e-3,
                      allow_unequal_constants=True)   # k_e != k_t on purpose
    k = t.M ** 2 * t.k_e * t.k_t
    series = page["SeriesSpringDamper"](k_s=k / t.L, c=k / (t.R + t.R_e))
    got = ro.evaluate(car, series, ROAD, SPEED)
    ref = ro.evaluate(car, t, ROAD, SPEED)
    pairs = ([(got.corners[c], ref.corners[c]) for c in ("front", "rear")]
             if vehicle == "zuo2013-half-car" else [(got, ref)])
    for g, r in pairs:
        for key in ("handling_rms", "stroke_rms_m", "suspension_velocity_rms_m_s",
                    "body_accel_rms_m_s2", "force_rms_N", "power_mechanical_W"):
            assert getattr(g, key) == pytest.approx(getattr(r, key), rel=1e-9), key
        assert g.power_electrical_W is None
    if vehicle == "zuo2013-half-car":
        for key in ("pitch_accel_rms_rad_s2", "comfort_weighted_rms_m_s2"):
            assert getattr(got, key) == pytest.approx(getattr(ref, key), rel=1e-9), key
    else:
        assert got.comfort_weighted_rms_m_s2 == pytest.approx(ref.comfort_weighted_rms_m_s2,
                                                              rel=1e-9)


def test_example_element_validates():
    # defined on the page; a bad value names the parameter
    ns: dict = {}
    block = re.findall(r"^```python\n(.*?)^```", DOC.read_text(encoding="utf-8"),
                       flags=re.S | re.M)[1]
    exec(compile(block, str(DOC), "exec"), ns)
    with pytest.raises(ParameterError, match=r"k_s \(series spring\) must be > 0 \[N/m\]"):
        ns["SeriesSpringDamper"](k_s=-1.0, c=1.0)


def test_example_index(page):
    system = page["system"]
    indices = ro.indices_from_covariance(system, ro.covariance(system))
    for corner in ("front", "rear"):
        assert indices[f"{corner}.stroke_3sigma_m"] == pytest.approx(
            3 * indices[f"{corner}.stroke_rms_m"], rel=1e-14)
    assert ro.index_spec("rear.stroke_3sigma_m").unit == "m"
    with pytest.raises(ParameterError, match="declared twice"):
        ro.indices.register(page["stroke_3sigma"])


def _quarter_car_reference():
    quarter = ro.QuarterCar(m1=40.0, m2=725.4 / 2, k1=182087.0, k2=20053.0)
    return ro.evaluate(quarter, ro.ViscousDamper(c=1388.0), ROAD, SPEED)


CORNER_KEYS = ("handling_rms", "stroke_rms_m", "body_accel_rms_m_s2",
               "suspension_velocity_rms_m_s", "power_mechanical_W", "force_rms_N")


@pytest.mark.parametrize("model", ["same_track", "two_tracks"])
def test_example_topology_at_dynamic_index_one_is_two_quarter_cars(page, model):
    system = page[model]
    got = ro.indices_from_covariance(system, ro.covariance(system))
    ref = _quarter_car_reference()
    for side in ("left", "right"):
        for key in CORNER_KEYS:
            assert got[f"{side}.{key}"] == pytest.approx(getattr(ref, key), rel=1e-10), key
    assert got["power_mechanical_W"] == pytest.approx(2 * ref.power_mechanical_W, rel=1e-12)
    assert "pitch_accel_rms_rad_s2" not in got   # no pitch output: the index does not apply
    if model == "same_track":
        assert got["comfort_weighted_rms_m_s2"] == pytest.approx(
            ref.comfort_weighted_rms_m_s2, rel=1e-10)


def test_example_topology_one_track_does_not_excite_roll(page):
    from regenopt.model import assemble

    values = dict(page["values"], I_roll=150.0)        # far from dynamic index 1
    system = assemble(page["roll"], values)
    got = ro.indices_from_covariance(system, ro.covariance(system))
    ref = _quarter_car_reference()
    for key in CORNER_KEYS:
        assert got[f"right.{key}"] == pytest.approx(getattr(ref, key), rel=1e-9), key
    # two independent tracks do excite roll: then the corners differ from the quarter car
    two = page["replace"](system, noise=page["two_tracks"].noise)
    got2 = ro.indices_from_covariance(two, ro.covariance(two))
    assert abs(got2["right.handling_rms"] / ref.handling_rms - 1) > 1e-3
