"""Road conventions: the numbers behind docs/theory.md §2 (``python -m studies.conventions``)."""

from __future__ import annotations

import argparse
import math
from typing import Sequence

from pathlib import Path

import numpy as np

from regenopt.analytic import ideal_quarter_car
from regenopt.h2 import evaluate
from regenopt.params import DAMPER_PRESETS, VEHICLE_PRESETS
from regenopt.params import TRANSDUCER_PRESETS
from regenopt.road import ISO8608_CLASSES, ISO8608_N0, Road
from regenopt.weighting import comfort_filter

#: ISO 2631-1:1997 Table 3 as shipped with the tests
WK_TABLE = Path(__file__).resolve().parents[2] / "tests" / "data" / "iso2631-1-wk-table.csv"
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
    print()
    print("5. ISO 8608 class limits (half and twice the geometric mean) [1e-6 m^3]:")
    limits = [f"{c}: {0.5e6 * g:g}-{2e6 * g:g}" for c, g in ISO8608_CLASSES.items()]
    limits[0] = f"A: < {2e6 * ISO8608_CLASSES['A']:g}"
    limits[-1] = f"H: > {0.5e6 * ISO8608_CLASSES['H']:g}"
    print("   " + ", ".join(limits))
    print()
    print("6. ISO 2631-1 Wk (regenopt.weighting) against the standard's Table 3:")
    table = np.loadtxt(WK_TABLE, delimiter=",", comments="#", skiprows=5)
    f = 10 ** (np.round(10 * np.log10(table[:, 0])) / 10)  # exact one-third-octave centres
    rel = np.abs(np.abs(comfort_filter("iso2631").frequency_response(f)) * 1000 / table[:, 1] - 1)
    band = (f > 0.19) & (f < 64)
    k = int(np.argmax(rel))
    print(f"   largest deviation {100 * rel[k]:.2f} % at {f[k]:.1f} Hz (table {table[k, 1]:g}); "
          f"in 0.2-63 Hz {100 * rel[band].max():.2f} %")
    print(f"   upward-step gain below f5: (f5/f6)^2 = (2.37/3.35)^2 = {(2.37 / 3.35) ** 2:.4f}")
    print()
    print("7. ref-ballscrew electrical time constant L/(R + R_e) and corner (R + R_e)/(2 pi L):")
    t = TRANSDUCER_PRESETS["ref-ballscrew"]
    for r_e in (0.0, 4.5):
        tau = t.L / (t.R + r_e)
        print(f"   R_e = {r_e:g} Ohm: {1e3 * tau:.2f} ms, {1 / (2 * math.pi * tau):.0f} Hz")
    return 0
