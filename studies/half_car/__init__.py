"""Half car: every half-car number of the docs (``python -m studies.half_car``).

docs/theory.md §6-§8, docs/validation.md ("Half car") and the notebook
docs/notebooks/half_car.py quote the numbers this study prints. Everything comes from the
library's public API (:func:`regenopt.evaluate`, :func:`regenopt.build_model`,
:mod:`regenopt.lyapunov`, :mod:`regenopt.indices`); the second methods (frequency-domain
quadrature, the P_ff + P_rr + e^{Aτ}Y form, the closed form of the vehicle's mean power, two
quarter cars at dynamic index 1, scipy's expm) are written out here.

Setup: preset ``zuo2013-half-car``, passive dampers c = 1388 N s/m (the preset's) or the
``ref-ballscrew`` transducer, ISO 8608 class C road, ISO 2631-1 Wk weighting.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from typing import Any, Sequence

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.special

import regenopt as ro
from regenopt import lyapunov
from regenopt.indices import specs
from regenopt.model import assemble, model_parameters, model_structure

__all__ = ["main", "PRESET", "ROAD", "DAMPER", "quadrature_covariance", "power_closed_form",
           "without_delay", "power_vs_speed"]

PRESET = "zuo2013-half-car"
ROAD = ro.Road.iso8608_class("C")
DAMPER = ro.DAMPER_PRESETS[PRESET]

#: Per-corner indices compared in the decoupling check.
#: (The half car weights comfort at the CG and the seats, not over the corners.)
DECOUPLING_KEYS = ("body_accel_rms_m_s2", "handling_rms",
                   "stroke_rms_m", "suspension_velocity_rms_m_s", "power_mechanical_W",
                   "force_rms_N", "power_electrical_W", "current_rms_A")


def without_delay(system: ro.LinearSystem) -> ro.LinearSystem:
    """The same model with the rear wheel seeing the road at the same time as the front."""
    return replace(system, noise=replace(system.noise,
                                         delays=tuple(0.0 for _ in system.noise.delays)))


def quadrature_covariance(system: ro.LinearSystem, outputs: Sequence[str],
                          w_max: float = 2 * math.pi * 1e4) -> np.ndarray:
    """E[y yᵀ] of ``outputs`` by quadrature of H(jω) = C (jωI - A)⁻¹ (B_f + B_r e^{-jωτ}).

    The second method for the delayed-input covariance: q/π ∫_0^∞ Re(H H*) dω, adaptive
    quadrature up to ``w_max`` [rad/s], the tail of the leading term C (B_f + B_r e^{-jωτ})/(jω)
    in closed form (sine integral). Outputs without feed-through of the noise only.
    """
    A, B, C = (np.asarray(M, dtype=float) for M in (system.A, system.B, system.C))
    cf, cr = system.noise_columns
    bf, br = B[:, cf], B[:, cr]
    tau = float(system.noise.delays[1])
    Cr = C[[system.output_index(o) for o in outputs]]
    n = A.shape[0]

    def integrand(w: float) -> np.ndarray:
        h = Cr @ np.linalg.solve(1j * w * np.eye(n) - A, bf + br * np.exp(-1j * w * tau))
        return np.real(np.outer(h, np.conj(h)))

    edges = np.concatenate([[0.0, 2.0, 6.0, 10.0, 30.0, 60.0, 80.0, 120.0],
                            np.geomspace(300.0, w_max, 60)])
    total = np.zeros((len(outputs), len(outputs)))
    for lo, hi in zip(edges[:-1], edges[1:]):
        val, _ = scipy.integrate.quad_vec(integrand, lo, hi, epsabs=0.0, epsrel=1e-12,
                                          limit=400)
        total += val
    a, b = Cr @ bf, Cr @ br
    x = w_max * tau
    si, _ = scipy.special.sici(x)
    cos_tail = tau * (math.cos(x) / x - math.pi / 2 + si)   # ∫_W^∞ cos(τω)/ω² dω
    total += ((np.outer(a, a) + np.outer(b, b)) / w_max
              + (np.outer(a, b) + np.outer(b, a)) * cos_tail)
    return float(system.q) / math.pi * total


def delay_form_covariance(system: ro.LinearSystem) -> np.ndarray:
    """X = q (P_ff + P_rr + e^{Aτ}Y + (e^{Aτ}Y)ᵀ), A Y + Y Aᵀ + B_f B_rᵀ = 0 (three solves)."""
    A, B = np.asarray(system.A, dtype=float), np.asarray(system.B, dtype=float)
    cf, cr = system.noise_columns
    bf, br = B[:, [cf]], B[:, [cr]]
    tau = float(system.noise.delays[1])
    P_ff = scipy.linalg.solve_continuous_lyapunov(A, -bf @ bf.T)
    P_rr = scipy.linalg.solve_continuous_lyapunov(A, -br @ br.T)
    Y = scipy.linalg.solve_continuous_lyapunov(A, -bf @ br.T)
    E = scipy.linalg.expm(A * tau) @ Y
    return float(system.q) * (P_ff + P_rr + E + E.T)


def power_closed_form(system: ro.LinearSystem, car: ro.HalfCar) -> tuple[float, float]:
    """The vehicle's mean power from the energy balance (docs/theory.md §7), and its delay term.

    P = q (k1f + k1r)/2 - q k1r z1r(τ), where z1r(τ) is the rear tyre deflection at the time τ
    after a unit impulse of the front road velocity (the free response from x(0) = B_f):
    z1r(τ) = [e^{Aτ} B_f] at the state ``rear.tyre_deflection``. Returns (P [W], the delay
    term -q k1r z1r(τ) [W]).
    """
    A, B = np.asarray(system.A, dtype=float), np.asarray(system.B, dtype=float)
    cf, _ = system.noise_columns
    tau = float(system.noise.delays[1])
    g = scipy.linalg.expm(A * tau) @ B[:, cf]
    z1r = g[system.states.index("rear.tyre_deflection")]
    q = float(system.q)
    term = -q * car.rear.k1 * z1r
    return q * (car.front.k1 + car.rear.k1) / 2 + term, term


def power_vs_speed(car: ro.HalfCar, suspension: Any, speeds: Sequence[float],
                   road: ro.Road = ROAD) -> list[dict[str, float]]:
    """Per speed [m/s]: the vehicle's total mechanical power with and without the delay, its
    Karnopp value (k1f + k1r) q/2, the driver's comfort and the pitch acceleration."""
    rows = []
    for v in speeds:
        sys = ro.build_model(car, suspension, road, v)
        flat = _indices(sys)
        flat0 = _indices(without_delay(sys))
        rows.append({
            "speed": v, "tau": float(sys.noise.delays[1]), "q": float(sys.q),
            "P": flat["power_mechanical_W"], "P_no_delay": flat0["power_mechanical_W"],
            "karnopp": (car.front.k1 + car.rear.k1) * float(sys.q) / 2,
            "driver": flat["driver.comfort_weighted_rms_m_s2"],
            "driver_no_delay": flat0["driver.comfort_weighted_rms_m_s2"],
            "pitch": flat["pitch_accel_rms_rad_s2"],
            "pitch_no_delay": flat0["pitch_accel_rms_rad_s2"],
            "P_electrical": flat.get("power_electrical_W"),
        })
    return rows


