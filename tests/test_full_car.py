"""The full car: reductions to the half car, roll modes, the coherence model, and the H2 values
against frequency-domain quadrature of an independent seven-degree-of-freedom model driven by
the four-input cross-spectral matrix of the road."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from regenopt import h2
from regenopt.errors import ModelError, ParameterError
from regenopt.model import build_model
from regenopt.params import (VEHICLE_PRESETS, Corner, FullCar, ViscousDamper, load_vehicle)
from regenopt.road import Road
from regenopt.tracks import (ISOTROPIC_FIT_ERROR, ISOTROPIC_XC, isotropic_coherence,
                             model_coherence, track_inputs)
from regenopt.units import STANDARD_GRAVITY
from regenopt.vehicles import FULL_CAR_CORNERS, FullCarTopology
from regenopt.weighting import comfort_filter

CAR = VEHICLE_PRESETS["zuo2013-full-car"]
ROAD = Road.iso8608_class("C")
V = 26.8224  # 60 mph [m/s]


# --- reductions ------------------------------------------------------------------------------

@pytest.mark.parametrize("transducer", [False, True])
def test_correlated_tracks_reduce_a_symmetric_car_to_two_half_cars(transducer):
    """L = R road, equal sides, no bars: each side is the half car of half the mass and pitch
    inertia, exactly (a second model built by the half-car topology)."""
    from regenopt.params import TRANSDUCER_PRESETS

    susp = (TRANSDUCER_PRESETS["ref-ballscrew"].with_load(5.0) if transducer
            else ViscousDamper(c=1388.0))
    car = dataclasses.replace(CAR, road_tracks="correlated")
    full = h2.evaluate(car, susp, ROAD, V)
    half = h2.evaluate(car.half_car("left"), susp, ROAD, V)
    for corner, axle in (("front_left", "front"), ("front_right", "front"),
                         ("rear_left", "rear"), ("rear_right", "rear")):
        a, b = full.corners[corner].as_dict(), half.corners[axle].as_dict()
        for key, value in b.items():
            if isinstance(value, float) and key in a:
                assert a[key] == pytest.approx(value, rel=1e-9, abs=1e-15), (corner, key)
    for key in ("power_mechanical_W", "power_electrical_W"):
        if half.indices.get(key) is not None:
            assert full.indices[key] == pytest.approx(2 * half.indices[key], rel=1e-10)
    for key in ("comfort_weighted_rms_m_s2", "heave_accel_rms_m_s2", "pitch_accel_rms_rad_s2",
                "handling_rms_worst"):
        assert full.indices[key] == pytest.approx(half.indices[key], rel=1e-9)
    # the driver's vertical acceleration: the half car's at the same x (y does not matter
    # without roll)
    assert full.points["driver"]["comfort_weighted_rms_m_s2"] == pytest.approx(
        half.points["driver"]["comfort_weighted_rms_m_s2"], rel=1e-9)
    # no roll: its mean square is round-off of the covariance (~1e-15 of the pitch one), so
    # its RMS is below sqrt(1e-12) of the pitch RMS
    assert full.indices["roll_accel_rms_rad_s2"] <= 1e-6 * full.indices["pitch_accel_rms_rad_s2"]


def _roll_modes(car: FullCar, c: float) -> np.ndarray:
    """Eigenvalues of the antisymmetric (roll) motion of a symmetric car, from its own
    three-degree-of-freedom model: roll φ and the antisymmetric wheel travels u_f, u_r
    (x_left = u, x_right = -u); per axle the potential (k2 + 2 k_arb)(tφ/2 - u)² + k1 u² and
    the dissipation c (tφ̇/2 - u̇)² (both sides counted)."""
    M = np.diag([car.I_roll, 2 * car.front_left.m1, 2 * car.rear_left.m1])
    K = np.zeros((3, 3))
    C = np.zeros((3, 3))
    for j, (t, k_arb, corner) in enumerate(((car.track_front, car.k_arb_front, car.front_left),
                                            (car.track_rear, car.k_arb_rear, car.rear_left))):
        s = np.zeros(3)
        s[0], s[1 + j] = t / 2, -1.0       # stroke of the left corner
        w = np.zeros(3)
        w[1 + j] = 1.0
        K += 2 * (corner.k2 + 2 * k_arb) * np.outer(s, s) + 2 * corner.k1 * np.outer(w, w)
        C += 2 * c * np.outer(s, s)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Minv @ K, -Minv @ C]])
    return np.linalg.eigvals(A)


@pytest.mark.parametrize("tracks, cutoff", [("isotropic", 0.0), ("independent", 0.3)])
def test_symmetric_car_separates_into_half_car_and_roll_modes(tracks, cutoff):
    """Zero roll coupling (CG on the centre line, equal sides): the full car's modes are the
    half car's (half mass and inertia) and the roll subsystem's; with anti-roll bars too."""
    car = dataclasses.replace(CAR, road_tracks=tracks, k_arb_front=15000.0, k_arb_rear=6000.0)
    road = Road.iso8608_class("C", cutoff=cutoff)
    c = 1388.0
    eig_full = np.linalg.eigvals(build_model(car, ViscousDamper(c=c), road, V,
                                             weighting=None).A)
    half = build_model(car.half_car(), ViscousDamper(c=c), road, V, weighting=None)
    expected = list(np.linalg.eigvals(half.A)) + list(_roll_modes(car, c))
    for lam in expected:
        if abs(lam) < 1e-9:
            continue
        assert np.min(np.abs(eig_full - lam)) <= 1e-8 * abs(lam), lam


def test_independent_tracks_without_cutoff_are_refused_with_the_reason():
    car = dataclasses.replace(CAR, road_tracks="independent")
    with pytest.raises(ModelError, match="needs a road cutoff omega0 > 0"):
        build_model(car, ViscousDamper(c=1388.0), ROAD, V)


# --- the coherence model ---------------------------------------------------------------------

def test_isotropic_coherence_is_the_published_function_and_the_model_follows_it():
    # x K1(x) (Dodds & Robson 1973) at tabulated points of K1 (Abramowitz & Stegun 9.8):
    # K1(0.5) = 1.656441, K1(1) = 0.601907, K1(2) = 0.139866, x = 0.2: 4.775973
    x = np.array([0.2, 0.5, 1.0, 2.0])
    published = x * np.array([4.775973, 1.656441, 0.601907, 0.139866])
    assert isotropic_coherence(x) == pytest.approx(published, rel=1e-6)
    # the realised rational coherence stays within the stated fit error at >= 5 wavenumbers
    xs = np.array([0.05, 0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0])
    assert np.max(np.abs(model_coherence("isotropic", xs) - isotropic_coherence(xs))) \
        <= ISOTROPIC_FIT_ERROR
    # and the fit error is what the constant says (not much smaller: the constant is honest)
    dense = np.logspace(-3, 2, 4001)
    err = np.max(np.abs(model_coherence("isotropic", dense) - isotropic_coherence(dense)))
    assert 0.9 * ISOTROPIC_FIT_ERROR <= err <= ISOTROPIC_FIT_ERROR


def _track_transfer(tracks, p, omega):
    """Transfer from the white sources to the track velocity of each corner, evaluated from
    the forms of regenopt.tracks (states, derivatives, velocities)."""
    states = list(tracks.states)
    n = len(states)
    srcs = sorted(set(tracks.sources))
    A = np.zeros((n, n))
    B = np.zeros((n, len(tracks.channels)))
    for i, s in enumerate(states):
        for key, v in tracks.derivatives[s].items():
            if key in states:
                A[i, states.index(key)] = v
            else:
                B[i, tracks.channels.index(key)] = v
    out = {}
    for corner, form in tracks.velocity.items():
        C = np.array([form.get(s, 0.0) for s in states])
        D = np.array([form.get(ch, 0.0) for ch in tracks.channels])
        H = C @ np.linalg.solve(1j * omega * np.eye(n) - A, B) + D if n else D.astype(complex)
        out[corner] = {src: sum(H[k] for k, s in enumerate(tracks.sources) if s == src
                                and tracks.delays[k] == 0.0) for src in srcs}
    return out


@pytest.mark.parametrize("omega", [0.3, 3.0, 10.0, 40.0, 150.0])
def test_shaping_filter_keeps_each_track_iso_and_realises_the_coherence(omega):
    top = FullCarTopology()
    p = CAR.model_values(V)
    tracks = track_inputs(top, p)
    H = _track_transfer(tracks, p, omega)
    left, right = H["front_left"], H["front_right"]
    auto = sum(abs(h) ** 2 for h in left.values())
    cross = sum((left[s] * np.conj(right[s])) for s in left)
    x = omega * CAR.track_front / V      # 2π n B with n = ω/(2πV)
    assert auto == pytest.approx(1.0, rel=1e-12)           # each track keeps the ISO PSD
    assert cross.imag == pytest.approx(0.0, abs=1e-12)
    assert cross.real == pytest.approx(1.0 / (1.0 + (x / ISOTROPIC_XC) ** 2), rel=1e-12)
    assert abs(cross.real - float(isotropic_coherence(x))) <= ISOTROPIC_FIT_ERROR


# --- H2 against quadrature of an independent model -------------------------------------------

def _reference_spectra(car: FullCar, dampers: dict[str, float], road: Road, omega: np.ndarray):
    """Transfer functions from the four corner road velocities to the checked outputs, from a
    seven-degree-of-freedom model in absolute coordinates (z, θ, φ, four wheels)."""
    corners = FULL_CAR_CORNERS
    x = {"front": car.a, "rear": -car.b}
    t = {"front": car.track_front, "rear": car.track_rear}
    S = np.zeros((4, 7))   # strokes = S q
    T = np.zeros((4, 7))   # wheel displacements = T q
    for i, c in enumerate(corners):
        axle, side = c.split("_")
        y = (t[axle] if side == "left" else -t[axle]) / 2
        S[i, :3] = [1.0, -x[axle], y]
        S[i, 3 + i] = -1.0
        T[i, 3 + i] = 1.0
    K2 = np.diag([car.corner(c).k2 for c in corners])
    for (l, r, k) in ((0, 1, car.k_arb_front), (2, 3, car.k_arb_rear)):
        K2[np.ix_([l, r], [l, r])] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    K1 = np.diag([car.corner(c).k1 for c in corners])
    Cd = np.diag([dampers[c] for c in corners])
    M = np.diag([car.m_body, car.I_pitch, car.I_roll] + [car.corner(c).m1 for c in corners])
    K = S.T @ K2 @ S + T.T @ K1 @ T
    C = S.T @ Cd @ S
    jw = 1j * omega[:, None, None]
    dyn = -omega[:, None, None] ** 2 * M + jw * C + K
    # road elevation per unit road velocity: 1/(jω) (with a cutoff: 1/(jω + ω0))
    x0 = 1.0 / (1j * omega + road.cutoff)
    Q = np.linalg.solve(dyn, np.broadcast_to(T.T @ K1, (omega.size, 7, 4))) * x0[:, None, None]
    stroke = np.einsum("ij,fjk->fik", S, Q)
    static = np.array([car.static_tyre_load(c) for c in corners])
    tyre = (np.einsum("ij,fjk->fik", T, Q) - np.eye(4) * x0[:, None, None]) \
        * (np.diag(K1) / static)[None, :, None]
    wk = comfort_filter("iso2631").frequency_response(omega / (2 * np.pi))
    driver_x, driver_y = car.point_positions["driver"]
    acc = -omega[:, None] ** 2
    return {
        "front_left.stroke_rms_m": stroke[:, 0, :],
        "rear_right.stroke_rms_m": stroke[:, 3, :],
        "rear_left.handling_rms": tyre[:, 2, :],
        "roll_accel_rms_rad_s2": acc * Q[:, 2, :],
        "comfort_weighted_rms_m_s2": acc * wk[:, None] * Q[:, 0, :],
        "driver.body_accel_rms_m_s2": acc * (Q[:, 0, :] - driver_x * Q[:, 1, :]
                                             + driver_y * Q[:, 2, :]),
        "_suspension_velocity": 1j * omega[:, None, None] * stroke,
    }


def _road_cross_spectrum(car: FullCar, omega: np.ndarray) -> np.ndarray:
    """4 x 4 cross-spectral matrix of the corner road velocities per unit q: coherence
    between left and right, the rear the front τ later (E[V_i V_j*] with V_rear =
    e^{-jωτ} V_front)."""
    tau = car.wheelbase / V
    x = omega * car.track_front / V
    coh = model_coherence(car.road_tracks, x)
    delay = {"front": 0.0, "rear": tau}
    out = np.zeros((omega.size, 4, 4), dtype=complex)
    for i, ci in enumerate(FULL_CAR_CORNERS):
        for j, cj in enumerate(FULL_CAR_CORNERS):
            same = ci.split("_")[1] == cj.split("_")[1]
            phase = np.exp(-1j * omega * (delay[ci.split("_")[0]] - delay[cj.split("_")[0]]))
            out[:, i, j] = (1.0 if same else coh) * phase
    return out


def _gauss_grid(top: float, panel: float, nodes: int = 16) -> tuple[np.ndarray, np.ndarray]:
    g, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.arange(0.0, top + panel / 2, panel)
    om = ((edges[:-1, None] + edges[1:, None]) / 2 + g[None, :] * panel / 2).ravel()
    wt = np.broadcast_to(w[None, :] * panel / 2, (edges.size - 1, nodes)).ravel()
    # tail [top, inf) with ω = top/s, s in (0, 1]
    s = (g + 1) / 2
    om_tail = top / s
    wt_tail = (w / 2) * top / s ** 2
    return np.concatenate([om, om_tail]), np.concatenate([wt, wt_tail])


@pytest.mark.parametrize("tracks, cutoff", [("isotropic", 0.0), ("independent", 0.5)])
def test_h2_equals_quadrature_of_the_four_input_cross_spectrum(tracks, cutoff):
    car = dataclasses.replace(
        CAR, road_tracks=tracks, track_rear=1.50, k_arb_front=18000.0, k_arb_rear=7000.0,
        rear_right=Corner(m1=45.0, k1=190000.0, k2=22000.0),
        points={"driver": (-0.2, 0.37), "rear_passenger": (-1.0, -0.37)})
    dampers = {"front_left": 1500.0, "front_right": 1200.0, "rear_left": 1000.0,
               "rear_right": 1388.0}
    road = Road.iso8608_class("C", cutoff=cutoff)
    q = road.intensity(V)
    perf = h2.evaluate(car, {c: ViscousDamper(c=v) for c, v in dampers.items()}, road, V)
    flat = perf.flat()
    omega, weight = _gauss_grid(4000.0, 2.0)
    H = _reference_spectra(car, dampers, road, omega)
    Sv = _road_cross_spectrum(car, omega)

    def mean_square(h):   # h: (f, 4) transfer to one output; (1/π) ∫_0^∞ h S h^H dω · q
        val = np.einsum("fi,fij,fj->f", h, Sv, np.conj(h)).real
        return q * np.sum(weight * val) / np.pi

    for key in ("front_left.stroke_rms_m", "rear_right.stroke_rms_m", "rear_left.handling_rms",
                "roll_accel_rms_rad_s2", "comfort_weighted_rms_m_s2",
                "driver.body_accel_rms_m_s2"):
        assert flat[key] == pytest.approx(math.sqrt(mean_square(H[key])), rel=1e-7), key
    sv = H["_suspension_velocity"]
    power = sum(dampers[c] * mean_square(sv[:, i, :]) for i, c in enumerate(FULL_CAR_CORNERS))
    assert flat["power_mechanical_W"] == pytest.approx(power, rel=1e-7)


# --- ISO 2631-1 We and the vibration total value ----------------------------------------------

def test_we_weighting_is_the_annex_a_formula():
    f = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 16.0])
    s = 2j * np.pi * f
    w = lambda hz: 2 * np.pi * hz  # noqa: E731
    hp = s**2 / (s**2 + w(0.4) * s * math.sqrt(2) + w(0.4) ** 2)
    lp = 1 / (1 + s * math.sqrt(2) / w(100.0) + (s / w(100.0)) ** 2)
    t = (1 + s / w(1.0)) / (1 + s / (0.63 * w(1.0)) + (s / w(1.0)) ** 2)
    assert comfort_filter("iso2631-we").frequency_response(f) == pytest.approx(hp * lp * t,
                                                                               rel=1e-10)


def test_vibration_total_value_combines_the_weighted_axes_with_the_seat_factors():
    perf = h2.evaluate(CAR, ViscousDamper(c=1388.0), ROAD, V)
    for pt in ("driver", "rear_passenger"):
        vals = perf.points[pt]
        expected = math.sqrt(vals["comfort_weighted_rms_m_s2"] ** 2
                             + (0.4 * perf.indices["pitch_weighted_rms_rad_s2"]) ** 2
                             + (0.63 * perf.indices["roll_weighted_rms_rad_s2"]) ** 2)
        assert vals["vibration_total_value_m_s2"] == pytest.approx(expected, rel=1e-12)


# --- parameters and files --------------------------------------------------------------------

def test_preset_is_two_half_car_presets_side_by_side():
    half = VEHICLE_PRESETS["zuo2013-half-car"]
    assert CAR.m_body == 2 * half.m_body and CAR.I_pitch == 2 * half.I_pitch
    assert (CAR.a, CAR.b) == (half.a, half.b)
    assert all(CAR.corner(c) == half.front for c in FULL_CAR_CORNERS)
    share = CAR.body_share("front_left")
    assert share == pytest.approx(half.body_share("front"), rel=1e-15)   # one side = half car
    assert CAR.static_tyre_load("rear_left") == pytest.approx(
        (40.0 + 0.5 * 1450.8 * 1.2 / 2.7) * STANDARD_GRAVITY, rel=1e-15)


def test_toml_axle_tables_apply_to_both_sides_and_corners_override(tmp_path):
    body = """[vehicle]
