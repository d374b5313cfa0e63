"""Time of one full-car bound point (issue 11: ``regenopt bound`` on the full car).

Run ``python -m studies.benchmarks.full_car_bound`` (about 1 to 3 min, most of it the SDP
point). zuo2013-full-car, ISO 8608 class C, 60 mph, exact Wk at the driver's seat, the CLI's
middle weight of a 3-point sweep (handling/comfort 0.122, stroke and force 1e-3), Padé
order 8. It times, ``--repeats`` times each (min / median / max, with ``os.getloadavg()``):

* ``baseline``: the half car's point (zuo2013-half-car, same weights) by Riccati;
* ``plant``: ``lmi.active_plant`` of the full car (isotropic tracks), Padé order chosen by
  its measured error;
* ``riccati isotropic`` / ``riccati correlated``: the full car's point by
  ``method="riccati"`` (what ``regenopt bound`` uses without limits);
* ``lmi isotropic``: the same point by the SDP (``method="lmi"``, CLARABEL; what a force or
  stroke limit needs), ``--lmi-repeats`` times.

It prints the state counts (plant, and the states the objective depends on, which the SDP and
Riccati solve on), the ratio of each time to the baseline of the same run (the machine is
shared: ratios, not seconds, compare between runs) and the objectives. Benchmark script, not
a test: it reports, it does not assert.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
from typing import Any, Callable, Sequence

import numpy as np

import regenopt as ro
from regenopt import lmi

from .harvest_front import _timed


def _solved_states(plant: Any, weights: Any) -> int:
    """States the objective depends on (the others get gain 0 and are left out)."""
    Cz, _ = lmi.performance_matrices(plant, weights)
    return int(np.count_nonzero(lmi._needed_states(np.asarray(plant.A, dtype=float), Cz)))


def main(argv: Sequence[str] | None = None) -> int:
    """Time one full-car bound point by Riccati and by the SDP against the half car's."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.full_car_bound",
                                     description=main.__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--lmi-repeats", type=int, default=1)
    args = parser.parse_args(argv)
    road, speed = ro.Road.iso8608_class("C"), ro.mph(60)
    sweep = dict(handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)
    car = ro.get_vehicle("zuo2013-full-car")
    correlated = dataclasses.replace(car, road_tracks="correlated")
    half = ro.get_vehicle("zuo2013-half-car")
    half_plant = lmi.active_plant(half, road, speed)
    hw = lmi.half_car_weight_sweep(3, **sweep)[1]
    fw = lmi.full_car_weight_sweep(3, **sweep)[1]
    plants = {"isotropic": lmi.active_plant(car, road, speed),
              "correlated": lmi.active_plant(correlated, road, speed)}
    for name, plant in (("half car", half_plant), *plants.items()):
        w = hw if name == "half car" else fw
        print(f"{name}: {len(plant.states)} states, Padé order "
              f"{plant.metadata['delay_preview']['order']}, {_solved_states(plant, w)} "
              "states solved on")
    cases: dict[str, tuple[Callable[[], Any], int]] = {
        "baseline (half car, riccati)": (
            lambda: lmi.h2_state_feedback(half_plant, hw, method="riccati"), args.repeats),
        "plant (full car, isotropic)": (lambda: lmi.active_plant(car, road, speed),
                                        args.repeats),
        "riccati isotropic": (
            lambda: lmi.h2_state_feedback(plants["isotropic"], fw, method="riccati"),
            args.repeats),
        "riccati correlated": (
            lambda: lmi.h2_state_feedback(plants["correlated"], fw, method="riccati"),
            args.repeats),
        "lmi isotropic": (lambda: lmi.h2_state_feedback(plants["isotropic"], fw, method="lmi"),
                          args.lmi_repeats),
    }
    base = None
    for label, (run, repeats) in cases.items():
        load = os.getloadavg()
        times, result = _timed(run, repeats)
        med = statistics.median(times)
        base = med if base is None else base
        extra = (f", objective {result.objective:.6g} ({result.method}, {result.solver}, "
                 f"{result.passes} passes)" if isinstance(result, lmi.ActiveDesign) else "")
        print(f"{label:30s} min {min(times):8.3f} s  median {med:8.3f} s  max "
              f"{max(times):8.3f} s  x{med / base:7.1f}{extra}  "
              f"load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
