"""The active bound on the full car: several noise sources in the Padé preview plant, four
actuators, and ``regenopt bound --vehicle zuo2013-full-car``.

References: the exact wheelbase-delay covariance of regenopt.lyapunov (checked against
frequency-domain quadrature of the four-input cross-spectrum in tests/test_full_car.py); the
half-car bound of each half of a symmetric car on correlated tracks (the full car moves as
two of them, tests/test_full_car.py); the passive full car of regenopt.evaluate; a closed
loop with the exact delay built here by hand (plant, preview filter and gain) and analysed by
regenopt.h2; the closed-form exact preview optimum against Padé bounds of growing order.
"""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

import regenopt as ro
from regenopt import lmi
from regenopt.cli import main
from regenopt.errors import ModelError, ParameterError
from regenopt.model import NoiseInputs, assemble, model_parameters, model_structure
from regenopt.vehicles import FULL_CAR_CORNERS

CAR = ro.get_vehicle("zuo2013-full-car")            # isotropic tracks
CORRELATED = dataclasses.replace(CAR, road_tracks="correlated")
ROAD = ro.Road.iso8608_class("C")
SPEED = ro.mph(60)
SWEEP = dict(handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)   # the CLI's defaults


def _weighted(indices, forces, weights, scales=lmi.ObjectiveScales()):
    """E[zᵀz] from RMS values, written out from the definition of FullCarWeights (not by
    lmi.performance_matrices): comfort at each location, handling, stroke, force per corner."""
    J = sum(w * (indices[f"{loc}.comfort_weighted_rms_m_s2" if loc != "cg" else
                         "comfort_weighted_rms_m_s2"] / scales.comfort) ** 2
            for loc, w in weights.comfort)
    for c, w in weights.handling:
        J += w * (indices[f"{c}.handling_rms"] / scales.handling) ** 2
    for c, w in weights.stroke:
        J += w * (indices[f"{c}.stroke_rms_m"] / scales.stroke) ** 2
    for c, w in weights.force:
        J += w * (forces[c] / scales.force) ** 2
    return J


# --- the preview plant with several sources --------------------------------------------------

def test_preview_plant_drives_each_source_and_restore_delay_inverts_it():
    system = ro.build_model(CAR, ro.ViscousDamper(c=1388.0), ROAD, SPEED)
    assert system.noise.sources == (0, 1, 0, 1)          # common, difference per axle
    preview = lmi.preview_plant(system, 6)
    assert preview.noise.channels == ("front.w_common", "front.w_difference")
    assert preview.noise.sources == (0, 1) and len(preview.states) == len(system.states) + 12
    info = preview.metadata["delay_preview"]
    assert info["drivers"] == {"rear.w_common": "front.w_common",
                               "rear.w_difference": "front.w_difference"}
    back = lmi.restore_delay(preview)
    assert back.noise == system.noise
    X, Xb = ro.covariance(system), ro.covariance(back)
    n = len(system.states)
    assert np.max(np.abs(Xb[:n, :n] - X)) <= 1e-12 * np.max(np.abs(X))
    # the Padé error of the passive car falls with the order (measured 3e-6 at N = 8)
    errors = [r["max_rel_error"] for r in lmi.pade_error(system, [2, 4, 6, 8])]
    assert errors == sorted(errors, reverse=True) and errors[-1] < 1e-5


@pytest.mark.parametrize("intensity", [((1.0, 0.6), (0.6, 1.0)), ((1.0, 1.0), (1.0, 1.0))])
def test_preview_plant_keeps_a_correlated_or_rank_deficient_source_intensity(intensity):
    """The source intensity is kept on the white channels; the Padé covariance converges to
    the exact delay covariance of regenopt.lyapunov with that intensity."""
    base = ro.build_model(CAR, ro.ViscousDamper(c=1388.0), ROAD, SPEED)
    system = dataclasses.replace(base, noise=dataclasses.replace(base.noise,
                                                                 intensity=intensity))
    exact = ro.indices_from_covariance(system, ro.covariance(system))
    preview = lmi.preview_plant(system, 10)
    assert preview.noise.intensity == intensity
    approx = ro.indices_from_covariance(preview, ro.covariance(preview))
    for key in ("driver.comfort_weighted_rms_m_s2", "rear_right.handling_rms",
                "roll_accel_rms_rad_s2", "rear_left.stroke_rms_m"):
        assert approx[key] == pytest.approx(exact[key], rel=1e-5), key
    assert lmi.restore_delay(preview).noise == system.noise