def _indices(system: ro.LinearSystem) -> dict[str, Any]:
    """Every index of a numeric model under its flat name."""
    return ro.indices_from_covariance(system, ro.covariance(system))


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def _section_preset(car: ro.HalfCar) -> None:
    print("1. The preset zuo2013-half-car (representative values, see regenopt/params.py):")
    share = car.body_share("front") / car.m_body
    print(f"   m_body = {car.m_body:g} kg (2 x 362.7), I_pitch = {car.I_pitch:g} kg m^2, "
          f"a = {car.a:g} m, b = {car.b:g} m, wheelbase {car.wheelbase:g} m")
    print(f"   front share b/(a+b) = {100 * share:.1f} %: body share front "
          f"{car.body_share('front'):.2f} kg, rear {car.body_share('rear'):.2f} kg")
    print(f"   static tyre load front {car.static_tyre_load('front'):.1f} N, "
          f"rear {car.static_tyre_load('rear'):.1f} N")
    print(f"   radius of gyration sqrt(I/m) = {math.sqrt(car.I_pitch / car.m_body):.3f} m, "
          f"dynamic index I/(m a b) = {car.dynamic_index:.4f}")
    x = car.point_positions["driver"]
    print(f"   driver's seat x = {x:g} m ({car.a - x:.1f} m behind the front axle)")
    print()


