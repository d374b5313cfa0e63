"""The left/right mirror split of the full car (regenopt.symmetry): the mirror is an
involution, the split covariance equals the full model's (a second method: the one 58-state
Lyapunov solve of regenopt.lyapunov.covariance), and asymmetric cars are refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from regenopt import lyapunov
from regenopt.h2 import indices_from_covariance
from regenopt.model import build_model
from regenopt.params import TRANSDUCER_PRESETS, VEHICLE_PRESETS, ViscousDamper
from regenopt.road import Road
from regenopt.symmetry import (check_mirror, mirror_matrix, mirror_split, split_covariance,
                               transform)

CAR = VEHICLE_PRESETS["zuo2013-full-car"]
TRANSDUCER = TRANSDUCER_PRESETS["ref-ballscrew"].with_load(5.0)
ROAD = Road.iso8608_class("C")


def _model(tracks="isotropic", susp=TRANSDUCER, k_arb=0.0, speed=20.0, **corners):
    car = dataclasses.replace(CAR, road_tracks=tracks, k_arb_front=k_arb,
                              k_arb_rear=0.5 * k_arb)
    # independent tracks need a road cutoff (regenopt.tracks)
    road = Road.iso8608_class("C", cutoff=0.5) if tracks == "independent" else ROAD
    if corners:
        susp = {c: corners.get(c, susp) for c in car.corner_names}
    return build_model(car, susp, road, speed)


def test_the_mirror_is_an_involution_and_commutes_with_the_model():
    system = _model()
    S, why = mirror_matrix(system)
    assert why == ""
    n1 = S.shape[0]
    assert n1 == 22
    # not a signed permutation: the rear-right stroke is an output row of the states
    assert np.count_nonzero(S) > n1
    assert np.abs(S @ S - np.eye(n1)).max() < 1e-15
    A = np.asarray(system.A)[:n1, :n1]
    assert np.abs(S @ A - A @ S).max() <= 1e-12 * np.abs(A).max()


@pytest.mark.parametrize("tracks", ["isotropic", "correlated", "independent"])
@pytest.mark.parametrize("k_arb", [0.0, 2.5e4])
@pytest.mark.parametrize("speed", [13.4, 31.3])
@pytest.mark.parametrize("element", ["ballscrew", "viscous"])
def test_split_covariance_equals_the_full_solve(tracks, k_arb, speed, element):
    susp = TRANSDUCER if element == "ballscrew" else ViscousDamper(c=1388.0)
    system = _model(tracks, susp, k_arb, speed)
    split = mirror_split(system)
    assert split is not None
    assert split.n_even + split.n_odd == split.n1
    # two halves, each at most 12 states
    assert max(split.n_even, split.n_odd) <= 12
    X = lyapunov.covariance(system)
    Xs = split_covariance(system, split)
    n1 = split.n1
    assert np.abs(Xs[:n1, :n1] - X[:n1, :n1]).max() <= 1e-10 * np.abs(X[:n1, :n1]).max()
    ref = indices_from_covariance(system, X)
    got = indices_from_covariance(system, Xs)
    for key, value in ref.items():
        if tracks == "correlated" and key.startswith("roll_"):
            # no roll input: the full solve's roll is the square root of round-off
            # (test_full_car), the split's an exact zero up to rounding
            assert got[key] <= 1e-6 * ref["pitch_accel_rms_rad_s2"]
            continue
        if isinstance(value, float) and value > 1e-12 * max(abs(v) for v in ref.values()
                                                             if isinstance(v, float)):
            assert got[key] == pytest.approx(value, rel=1e-10), key


def test_the_odd_half_carries_the_roll():
    """The roll response comes from the odd half alone: without it the split covariance
    misses the roll rate's variance (this is what the comparison above would catch)."""
    system = _model()
    split = mirror_split(system)
    X = lyapunov.covariance(system)
    Xs = split_covariance(system, split)
    roll = system.states.index("roll_rate")
    Te = split.T[:, :split.n_even]
    even_only = Te @ (split.T_inv[:split.n_even] @ Xs[:split.n1, :split.n1]
                      @ split.T_inv[:split.n_even].T) @ Te.T
    assert Xs[roll, roll] == pytest.approx(X[roll, roll], rel=1e-10)
    assert X[roll, roll] > 0.0
    assert abs(even_only[roll, roll]) < 1e-12 * X[roll, roll]