def test_source_with_delayed_channels_only_is_refused():
    system = ro.build_model(CAR, ro.ViscousDamper(c=1388.0), ROAD, SPEED)
    odd = dataclasses.replace(system, noise=NoiseInputs(
        channels=system.noise.channels, sources=(0, 1, 0, 2),
        delays=system.noise.delays, intensity=((1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0))))
    with pytest.raises(ModelError, match=r"channel 'rear.w_difference' has none"):
        lmi.preview_plant(odd, 4)


def test_exact_preview_objective_factors_the_source_intensity():
    """Two sources with intensity [[1, 1], [1, 1]] are one source: the closed form must give
    the same optimum as the model whose four channels all come from source 0."""
    plant0 = lmi.restore_delay(lmi.active_plant(CAR, ROAD, SPEED, pade_order=0))
    assert plant0.noise.delayed and plant0.noise.sources == (0, 1, 0, 1)
    rank1 = dataclasses.replace(plant0, noise=dataclasses.replace(
        plant0.noise, intensity=((1.0, 1.0), (1.0, 1.0))))
    one = dataclasses.replace(plant0, noise=NoiseInputs(
        channels=plant0.noise.channels, sources=(0, 0, 0, 0), delays=plant0.noise.delays,
        intensity=((1.0,),)))
    w = lmi.full_car_weight_sweep(3, **SWEEP)[1]
    a = lmi.exact_preview_objective(lmi.preview_plant(rank1, 2), w)
    b = lmi.exact_preview_objective(lmi.preview_plant(one, 2), w)
    assert a["objective_preview"] == pytest.approx(b["objective_preview"], rel=1e-10)
    assert a["objective_no_preview"] == pytest.approx(b["objective_no_preview"], rel=1e-10)


# --- weights ---------------------------------------------------------------------------------

def test_full_car_weights_per_corner_and_checked():
    w = lmi.FullCarWeights(comfort={"driver": 1.0}, handling={"front_left": 2.0}, force=0.1)
    d = w.as_dict()
    assert d["front_left.handling"] == 2.0 and d["rear_right.handling"] == 0.0
    assert d["rear_right.force"] == 0.1 and d["driver.comfort"] == 1.0
    with pytest.raises(ParameterError, match=r"corners are front_left, .*; got 'front'"):
        lmi.FullCarWeights(handling={"front": 1.0})
    sweep = lmi.full_car_weight_sweep(2, **SWEEP)
    assert all(isinstance(s, lmi.FullCarWeights) for s in sweep)
    assert {c for c, _ in sweep[0].stroke} == set(FULL_CAR_CORNERS)
    plant = lmi.active_plant(CAR, ROAD, SPEED, pade_order=2)
    with pytest.raises(ParameterError, match=r"weights are a FullCarWeights.*got HalfCarWeights"):
        lmi.performance_matrices(plant, lmi.HalfCarWeights(handling=1.0, force=0.01))
    with pytest.raises(ParameterError, match=r"method='riccati' solves the unconstrained"):
        lmi.h2_state_feedback(plant, sweep[0], force_rms_max=500.0, method="riccati")


# --- checks of the bound ---------------------------------------------------------------------

