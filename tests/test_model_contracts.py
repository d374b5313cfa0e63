"""Contracts of road.py, model.py, h2.py and weighting.py that a mutation run found unchecked.

Each test names the defect class it catches (a mutant of that class survived the fast test
subset of the mutation run of issue 16, item 15): a road constructor that drops its cutoff or
label, a result that loses the provenance it must record (convention, q, speed, weighting), the
structure builder ignoring a flag, a frequency response with the wrong delay sign or feed-through
sign, the feed-through check stopping at the first noise channel, filters built wrongly behind
their cache. References are closed forms, the ISO 8608 definition, or a second method.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

import regenopt as ro
import regenopt.weighting as weighting
from regenopt.model import ModelStructure

CAR = ro.get_vehicle("zuo2013-midsize")
HALF = ro.get_vehicle("zuo2013-half-car")
DAMPER = ro.ViscousDamper(c=1388.0)
TRANSDUCER = ro.TRANSDUCER_PRESETS["ref-ballscrew"].with_load(2.0)
ROAD_C = ro.Road.iso8608_class("C")
N0 = 0.1


# --------------------------------------------------------------------------- road

def test_road_constructors_keep_their_cutoff_and_label():
    for road in (ro.Road.iso8608(1e-4, cutoff=0.5, label="test road"),
                 ro.Road.zuo2013(64e-7, cutoff=0.5, label="test road")):
        assert (road.cutoff, road.label) == (0.5, "test road")
    assert ro.Road.iso8608_class("c", cutoff=0.25).cutoff == 0.25
    # default labels name the road (they go into every figure and result file)
    assert ro.Road.iso8608_class("c").label == "ISO 8608 class C"
    assert ro.Road.iso8608(1e-4).label == "ISO 8608 Gd(n0) = 0.0001 m^3"
    assert ro.Road.zuo2013(64e-7).label == "zuo2013 Gr = 6.4e-06"


def test_road_description_is_the_provenance_record():
    """The keys result files carry (docs/theory.md: every result records its convention)."""
    assert ro.Road.iso8608_class("C", cutoff=0.5).describe() == {
        "convention": "iso8608", "coefficient": 256e-6, "coefficient_name": "Gd_n0_m3",
        "cutoff_rad_s": 0.5, "label": "ISO 8608 class C"}
    assert ro.Road.zuo2013(64e-7).describe() == {
        "convention": "zuo2013", "coefficient": 64e-7, "coefficient_name": "Gr",
        "cutoff_rad_s": 0.0, "label": "zuo2013 Gr = 6.4e-06"}


def test_equivalent_gd_of_a_seed_road_is_its_iso_psd():
    """Road.Gd_n0 of a zuo2013 road: the ISO Gd(n0) of the same q, from seed Eq. 6 and the ISO
    intensity 2π² Gd(n0) n0² V: Gd = Gr/(π n0²) (not via Road.intensity)."""
    assert ro.Road.zuo2013(16e-7).Gd_n0 == pytest.approx(16e-7 / (math.pi * N0**2), rel=1e-14)


# --------------------------------------------------------------------------- provenance

def test_results_record_convention_q_speed_and_weighting():
    """DESIGN.md: every result records the convention and q it used. q here from the ISO 8608
    definition (one-sided velocity PSD 4π² Gd(n0) n0² V per Hz, two-sided q half of it)."""
    speed = 20.0
    q_iso = 4 * math.pi**2 * 256e-6 * N0**2 * speed / 2
    system = ro.build_model(CAR, DAMPER, ROAD_C, speed, weighting="zuo-nayfeh")
    md = system.metadata
    assert md["road"] == ROAD_C.describe() and md["road_convention"] == "iso8608"
    assert md["road_intensity_q"] == pytest.approx(q_iso, rel=1e-14)
    assert md["speed_m_s"] == speed and md["weighting"] == "zuo-nayfeh"
    assert (md["vehicle"], md["vehicle_model"]) == ("zuo2013-midsize", "quarter-car")
    assert float(system.q) == pytest.approx(q_iso, rel=1e-14)
    perf = ro.evaluate(CAR, DAMPER, ROAD_C, speed, weighting="zuo-nayfeh")
    assert (perf.road_convention, perf.speed_m_s, perf.weighting, perf.road_label) == (
        "iso8608", speed, "zuo-nayfeh", "ISO 8608 class C")
    assert perf.road_intensity_q == pytest.approx(q_iso, rel=1e-14)
    half = ro.evaluate(HALF, DAMPER, ro.Road.zuo2013(64e-7), speed)
    assert (half.road_convention, half.speed_m_s, half.weighting) == ("zuo2013", speed,
                                                                      "iso2631")
    assert half.road_intensity_q == pytest.approx(2 * math.pi * 64e-7 * speed, rel=1e-14)
    for corner in half.corners.values():          # seed Eq. 6, on every corner too
        assert corner.road_intensity_q == half.road_intensity_q
        assert corner.road_convention == "zuo2013"


# --------------------------------------------------------------------------- structure

def test_quarter_car_structure_from_flags_is_the_builders():
    """ModelStructure.quarter_car(flags) describes the same model build_model makes."""
    damped = dataclasses.replace(CAR, c1=50.0)
    cut = ro.Road.iso8608_class("C", cutoff=0.3)
    for flags, vehicle, suspension, road, w in (
            (dict(transducer=False), CAR, DAMPER, ROAD_C, "iso2631"),
            (dict(transducer=True, inductance=True, inerter=True), CAR, TRANSDUCER, ROAD_C,
             "iso2631"),
            (dict(transducer=False, tyre_damping=True, road_cutoff=True, weighting=None),
             damped, DAMPER, cut, None),
            (dict(transducer=True, weighting="zuo-nayfeh"), CAR,
             dataclasses.replace(TRANSDUCER, L=0.0, J=0.0), ROAD_C, "zuo-nayfeh")):
        expected = ro.build_model(vehicle, suspension, road, 20.0, weighting=w)
        structure = ModelStructure.quarter_car(**flags)
        assert structure == expected.structure, flags
    with_actuator = ModelStructure.quarter_car(transducer=False, actuator=True)
    kinds = [e.kind for e in with_actuator.corners[0].elements]
    assert kinds == ["viscous", "actuator"]


# --------------------------------------------------------------------------- frequency response

def _independent_response(system, output, columns, frequency_hz):
    """C (jωI - A)^-1 Σ B_j e^{-jω τ_j} + Σ D_j e^{-jω τ_j}, written here from the arrays."""
    A, B = np.asarray(system.A), np.asarray(system.B)
    C, D = np.asarray(system.C), np.asarray(system.D)
    k = system.outputs.index(output)
    out = []
    for f in frequency_hz:
        jw = 2j * np.pi * f
        b = sum(B[:, j] * np.exp(-jw * tau) for j, tau in columns)
        d = sum(D[k, j] * np.exp(-jw * tau) for j, tau in columns)
        out.append(C[k] @ np.linalg.solve(jw * np.eye(A.shape[0]) - A, b) + d)
    return np.array(out)


def test_half_car_frequency_response_delays_the_rear_by_the_wheelbase():
    speed = 20.0
    system = ro.build_model(HALF, DAMPER, ROAD_C, speed)
    tau = (HALF.a + HALF.b) / speed              # the rear wheel meets the front's road later
    front, rear = system.inputs.index("front.w"), system.inputs.index("rear.w")
    f = np.array([0.3, 1.1, 4.0, 11.0])
    for output in ("pitch_acceleration", "rear.stroke", "driver.body_acceleration"):
        got = system.frequency_response(output, f)
        ref = _independent_response(system, output, [(front, 0.0), (rear, tau)], f)
        np.testing.assert_allclose(got, ref, rtol=1e-10, err_msg=output)
        # one named input: that column alone, undelayed
        got = system.frequency_response(output, f, input="rear.w")
        np.testing.assert_allclose(got, _independent_response(system, output, [(rear, 0.0)], f),
                                   rtol=1e-10, err_msg=output)


def test_feedthrough_sign_of_the_frequency_response():
    """With tyre damping the wheel acceleration feeds the road velocity through (D ≠ 0). In
    relative coordinates z1 = x1 - x0, so per unit road velocity: H_v1 = jω H_z1 + 1 and the
    wheel acceleration is jω H_v1 (a derivative identity, independent of D)."""
    damped = dataclasses.replace(CAR, c1=150.0)
    system = ro.build_model(damped, DAMPER, ROAD_C, 20.0, weighting=None)
    f = np.array([0.5, 2.0, 9.0, 30.0])
    jw = 2j * np.pi * f
    h_z1 = system.frequency_response("tyre_deflection", f)
    np.testing.assert_allclose(system.frequency_response("wheel_acceleration", f),
                               jw * (jw * h_z1 + 1.0), rtol=1e-9)


def test_statespace_export_keeps_names_and_intensity():
    control = pytest.importorskip("control")
    damped = dataclasses.replace(CAR, c1=150.0)
    system = ro.build_model(damped, DAMPER, ROAD_C, 20.0, weighting=None)
    ss = system.to_statespace()
    assert isinstance(ss, control.StateSpace)
    assert list(ss.state_labels) == list(system.states)
    assert list(ss.input_labels) == list(system.inputs)
    assert list(ss.output_labels) == list(system.outputs)
    # unit-intensity input: B and D scaled by sqrt(q) (D ≠ 0 here: tyre damping)
    root_q = math.sqrt(float(system.q))
    np.testing.assert_allclose(ss.B, np.asarray(system.B) * root_q, rtol=1e-14)
    np.testing.assert_allclose(ss.D, np.asarray(system.D) * root_q, rtol=1e-14)
    assert np.any(ss.D != 0)


# --------------------------------------------------------------------------- H2 indices

def test_feedthrough_is_found_on_every_noise_channel():
    """Tyre damping with an inerter feeds white road velocity into the body acceleration of
    both axles (the rear through the second, delayed channel): infinite mean squares with a
    RuntimeWarning, while the handling (no feed-through) stays finite."""
    corner = dataclasses.replace(HALF.front, c1=100.0)
    damped = dataclasses.replace(HALF, front=corner, rear=corner)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        perf = ro.evaluate(damped, ro.TRANSDUCER_PRESETS["ref-ballscrew"].with_load(2.0),
                           ROAD_C, 20.0)
    names = " ".join(str(w.message) for w in caught if w.category is RuntimeWarning)
    for side in ("front", "rear"):
        assert math.isinf(perf.corners[side].body_accel_rms_m_s2), side
        assert math.isfinite(perf.corners[side].handling_rms), side
        assert f"'{side}.body_acceleration'" in names, side
    assert math.isinf(perf.points["driver"]["body_accel_rms_m_s2"])
    # a weighting filter is strictly proper: the weighted value stays finite
    assert math.isfinite(perf.points["driver"]["comfort_weighted_rms_m_s2"])


def test_half_car_point_indices_are_the_points_own():
    """A body point at x [m] ahead of the CG moves z - x θ (DESIGN.md §3, θ positive nose
    down); the preset's driver sits 0.2 m behind the CG (x = -0.2). Its RMS acceleration is the
    quadratic form of the heave and pitch acceleration rows on the covariance."""
    system = ro.build_model(HALF, DAMPER, ROAD_C, 20.0)
    X = ro.covariance(system)
    C = np.asarray(system.C)
    row = (C[system.outputs.index("body_acceleration")]
           - (-0.2) * C[system.outputs.index("pitch_acceleration")])
    perf = ro.evaluate(HALF, DAMPER, ROAD_C, 20.0)
    assert set(perf.points) == {"driver"}
    assert perf.points["driver"]["body_accel_rms_m_s2"] == pytest.approx(
        math.sqrt(row @ X @ row), rel=1e-9)
    assert perf.points["driver"]["body_accel_rms_m_s2"] != pytest.approx(
        perf.indices["heave_accel_rms_m_s2"], rel=1e-3)        # not the CG's


# --------------------------------------------------------------------------- weighting

@pytest.fixture
def fresh_filters(monkeypatch):
    """Build the filters anew (they are cached per process): the builders themselves run."""
    monkeypatch.setattr(weighting, "_CACHE", {})


def test_zuo_nayfeh_filter_is_seed_eq7(fresh_filters):
    """The realisation equals the seed's Eq. 7 polynomial ratio at every frequency."""
    filt = weighting.comfort_filter("zuo-nayfeh")
    assert filt.order == 3 and filt.name == "zuo-nayfeh"
    f = np.geomspace(0.05, 200.0, 25)
    s = 2j * np.pi * f
    eq7 = (80.03 * s**2 + 989.0 * s + 0.02108) / (s**3 + 78.92 * s**2 + 2412.0 * s + 5614.0)
    np.testing.assert_allclose(filt.frequency_response(f), eq7, rtol=1e-10)
    assert float(filt.D[0, 0]) == 0.0             # strictly proper


