"""Full car: every full-car number of the docs (``python -m studies.full_car [--out DIR]``).

docs/theory.md §11 quotes what this study prints: the preset, the fit of the isotropic
coherence (:mod:`studies.full_car.coherence_fit`), the whole-vehicle mean power against four
quarter cars and two half cars at 30, 60 and 90 mph on ISO 8608 class C for the three track
models, its explanation, what the coherence fit error means for the results, and the seats'
comfort. With ``--out DIR`` it also writes the power table as ``DIR/power_table.csv`` (its
provenance in ``power_table.json``) and the coherence figure ``DIR/coherence_fit.png``.
Everything comes from the library's public API (:func:`regenopt.evaluate`,
:func:`regenopt.build_model`, :func:`regenopt.covariance`,
:func:`regenopt.indices_from_covariance`); the second methods (frequency-domain quadrature with
the published coherence x K1(x), the split of the road into its common and difference tracks)
are written out here.

Setup: preset ``zuo2013-full-car``, passive dampers c = 1388 N s/m at every corner (the
preset's) or the ``ref-ballscrew`` transducer with R_e = 5 Ohm at every corner, ISO 8608
class C, ISO 2631-1 weighting. Independent tracks need a road cutoff (docs/theory.md §11);
they, and the references they are compared with, use ω0 = :data:`CUTOFF`.

**The split.** For a car whose left and right halves are mirror images (the preset), the
motion driven by the common track v_c = (v_left + v_right)/2 is symmetric (heave and pitch:
each side is the half car of half the body) and the motion driven by the difference track
v_d = (v_left - v_right)/2 antisymmetric (roll and warp); summed over the four corners their
power cross terms cancel. The isotropic model drives them by independent sources
(:mod:`regenopt.tracks`), so its power is exactly P_common + P_difference, each computed here
with the other source switched off (the model's own noise intensity matrix set to
diag(1, 0) or diag(0, 1)). Since the half car is linear in the road spectrum S,
2 P_half[S] = 2 P_half[S_c] + 2 P_half[S_d] and 2 P_half[S_c] = P_common, so

    P_full - 2 P_half = P_difference - (2 P_half - P_common)

is what roll and warp draw from the difference track minus what heave and pitch would draw
from it. Independent tracks: S_c = S_d = S/2, so the roll/warp system on a whole road draws
P_anti[S] = 2 P_independent - P_correlated.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import scipy.integrate
import scipy.special

import regenopt as ro
from regenopt.tracks import ISOTROPIC_FIT_ERROR, isotropic_coherence, model_coherence
from studies.half_car import power_closed_form

__all__ = ["main", "PRESET", "QUARTER", "HALF", "ROAD", "CUTOFF", "SPEEDS_MPH", "R_E",
           "suspensions", "PowerRow", "power_rows", "split_by_source", "coherence_effect",
           "seat_comfort", "write_power_table", "CSV_COLUMNS"]

PRESET = "zuo2013-full-car"
QUARTER = "zuo2013-midsize"
HALF = "zuo2013-half-car"
ROAD = ro.Road.iso8608_class("C")
#: Road cutoff ω0 [rad/s] of the independent-tracks comparison.
CUTOFF = 0.1
SPEEDS_MPH = (30.0, 60.0, 90.0)
#: Load resistance of the ref-ballscrew transducer at every corner [Ohm].
R_E = 5.0


def suspensions() -> dict[str, tuple[Any, str]]:
    """label -> (element at every corner, the power index compared)."""
    return {
        "passive c = 1388 N s/m": (ro.DAMPER_PRESETS[PRESET], "power_mechanical_W"),
        f"ref-ballscrew R_e = {R_E:g} Ohm": (
            ro.get_transducer("ref-ballscrew").with_load(R_E), "power_electrical_W"),
    }


def _corners(car: Any, element: Any) -> dict[str, Any]:
    return {c: element for c in car.corner_names}


def _indices(system: ro.LinearSystem) -> dict[str, Any]:
    return ro.indices_from_covariance(system, ro.covariance(system))


def split_by_source(system: ro.LinearSystem) -> list[dict[str, Any]]:
    """The indices of ``system`` driven by each of its white sources alone (the others
    switched off in the noise intensity matrix); mean squares and powers add over them."""
    n = len(system.noise.intensity)
    out = []
    for s in range(n):
        only = tuple(tuple(system.noise.intensity[i][j] if i == j == s else 0.0
                           for j in range(n)) for i in range(n))
        out.append(_indices(replace(system, noise=replace(system.noise, intensity=only))))
    return out


def _no_delay(system: ro.LinearSystem) -> ro.LinearSystem:
    return replace(system, noise=replace(system.noise,
                                         delays=tuple(0.0 for _ in system.noise.delays)))


@dataclass(frozen=True)
class PowerRow:
    """Whole-vehicle mean power [W] of one suspension at one speed (index ``index``).

    ``quarter4``, ``half2``: four quarter cars, two half cars; ``correlated``,
    ``isotropic``: the full car (ω0 = 0); ``*_cutoff``: the same with ω0 = CUTOFF, and
    ``independent`` (only with a cutoff). ``common``, ``difference``: the isotropic full car
    driven by its common or its difference track alone, ``*_no_delay`` the same with the
    rear wheels seeing the road at the same time as the front ones.
    """

    speed_mph: float
    suspension: str
    index: str
    karnopp4: float
    quarter4: float
    half2: float
    correlated: float
    isotropic: float
    common: float
    difference: float
    half2_no_delay: float
    common_no_delay: float
    difference_no_delay: float
    quarter4_cutoff: float
    half2_cutoff: float
    correlated_cutoff: float
    independent: float
    correlated_cutoff_no_delay: float
    independent_no_delay: float

    @property
    def heave_pitch_on_difference(self) -> float:
        """What heave and pitch (two half cars) draw from the difference track, 2 P_half[S_d]."""
        return self.half2 - self.common

    @property
    def roll_warp_whole_road(self) -> float:
        """What roll and warp draw from a whole road (independent tracks, ω0 = CUTOFF)."""
        return 2.0 * self.independent - self.correlated_cutoff

    @property
    def roll_warp_whole_road_no_delay(self) -> float:
        """The same with the rear wheels seeing the road at the same time as the front."""
        return 2.0 * self.independent_no_delay - self.correlated_cutoff_no_delay


def power_rows(speeds_mph: Sequence[float] = SPEEDS_MPH, road: ro.Road = ROAD,
               cutoff: float = CUTOFF) -> list[PowerRow]:
    """The power table: per speed [mph] and suspension of :func:`suspensions`."""
    full = ro.get_vehicle(PRESET)
    half, quarter = ro.get_vehicle(HALF), ro.get_vehicle(QUARTER)
    road_cut = replace(road, cutoff=cutoff)
    rows = []
    for mph in speeds_mph:
        v = ro.mph(mph)
        for label, (element, key) in suspensions().items():
            def full_power(tracks: str, rd: ro.Road, delay: bool = True) -> float:
                car = replace(full, road_tracks=tracks)
                if delay:
                    return ro.evaluate(car, _corners(car, element), rd, v).indices[key]
                return _indices(_no_delay(ro.build_model(car, _corners(car, element), rd,
                                                         v)))[key]

            iso = ro.build_model(full, _corners(full, element), road, v)
            common, difference = (d[key] for d in split_by_source(iso))
            common0, difference0 = (d[key] for d in split_by_source(_no_delay(iso)))
            half_sys = ro.build_model(half, element, road, v)
            rows.append(PowerRow(
                speed_mph=mph, suspension=label, index=key,
                karnopp4=4 * quarter.k1 * road.intensity(v) / 2,
                quarter4=4 * getattr(ro.evaluate(quarter, element, road, v), key),
                half2=2 * ro.evaluate(half, element, road, v).indices[key],
                correlated=full_power("correlated", road), isotropic=full_power("isotropic", road),
                common=common, difference=difference,
                half2_no_delay=2 * _indices(_no_delay(half_sys))[key],
                common_no_delay=common0, difference_no_delay=difference0,
                quarter4_cutoff=4 * getattr(ro.evaluate(quarter, element, road_cut, v), key),
                half2_cutoff=2 * ro.evaluate(half, element, road_cut, v).indices[key],
                correlated_cutoff=full_power("correlated", road_cut),
                independent=full_power("independent", road_cut),
                correlated_cutoff_no_delay=full_power("correlated", road_cut, delay=False),
                independent_no_delay=full_power("independent", road_cut, delay=False)))
    return rows


# --- what the coherence fit error means: quadrature with the published coherence ---------

def _gauss_grid() -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights on (0, ∞) [rad/s]: Gauss-Legendre panels, the tail ω = W/s."""
    g, w = np.polynomial.legendre.leggauss(10)
    edges = np.concatenate([np.linspace(0.0, 200.0, 201), np.geomspace(200.0, 2e4, 61)[1:]])
    lo, hi = edges[:-1, None], edges[1:, None]
    om = ((lo + hi) / 2 + g[None, :] * (hi - lo) / 2).ravel()
    wt = (w[None, :] * (hi - lo) / 2).ravel()
    s = (g + 1) / 2
    return (np.concatenate([om, edges[-1] / s]),
            np.concatenate([wt, (w / 2) * edges[-1] / s ** 2]))