def _section_registry() -> None:
    print("2. Index registry: vehicle and point indices (regenopt.indices):")
    for scope, prefix in (("vehicle", ""), ("point", "driver.")):
        for s in specs(scope):
            print(f"   {scope:7s} {prefix + s.name:36s} [{s.unit}]  {s.formula}")
    print()


def _section_covariance(car: ro.HalfCar, speeds: Sequence[float]) -> None:
    print("3. Exact delay covariance (preset, passive c = 1388 N s/m, ISO C); differences of the "
          "output covariance scaled by sqrt(E[y_i^2] E[y_j^2]):")
    outputs = ["front.stroke", "rear.stroke", "front.tyre_load_ratio", "rear.tyre_load_ratio",
               "body_acceleration", "pitch_acceleration", "front.suspension_velocity",
               "rear.suspension_velocity"]
    for v in speeds:
        sys = ro.build_model(car, DAMPER, ROAD, v, weighting=None)
        X = lyapunov.covariance(sys)
        X3 = delay_form_covariance(sys)
        form = np.max(np.abs(X - X3)) / np.max(np.abs(X3))
        C = np.asarray(sys.C)[[sys.output_index(o) for o in outputs]]
        exact = C @ X @ C.T
        quad = quadrature_covariance(sys, outputs)
        scale = np.sqrt(np.outer(np.diag(exact), np.diag(exact)))
        dev = np.max(np.abs(exact - quad) / scale)
        X0 = lyapunov.covariance(without_delay(sys))
        effect = np.max(np.abs(C @ X0 @ C.T - exact) / scale)
        print(f"   V = {v:4.1f} m/s, tau = {float(sys.noise.delays[1]):.4f} s: "
              f"one equation vs P_ff + P_rr + e^(A tau)Y form {form:.1e}; "
              f"vs quadrature {dev:.1e} (8 outputs, scaled); without the delay they change by "
              f"{effect:.3f}")
    print()


def _section_decoupling(car: ro.HalfCar, speeds: Sequence[float]) -> None:
    print("4. Dynamic index 1 (I_pitch = m_body a b) = two quarter cars "
          "(max relative difference over the per-corner indices):")
    dec = replace(car, I_pitch=car.m_body * car.a * car.b)
    quarters = dec.equivalent_quarter_cars()
    tr = ro.get_transducer("ref-ballscrew")
    for label, susp in (("passive c = 1388", DAMPER),
                        ("ref-ballscrew, R_e = 3 / 7 Ohm",
                         {"front": tr.with_load(3.0), "rear": tr.with_load(7.0)})):
        worst = 0.0
        for v in speeds:
            half = ro.evaluate(dec, susp, ROAD, v)
            for name, quarter in quarters.items():
                element = susp[name] if isinstance(susp, dict) else susp
                ref = ro.evaluate(quarter, element, ROAD, v)
                for key in DECOUPLING_KEYS:
                    r = getattr(ref, key)
                    if r is not None:
                        worst = max(worst, _rel(getattr(half.corners[name], key), r))
        print(f"   {label:32s} speeds {', '.join(f'{v:g}' for v in speeds)} m/s: {worst:.1e}")
    print(f"   body shares: {quarters['front'].m2:.2f} kg front, {quarters['rear'].m2:.2f} kg rear")
    print()


