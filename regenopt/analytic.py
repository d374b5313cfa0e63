"""Closed forms for the ideal quarter car (checks and fast paths).

Ideal: passive viscous damper c, no tyre damping, no road cutoff, white road velocity of
intensity q [m^2/s] (:meth:`regenopt.road.Road.intensity`). Derived from the 4-state Lyapunov
equation in closed form (see ``docs/theory.md``; the seed's Appendix is misprinted):

    E[(v2 - v1)²] = k1 q / (2 c)
    P            = c E[(v2 - v1)²] = k1 q / 2                        (Karnopp)
    E[z2²]       = q (m1 + m2) / (2 c)
    E[a2²]       = q / (2 m2²) · [k1 c + k2² (m1 + m2) / c]
    E[z1²]       = q / (2 c k1² m2²) · [c² k1 (m1 + m2)² + k1² m1 m2²
                                        - 2 k1 k2 m1 m2 (m1 + m2) + k2² (m1 + m2)³]

Under the seed's convention q = 2π Gr V, so P = π Gr V k1 (its Eq. 13) and
E[a2²] = π Gr V / m2² · [k1 c + k2² (m1 + m2)/c] (its Appendix has k1 where k2²/k1 belongs).

Examples
--------
>>> from regenopt.params import QuarterCar
>>> car = QuarterCar(m1=40.0, m2=362.7, k1=182087.0, k2=20053.0)
>>> ideal = ideal_quarter_car(car, c=1388.0, q=0.00107859)
>>> round(ideal["power_mechanical_W"], 2)
98.2
"""

from __future__ import annotations

import math

from .params import QuarterCar, check_number
from .units import STANDARD_GRAVITY

__all__ = ["ideal_quarter_car", "optimal_load_resistance", "electrical_power_fraction"]


def ideal_quarter_car(vehicle: QuarterCar, c: float, q: float) -> dict[str, float]:
    """Closed-form indices of the ideal quarter car with damping ``c`` [N s/m].

    Parameters
    ----------
    vehicle : QuarterCar
        ``c1`` must be 0.
    c : float
        Damping coefficient [N s/m], > 0.
    q : float
        Road-velocity intensity [m^2/s], > 0.

    Returns
    -------
    dict
        ``power_mechanical_W``, ``suspension_velocity_rms_m_s``, ``stroke_rms_m``,
        ``body_accel_rms_m_s2``, ``handling_rms`` (keys as in :data:`regenopt.INDEX_UNITS`).
    """
    if vehicle.c1 != 0:
        raise ValueError("closed forms hold for c1 = 0 (no tyre damping) only")
    c = check_number("c", c, unit="N s/m", description="damping coefficient", positive=True)
    q = check_number("q", q, unit="m^2/s", description="road intensity", positive=True)
    m1, m2, k1, k2 = vehicle.m1, vehicle.m2, vehicle.k1, vehicle.k2
    mt = m1 + m2
    ms_v = k1 * q / (2.0 * c)
    ms_z2 = q * mt / (2.0 * c)
    ms_a2 = q / (2.0 * m2**2) * (k1 * c + k2**2 * mt / c)
    ms_z1 = q / (2.0 * c * k1**2 * m2**2) * (
        c**2 * k1 * mt**2 + k1**2 * m1 * m2**2 - 2.0 * k1 * k2 * m1 * m2 * mt + k2**2 * mt**3
    )
    return {
        "power_mechanical_W": c * ms_v,
        "suspension_velocity_rms_m_s": math.sqrt(ms_v),
        "stroke_rms_m": math.sqrt(ms_z2),
        "body_accel_rms_m_s2": math.sqrt(ms_a2),
        "handling_rms": k1 * math.sqrt(ms_z1) / (mt * STANDARD_GRAVITY),
    }


def electrical_power_fraction(*, M: float, k_e: float, k_t: float, R: float, R_e: float,
                              c_p: float) -> float:
    """Share of the mean road power that reaches the load, L = J = c_0 = 0 [-].

    P_e / (k1 q / 2) = [c_eq / (c_eq + c_p)] · [R_e / (R + R_e)], c_eq = M² k_e k_t/(R + R_e).
    """
    c_eq = M**2 * k_e * k_t / (R + R_e)
    return c_eq / (c_eq + c_p) * R_e / (R + R_e)


def optimal_load_resistance(*, M: float, k_t: float, R: float, c_p: float) -> float:
    """Load resistance maximising electrical power for L = J = c_0 = 0 [Ohm].

    R_e* = √(R² + R (M k_t)² / c_p), from d/dR_e of :func:`electrical_power_fraction`
    (with k_e = k_t). Infinite when c_p = 0.
    """
    if c_p == 0:
        return math.inf
    return math.sqrt(R**2 + R * (M * k_t) ** 2 / c_p)