def _source_densities(system: ro.LinearSystem, pairs: Sequence[tuple[str, str]],
                      omega: np.ndarray) -> np.ndarray:
    """(q/π) Re(H_a H_b*) per source, pair and frequency: shape (sources, pairs, f), with
    H = C (jωI - A)⁻¹ Σ_j B_j e^{-jωτ_j} over the channels j of the source."""
    A, B, C = (np.asarray(M, dtype=float) for M in (system.A, system.B, system.C))
    names = sorted({n for p in pairs for n in p})
    rows = C[[system.output_index(n) for n in names]]
    cols = system.noise_columns
    n = A.shape[0]
    R = np.linalg.solve(1j * omega[:, None, None] * np.eye(n)[None] - A[None],
                        np.broadcast_to(B[:, cols], (omega.size, n, len(cols))))
    H = np.einsum("oi,fic->foc", rows, R) * np.exp(
        -1j * omega[:, None, None] * np.asarray(system.noise.delays, dtype=float)[None, None])
    n_src = len(system.noise.intensity)
    out = np.zeros((n_src, len(pairs), omega.size))
    for s in range(n_src):
        Hs = H[:, :, [k for k, src in enumerate(system.noise.sources) if src == s]].sum(axis=2)
        for k, (a, b) in enumerate(pairs):
            ha, hb = Hs[:, names.index(a)], Hs[:, names.index(b)]
            out[s, k] = float(system.q) / math.pi * np.real(ha * np.conj(hb))
    return out


