"""Road profile synthesis: ISO 8608 (or seed-convention) profiles by inverse FFT.

A :class:`~regenopt.road.Road` owns the intensity q of the white road velocity,
E[ẋ0(t) ẋ0(t+τ)] = q δ(τ) at speed V (:meth:`Road.intensity`). The elevation profile x0(s) of
distance s is synthesised from the displacement PSD that this q implies, so a profile and the H2
analysis of the same road can never disagree about the convention.

Notes
-----
With ẋ0 = V dx0/ds, the road slope x0'(s) is white in space with intensity
q/V [m] (independent of V because q ∝ V), i.e. a one-sided spatial displacement PSD

    G(n) = 2 (q/V) / ((2π n)² + κ0²)   [m^3],   κ0 = ω0/V [rad/m],

with n [cycle/m] and ω0 the road cutoff [rad/s] (κ0 = 0 without a cutoff). For the ``iso8608``
convention this is exactly Gd(n0) (n/n0)^-2; for ``zuo2013`` it is Gr/(π n²) (the paper's q is π
times smaller than its written PSD, see :mod:`regenopt.road`). The slope intensity is taken
from :meth:`Road.intensity` itself, never re-derived here.

The profile of length L = N Δ is the sum of N/2 - 1 harmonics at n_k = k/L, amplitude
A_k = √(2 G(n_k)/L) and independent uniform random phases (Shinozuka's spectral representation),
evaluated by one inverse real FFT in O(N log N). Its mean power in every FFT bin is the target
exactly; it is periodic with period L and has no content at n = 0 or at Nyquist.

A left and a right track (:func:`synthesize_tracks`) are a common and a difference track of
independent phases, left = c + d, right = c - d, with the PSDs G(1 ± ρ)/2 and ρ(n) the
coherence that the H2 model of :mod:`regenopt.tracks` realises, so the two agree exactly.

Examples
--------
>>> from regenopt.road import Road
>>> from regenopt.profile import synthesize_profile
>>> prof = synthesize_profile(Road.iso8608_class("C"), length=1000.0, spacing=0.05, seed=1)
>>> prof.elevation.shape, prof.spacing
((1, 20000), 0.05)
>>> float(round(prof.target_psd(0.1), 9))        # Gd(n0) of class C [m^3]
0.000256
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .errors import ParameterError
from .params import check_number
from .road import Road

__all__ = [
    "RoadProfile",
    "synthesize_profile",
    "synthesize_tracks",
    "TRACK_ROWS",
    "spatial_psd",
    "slope_intensity",
    "elevation_along",
    "check_seed",
]

#: Row of each side's track in a left/right profile (:func:`synthesize_tracks`).
TRACK_ROWS = {"left": 0, "right": 1}

#: Speed at which the (speed-proportional) road intensity is read [m/s]; q/V is the same at any.
_REFERENCE_SPEED = 1.0


def check_seed(seed: Any) -> int | None:
    """``seed`` if it is None or an integer >= 0 (for :func:`numpy.random.default_rng`)."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ParameterError(f"seed must be an integer >= 0 or None; got {seed!r}")
    return int(seed)


def slope_intensity(road: Road) -> float:
    """Intensity of the white spatial road slope dx0/ds [m], q(V)/V from :meth:`Road.intensity`.

    Examples
    --------
    >>> round(slope_intensity(Road.iso8608(1e-4)), 12)     # 2 pi^2 Gd(n0) n0^2
    1.9739209e-05
    """
    return road.intensity(_REFERENCE_SPEED) / _REFERENCE_SPEED


def spatial_psd(road: Road, n: Any, *, speed: float | None = None) -> np.ndarray:
    """One-sided spatial displacement PSD G(n) [m^3] implied by ``road``'s intensity q.

    Parameters
    ----------
    road : Road
    n : array_like
        Spatial frequency [cycle/m], > 0.
    speed : float, optional
        Vehicle speed [m/s]; needed only when the road has a cutoff ω0 (a temporal corner
        frequency, which sits at ω0/V [rad/m] in space).

    Returns
    -------
    numpy.ndarray
        G(n) = 2 (q/V) / ((2π n)² + (ω0/V)²) [m^3].
    """
    n = np.asarray(n, dtype=float)
    kappa0 = _spatial_cutoff(road, speed)
    with np.errstate(divide="ignore"):
        return 2.0 * slope_intensity(road) / ((2.0 * np.pi * n) ** 2 + kappa0**2)


def _spatial_cutoff(road: Road, speed: float | None) -> float:
    if road.cutoff == 0.0:
        return 0.0
    if speed is None:
        raise ParameterError(
            f"road cutoff omega0 = {road.cutoff:g} rad/s is a temporal corner: give the speed "
            "[m/s] the profile is meant for (its spatial corner is omega0/V)"
        )
    v = check_number("speed", speed, unit="m/s", description="vehicle speed", positive=True)
    return road.cutoff / v


