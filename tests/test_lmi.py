"""Tests of regenopt.lmi: SDP covariance and H2-optimal active suspension by LMIs.

Reference values and where they come from:

* covariance: the Lyapunov solution (scipy's Bartels-Stewart, regenopt.h2.covariance);
* state feedback: the LQR of the same weighted problem, solved here independently with
  scipy.linalg.solve_continuous_are (Q = C_zᵀC_z, R = D_zᵀD_z, cross term N = C_zᵀD_z),
  built from the model's C rows and the weights/scales of the docstring, not from
  regenopt.lmi.performance_matrices; K = -R⁻¹(B_uᵀP + Nᵀ), cost q·B_wᵀ P B_w;
* power balance: Karnopp's result, mean power into the suspension = k1 q / 2 with a white
  road velocity of intensity q and no tyre damping, for *any* stabilising feedback.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import regenopt as ro
from regenopt import lmi
from regenopt.errors import ModelError, SolverError

CAR = ro.get_vehicle("zuo2013-midsize")
ROAD = ro.Road.iso8608_class("C")
SPEED = ro.mph(60)


@pytest.fixture(scope="module")
def plant0() -> ro.LinearSystem:
    """No passive damping in the plant: all damping comes from the controller."""
    return lmi.active_plant(CAR, ROAD, SPEED, damping=0.0)


def riccati(plant: ro.LinearSystem, w: lmi.ActiveWeights, sc: lmi.ObjectiveScales,
            cross: list | None = None):
    """Independent LQR oracle of the weighted H2 problem (``cross`` receives N)."""
    A = np.asarray(plant.A)
    Bw, Bu = np.asarray(plant.B)[:, :1], np.asarray(plant.B)[:, 1:2]
    C, D = np.asarray(plant.C), np.asarray(plant.D)
    rows = [("comfort_weighted", w.comfort, sc.comfort),
            ("tyre_load_ratio", w.handling, sc.handling), ("stroke", w.stroke, sc.stroke),
            ("body_acceleration", w.body_acceleration, sc.body_acceleration)]
    Cz = np.vstack([np.sqrt(a) / s * C[plant.outputs.index(o)] for o, a, s in rows]
                   + [np.zeros(A.shape[0])])
    Dz = np.array([[np.sqrt(a) / s * D[plant.outputs.index(o), 1]] for o, a, s in rows]
                  + [[np.sqrt(w.force) / sc.force]])
    Q, R, N = Cz.T @ Cz, Dz.T @ Dz, Cz.T @ Dz
    if cross is not None:
        cross.append(N)
    P = scipy.linalg.solve_continuous_are(A, Bu, Q, R, s=N)
    K = -np.linalg.solve(R, Bu.T @ P + N.T).ravel()
    return K, float(plant.q * (Bw.T @ P @ Bw)[0, 0])


def test_covariance_sdp_matches_lyapunov():
    system = ro.build_model(CAR, ro.ViscousDamper(c=1388.0), ROAD, SPEED)
    sdp = lmi.covariance_sdp(system)
    X = ro.covariance(system)
    assert sdp.status == "optimal" and sdp.solver == "CLARABEL"
    assert np.max(np.abs(sdp.X - X)) <= 1e-7 * np.max(np.abs(X))
    ref = ro.indices_from_covariance(system, X)
    for key in ("comfort_weighted_rms_m_s2", "handling_rms", "stroke_rms_m",
                "power_mechanical_W"):
        assert sdp.indices[key] == pytest.approx(ref[key], rel=1e-6)
    # a third method: python-control's H2 norm of the comfort channel (unit-intensity input)
    control = pytest.importorskip("control")
    k = system.output_index("comfort_weighted")
    h2 = control.norm(system.to_statespace()[k, 0], 2)
    assert sdp.indices["comfort_weighted_rms_m_s2"] == pytest.approx(h2, rel=1e-6)


WEIGHTS = [
    lmi.ActiveWeights(comfort=1.0, handling=1.0, stroke=1.0, force=1.0),
    lmi.ActiveWeights(comfort=0.99, handling=0.01, stroke=0.1, force=1e-2),
    lmi.ActiveWeights(comfort=0.01, handling=0.99, stroke=1e-3, force=1e-3),
    # no stroke weight: well-posed with a spring k2 > 0 (measured, see regenopt.lmi notes)
    lmi.ActiveWeights(comfort=1.0, handling=1.0, stroke=0.0, force=1.0),
    # unweighted body acceleration: D_z ≠ 0 in a state row, genuine cross terms N = C_zᵀD_z;
    # it also keeps the problem regular without a force weight
    lmi.ActiveWeights(comfort=0.0, handling=1.0, stroke=0.1, force=0.1, body_acceleration=1.0),
    lmi.ActiveWeights(comfort=0.5, handling=0.5, stroke=0.1, force=0.0, body_acceleration=0.3),
]


@pytest.mark.parametrize("damping", [0.0, 1388.0])
@pytest.mark.parametrize("weights", WEIGHTS, ids=["balanced", "comfort", "handling", "no-stroke",
                                                  "body-acc", "body-acc-no-force"])
def test_state_feedback_matches_riccati(weights, damping):
    plant = lmi.active_plant(CAR, ROAD, SPEED, damping=damping)
    sc = lmi.ObjectiveScales()
    design = lmi.h2_state_feedback(plant, weights, sc)
    cross: list = []
    K_ref, J_ref = riccati(plant, weights, sc, cross)
    assert (np.max(np.abs(cross[0])) > 0) == (weights.body_acceleration > 0)
    assert design.status == "optimal" and design.accurate
    # objective: tolerance from the solver's 1e-10 gap, rechecked by Lyapunov to 1e-6
    assert design.objective == pytest.approx(J_ref, rel=1e-6)
    assert design.objective_closed_loop == pytest.approx(J_ref, rel=1e-6)
    # gains: the objective is flat (quadratic) in K, so K is only ~sqrt(gap) accurate;
    # measured relative errors 1e-6 .. 3e-4
    assert np.max(np.abs(design.gain - K_ref)) <= 2e-3 * np.max(np.abs(K_ref))


def test_closed_loop_indices_recomputed_by_core_match_objective(plant0):
    w = lmi.ActiveWeights(comfort=0.7, handling=0.3, stroke=0.05, force=0.02,
                          body_acceleration=0.1)
    sc = lmi.ObjectiveScales(comfort=1.2, handling=0.2, stroke=0.02, force=500.0,
                             body_acceleration=2.0)
    design = lmi.h2_state_feedback(plant0, w, sc)
    cl = lmi.closed_loop(plant0, design.gain)
    idx = ro.indices_from_covariance(cl, ro.covariance(cl))
    J = (w.comfort * (idx["comfort_weighted_rms_m_s2"] / sc.comfort) ** 2
         + w.handling * (idx["handling_rms"] / sc.handling) ** 2
         + w.stroke * (idx["stroke_rms_m"] / sc.stroke) ** 2
         + w.force * (design.actuator_force_rms_N / sc.force) ** 2
         + w.body_acceleration * (idx["body_accel_rms_m_s2"] / sc.body_acceleration) ** 2)
    assert J == pytest.approx(design.objective, rel=1e-6)
    assert idx["comfort_weighted_rms_m_s2"] == pytest.approx(
        design.indices["comfort_weighted_rms_m_s2"], rel=1e-12)


@pytest.mark.parametrize("weights", WEIGHTS[:3], ids=["balanced", "comfort", "handling"])
def test_actuator_absorbs_road_power_karnopp(plant0, weights):
    design = lmi.h2_state_feedback(plant0, weights)
    road_power = CAR.k1 * plant0.q / 2  # Karnopp: mean road power input, white ẋ0, c1 = 0
    assert design.actuator_power_absorbed_W == pytest.approx(road_power, rel=1e-8)
    assert design.actuator_power_W < 0  # the actuator absorbs: E[u (v2 - v1)] < 0


def test_power_balance_with_passive_damper():
    plant = lmi.active_plant(CAR, ROAD, SPEED, damping=800.0)
    design = lmi.h2_state_feedback(plant, WEIGHTS[0])
    total = design.actuator_power_absorbed_W + design.indices["power_mechanical_W"]
    assert total == pytest.approx(CAR.k1 * plant.q / 2, rel=1e-8)
    assert design.indices["power_mechanical_W"] > 0


def _passive_front(n_c: int = 9, n_k: int = 6):
    """Brute-force passive designs (c, k2) and their non-dominated (comfort, handling)."""
    pts = []
    for c in np.geomspace(150.0, 4000.0, n_c):
        for k2 in np.geomspace(6e3, 4e4, n_k):
            p = ro.evaluate(dataclasses.replace(CAR, k2=k2), ro.ViscousDamper(c=c), ROAD, SPEED)
            pts.append((p.comfort_weighted_rms_m_s2, p.handling_rms, c, k2))
    pts.sort()
    front, best = [], np.inf
    for p in pts:
        if p[1] < best:
            best = p[1]
            front.append(p)
    return front


@pytest.mark.slow  # 24 SDP solves: 3-7 s
def test_active_front_dominates_passive_front(plant0):
    passive = _passive_front()
    weights = lmi.weight_sweep(24, handling_ratio=(1e-2, 30.0), stroke=1e-3, force=1e-3)
    active = lmi.active_front(plant0, weights)
    assert all(d.accurate for d in active)
    # 1. a passive design is one particular gain u = -c (v2 - v1) - (k2' - k2) z2 of the
    #    same plant, so its weighted objective is never below the H2 optimum
    C = np.asarray(plant0.C)
    sv, st = C[plant0.outputs.index("suspension_velocity")], C[plant0.outputs.index("stroke")]
    for d in active[::8]:
        for comfort, handling, c, k2 in passive:
            K = -c * sv - (k2 - CAR.k2) * st
            cl = lmi.closed_loop(plant0, K)
            X = ro.covariance(cl)
            idx = ro.indices_from_covariance(cl, X)
            assert idx["handling_rms"] == pytest.approx(handling, rel=1e-9)
            w, sc = d.weights, d.scales
            J = (w.comfort * (comfort / sc.comfort) ** 2 + w.handling * (handling / sc.handling)
                 ** 2 + w.stroke * (idx["stroke_rms_m"] / sc.stroke) ** 2
                 + w.force * float(K @ X @ K) / sc.force ** 2)
            assert d.objective <= J * (1 + 1e-9)
    # 2. on the comfort-handling axes every passive front point is dominated by a bound point
    pts = [(d.indices["comfort_weighted_rms_m_s2"], d.indices["handling_rms"]) for d in active]
    for comfort, handling, *_ in passive:
        assert any(a <= comfort and b <= handling for a, b in pts), (comfort, handling)


def _lqr_with_limit(plant, w, field, rms_of, limit):
    """LQR whose weight ``field`` is tuned (brentq on its log) until ``rms_of`` == ``limit``:
    the multiplier of an active limit acts as that weight."""
    sc = lmi.ObjectiveScales()
    A, Bw, Bu = np.asarray(plant.A), np.asarray(plant.B)[:, :1], np.asarray(plant.B)[:, 1:2]

    def excess(log_weight):
        K, _ = riccati(plant, dataclasses.replace(w, **{field: getattr(w, field)
                                                         + np.exp(log_weight)}), sc)
        X = plant.q * scipy.linalg.solve_continuous_lyapunov(A + Bu @ K[None, :], -Bw @ Bw.T)
        return np.sqrt(rms_of(K, X)) - limit

    log_w = scipy.optimize.brentq(excess, -25.0, 10.0, xtol=1e-12)
    return riccati(plant, dataclasses.replace(w, **{field: getattr(w, field)
                                                     + np.exp(log_w)}), sc)[0]


def test_force_limit_instead_of_force_weight(plant0):
    w = lmi.ActiveWeights(comfort=1.0, handling=1.0, stroke=0.1, force=0.0)
    design = lmi.h2_state_feedback(plant0, w, force_rms_max=600.0)
    assert design.status == "optimal"
    assert design.actuator_force_rms_N == pytest.approx(600.0, rel=1e-5)  # the limit is active
    K_ref = _lqr_with_limit(plant0, w, "force", lambda K, X: K @ X @ K, 600.0)
    assert np.max(np.abs(design.gain - K_ref)) <= 2e-3 * np.max(np.abs(K_ref))


def test_stroke_limit_matches_tuned_riccati(plant0):
    w = lmi.ActiveWeights(comfort=1.0, handling=0.2, stroke=0.0, force=1e-2)
    limit = 0.012  # [m]; the unconstrained optimum has a larger RMS stroke
    free = lmi.h2_state_feedback(plant0, w)
    assert free.indices["stroke_rms_m"] > limit
    design = lmi.h2_state_feedback(plant0, w, stroke_rms_max=limit)
    assert design.indices["stroke_rms_m"] == pytest.approx(limit, rel=1e-5)
    assert design.objective >= free.objective
    row = np.asarray(plant0.C)[plant0.outputs.index("stroke")]
    K_ref = _lqr_with_limit(plant0, w, "stroke", lambda K, X: row @ X @ row, limit)
    assert np.max(np.abs(design.gain - K_ref)) <= 2e-3 * np.max(np.abs(K_ref))


def test_active_plant_matches_hand_written_quarter_car():
    """Oracle written independently of regenopt.model: the actuator's sign convention."""
    c = 900.0
    plant = lmi.active_plant(CAR, ROAD, SPEED, damping=c, weighting=None)
    m1, m2, k1, k2 = CAR.m1, CAR.m2, CAR.k1, CAR.k2
    # x = (z1 = x1 - x0, z2 = x2 - x1, v1, v2), inputs (w = road velocity, u)
    A = np.array([[0, 0, 1, 0], [0, 0, -1, 1],
                  [-k1 / m1, k2 / m1, -c / m1, c / m1], [0, -k2 / m2, c / m2, -c / m2]])
    B = np.array([[-1, 0], [0, 0], [0, -1 / m1], [0, 1 / m2]])
    assert plant.states == ("tyre_deflection", "stroke", "wheel_velocity", "body_velocity")
    assert plant.inputs == ("w", "actuator_force")
    np.testing.assert_allclose(plant.A, A, rtol=1e-14, atol=0)
    np.testing.assert_allclose(plant.B, B, rtol=1e-14, atol=0)