def coherence_effect(speed_mph: float = 60.0, road: ro.Road = ROAD) -> list[dict[str, Any]]:
    """Indices of the isotropic full car (passive dampers) with the rational coherence ρ
    (Lyapunov, and quadrature as the check) and with the published x K1(x) (quadrature).

    Every mean square is linear in the coherence c(ω):
    ms[c] = (1/π)∫ [(1 + c) G_s + (1 - c) G_a]/2 dω, with G_s, G_a the densities of the
    symmetric and antisymmetric responses to a whole road; from the two sources of the
    isotropic model G_s = 2 d_common/(1 + ρ), G_a = 2 d_difference/(1 - ρ). Returns per
    index: the Lyapunov value, the quadrature with ρ, the quadrature with x K1(x), and the
    bound ISOTROPIC_FIT_ERROR·(1/π)∫|G_s - G_a|/2 dω on their difference.
    """
    full = ro.get_vehicle(PRESET)
    v = ro.mph(speed_mph)
    system = ro.build_model(full, _corners(full, ro.DAMPER_PRESETS[PRESET]), road, v)
    flat = _indices(system)
    power_pairs = [(f"{c}.dissipative_force", f"{c}.suspension_velocity")
                   for c in full.corner_names]
    checks = {"power_mechanical_W": power_pairs,
              "roll_accel_rms_rad_s2": [("roll_acceleration", "roll_acceleration")],
              "driver.comfort_weighted_rms_m_s2": [("driver.comfort_weighted",
                                                    "driver.comfort_weighted")]}
    pairs = [p for ps in checks.values() for p in ps]
    omega, weight = _gauss_grid()
    dens = _source_densities(system, pairs, omega)
    x = omega * full.track_front / v
    rho = model_coherence("isotropic", x)
    one_minus_rho = (x / ro.tracks.ISOTROPIC_XC) ** 2 * rho   # 1 - ρ without cancellation
    gamma = isotropic_coherence(x)
    out = []
    k = 0
    for name, ps in checks.items():
        d = dens[:, k:k + len(ps)].sum(axis=1)
        k += len(ps)
        g_s, g_a = 2 * d[0] / (1 + rho), 2 * d[1] / one_minus_rho
        with_rho = float(np.sum(weight * (d[0] + d[1])))
        with_gamma = float(np.sum(weight * ((1 + gamma) * g_s + (1 - gamma) * g_a) / 2))
        bound = ISOTROPIC_FIT_ERROR * float(np.sum(weight * np.abs(g_s - g_a) / 2))
        rms = name != "power_mechanical_W"
        conv = math.sqrt if rms else (lambda z: z)
        out.append({"index": name, "lyapunov": flat[name], "rho": conv(with_rho),
                    "gamma": conv(with_gamma), "ms_bound": bound, "rms": rms,
                    "ms_lyapunov": flat[name] ** 2 if rms else flat[name]})
    return out


