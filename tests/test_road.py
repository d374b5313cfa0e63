"""Road conventions: the intensity q of the white road velocity."""

from __future__ import annotations

import math

import pytest

from regenopt.errors import ParameterError
from regenopt.road import ISO8608_CLASSES, Road


def test_iso8608_class_means():
    # ISO 8608: geometric means 16, 64, ..., 262144 e-6 m^3 for A..H
    expected = [16, 64, 256, 1024, 4096, 16384, 65536, 262144]
    assert [ISO8608_CLASSES[c] / 1e-6 for c in "ABCDEFGH"] == pytest.approx(expected, rel=1e-12)


def test_iso8608_intensity_from_one_sided_psd():
    # one-sided Gd(n) = Gd0 (n/n0)^-2 -> temporal one-sided velocity PSD 4 pi^2 Gd0 n0^2 V per Hz;
    # two-sided intensity = half of it.
    gd0, v = 256e-6, 26.8224
    one_sided_velocity_psd = 4 * math.pi**2 * gd0 * 0.1**2 * v
    assert Road.iso8608_class("c").intensity(v) == pytest.approx(one_sided_velocity_psd / 2, rel=1e-14)


def test_zuo2013_intensity_is_seed_eq6():
    # seed Eq. (6): E[xdot0 xdot0] = 2 pi Gr V delta
    assert Road.zuo2013(64e-7).intensity(20.0) == pytest.approx(2 * math.pi * 64e-7 * 20.0, rel=1e-14)


def test_equivalent_gd_gives_same_intensity():
    road = Road.zuo2013(16e-7)
    same = Road.iso8608(road.Gd_n0)
    assert same.intensity(13.0) == pytest.approx(road.intensity(13.0), rel=1e-14)
    # the paper's "B" (Gr = 16e-7) is 16e-7/(pi * 0.01) = 5.09e-5 m^3: an ISO class B road
    assert 32e-6 <= road.Gd_n0 <= 128e-6


@pytest.mark.parametrize(
    "call, pattern",
    [
        (lambda: Road.iso8608_class("Z"), r"road class must be one of A-H \(ISO 8608\); got 'Z'"),
        (lambda: Road.iso8608(-1e-6), r"Gd\(n0\) \(road roughness\) must be > 0 \[m\^3\]; got -1e-06"),
        (lambda: Road.zuo2013(0.0), r"Gr \(road roughness\) must be > 0"),
        (lambda: Road.iso8608_class("C").intensity(0.0), r"speed \(vehicle speed\) must be > 0 \[m/s\]; got 0.0"),
        (lambda: Road.iso8608_class("C", cutoff=-1.0), r"cutoff .* must be >= 0 \[rad/s\]"),
        (lambda: Road(convention="iso", coefficient=1.0), r"road convention must be one of iso8608, zuo2013; got 'iso'"),
    ],
)
def test_road_errors(call, pattern):
    with pytest.raises(ParameterError, match=pattern):
        call()