def test_no_force_weight_is_singular(plant0):
    w = lmi.ActiveWeights(comfort=1.0, handling=1.0, stroke=1.0, force=0.0)
    with pytest.raises(ModelError, match=r"singular H2 problem: weights.force = 0"):
        lmi.h2_state_feedback(plant0, w)


def test_no_stroke_weight_without_spring_is_undetectable():
    plant = lmi.active_plant(dataclasses.replace(CAR, k2=1.0), ROAD, SPEED)  # placeholder k2
    values = dict(plant.parameters, k2=0.0)  # fully active: the actuator replaces the spring
    plant = ro.assemble(plant.structure, values)
    w = lmi.ActiveWeights(comfort=1.0, handling=1.0, stroke=0.0, force=1.0)
    with pytest.raises(ModelError, match=r"undetectable H2 problem: the mode at s = .*'stroke'"
                                         r".*give weights.stroke > 0 or stroke_rms_max"):
        lmi.h2_state_feedback(plant, w)
    ok = lmi.h2_state_feedback(plant, dataclasses.replace(w, stroke=0.1))
    assert ok.status == "optimal"


def test_plant_without_actuator_rejected():
    system = ro.build_model(CAR, ro.ViscousDamper(c=1388.0), ROAD, SPEED)
    with pytest.raises(ModelError, match="no 'actuator_force' input"):
        lmi.h2_state_feedback(system, WEIGHTS[0])