def seat_comfort(speed_mph: float = 60.0, road: ro.Road = ROAD,
                 cutoff: float = CUTOFF) -> list[dict[str, Any]]:
    """Seat and body comfort of the full car (passive) for each track model."""
    full = ro.get_vehicle(PRESET)
    v = ro.mph(speed_mph)
    rows = []
    for tracks, rd in (("correlated", road), ("isotropic", road),
                       ("independent", replace(road, cutoff=cutoff))):
        car = replace(full, road_tracks=tracks)
        perf = ro.evaluate(car, _corners(car, ro.DAMPER_PRESETS[PRESET]), rd, v)
        row = {"tracks": tracks, "cutoff": rd.cutoff}
        for pt in car.point_positions:
            for key in ("comfort_weighted_rms_m_s2", "vibration_total_value_m_s2"):
                row[f"{pt}.{key}"] = perf.points[pt][key]
        for key in ("pitch_weighted_rms_rad_s2", "roll_weighted_rms_rad_s2",
                    "roll_accel_rms_rad_s2", "handling_rms_worst"):
            row[key] = perf.indices[key]
        rows.append(row)
    return rows


# --- printing ----------------------------------------------------------------------------

def _section_preset(car: ro.FullCar) -> None:
    print("1. The preset zuo2013-full-car (representative values, see regenopt/params.py):")
    print(f"   m_body = {car.m_body:g} kg, I_pitch = {car.I_pitch:g} kg m^2, I_roll = "
          f"{car.I_roll:g} kg m^2, a = {car.a:g} m, b = {car.b:g} m, tracks "
          f"{car.track_front:g}/{car.track_rear:g} m, k_arb {car.k_arb_front:g}/"
          f"{car.k_arb_rear:g} N/m")
    half_t = car.track_front / 2
    print(f"   roll radius of gyration sqrt(I_roll/m_body) = "
          f"{math.sqrt(car.I_roll / car.m_body):.3f} m; I_roll/(m_body (t/2)^2) = "
          f"{car.I_roll / (car.m_body * half_t ** 2):.4f}; pitch I/(m a b) = "
          f"{car.I_pitch / (car.m_body * car.a * car.b):.4f}")
    print(f"   body share per corner: front {car.body_share('front_left'):.2f} kg, rear "
          f"{car.body_share('rear_left'):.2f} kg; static tyre load front "
          f"{car.static_tyre_load('front_left'):.1f} N, rear "
          f"{car.static_tyre_load('rear_left'):.1f} N")
    for pt, (x, y) in car.point_positions.items():
        print(f"   seat {pt}: x = {x:g} m, y = {y:g} m")
    print()


