"""Reproduction of Zuo & Zhang (2013): Figures 3-13 and 18, the validation table, the misprints.

The seed paper (L. Zuo and P.-S. Zhang, "Energy harvesting, ride comfort, and road handling of
regenerative vehicle suspensions", J. Vib. Acoust. 135, 011002, 2013) analyses the nominal
mid-size car of its section 3 (preset ``zuo2013-midsize``: m1 = 40 kg, m2 = 362.7 kg,
k1 = 182 087 N/m, k2 = 20 053 N/m, c2 = 1388 N s/m) on a good and an average road, Gr = 16e-7
("B", dashed) and 64e-7 ("C", solid), at 0-100 mph, in its own road convention
q = 2π Gr V (:meth:`regenopt.road.Road.zuo2013`). This module redraws its figures, repeats the
same speed sweeps on ISO 8608 roads (classes B and C at their geometric means) so the factor
between the conventions shows, and checks every quantitative statement of the paper.

Every number comes from :func:`regenopt.h2.evaluate` or the model builder
(:func:`regenopt.model.build_model`); the only formulas written here are the seed's own printed
formulas, kept as the objects under test (``_seed_*``), never used for a result.

Run it as ``regenopt reproduce zuo2013 --out DIR`` or ``python -m studies.zuo2013 --out DIR``.
It writes the figures, ``summary.json`` (headline numbers and provenance), ``validation.md``
(the tables of ``docs/validation.md``) and the sweep data as CSV.

Examples
--------
>>> v = validation()
>>> round(v["numbers"]["power_four_wheels_60mph_W"]["average"], 1)   # seed: ~400 W
392.8
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import functools
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from .. import io as rio
from .. import plotting as rp
from ..argtypes import OneLineParser, integer
from ..analytic import ideal_quarter_car
from ..errors import ParameterError, RegenoptError
from ..h2 import INDEX_UNITS, Performance, evaluate
from ..indices import label_of, unit_of
from ..model import Suspension, build_model
from ..params import DAMPER_PRESETS, TRANSDUCER_PRESETS, VEHICLE_PRESETS, QuarterCar, ViscousDamper
from ..road import ISO8608_CLASSES, ISO8608_N0, Road
from ..units import STANDARD_GRAVITY, mph, to_mph

__all__ = [
    "SEED",
    "VEHICLE",
    "DAMPER",
    "SEED_GR",
    "ISO_CLASS",
    "CONVENTIONS",
    "FIGURES",
    "SpeedSweep",
    "Sensitivity",
    "StudyResult",
    "study_roads",
    "speed_grid",
    "speed_sweep",
    "perturbed",
    "sensitivity",
    "optimal_damping_ratio",
    "grid_optimum",
    "body_mode",
    "validation",
    "validation_markdown",
    "run_study",
    "add_arguments",
    "main",
]

SEED = ("L. Zuo and P.-S. Zhang, Energy harvesting, ride comfort, and road handling of "
        "regenerative vehicle suspensions, J. Vib. Acoust. 135 (2013) 011002")

#: The nominal car and damper of the seed's section 3.
VEHICLE: QuarterCar = VEHICLE_PRESETS["zuo2013-midsize"]
DAMPER: ViscousDamper = DAMPER_PRESETS["zuo2013-midsize"]

#: The seed's roughness coefficients (section 3), in its convention q = 2π Gr V.
SEED_GR: dict[str, float] = {"good": 16e-7, "average": 64e-7}
#: The ISO 8608 classes the seed names for them.
ISO_CLASS: dict[str, str] = {"good": "B", "average": "C"}
ROADS = ("good", "average")
CONVENTIONS = ("zuo2013", "iso8608")
#: The seed's comfort weighting (its Eq. 7); the exact ISO 2631-1 Wk is drawn alongside.
WEIGHTING = "zuo-nayfeh"

#: Speed at which the normalised sensitivities are evaluated (any speed gives the same ratios).
SENSITIVITY_SPEED = mph(60.0)
#: Ratio range of the sensitivity figures 8-10, 12, 13 [-].
RATIO_RANGE = (0.2, 3.0)
#: Fixed grids of the validation (independent of ``--points``, so the tables are stable).
VALIDATION_RATIOS = np.round(np.arange(0.2, 3.0001, 0.1), 10)
VALIDATION_SPEEDS_MPH = np.arange(5.0, 100.0001, 5.0)
#: The seed's figure resolution for the optimal damping (it reads 0.4 and 1.6 off Fig. 12).
SEED_DAMPING_GRID = np.round(np.arange(0.2, 3.0001, 0.2), 10)
#: Body-mass perturbation of Fig. 11 [-].
FIG11_BODY_MASS_RATIO = 1.5

#: Section 4 of the seed (road test of the super-compact car), as printed.
ROAD_TEST = {
    "speed_mph": 25.0,
    "power_one_absorber_W": 14.6,       # §4.2, Fig. 17
    "rms_velocity_absorber_m_s": 0.086,  # §4.2, Fig. 16
    "absorber_angle_deg": 30.0,          # §4.1
    "rms_velocity_vertical_m_s": 0.099,  # §4.2
    "power_four_wheels_W": 58.0,         # §4.2
    "scaling": 2.2,                      # §4.3, = 1.48²
    "curb_weight_test_kg": 1088.0,       # §4.1 (2398 lb)
    "curb_weight_midsize_kg": 1610.8,    # §4.3 (3551 lb)
}

_LB = 0.45359237  # kg per pound (exact), for checking the seed's lb -> kg conversions

#: Figure file stems, in the order the study writes them.
FIGURES: tuple[str, ...] = (
    "fig03_suspension_displacement",
    "fig04_suspension_velocity",
    "fig05_power_four_wheels",
    "fig06_ride_comfort",
    "fig07_road_handling",
    "fig08_tyre_stiffness",
    "fig09_wheel_mass",
    "fig10_body_mass",
    "fig11_frequency_response",
    "fig12_damping",
    "fig13_spring_stiffness",
    "fig18_power_one_absorber",
    "fig03_suspension_displacement_conventions",
    "fig04_suspension_velocity_conventions",
    "fig05_power_four_wheels_conventions",
    "fig06_ride_comfort_conventions",
    "fig07_road_handling_conventions",
    "fig18_power_one_absorber_conventions",
)

# parameter key -> (what varies, figure stem)
_PARAMETERS: dict[str, tuple[str, str]] = {
    "k1": ("tyre stiffness k1", "fig08_tyre_stiffness"),
    "m1": ("wheel mass m1", "fig09_wheel_mass"),
    "m2": ("body mass m2", "fig10_body_mass"),
    "c2": ("damping c2", "fig12_damping"),
    "k2": ("spring stiffness k2", "fig13_spring_stiffness"),
}
_SENSITIVITY_INDICES = ("comfort_weighted_rms_m_s2", "handling_rms", "power_mechanical_W")
_INDEX_STYLES = {
    "comfort_weighted_rms_m_s2": ("-", "k"),
    "handling_rms": ("--", "tab:red"),
    "power_mechanical_W": ("-.", "tab:blue"),
}
_COMFORT_ISO = "comfort_iso2631_rms_m_s2"


# ---------------------------------------------------------------------------------------------
# Inputs


def study_roads(convention: str) -> dict[str, Road]:
    """The good and average roads of the study in ``convention`` ("zuo2013" or "iso8608").

    ``zuo2013``: the seed's Gr = 16e-7 and 64e-7 with q = 2π Gr V. ``iso8608``: ISO 8608
    classes B and C at their geometric means, q = 2π² Gd(n0) n0² V.
    """
    if convention == "zuo2013":
        return {r: Road.zuo2013(SEED_GR[r], label=f"{r} road ({ISO_CLASS[r]}), Gr = "
                                                   f"{SEED_GR[r] * 1e7:g}e-7")
                for r in ROADS}
    if convention == "iso8608":
        return {r: Road.iso8608_class(ISO_CLASS[r]) for r in ROADS}
    raise ParameterError(
        f"convention must be one of {', '.join(CONVENTIONS)}; got {convention!r}"
    )


_Q_FORMULA = {"zuo2013": "q = 2 pi Gr V (seed Eq. 6)",
              "iso8608": "q = 2 pi^2 Gd(n0) n0^2 V, n0 = 0.1 cycle/m (ISO 8608)"}


def speed_grid(points: int, top_mph: float = 100.0) -> np.ndarray:
    """``points`` speeds evenly spaced in (0, ``top_mph``] mph, in [m/s] (0 has no response)."""
    if not isinstance(points, (int, np.integer)) or isinstance(points, bool) or points < 2:
        raise ParameterError(f"points (speed grid size) must be an integer >= 2; got {points!r}")
    return np.array([mph(v) for v in np.linspace(0.0, top_mph, int(points) + 1)[1:]])


def perturbed(parameter: str, ratio: float, vehicle: QuarterCar = VEHICLE,
              damper: ViscousDamper = DAMPER) -> tuple[QuarterCar, ViscousDamper]:
    """The car and damper with ``parameter`` (k1, m1, m2, c2, k2) scaled by ``ratio``."""
    if parameter not in _PARAMETERS:
        raise ParameterError(
            f"parameter must be one of {', '.join(_PARAMETERS)}; got {parameter!r}"
        )
    if parameter == "c2":
        return vehicle, dataclasses.replace(damper, c=damper.c * ratio)
    return dataclasses.replace(vehicle, **{parameter: getattr(vehicle, parameter) * ratio}), damper


def _evaluate(vehicle: QuarterCar = VEHICLE, damper: Suspension = DAMPER, *,
              road: Road, speed: float, weighting: str | None = WEIGHTING) -> Performance:
    return evaluate(vehicle, damper, road, speed, weighting=weighting)


# ---------------------------------------------------------------------------------------------
# Sweeps


@dataclass(frozen=True)
class SpeedSweep:
    """Indices per corner against speed on the good and average road of one convention.

    Attributes
    ----------
    convention : str
    speed_m_s : numpy.ndarray
        Speeds [m/s].
    roads : dict
        ``Road.describe()`` of each road ("good", "average").
    q : dict of numpy.ndarray
        Road intensity at each speed [m^2/s].
    values : dict of dict of numpy.ndarray
        ``values[road][index]``: the indices of :data:`regenopt.INDEX_UNITS` that apply, with
        the seed's comfort weighting, plus ``comfort_iso2631_rms_m_s2`` (exact ISO Wk).
    """

    convention: str
    speed_m_s: np.ndarray
    roads: dict[str, Any]
    q: dict[str, np.ndarray]
    values: dict[str, dict[str, np.ndarray]]


def speed_sweep(convention: str, speeds_m_s: Sequence[float], *,
                vehicle: QuarterCar = VEHICLE, damper: ViscousDamper = DAMPER) -> SpeedSweep:
    """Evaluate the car on the study's two roads of ``convention`` at every speed [m/s]."""
    speeds = np.asarray(speeds_m_s, dtype=float)
    roads = study_roads(convention)
    values: dict[str, dict[str, np.ndarray]] = {}
    q: dict[str, np.ndarray] = {}
    for key, road in roads.items():
        rows = [_evaluate(vehicle, damper, road=road, speed=v) for v in speeds]
        iso = [_evaluate(vehicle, damper, road=road, speed=v, weighting="iso2631")
               .comfort_weighted_rms_m_s2 for v in speeds]
        values[key] = {k: np.array([getattr(r, k) for r in rows], dtype=float)
                       for k in INDEX_UNITS if getattr(rows[0], k) is not None}
        values[key][_COMFORT_ISO] = np.array(iso, dtype=float)
        q[key] = np.array([r.road_intensity_q for r in rows])
    return SpeedSweep(convention=convention, speed_m_s=speeds,
                      roads={k: r.describe() for k, r in roads.items()}, q=q, values=values)