def test_unscaled_formulation_is_rejected_not_returned(plant0):
    with pytest.raises(SolverError, match=r"CLARABEL failed with status '(solver_error|"
                                          r"optimal_inaccurate)'.*scaling='none'"):
        lmi.h2_state_feedback(plant0, WEIGHTS[0], scaling="none", method="lmi")


def test_bad_weights_named():
    with pytest.raises(ro.ParameterError, match=r"force \(weight of the actuator force\) "
                                                r"must be >= 0 \[-\]; got -1.0"):
        lmi.ActiveWeights(force=-1.0)
    with pytest.raises(ro.ParameterError, match=r"stroke \(RMS scale of the stroke\) "
                                                r"must be > 0 \[m\]; got 0.0"):
        lmi.ObjectiveScales(stroke=0.0)
    with pytest.raises(ro.ParameterError, match=r"force_rms_max must be > 0 \[N\]; got 0.0"):
        lmi.h2_state_feedback(lmi.active_plant(CAR, ROAD, SPEED), WEIGHTS[0], force_rms_max=0)


def test_inaccurate_solve_warned_flagged_and_never_plotted(plant0):
    # one pass scaled by the reference gain: CLARABEL ends 'optimal_inaccurate' on this
    # handling-heavy weighting (studies/benchmarks/lmi_scaling.py)
    w = lmi.weight_sweep(4, handling_ratio=(1e-3, 1e3), stroke=0.1, force=1e-2)[-1]
    with pytest.warns(RuntimeWarning, match=r"CLARABEL status 'optimal_inaccurate'.*"
                                            r"scaling='reference'.*use scaling='self'"):
        design = lmi.h2_state_feedback(plant0, w, scaling="reference", on_inaccurate="warn",
                                        method="lmi")
    assert design.accurate is False and design.as_dict()["accurate"] is False
    with pytest.raises(ro.ParameterError, match=r"accurate designs only; got status "
                                                r"\['optimal_inaccurate'\]"):
        lmi.bound_figure([design])
    assert lmi.h2_state_feedback(plant0, w).accurate  # the default self-scaling succeeds


