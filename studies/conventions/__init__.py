"""Road conventions: the numbers behind docs/theory.md §2 (``python -m studies.conventions``)."""

from __future__ import annotations

import argparse
import math
from typing import Sequence

from regenopt.analytic import ideal_quarter_car
from regenopt.h2 import evaluate
from regenopt.params import DAMPER_PRESETS, VEHICLE_PRESETS
from regenopt.road import ISO8608_N0, Road
from regenopt.units import mph


def main(argv: Sequence[str] | None = None) -> int:
    """Print the factors between the ISO 8608 and the seed's (zuo2013) road conventions."""
    parser = argparse.ArgumentParser(prog="python -m studies.conventions",
                                     description=main.__doc__)
    parser.add_argument("--speed-mph", type=float, default=60.0)
    args = parser.parse_args(argv)
    v = mph(args.speed_mph)
    car = VEHICLE_PRESETS["zuo2013-midsize"]
    damper = DAMPER_PRESETS["zuo2013-midsize"]
    print(f"speed {args.speed_mph:g} mph = {v:.4f} m/s; car zuo2013-midsize, c2 = {damper.c:g} N s/m")
    print()
    print("1. What the seed's PSD Gr*nu^-2 (one-sided, per cycle/m) implies vs its Eq. (6):")
    for gr in (16e-7, 64e-7):
        q_paper = Road.zuo2013(gr).intensity(v)
        q_psd = Road.iso8608(gr / ISO8608_N0**2).intensity(v)  # Gd(n0) n0^2 = Gr
        print(f"   Gr = {gr:.3g}: q(Eq. 6) = {q_paper:.4e} m^2/s, q(PSD) = {q_psd:.4e} m^2/s, "
              f"ratio = {q_psd / q_paper:.6f} (pi = {math.pi:.6f})")
    print()
    print("2. The seed's Gr values against its Table 1 (S0 at nu0 = 1/(2 pi) cycle/m):")
    for label, s0, gr in (("B", 16e-6, 16e-7), ("C", 64e-6, 64e-7)):
        implied = s0 * (1 / (2 * math.pi)) ** 2
        print(f"   class {label}: S0 = {s0:.3g} -> Gr = S0 nu0^2 = {implied:.3e}; "
              f"used Gr = {gr:.3g} (ratio {gr / implied:.4f})")
    print()
    print("3. ISO 8608 roads with the same q as the seed's roads, and the ISO class means:")
    for label, gr, cls in (("B", 16e-7, "B"), ("C", 64e-7, "C")):
        road = Road.zuo2013(gr)
        iso = Road.iso8608_class(cls)
        ratio = iso.intensity(v) / road.intensity(v)
        print(f"   seed '{label}' (Gr = {gr:.3g}) = ISO Gd(n0) {road.Gd_n0:.4e} m^3; "
              f"ISO class {cls} mean {iso.Gd_n0:.4g} m^3 gives q x {ratio:.4f}")
    print()
    print("4. Mean power per corner / four wheels at this speed (Karnopp: k1 q / 2):")
    for road in (Road.zuo2013(16e-7), Road.zuo2013(64e-7), Road.iso8608_class("B"),
                 Road.iso8608_class("C")):
        perf = evaluate(car, damper, road, v, weighting=None)
        closed = ideal_quarter_car(car, damper.c, road.intensity(v))["power_mechanical_W"]
        print(f"   {road.label:<26} P = {perf.power_mechanical_W:8.2f} W per corner, "
              f"{4 * perf.power_mechanical_W:8.1f} W four wheels (closed form {closed:.2f} W)")
    return 0
