"""The full car driven over synthesised left and right tracks (issue 11, time domain).

References: the H2 indices of the same model (regenopt.h2.evaluate, the Lyapunov route, an
independent method), the coherence function the model realises (regenopt.tracks.
model_coherence) and the ISO 8608 PSD (regenopt.profile.spatial_psd); the sampling errors
are stated where they are used.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import scipy.signal

from regenopt import h2
from regenopt.cli import main
from regenopt.errors import ParameterError
from regenopt.model import build_model
from regenopt.params import VEHICLE_PRESETS, ViscousDamper
from regenopt.profile import TRACK_ROWS, spatial_psd, synthesize_profile, synthesize_tracks
from regenopt.road import Road
from regenopt.simulate import corner_input_model, delayed_tracks, simulate_profile, simulate_road
from regenopt.tracks import model_coherence

CAR = VEHICLE_PRESETS["zuo2013-full-car"]
DAMPER = ViscousDamper(c=1388.0)
SPEED = 27.0          # [m/s]
FS = 400.0            # [Hz]: Nyquist 200 Hz, the tyre deflection's band-limit bias < 1 %
DURATION = 100.0      # [s]: 40000 steps, 20 batches of 5 s (body modes ~1 Hz)


def _run(car, road, tracks, seed, duration=DURATION):
    system = build_model(car, DAMPER, road, SPEED)
    profile = synthesize_tracks(road, length=SPEED * duration, spacing=SPEED / FS, seed=seed,
                                speed=SPEED, road_tracks=tracks, track_width=car.track_front)
    return simulate_road(system, profile).confidence(level=0.999)


def test_profile_run_agrees_with_h2_of_the_isotropic_model():
    """Every index of a run on two isotropic tracks (no road cutoff: the H2 model is the one
    of the CLI default) lies within its 99.9 % batch-means interval of the H2 value."""
    road = Road.iso8608_class("C")
    ci = _run(CAR, road, "isotropic", seed=5)
    ref = h2.evaluate(CAR, DAMPER, road, SPEED).flat()
    common = [k for k in ci if k in ref and not k.endswith("liftoff_probability")]
    assert len(common) > 40 and "roll_accel_rms_rad_s2" in common
    outside = {k: (ci[k][0], ci[k][1], ref[k]) for k in common
               if not abs(ci[k][0] - ref[k]) <= ci[k][1]}
    assert not outside
    # narrow enough to tell the track models apart: the H2 roll acceleration of independent
    # tracks is 22 % above the isotropic one (1.477 vs 1.207 rad/s^2, class C, cutoff 0.5)
    value, half = ci["roll_accel_rms_rad_s2"]
    assert half < 0.1 * value


def test_wrong_coherence_is_detected():
    """Independent tracks under the isotropic car: the roll disagrees with the isotropic H2
    (by more than its interval) and agrees with the H2 of independent tracks (which needs a
    road cutoff, so both models have one here); a shorter run suffices for a factor 2.2 in
    the weighted roll."""
    road = Road.iso8608_class("C", cutoff=0.5)
    ci = _run(CAR, road, "independent", seed=6, duration=40.0)
    isotropic = h2.evaluate(CAR, DAMPER, road, SPEED).flat()
    independent = h2.evaluate(dataclasses.replace(CAR, road_tracks="independent"), DAMPER,
                              road, SPEED).flat()
    for key in ("roll_accel_rms_rad_s2", "roll_weighted_rms_rad_s2"):
        value, half = ci[key]
        assert abs(value - independent[key]) <= half
        assert abs(value - isotropic[key]) > half


def _sample_coherence(profile, nperseg=2048):
    """Welch estimates (no overlap, Hann) of the normalised real cross-spectrum and the left
    PSD, with the number of independent segments."""
    left, right = profile.track(TRACK_ROWS["left"]), profile.track(TRACK_ROWS["right"])
    fs = 1.0 / profile.spacing
    kw = dict(fs=fs, nperseg=nperseg, noverlap=0, window="hann")
    n, pxy = scipy.signal.csd(left, right, **kw)
    _, pxx = scipy.signal.welch(left, **kw)
    _, pyy = scipy.signal.welch(right, **kw)
    return n, pxy.real / np.sqrt(pxx * pyy), pxx, len(left) // nperseg


@pytest.mark.parametrize("seed", [1, 2])
def test_synthesised_tracks_have_the_model_coherence(seed):
    """At 6 wavenumbers the sample coherence is model_coherence within 4 sampling standard
    deviations, (1 - ρ²)/√(2M) for M independent segments (the sample correlation of 2M
    Gaussian pairs), and each track's PSD is the ISO 8608 G(n) within 4/√M; a wrong track
    distance (2B: another coherence) is detected."""
    road, width = Road.iso8608_class("C"), CAR.track_front
    profile = synthesize_tracks(road, length=20000.0, spacing=0.1, seed=seed, track_width=width)
    assert profile.road_tracks == "isotropic" and profile.describe()["track_width_m"] == width
    n, est, pxx, m = _sample_coherence(profile)
    bins = [int(np.argmin(abs(n - target))) for target in (0.03, 0.06, 0.1, 0.15, 0.25, 0.4)]
    rho = model_coherence("isotropic", 2 * np.pi * n[bins] * width)
    assert rho.max() > 0.9 and rho.min() < 0.1            # the wavenumbers span the transition
    sd = (1 - rho**2) / math.sqrt(2 * m)
    assert np.all(abs(est[bins] - rho) < 4 * sd)
    assert np.all(abs(pxx[bins] / spatial_psd(road, n[bins]) - 1) < 4 / math.sqrt(m))
    wrong = model_coherence("isotropic", 2 * np.pi * n[bins] * 2 * width)
    assert np.any(abs(est[bins] - wrong) > 4 * sd)


def test_correlated_and_independent_tracks():
    road = Road.iso8608_class("C")
    same = synthesize_tracks(road, length=500.0, spacing=0.05, seed=3, track_width=1.5,
                             road_tracks="correlated")
    assert np.array_equal(same.track(0), same.track(1))
    apart = synthesize_tracks(road, length=20000.0, spacing=0.1, seed=3, track_width=1.5,
                              road_tracks="independent")
    n, est, _, m = _sample_coherence(apart)
    band = (n > 0.02) & (n < 1.0)
    assert np.all(abs(est[band]) < 4.5 / math.sqrt(2 * m))


def test_rear_corners_see_the_same_tracks_a_wheelbase_later():
    road = Road.iso8608_class("C")
    system = build_model(CAR, DAMPER, road, SPEED)
    profile = synthesize_tracks(road, length=400.0, spacing=0.01, seed=4,
                                track_width=CAR.track_front)
    rows = delayed_tracks(system, profile)
    shift = int(round((CAR.a + CAR.b) / profile.spacing))
    assert shift == 270
    assert np.array_equal(rows[0], profile.track(0)) and np.array_equal(rows[1], profile.track(1))
    assert np.array_equal(rows[2], np.roll(profile.track(0), shift))
    assert np.array_equal(rows[3], np.roll(profile.track(1), shift))


def test_response_does_not_depend_on_the_input_cutoff():
    """The corner-input model's ω0 only carries the displacement into the model: two values
    give the same car response to round-off; a symmetric car on identical tracks does not
    roll."""
    road = Road.iso8608_class("C")
    car = dataclasses.replace(CAR, road_tracks="correlated")
    system = build_model(car, DAMPER, road, SPEED)
    profile = synthesize_tracks(road, length=SPEED * 10.0, spacing=SPEED / 200.0, seed=2,
                                track_width=car.track_front, road_tracks="correlated")
    records = delayed_tracks(system, profile)
    runs = [simulate_profile(corner_input_model(system, cutoff=w0), records, fs=200.0,
                             periodic=True) for w0 in (0.05, 2.0)]
    assert runs[0].system.noise.channels == tuple(f"{c}.w" for c in CAR.corner_names)
    for name in ("front_left.stroke", "rear_right.tyre_deflection", "body_acceleration"):
        a, b = runs[0].output(name), runs[1].output(name)
        assert np.max(abs(a - b)) <= 1e-8 * np.max(abs(a))
    assert np.allclose(runs[0].road_displacement_of("rear_left"), records[2], atol=0)
    roll = runs[0].output("roll_acceleration")
    assert np.max(abs(roll)) <= 1e-9 * np.max(abs(runs[0].output("pitch_acceleration")))


def test_one_track_profile_is_refused():
    road = Road.iso8608_class("C")
    system = build_model(CAR, DAMPER, road, SPEED)
    single = synthesize_profile(road, length=100.0, spacing=0.1, seed=1)
    with pytest.raises(ParameterError, match="two tracks.*synthesize_tracks"):
        simulate_road(system, single)


def test_cli_simulate_full_car_profile(capsys):
    assert main(["simulate", "--vehicle", "zuo2013-full-car", "--road", "C", "--speed-mph",
                 "60", "--duration", "20", "--fs", "200", "--json", "--quiet"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["input"] == "profile"
    assert res["profile"]["road_tracks"] == "isotropic" and res["profile"]["tracks"] == 2
    assert res["profile"]["track_width_m"] == CAR.track_front
    row = res["indices"]["roll_accel_rms_rad_s2"]
    assert row["h2"] > 0 and abs(row["time_average"] - row["h2"]) < 0.3 * row["h2"]
