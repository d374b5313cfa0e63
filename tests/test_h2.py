"""H2 indices against closed forms, frequency-domain quadrature and Karnopp's invariance."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.integrate

from regenopt.analytic import electrical_power_fraction, ideal_quarter_car, optimal_load_resistance
from regenopt.errors import ModelError
from regenopt.h2 import INDEX_UNITS, evaluate
from regenopt.params import QuarterCar, Transducer, ViscousDamper
from regenopt.road import Road
from regenopt.units import STANDARD_GRAVITY, mph

from .conftest import SEED_CAR, random_vehicles


# ---------------------------------------------------------------------------------------------
# independent frequency-domain oracle: impedances solved per frequency, no state space

def _responses(car: QuarterCar, omega: np.ndarray, *, c=0.0, t: Transducer | None = None):
    """Transfer functions from road velocity W to (z1, z2, v_rel, a2, i) at s = j omega."""
    s = 1j * omega
    if t is None:
        Z = c + car.k2 / s
        em = np.zeros_like(s)
    else:
        em = t.M**2 * t.k_e * t.k_t / (t.L * s + t.R + t.R_e)
        Z = car.k2 / s + t.c_p + t.c_0 + em + t.J * t.M**2 * s
    X0 = 1.0 / s  # road displacement per unit road velocity
    # body:  m2 s^2 X2 = -Z s (X2 - X1);  wheel: m1 s^2 X1 = k1 (X0 - X1) + Z s (X2 - X1)
    a11 = car.m1 * s**2 + car.k1 + Z * s
    a12 = -Z * s
    a21 = -Z * s
    a22 = car.m2 * s**2 + Z * s
    det = a11 * a22 - a12 * a21
    X1 = (car.k1 * X0 * a22) / det
    X2 = (-a21 * car.k1 * X0) / det
    vrel = s * (X2 - X1)
    current = (t.M * t.k_e * vrel / (t.L * s + t.R + t.R_e)) if t is not None else 0 * s
    return {"z1": X1 - X0, "z2": X2 - X1, "vrel": vrel, "a2": s**2 * X2, "i": current}


def _wk(omega):
    """ISO 2631-1 Wk written out from the standard's Annex A (independent of the library)."""
    s = 1j * omega
    w = lambda f: 2 * math.pi * f  # noqa: E731
    q1 = 1 / math.sqrt(2)
    hh = s**2 / (s**2 + w(0.4) * s / q1 + w(0.4) ** 2)
    hl = w(100) ** 2 / (s**2 + w(100) * s / q1 + w(100) ** 2)
    ht = (1 + s / w(12.5)) / (1 + s / (0.63 * w(12.5)) + (s / w(12.5)) ** 2)
    hs = (s**2 + w(2.37) * s / 0.91 + w(2.37) ** 2) / (s**2 + w(3.35) * s / 0.91 + w(3.35) ** 2)
    return hh * hl * ht * hs


_LN_OMEGA = np.linspace(math.log(1e-5), math.log(1e10), 400_001)


def _mean_square(q, responses, key):
    """q/pi * integral_0^inf |H|^2 d omega: composite Simpson on a fine log grid.

    400 001 points over omega in [1e-5, 1e10] rad/s (wide: with an inerter |a2/W|^2 decays only
    as 1/omega^2); the spacing (9e-5 in ln omega) resolves every resonance here to < 1e-9.
    """
    integrand = np.abs(responses[key]) ** 2 * np.exp(_LN_OMEGA)
    return q / math.pi * scipy.integrate.simpson(integrand, x=_LN_OMEGA)


