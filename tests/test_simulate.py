"""Tests of regenopt.simulate: exact discretisation, recursion, and the Monte Carlo proof that
time averages agree with the H2 indices (regenopt.h2.evaluate) within computed intervals.

Confidence intervals are batch means (20 consecutive batches, Student t, delta method for the
non-linear indices); :func:`test_batch_means_interval_matches_exact_variance` checks them against
the exact variance of the sample mean computed from the autocovariance of the discrete process.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.stats

import regenopt as ro
from regenopt.errors import ModelError, ParameterError
from regenopt.profile import synthesize_profile
from regenopt.simulate import (
    _propagate_modal,
    _propagate_schur,
    discretise,
    indices_from_output_moments,
    mean_square_standard_error,
    simulate_profile,
    simulate_road,
    simulate_white,
)

CAR = ro.get_vehicle("zuo2013-midsize")
PASSIVE = ro.ViscousDamper(c=1388.0)
TRANSDUCER = ro.TRANSDUCER_PRESETS["ref-ballscrew"].with_load(2.0)   # L = 2 mH, J = 3e-5
ROADS = {"iso8608": ro.Road.iso8608_class("C"), "zuo2013": ro.Road.zuo2013(64e-7)}
SUSPENSIONS = {"passive": PASSIVE, "transducer": TRANSDUCER}
SPEED = 20.0


def model(suspension, road, weighting="iso2631"):
    return ro.build_model(CAR, suspension, road, SPEED, weighting=weighting)


# --- discretisation --------------------------------------------------------------------------

@pytest.mark.parametrize("step", [1e-3, 2e-2, 0.5])
def test_van_loan_covariance_preserves_the_stationary_covariance(step):
    """Second method: for stable A, Qd = X - Phi X Phi^T with X the Lyapunov solution.

    The oracle is limited by the accuracy of X (Bartels-Stewart; the Lyapunov residual scaled by
    the state standard deviations is ~1e-8 for this stiff model), hence 2e-9."""
    system = model(TRANSDUCER, ro.Road.iso8608_class("C", cutoff=1.0))
    d = discretise(system, step)
    X = ro.covariance(system)
    scale = np.sqrt(np.outer(np.diag(X), np.diag(X)))
    assert np.max(np.abs(d.Qd - (X - d.Phi @ X @ d.Phi.T)) / scale) < 2e-9
    A = np.asarray(system.A)
    B = np.asarray(system.B)[:, 0]
    assert np.allclose(d.Phi, scipy.linalg.expm(A * step), rtol=1e-12, atol=1e-14)
    # Gamma0 = A^-1 (Phi - I) B, Gamma1 = A^-1 (Gamma0 - h B) (integration by parts)
    g0 = np.linalg.solve(A, (d.Phi - np.eye(len(B))) @ B)
    assert np.allclose(d.Gamma0, g0, rtol=1e-8, atol=1e-14 * np.abs(g0).max())
    g1 = np.linalg.solve(A, g0 - step * B)
    # (the oracle loses digits to cancellation in Gamma0 - h B: compare at 1e-10 of the largest)
    assert np.allclose(d.Gamma1, g1, rtol=1e-6, atol=1e-10 * np.abs(g1).max())


@pytest.mark.parametrize("propagate", ["modal", "schur"])
def test_recursion_matches_a_plain_loop(propagate, monkeypatch):
    import regenopt.simulate as S

    monkeypatch.setattr(S, "_CHUNK", 97)        # exercise the chunk boundaries
    system = model(TRANSDUCER, ro.Road.iso8608_class("C", cutoff=1.0))
    Phi = discretise(system, 1e-3).Phi
    n = Phi.shape[0]
    rng = np.random.default_rng(0)
    G = rng.standard_normal((n, 3))
    E = rng.standard_normal((3, 1000))
    x0 = rng.standard_normal(n)
    ref = np.empty((1000, n))
    x = x0.copy()
    for k in range(1000):                        # the oracle: x[k+1] = Phi x[k] + G e[k]
        ref[k] = x
        x = Phi @ x + G @ E[:, k]
    drive = lambda k0, k1: E[:, k0:k1]            # noqa: E731
    if propagate == "modal":
        lam, W = np.linalg.eig(Phi)
        out = _propagate_modal(lam, W, x0, G, drive, 1000)
    else:
        out = _propagate_schur(Phi, x0, G, drive, 1000)
    assert np.max(np.abs(out - ref)) < 1e-11 * np.max(np.abs(ref))


# --- Monte Carlo proof: white road velocity ---------------------------------------------------

def _family_level(n_indices, family=0.01):
    """Bonferroni: per-index level so that all indices pass together with prob. >= 1 - family."""
    return 1.0 - family / n_indices


@pytest.mark.parametrize("convention", list(ROADS))
@pytest.mark.parametrize("kind", list(SUSPENSIONS))
def test_white_noise_time_averages_agree_with_h2(convention, kind):
    road, suspension = ROADS[convention], SUSPENSIONS[kind]
    weighting = "iso2631" if kind == "transducer" else "zuo-nayfeh"
    system = model(suspension, road, weighting)
    h2 = ro.evaluate(CAR, suspension, road, SPEED, weighting=weighting).indices()
    sim = simulate_white(system, duration=4000.0, fs=100.0, seed=20261214)
    ci = sim.confidence(level=_family_level(len(h2)))
    assert set(ci) <= set(h2)
    for key, (value, half) in ci.items():
        if h2[key] == 0.0:                       # c_0 = 0: exactly zero both ways
            assert value == 0.0
            continue
        informative = 0.5 if key == "liftoff_probability" else 0.1   # a Gaussian tail: wide
        assert 0.0 < half < informative * abs(h2[key]), key
        assert abs(value - h2[key]) <= half, (key, value, half, h2[key])


def test_monte_carlo_detects_a_wrong_intensity():
    """The same check fails when the simulated q is 5 % off (the test can fail)."""
    import dataclasses

    system = model(PASSIVE, ROADS["iso8608"], None)
    wrong = dataclasses.replace(system, q=1.05 * system.q)
    h2 = ro.evaluate(CAR, PASSIVE, ROADS["iso8608"], SPEED, weighting=None).indices()
    value, half = simulate_white(wrong, duration=4000.0, fs=100.0,
                                 seed=3).confidence()["power_mechanical_W"]
    assert abs(value - h2["power_mechanical_W"]) > half


@pytest.mark.parametrize("output", ["stroke", "suspension_velocity", "current"])
def test_batch_means_interval_matches_exact_variance(output):
    """The batch-means standard error agrees with the exact one (autocovariance, Isserlis).

    With B = 20 batches, s_B²/sigma² ~ chi²(19)/19; the two-sided 99.9 % range of s_B/sigma is
    about [0.58, 1.52].
    """
    system = model(TRANSDUCER, ROADS["iso8608"])
    fs, duration = 100.0, 4000.0
    sim = simulate_white(system, duration=duration, fs=fs, seed=99)
    y2 = sim.output(output) ** 2
    b = y2.reshape(20, -1).mean(axis=1)
    se_batch = np.std(b, ddof=1) / math.sqrt(20)
    se_exact = mean_square_standard_error(system, 1.0 / fs, sim.n_samples, output)
    lo, hi = (math.sqrt(scipy.stats.chi2.ppf(p, 19) / 19) for p in (0.0005, 0.9995))
    assert lo < se_batch / se_exact < hi
    # and the estimate itself lies within 4 exact standard errors of the H2 mean square
    X = ro.covariance(system)
    c = np.asarray(system.C)[system.output_index(output)]
    assert abs(np.mean(y2) - c @ X @ c) < 4 * se_exact


def test_white_noise_run_is_reproducible_and_stationary_from_the_start():
    system = model(PASSIVE, ROADS["zuo2013"], None)
    a = simulate_white(system, duration=50.0, fs=200.0, seed=5).states
    b = simulate_white(system, duration=50.0, fs=200.0, seed=5).states
    assert np.array_equal(a, b)
    # the first state is drawn from the stationary covariance X (no start-up transient):
    # S S^T = X for the square root used, and x[0] = S xi with xi the generator's first draws
    import regenopt.simulate as S

    X = ro.covariance(system)
    scale = np.sqrt(np.diag(X))
    root = S._sqrt_psd(X, scale)
    assert np.allclose(root @ root.T, X, rtol=1e-10, atol=1e-12 * np.max(np.abs(X)))
    xi = np.random.default_rng(5).standard_normal(X.shape[0])
    assert np.allclose(a[0], root @ xi, rtol=1e-12, atol=0.0)


# --- profile input ------------------------------------------------------------------------------

def periodic_response_mean_squares(system, x0, step):
    """Oracle: mean squares of the outputs in the periodic steady state, by the DFT.

    For a periodic input sequence the discrete system's periodic response is
    Y_k = H(z_k) X0_k with z_k = exp(2 pi i k/K) and
    H(z) = C (zI - Phi)^-1 (Gamma0 a(z) + Gamma1 b(z)) + D a(z), a = (z - 1)/h + omega0,
    b = omega0 (z - 1)/h; then mean(y²) = sum |Y_k|²/K² (Parseval). Independent of the
    time recursion.
    """
    d = discretise(system, step)
    omega0 = system.parameters["omega0"] if system.structure.road_cutoff else 0.0
    K = x0.size
    X0 = np.fft.fft(x0)
    z = np.exp(2j * np.pi * np.arange(K) / K)
    a = (z - 1) / step + omega0
    b = omega0 * (z - 1) / step
    n = d.Phi.shape[0]
    C = np.asarray(system.C)
    D = np.asarray(system.D)[:, 0]
    out = np.zeros(C.shape[0])
    for k in range(0, K, 4096):
        zz = z[k:k + 4096]
        rhs = (d.Gamma0[None, :] * a[k:k + 4096, None] + d.Gamma1[None, :] * b[k:k + 4096, None])
        states = np.linalg.solve(zz[:, None, None] * np.eye(n) - d.Phi, rhs[..., None])[..., 0]
        Y = (states @ C.T + a[k:k + 4096, None] * D) * X0[k:k + 4096, None]
        out += np.sum(np.abs(Y) ** 2, axis=0)
    return out / K**2


@pytest.mark.parametrize("road", [ROADS["iso8608"], ro.Road.zuo2013(16e-7, cutoff=1.5)])
def test_profile_run_equals_frequency_domain_oracle(road):
    system = model(TRANSDUCER, road)
    prof = synthesize_profile(road, length=SPEED * 100.0, spacing=0.05, seed=1, speed=SPEED)
    sim = simulate_road(system, prof)
    ms = np.diag(sim.output_moments()[0])
    oracle = periodic_response_mean_squares(system, prof.track(0), prof.spacing / SPEED)
    assert np.allclose(ms, oracle, rtol=1e-9, atol=0.0)


@pytest.mark.parametrize("convention", list(ROADS))
@pytest.mark.parametrize("kind", list(SUSPENSIONS))
def test_profile_time_averages_converge_to_h2(convention, kind):
    """A synthesised profile driven over one period has deterministic time averages
    (Parseval: no phase randomness survives); they differ from H2 only by the band limit
    of the profile, which shrinks with the spacing (first order). Profile and H2 both take q
    from Road.intensity, so this checks the simulator against the H2 engine, not the road's
    level: an error in Road.intensity moves both alike. The level is checked against ISO 8608
    itself in tests/test_iso8608_reference.py."""
    road, suspension = ROADS[convention], SUSPENSIONS[kind]
    system = model(suspension, road)
    h2 = ro.evaluate(CAR, suspension, road, SPEED).indices()
    errors = {}
    for spacing in (0.02, 0.01):
        prof = synthesize_profile(road, length=2000.0, spacing=spacing, seed=8)
        sim = simulate_road(system, prof)
        avg = sim.time_average()
        errors[spacing] = {k: avg[k] / h2[k] - 1 for k in avg if h2[k]}
    for key, err in errors[0.01].items():
        bound = 0.05 if key == "liftoff_probability" else 0.004   # tail probability: sensitive
        assert abs(err) < bound, (key, err)
    ratio = errors[0.02]["handling_rms"] / errors[0.01]["handling_rms"]
    assert 1.5 < ratio < 2.6, ratio                     # first-order convergence in the spacing


def test_profile_mismatch_and_feedthrough_errors():
    system = model(PASSIVE, ROADS["iso8608"])
    prof = synthesize_profile(ROADS["zuo2013"], length=200.0, spacing=0.05, seed=1)
    with pytest.raises(ParameterError, match="q = "):
        simulate_road(system, prof)
    damped = ro.QuarterCar(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0, c1=100.0)
    sys_d = ro.build_model(damped, PASSIVE, ROADS["iso8608"], SPEED, weighting=None)
    sim = simulate_white(sys_d, duration=2.0, fs=100.0, seed=1)
    with pytest.raises(ModelError, match="feed-through"):
        sim.output("wheel_acceleration")
    with pytest.raises(ParameterError, match="duration"):
        simulate_white(system, duration=-1.0, fs=100.0, seed=1)


def test_index_series_reuses_the_engine_formulas():
    system = model(TRANSDUCER, ROADS["iso8608"])
    sim = simulate_white(system, duration=20.0, fs=200.0, seed=4)
    t, series = sim.index_series(sim.duration)
    avg = sim.time_average()
    for key in avg:
        assert series[key][0] == pytest.approx(avg[key], rel=1e-12)
    # one-sample windows: instantaneous electrical power R_e i(t)²
    _, inst = sim.index_series(sim.step)
    i = sim.output("current")
    assert np.allclose(inst["power_electrical_W"], 2.0 * i**2, rtol=1e-12)
    assert np.mean(inst["power_electrical_W"]) == pytest.approx(avg["power_electrical_W"],
                                                                rel=1e-10)
    # time average from output mean squares = indices_from_covariance on the state moments
    X_hat = sim.states.T @ sim.states / sim.n_samples
    direct = ro.indices_from_covariance(system, X_hat)
    for key, value in indices_from_output_moments(system, sim.output_moments()[0]).items():
        assert value == pytest.approx(float(direct[key]), rel=1e-9, abs=1e-300)


def test_profile_start_from_rest():
    """simulate_profile on a step-free record from rest: a zero road gives zero states."""
    system = model(PASSIVE, ROADS["iso8608"], None)
    sim = simulate_profile(system, np.zeros(100), fs=100.0)
    assert np.all(sim.states == 0.0)


def test_speed_trace_run_from_rest_joins_the_periodic_run():
    """Driving the same profile along a (constant) speed trace from rest: after the start-up
    transient (slowest decay rate ~1.8 1/s) the states equal those of the periodic run."""
    system = model(PASSIVE, ROADS["iso8608"], None)
    prof = synthesize_profile(ROADS["iso8608"], length=400.0, spacing=0.02, seed=6)
    periodic = simulate_road(system, prof)
    time_s = periodic.time
    x0 = prof.along(time_s, np.full_like(time_s, SPEED))
    assert np.allclose(x0, prof.track(0), atol=1e-15)
    rest = simulate_profile(system, x0, fs=1.0 / periodic.step)
    k = int(12.0 / periodic.step)
    scale = np.max(np.abs(periodic.states), axis=0)
    assert np.max(np.abs(rest.states[k:] - periodic.states[k:]) / scale) < 1e-6
    assert np.max(np.abs(rest.states[:10] - periodic.states[:10]) / scale) > 1e-3


def test_bad_seed_is_a_parameter_error():
    system = model(PASSIVE, ROADS["iso8608"], None)
    with pytest.raises(ParameterError, match="seed must be an integer >= 0"):
        simulate_white(system, duration=1.0, fs=100.0, seed=-1)


def test_index_series_with_white_feedthrough_falls_back_to_infinite_indices():
    """Tyre damping with an inerter feeds white road velocity into the body acceleration: its
    mean square is infinite in H2 and in a white run (windowed and whole-record alike)."""
    damped = ro.QuarterCar(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0, c1=100.0)
    system = ro.build_model(damped, TRANSDUCER, ROADS["iso8608"], SPEED)
    sim = simulate_white(system, duration=2.0, fs=100.0, seed=1)
    _, series = sim.index_series(0.5)
    assert np.all(np.isinf(series["body_accel_rms_m_s2"]))
    assert np.all(np.isfinite(series["stroke_rms_m"]))
    assert math.isinf(sim.time_average()["body_accel_rms_m_s2"])


# --- half car: several noise channels, the wheelbase delay ------------------------------------

HALF_CAR = ro.get_vehicle("zuo2013-half-car")
HALF_CAR_INDICES = ("front.handling_rms", "rear.handling_rms", "pitch_accel_rms_rad_s2",
                    "heave_accel_rms_m_s2", "power_mechanical_W",
                    "driver.comfort_weighted_rms_m_s2")


def half_car(suspension=PASSIVE, road=ROADS["iso8608"], weighting="iso2631", speed=SPEED):
    return ro.build_model(HALF_CAR, suspension, road, speed, weighting=weighting)


def without_delay(system):
    """The same model with the rear input undelayed (both wheels on the same road at once)."""
    import dataclasses

    return dataclasses.replace(system, noise=dataclasses.replace(
        system.noise, delays=tuple(0.0 for _ in system.noise.delays)))


def periodic_response_mean_squares_channels(system, records, step):
    """Oracle of the periodic steady state for several channels (DFT, as
    :func:`periodic_response_mean_squares`): Y_k = Σ_j H_j(z_k) X_{j,k}, channel j through
    its own Γ0/Γ1 columns and its own first-order hold."""
    d = discretise(system, step)
    omega0 = system.parameters["omega0"] if system.structure.road_cutoff else 0.0
    K = records.shape[1]
    X0 = np.fft.fft(records, axis=1)                       # (k, K)
    z = np.exp(2j * np.pi * np.arange(K) / K)
    a = (z - 1) / step + omega0
    b = omega0 * (z - 1) / step
    n = d.Phi.shape[0]
    C = np.asarray(system.C)
    D = np.asarray(system.D)[:, system.noise_columns]
    out = np.zeros(C.shape[0])
    for k in range(0, K, 2048):
        sl = slice(k, k + 2048)
        # input vector of each frequency: Σ_j (Γ0_j a + Γ1_j b) X_j
        rhs = (d.Gamma0_channels @ X0[:, sl] * a[sl] + d.Gamma1_channels @ X0[:, sl] * b[sl]).T
        states = np.linalg.solve(z[sl, None, None] * np.eye(n) - d.Phi, rhs[..., None])[..., 0]
        Y = states @ C.T + (a[sl, None] * (X0[:, sl].T @ D.T))
        out += np.sum(np.abs(Y) ** 2, axis=0)
    return out / K**2


@pytest.mark.parametrize("road", [ROADS["iso8608"], ro.Road.zuo2013(16e-7, cutoff=1.5)])
def test_half_car_profile_run_equals_frequency_domain_oracle(road):
    """Two channels, each through its own first-order hold (and road cutoff state): the time
    recursion against the DFT of the periodic response (independent of the recursion)."""
    system = half_car(TRANSDUCER, road)
    prof = synthesize_profile(road, length=SPEED * 20.0, spacing=0.05, seed=2, speed=SPEED)
    sim = simulate_road(system, prof)
    rear = sim.road_displacement_of("rear")
    # the rear wheel meets the front's road a + b = 2.7 m (54 samples) later, exactly
    assert np.array_equal(rear, np.roll(prof.track(0), 54))
    assert np.array_equal(sim.road_displacement_of("front"), prof.track(0))
    ms = np.diag(sim.output_moments()[0])
    oracle = periodic_response_mean_squares_channels(system, sim.road_displacement.T,
                                                     prof.spacing / SPEED)
    assert np.allclose(ms, oracle, rtol=1e-9, atol=0.0)


def test_half_car_delayed_profile_agrees_with_the_exact_delay_covariance():
    """Issue 10's time-domain check of the exact delay covariance (lyapunov.covariance,
    X = q (P_ff + P_rr + e^{Aτ}Y + (e^{Aτ}Y)ᵀ)): 200 s over a synthesised class-C profile,
    the rear wheel on the same road 2.7 m later; every index within its batch-means interval
    (Bonferroni over the indices, family level 99 %). Then the test that it can fail: the
    same profile with the delay removed (both wheels on the same road at the same time)
    agrees with the zero-delay covariance, and is many half-widths away from the delayed
    one in pitch acceleration (the delay is what pitches the body)."""
    system = half_car()
    h2 = ro.evaluate(HALF_CAR, PASSIVE, ROADS["iso8608"], SPEED).flat()
    prof = synthesize_profile(ROADS["iso8608"], length=SPEED * 200.0, spacing=0.01, seed=1)
    ci = simulate_road(system, prof).confidence(level=_family_level(len(HALF_CAR_INDICES)))
    for key in HALF_CAR_INDICES:
        value, half = ci[key]
        assert 0.0 < half < 0.1 * h2[key], key
        assert abs(value - h2[key]) <= half, (key, value, half, h2[key])
    undelayed = without_delay(system)
    h2_undelayed = ro.indices_from_covariance(undelayed, ro.covariance(undelayed))
    ci0 = simulate_road(undelayed, prof).confidence(level=_family_level(len(HALF_CAR_INDICES)))
    for key in HALF_CAR_INDICES:
        value, half = ci0[key]
        assert abs(value - h2_undelayed[key]) <= half, (key, value, half, h2_undelayed[key])
    value, half = ci0["pitch_accel_rms_rad_s2"]
    assert abs(value - h2["pitch_accel_rms_rad_s2"]) > 20 * half
    assert value < 0.5 * h2["pitch_accel_rms_rad_s2"]


def _augmented_delay_chain(Phi, G, groups):
    """x[k+1] = Φ x[k] + Σ_d G_d ξ[k-d] as a Markov chain on (x[k], ξ[k-1], ..., ξ[k-D])."""
    n = Phi.shape[0]
    r = G.shape[1] // len(groups)
    depth = max(groups)
    N = n + r * depth
    F = np.zeros((N, N))
    E = np.zeros((N, r))
    F[:n, :n] = Phi
    for g, d in enumerate(groups):
        block = G[:, g * r:(g + 1) * r]
        if d == 0:
            E[:n] += block
        else:
            F[:n, n + (d - 1) * r: n + d * r] += block
    E[n:n + r] = np.eye(r)                                  # the line shifts by one step
    F[n + r:, n:N - r] = np.eye(r * (depth - 1))
    return F, E


def test_delayed_white_discretisation_is_exact():
    """Second method: the discrete process with its delay line is a Markov chain; its
    stationary covariance (discrete Lyapunov equation, scipy) has the exact continuous delay
    covariance X as its state block, at any whole-step sampling, and the covariance of the
    state with the pending draws is the coupling M used for the initial state."""
    import regenopt.simulate as S

    system = half_car(TRANSDUCER, weighting=None)
    tau = float(system.noise.delays[1])
    X = ro.covariance(system)
    for steps in (1, 3):
        h = tau / steps
        Phi, G, groups = S._delayed_white_drive(system, h, S.delay_steps(system, 1.0 / h),
                                                np.sqrt(np.diag(X)))
        assert groups == (0, steps)
        F, E = _augmented_delay_chain(Phi, G, groups)
        P = scipy.linalg.solve_discrete_lyapunov(F, E @ E.T)
        n = X.shape[0]
        scale = np.sqrt(np.outer(np.diag(X), np.diag(X)))
        assert np.max(np.abs(P[:n, :n] - X) / scale) < 1e-8, steps
        # Cov(x[k], ξ[k-j]) for j = 1..D against M's block of ξ[-j]
        M = S._pending_coupling(Phi, G, groups)
        r = G.shape[1] // 2
        for j in range(1, steps + 1):
            cross = P[:n, n + (j - 1) * r: n + j * r]
            mblock = M[:, (steps - j) * r:(steps - j + 1) * r]
            assert np.allclose(cross, mblock, rtol=1e-8, atol=1e-10 * np.abs(M).max())
    # and without the delay term the state block would be visibly different
    Xu = ro.covariance(without_delay(system))
    assert np.max(np.abs(Xu - X) / scale) > 0.1


def test_delayed_white_time_averages_agree_with_the_exact_delay_covariance():
    system = half_car()
    h2 = ro.evaluate(HALF_CAR, PASSIVE, ROADS["iso8608"], SPEED).flat()
    # tau = 2.7 m / 20 m/s = 0.135 s = 27 steps at 200 Hz
    ci = simulate_white(system, duration=2000.0, fs=200.0, seed=5).confidence(
        level=_family_level(len(HALF_CAR_INDICES)))
    for key in HALF_CAR_INDICES:
        value, half = ci[key]
        assert 0.0 < half < 0.1 * h2[key], key
        assert abs(value - h2[key]) <= half, (key, value, half, h2[key])


def test_delayed_white_refuses_a_fractional_number_of_steps():
    system = half_car(weighting=None)
    with pytest.raises(ParameterError, match=r"whole steps.*13\.5 steps at fs = 100 Hz; use "
                                             r"fs = 96\.2963 Hz or 103\.704 Hz"):
        simulate_white(system, duration=10.0, fs=100.0, seed=1)


def test_half_car_fractional_wheelbase_shift_is_the_exact_band_limited_shift():
    """Spacing 0.04 m: 2.7 m is 67.5 samples; the rear record is the phase-shifted profile."""
    system = half_car(weighting=None)
    prof = synthesize_profile(ROADS["iso8608"], length=200.0, spacing=0.04, seed=3)
    sim = simulate_road(system, prof)
    assert np.allclose(sim.road_displacement_of("rear"), prof.delayed(2.7), rtol=0, atol=1e-15)
    # halfway between the samples 67 and 68 steps back: close to their mean (band-limited)
    mid = 0.5 * (np.roll(prof.track(0), 67) + np.roll(prof.track(0), 68))
    assert np.max(np.abs(sim.road_displacement_of("rear") - mid)) < 0.1 * np.std(prof.track(0))
    with pytest.raises(ParameterError, match="corner 'middle'"):
        sim.road_displacement_of("middle")
    short = synthesize_profile(ROADS["iso8608"], length=2.0, spacing=0.04, seed=3)
    with pytest.raises(ParameterError, match="longer than the wheelbase shift"):
        simulate_road(system, short)


def test_delayed_white_recursion_matches_a_plain_loop(monkeypatch):
    """The lagged drive against x[k+1] = Φ x[k] + G_0 ξ[k] + G_N ξ[k-N] written out, with the
    generator's stream re-drawn in the simulator's order (pending draws, initial state,
    chunks of 97 steps to exercise the history kept between chunks)."""
    import regenopt.simulate as S

    monkeypatch.setattr(S, "_CHUNK", 97)
    system = half_car(weighting=None)
    fs, K, seed = 200.0, 500, 11
    sim = simulate_white(system, duration=K / fs, fs=fs, seed=seed)
    X = ro.covariance(system)
    scale = np.sqrt(np.diag(X))
    Phi, G, groups = S._delayed_white_drive(system, 1.0 / fs, S.delay_steps(system, fs), scale)
    assert groups == (0, 27)
    r = G.shape[1] // 2
    rng = np.random.default_rng(seed)
    pending = rng.standard_normal((r, 27))
    M = S._pending_coupling(Phi, G, groups)
    root = S._sqrt_psd(X - M @ M.T, scale)
    x = M @ pending.T.reshape(-1) + root @ rng.standard_normal(root.shape[1])
    xi = [pending] + [rng.standard_normal((r, min(97, K - k0))) for k0 in range(0, K, 97)]
    xi = np.hstack(xi)                                   # column m + 27 is ξ[m]
    for k in range(K):
        assert np.allclose(sim.states[k], x, rtol=1e-9, atol=1e-12 * np.abs(x).max()), k
        x = Phi @ x + G[:, :r] @ xi[:, k + 27] + G[:, r:] @ xi[:, k]


# regenopt.batch._Replay on main passes np.maximum its output buffer positionally (deprecated by
# numpy; handling_rms_worst is a max); the batch branch replays fmin/fmax with out= (c6bc3ca).
@pytest.mark.filterwarnings("ignore:Passing more than 2 positional arguments to np.maximum"
                            ":DeprecationWarning")
def test_half_car_index_series_per_axle_elements():
    """A transducer at the front and a damper at the rear (one element per corner): the
    windowed series reuse the registry formulas for the flat half-car names; a one-step
    window gives the front's instantaneous electrical power R_e i(t)², and the vehicle total
    equals the front's (the rear has no electrical power)."""
    system = half_car({"front": TRANSDUCER, "rear": ro.ViscousDamper(c=1200.0)})
    prof = synthesize_profile(ROADS["iso8608"], length=400.0, spacing=0.02, seed=1)
    sim = simulate_road(system, prof)
    _, series = sim.index_series(sim.duration)
    avg = sim.time_average()
    assert "rear.power_electrical_W" not in avg and "front.current_rms_A" in avg
    for key in avg:
        rel = 1e-8 if key.endswith("liftoff_probability") else 1e-12    # a Gaussian tail
        assert series[key][0] == pytest.approx(avg[key], rel=rel), key
    _, inst = sim.index_series(sim.step)
    i = sim.output("front.current")
    assert np.allclose(inst["front.power_electrical_W"], 2.0 * i**2, rtol=1e-12)
    assert np.allclose(inst["power_electrical_W"], inst["front.power_electrical_W"], rtol=1e-12)
    # the states' second moments through indices_from_covariance give the same indices
    X_hat = sim.states.T @ sim.states / sim.n_samples
    direct = ro.indices_from_covariance(system, X_hat)
    for key, value in avg.items():
        assert value == pytest.approx(float(direct[key]), rel=1e-9, abs=1e-300), key