def _section_fit() -> None:
    from studies.full_car import coherence_fit

    print("2. The rational isotropic coherence (python -m studies.full_car.coherence_fit):")
    for line in coherence_fit.report(coherence_fit.fit()):
        print("   " + line)
    car = ro.get_vehicle(PRESET)
    print("   cross level x_left - x_right of the isotropic tracks (front axle): RMS from the "
          "covariance 2 sqrt(E[y^2]) and the closed form sqrt(q T), T = B/(V x_c):")
    for mph in SPEEDS_MPH:
        v = ro.mph(mph)
        sys = ro.build_model(car, _corners(car, ro.DAMPER_PRESETS[PRESET]), ROAD, v,
                             weighting=None)
        k = sys.states.index("front.track_difference")
        rms = 2.0 * math.sqrt(float(ro.covariance(sys)[k, k]))
        closed = math.sqrt(ROAD.intensity(v) * car.track_front / (v * ro.tracks.ISOTROPIC_XC))
        print(f"     {mph:4.0f} mph: {1e3 * rms:.4f} mm, closed form {1e3 * closed:.4f} mm")
    # the published coherence: E[Δ²] = 2 Gd(n0) n0² 2πB ∫_0^∞ (1 - x K1(x))/x² dx
    f = lambda x: (1.0 - x * scipy.special.k1(x)) / x ** 2  # noqa: E731
    integral = (scipy.integrate.quad(f, 0.0, 1.0, limit=200)[0]
                + scipy.integrate.quad(f, 1.0, math.inf, limit=200)[0])
    rational = math.pi / (2.0 * ro.tracks.ISOTROPIC_XC)      # the same integral for ρ
    print(f"   with x K1(x) the integral of (1 - coherence)/x^2 is {integral:.9f} (pi/2 = "
          f"{math.pi / 2:.9f}), with rho pi/(2 x_c) = {rational:.6f}: the model's RMS cross "
          f"level is {math.sqrt(rational / integral):.4f} of the published coherence's "
          f"({1e3 * closed * math.sqrt(integral / rational):.4f} mm)")
    print()


def _section_power(rows: Sequence[PowerRow]) -> None:
    print(f"3. Whole-vehicle mean power [W], {ROAD.label}: 4 x quarter car ({QUARTER}), "
          f"2 x half car ({HALF}), full car ({PRESET}) with correlated and isotropic tracks "
          f"(omega0 = 0); with omega0 = {CUTOFF:g} rad/s: 4 x quarter, full car correlated, "
          "independent")
    print("     suspension                  index               V [mph]  4 x quarter  "
          "2 x half  correlated  isotropic   | 4 x quarter  correlated  independent")
    for r in rows:
        print(f"     {r.suspension:27s} {r.index:19s} {r.speed_mph:6.0f}  {r.quarter4:11.3f}  "
              f"{r.half2:8.3f}  {r.correlated:10.3f}  {r.isotropic:9.3f}   | "
              f"{r.quarter4_cutoff:11.3f}  {r.correlated_cutoff:10.3f}  {r.independent:11.3f}")
    car = ro.get_vehicle(PRESET)
    print("   wheelbase delay tau = (a + b)/V: " + ", ".join(
        f"{car.wheelbase / ro.mph(m):.4f} s at {m:g} mph" for m in sorted({r.speed_mph
                                                                            for r in rows})))
    print("   the cutoff moves 4 x quarter by: " + ", ".join(
        f"{r.quarter4_cutoff / r.quarter4 - 1:+.4%} ({r.suspension.split()[0]}, "
        f"{r.speed_mph:g} mph)" for r in rows))
    print("   relative to 4 x quarter car (full car / 4 x quarter - 1):")
    for r in rows:
        print(f"     {r.suspension:27s} {r.speed_mph:4.0f} mph: half {r.half2 / r.quarter4 - 1:+.4%}"
              f", correlated {r.correlated / r.quarter4 - 1:+.4%}, isotropic "
              f"{r.isotropic / r.quarter4 - 1:+.4%}, independent "
              f"{r.independent / r.quarter4_cutoff - 1:+.4%} (against 4 x quarter at "
              f"omega0 = {CUTOFF:g})")
    print()


