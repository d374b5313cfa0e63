"""Tests of the harvest-aware bound of regenopt.lmi (the transducer as the actuator).

Reference values and where they come from:

* the bus power of a gain K: recomputed here from the closed loop's covariance by the core
  engine (``regenopt.covariance`` of ``lmi.closed_loop``) with the formula written out,
  P_bus = -(k_e/k_t) K X c_vᵀ - R/(M k_t)² K X Kᵀ, not through ``regenopt.lmi``;
* the energy balance: the road puts k1 q/2 into a quarter car without tyre damping whatever
  the suspension does (Karnopp; docs/theory.md §3), so P_bus + R E[i²] + (c_p + c_0) E[v²]
  = k1 q/2 for every stabilising controller (docs/lmi.md, "The coil-loss-free limit");
* passive transducers: ``regenopt.evaluate`` of the transducer with a load R_e (the
  registry's R_e E[i²]) — controllers of the same hardware, never beyond the bound;
* the Riccati path against the LMI path of the same problem (two methods).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import regenopt as ro
from regenopt import lmi
from regenopt.errors import ParameterError, SolverError

CAR = ro.get_vehicle("zuo2013-midsize")
ROAD = ro.Road.iso8608_class("C")
SPEED = ro.mph(60)
REF = ro.get_transducer("ref-ballscrew")
REF_L0 = dataclasses.replace(REF, L=0.0, name="ref-ballscrew-L0")
WEIGHTS = lmi.ActiveWeights(comfort=0.5, handling=0.5, stroke=1e-3, force=1e-3)
KARNOPP = CAR.k1 * ROAD.intensity(SPEED) / 2


@pytest.fixture(scope="module")
def plant() -> ro.LinearSystem:
    return lmi.harvest_plant(CAR, REF_L0, ROAD, SPEED)


def recomputed(plant: ro.LinearSystem, transducer: ro.Transducer, gain) -> dict:
    """Bus power, coil loss and parasitic losses of u = K x by the core engine."""
    cl = lmi.closed_loop(plant, gain)
    X = ro.covariance(cl)
    K = np.asarray(gain, dtype=float).ravel()
    c_v = np.asarray(cl.C)[cl.output_index("suspension_velocity")]
    # closed_loop adds D_u K to C; the suspension velocity has no feed-through of u
    assert np.asarray(plant.D)[plant.output_index("suspension_velocity"), 1] == 0.0
    uv, uu, vv = float(K @ X @ c_v), float(K @ X @ K), float(c_v @ X @ c_v)
    r = transducer.R / (transducer.M * transducer.k_t) ** 2
    return {"bus": -(transducer.k_e / transducer.k_t) * uv - r * uu, "coil": r * uu,
            "damping": (transducer.c_p + transducer.c_0) * vv}


def test_plant_is_the_transducer_mechanics_without_its_load(plant):
    # the passive transducer is the gain u = -M² k_e k_t/(R + R_e) (v2 - v1) of the plant:
    # its indices, and its bus power by the bound's formula, are regenopt.evaluate's
    c_v = np.asarray(plant.C)[plant.output_index("suspension_velocity")]
    for R_e in (0.5, 5.0):
        passive = REF_L0.with_load(R_e)
        K = -passive.M ** 2 * passive.k_e * passive.k_t / (passive.R + R_e) * c_v
        design = lmi._riccati_point(plant, K[None, :], WEIGHTS, lmi.ObjectiveScales(),
                                    lmi._power_spec(plant), None, math.nan)
        ref = ro.evaluate(CAR, passive, ROAD, SPEED)
        for key in ("comfort_weighted_rms_m_s2", "handling_rms", "stroke_rms_m",
                    "power_mechanical_W", "power_parasitic_W", "force_rms_N"):
            assert design.indices[key] == pytest.approx(getattr(ref, key), rel=1e-9), key
        # the bus power of a passive load R_e is what its load receives, R_e E[i²]
        assert design.power_electrical_W == pytest.approx(ref.power_electrical_W, rel=1e-9)
        assert design.power_coil_loss_W == pytest.approx(ref.power_coil_loss_W, rel=1e-9)


def test_inductance_a_state_unless_neglected():
    # L > 0: the coil current is a state and the converter voltage the input (the L-state
    # bound: tests/test_harvest_inductance.py); neglect_inductance gives the L = 0 plant
    stated = lmi.harvest_plant(CAR, REF, ROAD, SPEED)
    assert "current" in stated.states and "converter_voltage" in stated.inputs
    assert stated.metadata["harvest"]["inductance_H"] == REF.L
    neglected = lmi.harvest_plant(CAR, REF, ROAD, SPEED, neglect_inductance=True)
    assert neglected.metadata["harvest"]["inductance_neglected"] is True
    assert neglected.metadata["harvest"]["inductance_H"] == 0.0
    assert "current" not in neglected.states and "actuator_force" in neglected.inputs
    with pytest.raises(ParameterError, match="quarter car"):
        lmi.harvest_plant(ro.get_vehicle("zuo2013-half-car"), REF_L0, ROAD, SPEED)


def test_reduces_to_todays_bound_without_coil_and_parasitic_losses():
    # R -> 0, c_p = c_0 = 0, J = 0: the plant is active_plant's and every controller
    # delivers the whole road input k1 q/2 to the bus
    ideal = dataclasses.replace(REF_L0, R=1e-9, c_p=0.0, c_0=0.0, J=0.0)
    plant = lmi.harvest_plant(CAR, ideal, ROAD, SPEED)
    today = lmi.h2_state_feedback(lmi.active_plant(CAR, ROAD, SPEED), WEIGHTS, method="lmi")
    for W in (None, 0.0, 0.99 * KARNOPP):
        d = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W)
        assert d.objective == pytest.approx(today.objective, rel=1e-6)
        assert d.power_electrical_W == pytest.approx(KARNOPP, rel=1e-6)
        assert d.power_coil_loss_W < 1e-6 * KARNOPP
    assert lmi.max_harvest_power(plant).power_electrical_W == pytest.approx(KARNOPP, rel=1e-6)


@pytest.mark.parametrize("kwargs", [{}, {"method": "lmi"}, {"force_rms_max": 600.0},
                                    {"stroke_rms_max": 0.015}])
def test_bus_power_recomputed_by_the_core_engine(plant, kwargs):
    levels = (0.0, 30.0, 60.0)
    for W in levels:
        d = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W, **kwargs)
        ref = recomputed(plant, REF_L0, d.gain)
        assert d.power_electrical_W == pytest.approx(ref["bus"], abs=1e-6 * KARNOPP)
        assert d.power_coil_loss_W == pytest.approx(ref["coil"], abs=1e-6 * KARNOPP)
        assert d.power_electrical_W >= W - 1e-6 * KARNOPP
        # energy balance (Karnopp): what the road puts in is harvested, lost in the coil or
        # in the dampers
        assert ref["bus"] + ref["coil"] + ref["damping"] == pytest.approx(KARNOPP, rel=1e-8)
        assert d.method == ("lmi" if kwargs else "riccati")
        if "force_rms_max" in kwargs:
            assert d.actuator_force_rms_N <= 600.0 * (1 + 1e-6)
        if "stroke_rms_max" in kwargs:
            assert d.indices["stroke_rms_m"] <= 0.015 * (1 + 1e-6)


def test_riccati_and_lmi_agree(plant):
    top_r = lmi.max_harvest_power(plant)
    top_l = lmi.max_harvest_power(plant, method="lmi")
    assert (top_r.method, top_l.method) == ("riccati", "lmi")
    assert top_l.power_electrical_W == pytest.approx(top_r.power_electrical_W, rel=1e-6)
    for W in (0.0, 40.0, 0.9 * top_r.power_electrical_W):
        r = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W, largest=top_r)
        s = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W, method="lmi")
        assert s.objective == pytest.approx(r.objective, rel=1e-6)
        assert r.power_multiplier >= 0.0
        # the objective is flat in some gain directions (a comfort-filter state): compare
        # the closed loops, not the gains
        for key in ("comfort_weighted_rms_m_s2", "handling_rms"):
            assert s.indices[key] == pytest.approx(r.indices[key], rel=1e-3), key
        assert s.power_electrical_W == pytest.approx(r.power_electrical_W, abs=1e-6 * KARNOPP)


def test_objective_grows_with_the_power_asked(plant):
    front = lmi.harvest_front(plant, [WEIGHTS], levels=5)
    J = [d.objective for d in front]
    P = [d.power_electrical_W for d in front]
    assert all(b >= a - 1e-9 for a, b in zip(J, J[1:]))
    assert P[-1] == pytest.approx(lmi.max_harvest_power(plant).power_electrical_W, rel=1e-9)
    header, rows = lmi.harvest_csv(front)
    assert len(rows) == 5 and header[-2:] == ["method", "status"]


@pytest.mark.parametrize("R_e", [0.3, 1.0, 3.0, 10.0, 60.0])
def test_never_beaten_by_passive_loads(plant, R_e):
    passive = ro.evaluate(CAR, REF_L0.with_load(R_e), ROAD, SPEED)
    # (a) the weighted objective: no passive load delivering P_e beats the bound at P_e
    sc = lmi.ObjectiveScales()
    J_passive = (WEIGHTS.comfort * (passive.comfort_weighted_rms_m_s2 / sc.comfort) ** 2
                 + WEIGHTS.handling * (passive.handling_rms / sc.handling) ** 2
                 + WEIGHTS.stroke * (passive.stroke_rms_m / sc.stroke) ** 2
                 + WEIGHTS.force * (passive.force_rms_N / sc.force) ** 2)
    bound = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=passive.power_electrical_W)
    assert bound.objective <= J_passive * (1 + 1e-6)
    # (b) the same comfort, handling and stroke: the bound harvests at least as much
    caps = {"comfort_weighted": passive.comfort_weighted_rms_m_s2,
            "tyre_load_ratio": passive.handling_rms, "stroke": passive.stroke_rms_m}
    top = lmi.max_harvest_power(plant, output_caps=caps)
    assert top.power_electrical_W >= passive.power_electrical_W - 1e-6 * KARNOPP
    assert top.indices["comfort_weighted_rms_m_s2"] <= caps["comfort_weighted"] * (1 + 1e-6)
    assert top.indices["handling_rms"] <= caps["tyre_load_ratio"] * (1 + 1e-6)


def test_passive_with_inductance_not_beyond_the_neglected_bound():
    plant = lmi.harvest_plant(CAR, REF, ROAD, SPEED, neglect_inductance=True)
    passive = ro.evaluate(CAR, REF.with_load(3.0), ROAD, SPEED)
    caps = {"comfort_weighted": passive.comfort_weighted_rms_m_s2,
            "tyre_load_ratio": passive.handling_rms, "stroke": passive.stroke_rms_m}
    top = lmi.max_harvest_power(plant, output_caps=caps)
    assert top.power_electrical_W >= passive.power_electrical_W


def test_coil_loss_free_limit_is_the_energy_balance():
    # docs/lmi.md, "The coil-loss-free limit": with R -> 0, P_bus = k1 q/2 - c_par E[v²]
    lossless = dataclasses.replace(REF_L0, R=1e-9)
    plant = lmi.harvest_plant(CAR, lossless, ROAD, SPEED)
    for W in (0.0, 50.0, 100.0):
        d = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W)
        v_ms = d.indices["suspension_velocity_rms_m_s"] ** 2
        assert d.power_electrical_W == pytest.approx(KARNOPP - REF.c_p * v_ms,
                                                     abs=1e-6 * KARNOPP)
    # the constraint P_bus >= W is then the velocity limit c_p E[v²] <= k1 q/2 - W
    W = 100.0
    d = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W)
    v_max = math.sqrt((KARNOPP - W) / REF.c_p)
    assert d.indices["suspension_velocity_rms_m_s"] <= v_max * (1 + 1e-6)


def test_bad_input_named(plant):
    with pytest.raises(ParameterError, match=r"min_power_electrical_W \(least bus power\) "
                                             r"must be >= 0 \[W\]; got -1"):
        lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=-1.0)
    with pytest.raises(ParameterError, match=r"above the largest bus power .* 93\.7\d* W"):
        lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=500.0)
    with pytest.raises(ro.ModelError, match="no transducer"):
        lmi.harvest_state_feedback(lmi.active_plant(CAR, ROAD, SPEED), WEIGHTS,
                                   min_power_W=1.0)
    with pytest.raises(ParameterError, match="method='riccati' solves the problem without"):
        lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=1.0, force_rms_max=500.0,
                                   method="riccati")


def test_harvest_optimal_gain_is_the_self_powered_bound(plant):
    K = lmi.harvest_optimal_gain(plant, WEIGHTS)
    assert K.shape == (len(plant.states),)
    assert recomputed(plant, REF_L0, K)["bus"] >= -1e-6 * KARNOPP
    plain = lmi.harvest_state_feedback(plant, WEIGHTS)
    assert plain.power_electrical_W < 0.0  # at these weights the plain bound needs power


def test_riccati_fallback_for_the_inaccurate_lmi_points():
    # issue 12: Zuo-Nayfeh points that CLARABEL ends 'optimal_inaccurate'
    plant = lmi.active_plant(CAR, ROAD, SPEED, weighting="zuo-nayfeh")
    w = lmi.weight_sweep(4, handling_ratio=(3e-3, 5.0), stroke=0.1, force=0.01)[0]
    with pytest.raises(SolverError, match="optimal_inaccurate"):
        lmi.h2_state_feedback(plant, w, method="lmi")
    d = lmi.h2_state_feedback(plant, w)
    assert (d.method, d.solver, d.accurate) == ("riccati", lmi.RICCATI_SOLVER, True)
    # the core engine's closed loop agrees with the Riccati objective
    assert d.objective_closed_loop == pytest.approx(d.objective, rel=1e-9)
    lmi_point = lmi.h2_state_feedback(plant, lmi.weight_sweep(
        4, handling_ratio=(3e-3, 5.0), stroke=0.1, force=0.01)[1])
    assert lmi_point.method == "lmi"
    assert lmi_point.objective == pytest.approx(lmi_point.riccati_objective, rel=1e-6)


def test_top_level_objective_is_that_of_its_weights(plant):
    # the largest-power controller ends every weight's front; its objective is recomputed
    # under each weight (core engine) and equals the closed loop's
    weights = lmi.weight_sweep(2, handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)
    front = lmi.harvest_front(plant, weights, levels=2)
    tops = front[1], front[3]
    assert tops[0].power_electrical_W == pytest.approx(tops[1].power_electrical_W, rel=1e-12)
    for d in tops:
        assert d.objective == pytest.approx(d.objective_closed_loop, rel=1e-12)
    assert tops[0].objective != pytest.approx(tops[1].objective, rel=1e-3)
