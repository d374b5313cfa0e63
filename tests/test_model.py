"""The model builder against independently written matrices and the CasADi path."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from regenopt.errors import ModelError, ParameterError
from regenopt.h2 import covariance, evaluate
from regenopt.model import ModelStructure, assemble, build_model, model_parameters, model_structure
from regenopt.params import Transducer, ViscousDamper
from regenopt.road import Road

from .conftest import SEED_CAR, SEED_DAMPING


def _seed_eq1_relative(m1, m2, k1, k2, c):
    """Seed Eq. (1) rewritten by hand in z1 = x1 - x0, z2 = x2 - x1, v1, v2 (test oracle)."""
    A = np.array([
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0, 1.0],
        [-k1 / m1, k2 / m1, -c / m1, c / m1],
        [0.0, -k2 / m2, c / m2, -c / m2],
    ])
    B = np.array([[-1.0], [0.0], [0.0], [0.0]])
    return A, B


def test_passive_matrices_match_hand_written_oracle(seed_car):
    sys = build_model(seed_car, ViscousDamper(c=SEED_DAMPING), Road.zuo2013(64e-7), 20.0,
                      weighting=None)
    A, B = _seed_eq1_relative(**SEED_CAR, c=SEED_DAMPING)
    np.testing.assert_allclose(sys.A, A, rtol=1e-15, atol=0)
    np.testing.assert_allclose(sys.B, B, rtol=1e-15, atol=0)
    assert sys.states == ("tyre_deflection", "stroke", "wheel_velocity", "body_velocity")


def test_covariance_matches_scipy_on_oracle_and_residual(seed_car):
    road = Road.zuo2013(64e-7)
    sys = build_model(seed_car, ViscousDamper(c=SEED_DAMPING), road, 20.0, weighting="iso2631")
    X = covariance(sys)
    # residual of the Lyapunov equation, scaled
    R = sys.A @ X + X @ sys.A.T + sys.q * sys.B @ sys.B.T
    assert np.max(np.abs(R)) < 1e-10 * np.max(np.abs(sys.A @ X))
    # the vehicle block must equal the 4-state covariance of the oracle matrix
    A, B = _seed_eq1_relative(**SEED_CAR, c=SEED_DAMPING)
    X4 = scipy.linalg.solve_continuous_lyapunov(A, -road.intensity(20.0) * B @ B.T)
    np.testing.assert_allclose(X[:4, :4], X4, rtol=1e-9, atol=1e-16)


def test_transducer_with_L0_equals_damper_of_c_eq_plus_parallel(seed_car):
    # seed Eq. (2) generalised: c_eq = M^2 k_e k_t/(R + R_e), in parallel with c_p + c_0
    road = Road.iso8608_class("C")
    t = Transducer(k_e=0.1, k_t=0.11, M=500.0, R=0.5, R_e=3.0, c_p=80.0, c_0=150.0,
                   allow_unequal_constants=True)   # k_e != k_t on purpose
    c_total = 500.0**2 * 0.1 * 0.11 / 3.5 + 80.0 + 150.0
    a = evaluate(seed_car, t, road, 25.0)
    b = evaluate(seed_car, ViscousDamper(c=c_total), road, 25.0)
    for key in ("comfort_weighted_rms_m_s2", "body_accel_rms_m_s2", "handling_rms",
                "stroke_rms_m", "suspension_velocity_rms_m_s", "power_mechanical_W"):
        assert getattr(a, key) == pytest.approx(getattr(b, key), rel=1e-10), key


def test_small_inductance_tends_to_ideal_damper(seed_car):
    road = Road.iso8608_class("C")
    base = Transducer(k_e=0.1, k_t=0.1, M=628.3, R=0.5, R_e=4.0, c_p=100.0)
    ideal = evaluate(seed_car, base, road, 25.0).power_electrical_W
    errors = []
    for L in (1e-3, 1e-4, 1e-5):
        got = evaluate(seed_car, Transducer(**{**base.__dict__, "L": L}), road, 25.0)
        errors.append(abs(got.power_electrical_W / ideal - 1))
    # first-order convergence in the electrical time constant L/(R+R_e)
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-3


def test_casadi_and_numpy_paths_agree(seed_car):
    ca = pytest.importorskip("casadi")
    t = Transducer(k_e=0.1, k_t=0.1, M=628.3, R=0.5, R_e=4.0, L=2e-3, J=3e-5, c_p=150.0)
    road = Road.iso8608_class("C", cutoff=0.5)
    st = model_structure(seed_car, t, road, "iso2631")
    values = model_parameters(seed_car, t, road, 26.8)
    syms = {name: ca.SX.sym(name) for name in ("R_e", "M", "k2", "c_0")}
    sym_values = {**values, **syms}
    sym_sys = assemble(st, sym_values, backend="casadi")
    f = ca.Function("abcd", list(syms.values()), [sym_sys.A, sym_sys.B, sym_sys.C, sym_sys.D])
    rng = np.random.default_rng(3)
    for _ in range(5):
        design = {"R_e": rng.uniform(0.5, 50), "M": rng.uniform(300, 1200),
                  "k2": rng.uniform(1e4, 4e4), "c_0": rng.uniform(0, 500)}
        num = assemble(st, {**values, **design})
        out = f(*design.values())
        for got, want in zip(out, (num.A, num.B, num.C, num.D)):
            np.testing.assert_allclose(np.array(got), want, rtol=1e-13, atol=1e-13)


def test_structure_follows_parameters(seed_car):
    road = Road.iso8608_class("B")
    t = Transducer(k_e=0.1, k_t=0.1, M=628.3, R=0.5, R_e=4.0, L=1e-3, J=2e-5)
    sys = build_model(seed_car, t, road, 20.0, weighting="zuo-nayfeh")
    assert "current" in sys.states and sys.structure.inerter
    assert sum(s.startswith("comfort_filter_") for s in sys.states) == 3
    sys = build_model(seed_car, ViscousDamper(c=1000.0), Road.iso8608_class("B", cutoff=1.0),
                      20.0, weighting=None)
    assert sys.states[0] == "road_displacement"


def test_inerter_mass_matrix(seed_car):
    # with b = J M^2 the accelerations solve [m1+b, -b; -b, m2+b] a = f: check a2 row by hand
    t = Transducer(k_e=0.1, k_t=0.1, M=600.0, R=0.5, R_e=2.0, J=5e-5)
    sys = build_model(seed_car, t, Road.iso8608_class("C"), 20.0, weighting=None)
    m1, m2, k1, k2 = 40.0, 362.7, 182087.0, 20053.0
    b = 5e-5 * 600.0**2
    c = 600.0**2 * 0.01 / 2.5
    Mm = np.array([[m1 + b, -b], [-b, m2 + b]])
    # generalised forces on (wheel, body) per state [z1, z2, v1, v2]
    F = np.array([[-k1, k2, -c, c], [0.0, -k2, c, -c]])
    acc = np.linalg.solve(Mm, F)
    np.testing.assert_allclose(sys.A[2:4, :], acc, rtol=1e-12)


def test_export_to_python_control(seed_car):
    control = pytest.importorskip("control")
    sys = build_model(seed_car, ViscousDamper(c=SEED_DAMPING), Road.zuo2013(64e-7), 26.8224)
    ss = sys.to_statespace()
    k = sys.output_index("suspension_velocity")
    rms = control.norm(ss[k, 0], 2)
    # seed Eq. (12): sqrt(pi Gr V k1 / c2)
    assert rms == pytest.approx(math.sqrt(math.pi * 64e-7 * 26.8224 * 182087 / 1388), rel=1e-8)
    arr = sys.to_arrays()
    assert arr["outputs"][k] == "suspension_velocity" and arr["output_units"][k] == "m/s"


def test_unknown_output_and_missing_values():
    st = ModelStructure.quarter_car(transducer=False, weighting=None)
    with pytest.raises(ModelError, match=r"assemble\(\) needs value\(s\) for .*q"):
        assemble(st, {"m1": 1.0, "m2": 1.0, "k1": 1.0, "k2": 1.0, "c": 1.0})
    sys = assemble(st, {"m1": 1.0, "m2": 1.0, "k1": 1.0, "k2": 1.0, "c": 1.0, "q": 1.0})
    with pytest.raises(ModelError, match=r"output 'current' is not in this model"):
        sys.output_index("current")
    with pytest.raises(ParameterError, match=r"backend must be 'numpy' or 'casadi'; got 'jax'"):
        assemble(st, {"m1": 1.0, "m2": 1.0, "k1": 1.0, "k2": 1.0, "c": 1.0, "q": 1.0},
                 backend="jax")


def test_unset_load_is_refused(seed_car):
    t = Transducer(k_e=0.1, k_t=0.1, M=600.0, R=0.5)
    with pytest.raises(ParameterError, match=r"R_e \(external load resistance\) is not set"):
        build_model(seed_car, t, Road.iso8608_class("C"), 20.0)


def test_frequency_response_matches_seed_eq11_14_15(seed_car):
    """Seed Eq. (11), (14), (15): ground velocity to suspension velocity, body acceleration and
    tyre deflection, written out as printed (these three are correct)."""
    m1, m2, k1, k2, c2 = 40.0, 362.7, 182087.0, 20053.0, 1388.0
    sys = build_model(seed_car, ViscousDamper(c=c2), Road.zuo2013(64e-7), 20.0, weighting=None)
    f = np.logspace(-1, 2, 40)
    w = 2 * np.pi * f
    den = ((k1 - m1 * w**2) * (k2 - m2 * w**2) - m2 * k2 * w**2) + 1j * w * c2 * (
        k1 - m1 * w**2 - m2 * w**2)
    eq11 = k1 * m2 * w**2 / den
    eq14 = (k1 * k2 * 1j * w - k1 * c2 * w**2) / den
    eq15 = (-k2 * (m1 + m2) * 1j * w + c2 * (m1 + m2) * w**2 + m1 * m2 * 1j * w**3) / den
    # Eq. (11) is printed without the sign convention of the response; compare magnitudes there
    np.testing.assert_allclose(np.abs(sys.frequency_response("suspension_velocity", f)),
                               np.abs(eq11), rtol=1e-10)
    np.testing.assert_allclose(sys.frequency_response("body_acceleration", f), eq14, rtol=1e-10)
    np.testing.assert_allclose(sys.frequency_response("tyre_deflection", f), eq15, rtol=1e-10)


def test_casadi_index_formulas_equal_numpy_ones(seed_car):
    """indices_from_covariance is one code path: CasADi (MX) and numpy give the same numbers."""
    ca = pytest.importorskip("casadi")
    from regenopt.h2 import indices_from_covariance

    t = Transducer(k_e=0.1, k_t=0.1, M=628.3, R=0.5, R_e=4.0, L=2e-3, J=3e-5, c_p=150.0)
    road = Road.iso8608_class("C")
    st = model_structure(seed_car, t, road, "iso2631")
    values = model_parameters(seed_car, t, road, 26.8)
    R_e = ca.MX.sym("R_e")
    sym = assemble(st, {**values, "R_e": R_e}, backend="casadi")
    X = ca.MX.sym("X", *sym.A.shape)
    sym_idx = indices_from_covariance(sym, X, backend="casadi")
    f = ca.Function("idx", [R_e, X], list(sym_idx.values()))
    num = assemble(st, values)
    num_idx = indices_from_covariance(num, covariance(num))
    got = f(4.0, covariance(num))
    assert list(sym_idx) == list(num_idx)
    for (name, want), value in zip(num_idx.items(), got):
        assert float(value) == pytest.approx(want, rel=1e-12), name


def test_relative_acceleration_placeholder_is_substituted_and_only_in_outputs(seed_car):
    """An element's output may read the corner's relative acceleration (body point - wheel)
    through elements.RELATIVE_ACCELERATION; the builder puts in the solved accelerations.
    Its force may not (the accelerations are what the builder solves for)."""
    from dataclasses import dataclass

    from regenopt.elements import RELATIVE_ACCELERATION, ElementContribution
    from regenopt.forms import combine, var

    @dataclass(frozen=True)
    class Probe:
        """A damper c that also reports 2 (a2 - a1) [N] (and, with bad=True, misuses it)."""

        bad: bool = False
        kind: str = "probe"

        def parameter_names(self):
            return ("c",)

        def states(self):
            return ()

        def inputs(self):
            return ()

        def contribute(self, p, stroke, velocity, name):
            rel = var(name(RELATIVE_ACCELERATION))
            force = combine((-p["c"], velocity), *([(1.0, rel)] if self.bad else []))
            return ElementContribution(force=force, outputs={"probe": combine((2.0, rel))},
                                       output_units={"probe": "N"},
                                       dissipative_force=combine((p["c"], velocity)))

    @dataclass(frozen=True, kw_only=True)
    class ProbeDamper:
        c: float
        bad: bool = False
        name: str = ""

        def element_structure(self):
            return Probe(bad=self.bad)

        def element_values(self):
            return {"c": self.c}

    road = Road.iso8608_class("C")
    sys = build_model(seed_car, ProbeDamper(c=SEED_DAMPING), road, 20.0, weighting=None)
    C = np.asarray(sys.C)
    rel_acc = C[sys.output_index("body_acceleration")] - C[sys.output_index("wheel_acceleration")]
    np.testing.assert_array_equal(C[sys.output_index("probe")], 2.0 * rel_acc)
    assert "relative_acceleration" not in sys.states + sys.inputs
    with pytest.raises(ModelError, match="only outputs may use the relative acceleration"):
        build_model(seed_car, ProbeDamper(c=SEED_DAMPING, bad=True), road, 20.0)


def test_screw_force_on_the_half_car_is_the_corners_quarter_car_one():
    """At dynamic index 1 (I_pitch = m_body a b) each corner is a quarter car with m2 the body
    share; the inertance force then uses that corner's body-point acceleration (a lever error,
    e.g. the CG's acceleration, would break it). The quarter car's screw force is checked
    against the frequency-domain quadrature in tests/test_h2.py."""
    import regenopt as ro

    car = ro.HalfCar(m_body=725.4, I_pitch=725.4 * 1.2 * 1.5, a=1.2, b=1.5,
                     front=ro.params.Corner(m1=40.0, k1=182087.0, k2=20053.0),
                     rear=ro.params.Corner(m1=40.0, k1=182087.0, k2=20053.0))
    tr = ro.get_transducer("ref-ballscrew")
    susp = {"front": tr.with_load(3.0), "rear": tr.with_load(7.0)}
    road = Road.iso8608_class("C")
    half = evaluate(car, susp, road, 25.0)
    for name, quarter in car.equivalent_quarter_cars().items():
        ref = evaluate(quarter, susp[name], road, 25.0)
        assert half.corners[name].screw_force_rms_N == pytest.approx(ref.screw_force_rms_N,
                                                                     rel=1e-9)
        assert half.corners[name].screw_force_rms_N > half.corners[name].force_rms_N