def test_covariance_sdp_of_undamped_model_fails_with_status():
    system = ro.build_model(CAR, ro.ViscousDamper(c=0.0), ROAD, SPEED)  # no damping at all
    with pytest.raises(SolverError, match=r"CLARABEL failed with status '\w+'; the model may "
                                          r"be unstable"):
        lmi.covariance_sdp(system)


# ---------------------------------------------------------------------------------------------
# Half car: several actuators, the wheelbase delay as Padé preview states
#
# References: the Padé approximant from its defining coefficients (np.polyval, independent of
# the cascade realisation); the exact delay covariance of regenopt.lyapunov (checked on main
# against frequency-domain quadrature); the quarter-car bounds of the two equivalent quarter
# cars of a half car with dynamic index 1 (params.HalfCar.equivalent_quarter_cars), themselves
# checked against Riccati above.

HALF = ro.get_vehicle("zuo2013-half-car")
HALF1 = dataclasses.replace(HALF, I_pitch=HALF.m_body * HALF.a * HALF.b)  # dynamic index 1


@pytest.mark.parametrize("order", [1, 2, 5, 8, 12])
def test_pade_delay_is_the_diagonal_pade_approximant(order):
    tau = 0.1007
    Ap, Bp, Cp, Dp = lmi.pade_delay(tau, order)
    from math import factorial
    c = [factorial(2 * order - k) * factorial(order)
         / (factorial(2 * order) * factorial(k) * factorial(order - k)) for k in range(order + 1)]
    for w in (0.3, 5.0, 40.0, 200.0):
        H = Cp @ np.linalg.solve(1j * w * np.eye(order) - Ap, Bp) + Dp
        ref = np.polyval(c[::-1], -1j * w * tau) / np.polyval(c[::-1], 1j * w * tau)
        assert abs(H - ref) <= 1e-9 and abs(abs(H) - 1.0) <= 1e-12  # all-pass
    assert np.max(np.linalg.eigvals(Ap).real) < 0
    H_low = Cp @ np.linalg.solve(1j * 1.0 * np.eye(order) - Ap, Bp) + Dp
    assert abs(H_low - np.exp(-1j * tau)) <= 1e-3  # a delay at low frequency


