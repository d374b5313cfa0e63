"""Error of the Padé treatment of the half car's wheelbase delay in the active bound.

``python -m studies.active_bound.pade`` prints two Markdown tables (the numbers of
docs/lmi.md, "The half car"):

1. a fixed passive half car (zuo2013-half-car, c = 1388 N s/m at both axles, ISO 8608 class C):
   largest relative error over all indices of the Padé plant of order N against the exact
   delay covariance (:func:`regenopt.lmi.pade_error`), at 30, 60 and 90 mph;
2. the bound itself at 60 mph: the SDP objective J*_N of the preview plant for increasing N,
   and the objective of the same controller with the exact delay (a preview controller whose
   Padé states filter the measured front road); below, the exact optimum with the delay
   (:func:`regenopt.lmi.exact_preview_objective`) and the LQR gain without preview.
"""

from __future__ import annotations

import argparse
import time
from typing import Sequence

import regenopt as ro
from regenopt import lmi

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Print the Padé-error tables."""
    parser = argparse.ArgumentParser(prog="python -m studies.active_bound.pade",
                                     description=main.__doc__)
    parser.add_argument("--orders", type=int, nargs="+", default=[0, 2, 4, 6, 8, 10, 12])
    parser.add_argument("--bound-orders", type=int, nargs="+", default=[2, 4, 8, 12, 16])
    args = parser.parse_args(argv)
    car = ro.get_vehicle("zuo2013-half-car")
    road = ro.Road.iso8608_class("C")
    speeds = (30.0, 60.0, 90.0)
    print("| N | " + " | ".join(f"{v:g} mph (τ = {(car.a + car.b) / ro.mph(v):.4f} s)"
                                for v in speeds) + " |")
    print("|---|" + "---|" * len(speeds))
    rows = {v: lmi.pade_error(ro.build_model(car, ro.ViscousDamper(c=1388.0), road, ro.mph(v)),
                              args.orders) for v in speeds}
    for k, order in enumerate(args.orders):
        cells = [f"{rows[v][k]['max_rel_error']:.1e} (`{rows[v][k]['worst']}`)" for v in speeds]
        print(f"| {order} | " + " | ".join(cells) + " |")
    print()
    weights = lmi.half_car_weight_sweep(3, handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)
    print("| N | " + " | ".join(f"r = {w.as_dict()['front.handling'] / w.comfort[0][1]:.3g}: "
                                f"J*_N / exact delay" for w in weights) + " | time [s] |")
    print("|---|" + "---|" * (len(weights) + 1))
    for order in args.bound_orders:
        start = time.perf_counter()
        plant = lmi.active_plant(car, road, ro.mph(60), pade_order=order)
        designs = lmi.active_front(plant, weights)
        cells = [f"{d.objective:.4f} / {d.objective_exact_delay:.4f}" for d in designs]
        print(f"| {order} | " + " | ".join(cells)
              + f" | {time.perf_counter() - start:.1f} |")
    exact = [lmi.exact_preview_objective(plant, w) for w in weights]
    print("| exact (no Padé) | " + " | ".join(f"{e['objective_preview']:.5f}" for e in exact)
          + " | |")
    print("| LQR gain, no preview | " + " | ".join(f"{e['objective_no_preview']:.4f}"
                                                  for e in exact) + " | |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