def test_transducer_indices_match_frequency_domain_quadrature(seed_car):
    t = Transducer(k_e=0.1, k_t=0.1, M=2 * math.pi / 0.01, R=0.5, R_e=4.0, L=2e-3, J=3e-5,
                   c_p=150.0, c_0=100.0)
    road = Road.iso8608_class("C")
    v = mph(60)
    q = road.intensity(v)
    perf = evaluate(seed_car, t, road, v)

    def gain(omega):
        r = _responses(seed_car, omega, t=t)
        r["comfort"] = r["a2"] * _wk(omega)
        return r

    responses = gain(np.exp(_LN_OMEGA))
    ms = {k: _mean_square(q, responses, k) for k in ("z1", "z2", "vrel", "a2", "i", "comfort")}
    g = (seed_car.m1 + seed_car.m2) * STANDARD_GRAVITY
    assert perf.stroke_rms_m == pytest.approx(math.sqrt(ms["z2"]), rel=1e-7)
    assert perf.suspension_velocity_rms_m_s == pytest.approx(math.sqrt(ms["vrel"]), rel=1e-7)
    assert perf.body_accel_rms_m_s2 == pytest.approx(math.sqrt(ms["a2"]), rel=1e-7)
    assert perf.handling_rms == pytest.approx(seed_car.k1 * math.sqrt(ms["z1"]) / g, rel=1e-7)
    assert perf.current_rms_A == pytest.approx(math.sqrt(ms["i"]), rel=1e-7)
    assert perf.power_electrical_W == pytest.approx(t.R_e * ms["i"], rel=1e-7)
    assert perf.comfort_weighted_rms_m_s2 == pytest.approx(math.sqrt(ms["comfort"]), rel=1e-7)


def test_passive_indices_match_quadrature_with_zuo_nayfeh(seed_car):
    road = Road.zuo2013(16e-7)
    q = road.intensity(20.0)
    perf = evaluate(seed_car, ViscousDamper(c=1388.0), road, 20.0, weighting="zuo-nayfeh")

    def gain(omega):
        r = _responses(seed_car, omega, c=1388.0)
        s = 1j * omega
        h = (80.03 * s**2 + 989 * s + 0.02108) / (s**3 + 78.92 * s**2 + 2412 * s + 5614)
        r["comfort"] = r["a2"] * h
        return r

    assert perf.comfort_weighted_rms_m_s2 == pytest.approx(
        math.sqrt(_mean_square(q, gain(np.exp(_LN_OMEGA)), "comfort")), rel=1e-7)


@pytest.mark.parametrize("index", range(12))
def test_closed_forms_on_random_vehicles(index):
    car = random_vehicles(12, seed=2013)[index]
    rng = np.random.default_rng(index)
    c = float(np.exp(rng.uniform(np.log(200), np.log(8000))))
    road = Road.iso8608_class("B")
    v = float(rng.uniform(5, 40))
    closed = ideal_quarter_car(car, c, road.intensity(v))
    perf = evaluate(car, ViscousDamper(c=c), road, v, weighting=None)
    for key, value in closed.items():
        assert getattr(perf, key) == pytest.approx(value, rel=1e-9), key


def test_seed_eq12_13_at_60_mph(seed_car):
    # seed Eq. (12)-(13) under its own convention q = 2 pi Gr V
    v = mph(60)
    perf = evaluate(seed_car, ViscousDamper(c=1388.0), Road.zuo2013(64e-7), v)
    assert perf.power_mechanical_W == pytest.approx(math.pi * 64e-7 * v * 182087.0, rel=1e-10)
    assert perf.suspension_velocity_rms_m_s == pytest.approx(
        math.sqrt(math.pi * 64e-7 * v * 182087.0 / 1388.0), rel=1e-10)
    # Fig. 4 / §3.1: 0.2-0.3 m/s on the average road at 30-70 mph
    assert 0.2 <= perf.suspension_velocity_rms_m_s <= 0.3