def test_correlated_symmetric_full_car_bound_is_two_half_car_bounds():
    """(a) L = R road, equal sides, no anti-roll bars: the full car moves as two half cars
    of half the mass and pitch inertia (tests/test_full_car.py), and its bound with comfort
    at the CG (x = y = 0, where roll does not act) is twice the half car's at half the
    comfort weight, the same Padé order on both (the same delay). By symmetry and convexity
    the optimal gain is symmetric, so the bounds are equal, not only ordered. Tolerances: two
    Riccati solves of different models (54 and 36 states at N = 4), measured 1e-12 on the
    objectives and 1e-10 on the corner indices; 1e-7 and 1e-6 leave room for the solver."""
    half = CORRELATED.half_car("left")
    order = 4
    full_plant = lmi.active_plant(CORRELATED, ROAD, SPEED, pade_order=order)
    half_plant = lmi.active_plant(half, ROAD, SPEED, pade_order=order)
    for r in (3e-3, 0.3):
        hw = lmi.HalfCarWeights(comfort={"cg": 0.5 / (1 + r)}, handling=r / (1 + r),
                                stroke=1e-3, force=1e-3)
        fw = lmi.FullCarWeights(comfort={"cg": 1.0 / (1 + r)}, handling=r / (1 + r),
                                stroke=1e-3, force=1e-3)
        full = lmi.h2_state_feedback(full_plant, fw, method="riccati")
        part = lmi.h2_state_feedback(half_plant, hw, method="riccati")
        assert full.objective == pytest.approx(2 * part.objective, rel=1e-7)
        assert full.objective_exact_preview == pytest.approx(2 * part.objective_exact_preview,
                                                             rel=1e-7)
        assert full.indices["comfort_weighted_rms_m_s2"] == pytest.approx(
            part.indices["comfort_weighted_rms_m_s2"], rel=1e-7)
        for corner in FULL_CAR_CORNERS:
            axle = corner.split("_")[0]
            for key in ("handling_rms", "stroke_rms_m"):
                assert full.indices[f"{corner}.{key}"] == pytest.approx(
                    part.indices[f"{axle}.{key}"], rel=1e-6), (corner, key)
            assert full.actuator_forces_rms_N[f"{corner}.actuator_force"] == pytest.approx(
                part.actuator_forces_rms_N[f"{axle}.actuator_force"], rel=1e-6)
        # and the same controllers with the exact delay
        assert full.exact_delay["objective"] == pytest.approx(
            2 * part.exact_delay["objective"], rel=1e-7)


def test_full_car_bound_is_never_beaten_by_the_passive_full_car():
    """(b) The passive car (preset springs, dampers c at every corner) is one controller of
    the plant that does not use the preview states: at the bound's own weights its weighted
    objective (from regenopt.evaluate, exact delay, isotropic tracks) is never below the Padé
    bound J*_8 nor below the exact optimum with the delay (no Padé)."""
    plant = lmi.active_plant(CAR, ROAD, SPEED)
    assert plant.metadata["delay_preview"]["order"] == 8
    bound = lmi.active_front(plant, lmi.full_car_weight_sweep(2, **SWEEP), method="riccati")
    passive = {c: ro.evaluate(CAR, ro.ViscousDamper(c=c), ROAD, SPEED).flat()
               for c in (600.0, 1388.0, 3000.0)}
    for d in bound:
        assert d.method == "riccati" and d.status == "optimal"
        assert d.objective_closed_loop == pytest.approx(d.objective, rel=1e-9)
        for c, idx in passive.items():
            J = _weighted(idx, {k: idx[f"{k}.force_rms_N"] for k in FULL_CAR_CORNERS},
                          d.weights)
            assert d.objective < J and d.objective_exact_preview < J, c
    # on the figure's axes the bound reaches the nominal car's comfort with better handling
    c_key, h_key = lmi.bound_axes(bound[0])
    nominal = passive[1388.0]
    assert (c_key, h_key) == ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst")
    assert bound[0].indices[c_key] < nominal[c_key]


def _exact_closed_loop_by_hand(vehicle, road, design):
    """The bound's controller with the exact delay, assembled here: the builder's plant with
    its delayed channels (no Padé), the controller's own preview filter (pade_delay of each
    delayed channel, driven by the same source's front channel) and u = K [x; ξ]."""
    none = ro.ViscousDamper(c=0.0)
    structure = model_structure(vehicle, none, road, "iso2631").with_actuator()
    plant = assemble(structure, model_parameters(vehicle, none, road, SPEED))
    n = len(plant.states)
    A, B, C, D = (np.array(M, dtype=float) for M in (plant.A, plant.B, plant.C, plant.D))
    info = design.metadata["delay_preview"]
    blocks = []
    for channel, tau in info["delays_s"].items():
        source = plant.noise.sources[plant.noise.channels.index(channel)]
        front = next(ch for ch, s, d in zip(plant.noise.channels, plant.noise.sources,
                                            plant.noise.delays) if s == source and d == 0.0)
        blocks.append((front, lmi.pade_delay(tau, info["order"])))
    k = sum(Ap.shape[0] for _, (Ap, *_rest) in blocks)
    A = np.block([[A, np.zeros((n, k))], [np.zeros((k, n)), np.zeros((k, k))]])
    B = np.vstack([B, np.zeros((k, B.shape[1]))])
    row = n
    for front, (Ap, Bp, _Cp, _Dp) in blocks:
        m = Ap.shape[0]
        A[row:row + m, row:row + m] = Ap
        B[row:row + m, plant.input_index(front)] = Bp
        row += m
    C = np.hstack([C, np.zeros((C.shape[0], k))])
    assert tuple(plant.states) == design.states[:n]
    cols = [plant.input_index(u) for u in design.actuators]
    K = np.asarray(design.gain)
    A += B[:, cols] @ K
    C += D[:, cols] @ K
    states = tuple(design.states)
    return dataclasses.replace(plant, A=A, B=B, C=C, states=states), K


