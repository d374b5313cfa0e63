"""Time of a 30-point harvest front of the bound (issue 12: <= 20 s here).

Run ``python -m studies.benchmarks.harvest_front`` (about 4 min). On the reference hardware
(zuo2013-midsize, ``ref-ballscrew`` with L neglected, ISO 8608 class C, 60 mph, exact Wk) it
times, each ``--repeats`` times (min / median / max, with ``os.getloadavg()``):

* ``baseline``: today's bound, 30 weights, no power constraint (``lmi.active_front``, LMI
  with the Riccati cross-check);
* ``riccati 1x30``: ``lmi.harvest_front`` at one weight, 30 power levels 0 ... largest (the
  Lagrangian path: Riccati equations and a multiplier search);
* ``riccati 5x6``: 5 weights x 6 levels;
* ``lmi 1x30``: the same 30 points by the harvest LMI (``method="lmi"``);
* ``L state 1x30``: the 30 points with the coil inductance as a state and the RMS converter
  voltage <= 48 V (the default of ``regenopt bound``; Riccati with the voltage multiplier).

It prints the ratio of each to the baseline of the same run (the machine is shared: ratios,
not seconds, compare between runs) and the largest disagreement of the Riccati and LMI fronts.
Benchmark script, not a test: it reports, it does not assert.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time
from typing import Any, Callable, Sequence

import regenopt as ro
from regenopt import lmi


def _timed(run: Callable[[], Any], repeats: int) -> tuple[list[float], Any]:
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - t0)
    return times, result


def main(argv: Sequence[str] | None = None) -> int:
    """Time a 30-point harvest front by Riccati and by LMI against today's 30-point bound."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.harvest_front",
                                     description=main.__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    car = ro.get_vehicle("zuo2013-midsize")
    road = ro.Road.iso8608_class("C")
    speed = ro.mph(60)
    transducer = ro.get_transducer("ref-ballscrew")
    plant = lmi.harvest_plant(car, transducer, road, speed, neglect_inductance=True)
    plant_l = lmi.harvest_plant(car, transducer, road, speed)
    active = lmi.active_plant(car, road, speed)
    sweep = lmi.weight_sweep(30, handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)
    one = [lmi.weight_sweep(5, handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)[2]]
    five = lmi.weight_sweep(5, handling_ratio=(3e-3, 5.0), stroke=1e-3, force=1e-3)
    cases = {
        "baseline (today's bound, 30 weights)": lambda: lmi.active_front(active, sweep),
        "riccati 1x30": lambda: lmi.harvest_front(plant, one, levels=30),
        "riccati 5x6": lambda: lmi.harvest_front(plant, five, levels=6),
        "lmi 1x30": lambda: lmi.harvest_front(plant, one, levels=30, method="lmi"),
        "L state 1x30": lambda: lmi.harvest_front(plant_l, one, levels=30,
                                                  voltage_rms_max=48.0),
    }
    print(f"load average before: {os.getloadavg()}")
    results: dict[str, Any] = {}
    base = None
    for name, run in cases.items():
        times, results[name] = _timed(run, args.repeats)
        med = statistics.median(times)
        base = base if base is not None else med
        print(f"{name:38s} min {min(times):6.2f} s  median {med:6.2f} s  max "
              f"{max(times):6.2f} s  ({len(results[name])} points; {med / base:.2f} x "
              f"baseline)  load {os.getloadavg()[0]:.2f}")
    ric, sdp = results["riccati 1x30"], results["lmi 1x30"]
    dJ = max(abs(a.objective - b.objective) / a.objective for a, b in zip(ric, sdp))
    dP = max(abs(a.power_electrical_W - b.power_electrical_W) for a, b in zip(ric, sdp))
    print(f"Riccati vs LMI over the 30 levels: objective {dJ:.1e} relative, bus power "
          f"{dP:.1e} W apart (largest {ric[-1].power_electrical_W:.3f} W)")
    print(f"methods: {sorted({d.method for d in ric})} / {sorted({d.method for d in sdp})}; "
          f"transducer {dataclasses.asdict(transducer)['name']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