def test_pade_order_checked():
    with pytest.raises(ro.ParameterError, match=r"pade_order must be an integer >= 0; got -1"):
        lmi.pade_delay(0.1, -1)


def test_pade_error_of_passive_half_car_measured_and_decreasing():
    system = ro.build_model(HALF, ro.ViscousDamper(c=1388.0), ROAD, SPEED)
    rows = lmi.pade_error(system, [0, 2, 4, 6, 8, 10])
    errors = [r["max_rel_error"] for r in rows]
    assert errors == sorted(errors, reverse=True)  # converges with the order
    assert errors[0] > 0.1                         # no delay model at all: wrong
    assert errors[4] < 1e-5                        # N = 8: measured 2.3e-6


@pytest.mark.parametrize("mph, order", [(60, 8), (30, 12)])
def test_pade_order_chosen_by_measured_error(mph, order):
    plant = lmi.active_plant(HALF, ROAD, ro.mph(mph))
    assert plant.metadata["delay_preview"]["order"] == order
    err = lmi.reference_pade_error(plant)["max_rel_error"]
    assert err <= lmi.PADE_ERROR_TARGET
    smaller = lmi.active_plant(HALF, ROAD, ro.mph(mph), pade_order=order - 2)
    assert lmi.reference_pade_error(smaller)["max_rel_error"] > lmi.PADE_ERROR_TARGET