@pytest.mark.parametrize("index", range(8))
def test_karnopp_power_invariance(index):
    """Mean power into all dissipative elements = k1 q / 2 for any damping, spring, masses,
    inductance and inertance (white road velocity, no tyre damping)."""
    rng = np.random.default_rng(100 + index)
    car = random_vehicles(8, seed=7)[index]
    road = Road.iso8608_class("D")
    v = float(rng.uniform(5, 40))
    q = road.intensity(v)
    k = 0.1
    t = Transducer(k_e=k, k_t=k, M=float(rng.uniform(200, 1500)), R=float(rng.uniform(0.1, 2)),
                   R_e=float(rng.uniform(0.1, 50)), L=float(rng.choice([0.0, 1e-3, 5e-3])),
                   J=float(rng.choice([0.0, 1e-5, 8e-5])), c_p=float(rng.uniform(0, 300)),
                   c_0=float(rng.uniform(0, 800)))
    perf = evaluate(car, t, road, v)
    assert perf.power_mechanical_W == pytest.approx(car.k1 * q / 2, rel=1e-8)
    losses = (perf.power_electrical_W + perf.power_coil_loss_W + perf.power_parasitic_W
              + perf.power_passive_W)
    assert losses == pytest.approx(car.k1 * q / 2, rel=1e-8)


@pytest.mark.parametrize("seed", range(6))
def test_electrical_fraction_and_optimal_load_at_L0(seed):
    rng = np.random.default_rng(seed)
    car = random_vehicles(1, seed=seed)[0]
    k = float(rng.uniform(0.05, 0.3))
    t = dict(k_e=k, k_t=k, M=float(rng.uniform(200, 1500)), R=float(rng.uniform(0.1, 2)),
             c_p=float(rng.uniform(20, 300)))
    road = Road.iso8608_class("C")
    q = road.intensity(20.0)
    R_opt = optimal_load_resistance(M=t["M"], k_t=k, R=t["R"], c_p=t["c_p"])
    powers = {}
    for factor in (0.8, 1.0, 1.25):
        R_e = R_opt * factor
        perf = evaluate(car, Transducer(**t, R_e=R_e), road, 20.0)
        frac = electrical_power_fraction(**t, R_e=R_e)
        assert perf.power_electrical_W == pytest.approx(frac * car.k1 * q / 2, rel=1e-8)
        powers[factor] = perf.power_electrical_W
    assert powers[1.0] > powers[0.8] and powers[1.0] > powers[1.25]


def test_unstable_model_raises(seed_car):
    with pytest.raises(ModelError, match=r"not asymptotically stable"):
        evaluate(seed_car, ViscousDamper(c=0.0), Road.iso8608_class("C"), 20.0)