def test_correlated_tracks_leave_the_odd_half_undriven():
    split = mirror_split(_model("correlated"))
    assert split.odd_channels == () and split.even_channels == (0, 1)
    iso = mirror_split(_model("isotropic"))
    # the common track drives the even half, the difference track the odd one
    assert iso.even_channels == (0, 2) and iso.odd_channels == (1, 3)


def test_an_asymmetric_car_is_not_split():
    check = check_mirror(_model(front_left=TRANSDUCER.with_load(3.0)))
    assert check.split is None
    assert "front_left.R_e = 3 vs front_right.R_e = 5" in check.reason
    bars = dataclasses.replace(CAR, front_right=dataclasses.replace(CAR.front_right,
                                                                    k2=25000.0))
    check = check_mirror(build_model(bars, TRANSDUCER, ROAD, 20.0))
    assert check.split is None and "front_left.k2" in check.reason


def test_a_moved_seat_is_downstream_and_keeps_the_split():
    car = dataclasses.replace(CAR, points=(("driver", (-0.2, 0.55)),))
    system = build_model(car, TRANSDUCER, ROAD, 20.0)
    split = mirror_split(system)
    assert split is not None
    X = lyapunov.covariance(system)
    ref = indices_from_covariance(system, X)
    got = indices_from_covariance(system, split_covariance(system, split))
    key = "driver.comfort_weighted_rms_m_s2"
    assert got[key] == pytest.approx(ref[key], rel=1e-10)


def test_correlated_sources_are_not_mirror_invariant():
    """Isotropic tracks with a nonzero intensity between the common and difference sources
    would couple the halves: refused, naming the sources."""
    system = _model()
    noise = dataclasses.replace(system.noise, intensity=((1.0, 0.3), (0.3, 1.0)))
    check = check_mirror(dataclasses.replace(system, noise=noise))
    assert check.split is None
    assert "intensity between sources 0 and 1" in check.reason


def test_half_car_has_no_mirror():
    system = build_model(CAR.half_car(), TRANSDUCER, ROAD, 20.0)
    check = check_mirror(system)
    assert check.split is None and "no left/right mirror" in check.reason


def test_transform_casadi_matches_numpy_and_has_structural_zeros():
    import casadi as ca

    from regenopt.model import assemble, model_parameters, model_structure

    structure = model_structure(CAR, TRANSDUCER, ROAD, "iso2631")
    values = model_parameters(CAR, TRANSDUCER, ROAD, 20.0)
    split = mirror_split(assemble(structure, values))
    r = ca.SX.sym("r")
    sym = dict(values)
    for c in CAR.corner_names:
        sym[f"{c}.R_e"] = r          # one symbol for all four: symmetric for every value
    model_sx = transform(assemble(structure, sym, backend="casadi"), split)
    ne, n1 = split.n_even, split.n1
    A = model_sx.A
    assert all(A[i, j].is_zero() for i in range(ne) for j in range(ne, n1))
    assert all(A[i, j].is_zero() for i in range(ne, n1) for j in range(ne))
    f = ca.Function("f", [r], [ca.densify(A), ca.densify(model_sx.B), ca.densify(model_sx.C)])
    numeric = transform(assemble(structure, {**values, **{f"{c}.R_e": 7.0
                                                          for c in CAR.corner_names}}), split)
    for got, ref in zip(f(7.0), (numeric.A, numeric.B, numeric.C)):
        ref = np.asarray(ref)
        assert np.abs(got.full() - ref).max() <= 1e-12 * np.abs(ref).max()