@dataclass(frozen=True)
class Sensitivity:
    """Indices normalised to the nominal car against a parameter ratio.

    Attributes
    ----------
    parameter : str
        ``k1``, ``m1``, ``m2``, ``c2`` or ``k2``.
    ratios : numpy.ndarray
        Parameter / nominal [-].
    normalised : dict of numpy.ndarray
        Index / nominal index [-] for comfort (seed weighting), handling, power, stroke.
    nominal : dict of float
        The nominal indices (SI units, per corner) at the evaluation road and speed.
    """

    parameter: str
    ratios: np.ndarray
    normalised: dict[str, np.ndarray]
    nominal: dict[str, float]


def sensitivity(parameter: str, ratios: Sequence[float], *, road: Road | None = None,
                speed: float = SENSITIVITY_SPEED, weighting: str = WEIGHTING) -> Sensitivity:
    """Normalised indices when ``parameter`` is scaled by each of ``ratios``.

    Every index is proportional to √q (power to q), so the normalised values do not depend on
    the road or the speed; ``road`` (default: the seed's average road) and ``speed`` only fix
    the nominal values recorded.
    """
    road = road or study_roads("zuo2013")["average"]
    keys = _SENSITIVITY_INDICES + ("stroke_rms_m",)
    nominal = _evaluate(road=road, speed=speed, weighting=weighting)
    rows = [_evaluate(*perturbed(parameter, float(r)), road=road, speed=speed,
                      weighting=weighting) for r in ratios]
    normalised = {k: np.array([getattr(p, k) for p in rows]) / getattr(nominal, k) for k in keys}
    return Sensitivity(parameter=parameter, ratios=np.asarray(ratios, dtype=float),
                       normalised=normalised, nominal={k: getattr(nominal, k) for k in keys})


def optimal_damping_ratio(index: str, *, weighting: str | None = WEIGHTING,
                          road: Road | None = None, speed: float = SENSITIVITY_SPEED,
                          bounds: tuple[float, float] = (0.05, 10.0)) -> float:
    """Damping c / c2 minimising ``index`` (e.g. ``"handling_rms"``), by bounded Brent search.

    The search runs on log(c / c2) with :func:`scipy.optimize.minimize_scalar` over
    :func:`regenopt.h2.evaluate`; the result is independent of road and speed.

    Raises
    ------
    RegenoptError
        If the minimiser does not converge or the optimum sits on a bound.
    """
    road = road or study_roads("zuo2013")["average"]

    def objective(log_ratio: float) -> float:
        _, damper = perturbed("c2", math.exp(log_ratio))
        return float(getattr(_evaluate(damper=damper, road=road, speed=speed,
                                       weighting=weighting), index))

    lo, hi = math.log(bounds[0]), math.log(bounds[1])
    res = minimize_scalar(objective, bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-9})
    if not res.success or min(res.x - lo, hi - res.x) < 1e-6:
        raise RegenoptError(
            f"minimize_scalar found no interior optimum of {index} in c/c2 = {bounds}: "
            f"status {res.status}, {res.message}"
        )
    return math.exp(float(res.x))


def grid_optimum(index: str, ratios: Sequence[float] = tuple(SEED_DAMPING_GRID), *,
                 weighting: str | None = WEIGHTING, road: Road | None = None,
                 speed: float = SENSITIVITY_SPEED) -> float:
    """The ratio c / c2 of ``ratios`` with the smallest ``index`` (what a figure shows)."""
    road = road or study_roads("zuo2013")["average"]
    vals = [getattr(_evaluate(damper=perturbed("c2", float(r))[1], road=road, speed=speed,
                              weighting=weighting), index) for r in ratios]
    return float(ratios[int(np.argmin(vals))])


def body_mode(vehicle: QuarterCar = VEHICLE, damper: ViscousDamper = DAMPER
              ) -> tuple[float, float]:
    """Natural frequency [Hz] and damping ratio [-] of the body (lower) mode of the model.

    From the eigenvalues of the model builder's A (no weighting, no road state).
    """
    sys_ = build_model(vehicle, damper, study_roads("zuo2013")["average"], SENSITIVITY_SPEED,
                       weighting=None)
    eig = np.linalg.eigvals(np.asarray(sys_.A, dtype=float))
    lam = min((e for e in eig if e.imag > 0), key=abs)
    return float(abs(lam) / (2.0 * math.pi)), float(-lam.real / abs(lam))


# ---------------------------------------------------------------------------------------------
# The seed's printed formulas, the objects under test (never used to produce a result)


def _seed_eq2_as_printed(M: float, k_e: float, R: float, R_e: float) -> float:
    """Seed Eq. 2 as printed: c_eq = M² k_e² / (R + R_e) [N s/m]."""
    return M**2 * k_e**2 / (R + R_e)


def _seed_eq13_power(Gr: float, V: float, k1: float) -> float:
    """Seed Eq. 13 as printed: P_ave = π Gr V k1 [W]."""
    return math.pi * Gr * V * k1


