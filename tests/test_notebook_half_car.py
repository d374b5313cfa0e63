"""The half-car notebook docs/notebooks/half_car.py runs top to bottom (jupytext + nbclient),
and what it prints agrees with the docs: Karnopp holds without the delay (docs/theory.md §8)."""

from __future__ import annotations

import re

import pytest

from .conftest import execute_notebook


@pytest.mark.slow
def test_half_car_notebook_executes():
    outputs, images = execute_notebook("half_car")
    assert "dynamic index 0.919" in outputs and "most electrical power" in outputs
    # figures are shown inline (four pyplot figures of user code): importing regenopt
    # must not switch the kernel's inline backend to Agg (issue 14 item 5), one PNG each
    assert len(images) == 4, images
    no_delay = float(re.search(r"without the delay, max \|P/Karnopp - 1\| = ([0-9.e+-]+)",
                               outputs).group(1))
    assert no_delay < 1e-10
    low, high = (float(x) for x in re.search(
        r"with the delay, P/Karnopp - 1 from ([0-9.e+-]+) to ([0-9.e+-]+)", outputs).groups())
    assert -1e-2 < low < 0 < high < 1e-2      # docs/theory.md §8: within +-0.44 % on 1-60 m/s
    # dynamic index 1: the body over the axles moves as the two quarter cars' bodies
    import regenopt as ro

    car = ro.get_vehicle("zuo2013-half-car")
    dec = ro.HalfCar(m_body=car.m_body, I_pitch=car.m_body * car.a * car.b, a=car.a, b=car.b,
                     front=car.front, rear=car.rear)
    front, rear = (float(x) for x in re.search(
        r"I_pitch = 1306: .* over the axles ([0-9.]+) \(front\), ([0-9.]+) \(rear\)",
        outputs).groups())
    quarters = dec.equivalent_quarter_cars()
    for got, name in ((front, "front"), (rear, "rear")):
        ref = ro.evaluate(quarters[name], ro.ViscousDamper(c=1388.0), ro.Road.iso8608_class("C"),
                          ro.mph(60)).body_accel_rms_m_s2
        assert got == pytest.approx(ref, abs=1e-4)   # printed to 4 decimals