@pytest.mark.parametrize("tracks, cutoff", [("isotropic", 0.0), ("independent", 0.3)])
def test_exact_delay_point_is_the_h2_of_its_closed_loop(tracks, cutoff):
    """(c) ``exact_delay`` of a bound point against regenopt.h2 of the same controller
    with the exact delay, assembled independently of restore_delay (isotropic tracks: the
    common and difference sources; independent ones: left and right, with a road cutoff)."""
    car = dataclasses.replace(CAR, road_tracks=tracks)
    road = ro.Road.iso8608_class("C", cutoff=cutoff)
    plant = lmi.active_plant(car, road, SPEED, pade_order=4)
    w = lmi.full_car_weight_sweep(3, **SWEEP)[1]
    design = lmi.h2_state_feedback(plant, w, method="riccati")
    cl, K = _exact_closed_loop_by_hand(car, road, design)
    X = ro.covariance(cl)
    idx = ro.indices_from_covariance(cl, X)
    forces = {c: float(np.sqrt(K[j] @ X @ K[j])) for j, c in enumerate(FULL_CAR_CORNERS)}
    exact = design.exact_delay
    for key in ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst", "roll_accel_rms_rad_s2",
                *(f"{c}.{i}" for c in FULL_CAR_CORNERS for i in ("handling_rms",
                                                                  "stroke_rms_m"))):
        assert exact[key] == pytest.approx(idx[key], rel=1e-9), key
    for c in FULL_CAR_CORNERS:
        assert exact[f"{c}.actuator_force_rms_N"] == pytest.approx(forces[c], rel=1e-9)
    assert exact["objective"] == pytest.approx(_weighted(idx, forces, w), rel=1e-9)
    # an achievable controller: never below the exact optimum with the delay
    assert exact["objective"] >= design.objective_exact_preview


def test_pade_order_convergence_of_the_full_car_bound():
    """(d) J*_N for N = 2, 4, 6 (and 12) against the closed-form exact optimum with the delay
    (the same at every order). Measured at 60 mph, isotropic tracks, relative gaps at the
    three weights: N = 2: 43 %, 3.1 %, 46 %; N = 6: 0.22 %, 0.67 %, 3.2 %; N = 12: 2e-7,
    0.02 %, 0.12 % (not monotone in N: a different plant at each order)."""
    weights = lmi.full_car_weight_sweep(3, **SWEEP)
    gaps, exact = {}, {}
    for order in (2, 4, 6, 12):
        plant = lmi.active_plant(CAR, ROAD, SPEED, pade_order=order)
        designs = [lmi.h2_state_feedback(plant, w, method="riccati") for w in weights]
        gaps[order] = [abs(d.objective / d.objective_exact_preview - 1) for d in designs]
        exact[order] = [d.objective_exact_preview for d in designs]
    for order in (4, 6, 12):
        np.testing.assert_allclose(exact[order], exact[2], rtol=1e-10)
    assert all(g6 < g2 for g6, g2 in zip(gaps[6], gaps[2]))
    assert max(gaps[6]) < 0.05 and max(gaps[12]) < 3e-3
    assert max(gaps[2]) > 0.3                     # order 2 is not a delay at wheel hop


