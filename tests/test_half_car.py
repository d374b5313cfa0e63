"""The half car and the exact wheelbase delay, against independent methods.

References used here:
* decoupling: a half car with I_pitch = m_body a b (dynamic index 1) is two independent
  quarter cars with body masses m_body b/(a + b) and m_body a/(a + b) (a closed-form fact of
  the pitch-plane equations), at any speed, whatever the delay;
* frequency-domain quadrature of H(jω) = C (jωI - A)⁻¹ (B_f + B_r e^{-jωτ}) (a second method
  for the delayed-input covariance, independent of the Lyapunov/expm path);
* hand-written pitch-plane equations of motion for the state matrix.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import regenopt as ro
from regenopt import lyapunov
from regenopt.errors import ModelError, ParameterError
from regenopt.h2 import covariance
from regenopt.model import assemble, model_parameters, model_structure
from regenopt.params import Corner, HalfCar
from studies.half_car import quadrature_covariance  # the second method (adaptive quadrature)

CORNER = Corner(m1=40.0, k1=182087.0, k2=20053.0)
ROAD = ro.Road.iso8608_class("C")


def _half_car(I_pitch=1200.0, **kw):
    base = dict(m_body=725.4, I_pitch=I_pitch, a=1.2, b=1.5, front=CORNER, rear=CORNER)
    base.update(kw)
    return HalfCar(**base)


def test_state_matrix_matches_hand_written_pitch_plane_equations():
    car = _half_car(front=Corner(m1=35.0, k1=170e3, k2=21e3), rear=Corner(m1=45.0, k1=190e3,
                                                                         k2=19e3))
    cf, cr = 1300.0, 1500.0
    sys = ro.build_model(car, {"front": ro.ViscousDamper(c=cf), "rear": ro.ViscousDamper(c=cr)},
                         ROAD, 20.0, weighting=None)
    m, I, a, b = 725.4, 1200.0, 1.2, 1.5
    # x = [z1f, z2f, v1f, z1r, z2r, v1r, vz, omega]; body point over front: vz - a omega
    A = np.zeros((8, 8))
    A[0, 2] = 1.0
    A[1, 6], A[1, 7], A[1, 2] = 1.0, -a, -1.0
    A[3, 5] = 1.0
    A[4, 6], A[4, 7], A[4, 5] = 1.0, b, -1.0
    # suspension forces on the body, F = -k2 z2 - c (vbody - v1)
    Ff = np.zeros(8); Ff[1] = -21e3; Ff[[6, 7, 2]] = [-cf, cf * a, cf]
    Fr = np.zeros(8); Fr[4] = -19e3; Fr[[6, 7, 5]] = [-cr, -cr * b, cr]
    A[2] = (-170e3 * np.eye(8)[0] - Ff) / 35.0
    A[5] = (-190e3 * np.eye(8)[3] - Fr) / 45.0
    A[6] = (Ff + Fr) / m
    A[7] = (-a * Ff + b * Fr) / I
    np.testing.assert_allclose(sys.A, A, rtol=1e-14, atol=1e-12)
    B = np.zeros((8, 2)); B[0, 0] = -1.0; B[3, 1] = -1.0
    np.testing.assert_array_equal(sys.B, B)
    assert sys.noise.delays[0] == 0.0
    assert sys.noise.delays[1] == pytest.approx((a + b) / 20.0, rel=1e-15)


@pytest.mark.parametrize("speed", [5.0, 20.0, 35.0])
def test_dynamic_index_one_equals_two_quarter_cars(speed):
    car = _half_car(I_pitch=725.4 * 1.2 * 1.5)
    damper = ro.ViscousDamper(c=1388.0)
    half = ro.evaluate(car, damper, ROAD, speed)
    for name, quarter in car.equivalent_quarter_cars().items():
        ref = ro.evaluate(quarter, damper, ROAD, speed)
        got = half.corners[name]
        for key in ("handling_rms", "stroke_rms_m", "suspension_velocity_rms_m_s",
                    "body_accel_rms_m_s2", "power_mechanical_W", "force_rms_N"):
            assert getattr(got, key) == pytest.approx(getattr(ref, key), rel=1e-10), key
        # decoupled corners: Karnopp's k1 q/2 per wheel holds exactly
        assert got.power_mechanical_W == pytest.approx(CORNER.k1 * ROAD.intensity(speed) / 2,
                                                       rel=1e-10)


def test_decoupling_with_transducers_per_axle():
    car = _half_car(I_pitch=725.4 * 1.2 * 1.5)
    tr = ro.get_transducer("ref-ballscrew")
    susp = {"front": tr.with_load(3.0), "rear": tr.with_load(7.0)}
    half = ro.evaluate(car, susp, ROAD, 25.0)
    quarters = car.equivalent_quarter_cars()
    for name in ("front", "rear"):
        ref = ro.evaluate(quarters[name], susp[name], ROAD, 25.0)
        assert half.corners[name].power_electrical_W == pytest.approx(ref.power_electrical_W,
                                                                      rel=1e-9)
        assert half.corners[name].current_rms_A == pytest.approx(ref.current_rms_A, rel=1e-9)
    assert half.power_electrical_W == pytest.approx(
        half.corners["front"].power_electrical_W + half.corners["rear"].power_electrical_W,
        rel=1e-14)


@pytest.mark.parametrize("speed", [8.0, 20.0, 35.0])
def test_delay_covariance_matches_frequency_domain_quadrature(speed):
    car = _half_car()
    sys = ro.build_model(car, ro.ViscousDamper(c=1388.0), ROAD, speed, weighting=None)
    outputs = ["front.stroke", "rear.stroke", "front.tyre_load_ratio", "rear.tyre_load_ratio",
               "body_acceleration", "pitch_acceleration", "front.suspension_velocity",
               "rear.suspension_velocity"]
    X = covariance(sys)
    C = np.asarray(sys.C)[[sys.output_index(o) for o in outputs]]
    exact = C @ X @ C.T
    quad = quadrature_covariance(sys, outputs)
    scale = np.sqrt(np.outer(np.diag(exact), np.diag(exact)))
    np.testing.assert_allclose(exact / scale, quad / scale, rtol=0, atol=1e-8)  # seen: 2.2e-10
    # and the delay matters: without it the rear-front correlation is different
    undelayed = ro.model.replace(sys, noise=ro.model.NoiseInputs(
        channels=sys.noise.channels, sources=(0, 0), delays=(0.0, 0.0)))
    X0 = covariance(undelayed)
    assert not np.allclose(C @ X0 @ C.T, exact, rtol=1e-3)


def test_delay_power_is_not_karnopp_per_wheel_but_matches_quadrature():
    """With a coupled body the rear wheel's input correlates with the state through the front
    wheel: the vehicle's mean power is not 2 k1 q/2. E[F v] by quadrature agrees."""
    car = _half_car()
    speed = 20.0
    perf = ro.evaluate(car, ro.ViscousDamper(c=1388.0), ROAD, speed)
    karnopp = CORNER.k1 * ROAD.intensity(speed)  # two wheels x k1 q / 2
    assert abs(perf.power_mechanical_W / karnopp - 1) > 1e-3
    sys = ro.build_model(car, ro.ViscousDamper(c=1388.0), ROAD, speed, weighting=None)
    quad = quadrature_covariance(sys, ["front.suspension_velocity", "rear.suspension_velocity"])
    assert perf.power_mechanical_W == pytest.approx(1388.0 * (quad[0, 0] + quad[1, 1]),
                                                    rel=1e-7)


