"""The left/right mirror split of the full car (regenopt.symmetry): the mirror is an
involution, the split covariance equals the full model's (a second method: the one 58-state
Lyapunov solve of regenopt.lyapunov.covariance), and asymmetric cars are refused."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from regenopt import lyapunov
from regenopt.errors import ModelError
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


@pytest.mark.parametrize("kind", ["SX", "MX"])
def test_transform_casadi_matches_numpy_and_has_structural_zeros(kind):
    import casadi as ca

    from regenopt.model import assemble, model_parameters, model_structure

    structure = model_structure(CAR, TRANSDUCER, ROAD, "iso2631")
    values = model_parameters(CAR, TRANSDUCER, ROAD, 20.0)
    split = mirror_split(assemble(structure, values))
    r = getattr(ca, kind).sym("r")
    sym = dict(values)
    for c in CAR.corner_names:
        sym[f"{c}.R_e"] = r          # one symbol for all four: symmetric for every value
    model_ca = transform(assemble(structure, sym, backend="casadi"), split)
    ne, n1 = split.n_even, split.n1
    off = model_ca.A[:ne, ne:n1], model_ca.A[ne:n1, :ne]
    assert all(block.nnz() == 0 for block in off)        # structural zeros
    f = ca.Function("f", [r], [ca.densify(model_ca.A), ca.densify(model_ca.B), ca.densify(model_ca.C)])
    numeric = transform(assemble(structure, {**values, **{f"{c}.R_e": 7.0
                                                          for c in CAR.corner_names}}), split)
    for got, ref in zip(f(7.0), (numeric.A, numeric.B, numeric.C)):
        ref = np.asarray(ref)
        assert np.abs(got.full() - ref).max() <= 1e-12 * np.abs(ref).max()


# --- the batch evaluator's split kernel ------------------------------------------------------

AXLE_VARYING = tuple(f"{c}.{k}" for c in ("front_left", "front_right", "rear_left",
                                          "rear_right") for k in ("R_e", "k2"))


@functools.lru_cache(maxsize=None)
def _batch(tracks):
    """(car, road, evaluator) with the four R_e and k2 varying, built once per module."""
    from regenopt.batch import BatchEvaluator
    from regenopt.model import model_parameters, model_structure

    car = dataclasses.replace(CAR, road_tracks=tracks, k_arb_front=1.5e4)
    road = Road.iso8608_class("C", cutoff=0.5) if tracks == "independent" else ROAD
    structure = model_structure(car, TRANSDUCER, road, "iso2631")
    values = model_parameters(car, TRANSDUCER, road, 26.8224)
    return car, road, BatchEvaluator(structure, values, AXLE_VARYING, backend="replay")


def _axle_designs(n, seed):
    rng = np.random.default_rng(seed)
    d = {}
    for axle in ("front", "rear"):
        r_e, k2 = 10 ** rng.uniform(-1, 2, n), rng.uniform(1.5e4, 3e4, n)
        for side in ("left", "right"):
            d[f"{axle}_{side}.R_e"], d[f"{axle}_{side}.k2"] = r_e.copy(), k2.copy()
    return d


def _reference(car, road, d, j):
    """regenopt.h2.evaluate of design j (its own 58-state Lyapunov solve)."""
    from regenopt.h2 import evaluate

    corners = {c: dataclasses.replace(getattr(car, c), k2=float(d[f"{c}.k2"][j]))
               for c in car.corner_names}
    susp = {c: TRANSDUCER.with_load(float(d[f"{c}.R_e"][j])) for c in car.corner_names}
    return evaluate(dataclasses.replace(car, **corners), susp, road, 26.8224).flat()


def _assert_rows_equal_evaluate(res, car, road, d, rows):
    for j in rows:
        ref = _reference(car, road, d, j)
        assert set(res.indices) == {k for k, v in ref.items() if v is not None}
        for key, value in ref.items():
            if value is None or (car.road_tracks == "correlated" and key.startswith("roll_")):
                continue   # no roll input: both are round-off (test_full_car)
            rtol = 5e-9 if key.endswith("liftoff_probability") else 1e-9
            assert res.indices[key][j] == pytest.approx(value, rel=rtol, abs=1e-15), (j, key)


@pytest.mark.parametrize("tracks, n", [("isotropic", 200), ("correlated", 200),
                                       ("independent", 40)])
def test_split_batch_equals_evaluate(tracks, n):
    car, road, ev = _batch(tracks)
    assert ev.mirror_reason == ""
    d = _axle_designs(n, seed=17)
    res = ev(d)
    assert res.metadata["mirror_rows"] == f"{n} split, 0 full"
    assert "full_path" not in res.metadata      # no asymmetric row: the full kernel not run
    assert res.stable.all()
    _assert_rows_equal_evaluate(res, car, road, d, range(n))


def test_split_kernel_is_far_smaller_than_the_full_one():
    # the full kernel of the same varying parameters: 426 671 instructions for four R_e
    # (docs/benchmarks.md); the split kernel's vehicle block has 78 + 55 unknowns, not 253
    _, _, ev = _batch("isotropic")
    assert ev.n_instructions < 150_000
    assert 0 < ev.n_delay_instructions      # two exponentials of 12 and 10 states as a graph


def test_mixed_batch_sends_asymmetric_rows_to_the_full_kernel():
    car, road, ev = _batch("isotropic")
    d = _axle_designs(8, seed=5)
    asym = [1, 4, 6]
    d["front_right.R_e"][asym[:2]] *= 1.7
    d["rear_left.k2"][asym[2]] *= 0.8
    res = ev(d)
    assert res.metadata["mirror_rows"] == "5 split, 3 full"
    assert res.metadata["full_path"] == "replay"
    full = ev._full_evaluator(
        {k: v[asym] for k, v in d.items()})     # the full kernel alone, on the same rows
    for key, values in res.indices.items():
        np.testing.assert_array_equal(values[asym], full.indices[key])
    _assert_rows_equal_evaluate(res, car, road, d, range(8))


def test_unstable_symmetric_design_gets_the_verdict_of_evaluate():
    from regenopt.model import assemble

    car, road, ev = _batch("isotropic")
    d = _axle_designs(3, seed=9)
    for side in ("left", "right"):
        d[f"front_{side}.k2"][1] = -2.0e5     # a negative spring on the front axle
    with pytest.warns(RuntimeWarning, match="1 of 3 designs are not asymptotically stable"):
        res = ev(d)
    assert res.metadata["mirror_rows"] == "3 split, 0 full"
    assert res.stable.tolist() == [False if j == 1 else True for j in range(3)]
    assert np.isinf(res.indices["power_electrical_W"][1])
    values = dict(ev._values)
    values.update({k: float(v[1]) for k, v in d.items()})
    with pytest.raises(ModelError, match="not asymptotically stable"):
        lyapunov.check_stable(np.asarray(assemble(ev.structure, values).A))


def test_split_needs_both_sides_to_vary():
    from regenopt.batch import _mirror_plan
    from regenopt.model import model_parameters, model_structure

    structure = model_structure(CAR, TRANSDUCER, ROAD, "iso2631")
    values = model_parameters(CAR, TRANSDUCER, ROAD, 26.8224)
    tie, split, reason = _mirror_plan(structure, values, ("front_left.R_e", "rear_left.R_e",
                                                          "rear_right.R_e"), True)
    assert split is None and not tie
    assert "front_left.R_e varies but its mirror image front_right.R_e does not" in reason
    tie, split, reason = _mirror_plan(structure, values, ("front_left.R_e", "front_right.R_e",
                                                          "speed"), True)
    assert tie == {"front_right.R_e": "front_left.R_e"} and split is not None and reason == ""
    assert _mirror_plan(structure, values, ("front_left.R_e", "front_right.R_e"),
                        False)[2] == "mirror=False"
    # the track widths enter the mirror itself (the rear-right stroke): no split
    tie, split, reason = _mirror_plan(structure, values, ("front_left.R_e", "front_right.R_e",
                                                          "track_rear"), True)
    assert split is None and "the mirror map depends on them" in reason
    # fixed values that are not symmetric: no split, the reason names them
    asym = dict(values, **{"rear_right.k2": 1.1 * values["rear_right.k2"]})
    tie, split, reason = _mirror_plan(structure, asym, ("front_left.R_e", "front_right.R_e"),
                                      True)
    assert split is None and "rear_left.k2" in reason


def test_split_kernel_delay_graph_and_robust_path_equal_evaluate(monkeypatch):
    """The delayed vectors as the graph of the two halves' exponentials (what the compiled
    kernel runs; replayed here, the same instructions) against scipy's expm of the
    transformed model, and the indices with it, and with every design sent to the robust
    path, against evaluate."""
    import scipy.linalg

    from regenopt.batch import BatchEvaluator, _Replay

    car, road, ev = _batch("isotropic")
    d = _axle_designs(6, seed=23)
    P = np.vstack([d[k] for k in ev.varying])[ev._kernel_rows]
    out = ev._model(P)
    G, nu = _Replay(ev._delay_function)(P)
    assert (nu <= 0.5).all()
    n1 = ev.n1
    b1 = out[ev._mo["b1"]].reshape(ev._n_channels, n1, -1)
    dl = out[ev._mo["delays"]]
    for k in range(P.shape[1]):
        A11 = np.zeros((n1, n1))
        A11[ev._a11_at] = out[0][:, k]
        for t, (j, l) in enumerate(ev._delayed):
            ref = scipy.linalg.expm(A11 * (dl[l, k] - dl[j, k])) @ b1[j, :, k]
            got = G[t * n1:(t + 1) * n1, k]
            assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()
    monkeypatch.setattr(ev, "_delay", _Replay(ev._delay_function))
    _assert_rows_equal_evaluate(ev(d), car, road, d, range(6))
    monkeypatch.setattr(ev, "_delay", None)
    monkeypatch.setattr(BatchEvaluator, "RESIDUAL_TOLERANCE", -1.0)   # every design redone
    _assert_rows_equal_evaluate(ev(d), car, road, d, range(6))