def test_feedthrough_gives_inf_with_warning_never_nan():
    car = QuarterCar(**SEED_CAR, c1=300.0)
    t = Transducer(k_e=0.1, k_t=0.1, M=600.0, R=0.5, R_e=3.0, J=3e-5, c_p=100.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        perf = evaluate(car, t, Road.iso8608_class("C"), 20.0)
    assert perf.body_accel_rms_m_s2 == math.inf
    assert any("body_acceleration" in str(w.message) for w in caught)
    # the weighted comfort (strictly proper filter) and tyre-spring load stay finite
    assert math.isfinite(perf.comfort_weighted_rms_m_s2)
    assert math.isfinite(perf.handling_rms)
    values = [v for v in perf.indices().values() if v is not None]
    assert not any(math.isnan(v) for v in values)


def test_every_index_has_a_unit_and_a_value(seed_car):
    t = Transducer(k_e=0.1, k_t=0.1, M=600.0, R=0.5, R_e=3.0, L=1e-3, c_p=100.0)
    perf = evaluate(seed_car, t, Road.iso8608_class("C"), 20.0)
    assert set(perf.indices()) == set(INDEX_UNITS)
    assert all(isinstance(v, float) and math.isfinite(v) for v in perf.indices().values())
    # a passive damper has no electrical indices
    passive = evaluate(seed_car, ViscousDamper(c=1000.0), Road.iso8608_class("C"), 20.0)
    assert passive.power_electrical_W is None and passive.efficiency is None


def test_screw_force_matches_frequency_domain_quadrature(seed_car):
    """Issue 14 item 2: ref-ballscrew, R_e = 5 Ohm, ISO C, 60 mph. The screw carries the
    electromagnetic force M k_t i (270.7 N RMS), the inertance force J M^2 (a2 - a1) (266 N) and
    the parasitic c_p v (57 N): 418 N RMS together (they are correlated, so not the root sum of
    squares, 384 N). Second method: the impedance oracle above, per frequency."""
    import regenopt as ro

    t = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = Road.iso8608_class("C")
    v = mph(60)
    q = road.intensity(v)
    perf = evaluate(seed_car, t, road, v)
    r = _responses(seed_car, np.exp(_LN_OMEGA), t=t)
    s = 1j * np.exp(_LN_OMEGA)
    b = t.J * t.M**2
    r["em"] = t.M * t.k_t * r["i"]
    r["inertance"] = b * s * r["vrel"]                    # b (a2 - a1) = b s v_rel
    r["parasitic"] = t.c_p * r["vrel"]
    r["screw"] = r["em"] + r["inertance"] + r["parasitic"]
    rms = {k: math.sqrt(_mean_square(q, r, k)) for k in ("em", "inertance", "parasitic",
                                                          "screw")}
    assert perf.force_rms_N == pytest.approx(rms["em"], rel=1e-7)
    assert perf.screw_force_rms_N == pytest.approx(rms["screw"], rel=1e-7)
    system = ro.build_model(seed_car, t, road, v)
    X = ro.covariance(system)
    c = system.C[system.output_index("inertance_force")]
    assert math.sqrt(c @ X @ c) == pytest.approx(rms["inertance"], rel=1e-7)
    assert perf.power_parasitic_W == pytest.approx(rms["parasitic"] ** 2 / t.c_p, rel=1e-7)
    # the numbers
    assert (round(perf.force_rms_N, 1), round(rms["inertance"]), round(rms["parasitic"])) == (
        270.7, 266, 57)
    assert perf.screw_force_rms_N == pytest.approx(418.2, abs=0.05)


def test_screw_force_of_a_transducer_without_inertia_or_friction_is_the_em_force(seed_car):
    # J = c_p = 0: nothing but the electromagnetic force passes through the screw; c_0 is a
    # separate damper and stays out of it
    t = Transducer(k_e=0.1, k_t=0.1, M=600.0, R=0.5, R_e=3.0, L=1e-3, c_0=500.0)
    perf = evaluate(seed_car, t, Road.iso8608_class("C"), 20.0)
    assert perf.screw_force_rms_N == perf.force_rms_N
    passive = evaluate(seed_car, ViscousDamper(c=1000.0), Road.iso8608_class("C"), 20.0)
    assert passive.screw_force_rms_N is None


def test_liftoff_probability_is_the_one_tail_eta_below_minus_one(seed_car):
    """Issue 14 item 4: the tyre lifts off when the dynamic load unloads it, eta <= -1, one
    tail of the Gaussian eta: P = Phi(-1/sigma) (scipy.stats.norm, a second formula), half
    the two-tailed P(|eta| >= 1) reported before."""
    import scipy.stats

    from regenopt.indices import label_of

    for suspension in (ViscousDamper(c=1388.0),
                       Transducer(k_e=0.1, k_t=0.1, M=600.0, R=0.5, R_e=3.0, c_p=100.0)):
        perf = evaluate(seed_car, suspension, Road.iso8608_class("D"), 30.0)
        sigma = perf.handling_rms
        assert perf.liftoff_probability == pytest.approx(scipy.stats.norm.cdf(-1.0 / sigma),
                                                         rel=1e-12)
        two_tailed = scipy.stats.norm.sf(1.0 / sigma) + scipy.stats.norm.cdf(-1.0 / sigma)
        assert perf.liftoff_probability == pytest.approx(two_tailed / 2, rel=1e-12)
    assert label_of("liftoff_probability") == "wheel lift-off probability P(eta <= -1)"
