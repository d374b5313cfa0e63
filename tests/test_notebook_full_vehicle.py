"""The full-vehicle notebook docs/notebooks/full_vehicle.py runs top to bottom (jupytext +
nbclient), and what it prints is right: the power scales with the ISO class as q does (a
factor 4 of Gd(n0) per class), the seats' numbers are the study's (studies.full_car, a second
path to them), the vibration total value is never below the vertical Wk value, and the grid's
best designs are what regenopt.evaluate gives for them."""

from __future__ import annotations

import re

import pytest

from .conftest import execute_notebook


@pytest.fixture(scope="module")
def notebook():
    return execute_notebook("full_vehicle")


@pytest.mark.slow
def test_full_vehicle_notebook_executes_and_its_numbers_hold(notebook):
    import regenopt as ro
    from studies.full_car import seat_comfort

    text, images = notebook
    assert len(images) == 4, images          # energy, seats, the design maps, the trade-off
    # power is proportional to q: each ISO class has 4 x the Gd(n0) of the one before
    ratios = re.search(r"class-to-class ratio at 90 mph: ([0-9.]+), ([0-9.]+), ([0-9.]+)",
                       text).groups()
    assert [float(r) for r in ratios] == pytest.approx([4.0, 4.0, 4.0], abs=5e-6)
    low, high = (float(x) for x in re.search(
        r"full car against four quarter cars on class C: ([+-][0-9.]+) % to ([+-][0-9.]+) %",
        text).groups())
    assert -4.0 < low < 0.0 < high < 1.0      # docs/theory.md §11: a few per cent at most
    # the seats against the study's own evaluation (passive, 60 mph, the three track models)
    for row in seat_comfort(60.0):
        m = re.search(rf"^{row['tracks']}\s+driver Wk ([0-9.]+), VTV ([0-9.]+); rear passenger "
                      r"Wk ([0-9.]+), VTV ([0-9.]+) m/s\^2; roll We ([0-9.]+)", text, flags=re.M)
        got = [float(x) for x in m.groups()]
        want = [row["driver.comfort_weighted_rms_m_s2"], row["driver.vibration_total_value_m_s2"],
                row["rear_passenger.comfort_weighted_rms_m_s2"],
                row["rear_passenger.vibration_total_value_m_s2"], row["roll_weighted_rms_rad_s2"]]
        assert got == pytest.approx(want, abs=6e-5), row["tracks"]   # printed to 4 decimals
        assert got[1] >= got[0] and got[3] >= got[2]     # VTV adds pitch and roll to Wk
    assert re.search(r"^correlated .* roll We 0\.0000", text, flags=re.M)   # no roll
    # the grid's best designs, evaluated again
    car, tr = ro.get_vehicle("zuo2013-full-car"), ro.get_transducer("ref-ballscrew")
    road, speed = ro.Road.iso8608_class("C"), ro.mph(60)

    def design(front, rear):
        return {"front_left": tr.with_load(front), "front_right": tr.with_load(front),
                "rear_left": tr.with_load(rear), "rear_right": tr.with_load(rear)}

    m = re.search(r"most electrical power at front R_e = ([0-9.]+), rear R_e = ([0-9.]+) Ohm: "
                  r"([0-9.]+) W", text)
    front, rear, watts = (float(x) for x in m.groups())
    import numpy as np

    loads = np.geomspace(1.0, 20.0, 9)
    front, rear = (loads[np.argmin(np.abs(loads - v))] for v in (front, rear))
    assert ro.evaluate(car, design(front, rear), road, speed).power_electrical_W \
        == pytest.approx(watts, abs=6e-3)
    m = re.search(r"best driver VTV at front R_e = ([0-9.]+), rear R_e = ([0-9.]+) Ohm: "
                  r"([0-9.]+) m/s\^2 with ([0-9.]+) W", text)
    bf, br, vtv, w = (float(x) for x in m.groups())
    assert bf != br                            # the best comfort needs different axles
    bf, br = (loads[np.argmin(np.abs(loads - v))] for v in (bf, br))
    best = ro.evaluate(car, design(bf, br), road, speed)
    assert best.points["driver"]["vibration_total_value_m_s2"] == pytest.approx(vtv, abs=6e-5)
    assert best.power_electrical_W == pytest.approx(w, abs=6e-3) and w < watts
    n_front = int(re.search(r"(\d+) non-dominated designs of 81", text).group(1))
    assert n_front >= 2                         # a trade-off, not one best design