model = "full-car"
m_body = 1450.8
I_pitch = 2400.0
I_roll = 540.0
a = 1.2
b = 1.5
track_front = 1.55
track_rear = 1.55
road_tracks = "correlated"
[vehicle.front]
m1 = 40.0
k1 = 182087.0
k2 = 20053.0
[vehicle.rear_left]
m1 = 41.0
k1 = 182087.0
k2 = 20053.0
[vehicle.rear_right]
m1 = 42.0
k1 = 182087.0
k2 = 20053.0
[vehicle.points]
driver = [-0.2, 0.37]
"""
    path = tmp_path / "car.toml"
    path.write_text(body)
    car = load_vehicle(path)
    assert car.front_left == car.front_right == Corner(m1=40.0, k1=182087.0, k2=20053.0)
    assert (car.rear_left.m1, car.rear_right.m1) == (41.0, 42.0)
    assert car.road_tracks == "correlated" and car.point_positions == {"driver": (-0.2, 0.37)}
    path.write_text(body.replace("[vehicle.rear_left]", "[vehicle.rear]\nm1 = 40.0\nk1 = 1.0\n"
                                 "k2 = 1.0\n[vehicle.rear_left]"))
    with pytest.raises(ParameterError, match=r"\[vehicle.rear_left\] and \[vehicle.rear\] both"):
        load_vehicle(path)
    path.write_text(body.replace('road_tracks = "correlated"', 'road_tracks = "random"'))
    with pytest.raises(ParameterError, match="road_tracks must be one of isotropic, "
                                             "correlated, independent; got 'random'"):
        load_vehicle(path)
    path.write_text(body.replace("[vehicle.rear_right]", "[vehicle.spare]"))
    with pytest.raises(ParameterError, match="unknown key 'spare'"):
        load_vehicle(path)


def test_points_need_x_and_y():
    with pytest.raises(ParameterError, match=r"points.driver must be \[x, y\]"):
        dataclasses.replace(CAR, points={"driver": -0.2})


# --- time domain -----------------------------------------------------------------------------

def test_white_run_of_the_four_correlated_inputs_agrees_with_h2():
    """An exact-discretisation simulation of the full car driven by its two white sources per
    axle (the rear 20 whole steps later) lands within its 99.9 % batch-means interval of every
    H2 index checked, and a wrong H2 value (5 % off) falls outside at least one interval."""
    from regenopt.simulate import simulate_white

    speed = 27.0   # τ = 2.7 m / 27 m/s = 0.1 s = 20 steps at 200 Hz
    system = build_model(CAR, ViscousDamper(c=1388.0), ROAD, speed)
    ref = h2.evaluate(CAR, ViscousDamper(c=1388.0), ROAD, speed).flat()
    ci = simulate_white(system, duration=400.0, fs=200.0, seed=11).confidence(level=0.999)
    keys = ("front_left.stroke_rms_m", "rear_right.stroke_rms_m", "rear_left.handling_rms",
            "roll_accel_rms_rad_s2", "pitch_accel_rms_rad_s2", "power_mechanical_W",
            "driver.comfort_weighted_rms_m_s2", "roll_weighted_rms_rad_s2")
    for key in keys:
        value, half = ci[key]
        assert 0.0 < half < 0.2 * abs(ref[key]), key
        assert abs(value - ref[key]) <= half, (key, value, half, ref[key])
    assert any(abs(ci[k][0] - 1.05 * ref[k]) > ci[k][1] for k in keys)


def test_results_record_the_track_model():
    for tracks in ("isotropic", "correlated"):
        perf = h2.evaluate(dataclasses.replace(CAR, road_tracks=tracks), ViscousDamper(c=1388.0),
                           ROAD, V)
        assert perf.road_tracks == tracks and perf.as_dict()["road_tracks"] == tracks
    half = h2.evaluate(CAR.half_car(), ViscousDamper(c=1388.0), ROAD, V)
    assert half.road_tracks is None and "road_tracks" not in half.as_dict()


def test_batch_evaluator_equals_evaluate_on_the_full_car():
    """The batch evaluator (its general path: several weighting filters of different order,
    Wk at the CG and seats and We on pitch and roll; two independent sources per axle) against
    regenopt.h2.evaluate design by design."""
    from regenopt.batch import batch_evaluate_objects
    from regenopt.params import TRANSDUCER_PRESETS

    t0 = TRANSDUCER_PRESETS["ref-ballscrew"].with_load(5.0)
    rng = np.random.default_rng(3)
    designs = {"front_left.R_e": 10 ** rng.uniform(-1, 2, 6),
               "rear_right.R_e": 10 ** rng.uniform(-1, 2, 6)}
    res = batch_evaluate_objects(CAR, t0, ROAD, V, designs)
    for i in range(6):
        susp = {c: t0.with_load(float(designs[f"{c}.R_e"][i])) if f"{c}.R_e" in designs
                else t0 for c in CAR.corner_names}
        ref = h2.evaluate(CAR, susp, ROAD, V).flat()
        for key, value in ref.items():
            if value is None or "liftoff" in key:
                continue
            assert res.indices[key][i] == pytest.approx(value, rel=1e-9, abs=1e-300), (i, key)