def test_restore_delay_inverts_preview_plant():
    system = ro.build_model(HALF, ro.ViscousDamper(c=1388.0), ROAD, SPEED)
    preview = lmi.preview_plant(system, 6)
    assert preview.noise.channels == ("front.w",) and len(preview.states) == \
        len(system.states) + 6
    back = lmi.restore_delay(preview)
    assert back.noise.delays[1] == pytest.approx((HALF.a + HALF.b) / SPEED, rel=1e-15)
    X, Xb = ro.covariance(system), ro.covariance(back)
    n = len(system.states)
    assert np.max(np.abs(Xb[:n, :n] - X)) <= 1e-12 * np.max(np.abs(X))
    with pytest.raises(ModelError, match=r"delayed road inputs.*not an LMI.*preview_plant"):
        lmi.h2_state_feedback(lmi.restore_delay(lmi.active_plant(HALF, ROAD, SPEED)),
                              lmi.HalfCarWeights(handling=1.0, force=0.01))


def _quarter_car_bounds(weights):
    return {c: lmi.h2_state_feedback(lmi.active_plant(q, ROAD, SPEED, weighting=None), weights)
            for c, q in HALF1.equivalent_quarter_cars().items()}


def _corner_objective(design, corner, w):
    i, sc = design.indices, design.scales
    return (w.handling * (i[f"{corner}.handling_rms"] / sc.handling) ** 2
            + w.stroke * (i[f"{corner}.stroke_rms_m"] / sc.stroke) ** 2
            + w.force * (design.actuator_forces_rms_N[f"{corner}.actuator_force"]
                         / sc.force) ** 2)