def test_half_car_at_dynamic_index_one_is_two_quarter_cars_in_time():
    """Second method, in the time domain: with I_pitch = m_body a b the half car decouples
    into two quarter cars (body masses m_body b/(a+b) and m_body a/(a+b)); driven over the
    same profile, the half car's front traces equal the front quarter car's on the profile
    and the rear traces the rear quarter car's on the profile 2.7 m later (the delayed track),
    sample by sample. A rear record that were not the delayed one would break the equality."""
    import dataclasses

    car = dataclasses.replace(HALF_CAR, I_pitch=HALF_CAR.m_body * HALF_CAR.a * HALF_CAR.b)
    assert car.dynamic_index == pytest.approx(1.0, rel=1e-12)
    road = ro.Road.iso8608_class("C", cutoff=1.0)
    prof = synthesize_profile(road, length=SPEED * 30.0, spacing=0.02, seed=4, speed=SPEED)
    half = simulate_road(ro.build_model(car, TRANSDUCER, road, SPEED, weighting=None), prof)
    quarter = car.equivalent_quarter_cars()
    for corner in ("front", "rear"):
        system = ro.build_model(quarter[corner], TRANSDUCER, road, SPEED, weighting=None)
        record = half.road_displacement_of(corner)
        single = simulate_profile(system, record, fs=SPEED / prof.spacing, periodic=True)
        for output in ("stroke", "suspension_velocity", "tyre_deflection", "current",
                       "body_acceleration"):
            y = single.output(output)
            assert np.allclose(half.output(f"{corner}.{output}"), y, rtol=0,
                               atol=1e-9 * np.max(np.abs(y))), (corner, output)
    # the rear on the undelayed track is a different trace
    system = ro.build_model(quarter["rear"], TRANSDUCER, road, SPEED, weighting=None)
    wrong = simulate_profile(system, prof.track(0), fs=SPEED / prof.spacing, periodic=True)
    assert np.max(np.abs(half.output("rear.stroke") - wrong.output("stroke"))) > 0.5 * np.std(
        wrong.output("stroke"))
