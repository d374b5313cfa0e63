"""Tests of the controlled regenerative damper (load R_e(t) modulated by a control law).

References: the passive simulation of :mod:`regenopt.simulate` (same seed, a constant load),
the exact H2 indices of :func:`regenopt.h2.evaluate`, Karnopp's k1 q/2 (the power every
non-anticipating suspension of a quarter car without tyre damping absorbs on white road
velocity, docs/theory.md §3), the energy balance of the coil, Van Loan's integral and a
quadrature as second methods for the step means, and the H2 bound of :mod:`regenopt.lmi`.
"""

from __future__ import annotations

import numpy as np
import pytest

import regenopt as ro
from regenopt import lmi
from regenopt._modulated import COMPILED, modulated_recursion
from regenopt.control_laws import Groundhook, LoadRange, Skyhook, StateFeedback
from regenopt.errors import ParameterError
from regenopt.profile import synthesize_profile
from regenopt.simulate import (_increment_covariance, _StepMean, discretise,
                               simulate_controlled, simulate_road, simulate_white)

CAR = ro.get_vehicle("zuo2013-midsize")
ROAD = ro.Road.iso8608_class("C")
SPEED = 20.0
TRANSDUCER = ro.get_transducer("ref-ballscrew")          # L = 2 mH, J M^2 = 11.8 kg
NO_INDUCTANCE = ro.Transducer(k_e=0.1, k_t=0.1, M=TRANSDUCER.M, R=0.5, c_p=150.0)
RANGE = LoadRange(R_min=0.0, R_max=60.0)
KEYS = ("comfort_weighted_rms_m_s2", "handling_rms", "stroke_rms_m", "power_electrical_W",
        "power_mechanical_W", "current_rms_A")


def system_of(transducer, load=5.0, weighting="iso2631"):
    return ro.build_model(CAR, transducer.with_load(load), ROAD, SPEED, weighting=weighting)


def relative_state_error(a, b):
    scale = np.max(np.abs(b.states), axis=0)
    return float(np.max(np.abs(a.states - b.states) / scale))


@pytest.fixture(scope="module")
def skyhook_run():
    """Skyhook on the reference case (docs/controlled.md), 300 s white input at 500 Hz."""
    system = system_of(TRANSDUCER)
    sim = simulate_controlled(system, Skyhook(c_sky=3000.0), RANGE, duration=300.0, fs=500.0,
                              seed=2)
    return system, sim


@pytest.fixture(scope="module")
def lqr_run():
    """The clipped H2-optimal force on the reference case, 300 s at 500 Hz."""
    plant = lmi.active_plant(CAR, ROAD, SPEED, damping=TRANSDUCER.c_p + TRANSDUCER.c_0)
    design = lmi.h2_state_feedback(plant, lmi.ActiveWeights(comfort=1, handling=1, stroke=1,
                                                            force=1))
    sim = simulate_controlled(system_of(TRANSDUCER), StateFeedback.from_design(design), RANGE,
                              duration=300.0, fs=500.0, seed=3)
    return sim


# ----------------------------------------------------------------------------------------
# a constant load is the passive simulation


@pytest.mark.parametrize("transducer", [TRANSDUCER, NO_INDUCTANCE], ids=["L>0", "L=0"])
def test_constant_load_is_the_passive_white_simulation(transducer):
    system = system_of(transducer)
    passive = simulate_white(system, duration=60.0, fs=1000.0, seed=7)
    for law in (Skyhook(c_sky=3000.0), Groundhook(c_ground=1500.0)):
        sim = simulate_controlled(system, law, LoadRange(R_min=5.0, R_max=5.0), duration=60.0,
                                  fs=1000.0, seed=7)
        assert np.all(sim.load_resistance == 5.0)
        assert relative_state_error(sim, passive) < 1e-9        # the same record, to round-off
        # the point samples too (the log), and the indices: the step means of the same record
        # differ from its point samples by far less than the interval
        for name in ("stroke", "current", "body_acceleration", "load_voltage"):
            y = passive.output(name)
            np.testing.assert_allclose(sim.output(name), y, rtol=0,
                                       atol=1e-9 * np.max(np.abs(y)))
        ours, ref = sim.confidence(), passive.confidence()
        for key in KEYS:
            assert abs(ours[key][0] - ref[key][0]) < 0.05 * ref[key][1], key


