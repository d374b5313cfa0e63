"""The harvest bound with the coil inductance L as a plant state (issue 12, item 1).

The converter voltage v_c is the controller's input, L di/dt = M k_e v - R i - v_c, the bus
receives P_bus = E[v_c i]; the bound limits the RMS converter voltage (docs/lmi.md, "Coil
inductance as a state"). Reference values and where they come from:

* passive loads: ``regenopt.evaluate`` of the ``ref-ballscrew`` transducer (L = 2 mH, its
  current a state of the core model) with a load R_e is the gain v_c = R_e i of the plant;
* P_bus, the coil loss and the converter voltage of a bound point recomputed here from the
  closed loop's covariance by the core engine (``regenopt.covariance``), formulas written
  out, not through ``regenopt.lmi``;
* the L = 0 plant (``neglect_inductance=True``): a relaxation (every current of the L-state
  coil is one an L = 0 coil can carry, with the same bus power), and the L -> 0 limit;
* the Riccati path against the LMI path of the same problem (two methods).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

import regenopt as ro
from regenopt import lmi
from regenopt.cli import main
from regenopt.errors import ParameterError

CAR = ro.get_vehicle("zuo2013-midsize")
ROAD = ro.Road.iso8608_class("C")
SPEED = ro.mph(60)
REF = ro.get_transducer("ref-ballscrew")  # L = 2 mH
WEIGHTS = lmi.ActiveWeights(comfort=1.0, force=1e-3, stroke=1e-3)
KARNOPP = CAR.k1 * ROAD.intensity(SPEED) / 2
VOLTS = 48.0


@pytest.fixture(scope="module")
def plant() -> ro.LinearSystem:
    return lmi.harvest_plant(CAR, REF, ROAD, SPEED)


@pytest.fixture(scope="module")
def plant_l0() -> ro.LinearSystem:
    return lmi.harvest_plant(CAR, REF, ROAD, SPEED, neglect_inductance=True)


def recomputed(plant: ro.LinearSystem, gain) -> dict:
    """Bus power E[v_c i], coil loss R E[i²] and RMS voltage of v_c = K x (core engine)."""
    cl = lmi.closed_loop(plant, gain)
    X = ro.covariance(cl)
    K = np.asarray(gain, dtype=float).ravel()
    c_i = np.asarray(cl.C)[cl.output_index("current")]
    return {"bus": float(K @ X @ c_i), "coil": REF.R * float(c_i @ X @ c_i),
            "voltage": math.sqrt(float(K @ X @ K))}


def test_passive_load_is_a_gain_of_the_plant(plant):
    # v_c = R_e i on the L-state plant is the passive transducer with L of regenopt.evaluate
    i = plant.states.index("current")
    for R_e in (0.5, 5.0, 60.0):
        K = np.zeros(len(plant.states))
        K[i] = R_e
        design = lmi._riccati_point(plant, K[None, :], WEIGHTS, lmi.ObjectiveScales(),
                                    lmi._power_spec(plant, voltage_rms_max=1e3), None,
                                    math.nan)
        ref = ro.evaluate(CAR, REF.with_load(R_e), ROAD, SPEED)
        for key in ("comfort_weighted_rms_m_s2", "handling_rms", "stroke_rms_m",
                    "power_mechanical_W", "power_parasitic_W", "force_rms_N",
                    "power_electrical_W", "power_coil_loss_W", "current_rms_A"):
            assert design.indices[key] == pytest.approx(getattr(ref, key), rel=1e-9), key
        assert design.indices["voltage_rms_V"] == pytest.approx(R_e * ref.current_rms_A,
                                                                rel=1e-9)


def test_a_voltage_limit_is_needed_and_checked(plant):
    with pytest.raises(ParameterError, match=r"voltage_rms_max \(RMS converter voltage "
                                             r"limit \[V\]\) is needed .*L = 0.002 H"):
        lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=0.0)
    with pytest.raises(ParameterError, match=r"voltage_rms_max.*must be > 0"):
        lmi.max_harvest_power(plant, voltage_rms_max=-1.0)
    with pytest.raises(ParameterError, match=r"method='riccati' solves the problem without"):
        lmi.harvest_state_feedback(plant, WEIGHTS, voltage_rms_max=VOLTS, method="riccati",
                                   stroke_rms_max=0.02)


@pytest.mark.parametrize("W", [None, 0.0, 60.0])
def test_bus_power_recomputed_by_the_core_engine(plant, W):
    d = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W, voltage_rms_max=VOLTS)
    r = recomputed(plant, d.gain)
    assert d.power_electrical_W == pytest.approx(r["bus"], abs=1e-6 * KARNOPP)
    assert d.power_coil_loss_W == pytest.approx(r["coil"], abs=1e-6 * KARNOPP)
    assert d.indices["voltage_rms_V"] == pytest.approx(r["voltage"], rel=1e-9)
    assert r["voltage"] <= VOLTS * (1 + 1e-6)
    if W is not None:
        assert r["bus"] >= W - 1e-6 * KARNOPP
    # energy balance (c1 = 0, k_e = k_t): k1 q/2 = P_bus + R E[i²] + c_p E[v²]
    assert d.power_electrical_W + d.power_coil_loss_W + d.indices["power_parasitic_W"] \
        == pytest.approx(KARNOPP, rel=1e-8)


def test_riccati_and_lmi_agree(plant):
    for W in (None, 0.0):
        ric = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W, voltage_rms_max=VOLTS)
        sdp = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W, voltage_rms_max=VOLTS,
                                         method="lmi")
        assert (ric.method, sdp.method) == ("riccati", "lmi")
        assert sdp.objective == pytest.approx(ric.objective, rel=1e-6)
        assert sdp.power_electrical_W == pytest.approx(ric.power_electrical_W,
                                                       abs=1e-6 * KARNOPP)
    ric = lmi.max_harvest_power(plant, voltage_rms_max=10.0)
    sdp = lmi.max_harvest_power(plant, voltage_rms_max=10.0, method="lmi")
    assert sdp.power_electrical_W == pytest.approx(ric.power_electrical_W, abs=1e-6 * KARNOPP)


def test_inductance_only_restricts(plant, plant_l0):
    # the L = 0 plant with a free voltage is a relaxation: never a better objective, never
    # more power; as the voltage limit grows the L-state bound falls towards it. Above the
    # voltage the free-voltage optimum needs (161 V for W = None, 18.54 V for the largest
    # power) the limit is inactive and the bound is that optimum, approached by a current
    # loop of growing gain (Riccati, to ~1e-6 relative: the round-off of that gain)
    top0 = lmi.max_harvest_power(plant_l0).power_electrical_W
    for W in (None, 0.0, 60.0):
        ref = lmi.harvest_state_feedback(plant_l0, WEIGHTS, min_power_W=W).objective
        objectives = [lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=W,
                                                 voltage_rms_max=V).objective
                      for V in (20.0, VOLTS, 200.0, 1000.0)]
        assert all(a >= b * (1 - 1e-6) for a, b in zip(objectives, objectives[1:]))
        assert min(objectives) >= ref * (1 - 1e-6)
        assert objectives[-1] == pytest.approx(ref, rel=1e-5)  # measured 3e-7 .. 1.4e-6
    tops = [lmi.max_harvest_power(plant, voltage_rms_max=V).power_electrical_W
            for V in (5.0, 10.0, 20.0)]
    assert tops[0] < tops[1] < tops[2] <= top0 + 1e-7 * KARNOPP
    assert tops[2] == pytest.approx(top0, abs=1e-7 * KARNOPP)


def test_small_inductance_converges_to_the_zero_inductance_bound():
    # L -> 0 at a fixed, active voltage limit: v_c = M k_e v - R i - L di/dt tends to the
    # L = 0 plant's M k_e v - R i, so the bound tends to the L = 0 bound with the same limit
    # (a second code path: there v_c is a linear form of the force input and X). The gap
    # is O(L) (measured 4.9e-4, 4.4e-5, 4.7e-6 relative at L = 1e-4, 1e-5, 1e-6 H); 1e-7 H
    # makes the model too stiff for the covariance (eigenvalue ratio 1.6e14, the core
    # warns), so the test stops at 1e-6 H with a tolerance of 2e-5.
    small = dataclasses.replace(REF, L=1e-6)
    state = lmi.harvest_plant(CAR, small, ROAD, SPEED)
    zero = lmi.harvest_plant(CAR, small, ROAD, SPEED, neglect_inductance=True)
    top, top0 = (lmi.max_harvest_power(p, voltage_rms_max=10.0) for p in (state, zero))
    assert top.power_electrical_W == pytest.approx(top0.power_electrical_W, rel=2e-5)
    for W in (None, 0.0, 40.0):
        d, d0 = (lmi.harvest_state_feedback(p, WEIGHTS, min_power_W=W, voltage_rms_max=30.0)
                 for p in (state, zero))
        assert d.objective == pytest.approx(d0.objective, rel=2e-5)


@pytest.mark.parametrize("R_e", [0.3, 1.0, 5.0, 20.0, 60.0])
def test_never_beaten_by_passive_loads_with_inductance(plant, R_e):
    # a passive load is a controller v_c = R_e i of this plant with RMS voltage R_e i_rms:
    # the bound at a voltage limit no smaller is at least as good at its bus power
    ref = ro.evaluate(CAR, REF.with_load(R_e), ROAD, SPEED)
    V = max(VOLTS, R_e * ref.current_rms_A)
    d = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=ref.power_electrical_W,
                                   voltage_rms_max=V)
    passive = (WEIGHTS.comfort * ref.comfort_weighted_rms_m_s2 ** 2
               + WEIGHTS.stroke * (ref.stroke_rms_m / 0.01) ** 2
               + WEIGHTS.force * (ref.force_rms_N / 1000.0) ** 2)
    assert d.objective <= passive * (1 + 1e-9)
    top = lmi.max_harvest_power(plant, voltage_rms_max=V)
    assert top.power_electrical_W >= ref.power_electrical_W - 1e-6 * KARNOPP


def test_cli_runs_with_inductance_by_default(capsys):
    argv = ["bound", "--road", "C", "--speed-mph", "60", "--transducer", "ref-ballscrew",
            "--points", "2", "--self-powered", "--json", "--quiet"]
    assert main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["inductance_H"] == REF.L and res["voltage_rms_max_V"] == 48.0
    assert res["transducer"]["control"] == "converter_voltage"
    for p in res["points"]:
        for key in ("power_electrical_W", "power_coil_loss_W", "method", "voltage_rms_V"):
            assert key in p
        assert p["power_electrical_W"] >= -1e-6 * KARNOPP
        assert p["voltage_rms_V"] <= 48.0 * (1 + 1e-6)
    assert main([*argv[:-3], "--neglect-inductance", "--json", "--quiet"]) == 0
    res0 = json.loads(capsys.readouterr().out)
    assert res0["inductance_H"] == 0.0 and res0["voltage_rms_max_V"] is None


@pytest.mark.parametrize("argv, message", [
    (["--voltage-rms-max", "0"], r"--voltage-rms-max: must be > 0 \[V\]; got '0'"),
    (["--voltage-rms-max", "10", "--min-power-electrical", "90"],
     r"--min-power-electrical 90 W is above the largest bus power any controller of "
     r"transducer 'ref-ballscrew' attains here, 82\.10\d* W"),
])
def test_cli_bad_input_one_line(argv, message, capsys):
    try:
        code = main(["bound", "--road", "C", "--speed-mph", "60", "--transducer",
                     "ref-ballscrew", "--points", "2", "--quiet", *argv])
    except SystemExit as exc:  # argparse's own checks
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(message, err[0]), err


def test_cli_voltage_limit_needs_a_transducer(capsys):
    assert main(["bound", "--road", "C", "--speed-mph", "60", "--voltage-rms-max", "10",
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--voltage-rms-max needs --transducer" in err[0], err


# ---- regenopt simulate --control harvest --min-power-electrical -------------------------

SIM = ["simulate", "--road", "C", "--speed", "20", "--transducer", "ref-ballscrew",
       "--input", "white", "--duration", "20", "--fs", "500", "--seed", "3", "--quiet",
       "--load-range", "0", "60", "--control-weights", "1", "1", "1", "1"]


def test_simulate_harvest_law_at_a_power_level(capsys):
    from regenopt.control_laws import StateFeedback

    assert main([*SIM, "--control", "harvest", "--min-power-electrical", "20", "--json"]) == 0
    source = json.loads(capsys.readouterr().out)["control"]["gain_source"]
    assert source["min_power_electrical_W"] == 20.0
    # the law's gain is the bound's at P_bus >= 20 W (the L = 0 synthesis plant)
    plant = lmi.harvest_plant(CAR, REF, ROAD, 20.0, neglect_inductance=True)
    w = lmi.ActiveWeights(comfort=1.0, handling=1.0, stroke=1.0, force=1.0)
    design = lmi.harvest_state_feedback(plant, w, min_power_W=20.0)
    law = StateFeedback.from_harvest(plant, w, min_power_W=20.0)
    np.testing.assert_allclose(law.gain, design.gain, rtol=1e-12)
    assert design.power_electrical_W >= 20.0 - 1e-6 * KARNOPP


@pytest.mark.parametrize("extra, message", [
    (["--control", "skyhook", "--min-power-electrical", "5"],
     "--min-power-electrical is for --control harvest"),
    (["--control", "harvest", "--min-power-electrical", "-5"],
     "--min-power-electrical: must be >= 0 [W]; got '-5'"),
    (["--control", "harvest", "--min-power-electrical", "5000"],
     "--min-power-electrical 5000 W: min_power_electrical_W = 5000 W is above the largest"),
])
def test_simulate_power_level_bad_input_one_line(capsys, extra, message):
    argv = SIM if extra[1] == "harvest" else SIM[:-5]  # skyhook: no --control-weights
    try:
        code = main([*argv, *extra])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_harvest_law_refuses_the_voltage_driven_plant(plant):
    from regenopt.control_laws import StateFeedback

    with pytest.raises(ParameterError, match=r"asks a force of the load.*neglect_inductance"):
        StateFeedback.from_harvest(plant, WEIGHTS)


def test_cli_harvest_front_with_inductance_writes_csv_and_sidecar(tmp_path):
    import pandas as pd

    assert main(["bound", "--road", "C", "--speed-mph", "60", "--transducer", "ref-ballscrew",
                 "--points", "1", "--harvest-front", "--power-levels", "2", "--quiet",
                 "--voltage-rms-max", "12", "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / "harvest_front.csv")
    assert len(table) == 2 and (table["voltage_rms_V"] <= 12.0 * (1 + 1e-6)).all()
    # the largest bus power at 12 V RMS, by the LMI (the CLI's is Riccati's)
    plant = lmi.harvest_plant(CAR, REF, ROAD, SPEED)
    sdp = lmi.max_harvest_power(plant, voltage_rms_max=12.0, method="lmi")
    assert table["min_power_electrical_W"].max() == pytest.approx(sdp.power_electrical_W,
                                                                  abs=1e-6 * KARNOPP)
    side = json.loads((tmp_path / "harvest_front.json").read_text())["provenance"]
    assert side["inductance_H"] == REF.L and side["voltage_rms_max_V"] == 12.0