def _seed_appendix_as_printed(m1: float, m2: float, k1: float, k2: float, c2: float,
                              Gr: float, V: float, g: float) -> tuple[float, float]:
    """The seed's Appendix closed forms as printed: (σ body acceleration, σ η_RS)."""
    pgv = math.pi * Gr * V
    mt = m1 + m2
    sigma_a = math.sqrt(pgv * k1 / m2**2 * (c2 + k1 * mt / c2))
    bracket = mt + mt**2 * k2**2 / c2 - 2 * m1 * m2 * k2 / c2**2
    sigma_eta_sq = pgv * m1 * k1 / (mt * g * c2) + pgv / (k1 * m2**2 * g) * bracket
    if sigma_eta_sq < 0:
        raise RegenoptError("the seed's printed tyre-load formula gives a negative mean square "
                            f"({sigma_eta_sq:.3g}) for these inputs")
    return sigma_a, math.sqrt(sigma_eta_sq)


def _seed_transfer_functions(vehicle: QuarterCar, c2: float, omega: np.ndarray
                             ) -> dict[str, np.ndarray]:
    """Seed Eqs. 11, 14, 15 as printed, per unit road velocity, at ω [rad/s]."""
    m1, m2, k1, k2 = vehicle.m1, vehicle.m2, vehicle.k1, vehicle.k2
    w = omega
    den = (k1 - m1 * w**2) * (k2 - m2 * w**2) - m2 * k2 * w**2 + 1j * w * c2 * (
        k1 - m1 * w**2 - m2 * w**2)
    return {
        "suspension_velocity": k1 * m2 * w**2 / den,                        # Eq. 11
        "body_acceleration": (k1 * k2 * 1j * w - k1 * c2 * w**2) / den,     # Eq. 14
        "tyre_deflection": (-k2 * (m1 + m2) * 1j * w + c2 * (m1 + m2) * w**2
                            + m1 * m2 * 1j * w**3) / den,                    # Eq. 15
    }


# ---------------------------------------------------------------------------------------------
# Validation


def _max_rel(a: Any, b: Any) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a / b - 1.0)))


def _super_compact(zuo: Mapping[str, Road]) -> dict[str, Any]:
    t = ROAD_TEST
    v = mph(t["speed_mph"])
    perf = {r: _evaluate(road=zuo[r], speed=v) for r in ROADS}
    scaled = t["power_one_absorber_W"] * t["scaling"]
    p_good = perf["good"].power_mechanical_W
    return {
        "four_wheels_W": 4 * t["power_one_absorber_W"],
        "mass_ratio": t["curb_weight_midsize_kg"] / t["curb_weight_test_kg"],
        "mass_ratio_squared": (t["curb_weight_midsize_kg"] / t["curb_weight_test_kg"]) ** 2,
        "curb_weights_from_lb_kg": (2398 * _LB, 3551 * _LB),
        "vertical_velocity_m_s": t["rms_velocity_absorber_m_s"]
        / math.cos(math.radians(t["absorber_angle_deg"])),
        "scaled_one_absorber_W": scaled,
        "scaled_four_wheels_W": 4 * scaled,
        "theory_one_absorber_W": {r: perf[r].power_mechanical_W for r in ROADS},
        "theory_rms_velocity_m_s": {r: perf[r].suspension_velocity_rms_m_s for r in ROADS},
        # power is linear in Gr (checked by the Eq. 13 row): the Gr that matches the scaled test
        "equivalent_Gr": SEED_GR["good"] * scaled / p_good,
    }


def _misprints(zuo: Mapping[str, Road]) -> dict[str, Any]:
    road, v = zuo["average"], mph(60.0)
    car, c2, g = VEHICLE, DAMPER.c, STANDARD_GRAVITY
    out: dict[str, Any] = {}

    # Eq. 2: c_eq = M^2 k_e k_t / (R + R_e), not M^2 k_e^2/(R + R_e)
    base = dataclasses.replace(TRANSDUCER_PRESETS["ref-ballscrew"], L=0.0, J=0.0, c_p=0.0,
                               R_e=2.0)
    keys = ("stroke_rms_m", "suspension_velocity_rms_m_s", "body_accel_rms_m_s2",
            "handling_rms", "comfort_weighted_rms_m_s2", "power_mechanical_W")
    t_perf = _evaluate(damper=base, road=road, speed=v)
    d_perf = _evaluate(damper=ViscousDamper(c=base.equivalent_damping), road=road, speed=v)
    odd = dataclasses.replace(base, k_t=1.2 * base.k_e, allow_unequal_constants=True)
    k_et = odd.equivalent_damping
    k_ee = _seed_eq2_as_printed(odd.M, odd.k_e, odd.R, odd.R_e)
    o_perf = _evaluate(damper=odd, road=road, speed=v)
    out["eq2"] = {
        "c_eq_N_s_m": base.equivalent_damping,
        "max_rel_diff_transducer_vs_damper": max(
            abs(getattr(t_perf, k) / getattr(d_perf, k) - 1) for k in keys),
        "kt_over_ke": 1.2,
        "rel_diff_velocity_ke_kt": abs(_evaluate(damper=ViscousDamper(c=k_et), road=road, speed=v)
                                       .suspension_velocity_rms_m_s
                                       / o_perf.suspension_velocity_rms_m_s - 1),
        "rel_diff_velocity_ke2": abs(_evaluate(damper=ViscousDamper(c=k_ee), road=road, speed=v)
                                     .suspension_velocity_rms_m_s
                                     / o_perf.suspension_velocity_rms_m_s - 1),
    }

    # Eq. 6 vs Eq. 3: the PSD Gr nu^-2 read as a one-sided displacement PSD gives 2 pi^2 Gr V
    literal = {r: Road.iso8608(SEED_GR[r] / ISO8608_N0**2) for r in ROADS}
    out["eq6"] = {
        "q_literal_over_q_eq6": literal["good"].intensity(v) / zuo["good"].intensity(v),
        "power_four_wheels_60mph_literal_W": {
            r: 4 * _evaluate(road=literal[r], speed=v).power_mechanical_W for r in ROADS},
    }

    # Table 1 vs the Gr used
    nu0 = 1.0 / (2.0 * math.pi)
    table = {"good": 16e-6, "average": 64e-6}  # Table 1 "S0 mean" of classes B and C [m^3]
    gd_equiv = {r: zuo[r].Gd_n0 for r in ROADS}
    iso = study_roads("iso8608")
    out["table1"] = {
        "Gr_from_table": {r: table[r] * nu0**2 for r in ROADS},
        "factor_used_over_table": SEED_GR["good"] / (table["good"] * nu0**2),
        "S0_implied_by_used_Gr": {r: SEED_GR[r] / nu0**2 for r in ROADS},
        "table1_class_of_implied": {r: _table1_class_of(SEED_GR[r] / nu0**2) for r in ROADS},
        "Gd_n0_equivalent_m3": gd_equiv,
        "iso_class_of_equivalent": {r: _iso_class_of(gd_equiv[r]) for r in ROADS},
        "q_iso_over_q_zuo": {r: iso[r].intensity(v) / zuo[r].intensity(v) for r in ROADS},
    }

    # Appendix closed forms: printed vs corrected (analytic.ideal_quarter_car) vs Lyapunov
    perf = _evaluate(road=road, speed=v, weighting=None)
    ideal = ideal_quarter_car(car, c2, road.intensity(v))
    printed_si = _seed_appendix_as_printed(car.m1, car.m2, car.k1, car.k2, c2, SEED_GR["average"],
                                           v, g)
    s = 1e3  # the same inputs in g, mm, s: a dimensionally consistent formula must agree
    printed_gmm = _seed_appendix_as_printed(car.m1 * s, car.m2 * s, car.k1 * s, car.k2 * s,
                                            c2 * s, SEED_GR["average"] * s, v * s, g * s)
    out["appendix"] = {
        "at": "average road (Gr = 64e-7), 60 mph",
        "body_accel_rms_m_s2": {
            "printed": printed_si[0], "printed_in_g_mm_s": printed_gmm[0] / s,
            "corrected_closed_form": ideal["body_accel_rms_m_s2"],
            "lyapunov": perf.body_accel_rms_m_s2,
        },
        "handling_rms": {
            "printed": printed_si[1], "printed_in_g_mm_s": printed_gmm[1],
            "corrected_closed_form": ideal["handling_rms"], "lyapunov": perf.handling_rms,
        },
    }

    # Eqs. 11, 14, 15 (correct): against the model's frequency response
    f = np.geomspace(0.1, 30.0, 60)
    sys_ = build_model(car, DAMPER, road, v, weighting=None)
    printed_tf = _seed_transfer_functions(car, c2, 2 * math.pi * f)
    out["transfer_functions_max_rel_diff"] = {
        k: float(np.max(np.abs(printed_tf[k] / sys_.frequency_response(k, f) - 1)))
        for k in printed_tf
    }

    # Eq. 10 (and the integrals of Eq. 12 and the Appendix): (1/2π) ∫_0^∞ is half the H2 norm
    def gain_sq(w: float) -> float:
        return float(abs(sys_.frequency_response("suspension_velocity", w / (2 * math.pi))[0]) ** 2)

    modes = sorted({float(abs(e)) for e in np.linalg.eigvals(np.asarray(sys_.A, dtype=float))})
    split = 20.0 * modes[-1]
    low = quad(gain_sq, 0.0, split, points=modes, limit=400, epsabs=0.0, epsrel=1e-11)
    high = quad(gain_sq, split, math.inf, limit=400, epsabs=0.0, epsrel=1e-11)
    one_sided = road.intensity(v) / (2 * math.pi) * (low[0] + high[0])
    out["eq10"] = {
        "one_sided_over_lyapunov": one_sided / perf.suspension_velocity_rms_m_s**2,
        "quadrature_error_bound": (low[1] + high[1]) / (low[0] + high[0]),
    }
    return out