def _section_karnopp(car: ro.HalfCar, speeds: Sequence[float]) -> None:
    print("5. Karnopp under the wheelbase delay: total mechanical power P against "
          "(k1f + k1r) q/2 (passive c = 1388, ISO C)")
    print("   closed form P = q (k1f + k1r)/2 - q k1r z1r(tau) vs the Lyapunov P, and P at "
          "dynamic index 1:")
    dec = replace(car, I_pitch=car.m_body * car.a * car.b)
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    print("     V [m/s]  tau [s]   P [W]     (k1f+k1r)q/2  P/Karnopp-1  closed form  "
          "index 1: P/Karnopp-1")
    for v in speeds:
        sys = ro.build_model(car, DAMPER, ROAD, v, weighting=None)
        P = _indices(sys)["power_mechanical_W"]
        closed, _ = power_closed_form(sys, car)
        karnopp = (car.front.k1 + car.rear.k1) * float(sys.q) / 2
        P1 = ro.evaluate(dec, DAMPER, ROAD, v, weighting=None).power_mechanical_W
        print(f"     {v:7.2f}  {float(sys.noise.delays[1]):.4f}  {P:9.3f}  {karnopp:9.3f}    "
              f"{P / karnopp - 1:+.3e}   {_rel(closed, P):.1e}      {P1 / karnopp - 1:+.1e}")
    sys = ro.build_model(car, tr, ROAD, 20.0)
    P = _indices(sys)["power_mechanical_W"]
    closed, _ = power_closed_form(sys, car)
    karnopp = (car.front.k1 + car.rear.k1) * float(sys.q) / 2
    print(f"   ref-ballscrew (L, J), R_e = 5 Ohm, 20 m/s: P/Karnopp-1 = {P / karnopp - 1:+.3e}, "
          f"closed form vs Lyapunov {_rel(closed, P):.1e}")
    grid = np.geomspace(1.0, 60.0, 400)
    dev = []
    for v in grid:
        sys = ro.build_model(car, DAMPER, ROAD, float(v), weighting=None)
        closed, term = power_closed_form(sys, car)
        dev.append(term / (closed - term))
    dev = np.array(dev)
    k_max, k_min = int(np.argmax(dev)), int(np.argmin(dev))
    print(f"   over 1-60 m/s (400 speeds, closed form): P/Karnopp - 1 from {dev[k_min]:+.3e} "
          f"at {grid[k_min]:.2f} m/s to {dev[k_max]:+.3e} at {grid[k_max]:.2f} m/s")
    print()


def _section_speed(car: ro.HalfCar) -> None:
    print("6. Four corners (2 x half car) vs speed, passive c = 1388, ISO C, with / without "
          "the delay:")
    print("     V [mph]  four-corner P [W]  no delay [W]  P/Karnopp-1  4 k1 q/2 [W]  driver Wk [m/s^2]  "
          "no delay  pitch [rad/s^2]  no delay")
    mphs = (20.0, 40.0, 60.0, 80.0)
    for row in power_vs_speed(car, DAMPER, [ro.mph(m) for m in mphs]):
        print(f"     {ro.to_mph(row['speed']):7.0f}  {2 * row['P']:17.2f}  "
              f"{2 * row['P_no_delay']:12.2f}  {row['P'] / row['karnopp'] - 1:+.2e}  {2 * row['karnopp']:12.2f}  "
              f"{row['driver']:17.4f}  {row['driver_no_delay']:8.4f}  {row['pitch']:15.4f}  "
              f"{row['pitch_no_delay']:8.4f}")
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    row = power_vs_speed(car, tr, [ro.mph(60.0)])[0]
    print(f"   ref-ballscrew R_e = 5 Ohm at 60 mph: four-corner mechanical {2 * row['P']:.2f} W, "
          f"electrical {2 * row['P_electrical']:.2f} W")
    print()