@dataclass(frozen=True)
class RoadProfile:
    """A synthesised road elevation profile on a uniform distance grid.

    Attributes
    ----------
    elevation : numpy.ndarray
        Elevation x0 [m], shape (tracks, N); row k is track k.
    spacing : float
        Distance between samples Δ [m].
    road : Road
        The road whose PSD was synthesised.
    seed : int or None
        Seed of the :class:`numpy.random.Generator` (reproducible when not None).
    speed : float or None
        Speed [m/s] the cutoff was placed for (None without a cutoff).
    coherence : float or None
        Coherence between tracks when it is a constant (None if it was a function).
    road_tracks : str or None
        Left/right track model of a :func:`synthesize_tracks` profile
        (:data:`regenopt.tracks.TRACK_MODELS`; rows :data:`TRACK_ROWS`), None otherwise.
    track_width : float or None
        Distance B between the left and the right track [m] (with ``road_tracks``).
    """

    elevation: np.ndarray
    spacing: float
    road: Road
    seed: int | None
    speed: float | None = None
    coherence: float | None = None
    road_tracks: str | None = None
    track_width: float | None = None

    @property
    def n_samples(self) -> int:
        """Number of samples N per track."""
        return int(self.elevation.shape[1])

    @property
    def length(self) -> float:
        """Length L = N Δ of one period of the profile [m]."""
        return self.n_samples * self.spacing

    @property
    def distance(self) -> np.ndarray:
        """Distance of each sample s_j = j Δ [m]."""
        return np.arange(self.n_samples) * self.spacing

    def track(self, k: int = 0) -> np.ndarray:
        """Elevation of track ``k`` [m]."""
        return self.elevation[k]

    def describe(self) -> dict[str, Any]:
        """Provenance of the profile for result files (road, grid, seed, method)."""
        return {
            "road": self.road.describe(),
            "length_m": self.length,
            "spacing_m": self.spacing,
            "tracks": int(self.elevation.shape[0]),
            "seed": self.seed,
            "coherence": self.coherence,
            "road_tracks": self.road_tracks,
            "track_width_m": self.track_width,
            "cutoff_speed_m_s": self.speed,
            "slope_intensity_m": slope_intensity(self.road),
            "method": "inverse real FFT; amplitudes sqrt(2 G(n_k)/L), uniform random phases "
                      "(numpy.random.default_rng(seed))"
                      + ("" if self.road_tracks is None else
                         "; left = c + d, right = c - d, c and d of PSDs G(1 +/- rho)/2, rho = "
                         "regenopt.tracks.model_coherence(road_tracks, 2 pi n B)"),
        }

    def target_psd(self, n: Any) -> np.ndarray:
        """Target one-sided PSD G(n) [m^3] of every track (see :func:`spatial_psd`)."""
        return spatial_psd(self.road, n, speed=self.speed)

    def delayed(self, distance: float, track: int = 0) -> np.ndarray:
        """Track ``track`` as seen ``distance`` [m] later, x0(s - distance), exactly.

        The shift is a phase rotation of every harmonic, so it is exact for any distance
        (not only multiples of Δ): e.g. the rear wheel on the front wheel's track is
        ``profile.delayed(wheelbase)``; at speed V the delay in time is wheelbase/V.
        """
        d = check_number("distance", distance, unit="m", description="delay distance")
        n = np.fft.rfftfreq(self.n_samples, d=self.spacing)
        return np.fft.irfft(np.fft.rfft(self.track(track)) * np.exp(-2j * np.pi * n * d),
                            n=self.n_samples)

    def at_speed(self, speed: float, track: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Time and elevation when driven at constant ``speed`` [m/s]: (t [s], x0 [m]).

        The time step is Δ/V (one sample per profile point, no interpolation).
        """
        v = check_number("speed", speed, unit="m/s", description="vehicle speed", positive=True)
        return np.arange(self.n_samples) * (self.spacing / v), self.track(track).copy()

    def along(self, time: Any, speed: Any, track: int = 0) -> np.ndarray:
        """Elevation [m] at ``time`` [s] when driven along the speed trace ``speed`` [m/s].

        See :func:`elevation_along`.
        """
        return elevation_along(self, time, speed, track=track)


def elevation_along(profile: RoadProfile, time: Any, speed: Any, *, track: int = 0
                    ) -> np.ndarray:
    """Elevation [m] met at the samples of a speed trace.

    Distance is s(t) = ∫ V dt (trapezoidal rule, s(t_0) = 0); the elevation between profile
    samples is interpolated linearly (the first-order hold the simulation assumes), and the
    profile repeats with its period L.

    Parameters
    ----------
    profile : RoadProfile
    time : array_like
        Increasing sample times [s], shape (K,).
    speed : array_like
        Speed [m/s] at those times, >= 0, shape (K,) (or a scalar).
    track : int

    Returns
    -------
    numpy.ndarray
        Elevation x0(s(t_k)) [m], shape (K,).
    """
    t = np.asarray(time, dtype=float)
    v = np.broadcast_to(np.asarray(speed, dtype=float), t.shape)
    if t.ndim != 1 or t.size < 2:
        raise ParameterError(f"time must be a 1-D array of >= 2 samples [s]; got shape {t.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise ParameterError("time must be finite and strictly increasing [s]")
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        k = int(np.flatnonzero(~(np.isfinite(v) & (v >= 0)))[0])
        raise ParameterError(f"speed must be finite and >= 0 [m/s]; got {v[k]!r} at sample {k}")
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    x = profile.track(track)
    grid = s / profile.spacing
    j = np.floor(grid).astype(np.int64)
    frac = grid - j
    j %= profile.n_samples
    return (1.0 - frac) * x[j] + frac * x[(j + 1) % profile.n_samples]


def synthesize_profile(
    road: Road,
    *,
    length: float,
    spacing: float,
    seed: int | None,
    speed: float | None = None,
    tracks: int = 1,
    coherence: float | Callable[[np.ndarray], np.ndarray] = 0.0,
    band: tuple[float, float] | None = None,
) -> RoadProfile:
    """Synthesise a random road profile of ``road``'s PSD by inverse FFT with random phases.

    Parameters
    ----------
    road : Road
        Roughness and convention; the PSD follows from :meth:`Road.intensity`.
    length : float
        Profile length [m] (rounded to a whole number N = round(length/spacing) of samples).
    spacing : float
        Sample spacing Δ [m]; the highest frequency is 1/(2Δ) [cycle/m].
    seed : int or None
        Seed of :func:`numpy.random.default_rng`; give an int for a reproducible profile.
    speed : float, optional
        Speed [m/s] for which a road cutoff ω0 is placed (required only if ``road.cutoff`` > 0).
    tracks : int
        Number of parallel tracks (e.g. 2 for left/right), default 1.
    coherence : float or callable
        Coherence γ between track 0 and every other track, constant in [0, 1] or a function
        γ(n) of the spatial frequency [cycle/m]: track k has the spectrum
        γ X_0 + √(1 - γ²) X_k' with X_k' of independent phases, so each track keeps the
        target PSD and the cross-PSD is γ G(n). 0 = independent, 1 = identical tracks.
    band : (n_min, n_max), optional
        Keep only harmonics with n_min <= n <= n_max [cycle/m] (e.g. ISO 8608's
        0.011-2.83 cycle/m); default all bins from 1/L to 1/(2Δ).

    Returns
    -------
    RoadProfile

    Raises
    ------
    ParameterError
        For a non-positive length or spacing, fewer than 16 samples, a cutoff road without
        speed, or a coherence outside [0, 1].
    """
    if isinstance(tracks, bool) or not isinstance(tracks, int | np.integer) or tracks < 1:
        raise ParameterError(f"tracks must be an integer >= 1; got {tracks!r}")
    spacing, n_samples, n, coefficient = _harmonics(road, length, spacing, speed, band)
    rng = np.random.default_rng(check_seed(seed))
    phases = rng.uniform(0.0, 2.0 * np.pi, size=(tracks, len(n)))
    independent = coefficient * np.exp(1j * phases)
    if callable(coherence):
        gamma = np.broadcast_to(np.asarray(coherence(n), dtype=float), n.shape)
        const = None
    else:
        const = check_number("coherence", coherence, unit="-", description="track coherence")
        gamma = np.full_like(n, const)
    if np.any(~np.isfinite(gamma)) or np.any((gamma < 0) | (gamma > 1)):
        raise ParameterError("coherence must lie in [0, 1] at every frequency")
    spectrum = independent.copy()
    spectrum[1:] = gamma * independent[0] + np.sqrt(1.0 - gamma**2) * independent[1:]
    elevation = np.fft.irfft(spectrum, n=n_samples, axis=1)
    return RoadProfile(elevation=elevation, spacing=spacing, road=road, seed=seed,
                       speed=speed if road.cutoff > 0 else None, coherence=const)


def synthesize_tracks(
    road: Road,
    *,
    length: float,
    spacing: float,
    seed: int | None,
    track_width: float,
    road_tracks: str = "isotropic",
    speed: float | None = None,
    band: tuple[float, float] | None = None,
) -> RoadProfile:
    """Synthesise a left and a right track of ``road``'s PSD with the coherence of a model.

    The construction of :mod:`regenopt.tracks` in space: a common track c and a difference
    track d of independent random phases with the one-sided PSDs G(n)(1 + ρ)/2 and
    G(n)(1 - ρ)/2, and

        left = c + d,   right = c - d,

    so each track has the PSD G(n) of :func:`spatial_psd` and their cross-spectrum is
    ρ(n) G(n), real. ρ is :func:`regenopt.tracks.model_coherence` of ``road_tracks`` at
    x = 2π n B, the very function the H2 model realises (for ``"isotropic"`` the rational
    1/(1 + (x/x_c)²), not the published x K1(x) it approximates), so the profile and the H2
    analysis of the same model agree exactly. ``"correlated"`` gives two identical tracks,
    ``"independent"`` two independent ones.

    Parameters
    ----------
    road : Road
        Roughness and convention (as :func:`synthesize_profile`).
    length, spacing : float
        Profile length and sample spacing Δ [m].
    seed : int or None
        Seed of :func:`numpy.random.default_rng` (the phases of c, then of d).
    track_width : float
        Distance B between the tracks [m] (the model uses the front track width).
    road_tracks : {"isotropic", "correlated", "independent"}
        The left/right model of :data:`regenopt.tracks.TRACK_MODELS`.
    speed : float, optional
        Speed [m/s] for which a road cutoff ω0 is placed (required only with a cutoff).
    band : (n_min, n_max), optional
        Harmonics kept [cycle/m] (as :func:`synthesize_profile`).

    Returns
    -------
    RoadProfile
        Two rows, :data:`TRACK_ROWS` (left 0, right 1). The rear wheels of a vehicle see the
        same two tracks a wheelbase later (:meth:`RoadProfile.delayed`,
        :func:`regenopt.simulate.delayed_tracks`).

    Examples
    --------
    >>> prof = synthesize_tracks(Road.iso8608_class("C"), length=500.0, spacing=0.05, seed=1,
    ...                          track_width=1.5, road_tracks="correlated")
    >>> prof.elevation.shape, bool(np.array_equal(prof.track(0), prof.track(1)))
    ((2, 10000), True)
    """
    from .tracks import check_track_model, model_coherence

    model = check_track_model(road_tracks)
    width = check_number("track_width", track_width, unit="m", description="track distance",
                         positive=True)
    spacing, n_samples, n, coefficient = _harmonics(road, length, spacing, speed, band)
    rho = model_coherence(model, 2.0 * np.pi * n * width)
    rng = np.random.default_rng(check_seed(seed))
    phases = np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, size=(2, len(n))))
    common = coefficient * np.sqrt(0.5 * (1.0 + rho)) * phases[0]
    difference = coefficient * np.sqrt(0.5 * (1.0 - rho)) * phases[1]
    elevation = np.fft.irfft(np.vstack([common + difference, common - difference]),
                             n=n_samples, axis=1)
    return RoadProfile(elevation=elevation, spacing=spacing, road=road, seed=seed,
                       speed=speed if road.cutoff > 0 else None, road_tracks=model,
                       track_width=width)


def _harmonics(road: Road, length: float, spacing: float, speed: float | None,
               band: tuple[float, float] | None
               ) -> tuple[float, int, np.ndarray, np.ndarray]:
    """The checked spacing Δ [m], samples N, the FFT bins n_k [cycle/m] and the inverse-rFFT
    coefficient of each bin.

    The coefficient is (N/2) A_k with A_k = √(2 G(n_k)/L) (irfft scales a bin by 2/N); zero
    at n = 0, at Nyquist (no random phase there) and outside ``band``.
    """
    length = check_number("length", length, unit="m", description="profile length", positive=True)
    spacing = check_number("spacing", spacing, unit="m", description="sample spacing",
                           positive=True)
    n_samples = int(round(length / spacing))
    if n_samples < 16:
        raise ParameterError(
            f"profile needs >= 16 samples; length/spacing = {length:g}/{spacing:g} gives "
            f"{n_samples}"
        )
    n = np.fft.rfftfreq(n_samples, d=spacing)
    psd = np.zeros_like(n)
    psd[1:] = spatial_psd(road, n[1:], speed=speed)
    if n_samples % 2 == 0:
        psd[-1] = 0.0  # the Nyquist bin cannot carry a random phase
    if band is not None:
        lo, hi = (check_number(name, b, unit="cycle/m", description="band edge", nonnegative=True)
                  for name, b in zip(("band[0]", "band[1]"), band))
        if not lo < hi:
            raise ParameterError(f"band must be (n_min, n_max) with n_min < n_max; got {band!r}")
        psd[(n < lo) | (n > hi)] = 0.0
    # harmonic amplitude A_k = sqrt(2 G(n_k) Δn) with Δn = 1/L; irfft scales a bin by 2/N
    return spacing, n_samples, n, 0.5 * n_samples * np.sqrt(2.0 * psd / (n_samples * spacing))
