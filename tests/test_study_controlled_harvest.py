"""regenopt.studies.controlled.harvest_bound: the harvest bound at a design's comfort and
handling. Reference: the exact H2 indices of a passive load of the same hardware (a passive
load is one controller of it, so the bound at its own comfort and handling delivers at least
its power), and the unconstrained largest bus power (an upper end)."""

from __future__ import annotations

import regenopt as ro
from regenopt import lmi
from regenopt.studies.controlled import LawPoint, ReferenceCase, harvest_bound, harvest_table


def test_harvest_bound_lies_above_a_passive_load_and_below_the_unconstrained_maximum():
    case = ReferenceCase()
    perf = ro.evaluate(ro.get_vehicle(case.vehicle),
                       ro.get_transducer(case.transducer).with_load(5.0), case.road,
                       case.speed)
    names = ("comfort_weighted_rms_m_s2", "handling_rms", "power_electrical_W")
    point = LawPoint(name="passive-5", law={},
                     indices={k: (float(getattr(perf, k)), 0.0) for k in names})
    out = harvest_bound(case, [point])
    row = out["laws"]["passive-5"]
    plant = lmi.harvest_plant(ro.get_vehicle(case.vehicle), ro.get_transducer(case.transducer),
                              case.road, case.speed, neglect_inductance=True)
    # the passive 5 Ohm load (L = 2 mH) against the L = 0 bound: below it (to the LMI's
    # tolerance), and the bound below the unconstrained largest power
    assert perf.power_electrical_W <= row["bound_power_electrical_W"] * (1 + 1e-6)
    assert row["bound_power_electrical_W"] <= (
        lmi.max_harvest_power(plant).power_electrical_W * (1 + 1e-6))
    assert out["beaten"] == [] and out["curve"] == []
    table = harvest_table([point], out)
    assert table[-1] == "Laws beyond the harvest bound: none." and "passive-5" in table[2]
