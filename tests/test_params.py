"""Parameter objects: validation messages, presets, TOML loading."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest

from regenopt.errors import ParameterError
from regenopt.params import (
    DAMPER_PRESETS,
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


SOURCES = Path(__file__).resolve().parent / "data" / "preset_sources.txt"
SEED = Path(__file__).resolve().parents[2] / "shared" / "seed" / \
    "zuo-zhang-2013-regenerative-suspensions.txt"


def source_lines(tag: str) -> list[str]:
    """The quoted sentences of one source in tests/data/preset_sources.txt."""
    lines = SOURCES.read_text(encoding="utf-8").splitlines()
    return [x[len(tag) + 2:] for x in lines if x.startswith(f"{tag}: ")]


def quoted_number(text: str, pattern: str) -> float:
    """The number matched by ``pattern``'s group 1 in ``text`` (thousands separators dropped)."""
    match = re.search(pattern, text)
    assert match, pattern
    return float(match.group(1).replace(",", "").replace(" ", ""))


def test_quoted_sources_are_verbatim_in_the_seed():
    if not SEED.is_file():
        pytest.skip(f"seed text not present at {SEED}")
    seed = SEED.read_text(encoding="utf-8")
    quotes = source_lines("seed")
    assert len(quotes) >= 9
    for quote in quotes:
        assert quote in seed, quote


def test_vehicle_and_damper_presets_are_the_seeds_section_3():
    text = source_lines("seed")[0]                 # seed section 3, the nominal quarter car
    seed = {name: quoted_number(text, rf"\${name} = ([\d,.]+) ")
            for name in ("m_1", "m_2", "k_1", "k_2", "c_2")}
    car = get_vehicle("zuo2013-midsize")
    assert (car.m1, car.m2, car.k1, car.k2) == (seed["m_1"], seed["m_2"], seed["k_1"], seed["k_2"])
    assert car.c1 == 0.0                           # the seed's Eq. 1 has no tyre damping
    assert DAMPER_PRESETS["zuo2013-midsize"].c == seed["c_2"]
    assert DAMPER_PRESETS["zuo2013-half-car"].c == seed["c_2"]
    # the half car: the seed's corner at both axles, two corners' sprung mass, and the stated
    # representative geometry (params.py, docs/theory.md): wheelbase in the mid-size class
    # 2.7-2.85 m, dynamic index I/(m a b) in the passenger-car band 0.8-1.2 (Gillespie ch. 5)
    half = get_vehicle("zuo2013-half-car")
    for corner in (half.front, half.rear):
        assert (corner.m1, corner.k1, corner.k2, corner.c1) == (seed["m_1"], seed["k_1"],
                                                                seed["k_2"], 0.0)
    assert half.m_body == pytest.approx(2 * seed["m_2"], rel=1e-15)
    assert 2.7 <= half.a + half.b <= 2.85
    assert 0.8 <= half.I_pitch / (half.m_body * half.a * half.b) <= 1.2
    # the full car: the seed's corner at all four wheels, four corners' sprung mass, the
    # half car's axle positions
    full = get_vehicle("zuo2013-full-car")
    for corner in (full.front_left, full.front_right, full.rear_left, full.rear_right):
        assert (corner.m1, corner.k1, corner.k2, corner.c1) == (seed["m_1"], seed["k_1"],
                                                                seed["k_2"], 0.0)
    assert full.m_body == pytest.approx(4 * seed["m_2"], rel=1e-15)
    assert (full.a, full.b) == (half.a, half.b)
    assert DAMPER_PRESETS["zuo2013-full-car"].c == seed["c_2"]
    # the issue-4 reference problem restates the same car
    issue = source_lines("issue4")[0]
    assert (quoted_number(issue, r"m1 = ([\d.]+) kg"), quoted_number(issue, r"m2 = ([\d.]+) kg"),
            quoted_number(issue, r"k1 = ([\d ]+) N/m")) == (car.m1, car.m2, car.k1)
    with pytest.raises(ParameterError, match=r"vehicle preset 'nope' is unknown; allowed: "
                                             r"zuo2013-full-car, zuo2013-half-car, "
                                             r"zuo2013-midsize"):
        get_vehicle("nope")


def test_transducer_preset_is_issue_4s_reference_problem():
    text = source_lines("issue4")[0]
    t = get_transducer("ref-ballscrew")
    k = quoted_number(text, r"k_t = k_e = ([\d.]+) N·m/A")
    assert (t.k_e, t.k_t) == (k, k)
    assert t.R == quoted_number(text, r"R = ([\d.]+) Ω")
    assert t.L == pytest.approx(1e-3 * quoted_number(text, r"L = ([\d.]+) mH"), rel=1e-15)
    assert t.J == quoted_number(text, r"J = ([\d.e-]+) kg·m²")
    assert t.c_p == quoted_number(text, r"c_p = ([\d.]+) N·s/m")
    assert t.c_0 == quoted_number(text, r"c_0 = ([\d.]+)")
    lead = 1e-3 * quoted_number(text, r"with lead ([\d.]+) mm")
    assert t.lead == pytest.approx(lead, rel=1e-12)
    assert t.M == pytest.approx(2 * math.pi / lead, rel=1e-12)     # ball screw: M = 2π/lead
    assert t.R_e is None                          # the load is a design variable there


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