def test_constant_load_is_the_passive_profile_simulation():
    system = system_of(TRANSDUCER)
    profile = synthesize_profile(ROAD, length=SPEED * 60.0, spacing=SPEED / 500.0, seed=4,
                                 speed=SPEED)
    passive = simulate_road(system, profile)
    sim = simulate_controlled(system, Skyhook(c_sky=3000.0), LoadRange(R_min=5.0, R_max=5.0),
                              profile=profile)
    assert sim.input_kind == "profile"
    assert relative_state_error(sim, passive) < 1e-9
    np.testing.assert_allclose(sim.output("tyre_load_ratio"), passive.output("tyre_load_ratio"),
                               rtol=0, atol=1e-9)
    # the step means are the continuous-time means of the held road input, the passive
    # indices the means of the samples: they differ by the hold's effect between samples
    # (0.4 % on handling at 500 Hz), well inside the interval
    ours, ref = sim.confidence(), passive.confidence()
    for key in KEYS:
        assert abs(ours[key][0] - ref[key][0]) < 0.2 * ref[key][1], key


# ----------------------------------------------------------------------------------------
# passivity, power balance, realisation of the request


def test_the_load_never_delivers_power(skyhook_run, lqr_run):
    for sim in (skyhook_run[1], lqr_run):
        R = sim.load_resistance
        assert R.min() >= RANGE.R_min and R.max() <= RANGE.R_max
        assert 0.0 < R.mean() < RANGE.R_max                      # the load really moves
        # electrical power at the load >= 0 at every step: the step mean, and the samples
        assert np.all(sim.step_load_power() >= 0.0)
        assert np.all(sim.output("load_voltage") * sim.output("current") >= 0.0)


def test_without_inductance_the_transducer_force_is_dissipative_at_every_sample():
    system = system_of(NO_INDUCTANCE)
    sim = simulate_controlled(system, Skyhook(c_sky=3000.0), RANGE, duration=60.0, fs=500.0,
                              seed=5)
    F, v = sim.output("transducer_force"), sim.output("suspension_velocity")
    assert np.all(F * v >= 0.0)                                  # F_em = c(R_e) v, c >= 0


def test_the_request_is_met_where_the_load_range_allows_it():
    """L = 0: the force on the body is -c(R_e) v; where the skyhook request f is dissipative
    and within [c(R_max), c(R_min)] |v| it is met to the converter's resolution, elsewhere the
    load is clipped (the largest load when f v >= 0)."""
    system = system_of(NO_INDUCTANCE)
    law = Skyhook(c_sky=3000.0)
    sim = simulate_controlled(system, law, RANGE, duration=60.0, fs=500.0, seed=6)
    f = sim.states @ law.request_row(system.states)
    v = sim.output("suspension_velocity")
    gain = NO_INDUCTANCE.M ** 2 * NO_INDUCTANCE.k_e * NO_INDUCTANCE.k_t
    c_lo, c_hi = gain / (NO_INDUCTANCE.R + RANGE.R_max), gain / (NO_INDUCTANCE.R + RANGE.R_min)
    resolution = (c_hi - c_lo) / (RANGE.levels - 1)
    force = -sim.output("transducer_force")                      # on the body
    with np.errstate(divide="ignore", invalid="ignore"):
        wanted = -f / v
    inside = (f * v < 0) & (wanted >= c_lo) & (wanted <= c_hi)
    assert 0.2 < inside.mean() < 0.8                             # both cases occur
    assert np.all(np.abs(force[inside] - f[inside])
                  <= (0.5 * resolution + 1e-9) * np.abs(v[inside]))
    assert np.all(sim.levels[f * v >= 0] == 0)
    assert np.all(sim.levels[(f * v < 0) & (wanted > c_hi)] == RANGE.levels - 1)


@pytest.mark.parametrize("run", ["skyhook", "lqr"])
def test_power_balance_and_karnopp(run, skyhook_run, lqr_run):
    """Electrical + coil + parasitic power is the mechanical power, and that is k1 q/2."""
    sim = skyhook_run[1] if run == "skyhook" else lqr_run
    ci = sim.confidence()
    p = {k: ci[k][0] for k in ("power_mechanical_W", "power_electrical_W", "power_coil_loss_W",
                               "power_parasitic_W")}
    losses = p["power_electrical_W"] + p["power_coil_loss_W"] + p["power_parasitic_W"]
    # equal but for the magnetic energy 1/2 L i^2 at the ends and a martingale of the step
    # means (both far below the interval)
    assert abs(losses - p["power_mechanical_W"]) < 0.05 * ci["power_mechanical_W"][1]
    karnopp = CAR.k1 * float(sim.system.q) / 2
    assert abs(p["power_mechanical_W"] - karnopp) < 2 * ci["power_mechanical_W"][1]
    assert p["power_electrical_W"] < p["power_mechanical_W"]


# ----------------------------------------------------------------------------------------
# the laws