def test_noise_intensity_is_the_p_ff_p_rr_plus_delay_form():
    """X = q (P_ff + P_rr + e^{Aτ} Y + (e^{Aτ} Y)ᵀ) of the issue, with A Y + Y Aᵀ + B_f B_rᵀ = 0,
    against the single-equation form of regenopt.lyapunov."""
    import scipy.linalg

    sys = ro.build_model(_half_car(), ro.get_transducer("ref-ballscrew").with_load(4.0), ROAD,
                         15.0)
    A = np.asarray(sys.A); B = np.asarray(sys.B)
    bf, br = B[:, :1], B[:, 1:2]
    tau = float(sys.noise.delays[1])
    P_ff = scipy.linalg.solve_continuous_lyapunov(A, -bf @ bf.T)
    P_rr = scipy.linalg.solve_continuous_lyapunov(A, -br @ br.T)
    Y = scipy.linalg.solve_continuous_lyapunov(A, -bf @ br.T)
    E = scipy.linalg.expm(A * tau) @ Y
    X_ref = float(sys.q) * (P_ff + P_rr + E + E.T)
    X = covariance(sys)
    assert np.max(np.abs(X - X_ref)) <= 1e-9 * np.max(np.abs(X_ref))


def test_casadi_and_numpy_builders_agree_on_the_half_car():
    ca = pytest.importorskip("casadi")
    car = ro.get_vehicle("zuo2013-half-car")
    susp = {"front": ro.get_transducer("ref-ballscrew").with_load(3.0),
            "rear": ro.get_transducer("ref-ballscrew").with_load(6.0)}
    structure = model_structure(car, susp, ROAD, "iso2631")
    values = model_parameters(car, susp, ROAD, 22.0)
    num = assemble(structure, values)
    names = list(values)
    sym = ca.SX.sym("p", len(names))
    cas = assemble(structure, {n: sym[i] for i, n in enumerate(names)}, backend="casadi")
    f = ca.Function("m", [sym], [cas.A, cas.B, cas.C, cas.D])
    outs = f([values[n] for n in names])
    for got, ref in zip(outs, (num.A, num.B, num.C, num.D)):
        np.testing.assert_allclose(np.array(got), ref, rtol=1e-12, atol=1e-12)
    assert cas.noise.delays[1] is not None


