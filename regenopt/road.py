"""Road roughness and its conventions. This module is the only owner of the road intensity q.

A road profile x0 traversed at speed V gives a road velocity ẋ0 that is white noise (for a
displacement PSD falling as n^-2) with

    E[ẋ0(t) ẋ0(t+τ)] = q δ(τ)   [q in m^2/s].

Two conventions give q:

``iso8608`` (default)
    ISO 8608 one-sided displacement PSD Gd(n) = Gd(n0) (n/n0)^-2 [m^3], n0 = 0.1 cycle/m.
    The one-sided velocity PSD in time is 4π² Gd(n0) n0² V per Hz, so the two-sided intensity
    is **q = 2π² Gd(n0) n0² V**.
``zuo2013``
    The seed paper's own convention (Zuo & Zhang 2013, Eq. 6): **q = 2π Gr V** with the
    roughness coefficient Gr given directly (16e-7 for its "B", 64e-7 for its "C" road).
    Read literally, the paper's PSD Gr ν^-2 would imply 2π² Gr V: its Eq. 6 is π times smaller.
    Use this convention only to reproduce the paper.

Examples
--------
>>> from regenopt.road import Road
>>> road = Road.iso8608_class("C")
>>> road.Gd_n0
0.000256
>>> round(road.intensity(20.0), 9)          # 2 pi^2 * 256e-6 * 0.01 * 20
0.001010647
>>> round(Road.zuo2013(64e-7).intensity(20.0), 9)   # 2 pi * 64e-7 * 20
0.000804248
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from .errors import ParameterError
from .params import check_number

__all__ = ["Road", "ISO8608_CLASSES", "ISO8608_N0", "CONVENTIONS", "INTENSITY_MIN",
           "check_intensity"]

#: Smallest road intensity q accepted [m^2/s]: far below any road (class A at 1 m/s gives
#: 3.2e-6 m^2/s), and far enough above the smallest normal double (2.2e-308) that every mean
#: square (q times a unit-intensity mean square of 1e-100 or more) is a normal double. A
#: smaller q (e.g. a speed of 5e-324 m/s, which underflows q to 0) is refused: its indices
#: would underflow to zero and the efficiency P_e/P_mech would be 0/0. There is no upper limit
#: other than double precision itself: results that overflow are refused where they overflow.
INTENSITY_MIN = 1e-200

#: Reference spatial frequency of ISO 8608 [cycle/m].
ISO8608_N0 = 0.1

#: ISO 8608 classes: geometric mean of Gd(n0) [m^3]; class limits are half and twice this.
ISO8608_CLASSES: dict[str, float] = {
    c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")
}

CONVENTIONS = ("iso8608", "zuo2013")


def check_intensity(q: object, origin: str = "") -> float:
    """``q`` [m^2/s] as a float, or :class:`ParameterError`: q must be a finite number of at
    least :data:`INTENSITY_MIN` (``origin`` says where it came from, for the message)."""
    value = check_number("q", q, unit="m^2/s", description="road intensity")
    if not value >= INTENSITY_MIN:
        why = ("below it the mean squares underflow double precision and the efficiency is "
               "0/0")
        if origin:
            raise ParameterError(
                f"{origin} give a road intensity q = {value:.3g} m^2/s, below "
                f"{INTENSITY_MIN:.0e} m^2/s ({why}): the road roughness or the speed is too "
                "small")
        raise ParameterError(f"q (road intensity) must be >= {INTENSITY_MIN:.0e} m^2/s ({why}); "
                             f"got {value!r}")
    return value


@dataclass(frozen=True, kw_only=True)
class Road:
    """A random road of white velocity spectrum (displacement PSD ∝ n^-2).

    Parameters
    ----------
    convention : {"iso8608", "zuo2013"}
        How ``coefficient`` turns into the intensity q (see module notes).
    coefficient : float
        ``Gd(n0)`` [m^3] for ``iso8608``; ``Gr`` [m^3/cycle · (cycle/m)^2] for ``zuo2013``.
    cutoff : float, optional
        Low-frequency cutoff ω0 [rad/s] of the road displacement filter 1/(s + ω0) (seed
        Eq. 5), default 0 (pure white road velocity).
    label : str, optional
        Name of the road in reports (``"ISO 8608 class C"``).
    """

    convention: Literal["iso8608", "zuo2013"]
    coefficient: float
    cutoff: float = 0.0
    label: str = ""

    def __post_init__(self) -> None:
        if self.convention not in CONVENTIONS:
            raise ParameterError(
                f"road convention must be one of {', '.join(CONVENTIONS)}; "
                f"got {self.convention!r}"
            )
        name = "Gd(n0)" if self.convention == "iso8608" else "Gr"
        object.__setattr__(
            self,
            "coefficient",
            check_number(name, self.coefficient, unit="m^3", description="road roughness",
                         positive=True),
        )
        object.__setattr__(
            self,
            "cutoff",
            check_number("cutoff", self.cutoff, unit="rad/s",
                         description="road low-frequency cutoff ω0", nonnegative=True),
        )
        if not self.label:
            label = (f"ISO 8608 Gd(n0) = {self.coefficient:.4g} m^3"
                     if self.convention == "iso8608"
                     else f"zuo2013 Gr = {self.coefficient:.4g}")
            object.__setattr__(self, "label", label)

    @classmethod
    def iso8608(cls, Gd_n0: float, *, cutoff: float = 0.0, label: str = "") -> "Road":
        """An ISO 8608 road of displacement PSD ``Gd_n0`` [m^3] at n0 = 0.1 cycle/m."""
        return cls(convention="iso8608", coefficient=Gd_n0, cutoff=cutoff, label=label)

    @classmethod
    def iso8608_class(cls, road_class: str, *, cutoff: float = 0.0) -> "Road":
        """An ISO 8608 road at the geometric mean of class ``road_class`` (A-H)."""
        key = str(road_class).strip().upper()
        if key not in ISO8608_CLASSES:
            raise ParameterError(
                f"road class must be one of A-H (ISO 8608); got {road_class!r}"
            )
        return cls.iso8608(ISO8608_CLASSES[key], cutoff=cutoff,
                           label=f"ISO 8608 class {key}")

    @classmethod
    def zuo2013(cls, Gr: float, *, cutoff: float = 0.0, label: str = "") -> "Road":
        """A road in the seed paper's convention, q = 2π Gr V (reproduction only)."""
        return cls(convention="zuo2013", coefficient=Gr, cutoff=cutoff, label=label)

    @property
    def Gd_n0(self) -> float:
        """ISO 8608 displacement PSD at n0 [m^3] that gives the same q at any speed."""
        if self.convention == "iso8608":
            return self.coefficient
        # 2π Gr V = 2π² Gd n0² V  =>  Gd = Gr / (π n0²)
        return self.coefficient / (math.pi * ISO8608_N0**2)

    def intensity(self, speed: float) -> float:
        """Intensity q of the white road velocity at ``speed`` [m/s], in [m^2/s].

        Raises
        ------
        ParameterError
            If ``speed`` is not > 0, or q overflows or is below :data:`INTENSITY_MIN` (the
            message names the speed and the roughness).
        """
        v = check_number("speed", speed, unit="m/s", description="vehicle speed", positive=True)
        if self.convention == "iso8608":
            q = 2.0 * math.pi**2 * self.coefficient * ISO8608_N0**2 * v
        else:
            q = 2.0 * math.pi * self.coefficient * v
        name = "Gd(n0)" if self.convention == "iso8608" else "Gr"
        origin = f"speed {v:.4g} m/s and {name} = {self.coefficient:.4g} m^3"
        if not math.isfinite(q):
            raise ParameterError(f"{origin} give a road intensity q that overflows double "
                                 "precision: the road roughness or the speed is too large")
        return check_intensity(q, origin)

    def describe(self) -> dict[str, object]:
        """Plain description for result files (convention, coefficient, cutoff, label)."""
        return {
            "convention": self.convention,
            "coefficient": self.coefficient,
            "coefficient_name": "Gd_n0_m3" if self.convention == "iso8608" else "Gr",
            "cutoff_rad_s": self.cutoff,
            "label": self.label,
        }