def test_full_car_lmi_agrees_with_riccati_and_meets_a_force_limit():
    """The SDP path on the full car (the one a force or stroke limit needs), on a small plant
    (no comfort weight, Padé order 2: 22 states in the SDP): its unconstrained optimum is the
    Riccati one (1e-6, the acceptance tolerance), and under an RMS-force limit at each
    corner the objective rises and every force meets the limit."""
    plant = lmi.active_plant(CAR, ROAD, SPEED, weighting=None, pade_order=2)
    w = lmi.FullCarWeights(comfort={}, handling=1.0, stroke=0.1, force=0.01)
    ric = lmi.h2_state_feedback(plant, w, method="riccati")
    sdp = lmi.h2_state_feedback(plant, w, method="lmi")
    assert sdp.method == "lmi" and sdp.status == "optimal"
    assert sdp.objective == pytest.approx(ric.objective, rel=1e-6)
    cap = 0.8 * min(ric.actuator_forces_rms_N.values())
    limited = lmi.h2_state_feedback(plant, w, force_rms_max=cap)
    assert limited.objective > ric.objective
    assert max(limited.actuator_forces_rms_N.values()) <= cap * (1 + 1e-6)


# --- the CLI ---------------------------------------------------------------------------------

FULL = ["bound", "--vehicle", "zuo2013-full-car", "--road", "C", "--speed-mph", "60"]


def test_bound_full_car_json_and_files(tmp_path, capsys):
    assert main([*FULL, "--points", "2", "--quiet", "--out", str(tmp_path), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res == json.loads((tmp_path / "bound.json").read_text())
    assert (tmp_path / "bound.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert res["per"] == "vehicle" and res["road_tracks"] == "isotropic"
    assert res["pade_order"] == 8 and res["pade_error"]["max_rel_error"] < 1e-5
    assert res["wheelbase_delay_s"] == pytest.approx((CAR.a + CAR.b) / SPEED, rel=1e-12)
    assert res["axes"] == ["driver.comfort_weighted_rms_m_s2", "handling_rms_worst"]
    for point in res["points"]:
        assert point["method"] == "riccati" and point["solver"] == lmi.RICCATI_SOLVER
        assert set(point["gain"]) == {f"{c}.actuator_force" for c in FULL_CAR_CORNERS}
        assert point["actuator_power_W"] == pytest.approx(
            sum(point[f"{c}.actuator_power_W"] for c in FULL_CAR_CORNERS), rel=1e-12)
        assert point["weights"]["rear_right.handling"] > 0
        assert point["exact_delay"]["objective"] >= point["objective_exact_preview"]
    # the same keys as the half car's points, per corner
    assert main(["bound", "--vehicle", "zuo2013-half-car", "--road", "C", "--speed-mph", "60",
                 "--points", "1", "--pade-order", "4", "--quiet", "--json"]) == 0
    half = json.loads(capsys.readouterr().out)
    strip = {re.sub(r"^(front|rear)(_left|_right)?\.", "<corner>.", k)
             for k in res["points"][0]}
    assert {re.sub(r"^(front|rear)\.", "<corner>.", k)
            for k in half["points"][0]} <= strip
    assert set(half) | {"road_tracks"} == set(res)


def test_bound_full_car_track_model_and_table(capsys):
    assert main([*FULL, "--points", "1", "--quiet", "--track-model", "correlated"]) == 0
    out = capsys.readouterr().out
    assert "full car, correlated tracks, comfort at driver" in out
    assert "rear_right handl." in out and "solved by riccati" in out


@pytest.mark.parametrize("argv, message", [
    (["--track-model", "independent"], r"road_tracks = 'independent' needs a road cutoff"),
    (["--transducer", "ref-ballscrew", "--neglect-inductance"],
     r"--transducer is for a quarter car; vehicle 'zuo2013-full-car' is a full car"),
    (["--self-powered"], r"--self-powered needs --transducer"),
    (["--comfort-at", "seat"], r"--comfort-at 'seat' is not a location .*allowed: cg, "
                               r"driver, rear_passenger"),
    (["--vehicle", "zuo2013-half-car", "--track-model", "correlated"],
     r"--track-model is a full-car option"),
])
def test_bound_full_car_errors_one_line(argv, message, capsys):
    assert main([*FULL, "--points", "1", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert re.search(message, err[-1]) and err[-1].startswith("regenopt bound: error:")
