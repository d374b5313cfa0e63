"""Tests of regenopt.batch: batch evaluation against the per-design H2 analysis.

Reference values: ``regenopt.h2.evaluate`` per design (scipy Bartels-Stewart on the full model,
a second method for the covariance), Karnopp's closed form for the mean absorbed power
(k1 q / 2, DESIGN.md), and the eigenvalues of the numeric A for stability.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
import warnings

import numpy as np
import pytest

import regenopt as ro
from regenopt.batch import BatchEvaluator, batch_evaluate, batch_evaluate_objects
from regenopt.errors import ParameterError
from regenopt.model import assemble, model_parameters, model_structure

SPEED = ro.mph(60)
RNG_SEED = 20261214


def _car(**changes: float) -> ro.QuarterCar:
    return dataclasses.replace(ro.get_vehicle("zuo2013-midsize"), **changes)


def _check_against_evaluate(result, vehicle, suspension, road, speed, weighting, rtol=1e-9):
    """Compare every index of every design with ``regenopt.h2.evaluate``."""
    names = list(result.designs)
    for j in range(len(result)):
        d = {k: float(result.designs[k][j]) for k in names}
        car = dataclasses.replace(vehicle, **{k: v for k, v in d.items() if k in ("k2", "c1")})
        susp = dataclasses.replace(
            suspension, **{k: v for k, v in d.items() if k not in ("k2", "c1", "q")})
        ref = ro.evaluate(car, susp, road, speed, weighting=weighting).indices()
        for k, v in result.indices.items():
            # the CasADi form of the lift-off probability is 1 - erf(.): absolute 1e-16
            atol = 1e-15 if k == "liftoff_probability" else 0.0
            assert v[j] == pytest.approx(ref[k], rel=rtol, abs=atol), (k, j, d)
        assert set(result.indices) == {k for k, v in ref.items() if v is not None}


@pytest.mark.parametrize("weighting", ["iso2631", "zuo-nayfeh", None])
def test_transducer_with_L_J_cutoff_matches_evaluate(weighting):
    rng = np.random.default_rng(RNG_SEED)
    car = _car()
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)   # L = 2 mH, J = 3e-5 kg m^2
    road = ro.Road.iso8608_class("C", cutoff=0.6)
    n = 6
    designs = {
        "R_e": 10 ** rng.uniform(-1, 2, n),
        "M": 2 * np.pi / rng.uniform(5e-3, 20e-3, n),
        "k2": rng.uniform(1e4, 4e4, n),
        "c_0": rng.uniform(0, 800, n),
    }
    res = batch_evaluate_objects(car, tr, road, SPEED, designs, weighting=weighting)
    assert res.structure.inductance and res.structure.inerter and res.structure.road_cutoff
    assert res.stable.all()
    _check_against_evaluate(res, car, tr, road, SPEED, weighting)


@pytest.mark.parametrize("weighting", ["iso2631", "zuo-nayfeh", None])
def test_passive_damper_with_tyre_damping_cutoff_matches_evaluate(weighting):
    rng = np.random.default_rng(RNG_SEED + 1)
    car = _car(c1=150.0)
    road = ro.Road.iso8608_class("D", cutoff=1.2)
    n = 6
    designs = {"c": rng.uniform(300, 4000, n), "k2": rng.uniform(1e4, 4e4, n),
               "c1": rng.uniform(50, 400, n)}
    res = batch_evaluate_objects(car, ro.ViscousDamper(c=1388.0), road, SPEED, designs,
                                 weighting=weighting)
    assert res.structure.tyre_damping and res.structure.road_cutoff
    _check_against_evaluate(res, car, ro.ViscousDamper(c=1388.0), road, SPEED, weighting)


def test_ideal_transducer_without_inductance_or_inertia_matches_evaluate():
    # L = 0, J = 0: four vehicle states; the Zuo-Nayfeh filter has a real pole
    rng = np.random.default_rng(RNG_SEED + 4)
    car = _car()
    tr = dataclasses.replace(ro.get_transducer("ref-ballscrew").with_load(5.0), L=0.0, J=0.0)
    road = ro.Road.iso8608_class("B")
    designs = {"R_e": 10 ** rng.uniform(-1, 2, 5), "c_p": rng.uniform(50, 300, 5)}
    res = batch_evaluate_objects(car, tr, road, SPEED, designs, weighting="zuo-nayfeh")
    assert not res.structure.inductance and not res.structure.inerter
    _check_against_evaluate(res, car, tr, road, SPEED, "zuo-nayfeh")


def test_white_noise_feed_through_is_reported():
    # tyre damping with an inerter: the body acceleration has a white-noise feed-through
    car = _car(c1=100.0)
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    with pytest.raises(ro.ModelError, match=r"not available for this structure: output "
                                            r"'body_acceleration' has a direct feed-through"):
        batch_evaluate_objects(car, tr, road, SPEED, {"R_e": [1.0]})


def test_varying_road_intensity_matches_evaluate_at_each_speed():
    car = _car()
    tr = ro.get_transducer("ref-ballscrew").with_load(3.0)
    road = ro.Road.iso8608_class("C")
    speeds = np.array([5.0, 17.0, 26.8224, 40.0])
    q = np.array([road.intensity(v) for v in speeds])
    res = batch_evaluate_objects(car, tr, road, SPEED, {"q": q, "R_e": np.full(4, 3.0)})
    for j, v in enumerate(speeds):
        ref = ro.evaluate(car, tr, road, float(v)).indices()
        for k, val in res.indices.items():
            assert val[j] == pytest.approx(ref[k], rel=1e-9, abs=1e-15), (k, j)


def test_karnopp_mean_power_over_the_batch():
    # Karnopp: with white road velocity, c1 = 0 and omega0 = 0 the mean power absorbed by
    # the suspension is k1 q / 2 whatever the damping, spring, inductance and inertance.
    rng = np.random.default_rng(RNG_SEED + 2)
    car = _car()
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    n = 200
    designs = {"R_e": 10 ** rng.uniform(-1, 2, n), "M": 2 * np.pi / rng.uniform(5e-3, 20e-3, n),
               "k2": rng.uniform(1e4, 4e4, n), "c_0": rng.uniform(0, 800, n),
               "L": rng.uniform(1e-4, 5e-3, n), "J": rng.uniform(0, 1e-4, n)}
    res = batch_evaluate_objects(car, tr, road, SPEED, designs)
    expected = car.k1 * road.intensity(SPEED) / 2.0
    np.testing.assert_allclose(res.indices["power_mechanical_W"], expected, rtol=1e-9)
    parts = sum(res.indices[k] for k in ("power_electrical_W", "power_coil_loss_W",
                                         "power_parasitic_W", "power_passive_W"))
    np.testing.assert_allclose(parts, expected, rtol=1e-9)


def test_unstable_designs_are_flagged_with_inf_and_a_warning():
    car = _car()
    road = ro.Road.iso8608_class("C")
    structure = model_structure(car, ro.ViscousDamper(c=1388.0), road, "iso2631")
    values = model_parameters(car, ro.ViscousDamper(c=1388.0), road, SPEED)
    c = np.array([1388.0, -50.0, 900.0, 2000.0])
    k2 = np.array([20053.0, 20053.0, -30000.0, 15000.0])
    with pytest.warns(RuntimeWarning, match=r"2 of 4 designs are not asymptotically stable "
                                            r"\(first: design 1, c=-50"):
        res = batch_evaluate(structure, values, {"c": c, "k2": k2})
    assert res.stable.tolist() == [True, False, False, True]
    for k, v in res.indices.items():
        assert np.all(np.isinf(v[~res.stable])), k
        assert np.all(np.isfinite(v[res.stable])), k
    ref = ro.evaluate(dataclasses.replace(car, k2=15000.0), ro.ViscousDamper(c=2000.0), road,
                      SPEED).indices()
    for k, v in res.indices.items():
        assert v[3] == pytest.approx(ref[k], rel=1e-9, abs=1e-15)


def test_stability_flag_agrees_with_eigenvalues():
    rng = np.random.default_rng(RNG_SEED + 3)
    car = _car()
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    structure = model_structure(car, tr, road, "iso2631")
    values = model_parameters(car, tr, road, SPEED)
    n = 40
    designs = {"c_0": rng.uniform(-2500, 500, n), "k2": rng.uniform(-2e4, 4e4, n)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = batch_evaluate(structure, values, designs)
    expected = []
    for j in range(n):
        v = dict(values, c_0=designs["c_0"][j], k2=designs["k2"][j])
        eig = np.linalg.eigvals(assemble(structure, v).A)
        expected.append(bool(eig.real.max() < 0))
    assert 5 < sum(expected) < n - 5          # the sample has both kinds
    assert res.stable.tolist() == expected


@pytest.fixture(scope="module")
def transducer_setup():
    car = _car()
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    return model_structure(car, tr, road, "iso2631"), model_parameters(car, tr, road, SPEED)


@pytest.fixture(scope="module")
def load_evaluator(transducer_setup):
    """The reference transducer model with the load resistance R_e varying."""
    return BatchEvaluator(*transducer_setup, ("R_e",))


def test_result_is_read_only_and_labelled(load_evaluator):
    res = load_evaluator({"R_e": [1.0, 10.0]})
    assert len(res) == 2
    with pytest.raises(ValueError):
        res.indices["power_electrical_W"][0] = 0.0
    with pytest.raises(ValueError):
        res.designs["R_e"][0] = 0.0
    assert res.units["power_electrical_W"] == "W"
    assert res.design(1)["R_e"] == 10.0 and res.design(1)["stable"] is True
    assert res.fixed["M"] == pytest.approx(2 * math.pi / 0.010)
    with pytest.raises(ParameterError, match="index 'power' is not in this result"):
        res.index("power")
    again = pickle.loads(pickle.dumps(res))
    np.testing.assert_array_equal(again.indices["stroke_rms_m"], res.indices["stroke_rms_m"])


def test_fallback_path_agrees_with_fast_path(load_evaluator, monkeypatch):
    # the robust path (pivoted elimination per design) is what a design with a large residual
    # gets; force it for all designs and compare with the fast path (a second method)
    designs = {"R_e": np.geomspace(0.1, 100.0, 9)}
    fast = load_evaluator(designs)
    monkeypatch.setattr(load_evaluator, "RESIDUAL_TOLERANCE", -1.0)
    robust = load_evaluator(designs)
    for k in fast.indices:
        np.testing.assert_allclose(robust.indices[k], fast.indices[k], rtol=1e-10, atol=1e-16)


def test_evaluator_is_reusable_across_batch_sizes(load_evaluator):
    ev = load_evaluator
    one = ev({"R_e": [4.0]})
    many = ev({"R_e": np.linspace(1.0, 10.0, 7)})
    assert many.indices["power_electrical_W"][2] == pytest.approx(
        one.indices["power_electrical_W"][0], rel=1e-12)




def test_mismatched_lengths_are_an_error(transducer_setup):
    structure, values = transducer_setup
    with pytest.raises(ParameterError, match=r"equal lengths; got R_e: 3, M: 2"):
        batch_evaluate(structure, values, {"R_e": [1.0, 2.0, 3.0], "M": [600.0, 700.0]})


def test_unknown_parameter_is_an_error(transducer_setup, load_evaluator):
    structure, values = transducer_setup
    with pytest.raises(ParameterError, match=r"unknown design parameter 'lead'.*allowed: .*R_e"):
        batch_evaluate(structure, values, {"lead": [0.01]})
    with pytest.raises(ParameterError, match=r"unknown design parameter 'c'"):
        batch_evaluate(structure, values, {"c": [1000.0]})   # a damper's, not a transducer's
    ev = load_evaluator
    with pytest.raises(ParameterError, match=r"unknown design parameter 'k2'; this evaluator "
                                             r"varies: R_e"):
        ev({"R_e": [1.0], "k2": [2e4]})
    with pytest.raises(ParameterError, match=r"designs has no values for R_e"):
        ev({})


def test_bad_values_are_errors(transducer_setup):
    structure, values = transducer_setup
    with pytest.raises(ParameterError, match=r"design values of R_e must be finite; got nan at "
                                             r"design 1"):
        batch_evaluate(structure, values, {"R_e": [1.0, math.nan]})
    with pytest.raises(ParameterError, match=r"non-empty 1-D array; got shape \(2, 2\)"):
        batch_evaluate(structure, values, {"R_e": [[1.0, 2.0], [3.0, 4.0]]})
    with pytest.raises(ParameterError, match=r"design 0 \(L=0\) gives a non-finite model"):
        batch_evaluate(structure, values, {"L": [0.0]})
    with pytest.raises(ParameterError, match="at least one parameter"):
        batch_evaluate(structure, values, {})


def test_benchmark_script_smoke(tmp_path, capsys):
    from studies.benchmarks import batch_vs_control

    out = tmp_path / "benchmarks.md"
    assert batch_vs_control.main(["--sizes", "30", "--control-designs", "2", "--repeats", "1",
                                  "--check", "40", "--out", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("## Batch evaluation vs python-control")
    assert "| `BatchEvaluator`, compiled kernel, N = 30 |" in text and "control.norm" in text
    assert "verdicts (stable, too stiff) differing from it: compiled 0, replay 0" in text
    agreement = float(text.split("on the timed designs: ")[1].split(";")[0])
    assert agreement < 1e-8          # batch comfort index vs python-control's H2 norm


# --- the half car (two delayed noise channels, two comfort filters, per-axle parameters) --
#
# Reference: regenopt.h2.evaluate per design (scipy expm for the exact delay term and
# Bartels-Stewart on the full 26-state model). That reference itself carries an error of up to
# ~2e-10 relative in the covariance on these unbalanced models (measured against
# Bartels-Stewart on the balanced model, which the batch matches to 7e-13), amplified about
# tenfold in the lift-off probability (d ln P / d ln sigma = x^2 ~ 11 at P ~ 1e-3).

HALF_SPEEDS = (12.0, ro.mph(60))


def _half_setup(weighting="iso2631", **car_changes):
    car = dataclasses.replace(ro.get_vehicle("zuo2013-half-car"), **car_changes)
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    structure = model_structure(car, tr, road, weighting)
    values = model_parameters(car, tr, road, HALF_SPEEDS[1])
    return car, tr, road, structure, values


def _half_reference(car, tr, road, speed, d, j):
    front = dataclasses.replace(car.front, k2=float(d["front.k2"][j]))
    rear = dataclasses.replace(car.rear, k2=float(d["rear.k2"][j]))
    susp = {"front": dataclasses.replace(tr, R_e=float(d["front.R_e"][j])),
            "rear": dataclasses.replace(tr, R_e=float(d["rear.R_e"][j]))}
    return ro.evaluate(dataclasses.replace(car, front=front, rear=rear), susp, road,
                       speed).flat()


@pytest.fixture(scope="module")
def half_car_evaluator():
    """Half car with per-axle R_e and k2 varying, and the speed and q (so the delay too)."""
    car, tr, road, structure, values = _half_setup()
    ev = BatchEvaluator(structure, values, ("front.R_e", "rear.R_e", "front.k2", "rear.k2",
                                            "speed", "q"))
    return car, tr, road, ev


def test_half_car_matches_evaluate_at_two_speeds(half_car_evaluator):
    car, tr, road, ev = half_car_evaluator
    rng = np.random.default_rng(RNG_SEED + 10)
    n = 20
    d = {"front.R_e": 10 ** rng.uniform(-1, 2, 2 * n), "rear.R_e": 10 ** rng.uniform(-1, 2, 2 * n),
         "front.k2": rng.uniform(1e4, 4e4, 2 * n), "rear.k2": rng.uniform(1e4, 4e4, 2 * n),
         "speed": np.repeat(HALF_SPEEDS, n)}
    d["q"] = np.array([road.intensity(v) for v in d["speed"]])
    res = ev(d)
    assert res.stable.all() and not res.too_stiff.any()
    assert "driver.comfort_weighted_rms_m_s2" in res.indices
    assert res.units["pitch_accel_rms_rad_s2"] == "rad/s^2"
    for j in range(2 * n):
        ref = _half_reference(car, tr, road, float(d["speed"][j]), d, j)
        assert set(res.indices) == {k for k, v in ref.items() if v is not None}
        for k, v in res.indices.items():
            rtol = 5e-9 if k.endswith("liftoff_probability") else 1e-9
            assert v[j] == pytest.approx(ref[k], rel=rtol, abs=1e-15), (k, j)


def test_half_car_comfort_filters_with_the_seat_moving_equal_evaluate():
    """The filter block from the bilinear forms c_f (A11 + λ I)⁻¹ v (module Notes: the
    elimination of A11ᵀ + λ I on the rows c_f of the CG's and the seat's accelerations, which
    change with the seat's position) against regenopt.h2.evaluate with the seat moved: the
    comfort indices at the CG and at the seat and every other index, to 1e-9."""
    car, tr, road, structure, values = _half_setup()
    ev = BatchEvaluator(structure, values, ("driver.x", "rear.R_e", "front.k2"))
    rng = np.random.default_rng(RNG_SEED + 15)
    n = 8
    d = {"driver.x": rng.uniform(-1.5, 1.2, n), "rear.R_e": 10 ** rng.uniform(-1, 2, n),
         "front.k2": rng.uniform(1e4, 4e4, n)}
    res = ev(d)
    assert res.stable.all()
    seat = res.indices["driver.comfort_weighted_rms_m_s2"]
    assert np.ptp(seat) > 0.05 * np.mean(seat)     # the seat's comfort does change
    for j in range(n):
        moved = dataclasses.replace(car, points=(("driver", float(d["driver.x"][j])),),
                                    front=dataclasses.replace(car.front,
                                                              k2=float(d["front.k2"][j])))
        susp = {"front": tr, "rear": dataclasses.replace(tr, R_e=float(d["rear.R_e"][j]))}
        ref = ro.evaluate(moved, susp, road, HALF_SPEEDS[1]).flat()
        for k, v in res.indices.items():
            rtol = 5e-9 if k.endswith("liftoff_probability") else 1e-9
            assert v[j] == pytest.approx(ref[k], rel=rtol, abs=1e-15), (k, j)


def _delay_reference(ev, d):
    """e^{A11 τ} b1 per design by scipy.linalg.expm on the numeric model (n1 · count, N)."""
    import scipy.linalg

    P = np.vstack([np.asarray(d[k], dtype=float) for k in ev.varying])
    out = ev._model(P)
    n1, N = ev.n1, P.shape[1]
    b1 = out[ev._mo["b1"]].reshape(ev._n_channels, n1, N)
    dl = out[ev._mo["delays"]]
    ref = np.empty((n1 * len(ev._delayed), N))
    for k in range(N):
        A11 = np.zeros((n1, n1))
        A11[ev._a11_at] = out[0][:, k]
        for t, (j, l) in enumerate(ev._delayed):
            tau = dl[l, k] - dl[j, k]
            ref[t * n1:(t + 1) * n1, k] = scipy.linalg.expm(A11 * tau) @ b1[j, :, k]
    return P, out, ref


def test_half_car_delay_graph_equals_scipy_expm_and_hands_over_what_it_does_not_cover(
        half_car_evaluator, monkeypatch):
    # the kernel of e^{A11 τ} b1 (compiled with the rest where a compiler is; replayed here:
    # the same graphs, the squarings in a numpy loop) against scipy.linalg.expm per design;
    # the last design (2 m/s,
    # R_e = 100 Ohm: ‖D⁻¹ A11 D τ‖₁ ~ 7e4) needs more squarings than the graph holds and is
    # handed to numpy (lyapunov.expm_times_batch)
    from regenopt import lyapunov
    from regenopt.batch import _Replay

    car, tr, road, ev = half_car_evaluator
    rng = np.random.default_rng(RNG_SEED + 11)
    n = 12
    d = {"front.R_e": np.append(10 ** rng.uniform(-1, 2, n), 100.0),
         "rear.R_e": np.append(10 ** rng.uniform(-1, 2, n), 100.0),
         "front.k2": np.append(rng.uniform(1e4, 4e4, n), 2e4),
         "rear.k2": np.append(rng.uniform(1e4, 4e4, n), 2e4),
         "speed": np.append(rng.uniform(5.0, 40.0, n), 2.0)}
    d["q"] = np.array([road.intensity(v) for v in d["speed"]])
    P, out, ref = _delay_reference(ev, d)
    graph = ev._delay_function.replay(_Replay)
    G, nu = graph(P)
    target = lyapunov.PADE7_TARGET            # the kernel's degree-7 approximant
    assert (nu[:, :n] <= target).all() and (nu[:, n] > target).all()
    scale = np.abs(ref).max(axis=0)
    assert np.max(np.abs(G[:, :n] - ref[:, :n]) / scale[:n]) < 1e-10
    monkeypatch.setattr(ev, "_delay", graph)
    with_graph = ev._delayed_vectors(out, d, P)
    assert np.max(np.abs(with_graph - ref) / scale) < 1e-10
    monkeypatch.setattr(ev, "_delay", None)
    numpy_only = ev._delayed_vectors(out, d, P)
    assert np.max(np.abs(numpy_only - ref) / scale) < 1e-10
    np.testing.assert_array_equal(with_graph[:, n], numpy_only[:, n])   # handed over


def test_half_car_indices_with_the_delay_graph_equal_evaluate(half_car_evaluator, monkeypatch):
    from regenopt.batch import _Replay

    car, tr, road, ev = half_car_evaluator
    rng = np.random.default_rng(RNG_SEED + 12)
    n = 6
    d = {"front.R_e": 10 ** rng.uniform(-1, 2, n), "rear.R_e": 10 ** rng.uniform(-1, 2, n),
         "front.k2": rng.uniform(1e4, 4e4, n), "rear.k2": rng.uniform(1e4, 4e4, n),
         "speed": rng.uniform(8.0, 35.0, n)}
    d["q"] = np.array([road.intensity(v) for v in d["speed"]])
    monkeypatch.setattr(ev, "_delay", ev._delay_function.replay(_Replay))
    res = ev(d)
    assert res.stable.all()
    for j in range(n):
        ref = _half_reference(car, tr, road, float(d["speed"][j]), d, j)
        for k, v in res.indices.items():
            rtol = 5e-9 if k.endswith("liftoff_probability") else 1e-9
            assert v[j] == pytest.approx(ref[k], rel=rtol, abs=1e-15), (k, j)


def test_expm_times_casadi_against_scipy_and_its_squaring_count():
    # one symbolic design, numeric values substituted: e^{A τ} b against scipy.linalg.expm;
    # nu = ‖A τ‖₁ / 2^s <= 0.5 with s = ceil(log2(‖A τ‖₁ / 0.5)) where the graph has enough
    # squarings (then s is that of expm_times_batch), > 0.5 where it has not
    import casadi as ca
    import scipy.linalg

    from regenopt import lyapunov

    sys_ = ro.build_model(ro.get_vehicle("zuo2013-half-car"),
                          ro.get_transducer("ref-ballscrew").with_load(5.0),
                          ro.Road.iso8608_class("C"), 15.0)
    A = np.asarray(sys_.A)[:10, :10]
    b = np.asarray(sys_.B)[:10, 0]
    As, ts, bs = ca.SX.sym("A", 10, 10), ca.SX.sym("t"), ca.SX.sym("b", 10)
    g, nu = lyapunov.expm_times_casadi(As, ts, bs, np.ones(10), 8)
    f = ca.Function("f", [ca.vec(As), ts, bs], [g, nu])
    for tau in (1e-6, 1e-3, 0.02, 0.05):
        norm = np.abs(A * tau).sum(axis=0).max()
        got, got_nu = (np.asarray(x).ravel() for x in f(ca.vec(ca.DM(A)), tau, b))
        s = lyapunov.squarings_for(norm)
        ref = scipy.linalg.expm(A * tau) @ b
        if s <= 8:
            assert got_nu[0] == pytest.approx(norm / 2.0 ** s, rel=1e-14)
            assert np.max(np.abs(got - ref)) <= 1e-11 * np.max(np.abs(ref)), tau
        else:
            assert got_nu[0] == pytest.approx(norm / 2.0 ** 8, rel=1e-14) and got_nu[0] > 0.5


def test_half_car_robust_path_agrees_with_fast_path(half_car_evaluator, monkeypatch):
    # the robust path (regenopt.lyapunov per design, scipy expm) against the fast path
    # (batched Padé expm, block elimination)
    _, _, road, ev = half_car_evaluator
    d = {"front.R_e": np.geomspace(0.1, 100.0, 5), "rear.R_e": np.geomspace(100.0, 0.1, 5),
         "front.k2": np.full(5, 2.2e4), "rear.k2": np.linspace(1.5e4, 3e4, 5),
         "speed": np.linspace(8.0, 35.0, 5)}
    d["q"] = np.array([road.intensity(v) for v in d["speed"]])
    fast = ev(d)
    monkeypatch.setattr(ev, "RESIDUAL_TOLERANCE", -1.0)
    robust = ev(d)
    for k in fast.indices:
        np.testing.assert_allclose(robust.indices[k], fast.indices[k], rtol=5e-9, atol=1e-16,
                                   err_msg=k)


def test_instruction_breakdown_adds_up_to_the_graph_that_runs(half_car_evaluator,
                                                              load_evaluator, tmp_path,
                                                              monkeypatch):
    # the parts, counted cumulatively, against the instruction count of the graph that runs
    # (a second count: CasADi's own n_instructions of the function compiled or replayed, its
    # outputs included): within 1 % (the half car: 30 292 against 30 190 + 50 outputs with
    # the delay's filter part; the parts' own cse finds a few sums less)
    from regenopt import batch
    from regenopt.errors import ModelError

    for ev in (half_car_evaluator[3], load_evaluator):
        parts = ev.instruction_breakdown()
        total = parts.pop("total")
        assert total == ev.n_instructions
        assert set(parts) <= set(BatchEvaluator.GRAPH_PARTS)
        assert all(v > 0 for v in parts.values()), parts
        assert sum(parts.values()) == pytest.approx(total, rel=1e-2)
    assert set(half_car_evaluator[3].instruction_breakdown()) == {*BatchEvaluator.GRAPH_PARTS,
                                                                  "total"}
    assert "g2" not in load_evaluator.instruction_breakdown()      # no delayed input
    # an evaluator from the graph cache has no parts: one clear error
    monkeypatch.setenv("REGENOPT_CACHE_DIR", str(tmp_path))
    structure, values = load_evaluator.structure, {**load_evaluator.fixed, "R_e": 5.0}
    batch.cached_evaluator(structure, values, ("R_e",))
    batch._EVALUATORS.clear()
    loaded = batch.cached_evaluator(structure, values, ("R_e",))
    assert loaded.metadata["graph"].startswith("cached ")
    with pytest.raises(ModelError, match="instruction_breakdown needs an evaluator built"):
        loaded.instruction_breakdown()


def test_half_car_at_dynamic_index_one_equals_two_quarter_car_batches():
    # I_pitch = m_body a b: the corners decouple into quarter cars with body masses
    # m_body b/(a+b) (front) and m_body a/(a+b) (rear), whatever the delay
    hc = ro.get_vehicle("zuo2013-half-car")
    car, tr, road, structure, values = _half_setup(I_pitch=hc.m_body * hc.a * hc.b)
    rng = np.random.default_rng(RNG_SEED + 11)
    n = 8
    d = {"front.R_e": 10 ** rng.uniform(-1, 2, n), "rear.R_e": 10 ** rng.uniform(-1, 2, n),
         "front.k2": rng.uniform(1e4, 4e4, n), "rear.k2": rng.uniform(1e4, 4e4, n)}
    half = batch_evaluate(structure, values, d)
    for corner, quarter in car.equivalent_quarter_cars().items():
        q_res = batch_evaluate_objects(quarter, tr, road, HALF_SPEEDS[1],
                                       {"R_e": d[f"{corner}.R_e"], "k2": d[f"{corner}.k2"]})
        compared = 0
        for k, v in q_res.indices.items():
            if k == "comfort_weighted_rms_m_s2":
                continue   # the half car's comfort is at the CG and the seat, not per corner
            np.testing.assert_allclose(half.indices[f"{corner}.{k}"], v, rtol=1e-9, atol=1e-15,
                                       err_msg=f"{corner}.{k}")
            compared += 1
        assert compared >= 15
        # decoupled corners: Karnopp's k1 q/2 per wheel
        np.testing.assert_allclose(half.indices[f"{corner}.power_mechanical_W"],
                                   quarter.k1 * values["q"] / 2, rtol=1e-9)


# --- one stability rule: the verdict of regenopt.lyapunov.stability --------------------------

def _undamped_quarter_car():
    car = _car()
    road = ro.Road.iso8608_class("C")
    damper = ro.ViscousDamper(c=1388.0)
    return (model_structure(car, damper, road, "iso2631"),
            model_parameters(car, damper, road, SPEED))


def test_stability_verdict_is_lyapunovs_just_inside_and_outside_the_margin():
    # a quarter car with damping c -> 0 has modes of damping ratio ~ c / 5e3: find the c at
    # which the least-damped mode's ratio is STABILITY_MARGIN (bisection on the verdict of
    # regenopt.lyapunov.stability itself) and evaluate designs just either side of it
    from regenopt import lyapunov

    structure, values = _undamped_quarter_car()

    def ratio(c):
        return lyapunov.stability(assemble(structure, dict(values, c=c)).A).damping_ratio

    lo, hi = 1e-9, 1e-4
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ratio(mid) <= lyapunov.STABILITY_MARGIN else (lo, mid)
    c_star = hi
    assert ratio(c_star * 1.1) > lyapunov.STABILITY_MARGIN > ratio(c_star / 1.1)
    c = c_star * np.array([1e-3, 0.5, 0.99, 0.999, 1.001, 1.01, 2.0, 1e3, 1e6, 1.0, -1.0])
    c = np.append(c, [0.0, -c_star, 1388.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = batch_evaluate(structure, values, {"c": c})
    expected = [lyapunov.stability(assemble(structure, dict(values, c=float(x))).A).stable
                for x in c]
    assert res.stable.tolist() == expected
    assert expected[:4] == [False] * 4 and expected[4:9] == [True] * 5
    for k, v in res.indices.items():
        assert np.all(np.isinf(v[~res.stable])), k
        assert np.all(np.isfinite(v[res.stable])), k


def test_stability_verdict_is_lyapunovs_near_the_margin_on_the_half_car():
    from regenopt import lyapunov

    car = ro.get_vehicle("zuo2013-half-car")
    road = ro.Road.iso8608_class("C")
    damper = ro.ViscousDamper(c=1388.0)
    structure = model_structure(car, damper, road, "iso2631")
    values = model_parameters(car, damper, road, SPEED)
    c = np.array([-1e-3, 0.0, 1e-9, 1e-7, 1e-6, 1e-5, 1e-3, 1.0, 1388.0])
    designs = {"front.c": c, "rear.c": c[::-1].copy()}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = batch_evaluate(structure, values, designs)
    expected = [lyapunov.stability(assemble(structure, dict(
        values, **{"front.c": float(a), "rear.c": float(b)})).A).stable
        for a, b in zip(designs["front.c"], designs["rear.c"])]
    assert res.stable.tolist() == expected
    assert 0 < sum(expected) < len(c)


def test_over_stiff_designs_are_refused_like_check_stable():
    # a coil inductance of 1e-17 H puts the current's pole near 1e17 1/s: the eigenvalue
    # spread exceeds regenopt.lyapunov.SPREAD_LIMIT, which evaluate refuses
    from regenopt import lyapunov

    car = _car()
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    structure = model_structure(car, tr, road, "iso2631")
    values = model_parameters(car, tr, road, SPEED)
    L = np.array([2e-3, 1e-17, 1e-4])
    with pytest.warns(RuntimeWarning, match=r"1 of 3 designs are too stiff for double "
                                            r"precision .*first: design 1, L=1e-17"):
        res = batch_evaluate(structure, values, {"L": L})
    assert res.too_stiff.tolist() == [False, True, False]
    assert res.stable.tolist() == [True, True, True]
    for k, v in res.indices.items():
        assert np.isinf(v[1]) and np.isfinite(v[[0, 2]]).all(), k
    verdict = lyapunov.stability(assemble(structure, dict(values, L=1e-17)).A)
    assert verdict.stable and verdict.spread > lyapunov.SPREAD_LIMIT
    with pytest.raises(ro.ModelError, match="too stiff"):
        ro.evaluate(car, dataclasses.replace(tr, L=1e-17), road, SPEED)
    # between SPREAD_WARN and SPREAD_LIMIT: evaluated, with the warning of check_stable
    assert lyapunov.SPREAD_WARN < lyapunov.stability(
        assemble(structure, dict(values, L=1e-13)).A).spread < lyapunov.SPREAD_LIMIT
    with pytest.warns(RuntimeWarning, match=r"1 of 2 designs are very stiff"):
        res = batch_evaluate(structure, values, {"L": [2e-3, 1e-13]})
    assert not res.too_stiff.any() and np.isfinite(res.indices["power_electrical_W"]).all()


@pytest.mark.slow
def test_half_car_benchmark_script_smoke(tmp_path):
    from studies.benchmarks import half_car_evaluate

    out = tmp_path / "benchmarks.md"
    assert half_car_evaluate.main(["--calls", "1", "--repeats", "1", "--sizes", "20",
                                   "--no-compiled", "--out", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("## Half car: evaluate and batch")
    assert "BLAS threads: 1" in text
    assert '| batch, half car, numpy replay (`backend="replay"`), N = 20' in text
    agreement = float(text.split("lift-off probability excluded): ")[1].split()[0].rstrip("."))
    assert agreement < 1e-9          # half-car batch vs regenopt.evaluate
    # the instructions by part: the main graph's parts add up to the whole design with the
    # delay kernel's
    rows = [line.split(" | ") for line in text.splitlines() if line.startswith(("| main: ",
                                                                                 "| delay: "))]
    whole = next(line for line in text.splitlines() if line.startswith("| whole design |"))
    assert len(rows) == 13
    parts = sum(float(r[1]) for r in rows)
    assert parts == pytest.approx(float(whole.split(" | ")[1]), rel=1e-2)


def test_expm_times_batch_of_several_vectors_equals_one_vector_at_a_time():
    # the full car's common and difference tracks share one exponential: e^{Aτ} [b_1 b_2]
    # against e^{Aτ} b_1 and e^{Aτ} b_2 (the same approximant) and scipy.linalg.expm
    import scipy.linalg

    from regenopt import lyapunov

    sys_ = ro.build_model(ro.get_vehicle("zuo2013-full-car"),
                          ro.get_transducer("ref-ballscrew").with_load(5.0),
                          ro.Road.iso8608_class("C"), 20.0)
    n1 = 22
    A = np.asarray(sys_.A)[:n1, :n1]
    A = A[None] * np.array([1.0, 0.7, 0.4])[:, None, None]
    tau = np.array([0.13, 0.13, 0.3])
    b = np.asarray(sys_.B)[:n1, :2][None].repeat(3, axis=0)
    scale = np.ones(n1)
    both = lyapunov.expm_times_batch(A, tau, b, scale)
    for k in range(2):
        one = lyapunov.expm_times_batch(A, tau, b[:, :, k], scale)
        assert np.max(np.abs(both[:, :, k] - one)) <= 1e-13 * np.max(np.abs(one))   # rounding
        for j in range(3):
            ref = scipy.linalg.expm(A[j] * tau[j]) @ b[j, :, k]
            assert np.max(np.abs(both[j, :, k] - ref)) <= 1e-10 * np.max(np.abs(ref))


def test_reciprocal_of_the_eliminations_stays_a_factor_and_is_one_over_y():
    # CasADi rewrites x * (1/y) into x / y; the eliminations' reciprocal must stay one
    # division per pivot, and be 1/y to the last bit (numpy's division the reference)
    import casadi as ca

    from regenopt import lyapunov

    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    inv = lyapunov.reciprocal_casadi(y)
    f = ca.Function("f", [x, y], [x * inv, 3.0 * inv])
    ops = [f.instruction_id(k) for k in range(f.n_instructions())]
    assert ops.count(ca.OP_DIV) == 1 and ops.count(ca.OP_MUL) == 3
    ys = np.concatenate([10 ** np.random.default_rng(5).uniform(-300, 300, 1000), [-3.0, 7.0]])
    got = np.array(ca.Function("r", [y], [lyapunov.reciprocal_casadi(y)]).map(ys.size)(ys))
    np.testing.assert_array_equal(got.ravel(), 1.0 / ys)