#: Table 1 of the seed: class -> S0 range [m^3] at ν0 = 1/2π cycle/m (upper limit of H open).
_SEED_TABLE1 = {c: (2e-6 * 4**i if i else 0.0, 8e-6 * 4**i if i < 7 else math.inf)
                for i, c in enumerate("ABCDEFGH")}


def _table1_class_of(s0: float) -> str:
    """Class of the seed's Table 1 whose S0 range contains ``s0`` [m^3]."""
    return next(c for c, (lo, hi) in _SEED_TABLE1.items() if lo <= s0 < hi)


def _iso_class_of(gd_n0: float) -> str:
    """ISO 8608 class whose limits (half to twice the geometric mean) contain ``gd_n0``."""
    for name, mean in ISO8608_CLASSES.items():
        if mean / 2 <= gd_n0 < mean * 2:
            return name
    return "outside A-H"


def validation() -> dict[str, Any]:
    """Every quantitative statement of the seed, recomputed; and the misprint evidence.

    Returns
    -------
    dict
        ``numbers`` (the computed values, keyed by statement) and ``rows`` / ``misprints``
        (one dict per table row: statement, seed, regenopt, verdict). Independent of the
        figure options, so :func:`validation_markdown` gives the same tables every run
        (computed once per process; each call returns a fresh copy).
    """
    return copy.deepcopy(_validation())


@functools.lru_cache(maxsize=1)
def _validation() -> dict[str, Any]:
    zuo = study_roads("zuo2013")
    n: dict[str, Any] = {}
    v30, v60, v70 = mph(30.0), mph(60.0), mph(70.0)
    n["rms_velocity_30_70mph_m_s"] = {
        r: (_evaluate(road=zuo[r], speed=v30).suspension_velocity_rms_m_s,
            _evaluate(road=zuo[r], speed=v70).suspension_velocity_rms_m_s) for r in ROADS}
    n["power_four_wheels_60mph_W"] = {
        r: 4 * _evaluate(road=zuo[r], speed=v60).power_mechanical_W for r in ROADS}
    speeds = [mph(s) for s in VALIDATION_SPEEDS_MPH]
    n["eq13_max_rel_dev"] = max(
        _max_rel([_evaluate(road=zuo[r], speed=s, weighting=None).power_mechanical_W
                  for s in speeds],
                 [_seed_eq13_power(SEED_GR[r], s, VEHICLE.k1) for s in speeds])
        for r in ROADS)
    sens = {p: sensitivity(p, VALIDATION_RATIOS) for p in _PARAMETERS}
    n["power_insensitivity_max_rel_dev"] = {
        p: float(np.max(np.abs(sens[p].normalised["power_mechanical_W"] - 1.0)))
        for p in ("k2", "c2", "m1", "m2")}
    n["power_k1_linearity_max_rel_dev"] = _max_rel(sens["k1"].normalised["power_mechanical_W"],
                                                   VALIDATION_RATIOS)
    n["optimal_damping_ratio"] = {
        "comfort_zuo_nayfeh": optimal_damping_ratio("comfort_weighted_rms_m_s2"),
        "comfort_iso2631": optimal_damping_ratio("comfort_weighted_rms_m_s2",
                                                 weighting="iso2631"),
        "comfort_unweighted": optimal_damping_ratio("body_accel_rms_m_s2", weighting=None),
        "handling": optimal_damping_ratio("handling_rms", weighting=None),
        "comfort_zuo_nayfeh_on_seed_grid": grid_optimum("comfort_weighted_rms_m_s2"),
        "handling_on_seed_grid": grid_optimum("handling_rms", weighting=None),
    }
    # second method for the handling optimum: the closed form of analytic.ideal_quarter_car
    q60 = zuo["average"].intensity(v60)
    res = minimize_scalar(lambda lr: ideal_quarter_car(VEHICLE, DAMPER.c * math.exp(lr),
                                                       q60)["handling_rms"],
                          bounds=(math.log(0.05), math.log(10.0)), method="bounded",
                          options={"xatol": 1e-9})
    if not res.success:
        raise RegenoptError(f"minimize_scalar on the closed form failed: {res.message}")
    n["optimal_damping_ratio"]["handling_closed_form"] = math.exp(float(res.x))
    # Fig. 11: heavier body -> lower body frequency and damping ratio, same RMS velocity
    heavy = perturbed("m2", FIG11_BODY_MASS_RATIO)[0]
    n["fig11"] = {
        "body_mass_ratio": FIG11_BODY_MASS_RATIO,
        "nominal_mode_Hz_zeta": body_mode(),
        "heavy_mode_Hz_zeta": body_mode(heavy),
        "rms_velocity_rel_change": abs(
            _evaluate(heavy, road=zuo["average"], speed=v60).suspension_velocity_rms_m_s
            / _evaluate(road=zuo["average"], speed=v60).suspension_velocity_rms_m_s - 1),
    }
    idx2 = int(np.argmin(np.abs(VALIDATION_RATIOS - 2.0)))
    n["at_twice_nominal"] = {
        p: {k: float(sens[p].normalised[k][idx2]) for k in ("comfort_weighted_rms_m_s2",
                                                              "handling_rms")}
        for p in ("k1", "m1", "m2")}
    n["super_compact"] = _super_compact(zuo)
    n["misprints"] = _misprints(zuo)
    return {"numbers": n, "rows": _rows(n), "misprints": _misprint_rows(n["misprints"])}


def _tiny(x: float) -> str:
    """A rounding-level difference as text: below 1e-11 it is reported as a bound only, so the
    tables do not depend on the platform's last bits."""
    return "< 1e-11" if abs(x) < 1e-11 else f"{x:.1e}"


