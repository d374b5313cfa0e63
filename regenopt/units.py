"""Unit conversions. This module is the only owner of the conversion factors.

All of regenopt works in SI units; these helpers convert user-facing speeds.

Examples
--------
>>> from regenopt.units import mph, kmh, to_mph
>>> round(mph(60.0), 4)
26.8224
>>> round(kmh(36.0), 6)
10.0
>>> round(to_mph(26.8224), 6)
60.0
"""

from __future__ import annotations

__all__ = ["MPH", "KMH", "STANDARD_GRAVITY", "mph", "kmh", "to_mph", "to_kmh"]

#: One mile per hour [m/s] (exact: 1609.344 m / 3600 s).
MPH = 0.44704
#: One kilometre per hour [m/s].
KMH = 1.0 / 3.6
#: Standard acceleration of gravity [m/s^2] (CGPM 1901).
STANDARD_GRAVITY = 9.80665


def mph(speed_mph: float) -> float:
    """Convert a speed from miles per hour to metres per second [m/s]."""
    return float(speed_mph) * MPH


def kmh(speed_kmh: float) -> float:
    """Convert a speed from kilometres per hour to metres per second [m/s]."""
    return float(speed_kmh) * KMH


def to_mph(speed_m_s: float) -> float:
    """Convert a speed from metres per second to miles per hour [mph]."""
    return float(speed_m_s) / MPH


def to_kmh(speed_m_s: float) -> float:
    """Convert a speed from metres per second to kilometres per hour [km/h]."""
    return float(speed_m_s) / KMH
