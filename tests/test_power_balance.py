"""Power balance of the transducer over random designs (issue 14 item 3, issue 16 item 7).

The mechanical power E[F v] (the dissipative force of the corner times the stroke velocity, read
straight from the covariance) must equal the sum of the sinks the indices report: load
R_e E[i^2], coil R E[i^2], parasitic c_p E[v^2], passive c_0 E[v^2] and, for a machine with
k_e != k_t (allowed only on request), the non-conservative power E[F_em v] - (R + R_e) E[i^2]
the machine loses. With k_e = k_t that last term is zero; k_t < k_e (a machine that creates
power) is refused even on request, so over every allowed transducer every sink is >= 0 and the
load never receives more than the mechanical input.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import regenopt as ro
from regenopt.errors import ParameterError
from regenopt.h2 import POWER_BALANCE_RTOL, indices_from_covariance
from regenopt.params import KE_KT_RTOL, Transducer, load_transducer

from .conftest import random_vehicles

SINKS = ("power_electrical_W", "power_coil_loss_W", "power_parasitic_W", "power_passive_W",
         "power_nonconservative_W")


def _random_transducer(rng: np.random.Generator, equal: bool) -> Transducer:
    """L, J, c_p and c_0 each zero in about a quarter of the draws (other structures)."""
    k_e = float(rng.uniform(0.04, 0.3))
    k_t = k_e if equal else float(k_e * np.exp(rng.uniform(0.0, 0.7)))   # k_t >= k_e allowed
    maybe = lambda lo, hi: 0.0 if rng.random() < 0.25 else float(rng.uniform(lo, hi))  # noqa: E731
    return Transducer(k_e=k_e, k_t=k_t, M=float(rng.uniform(200.0, 1500.0)),
                      R=float(rng.uniform(0.1, 2.0)), R_e=float(rng.uniform(0.5, 30.0)),
                      L=maybe(1e-4, 1e-2), J=maybe(1e-6, 6e-5), c_p=maybe(10.0, 400.0),
                      c_0=maybe(50.0, 1500.0), allow_unequal_constants=not equal)


def _balance(values: dict, prefix: str = "") -> tuple[float, float]:
    mech = values[prefix + "power_mechanical_W"]
    return mech, sum(values[prefix + k] for k in SINKS)


def _check_corner(system: ro.LinearSystem, values: dict, t: Transducer, prefix: str) -> None:
    mech, sinks = _balance(values, prefix)
    assert mech > 0
    assert sinks == pytest.approx(mech, rel=1e-9, abs=0.0)
    # the non-conservative power by its definition, E[F_em v] - (R + R_e) E[i^2], from the
    # covariance (the index uses the stationary identity (k_t/k_e - 1)(R + R_e) E[i^2])
    X = ro.covariance(system)
    row = lambda name: np.asarray(system.C[system.output_index(prefix + name)])  # noqa: E731
    em_power = float(row("transducer_force") @ X @ row("suspension_velocity"))
    i_ms = float(row("current") @ X @ row("current"))
    direct = em_power - (t.R + t.R_e) * i_ms
    assert values[prefix + "power_nonconservative_W"] == pytest.approx(direct, abs=1e-9 * mech)
    if t.k_e == t.k_t:
        assert values[prefix + "power_nonconservative_W"] == 0.0
    # whatever is allowed: no sink is negative, so the load never gets more than the input
    assert all(values[prefix + k] >= -1e-12 * mech for k in SINKS)
    assert values[prefix + "power_electrical_W"] <= mech
    assert values[prefix + "efficiency"] <= 1.0


@pytest.mark.parametrize("equal", [True, False], ids=["k_e=k_t", "k_e!=k_t"])
@pytest.mark.parametrize("seed", range(8))
def test_quarter_car_power_balance(seed, equal):
    rng = np.random.default_rng(1400 + seed + (100 if equal else 0))
    car = random_vehicles(8, seed=16)[seed]
    t = _random_transducer(rng, equal)
    road = ro.Road.iso8608_class("C")
    system = ro.build_model(car, t, road, float(rng.uniform(5.0, 40.0)))
    values = indices_from_covariance(system, ro.covariance(system))
    _check_corner(system, values, t, "")


@pytest.mark.parametrize("equal", [True, False], ids=["k_e=k_t", "k_e!=k_t"])
@pytest.mark.parametrize("seed", range(4))
def test_half_car_power_balance(seed, equal):
    rng = np.random.default_rng(1600 + seed + (100 if equal else 0))
    car = ro.get_vehicle("zuo2013-half-car")
    front, rear = _random_transducer(rng, equal), _random_transducer(rng, equal)
    road = ro.Road.iso8608_class("C")
    system = ro.build_model(car, {"front": front, "rear": rear}, road,
                            float(rng.uniform(5.0, 40.0)))
    values = indices_from_covariance(system, ro.covariance(system))
    _check_corner(system, values, front, "front.")
    _check_corner(system, values, rear, "rear.")
    # the vehicle's totals are the corners' sums
    for key in ("power_mechanical_W", "power_electrical_W"):
        assert values[key] == pytest.approx(values["front." + key] + values["rear." + key],
                                            rel=1e-12)


def test_a_machine_that_creates_power_is_refused():
    """Issue 16 item 7's reproducer (k_t << k_e: 1099 W at the load out of 123 W in) is refused
    at construction, even with allow_unequal_constants, naming both constants."""
    kw = dict(M=628.3, R=0.5, R_e=5.0, allow_unequal_constants=True)
    for k_e, k_t in ((1.0, 0.1), (0.9, 0.1), (0.1, 0.1 * (1 - 2e-9)), (0.3, 0.2999)):
        with pytest.raises(ParameterError, match=r"k_t \(torque constant\) = .* is below k_e "
                                                 r"\(back-EMF constant\) = .*creates power"):
            Transducer(k_e=k_e, k_t=k_t, **kw)
    # at the tolerance of a unit conversion it is the ideal machine, and k_t > k_e is allowed
    assert Transducer(k_e=0.1, k_t=0.1 * (1 - 0.5e-9), **kw).k_t < 0.1
    assert Transducer(k_e=0.1, k_t=1.0, **kw).k_t == 1.0


@pytest.mark.parametrize("seed", range(6))
def test_no_allowed_transducer_reports_more_than_its_input(seed):
    """Property: over transducers drawn log-uniformly over many decades (every field, k_t >= k_e
    or not, inductance, inerter, parasitic and passive dampers on or off), evaluate() either
    refuses (a RegenoptError: k_t < k_e, or a model too stiff to be accurate) or gives
    P_e <= P_mech, no negative sink and the balance of the five sinks to
    h2.POWER_BALANCE_RTOL; 40 draws per seed."""
    rng = np.random.default_rng(16_700 + seed)
    car = random_vehicles(6, seed=17)[seed]
    road = ro.Road.iso8608_class("C")
    logu = lambda lo, hi: float(10.0 ** rng.uniform(lo, hi))  # noqa: E731
    maybe = lambda lo, hi: 0.0 if rng.random() < 0.3 else logu(lo, hi)  # noqa: E731
    checked = 0
    for _ in range(40):
        k_e = logu(-3, 1)
        try:
            t = Transducer(k_e=k_e, k_t=k_e * float(10.0 ** rng.uniform(-1, 1)), M=logu(1, 4),
                           R=logu(-2, 1), R_e=maybe(-2, 3), L=maybe(-5, -1), J=maybe(-7, -3),
                           c_p=maybe(0, 3), c_0=maybe(0, 3.5), allow_unequal_constants=True)
        except ParameterError as exc:
            assert "creates power" in str(exc)
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)   # "very stiff" is expected
                perf = ro.evaluate(car, t, road, float(rng.uniform(5.0, 40.0)), weighting=None)
        except ro.RegenoptError as exc:
            assert "double precision" in str(exc)
            continue
        values = perf.as_dict()
        mech, sinks = _balance(values)
        assert values["power_electrical_W"] <= mech
        assert values["efficiency"] <= 1.0
        assert sinks == pytest.approx(mech, rel=POWER_BALANCE_RTOL, abs=0.0)
        assert all(values[k] >= -POWER_BALANCE_RTOL * mech for k in SINKS)
        checked += 1
    assert checked >= 10      # most draws are models, not refusals


def test_mismatch_is_refused_unless_allowed():
    kw = dict(M=628.3, R=0.5)
    with pytest.raises(ParameterError, match=r"k_e \(back-EMF constant\) = 0\.1 .*k_t "
                                             r"\(torque constant\) = 0\.11 .*allow_unequal"):
        Transducer(k_e=0.1, k_t=0.11, **kw)
    # the tolerance: relative 1e-9 of the larger constant
    assert KE_KT_RTOL == 1e-9
    Transducer(k_e=0.1, k_t=0.1 * (1 + 0.9e-9), **kw)
    with pytest.raises(ParameterError):
        Transducer(k_e=0.1, k_t=0.1 * (1 + 1.1e-9), **kw)
    assert Transducer(k_e=0.1, k_t=0.11, allow_unequal_constants=True, **kw).k_t == 0.11
    with pytest.raises(ParameterError, match="allow_unequal_constants .* true or false; got 1"):
        Transducer(k_e=0.1, k_t=0.1, allow_unequal_constants=1, **kw)
    # replace() validates again
    import dataclasses

    base = ro.get_transducer("ref-ballscrew")
    with pytest.raises(ParameterError, match="allow_unequal_constants"):
        dataclasses.replace(base, k_t=0.12)


def test_transducer_file_key(tmp_path):
    body = "[transducer]\nk_e = 0.1\nk_t = 0.12\nlead = 0.01\nR = 0.5\n"
    refused = tmp_path / "odd.toml"
    refused.write_text(body)
    with pytest.raises(ParameterError, match=r"file '.*odd\.toml': k_e .* must be equal"):
        load_transducer(refused)
    allowed = tmp_path / "allowed.toml"
    allowed.write_text(body + "allow_unequal_constants = true\n")
    t = load_transducer(allowed)
    assert (t.k_e, t.k_t, t.allow_unequal_constants) == (0.1, 0.12, True)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(body + 'allow_unequal_constants = "yes"\n')
    with pytest.raises(ParameterError, match="must be true or false; got 'yes'"):
        load_transducer(wrong)


def test_cli_refuses_a_mismatch_in_one_line_and_reports_the_power(tmp_path, capsys):
    import json

    from regenopt.cli import main

    body = "[transducer]\nk_e = 0.1\nk_t = 0.12\nlead = 0.01\nR = 0.5\nc_p = 150\n"
    path = tmp_path / "odd.toml"
    path.write_text(body)
    argv = ["evaluate", "--transducer", str(path), "--load-resistance", "5", "--road", "C",
            "--speed-mph", "60", "--json"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "k_t" in err and "allow_unequal_constants" in err
    path.write_text(body + "allow_unequal_constants = true\n")
    assert main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    # (k_t/k_e - 1)(R + R_e) E[i^2] = 0.2 (R + R_e)/R_e P_e
    assert res["power_nonconservative_W"] == pytest.approx(
        0.2 * 5.5 / 5.0 * res["power_electrical_W"], rel=1e-12)
    assert res["units"]["power_nonconservative_W"] == "W"
    assert math.isclose(sum(res[k] for k in SINKS), res["power_mechanical_W"], rel_tol=1e-9)
