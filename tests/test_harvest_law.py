"""The clipped harvest-optimal law (issue 12, item 3) and the check that no simulated law
beats the harvest bound of its hardware (issue 12, "Checks").

References: the gain of :func:`regenopt.lmi.harvest_state_feedback` (the bound's design, a
second route to the gain), the plant's input matrix (the sign of the bound's force), and
:func:`regenopt.lmi.max_harvest_power` of the same hardware at the law's own comfort and
handling (the bound the laws must not beat).
"""

from __future__ import annotations

import json

import pytest

import regenopt as ro
from regenopt import lmi
from regenopt.cli import main
from regenopt.control_laws import Groundhook, LoadRange, Skyhook, StateFeedback
from regenopt.simulate import simulate_controlled

# the reference case of docs/controlled.md (regenopt.studies.controlled.ReferenceCase)
CAR = ro.get_vehicle("zuo2013-midsize")
TRANSDUCER = ro.get_transducer("ref-ballscrew")
ROAD = ro.Road.iso8608_class("C")
SPEED = 20.0
RANGE = LoadRange(R_min=0.0, R_max=60.0)
WEIGHTS = lmi.ActiveWeights(comfort=1.0, handling=1.0, stroke=1.0, force=1.0)


@pytest.fixture(scope="module")
def plant():
    return lmi.harvest_plant(CAR, TRANSDUCER, ROAD, SPEED, neglect_inductance=True)


@pytest.fixture(scope="module")
def harvest_law(plant):
    return StateFeedback.from_harvest(plant, WEIGHTS)


def test_harvest_law_maps_the_bound_gain_onto_the_simulated_states(plant, harvest_law):
    design = lmi.harvest_state_feedback(plant, WEIGHTS, min_power_W=0.0)
    system = ro.build_model(CAR, TRANSDUCER.with_load(5.0), ROAD, SPEED)
    row = harvest_law.request_row(system.states)
    assert "current" in system.states and "current" not in plant.states
    assert row[system.states.index("current")] == 0.0
    for name, g in zip(design.states, design.gain):
        assert row[system.states.index(name)] == pytest.approx(g, rel=1e-6)
    assert harvest_law.kind == "harvest"
    assert harvest_law.describe()["gain_source"]["min_power_electrical_W"] == 0.0
    # sign: the bound's force u pushes the body up and the wheel down, as the law's f does
    # (with the inerter J M² the mass matrix couples them, so only the signs are checked)
    B = plant.B[:, list(plant.inputs).index("actuator_force")]
    assert B[plant.states.index("body_velocity")] > 0 > B[plant.states.index("wheel_velocity")]


def test_harvest_law_refuses_a_negative_power(plant):
    with pytest.raises(ro.ParameterError, match="min_power_electrical_W"):
        StateFeedback.from_harvest(plant, WEIGHTS, min_power_W=-1.0)


BASE = ["simulate", "--road", "C", "--speed", "20", "--transducer", "ref-ballscrew",
        "--input", "white", "--duration", "40", "--fs", "500", "--seed", "3", "--quiet"]


def test_cli_harvest_law_is_the_library_run(capsys, plant):
    capsys.readouterr()
    assert main([*BASE, "--control", "harvest", "--control-weights", "1", "1", "1", "1",
                 "--load-range", "0", "60", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["control"]["law"] == "harvest"
    assert out["control"]["gain_source"]["synthesis"] == "regenopt.lmi.harvest_optimal_gain"
    # the CLI's nominal load: mid-range damping on [0, 60] Ohm
    gain = TRANSDUCER.M ** 2 * TRANSDUCER.k_e * TRANSDUCER.k_t
    middle = 0.5 * (gain / (TRANSDUCER.R + 60.0) + gain / TRANSDUCER.R)
    system = ro.build_model(CAR, TRANSDUCER.with_load(gain / middle - TRANSDUCER.R), ROAD,
                            SPEED)
    sim = simulate_controlled(system, StateFeedback.from_harvest(plant, WEIGHTS), RANGE,
                              duration=40.0, fs=500.0, seed=3)
    value = sim.confidence()["power_electrical_W"][0]
    assert out["indices"]["power_electrical_W"]["time_average"] == pytest.approx(value,
                                                                                rel=1e-9)


@pytest.mark.parametrize("extra, message", [
    (["--control", "harvest", "--load-range", "0", "60", "--control-gain", "g.json"],
     "--control-gain is not for --control harvest"),
    (["--control", "harvest", "--load-range", "0", "60", "--control-weights", "1", "-1",
      "1", "1"], "must be >= 0"),
    (["--control-weights", "1", "1", "1", "1"], "--control-weights needs --control"),
])
def test_cli_harvest_bad_input_is_one_line_and_exit_2(capsys, extra, message):
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main([*BASE, *extra]))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0]


# ----------------------------------------------------------------------------------------
# the bound is never beaten

#: Shorter than docs/controlled.md's 600 s at 1 kHz (to keep the test short): 120 s at 1 kHz,
#: seed 2; the intervals are wider, and each law is judged at its favourable end.
DURATION, FS, SEED = 120.0, 1000.0, 2


def test_no_simulated_law_beats_the_harvest_bound(plant, harvest_law):
    """Every law is a causal controller of this hardware, so its bus power is at most the
    largest any controller delivers at no worse comfort and handling: the harvest bound
    (:func:`regenopt.lmi.max_harvest_power` with output caps; the L = 0 bound, which still
    bounds the 2 mH coil). Fair to the law: each of its indices at the favourable end of its
    95 % interval, P_law - half <= P_max(caps: comfort + half, handling + half)."""
    system = ro.build_model(CAR, TRANSDUCER.with_load(5.0), ROAD, SPEED)
    for law in (Skyhook(c_sky=3000.0), Groundhook(c_ground=2000.0), harvest_law):
        ci = simulate_controlled(system, law, RANGE, duration=DURATION, fs=FS,
                                 seed=SEED).confidence()
        comfort = sum(ci["comfort_weighted_rms_m_s2"])
        handling = sum(ci["handling_rms"])
        power, half = ci["power_electrical_W"]
        top = lmi.max_harvest_power(plant, output_caps={"comfort_weighted": comfort,
                                                        "tyre_load_ratio": handling})
        # the bound's point meets the caps (the output names are the indices' outputs)
        assert top.indices["comfort_weighted_rms_m_s2"] <= comfort * (1 + 1e-5)
        assert top.indices["handling_rms"] <= handling * (1 + 1e-5)
        assert power - half <= top.power_electrical_W, law.kind
        # and the bound is not vacuous here: below the unconstrained largest bus power
        assert top.power_electrical_W < lmi.max_harvest_power(plant).power_electrical_W