def _section_casadi(car: ro.HalfCar, speeds: Sequence[float]) -> None:
    import casadi as ca

    print("7. CasADi: expm_casadi (Pade 6, scaling and squaring) against scipy.linalg.expm, and "
          "the builders:")
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    worst_builder = 0.0
    for label, susp in (("passive c = 1388", DAMPER), ("ref-ballscrew R_e = 5", tr)):
        for v in speeds:
            sys = ro.build_model(car, susp, ROAD, v)
            A = np.asarray(sys.A)
            tau = float(sys.noise.delays[1])
            s = lyapunov.squarings_for(np.linalg.norm(A * tau, 1))
            E = np.array(ca.evalf(lyapunov.expm_casadi(ca.DM(A * tau), squarings=s)))
            ref = scipy.linalg.expm(A * tau)
            err = np.max(np.abs(E - ref)) / np.max(np.abs(ref))
            # covariance with g = e^{A tau} B_f from the CasADi exponential
            B = np.asarray(sys.B)
            cf, cr = sys.noise_columns
            g = E @ B[:, cf]
            Q = (np.outer(B[:, cf], B[:, cf]) + np.outer(B[:, cr], B[:, cr])
                 + np.outer(g, B[:, cr]) + np.outer(B[:, cr], g))
            Xc = float(sys.q) * lyapunov.solve_unit(A, 0.5 * (Q + Q.T))
            X = lyapunov.covariance(sys)
            cov = np.max(np.abs(Xc - X)) / np.max(np.abs(X))
            print(f"   {label:22s} V = {v:4.1f} m/s: ||A tau||_1 = {np.linalg.norm(A * tau, 1):9.1f},"
                  f" {s:2d} squarings, expm rel. error {err:.1e}, covariance {cov:.1e}")
            structure = model_structure(car, susp, ROAD, "iso2631")
            values = model_parameters(car, susp, ROAD, v)
            names = list(values)
            sym = ca.SX.sym("p", len(names))
            cas = assemble(structure, {n: sym[i] for i, n in enumerate(names)},
                           backend="casadi")
            f = ca.Function("m", [sym], [cas.A, cas.B, cas.C, cas.D])
            for got, want in zip(f([values[n] for n in names]), (sys.A, sys.B, sys.C, sys.D)):
                worst_builder = max(worst_builder, float(np.max(np.abs(np.array(got) - want))))
    print(f"   CasADi vs numpy builder, largest |difference| of A, B, C, D: {worst_builder:.1e}")
    # derivative of expm_casadi against a central difference of scipy's expm
    sys = ro.build_model(car, DAMPER, ROAD, 20.0, weighting=None)
    A = np.asarray(sys.A) * float(sys.noise.delays[1])
    t = ca.SX.sym("t")
    s = lyapunov.squarings_for(1.1 * np.linalg.norm(A, 1))
    dE = ca.Function("dE", [t], [ca.jacobian(ca.vec(lyapunov.expm_casadi(t * ca.DM(A),
                                                                          squarings=s)), t)])
    got = np.array(dE(1.0)).reshape(A.shape, order="F")
    h = 1e-6
    fd = (scipy.linalg.expm((1 + h) * A) - scipy.linalg.expm((1 - h) * A)) / (2 * h)
    print(f"   d/dt expm(t A tau) at t = 1 (passive, 20 m/s): CasADi derivative vs central "
          f"difference of scipy {np.max(np.abs(got - fd)) / np.max(np.abs(fd)):.1e}")
    print()


def main(argv: Sequence[str] | None = None) -> int:
    """Print every half-car number the docs quote."""
    parser = argparse.ArgumentParser(prog="python -m studies.half_car", description=main.__doc__)
    parser.add_argument("--quick", action="store_true",
                        help="quadrature at one speed only (faster)")
    args = parser.parse_args(argv)
    car = ro.get_vehicle(PRESET)
    print(f"Half car study: {PRESET}, {ROAD.label}, weighting iso2631, regenopt "
          f"{ro.__version__}")
    print()
    _section_preset(car)
    _section_registry()
    _section_covariance(car, (20.0,) if args.quick else (8.0, 20.0, 35.0))
    _section_decoupling(car, (5.0, 20.0, 35.0))
    _section_karnopp(car, (5.0, 10.0, 20.0, ro.mph(60.0), 35.0))
    _section_speed(car)
    _section_casadi(car, (8.0, 20.0, 35.0))
    return 0
