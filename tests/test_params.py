"""Parameter objects: validation messages, presets, TOML loading."""

from __future__ import annotations

import dataclasses
import math

import pytest

from regenopt.errors import ParameterError
from regenopt.params import (
    TRANSDUCER_PRESETS,
    QuarterCar,
    Transducer,
    ViscousDamper,
    get_transducer,
    get_vehicle,
    load_transducer,
    load_vehicle,
)


@pytest.mark.parametrize(
    "field, value, pattern",
    [
        ("m1", -1.0, r"m1 \(wheel \(unsprung\) mass\) must be > 0 \[kg\]; got -1.0"),
        ("m2", 0.0, r"m2 .* must be > 0 \[kg\]; got 0.0"),
        ("k1", -1.2e5, r"k1 \(tyre stiffness\) must be > 0 \[N/m\]; got -120000.0"),
        ("k2", float("nan"), r"k2 .* must be finite \[N/m\]; got nan"),
        ("c1", -3.0, r"c1 \(tyre damping\) must be >= 0 \[N s/m\]; got -3.0"),
        ("k2", "stiff", r"k2 .* must be a number \[N/m\]; got 'stiff'"),
    ],
)
def test_quarter_car_validation_names_field_rule_and_value(field, value, pattern):
    kwargs = dict(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0)
    kwargs[field] = value
    with pytest.raises(ParameterError, match=pattern):
        QuarterCar(**kwargs)


def test_replace_validates_again():
    car = QuarterCar(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0)
    with pytest.raises(ParameterError, match=r"k2 .* got -5.0"):
        dataclasses.replace(car, k2=-5.0)


def test_damper_and_transducer_validation():
    with pytest.raises(ParameterError, match=r"c \(damping coefficient\) must be >= 0 .* got -1.0"):
        ViscousDamper(c=-1.0)
    with pytest.raises(ParameterError, match=r"R_e \(external load resistance\) must be >= 0"):
        Transducer(k_e=0.1, k_t=0.1, M=600.0, R=0.5, R_e=-2.0)
    with pytest.raises(ParameterError, match=r"lead \(ball-screw lead\) must be > 0 \[m\]; got 0.0"):
        Transducer.from_lead(lead=0.0, k_e=0.1, k_t=0.1, R=0.5)


def test_transducer_derived_quantities():
    # inertance J M^2 and c_eq = M^2 k_e k_t / (R + R_e), by hand
    t = Transducer.from_lead(lead=0.01, k_e=0.1, k_t=0.12, R=0.5, R_e=1.5, J=3e-5,
                             allow_unequal_constants=True)   # k_e != k_t on purpose
    M = 2 * math.pi / 0.01
    assert t.M == pytest.approx(M, rel=1e-15)
    assert t.lead == pytest.approx(0.01, rel=1e-15)
    assert t.inertance == pytest.approx(3e-5 * M**2, rel=1e-15)
    assert t.equivalent_damping == pytest.approx(M**2 * 0.1 * 0.12 / 2.0, rel=1e-15)


def test_unset_load_resistance_is_a_clear_error():
    with pytest.raises(ParameterError, match=r"R_e \(external load resistance\) is not set"):
        _ = TRANSDUCER_PRESETS["ref-ballscrew"].equivalent_damping


def test_presets_match_their_sources():
    car = get_vehicle("zuo2013-midsize")  # seed §3
    assert (car.m1, car.m2, car.k1, car.k2) == (40.0, 362.7, 182087.0, 20053.0)
    t = get_transducer("ref-ballscrew")  # issue #4 reference problem
    assert (t.k_e, t.k_t, t.R, t.L, t.J, t.c_p, t.c_0) == (0.1, 0.1, 0.5, 2e-3, 3e-5, 150.0, 0.0)
    assert t.lead == pytest.approx(0.010, rel=1e-12)
    with pytest.raises(ParameterError, match=r"vehicle preset 'nope' is unknown; allowed: zuo2013-full-car, zuo2013-half-car, zuo2013-midsize"):
        get_vehicle("nope")


def test_load_vehicle_and_transducer_from_toml(tmp_path):
    v = tmp_path / "car.toml"
    v.write_text("[vehicle]\nm1 = 35.0\nm2 = 300.0\nk1 = 190e3\nk2 = 18e3\nc1 = 50.0\n")
    car = load_vehicle(v)
    assert (car.m1, car.m2, car.k1, car.k2, car.c1, car.name) == (35.0, 300.0, 190e3, 18e3, 50.0, "car")
    t = tmp_path / "em.toml"
    t.write_text("[transducer]\nk_e = 0.1\nk_t = 0.1\nlead = 0.02\nR = 0.4\nL = 0.0\nJ = 1e-5\n"
                 "c_p = 100\nc_0 = 200\n")
    em = load_transducer(t)
    assert em.M == pytest.approx(2 * math.pi / 0.02)
    assert (em.R, em.J, em.c_p, em.c_0, em.R_e) == (0.4, 1e-5, 100.0, 200.0, None)


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("[vehicle]\nm1 = 35.0\nm2 = 300.0\nk1 = 190e3\nk2 = 18e3\nk3 = 1\n",
         r"unknown key 'k3' in \[vehicle\]; allowed: m1, m2, k1, k2, c1, name"),
        ("[vehicle]\nm1 = 35.0\nm2 = 300.0\nk1 = 190e3\n", r"missing key 'k2'"),
        ("[vehicle]\nm1 = -35.0\nm2 = 300.0\nk1 = 190e3\nk2 = 1\n", r"m1 .* must be > 0 \[kg\]; got -35.0"),
        ("[vehicle]\nm1 = 'heavy'\nm2 = 300.0\nk1 = 190e3\nk2 = 1\n", r"m1 .* must be a number \[kg\]; got 'heavy'"),
        ("[vehicle\nm1 = 1\n", r"is not valid TOML"),
        ("[car]\nm1 = 1\n", r"has no \[vehicle\] table"),
    ],
)
def test_bad_vehicle_files(tmp_path, text, pattern):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=pattern):
        load_vehicle(path)


def test_bad_transducer_files(tmp_path):
    path = tmp_path / "t.toml"
    path.write_text("[transducer]\nk_e = 0.1\nk_t = 0.1\nR = 0.5\nM = 600\nlead = 0.01\n")
    with pytest.raises(ParameterError, match=r"give exactly one of 'M' \[rad/m\] or 'lead' \[m\]"):
        load_transducer(path)
    path.write_text("[transducer]\nk_e = 0.1\nk_t = 0.1\nR = 0.5\nM = 600\nc_P = 1\n")
    with pytest.raises(ParameterError, match=r"unknown key 'c_P'"):
        load_transducer(path)
    with pytest.raises(ParameterError, match=r"does not exist"):
        load_transducer(tmp_path / "missing.toml")