def test_half_car_bound_at_dynamic_index_1_is_two_quarter_car_bounds():
    """Per-axle handling, stroke and force weights: the objective decomposes. With the rear
    input the front input itself (Padé order 0) the bound is the sum of the equivalent
    quarter cars' bounds (the LQR gain does not depend on the noise correlation); with the
    delay (order 8) the front axle is still its quarter car's bound, the rear is lower (the
    controller previews the rear road in the front road)."""
    aw = lmi.ActiveWeights(comfort=0.0, handling=1.0, stroke=0.1, force=0.01)
    hw = lmi.HalfCarWeights(comfort={}, handling=1.0, stroke=0.1, force=0.01)
    quarter = _quarter_car_bounds(aw)
    same = lmi.h2_state_feedback(lmi.active_plant(HALF1, ROAD, SPEED, weighting=None,
                                                  pade_order=0), hw)
    # tolerance: the half-car SDP's 1e-8 gap, accepted against the core recheck at 1e-6
    assert same.objective == pytest.approx(sum(d.objective for d in quarter.values()), rel=1e-6)
    preview = lmi.h2_state_feedback(lmi.active_plant(HALF1, ROAD, SPEED, weighting=None), hw)
    for design in (same, preview):
        assert design.status == "optimal" and design.pade_order in (0, 8)
        assert _corner_objective(design, "front", aw) == pytest.approx(
            quarter["front"].objective, rel=1e-6)
        assert design.indices["front.handling_rms"] == pytest.approx(
            quarter["front"].indices["handling_rms"], rel=1e-4)
    assert _corner_objective(same, "rear", aw) == pytest.approx(quarter["rear"].objective,
                                                                rel=1e-6)
    # preview: measured 0.627 against 1.637 (order 8, 60 mph)
    assert _corner_objective(preview, "rear", aw) < 0.5 * quarter["rear"].objective


def test_half_car_bound_dominates_passive_nominal():
    plant = lmi.active_plant(HALF, ROAD, SPEED)
    nominal = ro.evaluate(HALF, ro.ViscousDamper(c=1388.0), ROAD, SPEED).flat()
    weights = lmi.half_car_weight_sweep(4, handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)
    bound = lmi.active_front(plant, weights)
    assert all(d.accurate and d.status == "optimal" for d in bound)
    # 1. the passive car is one gain of the preview plant (c on each stroke velocity, 0 on
    #    the preview states): its weighted objective is never below the bound, and on the
    #    preview plant its indices are the exact-delay ones up to the Padé error
    C = np.asarray(plant.C)
    K = -1388.0 * np.vstack([C[plant.output_index(f"{c}.suspension_velocity")]
                             for c in ("front", "rear")])
    cl = lmi.closed_loop(plant, K)
    X = ro.covariance(cl)
    idx = ro.indices_from_covariance(cl, X)
    for key in ("driver.comfort_weighted_rms_m_s2", "front.handling_rms", "rear.handling_rms",
                "pitch_accel_rms_rad_s2"):
        assert idx[key] == pytest.approx(nominal[key], rel=1e-5)
    X_exact = ro.covariance(lmi.restore_delay(cl))  # the passive car with the exact delay
    for d in bound:
        Cz, Dz = lmi.performance_matrices(plant, d.weights, d.scales)
        Ccl = Cz + Dz @ K
        assert d.objective <= float(np.trace(Ccl @ X @ Ccl.T)) * (1 + 1e-9)
        # and without any Padé error: the exact optimum with the delay
        assert d.objective_exact_preview <= float(np.trace(Ccl @ X_exact @ Ccl.T))
        assert d.objective_closed_loop == pytest.approx(d.objective, rel=1e-6)
        assert np.isfinite(d.objective_exact_delay)  # the same controller, exact delay
    # 2. on the axes of the figure (driver's comfort, worst axle's handling)
    c_key, h_key = lmi.bound_axes(bound[0])
    assert (c_key, h_key) == ("driver.comfort_weighted_rms_m_s2", "handling_rms_worst")
    assert any(d.indices[c_key] <= nominal[c_key] and d.indices[h_key] <= nominal[h_key]
               for d in bound)
    record = lmi.front_record(bound, plant)
    assert record["per"] == "vehicle" and record["pade_order"] == 8
    assert 0 < record["pade_error"]["max_rel_error"] < 1e-4  # measured 2e-6 (N = 8, 60 mph)
    point = record["points"][0]
    for key in ("front.handling_rms", "rear.actuator_force_rms_N", "actuator_power_W",
                "driver.comfort_weighted_rms_m_s2", "handling_rms_worst"):
        assert np.isfinite(point[key])
    assert point["weights"]["driver.comfort"] > 0 and "front.handling" in point["weights"]
    assert set(point["gain"]) == {"front.actuator_force", "rear.actuator_force"}
    assert "front.handling_rms" in point["exact_delay"]