def test_iso2631_wk_filter_is_annex_a(fresh_filters):
    """ISO 2631-1:1997 Annex A, the product of its four factors written here directly:
    Hh = s²/(s² + ω1 s/Q1 + ω1²), Hl = ω2²/(s² + ω2 s/Q1 + ω2²),
    Ht = (1 + s/ω3)/(1 + s/(Q4 ω4) + s²/ω4²), Hs = (s² + ω5 s/Q5 + ω5²)/(s² + ω6 s/Q6 + ω6²)
    with the upward step's gain convention (ω5/ω6)² below f5, 1 above f6, which gives the
    standard's Table 3 (tests/test_weighting.py)."""
    filt = weighting.comfort_filter("iso2631")
    assert filt.order == 8 and filt.name == "iso2631"
    w = {k: 2 * np.pi * v for k, v in dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, f5=2.37,
                                           f6=3.35).items()}
    q1, q4, q5, q6 = 1 / math.sqrt(2), 0.63, 0.91, 0.91
    f = np.geomspace(0.05, 400.0, 31)
    s = 2j * np.pi * f
    hh = s**2 / (s**2 + w["f1"] * s / q1 + w["f1"] ** 2)
    hl = w["f2"] ** 2 / (s**2 + w["f2"] * s / q1 + w["f2"] ** 2)
    ht = (1 + s / w["f3"]) / (1 + s / (q4 * w["f4"]) + s**2 / w["f4"] ** 2)
    hs = (s**2 + w["f5"] * s / q5 + w["f5"] ** 2) / (s**2 + w["f6"] * s / q6 + w["f6"] ** 2)
    np.testing.assert_allclose(filt.frequency_response(f), hh * hl * ht * hs, rtol=1e-9)
    assert float(filt.D[0, 0]) == 0.0