def _rows(n: Mapping[str, Any]) -> list[dict[str, str]]:
    rows: list[dict[str, str]] = []

    def row(statement: str, seed: str, ours: str, verdict: str) -> None:
        rows.append({"statement": statement, "seed": seed, "regenopt": ours, "verdict": verdict})

    rv = n["rms_velocity_30_70mph_m_s"]
    for r, claim in (("good", (0.10, 0.15)), ("average", (0.20, 0.30))):
        lo, hi = rv[r]
        ends = (round(lo / 0.05) * 0.05, round(hi / 0.05) * 0.05)
        same = all(math.isclose(a, b) for a, b in zip(ends, claim))
        row(f"RMS suspension velocity, {r} road ({ISO_CLASS[r]}), 30-70 mph (§3.1, Fig. 4)",
            f"{claim[0]:.2f}-{claim[1]:.2f} m/s", f"{lo:.3f}-{hi:.3f} m/s",
            f"{'agrees' if same else 'disagrees'}: at the seed's 0.05 m/s resolution "
            f"{ends[0]:.2f}-{ends[1]:.2f} m/s")
    p4 = n["power_four_wheels_60mph_W"]
    ends = (round(p4["good"], -2), round(p4["average"], -2))
    row("Mean power of four absorbers at 60 mph, B to C (§3.1, Fig. 5, Abstract)",
        "100-400 W", f"{p4['good']:.1f}-{p4['average']:.1f} W",
        f"{'agrees' if ends == (100, 400) else 'disagrees'}: at the seed's 100 W resolution "
        f"{ends[0]:.0f}-{ends[1]:.0f} W")
    row("Mean power per corner P = π Gr V k1 (Eq. 13)", "exact for white road velocity",
        f"max relative deviation (5-100 mph, both roads): {_tiny(n['eq13_max_rel_dev'])}",
        "agrees (exact: Karnopp's k1 q / 2 with q = 2π Gr V)")
    names = {"k2": "spring stiffness k2 (Fig. 13)", "c2": "damping c2 (Fig. 12)",
             "m1": "wheel mass m1 (Fig. 9)", "m2": "body mass m2 (Fig. 10)"}
    for p, dev in n["power_insensitivity_max_rel_dev"].items():
        row(f"Power insensitive to {names[p]}", "no influence",
            f"max |P/P0 - 1| over 0.2-3× nominal: {_tiny(dev)}", "agrees (exact)")
    row("Power linear in tyre stiffness k1 (Fig. 8)", "linear",
        f"max |P/(r P0) - 1| over r = 0.2-3: {_tiny(n['power_k1_linearity_max_rel_dev'])}",
        "agrees (exact)")
    o = n["optimal_damping_ratio"]
    row("Comfort-optimal damping (Fig. 12), seed weighting Eq. 7", "≈ 0.4 c2",
        f"{o['comfort_zuo_nayfeh']:.3f} c2 (Zuo-Nayfeh), {o['comfort_iso2631']:.3f} c2 (exact "
        f"ISO Wk), {o['comfort_unweighted']:.3f} c2 (unweighted); "
        f"{o['comfort_zuo_nayfeh_on_seed_grid']:.1f} c2 on a 0.2-step grid",
        "agrees")
    row("Handling-optimal damping (Fig. 12)", "≈ 1.6 c2",
        f"{o['handling']:.3f} c2 (closed form: {o['handling_closed_form']:.3f} c2); "
        f"{o['handling_on_seed_grid']:.1f} c2 on a 0.2-step grid",
        "agrees at the figure's resolution; the continuous optimum is "
        f"{100 * (o['handling'] / 1.6 - 1):.0f} % higher")
    f11 = n["fig11"]
    (f0, z0), (f1, z1) = f11["nominal_mode_Hz_zeta"], f11["heavy_mode_Hz_zeta"]
    row(f"Heavier body ({f11['body_mass_ratio']:g}× m2): lower first natural frequency and "
        "damping, same area (Fig. 11)", "qualitative",
        f"body mode {f0:.3f} Hz, ζ = {z0:.3f} -> {f1:.3f} Hz, ζ = {z1:.3f}; RMS suspension "
        f"velocity, relative change: {_tiny(f11['rms_velocity_rel_change'])}",
        "agrees" if f1 < f0 and z1 < z0 else "disagrees")
    t = n["at_twice_nominal"]

    def worse(p: str) -> str:
        return ", ".join(f"{k.split('_')[0]} ×{v:.3f}" for k, v in t[p].items())

    ok = (all(v > 1 for v in t["k1"].values()) and all(v > 1 for v in t["m1"].values())
          and all(v < 1 for v in t["m2"].values()))
    row("Stiffer tyre and heavier wheel worsen comfort and handling; heavier body improves "
        "them (Figs. 8-10)", "qualitative",
        f"at 2× nominal: k1: {worse('k1')}; m1: {worse('m1')}; m2: {worse('m2')}",
        "agrees" if ok else "disagrees")
    sc = n["super_compact"]
    th, tv = sc["theory_one_absorber_W"], sc["theory_rms_velocity_m_s"]
    row("Super-compact car, four absorbers at 25 mph (§4.2, Conclusion 1)", "58 W, ≈ 60 W",
        f"14.6 W × 4 = {sc['four_wheels_W']:.1f} W (arithmetic on the measured value)",
        "agrees arithmetically; the measurement itself cannot be checked (no data, no test-car "
        "parameters, unknown campus-road roughness)")
    row("Measured power × 2.2 vs mid-size theory at 25 mph (§4.3, Fig. 18)",
        "trends match well",
        f"14.6 W × 2.2 = {sc['scaled_one_absorber_W']:.1f} W per absorber vs theory "
        f"{th['good']:.1f} W (B) - {th['average']:.1f} W (C); equivalent Gr = "
        f"{sc['equivalent_Gr']:.2e}",
        "consistent: between the B and C curves; the trend over 5-25 mph cannot be checked "
        "(only the 25 mph value is printed)")
    row("Scaling 2.2 = 1.48², curb weights 1088 kg (2398 lb) and 1610.8 kg (3551 lb) (§4.3)",
        "2.2", f"{sc['mass_ratio']:.4f}² = {sc['mass_ratio_squared']:.3f}; lb -> kg: "
               f"{sc['curb_weights_from_lb_kg'][0]:.1f}, "
               f"{sc['curb_weights_from_lb_kg'][1]:.1f} kg",
        "agrees (arithmetic); assumes equal natural frequencies and damping ratios")
    row("Vertical RMS suspension velocity at 25 mph: 0.086/cos 30° (§4.2)", "0.099 m/s",
        f"{sc['vertical_velocity_m_s']:.4f} m/s; mid-size theory {tv['good']:.3f} (B) - "
        f"{tv['average']:.3f} (C) m/s",
        "agrees (arithmetic); within the theory's B-C range, different car")
    return rows


def _misprint_rows(m: Mapping[str, Any]) -> list[dict[str, str]]:
    e2, e6, t1, ap = m["eq2"], m["eq6"], m["table1"], m["appendix"]
    a, h = ap["body_accel_rms_m_s2"], ap["handling_rms"]
    tf = m["transfer_functions_max_rel_diff"]
    return [
        {"item": "Eq. 2, electrical damping",
         "printed": "c_eq = M² k_e² / (R + R_e)",
         "corrected": "c_eq = M² k_e k_t / (R + R_e) (force M k_t i, current M k_e v/(R + R_e))",
         "evidence": f"ref-ballscrew with L = J = c_p = 0, R_e = 2 Ω (c_eq = "
                     f"{e2['c_eq_N_s_m']:.1f} N s/m) vs the viscous damper c_eq, largest relative "
                     f"difference of the indices: "
                     f"{_tiny(e2['max_rel_diff_transducer_vs_damper'])}. The printed form "
                     f"holds only because k_e = k_t in SI units; with k_t = "
                     f"{e2['kt_over_ke']:g} k_e the RMS suspension velocity differs by "
                     f"{100 * e2['rel_diff_velocity_ke2']:.1f} % with k_e², relative "
                     f"difference with k_e k_t: {_tiny(e2['rel_diff_velocity_ke_kt'])}"},
        {"item": "Eq. 6 vs Eqs. 3-4, road intensity",
         "printed": "E[ẋ0 ẋ0] = 2π Gr V δ(τ)",
         "corrected": "2π² Gr V δ(τ) for the one-sided PSD Gr ν⁻² of Eq. 3 (Eq. 4 is "
                      "one-sided per rad/s; Eq. 5 drops the factor π)",
         "evidence": f"q(ISO reading, Gd(n0) n0² = Gr) / q(Eq. 6) = "
                     f"{e6['q_literal_over_q_eq6']:.6f} (π); read literally the PSD would "
                     f"give {e6['power_four_wheels_60mph_literal_W']['good']:.0f}-"
                     f"{e6['power_four_wheels_60mph_literal_W']['average']:.0f} W for four "
                     "wheels at 60 mph. regenopt keeps Eq. 6 as the `zuo2013` convention"},
        {"item": "Table 1 vs the Gr used in §3",
         "printed": "Gr = S0 / ν0⁻² with S0 = 16e-6 (B), 64e-6 (C), ν0 = 1/2π; used "
                    "Gr = 16e-7, 64e-7",
         "corrected": "Table 1 gives Gr = S0 ν0² = "
                      f"{t1['Gr_from_table']['good']:.3g} (B), "
                      f"{t1['Gr_from_table']['average']:.3g} (C)",
         "evidence": f"used / Table 1 = {t1['factor_used_over_table']:.4f} (= 4π²/10); the "
                     f"used Gr imply S0 = {1e6 * t1['S0_implied_by_used_Gr']['good']:.1f}e-6, "
                     f"{1e6 * t1['S0_implied_by_used_Gr']['average']:.1f}e-6 (Table 1 classes "
                     f"{t1['table1_class_of_implied']['good']}, "
                     f"{t1['table1_class_of_implied']['average']}). "
                     "Under Eq. 6 they are ISO 8608 Gd(n0) = "
                     f"{1e6 * t1['Gd_n0_equivalent_m3']['good']:.1f}e-6 (class "
                     f"{t1['iso_class_of_equivalent']['good']}), "
                     f"{1e6 * t1['Gd_n0_equivalent_m3']['average']:.1f}e-6 m³ (class "
                     f"{t1['iso_class_of_equivalent']['average']}): the class geometric means "
                     f"give q {t1['q_iso_over_q_zuo']['good']:.4f}× larger"},
        {"item": "Appendix, RMS body acceleration",
         "printed": "σ² = π Gr V k1 / m2² · [c2 + k1 (m1 + m2) / c2]",
         "corrected": "σ² = π Gr V / m2² · [k1 c2 + k2² (m1 + m2) / c2]",
         "evidence": f"{ap['at']}: printed {a['printed']:.4f} m/s² (same in g-mm-s: "
                     f"{a['printed_in_g_mm_s']:.4f}, dimensionally consistent but wrong); "
                     f"corrected {a['corrected_closed_form']:.6f}, Lyapunov "
                     f"{a['lyapunov']:.6f} m/s²"},
        {"item": "Appendix, RMS dynamic/static tyre load",
         "printed": "σ² = π Gr V m1 k1 / ((m1 + m2) g c2) + π Gr V / (k1 m2² g) · "
                    "[(m1 + m2) + (m1 + m2)² k2² / c2 - 2 m1 m2 k2 / c2²]",
         "corrected": "σ² = π Gr V / (c2 g² (m1 + m2)² m2²) · [c2² k1 (m1 + m2)² + k1² m1 m2² "
                      "- 2 k1 k2 m1 m2 (m1 + m2) + k2² (m1 + m2)³]",
         "evidence": f"{ap['at']}: printed {h['printed']:.4f} in SI but "
                     f"{h['printed_in_g_mm_s']:.4f} in g-mm-s: a dimensionless index that "
                     "depends on the units (its first term has the unit m; the bracket adds kg "
                     "to kg³/s³); corrected "
                     f"{h['corrected_closed_form']:.6f}, Lyapunov {h['lyapunov']:.6f}"},
        {"item": "Eq. 10 and the integrals of Eq. 12 and the Appendix",
         "printed": "σ² = (1/2π) ∫_0^∞ trace(H* H) dω",
         "corrected": "σ² = (1/2π) ∫_-∞^∞ trace(H* H) dω = (1/π) ∫_0^∞ trace(H* H) dω "
                      "(Eqs. 12-13 and the Appendix results are right: they use the corrected "
                      "integral)",
         "evidence": "the printed integral for the suspension velocity, by quadrature of "
                     "LinearSystem.frequency_response (average road, 60 mph), is "
                     f"{m['eq10']['one_sided_over_lyapunov']:.6f} × the Lyapunov mean square "
                     "(= Eq. 12's right-hand side)"},
        {"item": "Eqs. 11, 14, 15, transfer functions (correct)",
         "printed": "as printed", "corrected": "no change",
         "evidence": "max relative difference from LinearSystem.frequency_response over "
                     f"0.1-30 Hz: Eq. 11 {_tiny(tf['suspension_velocity'])}, "
                     f"Eq. 14 {_tiny(tf['body_acceleration'])}, "
                     f"Eq. 15 {_tiny(tf['tyre_deflection'])}"},
        {"item": "Cross-references and terms",
         "printed": "'From Eqs. (8) and (10)' (§3.1); 'Figures 10 and 11 indicate ... mass' "
                    "(§3.3); 'RMS power ... 14.6 W' (§4.2, Fig. 17)",
         "corrected": "Eqs. (9) and (12); Figures 9 and 10; mean power (Eq. 16)",
         "evidence": "text: Eq. 13 combines Eq. 9 and Eq. 12; Fig. 11 is the frequency "
                     "response; Eq. 16 is a time average of c2 (ẋ2 - ẋ1)²"},
    ]


