"""Tests of regenopt.profile: road synthesis against its target PSD and the q convention."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from regenopt.errors import ParameterError
from regenopt.profile import elevation_along, slope_intensity, spatial_psd, synthesize_profile
from regenopt.road import ISO8608_N0, Road


def expected_segment_periodogram(profile, nperseg):
    """Exact expectation of a Hann-windowed segment periodogram of ``profile``.

    The profile is a sum of harmonics at n_j = j/L with power G(n_j)/L each and independent
    uniform phases, so E|X(f)|² = sum_j (G_j/L)/2 (|W(f - n_j)|² + |W(f + n_j)|²) exactly
    (W = DFT of the window); the circular correlation over j is done by FFT on the profile's
    own frequency grid. This is the target including window leakage (no approximation).
    """
    N, dx = profile.n_samples, profile.spacing
    L = N * dx
    w = scipy.signal.get_window("hann", nperseg)
    Wfine = np.abs(np.fft.fft(w, n=N)) ** 2                    # |W(i/L)|², i = 0..N-1
    n = np.fft.rfftfreq(N, d=dx)
    g = np.zeros_like(n)
    g[1:] = profile.target_psd(n[1:])
    if N % 2 == 0:
        g[-1] = 0.0                                             # no Nyquist harmonic
    G = np.zeros(N)                                             # two-sided: G at +n_j and -n_j
    G[: len(n)] = g
    j = np.arange(1, len(n))
    G[N - j] = g[j]
    S = np.fft.ifft(np.fft.fft(G) * np.fft.fft(Wfine)).real     # sum_j G_j |W(i - j)|²
    assert N % nperseg == 0, "segment frequencies must lie on the profile's grid"
    K = N // nperseg                                            # segment bins on the fine grid
    bins = np.arange(nperseg // 2 + 1) * K
    # one-sided density: 2 * dx / sum(w²) * (1/L) * (1/2) * sum_j ...
    return np.fft.rfftfreq(nperseg, d=dx), dx * S[bins] / (L * np.sum(w * w))


def octave_test(profile, nperseg=800, factor=1.0):
    """z-scores of the mean segment periodogram against its exact expectation, per octave.

    Segments do not overlap; the standard error of each octave's mean comes from the scatter
    of the segments themselves (not assumed).
    """
    f, P = scipy.signal.spectrogram(profile.track(0), fs=1.0 / profile.spacing, window="hann",
                                    nperseg=nperseg, noverlap=0, detrend=False,
                                    scaling="density", mode="psd")[0:3:2]
    f2, target = expected_segment_periodogram(profile, nperseg)
    assert np.allclose(f, f2)
    z = []
    lo = 4 * f[1]
    while 2 * lo <= f[-1]:
        band = (f >= lo) & (f < 2 * lo)
        per_segment = P[band].mean(axis=0)                    # one value per segment
        se = per_segment.std(ddof=1) / math.sqrt(per_segment.size)
        z.append((per_segment.mean() - factor * target[band].mean()) / se)
        lo *= 2
    return np.array(z)


@pytest.mark.parametrize("road", [Road.iso8608_class("C"), Road.zuo2013(64e-7),
                                  Road.iso8608(1e-4, cutoff=2.0)])
def test_spectrum_matches_target_within_computed_error(road):
    prof = synthesize_profile(road, length=2.0e4, spacing=0.05, seed=11, speed=20.0)
    z = octave_test(prof)
    # Bonferroni over the octaves, family-wise 1 %: two-sided normal quantile
    limit = scipy.stats.norm.ppf(1 - 0.005 / len(z))
    assert np.all(np.abs(z) < limit), z


def test_spectral_test_can_fail():
    """A 10 % PSD error (a 5 % amplitude error) is detected by the same test."""
    prof = synthesize_profile(Road.iso8608_class("C"), length=2.0e4, spacing=0.05, seed=11)
    z = octave_test(prof, factor=1.10)
    assert np.max(np.abs(z)) > scipy.stats.norm.ppf(1 - 0.005 / len(z))


def test_mean_square_is_the_sum_of_the_harmonics_exactly():
    """Parseval: over one period, mean(x²) = sum_k A_k²/2 = sum_k G(n_k)/L (no randomness)."""
    road = Road.iso8608_class("D")
    prof = synthesize_profile(road, length=1000.0, spacing=0.1, seed=4)
    n = np.fft.rfftfreq(prof.n_samples, d=prof.spacing)[1:-1]
    assert np.mean(prof.track(0) ** 2) == pytest.approx(np.sum(spatial_psd(road, n)) / 1000.0,
                                                        rel=1e-12)


def test_psd_follows_from_the_q_owner():
    """G(n) = 2 (q/V)/(2 pi n)^2: ISO 8608 gives Gd(n0) (n/n0)^-2, zuo2013 gives Gr/(pi n²)."""
    iso = Road.iso8608(256e-6)
    assert spatial_psd(iso, ISO8608_N0) == pytest.approx(256e-6, rel=1e-14)
    assert spatial_psd(iso, 0.4) == pytest.approx(256e-6 * (0.4 / 0.1) ** -2, rel=1e-14)
    zuo = Road.zuo2013(64e-7)
    assert spatial_psd(zuo, 0.3) == pytest.approx(64e-7 / (math.pi * 0.3**2), rel=1e-14)
    # slope intensity q/V is the same at every speed
    for v in (5.0, 30.0):
        assert slope_intensity(zuo) == pytest.approx(zuo.intensity(v) / v, rel=1e-14)


def test_seed_reproduces_and_differs():
    road = Road.iso8608_class("B")
    a = synthesize_profile(road, length=500.0, spacing=0.1, seed=7).elevation
    b = synthesize_profile(road, length=500.0, spacing=0.1, seed=7).elevation
    c = synthesize_profile(road, length=500.0, spacing=0.1, seed=8).elevation
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_track_coherence():
    """Track 1 = gamma X0 + sqrt(1-gamma²) X1': its correlation with track 0 is gamma, within
    the exact standard deviation sqrt((1-gamma²) sum w_k² / (2 (sum w_k)²)), w_k = G(n_k)."""
    gamma = 0.6
    road = Road.iso8608_class("C")
    band = (0.5, 5.0)
    prof = synthesize_profile(road, length=5000.0, spacing=0.05, seed=3, tracks=2,
                              coherence=gamma, band=band)
    x0, x1 = prof.track(0), prof.track(1)
    assert np.mean(x1**2) == pytest.approx(np.mean(x0**2), rel=0.1)
    rho = np.mean(x0 * x1) / np.mean(x0**2)
    n = np.fft.rfftfreq(prof.n_samples, d=prof.spacing)
    w = spatial_psd(road, n[(n >= band[0]) & (n <= band[1])])
    sd = math.sqrt((1 - gamma**2) * np.sum(w**2) / (2 * np.sum(w) ** 2))
    assert abs(rho - gamma) < 4 * sd
    same = synthesize_profile(road, length=500.0, spacing=0.1, seed=3, tracks=2, coherence=1.0)
    assert np.allclose(same.track(0), same.track(1), atol=1e-15)


def test_front_rear_delay_is_exact():
    prof = synthesize_profile(Road.iso8608_class("C"), length=200.0, spacing=0.05, seed=2)
    assert np.allclose(prof.delayed(2.5), np.roll(prof.track(0), 50), atol=1e-14)
    assert np.allclose(prof.delayed(prof.length), prof.track(0), atol=1e-14)
    half = prof.delayed(0.025)                          # between samples: band-limited shift
    assert np.mean(half**2) == pytest.approx(np.mean(prof.track(0) ** 2), rel=1e-12)


def test_speed_trace_sampling():
    prof = synthesize_profile(Road.iso8608_class("C"), length=200.0, spacing=0.05, seed=2)
    t, x = prof.at_speed(10.0)
    assert np.allclose(elevation_along(prof, t, 10.0), x, atol=1e-15)
    # standing still keeps the elevation; a speed ramp reaches s = a t²/2
    tt = np.linspace(0.0, 4.0, 401)
    assert np.allclose(prof.along(tt, np.zeros_like(tt)), x[0])
    s_end = 0.5 * 2.0 * 4.0**2
    assert prof.along(tt, 2.0 * tt)[-1] == pytest.approx(np.interp(s_end, prof.distance, x),
                                                         abs=1e-12)


def test_errors_name_the_problem():
    with pytest.raises(ParameterError, match="temporal corner"):
        synthesize_profile(Road.iso8608(1e-4, cutoff=1.0), length=100.0, spacing=0.1, seed=1)
    with pytest.raises(ParameterError, match="coherence"):
        synthesize_profile(Road.iso8608(1e-4), length=100.0, spacing=0.1, seed=1, tracks=2,
                           coherence=1.5)
    with pytest.raises(ParameterError, match=">= 16 samples"):
        synthesize_profile(Road.iso8608(1e-4), length=1.0, spacing=0.1, seed=1)
    with pytest.raises(ParameterError, match="spacing"):
        synthesize_profile(Road.iso8608(1e-4), length=1.0, spacing=-0.1, seed=1)
    prof = synthesize_profile(Road.iso8608(1e-4), length=100.0, spacing=0.1, seed=1)
    with pytest.raises(ParameterError, match="speed must be finite and >= 0"):
        prof.along([0.0, 1.0], [1.0, -1.0])