def test_filters_are_read_only_and_checked(fresh_filters):
    filt = weighting.comfort_filter("iso2631")
    assert weighting.comfort_filter("iso2631") is filt        # cached: one object
    for a in (filt.A, filt.B, filt.C, filt.D):
        assert not a.flags.writeable
    with pytest.raises(ro.ParameterError, match=r"weighting must be one of iso2631, "
                                                r"zuo-nayfeh; got 'wk'"):
        weighting.comfort_filter("wk")
    with pytest.raises(ro.ParameterError, match=r"filter 'x': B must have shape \(2, 1\)"):
        weighting.StateSpaceFilter(A=np.eye(2), B=np.ones((3, 1)), C=np.ones((1, 2)),
                                   D=np.zeros((1, 1)), name="x")
    with pytest.raises(ro.ParameterError, match=r"filter 'x': A has non-finite entries"):
        weighting.StateSpaceFilter(A=[[math.nan]], B=[[1.0]], C=[[1.0]], D=[[0.0]], name="x")


def test_vehicle_performance_flat_and_dict_hold_every_nested_value():
    """The half car's flat names and its JSON record carry the same numbers as the nested
    corners and points (what evaluate --json and the batch CSVs print), with the condition once."""
    import json

    from regenopt.h2 import FrozenMapping

    perf = ro.evaluate(HALF, TRANSDUCER, ROAD_C, 20.0)
    flat = perf.flat()
    for corner, p in perf.corners.items():
        for key, value in p.indices().items():
            assert flat[f"{corner}.{key}"] == value, (corner, key)
    for point, values in perf.points.items():
        for key, value in values.items():
            assert flat[f"{point}.{key}"] == value, (point, key)
    for key, value in perf.indices.items():
        assert flat[key] == value and perf.as_dict()[key] == value
    record = json.loads(json.dumps(perf.as_dict()))
    assert record["road_convention"] == "iso8608" and record["speed_m_s"] == 20.0
    assert record["road_intensity_q"] == perf.road_intensity_q
    assert (record["weighting"], record["road_label"]) == ("iso2631", "ISO 8608 class C")
    assert record["points"] == {pt: dict(v) for pt, v in perf.points.items()}
    for corner, p in perf.corners.items():
        assert record["corners"][corner] == {k: v for k, v in p.indices().items()}
    # the nested mappings: read-only views equal to plain dicts, hashable, ordered as built
    m = FrozenMapping({"a": 1.0, "b": 2.0})
    assert m == {"a": 1.0, "b": 2.0} and m != {"a": 1.0} and m != [("a", 1.0)]
    assert list(m) == ["a", "b"] and len(m) == 2
    assert hash(m) == hash(FrozenMapping({"a": 1.0, "b": 2.0})) != hash(FrozenMapping({"a": 2.0}))
    assert "VehiclePerformance(ISO 8608 class C, 20 m/s, corners front/rear" in repr(perf)