def test_a_request_the_load_can_always_meet_holds_one_level():
    """f = -c_j v with c_j a level of the range: the law holds that level at every step, and
    the record is the passive design of that load (exact H2 indices within the intervals)."""
    rng = LoadRange(R_min=0.0, R_max=60.0, levels=64)
    loads = rng.resistances(TRANSDUCER.R, TRANSDUCER.k_e, TRANSDUCER.k_t, TRANSDUCER.M)
    j = 40
    system = system_of(TRANSDUCER, load=float(loads[j]))
    c_j = TRANSDUCER.M ** 2 * TRANSDUCER.k_e * TRANSDUCER.k_t / (TRANSDUCER.R + loads[j])
    law = StateFeedback(gain=(-c_j, c_j), states=("body_velocity", "wheel_velocity"),
                        kind="damper")
    sim = simulate_controlled(system, law, rng, duration=300.0, fs=500.0, seed=8)
    assert np.all(sim.levels == j)
    exact = ro.evaluate(CAR, TRANSDUCER.with_load(float(loads[j])), ROAD, SPEED).indices()
    ci = sim.confidence()
    for key in KEYS:
        assert abs(ci[key][0] - exact[key]) < 2 * ci[key][1], key


def test_skyhook_improves_comfort_over_the_passive_load_of_the_same_mean(skyhook_run):
    """Documented case (docs/controlled.md): skyhook damps the body resonance that a passive
    load of the same mean R_e (a light damper: the law spends most steps at R_max) leaves
    almost undamped, so its weighted comfort is lower beyond its 95 % interval."""
    system, sim = skyhook_run
    mean_load = float(np.mean(sim.load_resistance))
    passive = ro.evaluate(CAR, TRANSDUCER.with_load(mean_load), ROAD, SPEED)
    comfort, half = sim.confidence()["comfort_weighted_rms_m_s2"]
    assert comfort + half < passive.comfort_weighted_rms_m_s2
    # and it beats the nominal 5 Ohm load too (the best passive comfort of this range)
    nominal = ro.evaluate(CAR, TRANSDUCER.with_load(5.0), ROAD, SPEED)
    assert comfort + half < nominal.comfort_weighted_rms_m_s2


def test_no_simulated_law_beats_the_bound(skyhook_run, lqr_run):
    """The H2 bound with an ideal actuator in the transducer's place minimises the weighted
    objective over every causal law of this hardware (the inerter is a static state
    feedback, the coil a dynamic one); the lower end of each law's interval stays above."""
    from regenopt.studies.controlled import weighted_objective

    weights = lmi.ActiveWeights(comfort=1, handling=1, stroke=1, force=1)
    plant = lmi.active_plant(CAR, ROAD, SPEED, damping=TRANSDUCER.c_0)
    bound = lmi.h2_state_feedback(plant, weights).objective
    groundhook = simulate_controlled(skyhook_run[0], Groundhook(c_ground=2000.0), RANGE,
                                     duration=300.0, fs=500.0, seed=4)
    for sim in (skyhook_run[1], lqr_run, groundhook):
        lower = weighted_objective(sim.confidence(), weights, lower=True)
        assert lower >= bound
    # the clipped optimum comes close (within 20 %), the heuristics do not
    assert weighted_objective(lqr_run.confidence(), weights) < 1.2 * bound


# ----------------------------------------------------------------------------------------
# numerics


@pytest.mark.skipif(not COMPILED, reason="numba (the [fast] extra) is not installed")
def test_compiled_and_python_recursion_agree():
    rng = np.random.default_rng(0)
    n, r, N, K = 5, 3, 4, 2000
    Phi = 0.95 * np.eye(n) + 0.01 * rng.standard_normal((N, n, n))
    G = 0.1 * rng.standard_normal((N, n, r))
    drive = rng.standard_normal((K, r))
    request, velocity = rng.standard_normal(n), rng.standard_normal(n)
    outs = []
    for function in (modulated_recursion, modulated_recursion.py_func):
        states, levels = np.empty((K, n)), np.empty(K, dtype=np.int64)
        last = function(Phi, G, drive, np.ones(n), request, velocity, 0.5, 2.0, N - 1,
                        states, levels)
        outs.append((states, levels, last))
    assert np.array_equal(outs[0][1], outs[1][1])
    assert len(set(outs[0][1])) == N                              # every level used
    np.testing.assert_allclose(outs[0][0], outs[1][0], rtol=1e-12, atol=1e-12)