def test_expm_casadi_against_scipy():
    ca = pytest.importorskip("casadi")
    import scipy.linalg

    sys = ro.build_model(ro.get_vehicle("zuo2013-half-car"),
                         ro.get_transducer("ref-ballscrew").with_load(5.0), ROAD, 26.8)
    A = np.asarray(sys.A) * float(sys.noise.delays[1])
    s = lyapunov.squarings_for(np.linalg.norm(A, 1))
    E = np.array(ca.evalf(lyapunov.expm_casadi(ca.DM(A), squarings=s)))
    ref = scipy.linalg.expm(A)
    assert np.max(np.abs(E - ref)) <= 1e-11 * max(1.0, np.max(np.abs(ref)))


def test_vehicle_indices_and_points():
    car = ro.get_vehicle("zuo2013-half-car")
    perf = ro.evaluate(car, ro.ViscousDamper(c=1388.0), ROAD, 20.0)
    flat = perf.flat()
    assert flat["power_mechanical_W"] == pytest.approx(
        flat["front.power_mechanical_W"] + flat["rear.power_mechanical_W"], rel=1e-14)
    assert flat["handling_rms_worst"] == max(flat["front.handling_rms"], flat["rear.handling_rms"])
    # the CG's vertical acceleration is the heave acceleration; a point at x moves z - x θ
    sys = ro.build_model(car, ro.ViscousDamper(c=1388.0), ROAD, 20.0)
    X = covariance(sys)
    C = np.asarray(sys.C)
    h, p_ = C[sys.output_index("body_acceleration")], C[sys.output_index("pitch_acceleration")]
    x = dict(car.points)["driver"]
    driver = h - x * p_
    assert perf.points["driver"]["body_accel_rms_m_s2"] == pytest.approx(
        math.sqrt(driver @ X @ driver), rel=1e-12)
    # static loads: front share m b/(a+b)
    assert car.static_tyre_load("front") == pytest.approx((40 + 725.4 * 1.5 / 2.7) * 9.80665)
    assert perf.corners["front"].power_electrical_W is None
    pickle.loads(pickle.dumps(perf))


def test_arrays_are_read_only_and_shapes_checked():
    sys = ro.build_model(ro.get_vehicle("zuo2013-half-car"), ro.ViscousDamper(c=1388.0), ROAD,
                         20.0)
    with pytest.raises(ValueError):
        sys.A[0, 0] = 1.0
    with pytest.raises(ModelError, match=r"B must be 24 x 2 \(states x inputs\); got 24 x 1"):
        ro.model.replace(sys, B=np.zeros((24, 1)))


def test_suspension_per_corner_errors():
    car = ro.get_vehicle("zuo2013-half-car")
    with pytest.raises(ParameterError, match=r"needs a multi-corner vehicle"):
        ro.evaluate(ro.get_vehicle("zuo2013-midsize"), {"front": ro.ViscousDamper(c=1.0),
                                                        "rear": ro.ViscousDamper(c=1.0)},
                    ROAD, 20.0)
    with pytest.raises(ParameterError, match=r"missing 'rear'"):
        ro.evaluate(car, {"front": ro.ViscousDamper(c=1.0)}, ROAD, 20.0)
    with pytest.raises(ParameterError, match=r"must be > 0 \[m\]; got -1.0"):
        _half_car(a=-1.0)


@pytest.mark.parametrize("edit, message", [
    ("s/^\\[vehicle.rear\\]/[vehicle.spare]/", r"unknown key 'spare'"),
    ("/^\\[vehicle.rear\\]/,$d", r"missing table \[vehicle.rear\]"),
    ("s/^a = 1.2/a = -1.2/", r"a \(CG to front axle\) must be > 0 \[m\]; got -1.2"),
    ("s/^model = .*/model = \"bus\"/", r"model must be one of quarter-car, half-car, full-car; got 'bus'"),
])
def test_half_car_toml_errors(tmp_path, edit, message):
    import subprocess

    text = HALF_CAR_TOML
    src = tmp_path / "car.toml"
    src.write_text(text)
    subprocess.run(["sed", "-i", edit, str(src)], check=True)
    with pytest.raises(ParameterError, match=message):
        ro.get_vehicle(str(src))


HALF_CAR_TOML = """[vehicle]
model = "half-car"
m_body = 725.4
I_pitch = 1200.0
a = 1.2
b = 1.5
[vehicle.points]
driver = -0.2
[vehicle.front]
m1 = 40.0
k1 = 182087.0
k2 = 20053.0
[vehicle.rear]
m1 = 40.0
k1 = 182087.0
k2 = 20053.0
"""


def test_half_car_toml_round_trip(tmp_path):
    path = tmp_path / "car.toml"
    path.write_text(HALF_CAR_TOML)
    car = ro.get_vehicle(str(path))
    preset = ro.get_vehicle("zuo2013-half-car")
    assert (car.m_body, car.I_pitch, car.a, car.b, car.front, car.rear, car.points) == (
        preset.m_body, preset.I_pitch, preset.a, preset.b, preset.front, preset.rear,
        preset.points)
