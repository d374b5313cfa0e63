"""Power balance of the transducer over random designs (issue 14 item 3, issue 16 item 7).

The mechanical power E[F v] (the dissipative force of the corner times the stroke velocity, read
straight from the covariance) must equal the sum of the sinks the indices report: load
R_e E[i^2], coil R E[i^2], parasitic c_p E[v^2], passive c_0 E[v^2] and, for a machine with
k_e != k_t (allowed only on request), the non-conservative power E[F_em v] - (R + R_e) E[i^2]
the model creates or destroys. With k_e = k_t that last term is zero and the load can never
receive more than the mechanical input.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import regenopt as ro
from regenopt.errors import ParameterError
from regenopt.h2 import indices_from_covariance
from regenopt.params import KE_KT_RTOL, Transducer, load_transducer

from .conftest import random_vehicles

SINKS = ("power_electrical_W", "power_coil_loss_W", "power_parasitic_W", "power_passive_W",
         "power_nonconservative_W")


def _random_transducer(rng: np.random.Generator, equal: bool) -> Transducer:
    """L, J, c_p and c_0 each zero in about a quarter of the draws (other structures)."""
    k_e = float(rng.uniform(0.04, 0.3))
    k_t = k_e if equal else float(k_e * np.exp(rng.uniform(-0.7, 0.7)))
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


def test_unequal_constants_show_the_phantom_power():
    """Issue 16 item 7's reproducer: k_t << k_e makes the load receive more than the input;
    the non-conservative index says how much the model creates, and the balance holds."""
    car = ro.get_vehicle("zuo2013-midsize")
    t = Transducer(k_e=1.0, k_t=0.1, M=628.3, R=0.5, R_e=5.0, allow_unequal_constants=True)
    perf = ro.evaluate(car, t, ro.Road.iso8608_class("C"), ro.mph(60))
    assert perf.power_electrical_W > perf.power_mechanical_W        # efficiency > 1
    # (k_t/k_e - 1)(R + R_e) E[i^2] = -0.9 (R + R_e)/R_e P_e
    assert perf.power_nonconservative_W == pytest.approx(
        -0.9 * 5.5 / 5.0 * perf.power_electrical_W, rel=1e-12)
    total = sum(getattr(perf, k) for k in SINKS)
    assert total == pytest.approx(perf.power_mechanical_W, rel=1e-9)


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