def test_step_means_against_van_loan_and_quadrature():
    system = system_of(TRANSDUCER, load=20.0)
    h = 2e-3
    step = _StepMean.of(system, discretise(system, h), white=True, slope=False)
    assert step.modal is not None
    A = np.asarray(system.A)
    z = np.random.default_rng(1).standard_normal((3, A.shape[0]))
    S = z.T @ z
    # W by the eigenvectors against Van Loan's integral (1/h) ∫ e^{At} S e^{A't} dt
    np.testing.assert_allclose(step._W(S), _increment_covariance(A, S, h) / h, rtol=0,
                               atol=1e-10 * np.abs(S).max())
    # P = (1/h) ∫_0^h Qd(t) dt by Simpson's rule on Qd(t) from Van Loan
    q = float(system.q) * np.outer(np.asarray(system.B)[:, 0], np.asarray(system.B)[:, 0])
    t = np.linspace(0.0, h, 201)
    Qd = np.array([_increment_covariance(A, q, s) if s > 0 else np.zeros_like(q) for s in t])
    import scipy.integrate
    P = scipy.integrate.simpson(Qd, x=t, axis=0) / h
    np.testing.assert_allclose(step.P, P, rtol=0, atol=1e-6 * np.abs(P).max())
    # one step's mean of i^2 = the quadratic form of the same maps
    k = system.output_index("current")
    one = step.moments(np.outer(z[0], z[0])[None], np.array([1]))[0, k, k]
    assert step.quadratic(z[:1], k)[0] == pytest.approx(one, rel=1e-10)


# ----------------------------------------------------------------------------------------
# inputs


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ParameterError, match=r"R_min .* must be >= 0 \[Ohm\]; got -1"):
        LoadRange(R_min=-1.0, R_max=5.0)
    with pytest.raises(ParameterError, match=r"R_max .* must be >= R_min = 5.0 \[Ohm\]; got 2"):
        LoadRange(R_min=5.0, R_max=2.0)
    with pytest.raises(ParameterError, match=r"R_max .* must be finite"):
        LoadRange(R_min=0.0, R_max=float("inf"))
    with pytest.raises(ParameterError, match=r"levels .* integer >= 2; got 1"):
        LoadRange(R_min=0.0, R_max=5.0, levels=1)
    with pytest.raises(ParameterError, match=r"c_sky .* must be > 0 \[N s/m\]; got -3"):
        Skyhook(c_sky=-3.0)
    with pytest.raises(ParameterError, match="one entry per state: got 1 entries for 2"):
        StateFeedback(gain=(1.0,), states=("stroke", "body_velocity"))
    system = system_of(TRANSDUCER)
    with pytest.raises(ParameterError, match="states the model does not have: nope"):
        simulate_controlled(system, StateFeedback(gain=(1.0,), states=("nope",)), RANGE,
                            duration=1.0, fs=100.0, seed=1)
    with pytest.raises(ParameterError, match="law must be a control law .* got str and"):
        simulate_controlled(system, "skyhook", RANGE, duration=1.0, fs=100.0, seed=1)
    with pytest.raises(ParameterError, match="give duration and fs"):
        simulate_controlled(system, Skyhook(c_sky=1.0), RANGE)
    damper = ro.build_model(CAR, ro.ViscousDamper(c=1388.0), ROAD, SPEED)
    with pytest.raises(ParameterError, match="needs a quarter car with a transducer"):
        simulate_controlled(damper, Skyhook(c_sky=1.0), RANGE, duration=1.0, fs=100.0, seed=1)
    half = ro.build_model(ro.get_vehicle("zuo2013-half-car"), TRANSDUCER.with_load(5.0), ROAD,
                          SPEED)
    with pytest.raises(ParameterError, match="needs a quarter car with a transducer"):
        simulate_controlled(half, Skyhook(c_sky=1.0), RANGE, duration=1.0, fs=100.0, seed=1)


def test_law_descriptions_are_json_ready():
    import json

    law = StateFeedback(gain=(1.0, -2.0), states=("stroke", "body_velocity"),
                        source={"file": "k.json"})
    text = json.dumps({**law.describe(), "range": RANGE.describe()})
    assert '"gain": {"stroke": 1.0, "body_velocity": -2.0}' in text
    assert Groundhook(c_ground=10.0).describe() == {"law": "groundhook", "c_ground_N_s_m": 10.0}


def test_study_smoke(tmp_path):
    from regenopt.studies import controlled

    assert controlled.main(["--duration", "20", "--fs", "200", "--bound-points", "2",
                            "--out", str(tmp_path)]) == 0
    assert (tmp_path / "controlled.png").stat().st_size > 10_000
    record = __import__("json").loads((tmp_path / "controlled.json").read_text())
    assert [law["name"] for law in record["laws"]] == ["skyhook", "groundhook", "lqr"]