def _table(rows: Sequence[Mapping[str, str]], columns: Sequence[tuple[str, str]]) -> str:
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    lines = ["| " + " | ".join(title for _, title in columns) + " |",
             "|" + "|".join("---" for _ in columns) + "|"]
    lines += ["| " + " | ".join(cell(r[k]) for k, _ in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def validation_markdown(v: Mapping[str, Any]) -> str:
    """The two tables of ``docs/validation.md`` (statements; misprints) as Markdown."""
    return (
        "### Statements of the seed\n\n"
        + _table(v["rows"], [("statement", "statement (where)"), ("seed", "seed"),
                             ("regenopt", "regenopt"), ("verdict", "verdict")])
        + "\n### Misprints and convention\n\n"
        + _table(v["misprints"], [("item", "item"), ("printed", "as printed"),
                                  ("corrected", "corrected"), ("evidence", "evidence")])
    )


# ---------------------------------------------------------------------------------------------
# Figures

_SWEEP_FIGURES = {
    # stem: (index, y label in the seed's words, four wheels?, title); units from the registry
    "fig03_suspension_displacement": ("stroke_rms_m", "RMS suspension displacement "
                                      r"$x_2-x_1$", False,
                                      "Fig. 3: suspension displacement (per corner)"),
    "fig04_suspension_velocity": ("suspension_velocity_rms_m_s", "RMS suspension velocity "
                                  r"$\dot x_2-\dot x_1$", False,
                                  "Fig. 4: suspension velocity (per corner)"),
    "fig05_power_four_wheels": ("power_mechanical_W", "mean power, four shock absorbers",
                                True, "Fig. 5: power potential (four wheels)"),
    "fig06_ride_comfort": ("comfort_weighted_rms_m_s2", "weighted RMS body acceleration",
                           False, "Fig. 6: ride comfort (per corner)"),
    "fig07_road_handling": ("handling_rms", "RMS dynamic / static tyre load", False,
                            "Fig. 7: road handling (per corner)"),
}


def _axis_unit(index: str) -> str:
    """The registry's unit of ``index`` as printed on an axis (m/s^2 -> m/s²; strokes in mm)."""
    unit = unit_of(index)
    return "mm" if unit == "m" else unit.replace("^2", "²")


def _axis_factor(index: str) -> float:
    """Factor from the index's SI value to :func:`_axis_unit` (1e3 for a stroke in mm)."""
    return 1e3 if unit_of(index) == "m" else 1.0
_CONVENTION_COLOR = {"zuo2013": "k", "iso8608": "tab:blue"}
_CLAIM = "tab:orange"


def _road_label(sweep: SpeedSweep, road: str) -> str:
    if sweep.convention == "zuo2013":
        return f"{road} road ({ISO_CLASS[road]}), Gr = {SEED_GR[road] * 1e7:g}e-7"
    return f"{road} road, ISO 8608 class {ISO_CLASS[road]} (Gd(n0) = " \
           f"{ISO8608_CLASSES[ISO_CLASS[road]] * 1e6:g}e-6 m³)"


def _note(convention: str) -> str:
    return f"convention {convention}: {_Q_FORMULA[convention]}"


def _sweep_series(sweep: SpeedSweep, index: str, factor: float, *, color: str = "k",
                  suffix: str = "") -> list[rp.Series]:
    return [rp.Series(sweep.values[r][index] * factor, _road_label(sweep, r) + suffix,
                      linestyle=r, color=color) for r in ROADS]


def _speed_figure(stem: str, sweep: SpeedSweep, v: Mapping[str, Any]) -> Any:
    index, name, four, title = _SWEEP_FIGURES[stem]
    unit = _axis_unit(index)
    factor = (4.0 if four else 1.0) * _axis_factor(index)
    series = _sweep_series(sweep, index, factor)
    if stem == "fig06_ride_comfort":
        series = [dataclasses.replace(s, label=s.label + ", Zuo-Nayfeh fit (Eq. 7)")
                  for s in series]
        series += [rp.Series(sweep.values[r][_COMFORT_ISO], f"{r} road, exact ISO 2631-1 Wk",
                             linestyle=r, color="0.55", linewidth=1.1) for r in ROADS]
    fig, ax = rp.speed_sweep_figure(sweep.speed_m_s, series, quantity=(name, unit), title=title,
                                    note=_note(sweep.convention))
    if stem == "fig04_suspension_velocity" and sweep.convention == "zuo2013":
        rp.shade_claim(ax, (30, 70), (0.10, 0.15), "seed §3.1: 0.1-0.15 m/s (B), 30-70 mph",
                       color=_CLAIM)
        rp.shade_claim(ax, (30, 70), (0.20, 0.30), "seed §3.1: 0.2-0.3 m/s (C), 30-70 mph",
                       color="tab:purple")
        ax.legend(loc="upper left", fontsize=8)
    if stem == "fig05_power_four_wheels" and sweep.convention == "zuo2013":
        ax.plot([60, 60], [100, 400], linestyle="none", marker="D", color=_CLAIM,
                label="seed §3.1: 100 W (B), 400 W (C) at 60 mph")
        ax.legend(loc="upper left", fontsize=8)
    return fig


def _conventions_figure(stem: str, sweeps: Mapping[str, SpeedSweep], v: Mapping[str, Any]
                        ) -> Any:
    base = stem.removesuffix("_conventions")
    if base == "fig18_power_one_absorber":
        index, name, factor = "power_mechanical_W", "mean power, one shock absorber", 1.0
        unit = _axis_unit(index)
        title = "Fig. 18 theory: seed convention (black) vs ISO 8608 (blue)"
    else:
        index, name, four, title = _SWEEP_FIGURES[base]
        unit = _axis_unit(index)
        factor = (4.0 if four else 1.0) * _axis_factor(index)
        title = title.split(":")[0] + (", Eq. 7 weighting" if index.startswith("comfort")
                                       else "") + ": seed convention (black) vs ISO 8608 (blue)"
    series: list[rp.Series] = []
    for conv in CONVENTIONS:
        series += _sweep_series(sweeps[conv], index, factor, color=_CONVENTION_COLOR[conv],
                                suffix=f" [{conv}]")
    zuo, iso = sweeps["zuo2013"], sweeps["iso8608"]
    ratio_q = float(np.mean(iso.q["average"] / zuo.q["average"]))
    ratio_y = float(np.mean(iso.values["average"][index] / zuo.values["average"][index]))
    title += (f"\nsame class: q_iso / q_zuo = {ratio_q:.4f} (B and C); "
              f"this index ×{ratio_y:.4f}")
    fig, ax = rp.speed_sweep_figure(zuo.speed_m_s, series, quantity=(name, unit), title=title,
                                    xlim=(0.0, to_mph(float(zuo.speed_m_s[-1]))),
                                    legend_loc="outside")
    return fig


def _sensitivity_figure(parameter: str, sens: Sensitivity, v: Mapping[str, Any]) -> Any:
    what, stem = _PARAMETERS[parameter]
    series = [rp.Series(sens.normalised[k], label_of(k), linestyle=_INDEX_STYLES[k][0],
                        color=_INDEX_STYLES[k][1]) for k in _SENSITIVITY_INDICES]
    number = stem[3:5].lstrip("0")
    fig, ax = rp.sensitivity_figure(
        sens.ratios, series, parameter=what,
        title=f"Fig. {number}: effect of {what} (normalised to the nominal car)",
        note="normalised indices do not depend on road or speed (all scale with √q)")
    if parameter == "c2":
        o = v["numbers"]["optimal_damping_ratio"]
        for key, idx, seed_value in (("comfort_zuo_nayfeh", "comfort_weighted_rms_m_s2", 0.4),
                                     ("handling", "handling_rms", 1.6)):
            r = o[key]
            y = float(np.interp(r, sens.ratios, sens.normalised[idx]))
            ax.plot([r], [y], marker="o", color=_INDEX_STYLES[idx][1], linestyle="none")
            ax.annotate(f"min at {r:.2f} c2\n(seed: {seed_value} c2)", (r, y),
                        xytext=(0, -30), textcoords="offset points", ha="center", fontsize=8,
                        arrowprops={"arrowstyle": "-", "color": "0.5"})
    ax.set_xlim(*RATIO_RANGE)
    return fig


def _frequency_figure(data: Mapping[str, Any]) -> Any:
    fr = data["frequency_response"]
    series = [rp.Series(fr["nominal"], f"nominal, m2 = {VEHICLE.m2:g} kg "
                                       f"(RMS {fr['rms']['nominal']:.4f} m/s)"),
              rp.Series(fr["heavy"], f"perturbed, m2 = {VEHICLE.m2 * FIG11_BODY_MASS_RATIO:g} "
                                     f"kg = {FIG11_BODY_MASS_RATIO:g}× nominal "
                                     f"(RMS {fr['rms']['heavy']:.4f} m/s)",
                        linestyle="--", color="tab:red")]
    return rp.frequency_response_figure(
        fr["frequency_hz"], series,
        quantity=(r"$|(\dot x_2-\dot x_1)/\dot x_0|$", "-"),
        title="Fig. 11: ground velocity to suspension velocity",
        note="RMS: average road (Gr = 64e-7) at 60 mph, zuo2013")[0]


def _fig18(sweep: SpeedSweep, v: Mapping[str, Any]) -> Any:
    series = [rp.Series(sweep.values[r]["power_mechanical_W"], _road_label(sweep, r) + " (theory)",
                        linestyle=r) for r in ROADS]
    fig, ax = rp.speed_sweep_figure(
        sweep.speed_m_s, series, quantity=("mean power, one shock absorber", "W"),
        title="Fig. 18: theory for the mid-size car vs the road test",
        note=_note(sweep.convention), xlim=(0.0, 25.6))
    sc = v["numbers"]["super_compact"]
    ax.plot([25], [ROAD_TEST["power_one_absorber_W"]], marker="o", mfc="none", color=_CLAIM,
            linestyle="none", label="seed road test, 14.6 W at 25 mph (§4.2)")
    ax.plot([25], [sc["scaled_one_absorber_W"]], marker="o", color=_CLAIM, linestyle="none",
            label=f"road test × 2.2 = {sc['scaled_one_absorber_W']:.1f} W (§4.3)")
    ax.legend(loc="upper left", fontsize=8)
    return fig


def _figure_builders(data: Mapping[str, Any], convention: str
                     ) -> list[tuple[str, Callable[[], Any]]]:
    sweeps, sweeps18, v = data["sweeps"], data["sweeps18"], data["validation"]
    main_sweep = sweeps[convention]
    builders: list[tuple[str, Callable[[], Any]]] = []
    for stem in FIGURES:
        if stem in _SWEEP_FIGURES:
            builders.append((stem, lambda s=stem: _speed_figure(s, main_sweep, v)))
        elif stem == "fig11_frequency_response":
            builders.append((stem, lambda: _frequency_figure(data)))
        elif stem == "fig18_power_one_absorber":
            builders.append((stem, lambda: _fig18(sweeps18[convention], v)))
        elif stem == "fig18_power_one_absorber_conventions":
            builders.append((stem, lambda s=stem: _conventions_figure(s, sweeps18, v)))
        elif stem.endswith("_conventions"):
            builders.append((stem, lambda s=stem: _conventions_figure(s, sweeps, v)))
        else:
            param = next(p for p, (_, st) in _PARAMETERS.items() if st == stem)
            builders.append((stem, lambda p=param: _sensitivity_figure(
                p, data["sensitivities"][p], v)))
    return builders


# ---------------------------------------------------------------------------------------------
# The study


@dataclass(frozen=True)
class StudyResult:
    """What :func:`run_study` wrote."""

    out: Path
    figures: tuple[Path, ...]
    summary: Path
    validation: Path
    data: tuple[Path, ...]
    headline: dict[str, Any] = field(default_factory=dict)


def _headline(sweep_convention: str) -> dict[str, Any]:
    roads = study_roads(sweep_convention)
    out: dict[str, Any] = {"q_formula": _Q_FORMULA[sweep_convention],
                           "roads": {r: roads[r].describe() for r in ROADS}}
    for r in ROADS:
        road = roads[r]
        at: dict[str, Any] = {"q_over_speed_m": road.intensity(1.0)}
        for s in (25.0, 30.0, 60.0, 70.0):
            perf = _evaluate(road=road, speed=mph(s))
            iso = _evaluate(road=road, speed=mph(s), weighting="iso2631")
            at[f"{s:g}_mph"] = {
                "q_m2_s": perf.road_intensity_q,
                "suspension_velocity_rms_m_s": perf.suspension_velocity_rms_m_s,
                "stroke_rms_m": perf.stroke_rms_m,
                "power_one_corner_W": perf.power_mechanical_W,
                "power_four_wheels_W": 4 * perf.power_mechanical_W,
                "comfort_zuo_nayfeh_rms_m_s2": perf.comfort_weighted_rms_m_s2,
                "comfort_iso2631_rms_m_s2": iso.comfort_weighted_rms_m_s2,
                "handling_rms": perf.handling_rms,
            }
        out[r] = at
    return out


def _progress_to_stderr(message: str) -> None:
    print(f"reproduce zuo2013: {message}", file=sys.stderr, flush=True)


def _sweep_csv(path: Path, sweep: SpeedSweep) -> Path:
    keys = [k for k in sweep.values["good"]]
    header = ["speed_m_s", "speed_mph"] + [f"{r}_{k}" for r in ROADS for k in ["q_m2_s"] + keys]
    rows = []
    for i, s in enumerate(sweep.speed_m_s):
        row: list[Any] = [float(s), to_mph(float(s))]
        for r in ROADS:
            row += [float(sweep.q[r][i])] + [float(sweep.values[r][k][i]) for k in keys]
        rows.append(row)
    comments = [f"zuo2013 study speed sweep, per corner, SI units; convention "
                f"{sweep.convention}: {_Q_FORMULA[sweep.convention]}",
                "roads: " + "; ".join(f"{r} = {sweep.roads[r]['label']}" for r in ROADS),
                f"vehicle {VEHICLE.name}, damper c2 = {DAMPER.c:g} N s/m; comfort: "
                f"Zuo-Nayfeh fit, {_COMFORT_ISO}: exact ISO 2631-1 Wk"]
    return rio.write_csv(path, header, rows, comments,
                         provenance=rio.provenance(command="regenopt reproduce zuo2013",
                                                   convention=sweep.convention))


def _sensitivity_csv(path: Path, sens: Mapping[str, Sensitivity]) -> Path:
    keys = list(next(iter(sens.values())).normalised)
    header = ["parameter", "ratio"] + [f"{k}_normalised" for k in keys]
    rows = [[p, float(r)] + [float(s.normalised[k][i]) for k in keys]
            for p, s in sens.items() for i, r in enumerate(s.ratios)]
    return rio.write_csv(path, header, rows, [
        "zuo2013 study sensitivities: index / nominal index; independent of road and speed",
        f"evaluated on the seed's average road (Gr = 64e-7, zuo2013) at "
        f"{to_mph(SENSITIVITY_SPEED):g} mph"],
        provenance=rio.provenance(command="regenopt reproduce zuo2013", convention="zuo2013",
                                  speed_m_s=SENSITIVITY_SPEED))


def run_study(out: str | Path, *, fmt: str = "png", convention: str = "zuo2013",
              points: int = 100,
              progress: Callable[[str], None] | None = _progress_to_stderr) -> StudyResult:
    """Run the whole study and write its files into ``out``.

    Parameters
    ----------
    out : path
        Output folder (created).
    fmt : {"png", "svg", "pdf"}
        Figure format.
    convention : {"zuo2013", "iso8608"}
        Road convention of Figures 3-13 and 18; the ``*_conventions`` figures always show both.
    points : int
        Speed points in 0-100 mph (and 0-25 mph for Fig. 18) and ratio points of the
        sensitivity figures, >= 2.
    progress : callable, optional
        Called with a one-line message per step (default: stderr); None for silence.

    Returns
    -------
    StudyResult

    Raises
    ------
    ParameterError
        For a bad format, convention, grid size or output folder.
    """
    say = progress or (lambda message: None)
    if fmt not in ("png", "svg", "pdf"):
        raise ParameterError(f"format must be png, svg or pdf; got {fmt!r}")
    study_roads(convention)  # validates the name
    speeds = speed_grid(points)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out must be a folder; {str(out)!r} is a file")

    say(f"speed sweeps 0-100 mph, {points} points, conventions zuo2013 and iso8608")
    sweeps = {c: speed_sweep(c, speeds) for c in CONVENTIONS}
    sweeps18 = {c: speed_sweep(c, speed_grid(points, 25.0)) for c in CONVENTIONS}
    say(f"sensitivities to k1, m1, m2, c2, k2 ({points} ratios in {RATIO_RANGE[0]:g}-"
        f"{RATIO_RANGE[1]:g})")
    ratios = np.linspace(*RATIO_RANGE, points)
    sens = {p: sensitivity(p, ratios) for p in _PARAMETERS}
    say("validation: seed statements, optimal damping, misprint evidence")
    v = validation()
    f = np.geomspace(0.1, 30.0, 400)
    road, speed = study_roads("zuo2013")["average"], SENSITIVITY_SPEED
    heavy = perturbed("m2", FIG11_BODY_MASS_RATIO)[0]
    data = {
        "sweeps": sweeps, "sweeps18": sweeps18, "sensitivities": sens, "validation": v,
        "frequency_response": {
            "frequency_hz": f,
            "nominal": build_model(VEHICLE, DAMPER, road, speed, weighting=None)
            .frequency_response("suspension_velocity", f),
            "heavy": build_model(heavy, DAMPER, road, speed, weighting=None)
            .frequency_response("suspension_velocity", f),
            "rms": {"nominal": _evaluate(road=road, speed=speed).suspension_velocity_rms_m_s,
                    "heavy": _evaluate(heavy, road=road, speed=speed)
                    .suspension_velocity_rms_m_s},
        },
    }

    builders = _figure_builders(data, convention)
    figures = []
    for k, (stem, build) in enumerate(builders, 1):
        path = rio.save_figure(build(), out / f"{stem}.{fmt}")
        figures.append(path)
        say(f"[{k}/{len(builders)}] {path.name}")

    data_files = tuple(
        [_sweep_csv(out / f"speed_sweep_{c}.csv", sweeps[c]) for c in CONVENTIONS]
        + [_sensitivity_csv(out / "sensitivity.csv", sens)])
    validation_path = rio.write_text(
        out / "validation.md",
        "<!-- generated by: regenopt reproduce zuo2013 (regenopt.studies.zuo2013) -->\n\n"
        + validation_markdown(v))
    headline = {c: _headline(c) for c in CONVENTIONS}
    factor = {r: study_roads("iso8608")[r].intensity(1.0) / study_roads("zuo2013")[r]
              .intensity(1.0) for r in ROADS}
    summary = {
        "study": "zuo2013",
        "seed": SEED,
        "figures_convention": convention,
        "per": "corner unless a key says four_wheels",
        "headline": headline,
        "convention_factor_q_iso_over_q_zuo": factor,
        "validation": v["numbers"],
        "validation_rows": v["rows"],
        "misprints": v["misprints"],
        "figures": [p.name for p in figures],
        "data_files": [p.name for p in data_files],
        "provenance": rio.provenance(
            convention=convention,
            q_formula=_Q_FORMULA,
            roads={c: {r: rd.describe() for r, rd in study_roads(c).items()}
                   for c in CONVENTIONS},
            vehicle=dataclasses.asdict(VEHICLE),
            damper=dataclasses.asdict(DAMPER),
            comfort_weighting={"figures": "zuo-nayfeh (seed Eq. 7)",
                               "also": "iso2631 (exact Wk) in Fig. 6 and the headline"},
            speed_grid_mph=[to_mph(s) for s in speeds],
            sensitivity={"ratios": ratios, "road": road.describe(),
                         "speed_m_s": SENSITIVITY_SPEED},
            points=points,
            format=fmt,
            seeds="none (no random numbers)",
        ),
    }
    summary_path = rio.write_json(out / "summary.json", summary)
    say(f"wrote {len(figures)} figures, summary.json, validation.md and "
        f"{len(data_files)} CSV files to {out}")
    return StudyResult(out=out, figures=tuple(figures), summary=summary_path,
                       validation=validation_path, data=data_files,
                       headline=headline[convention])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the study's options (shared by ``regenopt reproduce zuo2013`` and ``main``)."""
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument("--format", choices=("png", "svg", "pdf"), default="png",
                        help="figure format (default png)")
    parser.add_argument("--convention", choices=CONVENTIONS, default="zuo2013",
                        help="road convention of Figures 3-13 and 18 (default zuo2013, the "
                             "seed's); the *_conventions figures show both")
    parser.add_argument("--points", type=integer(2), default=100, metavar="N",
                        help="speed and ratio grid points (default 100)")
    parser.add_argument("--print-validation", action="store_true",
                        help="also print the validation tables (Markdown) on stdout")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress on stderr (warnings and errors are still printed)")


def run_from_args(args: argparse.Namespace) -> int:
    """Run the study with parsed arguments; print where it wrote."""
    result = run_study(args.out, fmt=args.format, convention=args.convention,
                       points=args.points,
                       progress=None if getattr(args, "quiet", False) else _progress_to_stderr)
    if args.print_validation:
        print(result.validation.read_text(encoding="utf-8"))
    print(f"wrote {len(result.figures)} figures, {result.summary.name}, "
          f"{result.validation.name} and {len(result.data)} CSV files to "
          f"{getattr(args, 'out_given', result.out)}")  # (regenopt reproduce: its --out)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m studies.zuo2013 --out DIR [...]``: the same as ``regenopt reproduce zuo2013``.

    Parses the study's own options (:func:`add_arguments`) and runs :func:`run_from_args`;
    the library never calls the CLI.

    Returns the exit status (2 with a one-line message for bad input).
    """
    parser = OneLineParser(prog="python -m studies.zuo2013",
                           description=(__doc__ or "zuo2013").split("\n")[0])
    add_arguments(parser)
    args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        return run_from_args(args)
    except RegenoptError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a path that cannot be read or written (--out)
        where = f": {exc.filename!r}" if exc.filename else ""
        print(f"{parser.prog}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