def test_half_car_actuators_absorb_road_power_without_delay():
    """Karnopp per wheel: with the rear input the front input itself (Padé order 0, one white
    input) and no tyre damping, the road does mean work k1 q/2 on each wheel whatever the
    feedback, and with no passive damper all of it leaves through the two actuators. With
    preview (order > 0) the rear wheel's balance changes: the controller knows its road."""
    plant = lmi.active_plant(HALF, ROAD, SPEED, pade_order=0)
    w = lmi.HalfCarWeights(comfort={"driver": 1.0}, handling=0.5, stroke=1e-3, force=1e-3)
    design = lmi.h2_state_feedback(plant, w)
    road_power = (HALF.front.k1 + HALF.rear.k1) * plant.q / 2
    assert design.actuator_power_absorbed_W == pytest.approx(road_power, rel=1e-8)
    assert design.actuator_power_W == pytest.approx(sum(design.actuator_powers_W.values()),
                                                    rel=1e-12)


def test_covariance_sdp_of_half_car_with_exact_delay():
    """The SDP analysis takes the unit noise intensity of regenopt.lyapunov (both road
    channels and the exact delay term, an indefinite Q): its minimum is the Lyapunov
    solution."""
    system = ro.build_model(HALF, ro.ViscousDamper(c=1388.0), ROAD, SPEED, weighting=None)
    sdp = lmi.covariance_sdp(system)
    X = ro.covariance(system)
    assert sdp.status == "optimal"
    assert np.max(np.abs(sdp.X - X)) <= 1e-6 * np.max(np.abs(X))
    ref = ro.indices_from_covariance(system, X)
    for key in ("front.handling_rms", "rear.handling_rms", "pitch_accel_rms_rad_s2"):
        assert sdp.indices[key] == pytest.approx(ref[key], rel=1e-6)


@pytest.mark.slow  # an order-12 solve: 5-9 s
def test_exact_preview_optimum_is_the_limit_of_the_pade_bound():
    """The closed form of exact_preview_objective (LQ cost-to-go with the rear impulse known
    τ ahead) against the Padé bound of growing order (measured J*_N: 0.9475, 0.9398
    for N = 8, 12 against 0.93993), and its no-preview part against the core's exact
    delay covariance of the LQR gain (the bound of the plant whose rear road is the front
    road, N = 0: the LQR gain does not depend on the noise correlation)."""
    w = lmi.half_car_weight_sweep(3, handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)[1]
    exact = lmi.exact_preview_objective(lmi.active_plant(HALF, ROAD, SPEED), w)
    J = exact["objective_preview"]
    for order, tol in ((8, 1e-2), (12, 1e-3)):
        design = lmi.h2_state_feedback(lmi.active_plant(HALF, ROAD, SPEED, pade_order=order), w)
        assert design.objective == pytest.approx(J, rel=tol)
        assert design.objective_exact_preview == pytest.approx(J, rel=1e-12)
    # the no-preview part: the LQR gain (scipy's Riccati) with the exact delay, by the core
    plant0 = lmi.active_plant(HALF, ROAD, SPEED, pade_order=0)
    Cz, Dz = lmi.performance_matrices(plant0, w)
    cols = [plant0.input_index(u) for u in ("front.actuator_force", "rear.actuator_force")]
    A, Bu = np.asarray(plant0.A), np.asarray(plant0.B)[:, cols]
    P = scipy.linalg.solve_continuous_are(A, Bu, Cz.T @ Cz, Dz.T @ Dz, s=Cz.T @ Dz)
    K = -np.linalg.solve(Dz.T @ Dz, Bu.T @ P + Dz.T @ Cz)
    cl = lmi.restore_delay(lmi.closed_loop(plant0, K))
    assert cl.noise.delays[1] > 0
    Ccl = Cz + Dz @ K
    J_lqr = float(np.trace(Ccl @ ro.covariance(cl) @ Ccl.T))
    assert J_lqr == pytest.approx(exact["objective_no_preview"], rel=1e-9)
    assert J < 0.8 * exact["objective_no_preview"]  # preview is worth 27 % here