def _section_explain(rows: Sequence[PowerRow]) -> None:
    print("4. The difference explained: quarter -> half (wheelbase) -> full (tracks) [W]")
    half = ro.get_vehicle(HALF)
    print("   wheelbase (passive): 2 P_half - 4 P_quarter, and its closed form "
          "2 (-q k1r z1r(tau)) (docs/theory.md §8):")
    for r in rows:
        if r.index != "power_mechanical_W":
            continue
        sys = ro.build_model(half, ro.DAMPER_PRESETS[HALF], ROAD, ro.mph(r.speed_mph),
                             weighting=None)
        _, term = power_closed_form(sys, half)
        print(f"     {r.speed_mph:4.0f} mph: {r.half2 - r.quarter4:+8.3f}  closed form "
              f"{2 * term:+8.3f}   (4 x Karnopp k1 q/2 = {r.karnopp4:.3f})")
    print("   tracks (isotropic): P_full = P_common + P_difference; heave/pitch on the "
          "difference track 2 P_half - P_common; track effect = P_difference - that = "
          "P_full - 2 P_half")
    print("     suspension                  V [mph]  P_common  P_difference  heave/pitch "
          "on difference  track effect  | no delay: P_common  P_difference  2 P_half")
    for r in rows:
        print(f"     {r.suspension:27s} {r.speed_mph:6.0f}  {r.common:8.3f}  "
              f"{r.difference:12.3f}  {r.heave_pitch_on_difference:25.3f}  "
              f"{r.difference - r.heave_pitch_on_difference:+12.3f}  | "
              f"{r.common_no_delay:18.3f}  {r.difference_no_delay:12.3f}  "
              f"{r.half2_no_delay:8.3f}")
    for r in rows:
        print(f"     {r.suspension:27s} {r.speed_mph:4.0f} mph, no delay: P_common + P_difference"
              f" - 2 P_half = {r.common_no_delay + r.difference_no_delay - r.half2_no_delay:+.3f}")
    print(f"   independent tracks (omega0 = {CUTOFF:g}): roll/warp on a whole road "
          "P_anti = 2 P_independent - P_correlated against heave/pitch P_correlated "
          "(= 2 P_half)")
    for r in rows:
        print(f"     {r.suspension:27s} {r.speed_mph:4.0f} mph: P_anti {r.roll_warp_whole_road:8.3f}"
              f", P_correlated {r.correlated_cutoff:8.3f}, 4 x quarter "
              f"{r.quarter4_cutoff:8.3f}; P_independent = (P_correlated + P_anti)/2 = "
              f"{r.independent:.3f}; no delay: P_anti {r.roll_warp_whole_road_no_delay:.3f}, "
              f"P_correlated {r.correlated_cutoff_no_delay:.3f}; P_anti / 4 x quarter - 1 = "
              f"{r.roll_warp_whole_road / r.quarter4_cutoff - 1:+.2%}")
    print()


def _section_coherence(speed_mph: float) -> None:
    print(f"5. What the fit error means (isotropic, passive, {speed_mph:g} mph): the index "
          "with the rational coherence (Lyapunov; quadrature) and with x K1(x) (quadrature)")
    for e in coherence_effect(speed_mph):
        what = "RMS" if e["rms"] else "mean"
        print(f"   {e['index']:34s} Lyapunov {e['lyapunov']:.6g}, quadrature rho "
              f"{e['rho']:.6g} (rel. {abs(e['rho'] / e['lyapunov'] - 1):.1e}), x K1(x) "
              f"{e['gamma']:.6g} ({e['gamma'] / e['lyapunov'] - 1:+.3%} of the {what}); "
              f"bound on the mean-square change {e['ms_bound'] / e['ms_lyapunov']:.2%}")
    print()


