"""Issue 16 items 1-7: a corpus of hostile numbers, types and objects, one test per class.

Each test runs many inputs of its class; each input must either give a finite, physically
consistent result or be refused with one line (a :class:`regenopt.RegenoptError`) that names
what makes it so. References are closed forms computed here, not by the code under test:
Karnopp's law (the suspension of a quarter car without tyre damping or road cutoff absorbs
exactly the power k1 q/2 the tyre takes from a white road, docs/theory.md §3) and the road
intensity q = 2π² Gd(n0) n0² V (ISO 8608). Item 7 (no energy from nowhere) is the property
test of tests/test_power_balance.py (random transducers over many decades); not repeated here.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest

import regenopt as ro
from regenopt.cli import main
from regenopt.errors import ModelError, ParameterError, RegenoptError
from regenopt.model import assemble, model_parameters, model_structure

SEED = dict(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0)
REF = ro.get_transducer("ref-ballscrew").with_load(5.0)
ROAD_C = ro.Road.iso8608_class("C")


def _q_iso(gd: float, speed: float) -> float:
    """ISO 8608 road intensity 2 pi^2 Gd(n0) n0^2 V, n0 = 0.1 cycle/m (closed form)."""
    return 2.0 * math.pi**2 * gd * 0.01 * speed


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert text and "\n" not in text
    return text


# ------------------------------------------------------------------ 1. extreme "valid" models

_EXTREME_QUARTER = [
    # (vehicle changes, suspension, Gd(n0) [m^3], speed [m/s])
    *[({"k1": k1}, s, 256e-6, 26.8224) for k1 in (1e8, 1e10, 1e12, 1e15, 1e18, 1e22)
      for s in ("damper", "transducer")],
    *[({"m1": m1}, "damper", 256e-6, 20.0) for m1 in (1e-6, 1e-3, 1e4, 1e8)],
    *[({"m2": m2}, "transducer", 256e-6, 20.0) for m2 in (1e-3, 1e7)],
    *[({"k2": k2}, "damper", 256e-6, 20.0) for k2 in (1e-6, 1e9, 1e12)],
    *[({}, c, 256e-6, 20.0) for c in (1e-9, 1e-3, 1e6, 1e8, 1e9, 1e10, 1e12, 1e15)],
    *[({}, {"R_e": r}, 256e-6, 20.0) for r in (0.0, 1e-9, 1e6, 1e12, 1e15)],
    *[({}, {"L": x}, 256e-6, 20.0) for x in (1e-12, 1e-6, 10.0, 1e4)],
    *[({}, {"M": x}, 256e-6, 20.0) for x in (1e-3, 1e4, 1e6)],
    *[({}, {"J": x}, 256e-6, 20.0) for x in (1e-12, 1e-2, 1.0)],
    *[({}, s, gd, v) for s in ("damper", "transducer")
      for gd, v in ((256e-6, 1e-150), (256e-6, 1e5), (256e-6, 1.34e308 / 3),
                    (1e250, 20.0), (1e300, 1e5), (1e-190, 1.0), (1e-150, 1e-40))],
]


def _suspension(spec):
    if spec == "damper":
        return ro.ViscousDamper(c=1388.0)
    if spec == "transducer":
        return REF
    if isinstance(spec, float):
        return ro.ViscousDamper(c=spec)
    return dataclasses.replace(REF, **spec)


@pytest.mark.parametrize("change,spec,gd,speed", _EXTREME_QUARTER)
def test_extreme_models_are_consistent_or_refused(change, spec, gd, speed):
    """Item 1: finite, covariance positive semi-definite and Karnopp's k1 q/2 to 1e-6, or one
    line naming the cause (issue: k1 = 1e12 gave NaN handling and -2.3e7 W)."""
    car = ro.QuarterCar(**{**SEED, **change})
    road = ro.Road.iso8608(gd)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # "very stiff" is documented
        try:
            system = ro.build_model(car, _suspension(spec), road, speed)
            X = ro.covariance(system)
            perf = ro.evaluate(car, _suspension(spec), road, speed)
        except RegenoptError as exc:
            text = _one_line(exc)
            assert any(w in text for w in ("double precision", "road intensity", "stable",
                                           "stiff")), text
            return
    values = perf.indices()
    assert all(v is None or math.isfinite(v) for v in values.values()), values
    q = _q_iso(gd, speed)
    assert perf.road_intensity_q == pytest.approx(q, rel=1e-12)
    karnopp = car.k1 * q / 2.0
    assert perf.power_mechanical_W == pytest.approx(karnopp, rel=1e-6)
    # positive semi-definite: every mean square >= 0 and every 2x2 minor too (|X_ij| <=
    # sqrt(X_ii X_jj), in square roots so that a huge q does not overflow)
    s = np.sqrt(np.diag(X))
    assert np.all(np.diag(X) >= 0)
    assert np.all(np.abs(X) <= (s[:, None] * s[None, :]) * (1 + 1e-8) + 1e-300)
    if values["efficiency"] is not None:
        assert 0.0 <= values["efficiency"] <= 1.0


@pytest.mark.parametrize("change", [{"m_body": 1e-3}, {"I_pitch": 1e6}, {"a": 1e-4},
                                    {"b": 1e3}])
@pytest.mark.parametrize("spec", ["damper", "transducer"])
@pytest.mark.parametrize("preset", ["zuo2013-half-car", "zuo2013-full-car"])
def test_extreme_multi_corner_cars_are_consistent_or_refused(preset, change, spec):
    """Item 1 on the half and the full car: every index finite, the total mechanical power
    positive, or one line (Karnopp does not hold with the wheelbase delay)."""
    car = dataclasses.replace(ro.get_vehicle(preset), **change)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            perf = ro.evaluate(car, _suspension(spec), ROAD_C, 20.0)
        except RegenoptError as exc:
            _one_line(exc)
            return
    assert all(v is None or math.isfinite(v) for v in perf.flat().values())
    assert perf.power_mechanical_W > 0


# ------------------------------------------------------------------ 2. underflow to q = 0

_TINY = [("--speed", "5e-324", "--road", "C"), ("--speed", "1e-300", "--road", "C"),
         ("--speed", "1e-196", "--road", "A"), ("--speed", "20", "--gd", "5e-324"),
         ("--speed", "20", "--gd", "1e-250"), ("--speed", "1e-300", "--zuo2013-gr", "1e-300"),
         ("--speed-mph", "1e-320", "--road", "B"), ("--speed-kmh", "4e-323", "--road", "H")]


@pytest.mark.parametrize("command", ["evaluate", "resistance", "simulate"])
@pytest.mark.parametrize("speed_flag,speed,road_flag,road", _TINY)
def test_underflow_to_zero_intensity_names_the_options(capsys, command, speed_flag, speed,
                                                       road_flag, road):
    """Item 2: a zero-power result is refused (efficiency 0/0 is undefined): exit 2, one line
    naming the user's options, never ZeroDivisionError nor an internal length."""
    argv = [command, speed_flag, speed, road_flag, road, "--transducer", "ref-ballscrew"]
    if command != "resistance":
        argv += ["--load-resistance", "5"]
    if command == "simulate":
        argv += ["--duration", "20"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert speed_flag in err and road_flag in err and "road intensity q" in err
    assert "length" not in err and "Traceback" not in err


@pytest.mark.parametrize("speed", [5e-324, 1e-310, 1e-250, 1e-205])
@pytest.mark.parametrize("road", [ROAD_C, ro.Road.zuo2013(16e-7), ro.Road.iso8608(5e-324)])
def test_zero_intensity_refused_in_the_api(speed, road):
    with pytest.raises(ParameterError, match=r"speed .* m/s and (Gd\(n0\)|Gr) = .* give a road "
                                             r"intensity q = .*below 1e-200"):
        ro.evaluate(ro.get_vehicle("zuo2013-midsize"), REF, road, speed)


def test_zero_mechanical_power_efficiency_is_refused_not_nan():
    """The decision for a zero-power result: efficiency undefined -> ModelError, not 0/0."""
    from regenopt.h2 import indices_from_covariance

    system = ro.build_model(ro.get_vehicle("zuo2013-midsize"), REF, ROAD_C, 20.0)
    with pytest.raises(ModelError, match="efficiency P_e/P_mech is undefined: the mechanical "
                                         "power is 0 W"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # lift-off: 1/0 handling in erfc
        indices_from_covariance(system, np.zeros((len(system.states),) * 2))


# ------------------------------------------------------------------ 3. no raw warnings

_LOUD = [
    ["evaluate", "--road", "C", "--speed-mph", "60", "--damping", "1388", "--vehicle", "K1"],
    ["evaluate", "--road", "C", "--speed-mph", "1e308", "--transducer", "ref-ballscrew",
     "--load-resistance", "5"],
    ["evaluate", "--gd", "1e300", "--speed", "1e5"],
    ["evaluate", "--road", "C", "--speed", "20", "--damping", "1e10"],
    ["evaluate", "--road", "C", "--speed", "20", "--transducer", "ref-ballscrew",
     "--load-resistance", "1e15"],
    ["simulate", "--gd", "1e250", "--speed", "20", "--duration", "20"],
    ["simulate", "--road", "C", "--speed", "20", "--damping", "1e9", "--duration", "20"],
    ["simulate", "--road", "C", "--speed", "1e-150", "--duration", "20"],
    ["resistance", "--road", "C", "--speed-mph", "1e308", "--transducer", "ref-ballscrew"],
    ["bound", "--road", "C", "--speed", "20", "--scales", "1e-300", "1e300", "1", "1"],
    ["bound", "--road", "C", "--speed", "20", "--scales", "1", "1e-200", "1", "1"],
    ["bound", "--gd", "1e300", "--speed", "1e5"],
]


@pytest.mark.parametrize("argv", _LOUD, ids=lambda a: " ".join(a[:5]))
def test_no_raw_library_warnings(capfd, tmp_path, argv):
    """Item 3: no Python warning escapes a command and nothing but ``regenopt CMD: ...``
    lines reach stderr (capfd also sees what LAPACK itself would print, e.g. DLASCL)."""
    vehicle = tmp_path / "k1.toml"
    vehicle.write_text("[vehicle]\nm1 = 40.0\nm2 = 362.7\nk1 = 1e12\nk2 = 20053.0\n")
    argv = [str(vehicle) if a == "K1" else a for a in argv]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main(argv + ["--json"])
    out, err = capfd.readouterr()
    assert [str(w.message) for w in caught] == []
    assert code in (0, 2)
    lines = err.strip().splitlines()
    assert all(line.startswith(f"regenopt {argv[0]}: ") for line in lines), err
    if code == 2:
        assert sum("error:" in line for line in lines) == 1
    else:
        assert not _nonfinite(json.loads(out)), out


def _nonfinite(obj) -> list:
    """The NaN/inf values of a JSON result (print_json writes them as strings)."""
    if isinstance(obj, dict):
        return [v for x in obj.values() for v in _nonfinite(x)]
    if isinstance(obj, list):
        return [v for x in obj for v in _nonfinite(x)]
    if obj in ("nan", "inf", "-inf") or (isinstance(obj, float) and not math.isfinite(obj)):
        return [obj]
    return []


# ------------------------------------------------------------------ 4. the low-level API

_BAD_VALUES = [("q", -1.0), ("q", 0.0), ("q", math.nan), ("q", math.inf), ("q", 1e-300),
               ("q", "0.001"), ("q", None), ("q", True), ("m1", -1.0), ("m2", 0.0),
               ("k1", math.nan), ("m1", "40"), ("m2", None), ("c", math.inf), ("c", "1"),
               ("k2", False), ("omega0", -math.inf), ("k1", [182087.0]), ("m1", 1j)]


@pytest.mark.parametrize("name,value", _BAD_VALUES)
def test_assemble_validates_values(name, value):
    """Item 4: assemble(...) with q = -1 returned NaN indices; now every value is checked
    (a number, finite, q a road intensity, masses > 0; a negative damping or a zero spring is
    a legitimate low-level model, which the stability verdict judges)."""
    car = ro.get_vehicle("zuo2013-midsize")
    damper = ro.ViscousDamper(c=1388.0)
    structure = model_structure(car, damper, ro.Road.iso8608_class("C", cutoff=0.5))
    values = {**model_parameters(car, damper, ROAD_C, 20.0), "omega0": 0.5, name: value}
    with pytest.raises(ParameterError, match=rf"\b{name}\b|value {name!r}") as info:
        assemble(structure, values)
    _one_line(info.value)


def test_assemble_still_takes_symbols():
    import casadi as ca

    car = ro.get_vehicle("zuo2013-midsize")
    damper = ro.ViscousDamper(c=1388.0)
    structure = model_structure(car, damper, ROAD_C)
    values = {**model_parameters(car, damper, ROAD_C, 20.0), "c": ca.SX.sym("c")}
    assert assemble(structure, values, backend="casadi").A.shape[0] > 0


# ------------------------------------------------------------------ 5. types of numbers

_NOT_NUMBERS = ["40", "", None, True, False, [40.0], (40.0,), 1j, b"40", {"v": 40.0}]
_FIELDS = [
    (ro.QuarterCar, dict(SEED), ("m1", "m2", "k1", "k2", "c1")),
    (ro.Corner, {"m1": 40.0, "k1": 1e5, "k2": 2e4}, ("m1", "k1", "k2", "c1")),
    (ro.ViscousDamper, {"c": 1388.0}, ("c",)),
    (ro.Transducer, {"k_e": 0.1, "k_t": 0.1, "M": 628.3, "R": 0.5},
     ("k_e", "k_t", "M", "R", "L", "J", "c_p", "c_0")),
    (ro.Road, {"convention": "iso8608", "coefficient": 256e-6}, ("coefficient", "cutoff")),
]


@pytest.mark.parametrize("bad", _NOT_NUMBERS, ids=repr)
@pytest.mark.parametrize("cls,base,names", _FIELDS, ids=lambda x: getattr(x, "__name__", ""))
def test_a_number_must_be_an_int_or_a_float(cls, base, names, bad):
    """Item 5: every numeric field of every parameter class refuses str/None/bool/containers,
    naming the field and the type received (``QuarterCar(m1="40")`` was accepted)."""
    for name in names:
        with pytest.raises(ParameterError) as info:
            cls(**{**base, name: bad})
        text = _one_line(info.value)
        label = "Gd(n0)" if name == "coefficient" else name
        assert text.startswith(label) and f"({type(bad).__name__};" in text, text


def test_the_load_resistance_may_be_unset_but_not_a_string():
    assert ro.Transducer(k_e=0.1, k_t=0.1, M=628.3, R=0.5).R_e is None
    with pytest.raises(ParameterError, match=r"R_e .* got '5' \(str;"):
        ro.Transducer(k_e=0.1, k_t=0.1, M=628.3, R=0.5, R_e="5")
    with pytest.raises(ParameterError, match=r"name .* must be a string; got int 5"):
        ro.ViscousDamper(c=1.0, name=5)


def test_numpy_numbers_are_numbers():
    car = ro.QuarterCar(m1=np.float32(40.0), m2=np.int64(362), k1=np.array(182087.0),
                        k2=np.float64(20053.0))
    assert isinstance(car.m1, float) and car.m2 == 362.0 and car.k1 == 182087.0
    with pytest.raises(ParameterError, match=r"got np.True_|got True"):
        ro.ViscousDamper(c=np.bool_(True))


_TOML = [
    ("vehicle", '[vehicle]\nm1 = "40"\nm2 = 362.7\nk1 = 182087.0\nk2 = 20053.0\n', "m1"),
    ("vehicle", '[vehicle]\nm1 = 40\nm2 = true\nk1 = 182087.0\nk2 = 20053.0\n', "m2"),
    ("vehicle", '[vehicle]\nm1 = 40\nm2 = 362.7\nk1 = [1.0]\nk2 = 20053.0\n', "k1"),
    ("vehicle", '[vehicle]\nmodel = "half-car"\nm_body = "725"\nI_pitch = 1200\na = 1.2\n'
                'b = 1.5\n[vehicle.front]\nm1 = 40\nk1 = 1e5\nk2 = 2e4\n[vehicle.rear]\n'
                'm1 = 40\nk1 = 1e5\nk2 = 2e4\n', "m_body"),
    ("vehicle", '[vehicle]\nmodel = "half-car"\nm_body = 725\nI_pitch = 1200\na = 1.2\n'
                'b = 1.5\n[vehicle.front]\nm1 = 40\nk1 = "1e5"\nk2 = 2e4\n[vehicle.rear]\n'
                'm1 = 40\nk1 = 1e5\nk2 = 2e4\n', "k1"),
    ("transducer", '[transducer]\nlead = "0.01"\nk_e = 0.1\nk_t = 0.1\nR = 0.5\n', "lead"),
    ("transducer", '[transducer]\nM = 628.3\nk_e = 0.1\nk_t = 0.1\nR = "0.5"\n', "R"),
    ("transducer", '[transducer]\nM = 628.3\nk_e = 0.1\nk_t = 0.1\nR = 0.5\nL = false\n', "L"),
]


@pytest.mark.parametrize("kind,text,field", _TOML)
def test_toml_numbers_must_be_numbers(tmp_path, kind, text, field):
    path = tmp_path / f"{kind}.toml"
    path.write_text(text)
    load = ro.load_vehicle if kind == "vehicle" else ro.load_transducer
    with pytest.raises(ParameterError, match=rf"{field} .*must be a number .*; got .*\("):
        load(path)


def test_problem_and_mix_numbers_must_be_numbers(tmp_path):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "docs" / "formats"
    problem = (root / "problem.toml").read_text()
    cases = [("lower = 0.5", 'lower = "0.5"', "lower bound"),
             ("upper = 20.0", "upper = true", "upper bound"),
             ("speed_mph = 60.0", 'speed_mph = "60"', "speed_mph"),
             ("reference = 2.0", 'reference = "2"', "reference"),
             ("factor = 3.0", 'factor = "3"', "factor")]
    for old, new, what in cases:
        path = tmp_path / "p.toml"
        path.write_text(problem.replace(old, new, 1))
        with pytest.raises(ParameterError, match=rf"{what}.*must be a number"):
            ro.load_problem(path)
    mix = (root / "mix-grid.toml").read_text()
    for old, new, what in [("speeds_mph = [30, 50, 70]", 'speeds_mph = ["60", 50, 70]',
                            "speeds_mph"),
                           ("[0.3, 0.4, 0.3]", '[0.3, "0.4", 0.3]', "weight")]:
        path = tmp_path / "m.toml"
        path.write_text(mix.replace(old, new, 1))
        with pytest.raises(ParameterError, match=rf"{what}.*must be a number"):
            ro.load_mix(path)


# ------------------------------------------------------------------ 6. wrong objects

_WRONG = [None, {"m1": 40.0}, "zuo2013-midsize", 3, 2.5, True, [1.0]]


@pytest.mark.parametrize("bad", _WRONG, ids=repr)
@pytest.mark.parametrize("position", ["vehicle", "suspension", "road", "speed"])
@pytest.mark.parametrize("entry", ["evaluate", "build_model"])
def test_wrong_objects_at_the_entry_points(entry, position, bad):
    """Item 6: ParameterError naming the argument, never an AttributeError deep inside."""
    args = {"vehicle": ro.get_vehicle("zuo2013-midsize"), "suspension": REF, "road": ROAD_C,
            "speed": 20.0}
    if position == "speed" and isinstance(bad, (int, float)) and not isinstance(bad, bool):
        return    # a number is a speed
    args[position] = bad
    with pytest.raises(ParameterError, match=position) as info:
        getattr(ro, entry)(**args)
    _one_line(info.value)


@pytest.mark.parametrize("bad", _WRONG, ids=repr)
def test_wrong_system_for_the_covariance(bad):
    with pytest.raises(ParameterError, match="system must be a LinearSystem"):
        ro.covariance(bad)
    with pytest.raises(ParameterError, match="system must be a LinearSystem"):
        ro.indices_from_covariance(bad, np.eye(2))


@pytest.mark.parametrize("bad", [["1000", "2000"], [None, 1.0], [True, False],
                                 np.array(["1.0"])], ids=repr)
def test_batch_design_values_must_be_numbers(bad):
    with pytest.raises(ParameterError, match="design values of c must be numbers"):
        ro.batch_evaluate(model_structure(ro.get_vehicle("zuo2013-midsize"),
                                          ro.ViscousDamper(c=1.0), ROAD_C),
                          model_parameters(ro.get_vehicle("zuo2013-midsize"),
                                           ro.ViscousDamper(c=1.0), ROAD_C, 20.0),
                          {"c": bad})
