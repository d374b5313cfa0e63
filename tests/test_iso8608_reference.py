"""The road against ISO 8608 itself, in the time domain, with no use of Road.intensity.

A synthesised profile (regenopt.profile, which reads its level from Road.intensity) and the H2
analysis (which takes q from Road.intensity too) always agree with each other, so checks of one
against the other cannot see an error in Road.intensity. Here the reference is the standard:

* the class table of ISO 8608 (tests/data/iso8608_classes.csv, its source in the .md beside it):
  Gd(n0) at the geometric mean of each class, class limits at half and twice;
* the standard's one-sided displacement PSD Gd(n) = Gd(n0) (n/n0)^-2, n0 = 0.1 cycle/m, written
  here directly, against a Welch estimate (scipy.signal.welch, Hann window, 50 % overlap) of a
  synthesised profile;
* the same PSD carried into time at speed V: the road velocity ẋ0 = V dx0/ds has the one-sided
  PSD (2π f)² Gd(f/V)/V = 4π² Gd(n0) n0² V per Hz (flat), estimated by Welch from the profile
  driven in time; and Karnopp's result (the mean power absorbed by the suspension equals the
  power the tyre spring takes from a white road velocity, k1 q/2 with q the two-sided intensity,
  half the one-sided PSD level) against the time average of a simulated quarter car.

For the seed's convention (Zuo & Zhang 2013, Eq. 6: E[ẋ0 ẋ0] = 2π Gr V δ) the same chain gives
the spatial PSD Gr/(π n²): checked the same way.

Tolerances: a Welch estimate of a random-phase profile scatters by about 1/sqrt(segments) per
bin (here ~200 segments, ~7 %); averaged over the ~500 bins of the band the level is good to
well under 1 %, so 3 % is a safe bound that a factor π (or 2, or 4π²/10) cannot meet.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

import regenopt as ro
from regenopt.profile import synthesize_profile
from regenopt.simulate import simulate_road

DATA = Path(__file__).resolve().parent / "data"
N0 = 0.1                       # ISO 8608 reference spatial frequency [cycle/m]
SPACING = 0.05                 # profile sample spacing [m]
LENGTH = 20_000.0              # profile length [m]
NPERSEG = 4096                 # Welch segment: 204.8 m, resolution 0.0049 cycle/m
BAND = (0.05, 2.83)            # inside ISO 8608's reporting band (0.011-2.83 cycle/m)


def _iso_table() -> dict[str, dict[str, float | None]]:
    with open(DATA / "iso8608_classes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {r["class"]: {k: (float(v) * 1e-6 if v else None) for k, v in r.items() if k != "class"}
            for r in rows}


def iso8608_psd(gd_n0: float, n: np.ndarray) -> np.ndarray:
    """ISO 8608's one-sided displacement PSD Gd(n) = Gd(n0) (n/n0)^-2 [m^3]."""
    return gd_n0 * (n / N0) ** -2


def _welch(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD estimate (Hann, 50 % overlap, no detrending): frequencies, density."""
    return scipy.signal.welch(x, fs=fs, window="hann", nperseg=NPERSEG, noverlap=NPERSEG // 2,
                              detrend=False, scaling="density")


def _band_ratio(n: np.ndarray, estimate: np.ndarray, target: np.ndarray,
                band: tuple[float, float]) -> tuple[float, float]:
    """Mean of estimate/target over the band, and the fitted log-log slope of the estimate."""
    keep = (n >= band[0]) & (n <= band[1])
    ratio = float(np.mean(estimate[keep] / target[keep]))
    slope = float(np.polyfit(np.log(n[keep]), np.log(estimate[keep]), 1)[0])
    return ratio, slope


def test_class_table_is_iso8608():
    table = _iso_table()
    assert sorted(table) == list("ABCDEFGH")
    for name, row in table.items():
        road = ro.Road.iso8608_class(name)
        assert road.Gd_n0 == pytest.approx(row["geometric_mean_1e-6_m3"], rel=1e-12), name
        # the class mean is the geometric mean of its limits (a factor 2 each side)
        for limit, factor in (("lower_limit_1e-6_m3", 0.5), ("upper_limit_1e-6_m3", 2.0)):
            if row[limit] is not None:
                assert row[limit] == pytest.approx(factor * road.Gd_n0, rel=1e-12), (name, limit)


@pytest.mark.parametrize("road_class", ["A", "C", "E"])
def test_synthesised_profile_has_the_iso8608_psd(road_class):
    """Welch estimate of the profile's elevation vs Gd(n0) (n/n0)^-2 written from the standard."""
    gd_n0 = _iso_table()[road_class]["geometric_mean_1e-6_m3"]
    prof = synthesize_profile(ro.Road.iso8608_class(road_class), length=LENGTH, spacing=SPACING,
                              seed=20261215)
    n, p = _welch(prof.track(0), 1.0 / SPACING)
    ratio, slope = _band_ratio(n, p, iso8608_psd(gd_n0, np.where(n > 0, n, 1.0)), BAND)
    assert ratio == pytest.approx(1.0, abs=0.03), ratio
    assert slope == pytest.approx(-2.0, abs=0.05), slope


def test_zuo2013_profile_has_the_psd_of_seed_eq6():
    """Seed Eq. 6, 2π Gr V δ(τ) -> one-sided velocity PSD 4π Gr V per Hz -> Gr/(π n²) in space."""
    gr = 64e-7
    prof = synthesize_profile(ro.Road.zuo2013(gr), length=LENGTH, spacing=SPACING, seed=3)
    n, p = _welch(prof.track(0), 1.0 / SPACING)
    target = gr / (math.pi * np.where(n > 0, n, 1.0) ** 2)
    ratio, slope = _band_ratio(n, p, target, BAND)
    assert ratio == pytest.approx(1.0, abs=0.03), ratio
    assert slope == pytest.approx(-2.0, abs=0.05), slope


def test_road_velocity_in_time_and_karnopp_power_against_iso8608():
    """Drive the class C profile at 20 m/s: the road velocity's one-sided PSD is the ISO level
    4π² Gd(n0) n0² V per Hz, and the simulated quarter car's mean power is k1/2 times half of
    that level (the two-sided intensity). Band limit of the profile: frequencies above
    V/(2Δ) = 200 Hz are missing, which costs < 0.5 % of the power (measured: the error halves
    with the spacing, tests/test_simulate.py); the bound here is 3 %."""
    gd_n0 = _iso_table()["C"]["geometric_mean_1e-6_m3"]
    speed, spacing = 20.0, SPACING
    road = ro.Road.iso8608_class("C")
    prof = synthesize_profile(road, length=4000.0, spacing=spacing, seed=11)
    fs = speed / spacing
    velocity = np.gradient(prof.track(0), 1.0 / fs)          # central difference in time
    f, p = _welch(velocity, fs)
    level = 4 * math.pi**2 * gd_n0 * N0**2 * speed           # from Gd(n) and n = f/V
    # the central difference has the gain sin(2π f/fs)/(2π f/fs): take 0.2-20 Hz, where it is > 0.99
    keep = (f >= 0.2) & (f <= 20.0)
    gain = np.sinc(2 * f[keep] / fs) ** 2
    assert np.mean(p[keep] / gain) / level == pytest.approx(1.0, abs=0.03)
    car = ro.get_vehicle("zuo2013-midsize")
    system = ro.build_model(car, ro.ViscousDamper(c=1388.0), road, speed, weighting=None)
    power = simulate_road(system, prof).time_average()["power_mechanical_W"]
    assert power / (car.k1 * (level / 2) / 2) == pytest.approx(1.0, abs=0.03)