def _section_comfort(speed_mph: float) -> None:
    print(f"6. Seat comfort (passive, {speed_mph:g} mph, {ROAD.label}; independent with "
          f"omega0 = {CUTOFF:g}) [m/s^2, rad/s^2]:")
    print("     tracks        driver Wk  driver VTV  rear Wk  rear VTV  pitch We  roll We  "
          "roll RMS  worst handling")
    for r in seat_comfort(speed_mph):
        print(f"     {r['tracks']:12s}  {r['driver.comfort_weighted_rms_m_s2']:9.4f}  "
              f"{r['driver.vibration_total_value_m_s2']:10.4f}  "
              f"{r['rear_passenger.comfort_weighted_rms_m_s2']:7.4f}  "
              f"{r['rear_passenger.vibration_total_value_m_s2']:8.4f}  "
              f"{r['pitch_weighted_rms_rad_s2']:8.4f}  {r['roll_weighted_rms_rad_s2']:7.4f}  "
              f"{r['roll_accel_rms_rad_s2']:8.4f}  {r['handling_rms_worst']:14.4f}")
    print()


#: Columns of power_table.csv: the PowerRow fields, W except speed_mph and the labels.
CSV_COLUMNS = ("speed_mph", "suspension", "index", "karnopp4", "quarter4", "half2",
               "correlated", "isotropic", "common", "difference", "half2_no_delay",
               "common_no_delay", "difference_no_delay", "quarter4_cutoff", "half2_cutoff",
               "correlated_cutoff", "independent", "correlated_cutoff_no_delay",
               "independent_no_delay")


def write_power_table(rows: Sequence[PowerRow], path: Path) -> Path:
    """The power table as a plain CSV (one row per speed and suspension) with its sidecar."""
    from regenopt.io import provenance, write_csv

    notes = [f"whole-vehicle mean power [W] of the index named in 'index'; {ROAD.label}; "
             f"*_cutoff and independent with omega0 = {CUTOFF:g} rad/s",
             "quarter4: 4 x zuo2013-midsize; half2: 2 x zuo2013-half-car; the rest: "
             "zuo2013-full-car with the track model named (common/difference: the isotropic "
             "model driven by one of its two sources; *_no_delay: rear wheels without the "
             "wheelbase delay)", "docs/theory.md §11"]
    return write_csv(path, CSV_COLUMNS, [[getattr(r, c) for c in CSV_COLUMNS] for r in rows],
                     notes, provenance=provenance(command="python -m studies.full_car",
                                                  road=ROAD.label, cutoff_rad_s=CUTOFF,
                                                  load_resistance_ohm=R_E))


def main(argv: Sequence[str] | None = None) -> int:
    """Print every full-car number the docs quote; with --out, write the table and figure."""
    parser = argparse.ArgumentParser(prog="python -m studies.full_car", description=main.__doc__)
    parser.add_argument("--speeds-mph", type=float, nargs="+", default=list(SPEEDS_MPH),
                        metavar="MPH", help="speeds of the power table (default 30 60 90)")
    parser.add_argument("--out", type=Path, default=None,
                        help="directory for power_table.csv (+ .json) and coherence_fit.png")
    args = parser.parse_args(argv)
    if any(not (s > 0) for s in args.speeds_mph):
        parser.error(f"--speeds-mph must be > 0 [mph]; got {args.speeds_mph}")
    car = ro.get_vehicle(PRESET)
    print(f"Full car study: {PRESET}, {ROAD.label}, weighting iso2631, regenopt "
          f"{ro.__version__}")
    print()
    _section_preset(car)
    _section_fit()
    rows = power_rows(args.speeds_mph)
    _section_power(rows)
    _section_explain(rows)
    _section_coherence(60.0)
    _section_comfort(60.0)
    if args.out is not None:
        from regenopt.io import save_figure
        from studies.full_car import coherence_fit

        table = write_power_table(rows, args.out / "power_table.csv")
        figure = save_figure(coherence_fit.figure(coherence_fit.fit()),
                             args.out / "coherence_fit.png", dpi=110)
        print(f"wrote {table} (+ {table.with_suffix('.json').name}) and {figure}")
    return 0
