"""Time-domain simulation of the model by exact discretisation, and its statistics.

The simulated model is THE model of :func:`regenopt.model.build_model`; nothing here writes
a matrix of its own. Two inputs are supported, each discretised exactly (never Euler):

white road velocity (:func:`simulate_white`)
    w is white of intensity q. Over one step h the state moves as
    x[k+1] = Φ x[k] + ε[k], Φ = e^{Ah}, with ε[k] Gaussian, independent, of covariance
    Qd = ∫₀ʰ e^{Aτ} q B Bᵀ e^{Aᵀτ} dτ (Van Loan's block exponential). The first state is drawn
    from the stationary covariance X of :func:`regenopt.h2.covariance`, so the sampled
    process is stationary from the first sample and has exactly the continuous covariance at
    every sample time — for any step h (the step only sets which times are sampled).
sampled road profile (:func:`simulate_profile`, :func:`simulate_road`)
    The road displacement x0 is known at the samples; between samples it is interpolated
    linearly (first-order hold on displacement), which is a zero-order hold on the road
    velocity ẋ0 = (x0[k+1] - x0[k])/h. That is the natural reconstruction of a displacement
    record and it keeps x0 continuous (a zero-order hold on displacement would put Dirac
    impulses into ẋ0). With a road cutoff state the model's input is w = ẋ0 + ω0 x0, which is
    then linear within each step; both parts are integrated exactly with one block exponential
    (Γ0 for the constant part, Γ1 for the ramp).

Several noise channels (the half car: ``front.w``, ``rear.w``, the rear the front's source
delayed by τ = (a + b)/V, see :class:`regenopt.model.NoiseInputs`) are simulated channel by
channel, never through ``B[:, 0]`` alone:

profile input
    Every wheel drives the same synthesised profile; the rear wheel meets the road a + b behind
    the front, so its record is the profile sampled at x − (a + b) (:func:`delayed_tracks`;
    the synthesised profile is periodic, so that point exists on the same road). The
    first-order hold applies per channel: each channel's displacement is interpolated linearly
    between its own samples and enters through its own Γ0, Γ1 columns. When a + b is a whole
    number of samples (2.7 m at 1 cm), the rear's held input is exactly the front's delayed by
    τ; otherwise the rear samples are the exact band-limited shift and the rear's own hold
    interpolates them.
white input
    The rear input is exactly the front's delayed, when τ is a whole number N of steps
    (:func:`delay_steps`): the per-step increments of all channels are drawn jointly
    (Van Loan on the block-diagonal system) and the rear's enters N steps later; the initial
    state is drawn jointly with the front's road of the last τ still to come at the rear. A
    delay that is not a whole number of steps is refused with the nearest admissible sampling
    frequencies (see :func:`simulate_white` for why a one-input Van Loan form cannot do it).

The recursion runs in the complex Schur basis of Φ (unitary, so well conditioned): the state
equation becomes triangular and each coordinate is one first-order recursion evaluated by
:func:`scipy.signal.lfilter`, in chunks of time — no Python loop over steps.

A controlled transducer (:func:`simulate_controlled`, docs/controlled.md) has its load R_e(t)
set every step by a control law (:mod:`regenopt.control_laws`) and held over the step: each
step is then the exact discretisation of the passive model at that load, and the recursion
with the law in the loop is one compiled function (:mod:`regenopt._modulated`, the [fast]
extra). Its indices come from the exact means over each step (:class:`ControlledSimulation`).

Indices are computed as the engine computes them: the time averages of the products y_i y_j
of the model's outputs (y = C x + D w through the model's own C and D rows) are handed to
:func:`regenopt.h2.indices_from_covariance` (with the outputs as the "states"), so the
combination of mean squares and mean products into RMS values, powers and efficiency is the
one written in :mod:`regenopt.h2`. Confidence intervals are batch means (see :meth:`Simulation.confidence`).

Examples
--------
>>> import regenopt as ro
>>> from regenopt.simulate import simulate_white
>>> car = ro.get_vehicle("zuo2013-midsize")
>>> system = ro.build_model(car, ro.ViscousDamper(c=1388.0), ro.Road.zuo2013(64e-7),
...                         ro.mph(60), weighting=None)
>>> sim = simulate_white(system, duration=200.0, fs=200.0, seed=1)
>>> sim.states.shape
(40000, 4)
>>> est, half = sim.confidence()["power_mechanical_W"]
>>> abs(est - ro.evaluate(car, ro.ViscousDamper(c=1388.0), ro.Road.zuo2013(64e-7),
...                       ro.mph(60), weighting=None).power_mechanical_W) < 3 * half
True
"""

from __future__ import annotations

import dataclasses
import functools
import io
import math
import warnings
from dataclasses import dataclass
from typing import Any, Literal, Mapping

import numpy as np
import scipy.linalg
import scipy.signal
import scipy.stats

from .errors import ModelError, ParameterError
from .h2 import covariance, indices_from_covariance
from ._modulated import COMPILED as COMPILED_RECURSION
from .control_laws import ForceLaw, LoadRange
from ._modulated import modulated_recursion
from .lyapunov import _one_blas_thread
from .model import LinearSystem
from .params import check_number
from .profile import RoadProfile, check_seed
from .vehicles import corner_name

__all__ = [
    "Discretisation",
    "discretise",
    "Simulation",
    "simulate_white",
    "simulate_profile",
    "simulate_road",
    "delayed_tracks",
    "ControlledSimulation",
    "simulate_controlled",
    "COMPILED_RECURSION",
    "delay_steps",
    "indices_from_output_moments",
    "batch_means",
    "mean_square_standard_error",
    "LOG_COLUMNS",
    "log_columns",
    "format_log",
    "write_log",
]

#: Steps per chunk of the recursion (bounds the working memory, keeps arrays in cache).
_CHUNK = 1 << 16


@dataclass(frozen=True)
class Discretisation:
    """Exact discrete-time form of a numeric model over one step.

    Attributes
    ----------
    step : float
        Time step h [s].
    Phi : numpy.ndarray
        State transition e^{Ah}, (n, n).
    Gamma0 : numpy.ndarray
        ∫₀ʰ e^{Aσ} dσ B₀ — response to an input constant over the step on the first noise
        channel, (n,).
    Gamma1 : numpy.ndarray
        ∫₀ʰ e^{Aσ} (h - σ) dσ B₀ — response to an input ramp w(τ) = τ over the step on the
        first noise channel, (n,).
    Qd : numpy.ndarray
        Covariance of the state increment over one step for white input of intensity q, (n, n):
        Qd = ∫₀ʰ e^{Aτ} q Q₀ e^{Aᵀτ} dτ (Van Loan), where Q₀ = Σ_{j,l} I_{s_j s_l} B_j B_lᵀ over
        the pairs of noise channels with equal delay. For one channel (the quarter car) it is
        q B Bᵀ; for delayed channels it is the marginal covariance of one step's increment when
        the delays differ by whole steps (the increments of steps a delay apart are then
        correlated: see :func:`simulate_white`).
    Gamma0_channels, Gamma1_channels : numpy.ndarray
        Γ0 and Γ1 of every noise channel, (n, k), columns in ``system.noise.channels`` order.
    """

    step: float
    Phi: np.ndarray
    Gamma0: np.ndarray
    Gamma1: np.ndarray
    Qd: np.ndarray
    Gamma0_channels: np.ndarray | None = None
    Gamma1_channels: np.ndarray | None = None


def _increment_covariance(A: np.ndarray, Q: np.ndarray, h: float) -> np.ndarray:
    """∫₀ʰ e^{Aτ} Q e^{Aᵀτ} dτ by Van Loan on a sub-step and exact doublings.

    Van Loan on a sub-step τ = h / 2^s with |A| τ <= 1: the block exponential holds e^{-A τ},
    whose growth would cost digits for a stiff model (fast electrical pole) over the whole
    step; then s exact doublings Qd(2 τ) = Qd(τ) + Φ(τ) Qd(τ) Φ(τ)ᵀ (sums of positive
    semidefinite terms, no cancellation).
    """
    n = A.shape[0]
    s = max(0, int(math.ceil(math.log2(max(np.linalg.norm(A, 1) * h, 1e-300)))))
    tau = h / 2**s
    vl = np.zeros((2 * n, 2 * n))
    vl[:n, :n] = -A
    vl[:n, n:] = Q
    vl[n:, n:] = A.T
    F = scipy.linalg.expm(vl * tau)
    phi = F[n:, n:].T
    Qd = phi @ F[:n, n:]
    for _ in range(s):
        Qd = Qd + phi @ Qd @ phi.T
        phi = phi @ phi
    return 0.5 * (Qd + Qd.T)


def _noise_columns(system: LinearSystem) -> np.ndarray:
    """The noise columns of B, (n, k), in ``system.noise.channels`` order."""
    return np.asarray(system.B, dtype=float)[:, system.noise_columns]


def _undelayed_intensity(system: LinearSystem) -> np.ndarray:
    """Q₀ = Σ I_{s_j s_l} B_j B_lᵀ over noise-channel pairs of equal delay (unit intensity)."""
    B = _noise_columns(system)
    noise = system.noise
    if B.shape[1] == 1:
        return B @ B.T
    delays = [float(d) for d in noise.delays]
    Q = np.zeros((B.shape[0], B.shape[0]))
    for j in range(B.shape[1]):
        for l in range(B.shape[1]):
            weight = noise.intensity[noise.sources[j]][noise.sources[l]]
            if weight != 0.0 and delays[j] == delays[l]:
                Q += weight * np.outer(B[:, j], B[:, l])
    return Q


def discretise(system: LinearSystem, step: float) -> Discretisation:
    """Exact discretisation of ``system`` (numeric) over ``step`` [s].

    Notes
    -----
    Φ and, for the k noise channels, Γ0 and Γ1 come from one block exponential,
    exp([[A, B_n, 0], [0, 0, I_k], [0, 0, 0]] h) = [[Φ, Γ0, Γ1], [0, I_k, h I_k], [0, 0, I_k]]
    (B_n: the noise columns of B; the deterministic inputs, e.g. an actuator force, are not
    discretised: simulations hold them at zero).
    Qd from Van Loan (1978): exp([[-A, q Q₀], [0, Aᵀ]] τ) = [[·, F12], [0, F22]],
    Φ(τ) = F22ᵀ and Qd(τ) = F22ᵀ F12, on a sub-step τ = h/2^s with ‖A‖₁ τ <= 1, followed by s
    exact doublings Qd(2τ) = Qd(τ) + Φ(τ) Qd(τ) Φ(τ)ᵀ (the block exponential over a long step
    of a stiff model would hold e^{-Aτ} and lose digits to cancellation).

    References
    ----------
    C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE Trans.
    Automatic Control 23(3), 395-404, 1978.
    """
    h = check_number("step", step, unit="s", description="time step", positive=True)
    A = np.asarray(system.A, dtype=float)
    B = _noise_columns(system)
    n, k = A.shape[0], B.shape[1]
    big = np.zeros((n + 2 * k, n + 2 * k))
    big[:n, :n] = A
    big[:n, n:n + k] = B
    big[n:n + k, n + k:] = np.eye(k)
    E = scipy.linalg.expm(big * h)
    Phi = E[:n, :n]
    gamma0, gamma1 = E[:n, n:n + k].copy(), E[:n, n + k:].copy()
    Qd = _increment_covariance(A, float(system.q) * _undelayed_intensity(system), h)
    return Discretisation(step=h, Phi=Phi, Gamma0=gamma0[:, 0].copy(),
                          Gamma1=gamma1[:, 0].copy(), Qd=Qd,
                          Gamma0_channels=gamma0, Gamma1_channels=gamma1)


#: Rows per block of the skinny matrix products of the recursion: every product stays below
#: OpenBLAS's multithreading threshold (M N K <= 262144), because threads gain nothing on such
#: thin products and cost a factor of several when the cores are busy.
_BLOCK = 1024


def _thin_matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b for a tall ``a`` (m, k) and a small ``b`` (k, n), in blocks of rows."""
    out = np.empty((a.shape[0], b.shape[1]), dtype=np.result_type(a, b))
    for r in range(0, a.shape[0], _BLOCK):
        np.matmul(a[r:r + _BLOCK], b, out=out[r:r + _BLOCK])
    return out


def _gram(a: np.ndarray) -> np.ndarray:
    """aᵀ a for a tall ``a``, accumulated over blocks of rows (see :data:`_BLOCK`)."""
    out = np.zeros((a.shape[1], a.shape[1]))
    for r in range(0, a.shape[0], _BLOCK):
        b = a[r:r + _BLOCK]
        out += b.T @ b
    return out


#: Largest condition number of the eigenvector matrix for the modal (diagonal) recursion;
#: beyond it the recursion runs in the (unitary) complex Schur basis instead.
_MODAL_CONDITION_LIMIT = 1e6


def _propagate(Phi: np.ndarray, x0: np.ndarray, G: np.ndarray, drive: Any, n_steps: int
               ) -> np.ndarray:
    """States x[0..K-1] of x[k+1] = Φ x[k] + G e[k], with ``drive(k0, k1)`` -> e[k0:k1].

    ``drive`` returns a real array of shape (G.shape[1], k1 - k0); it is called in order of
    increasing k, so a random generator inside it gives a stream that depends on its seed only.
    The recursion is diagonal in the eigenvector basis of Φ (one first-order
    :func:`scipy.signal.lfilter` per eigenvalue, one per complex-conjugate pair); if that basis is
    ill-conditioned it is triangular in the complex Schur basis instead.
    """
    lam, W = np.linalg.eig(Phi)
    if np.linalg.cond(W) < _MODAL_CONDITION_LIMIT:
        return _propagate_modal(lam, W, x0, G, drive, n_steps)
    return _propagate_schur(Phi, x0, G, drive, n_steps)


def _propagate_modal(lam: np.ndarray, W: np.ndarray, x0: np.ndarray, G: np.ndarray,
                     drive: Any, n_steps: int) -> np.ndarray:
    # keep real eigenvalues and one of each conjugate pair: x = sum Re(c_j w_j y_j)
    keep = np.flatnonzero(lam.imag >= 0.0)
    pair = lam.imag[keep] > 0.0
    Winv = np.linalg.inv(W)[keep]
    weight = np.where(pair, 2.0, 1.0)
    back = W[:, keep] * weight                      # x = Re(back @ y)
    # real form of the back transform on interleaved (Re y, Im y) columns
    back_real = np.empty((2 * len(keep), W.shape[0]))
    back_real[0::2] = back.real.T
    back_real[1::2] = -back.imag.T
    MG = Winv @ G
    MGr, MGi = np.ascontiguousarray(MG.real), np.ascontiguousarray(MG.imag)
    mu = lam[keep]
    y = Winv @ x0.astype(complex)
    n = W.shape[0]
    out = np.empty((n_steps, n))
    k0 = 0
    while k0 < n_steps:
        k1 = min(n_steps, k0 + _CHUNK)
        m = k1 - k0
        e = drive(k0, k1)                           # inputs of steps k0..k1-1
        g = _thin_matmul(e.T, np.vstack([MGr, MGi]).T).T
        gr, gi = g[: len(keep)], g[len(keep):]
        Y = np.empty((m, len(keep)), dtype=complex)
        for j in range(len(keep)):
            if pair[j]:
                u, pole, start = gr[j] + 1j * gi[j], mu[j], y[j]
            else:  # real eigenvalue: a real recursion (half the work)
                u, pole, start = gr[j], mu[j].real, y[j].real
            # Y[k] = state at step k0 + k; the filter gives the state after each input
            z = scipy.signal.lfilter([1.0], [1.0, -pole], u[: m - 1],
                                     zi=[pole * start])[0] if m > 1 else u[:0]
            Y[0, j] = y[j]
            Y[1:, j] = z
            y[j] = mu[j] * Y[-1, j] + u[m - 1]      # state at step k1
        out[k0:k1] = _thin_matmul(Y.view(float), back_real)
        k0 = k1
    return out


def _propagate_schur(Phi: np.ndarray, x0: np.ndarray, G: np.ndarray, drive: Any,
                     n_steps: int) -> np.ndarray:
    T, Z = scipy.linalg.schur(Phi.astype(complex), output="complex")
    n = Phi.shape[0]
    ZG = Z.conj().T @ G
    diag = np.diag(T).copy()
    y = Z.conj().T @ x0.astype(complex)
    out = np.empty((n_steps, n))
    k0 = 0
    while k0 < n_steps:
        k1 = min(n_steps, k0 + _CHUNK)
        m = k1 - k0
        V = ZG @ drive(k0, k1)
        Y = np.empty((n, m), dtype=complex)
        Y[:, 0] = y
        for i in range(n - 1, -1, -1):
            v = V[i, : m - 1]
            if i < n - 1:
                v = v + T[i, i + 1:] @ Y[i + 1:, : m - 1]
            if m > 1:
                Y[i, 1:] = scipy.signal.lfilter([1.0], [1.0, -diag[i]], v,
                                                zi=[diag[i] * y[i]])[0]
        y = T @ Y[:, -1] + V[:, m - 1]
        out[k0:k1] = (Y.T @ Z.T).real
        k0 = k1
    return out


def _sqrt_psd(Q: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """A square root S Sᵀ = Q of a symmetric positive semidefinite matrix, (n, r).

    Directions whose eigenvalue (of Q in the units ``scale``, e.g. the stationary standard
    deviations of the states) is at rounding level, below n·eps of the largest, are left out:
    they are not resolved by the decomposition anyway, and dropping them saves random numbers
    (for a small step Qd has only a few significant directions).
    """
    d = np.ones(Q.shape[0]) if scale is None else np.where(scale > 0, scale, 1.0)
    Qs = 0.5 * (Q + Q.T) / np.outer(d, d)
    w, V = np.linalg.eigh(Qs)
    keep = w > Q.shape[0] * np.finfo(float).eps * max(float(w.max()), 0.0)
    return (d[:, None] * V[:, keep]) * np.sqrt(w[keep])


@dataclass(frozen=True)
class Simulation:
    """A simulated record of a model: states at uniform times and their statistics.

    Attributes
    ----------
    system : LinearSystem
        The model simulated.
    step : float
        Time step h [s].
    states : numpy.ndarray
        State samples x[k] at t = k h, shape (K, n), in the order of ``system.states``.
    input_kind : {"white", "profile"}
        White road velocity or a sampled road displacement.
    road_input : numpy.ndarray or None
        Model input w at the start of each step [m/s] (profile runs only), shape (K,) for a
        model with one noise channel, (K, k) with one column per noise channel
        (``system.noise.channels``, e.g. ``front.w``, ``rear.w``) otherwise.
    road_displacement : numpy.ndarray or None
        Road displacement x0 under each wheel at the samples [m] (profile runs only), shaped
        as ``road_input``.
    seed : int or None
        Seed of the white-noise generator (white runs).
    """

    system: LinearSystem
    step: float
    states: np.ndarray
    input_kind: Literal["white", "profile"]
    road_input: np.ndarray | None = None
    road_displacement: np.ndarray | None = None
    seed: int | None = None

    @property
    def n_samples(self) -> int:
        """Number of samples K."""
        return int(self.states.shape[0])

    @property
    def time(self) -> np.ndarray:
        """Sample times t_k = k h [s]."""
        return np.arange(self.n_samples) * self.step

    @property
    def duration(self) -> float:
        """K h [s]."""
        return self.n_samples * self.step

    def _road_input_columns(self) -> np.ndarray:
        """The model input of every noise channel, (K, k) (profile runs)."""
        w = np.asarray(self.road_input, dtype=float)
        return w[:, None] if w.ndim == 1 else w

    def road_displacement_of(self, corner: str) -> np.ndarray:
        """Road displacement under ``corner``'s wheel [m] (profile runs; ``""`` on the
        quarter car), shape (K,)."""
        if self.road_displacement is None:
            raise ModelError("a white-noise run has no road displacement samples")
        channel = corner_name(corner, "w")
        if channel not in self.system.noise.channels:
            corners = ", ".join(repr(c) for c in self.system.structure.topology.corners)
            raise ParameterError(f"corner {corner!r} is not in this model; corners: {corners}")
        x = np.asarray(self.road_displacement)
        return x if x.ndim == 1 else x[:, self.system.noise.channels.index(channel)]

    def output(self, name: str) -> np.ndarray:
        """Time series of model output ``name`` (unit in :data:`regenopt.model.OUTPUT_UNITS`).

        Raises
        ------
        ModelError
            For an output with direct feed-through of white noise in a white-noise run (its
            samples do not exist: the mean square is infinite).
        """
        k = self.system.output_index(name)
        d = np.asarray(self.system.D, dtype=float)[k, self.system.noise_columns]
        if np.any(d != 0.0) and self.input_kind == "white":
            raise ModelError(
                f"output {name!r} has a direct feed-through of white road velocity: it has "
                "no samples in a white-noise run; simulate a road profile instead"
            )
        return self._output_column(k)

    def _output_column(self, k: int) -> np.ndarray:
        """Samples of output number ``k`` (its white feed-through checked by the caller)."""
        c = np.asarray(self.system.C, dtype=float)[k]
        d = np.asarray(self.system.D, dtype=float)[k, self.system.noise_columns]
        y = self.states @ c
        if np.any(d != 0.0):
            if d.size == 1:
                y = y + float(d[0]) * self.road_input
            else:
                y = y + self._road_input_columns() @ d
        return y

    def outputs(self) -> dict[str, np.ndarray]:
        """Every output that has samples, by name."""
        out = {}
        for name in self.system.outputs:
            try:
                out[name] = self.output(name)
            except ModelError:
                continue
        return out

    def _output_samples(self) -> np.ndarray:
        """Output samples y = C x (+ D w for profile runs), shape (K, n_outputs).

        Outputs without samples (white feed-through in a white run) are zeros here; their
        infinite mean square is restored by :func:`indices_from_output_moments`.
        """
        C = np.asarray(self.system.C, dtype=float)
        Y = _thin_matmul(self.states, C.T)
        if self.input_kind == "profile":
            D = np.asarray(self.system.D, dtype=float)[:, self.system.noise_columns]
            if D.shape[1] == 1:
                Y += np.outer(self.road_input, D[:, 0])
            else:
                Y += _thin_matmul(self._road_input_columns(), D.T)
        return Y

    def output_moments(self, window: int | None = None) -> np.ndarray:
        """Time averages of y yᵀ over consecutive windows of ``window`` samples.

        Returns shape (n_windows, n_outputs, n_outputs) (a trailing partial window is
        dropped); ``window=None`` is the whole record (one window). These second moments of
        the outputs are what :func:`regenopt.h2.indices_from_covariance` combines into the
        indices (mean squares on the diagonal, e.g. E[F v] off it).
        """
        Y = self._output_samples()
        m = self.n_samples if window is None else int(window)
        n_win = self.n_samples // m
        out = np.empty((n_win, Y.shape[1], Y.shape[1]))
        for k in range(n_win):
            block = Y[k * m:(k + 1) * m]
            out[k] = _gram(block) / m
        return out

    def _indices(self, moments: np.ndarray) -> dict[str, float]:
        return indices_from_output_moments(self.system, moments,
                                           white=self.input_kind == "white")

    def time_average(self) -> dict[str, float]:
        """Every index of the engine as a time average over the whole record."""
        return self._indices(self.output_moments()[0])

    def index_series(self, window: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Every index over consecutive windows of ``window`` [s]: (window mid-times, dict).

        A window of one step gives instantaneous values (e.g. the instantaneous powers
        R_e i², c_p v²; an "RMS" over one sample is |y|). The index formulas are those of
        :func:`regenopt.h2.indices_from_covariance`, taken once as a CasADi expression of the
        output moments and evaluated for all windows at once (:class:`regenopt.batch._Replay`),
        so a series of 10⁶ instantaneous values costs about a second.
        """
        m, n_win, mid = self._windows(window)
        Y = self._output_samples()
        compiled = self._index_replay()
        if compiled is None:  # white feed-through: the symbolic path refuses it, loop instead
            rows = []
            for k in range(n_win):
                block = Y[k * m:(k + 1) * m]
                rows.append(self._indices(block.T @ block / m))
            return mid, {key: np.array([r[key] for r in rows]) for key in rows[0]}
        names, pairs, replay = compiled
        Yw = Y[: n_win * m].reshape(n_win, m, Y.shape[1])
        products = np.empty((len(pairs), n_win))
        for j, (a, b) in enumerate(pairs):
            products[j] = np.mean(Yw[:, :, a] * Yw[:, :, b], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            values = replay(products)[0]
        return mid, dict(zip(names, values))

    def _windows(self, window: float) -> tuple[int, int, np.ndarray]:
        """Steps per window, number of windows and their mid-times [s] (``window`` [s])."""
        w = check_number("window", window, unit="s", description="averaging window",
                         positive=True)
        m = max(1, int(round(w / self.step)))
        if m > self.n_samples:
            raise ParameterError(
                f"window {w:g} s is longer than the record ({self.duration:g} s)"
            )
        n_win = self.n_samples // m
        return m, n_win, (np.arange(n_win) + 0.5) * m * self.step

    def _index_replay(self) -> Any:
        """The compiled index formulas of :func:`_compiled_indices` (None: index by index)."""
        return _compiled_indices(self.system, self.input_kind == "white")

    def confidence(self, level: float = 0.95, n_batches: int = 20
                   ) -> dict[str, tuple[float, float]]:
        """Time average and the half-width of its confidence interval, for every index.

        Batch means: the record is cut into ``n_batches`` equal consecutive batches, each
        index is computed on each batch, and the half-width is
        t_{B-1}(1 - (1 - level)/2) · s_B / √B with s_B the standard deviation of the batch
        values (the delta method carries this over to the full-record estimate). Valid when a
        batch is much longer than the correlation time of the signals (check with
        :func:`mean_square_standard_error` for white runs).

        Returns
        -------
        dict
            index name -> (full-record time average, half-width), in the index's unit.
        """
        full = self.time_average()
        if isinstance(n_batches, bool) or not isinstance(n_batches, int) or n_batches < 2:
            raise ParameterError(f"n_batches must be an integer >= 2; got {n_batches!r}")
        rows = [self._indices(mom) for mom in self.output_moments(self.n_samples // n_batches)]
        t = scipy.stats.t.ppf(0.5 + 0.5 * level, len(rows) - 1)
        out = {}
        for key, value in full.items():
            vals = np.array([r[key] for r in rows], dtype=float)
            out[key] = (value, float(t * np.std(vals, ddof=1) / math.sqrt(len(vals))))
        return out


def batch_means(values: np.ndarray, n_batches: int) -> np.ndarray:
    """Means of ``values`` over ``n_batches`` equal consecutive batches (along axis 0).

    A trailing remainder shorter than a batch is dropped.
    """
    values = np.asarray(values, dtype=float)
    size = values.shape[0] // n_batches
    if size < 1:
        raise ParameterError(f"cannot cut {values.shape[0]} samples into {n_batches} batches")
    return values[: size * n_batches].reshape(n_batches, size, *values.shape[1:]).mean(axis=1)


def _output_system(system: LinearSystem, white: bool) -> LinearSystem:
    """The model with its outputs as states (C = I): X is then the output second moment."""
    n_out = len(system.outputs)
    D = np.asarray(system.D, dtype=float)
    return dataclasses.replace(
        system,
        A=np.zeros((n_out, n_out)),
        B=np.zeros((n_out, D.shape[1])),
        C=np.eye(n_out),
        D=D if white else np.zeros_like(D),
        states=tuple(system.outputs),
    )


_COMPILED: dict[tuple[int, bool], Any] = {}


def _compiled_indices(system: LinearSystem, white: bool) -> Any:
    """(index names, output pairs used, replay) for vectorised index series, or None.

    The indices are :func:`indices_from_covariance` of the output proxy system with a symbolic
    moment matrix; only the moments the formulas read (``pairs``) are inputs. None if the
    symbolic path refuses the model (white feed-through).
    """
    key = (id(system), white)
    if key in _COMPILED and _COMPILED[key][0] is system:
        return _COMPILED[key][1]
    import casadi as ca

    from .batch import _Replay

    proxy = _output_system(system, white)
    n = len(system.outputs)
    M = ca.SX.sym("M", n, n)
    sym = 0.5 * (M + M.T)
    proxy = dataclasses.replace(proxy, C=ca.DM.eye(n), D=ca.DM(np.asarray(proxy.D)))
    try:
        values = indices_from_covariance(proxy, sym, backend="casadi")
    except ModelError:
        result = None
    else:
        expr = ca.vertcat(*values.values())
        used = [(i, j) for i in range(n) for j in range(i, n)
                if ca.depends_on(expr, M[i, j]) or ca.depends_on(expr, M[j, i])]
        inputs = ca.vertcat(*[M[i, j] for i, j in used])
        # the symmetrised matrix reads M[i, j] and M[j, i]: give both the same value
        expr = ca.substitute(expr, ca.vec(M), ca.vec(_symmetric_fill(M, used)))
        f = ca.Function("indices", [inputs], [expr])
        result = (list(values), used, _Replay(f))
    if len(_COMPILED) >= 8:  # a small cache: the last few models simulated
        _COMPILED.clear()
    _COMPILED[key] = (system, result)
    return result


def _symmetric_fill(M: Any, used: list[tuple[int, int]]) -> Any:
    """M with M[j, i] replaced by M[i, j] for the used upper-triangle pairs."""
    import casadi as ca

    out = ca.SX(M)
    for i, j in used:
        out[j, i] = M[i, j]
    return out


def indices_from_output_moments(system: LinearSystem, moments: Any, *, white: bool = True
                                ) -> dict[str, float]:
    """Every index from time-averaged output products, by :func:`indices_from_covariance`.

    The model's outputs become the "states" of a proxy system (C = I), whose "covariance" is
    the matrix of time averages of y_i y_j: the combination into RMS values, powers and
    efficiency is then exactly the one written in :mod:`regenopt.h2`.

    Parameters
    ----------
    system : LinearSystem
        The numeric model whose outputs were averaged.
    moments : array_like
        Time averages of y yᵀ, (n_outputs, n_outputs), in the order of ``system.outputs``.
    white : bool
        True for white road input: an output with white feed-through keeps its infinite mean
        square (as in the H2 analysis); False for a band-limited (profile) input.

    Returns
    -------
    dict
        Index name -> value, the keys of :func:`regenopt.h2.indices_from_covariance`.
    """
    M = np.asarray(moments, dtype=float)
    proxy = _output_system(system, white)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        values = indices_from_covariance(proxy, 0.5 * (M + M.T))
    return {k: float(v) for k, v in values.items()}


def mean_square_standard_error(system: LinearSystem, step: float, n_samples: int,
                               output: str, *, max_lag: int | None = None) -> float:
    """Exact standard error of the sample mean of y² over ``n_samples`` stationary samples.

    For the stationary Gaussian sampled process of a white-noise run, with
    R(m) = c Φ^m X cᵀ the autocovariance of y = c x at lag m steps,

        Var(mean y²) = (2/K) [R(0)² + 2 Σ_{m=1}^{K-1} (1 - m/K) R(m)²]

    (Isserlis). Used to check the batch-means intervals.

    Parameters
    ----------
    system : LinearSystem
    step : float
        Sampling step h [s].
    n_samples : int
        Record length K.
    output : str
        Output name (no white feed-through).
    max_lag : int, optional
        Lags beyond it are neglected; default: until |R(m)| < 1e-9 R(0).
    """
    k = system.output_index(output)
    c = np.asarray(system.C, dtype=float)[k]
    X = covariance(system)
    Phi = discretise(system, step).Phi
    K = int(n_samples)
    limit = K - 1 if max_lag is None else min(int(max_lag), K - 1)
    r0 = float(c @ X @ c)
    total = r0 * r0
    P = X @ c
    for m in range(1, limit + 1):
        P = Phi @ P
        rm = float(c @ P)
        total += 2.0 * (1.0 - m / K) * rm * rm
        if max_lag is None and abs(rm) < 1e-9 * r0 and m > 10:
            break
    return math.sqrt(2.0 * total / K)


def _record_length(duration: float, fs: float) -> tuple[float, int]:
    d = check_number("duration", duration, unit="s", description="simulated time", positive=True)
    f = check_number("fs", fs, unit="Hz", description="sampling frequency", positive=True)
    n = int(round(d * f))
    if n < 2:
        raise ParameterError(f"duration x fs must give >= 2 samples; got {d:g} s x {f:g} Hz")
    return 1.0 / f, n


#: Relative tolerance on τ·fs being a whole number of steps (delayed white input).
_WHOLE_STEPS_RTOL = 1e-9


def delay_steps(system: LinearSystem, fs: float) -> tuple[int, ...]:
    """The delay of each noise channel in whole steps of 1/``fs``, or a ParameterError.

    The exact discretisation of a delayed white input (:func:`simulate_white`) needs every
    delay τ_j to be a whole number of steps, τ_j fs = N_j (to a relative 1e-9).

    Raises
    ------
    ParameterError
        Naming the delay, τ·fs, and the nearest sampling frequencies that would do.
    """
    f = check_number("fs", fs, unit="Hz", description="sampling frequency", positive=True)
    out = []
    for channel, delay in zip(system.noise.channels, system.noise.delays):
        tau = float(delay)
        n = tau * f
        whole = round(n)
        if abs(n - whole) > _WHOLE_STEPS_RTOL * max(1.0, n):
            lo, hi = math.floor(n), math.ceil(n)
            options = " or ".join(f"{m / tau:.6g} Hz" for m in (lo, hi) if m > 0)
            raise ParameterError(
                f"white road input with the wheelbase delay needs whole steps: channel "
                f"{channel} is delayed by {tau:.6g} s, i.e. {n:.6g} steps at fs = {f:g} Hz; "
                f"use fs = {options} (N/delay), or a road profile input")
        out.append(int(whole))
    return tuple(out)


def simulate_white(system: LinearSystem, *, duration: float, fs: float, seed: int | None
                   ) -> Simulation:
    """Simulate ``system`` driven by white road velocity of its intensity q, exactly.

    Parameters
    ----------
    system : LinearSystem
        Numeric model (:func:`regenopt.model.build_model`); must be asymptotically stable.
    duration : float
        Simulated time [s].
    fs : float
        Sampling frequency [Hz]; the samples are exact at any fs (no discretisation error).
        With delayed noise channels (the half car's rear wheel) every delay must be a whole
        number of steps (:func:`delay_steps`); otherwise a ParameterError names the nearest
        admissible fs.
    seed : int or None
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    Simulation
        Stationary from the first sample (initial state drawn from the covariance X).

    Notes
    -----
    Delayed channels (channel j = source s_j delayed by τ_j = N_j h). Over step m the white
    sources drive the vectors R_j[m] = ∫₀ʰ e^{A(h-σ)} B_j dW_{s_j}(t_m + σ), jointly Gaussian,
    independent between steps, with covariance blocks ∫₀ʰ e^{Aσ} q I_{s_j s_l} B_j B_lᵀ
    e^{Aᵀσ} dσ (Van Loan on the k-fold block-diagonal system); the state increment of step k
    is Σ_j R_j[k - N_j]. So one draw ξ[m] per step (R[m] = S ξ[m], S Sᵀ the joint covariance)
    drives the recursion through the lags N_j: x[k+1] = Φ x[k] + Σ_d G_d ξ[k - d]. This is
    not the Van Loan form of one input: the increments of steps N_j apart are correlated
    (the front wheel's road comes back at the rear), which a one-step Markov discretisation
    cannot carry; a delay that is not a whole number of steps would split the rear's steps
    across two of the front's, hence the whole-step condition. The initial state is exact
    too: x(0) = W + M ξ[-N..-1], where M ξ is what the already drawn, still pending inputs
    (the front's road of the last τ, which the rear wheel has yet to meet) have contributed,
    and W ~ N(0, X - M Mᵀ) is independent of them (X: the exact delay covariance of
    :func:`regenopt.lyapunov.covariance`).
    """
    h, n = _record_length(duration, fs)
    X = covariance(system)
    scale = np.sqrt(np.diag(X))
    if not system.noise.delayed:
        disc = discretise(system, h)
        rng = np.random.default_rng(check_seed(seed))
        x0 = _sqrt_psd(X, scale) @ rng.standard_normal(X.shape[0])
        S = _sqrt_psd(disc.Qd, scale)

        def drive(k0: int, k1: int) -> np.ndarray:
            return rng.standard_normal((S.shape[1], k1 - k0))

        states = _propagate(disc.Phi, x0, S, drive, n)
        return Simulation(system=system, step=h, states=states, input_kind="white", seed=seed)
    lags = delay_steps(system, 1.0 / h)
    rng = np.random.default_rng(check_seed(seed))
    Phi, G, groups = _delayed_white_drive(system, h, lags, scale)
    r = G.shape[1] // len(groups)
    depth = max(groups)
    # the pending draws xi[-depth..-1] and their contribution M xi to x(0)
    pending = rng.standard_normal((r, depth))
    M_cols = _pending_coupling(Phi, G, groups)
    contribution = M_cols @ pending.T.reshape(-1)
    rest = X - M_cols @ M_cols.T
    root = _sqrt_psd(rest, scale)
    x0 = contribution + root @ rng.standard_normal(root.shape[1])
    history = pending

    def drive_delayed(k0: int, k1: int) -> np.ndarray:
        nonlocal history
        fresh = rng.standard_normal((r, k1 - k0))
        full = np.hstack([history, fresh])      # columns xi[k0 - depth .. k1 - 1]
        history = full[:, full.shape[1] - depth:]
        return np.vstack([full[:, depth - d: depth - d + (k1 - k0)] for d in groups])

    states = _propagate(Phi, x0, G, drive_delayed, n)
    return Simulation(system=system, step=h, states=states, input_kind="white", seed=seed)


def _pending_coupling(Phi: np.ndarray, G: np.ndarray, groups: tuple[int, ...]) -> np.ndarray:
    """M with x(0) = W + M [ξ[-D]; ...; ξ[-1]] (D: the largest lag), (n, r D).

    x(0) = Σ_{k<0} Φ^{-1-k} Σ_d G_d ξ[k - d]; M collects the terms of the draws ξ[m],
    -D <= m <= -1, that also drive steps k >= 0 (through the lags), so W is independent
    of them. Column block m + D belongs to ξ[m]. Equals Cov(x(0), ξ[-D..-1]).
    """
    n = Phi.shape[0]
    r = G.shape[1] // len(groups)
    depth = max(groups)
    M = np.zeros((n, r * depth))
    power = np.eye(n)                           # Phi^{-1-k} for k = -1, -2, ...
    for k in range(-1, -depth - 1, -1):
        for g, d in enumerate(groups):
            m = k - d                           # eps[k] = sum_d G_d xi[k - d]
            if m >= -depth:
                col = (m + depth) * r
                M[:, col:col + r] += power @ G[:, g * r:(g + 1) * r]
        power = power @ Phi
    return M


def _delayed_white_drive(system: LinearSystem, h: float, lags: tuple[int, ...],
                         scale: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """Φ, the drive matrix [G_d for each distinct lag d] and the lags, for delayed white input.

    S = [S_1; ...; S_k] is a square root of the joint increment covariance of the channels
    (Van Loan on blockdiag(A, ..., A) with the joint intensity q I_{s_j s_l} B_j B_lᵀ);
    G_d = Σ_{j: N_j = d} S_j.
    """
    A = np.asarray(system.A, dtype=float)
    B = _noise_columns(system)
    noise = system.noise
    n, k = A.shape[0], B.shape[1]
    A_joint = np.kron(np.eye(k), A)
    Q_joint = np.zeros((n * k, n * k))
    for j in range(k):
        for l in range(k):
            weight = noise.intensity[noise.sources[j]][noise.sources[l]]
            Q_joint[j * n:(j + 1) * n, l * n:(l + 1) * n] = weight * np.outer(B[:, j], B[:, l])
    Qd_joint = _increment_covariance(A_joint, float(system.q) * Q_joint, h)
    S = _sqrt_psd(Qd_joint, np.tile(scale, k))
    groups = tuple(sorted(set(lags)))
    G = np.hstack([sum(S[j * n:(j + 1) * n] for j in range(k) if lags[j] == d)
                   for d in groups])
    Phi = scipy.linalg.expm(A * h)
    return Phi, G, groups


def _channel_records(road_displacement: Any, n_channels: int) -> np.ndarray:
    """The road records as (k, K), checked."""
    x = np.asarray(road_displacement, dtype=float)
    if x.ndim == 1 and n_channels == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[0] != n_channels or x.shape[1] < 2 or not np.all(np.isfinite(x)):
        shape = "(K,)" if n_channels == 1 else f"({n_channels}, K), one row per noise channel"
        raise ParameterError(
            f"road_displacement must be a finite array of shape {shape} with K >= 2 samples "
            f"[m]; got shape {np.shape(road_displacement)}"
        )
    return x


def simulate_profile(system: LinearSystem, road_displacement: Any, *, fs: float,
                     periodic: bool = False, initial_state: Any = None) -> Simulation:
    """Simulate ``system`` driven by sampled road displacements x0[k] (first-order hold).

    Parameters
    ----------
    system : LinearSystem
        Numeric model; its white input w of each noise channel is replaced by the road
        velocity of that channel's record (w = ẋ0 + ω0 x0 with a road cutoff state).
    road_displacement : array_like
        Road elevation under the tyre at t_k = k/fs [m]: shape (K,) for a model with one noise
        channel (the quarter car), (k, K) with one row per noise channel in
        ``system.noise.channels`` order otherwise (half car: front, rear). The first-order
        hold applies to each row on its own: each channel's displacement is interpolated
        linearly between its own samples.
    fs : float
        Sampling frequency [Hz].
    periodic : bool
        The records are one period of a periodic input (a synthesised profile driven over its
        whole length): the last step runs from x0[K-1] back to x0[0] and the initial state is
        the periodic steady state (no start-up transient).
    initial_state : array_like, optional
        State at t = 0 (default zeros, or the periodic steady state if ``periodic``).

    Returns
    -------
    Simulation
    """
    f = check_number("fs", fs, unit="Hz", description="sampling frequency", positive=True)
    k_channels = len(system.noise.channels)
    x = _channel_records(road_displacement, k_channels)
    K = x.shape[1]
    h = 1.0 / f
    disc = discretise(system, h)
    n_states = disc.Phi.shape[0]
    a, b = _profile_drive(system, x, h, periodic)   # w at the start of each step, dw/dt

    G = np.column_stack([disc.Gamma0_channels, disc.Gamma1_channels])

    def drive(k0: int, k1: int) -> np.ndarray:
        return np.vstack([a[:, k0:k1], b[:, k0:k1]])

    if initial_state is not None:
        s0 = np.asarray(initial_state, dtype=float).reshape(n_states)
    elif periodic:
        s0 = _periodic_state(system, disc, G, drive, K)
    else:
        s0 = np.zeros(n_states)
    states = _propagate(disc.Phi, s0, G, drive, K)
    if k_channels == 1:
        return Simulation(system=system, step=h, states=states, input_kind="profile",
                          road_input=a[0], road_displacement=x[0])
    return Simulation(system=system, step=h, states=states, input_kind="profile",
                      road_input=a.T.copy(), road_displacement=x.T.copy())


def _profile_drive(system: LinearSystem, x: np.ndarray, h: float, periodic: bool
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The model input w at the start of each step and its slope within the step, (k, K) each.

    First-order hold on each channel's displacement ``x`` (k, K) [m], step ``h`` [s]; with a
    road cutoff state the input is w = ẋ0 + ω0 x0, linear within each step.
    """
    nxt = np.roll(x, -1, axis=1) if periodic else np.concatenate([x[:, 1:], x[:, -1:]], axis=1)
    slope = (nxt - x) / h
    omega0 = float(system.parameters.get("omega0", 0.0)) if system.structure.road_cutoff else 0.0
    return slope + omega0 * x, omega0 * slope


def _periodic_state(system: LinearSystem, disc: Discretisation, G: np.ndarray, drive: Any,
                    K: int) -> np.ndarray:
    """The initial state of the periodic steady state over K steps of the profile drive.

    x_K = Φ^K s0 + x_K(from 0); the periodic state solves s0 = x_K.
    """
    n_states = disc.Phi.shape[0]
    from_zero = _propagate(disc.Phi, np.zeros(n_states), G, drive, K)
    last = disc.Phi @ from_zero[-1] + G @ drive(K - 1, K)[:, 0]
    PhiK = scipy.linalg.expm(np.asarray(system.A, dtype=float) * disc.step * K)
    return np.linalg.solve(np.eye(n_states) - PhiK, last)


def delayed_tracks(system: LinearSystem, profile: RoadProfile, *, track: int = 0
                   ) -> np.ndarray:
    """The road under each wheel when ``system`` drives ``profile``: (k, N), channel order.

    Channel j is delayed by τ_j (``system.noise.delays``), i.e. it meets the road V τ_j
    behind the first wheel: x0_j(s) = x0(s - V τ_j) (for the half car V τ = a + b, the
    wheelbase). The synthesised profile is periodic with period L, so this point of the same
    road exists for every s (the profile is "long enough" by construction; it must still be
    longer than the shift). A shift that is a whole number of samples is the exact index
    shift (then the first-order-hold input of the rear equals the front's delayed by τ
    exactly); otherwise it is the exact band-limited shift of every harmonic
    (:meth:`RoadProfile.delayed`), and the rear's own first-order hold interpolates its
    samples (an error of the order of the hold's own, vanishing with the spacing).
    """
    speed = float(system.metadata["speed_m_s"])
    rows = []
    for delay in system.noise.delays:
        shift = speed * float(delay)
        if shift == 0.0:
            rows.append(profile.track(track).copy())
            continue
        if not shift < profile.length:
            raise ParameterError(
                f"the profile ({profile.length:g} m) must be longer than the wheelbase shift "
                f"{shift:g} m between the wheels")
        samples = shift / profile.spacing
        whole = round(samples)
        if abs(samples - whole) <= 1e-9 * max(1.0, samples):
            rows.append(np.roll(profile.track(track), int(whole)))
        else:
            rows.append(profile.delayed(shift, track))
    return np.vstack(rows)


def simulate_road(system: LinearSystem, profile: RoadProfile, *, track: int = 0
                  ) -> Simulation:
    """Drive ``system`` over the whole synthesised ``profile`` at the model's speed.

    The sampling frequency is V/Δ (one sample per profile point) and the run is periodic
    (:func:`simulate_profile`), so the record is stationary from its first sample. On a
    vehicle with several wheels (the half car) every wheel drives the same track, a later
    wheel the same road delayed by its noise channel's delay (:func:`delayed_tracks`).

    Raises
    ------
    ParameterError
        If the model's road intensity q is not the one of ``profile.road`` at the model's
        speed (mixing conventions), or the speed is unknown.
    """
    records, fs = _road_records(system, profile, track)
    return simulate_profile(system, records, fs=fs, periodic=True)


def _road_records(system: LinearSystem, profile: RoadProfile, track: int
                  ) -> tuple[np.ndarray, float]:
    """The road under each wheel (:func:`delayed_tracks`) and the sampling frequency V/Δ,
    checked against the model (see :func:`simulate_road`)."""
    speed = system.metadata.get("speed_m_s")
    if speed is None:
        raise ParameterError("the model records no speed (build it with build_model)")
    q_profile = profile.road.intensity(speed)
    if not math.isclose(q_profile, float(system.q), rel_tol=1e-9):
        raise ParameterError(
            f"profile road ({profile.road.label}) gives q = {q_profile:.6g} m^2/s at "
            f"{speed:g} m/s but the model has q = {float(system.q):.6g} m^2/s"
        )
    if system.structure.road_cutoff and (
            profile.speed is None or not math.isclose(profile.speed, speed, rel_tol=1e-9)):
        raise ParameterError(
            f"the road cutoff of the profile was placed for speed {profile.speed} m/s; the "
            f"model runs at {speed:g} m/s"
        )
    if len(system.noise.channels) == 1:
        return profile.track(track), speed / profile.spacing
    return delayed_tracks(system, profile, track=track), speed / profile.spacing


# ---------------------------------------------------------------------------------------------
# Controlled regenerative damper: the load R_e(t) modulated by a control law


@dataclass(frozen=True, kw_only=True)
class ControlledSimulation(Simulation):
    """A record of a transducer whose load R_e(t) a control law modulated.

    ``system`` is the model at the nominal load (the transducer's own R_e); step k was run
    with the load ``load_levels[levels[k]]``, held over the step, i.e. with the model
    ``level_models[levels[k]]``. :meth:`output` gives point samples at the start of each step,
    with the output rows of that step's load (with L = 0 the current, the forces and the
    accelerations depend on it).

    The indices are not taken from point samples: after a switch of the load the coil current
    relaxes within L/(R + R_e) (30 µs at 60 Ohm for the ref-ballscrew), far inside one step,
    and the sample at the start of the step would count the previous load's current for the
    whole step. Instead every step contributes its exact mean of y yᵀ over the step given
    the state at its start (:meth:`output_moments`): with Z the state (white input) or the
    state and the held road input (profile), E[(1/h)∫ y yᵀ dt | Z_k] = C_j [W_j(Z_k Z_kᵀ)
    + P_j] C_jᵀ, W_j(S) = (1/h)∫₀ʰ e^{A_j t} S e^{A_jᵀ t} dt and P_j = (1/h)∫₀ʰ Qd_j(t) dt the
    mean increment covariance of white input. The time average of these conditional means
    converges to the time average of y yᵀ (they differ by a martingale), with less variance.
    The index formulas are then the engine's (:func:`indices_from_output_moments`) with R_e
    the power-weighted load of the window, E[R_e i²]/E[i²], so that ``power_electrical_W`` is
    E[R_e(t) i(t)²] (likewise ``power_nonconservative_W``); :meth:`confidence` is the
    batch-means interval of :class:`Simulation` on these moments.

    Attributes
    ----------
    levels : numpy.ndarray
        Load level of every step, (K,) integers.
    load_levels : numpy.ndarray
        The loads of the range [Ohm], (N,), level 0 the largest (least force).
    level_models : tuple of LinearSystem
        The model at each load.
    law : object
        The control law (:mod:`regenopt.control_laws`).
    load_range : LoadRange
    step_means : tuple of _StepMean
        The exact step-mean map of each load (see :meth:`output_moments`).
    road_slope : numpy.ndarray or None
        dw/dt within each step (profile runs with a road cutoff state), (K, k).
    """

    levels: np.ndarray
    load_levels: np.ndarray
    level_models: tuple
    law: Any
    load_range: Any
    step_means: tuple
    road_slope: np.ndarray | None = None

    @property
    def load_resistance(self) -> np.ndarray:
        """R_e held over each step [Ohm], (K,)."""
        return self.load_levels[self.levels]

    def describe(self) -> dict[str, Any]:
        """The law, the range and the loads used (JSON-ready)."""
        R = self.load_resistance
        return {**self.law.describe(), "load_range": self.load_range.describe(),
                "load_resistance_mean_ohm": float(np.mean(R)),
                "load_resistance_min_ohm": float(np.min(R)),
                "load_resistance_max_ohm": float(np.max(R)),
                "fraction_at_R_min": float(np.mean(self.levels == len(self.load_levels) - 1)),
                "fraction_at_R_max": float(np.mean(self.levels == 0))}

    def _groups(self, n_steps: int, window: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The first ``n_steps`` steps grouped by window, then by load level.

        Returns (order, window, level, bounds): ``order`` sorts the steps into the groups,
        group g holds the steps ``order[bounds[g]:bounds[g + 1]]`` of window ``window[g]``
        run at level ``level[g]``.
        """
        N = len(self.load_levels)
        key = (np.arange(n_steps) // window) * N + self.levels[:n_steps]
        order = np.argsort(key, kind="stable")
        counts = np.bincount(key, minlength=(n_steps // window) * N)
        used = np.flatnonzero(counts)
        bounds = np.concatenate([[0], np.cumsum(counts[used])])
        return order, used // N, used % N, bounds

    @functools.cached_property
    def _samples(self) -> np.ndarray:
        Y = np.empty((self.n_samples, len(self.system.outputs)))
        road = None if self.input_kind == "white" else self._road_input_columns()
        noise = self.system.noise_columns
        order, _, level, bounds = self._groups(self.n_samples, self.n_samples)
        for j, start, stop in zip(level, bounds[:-1], bounds[1:]):
            rows = order[start:stop]
            model = self.level_models[j]
            block = _thin_matmul(self.states[rows], np.asarray(model.C, dtype=float).T)
            if road is not None:
                block += _thin_matmul(road[rows], np.asarray(model.D, dtype=float)[:, noise].T)
            Y[rows] = block
        Y.flags.writeable = False
        return Y

    def _output_samples(self) -> np.ndarray:
        return self._samples

    def _output_column(self, k: int) -> np.ndarray:
        return self._samples[:, k].copy()

    @functools.cached_property
    def _augmented(self) -> tuple[np.ndarray, tuple[_StepMean, ...]]:
        """The samples Z (K, m) and the step-mean map of every level."""
        if self.input_kind == "white":
            return self.states, self.step_means
        parts = [self.states, self._road_input_columns()]
        if self.road_slope is not None:
            parts.append(self.road_slope)
        return np.hstack(parts), self.step_means

    def output_moments(self, window: int | None = None) -> np.ndarray:
        """Exact step means of y yᵀ, averaged over consecutive windows of ``window`` steps.

        Shape (n_windows, n_outputs, n_outputs) as :meth:`Simulation.output_moments`; each
        step contributes E[(1/h)∫ y yᵀ dt | state at its start] under its load (see the class
        notes).
        """
        m = self.n_samples if window is None else int(window)
        n_win = self.n_samples // m
        Z, maps = self._augmented
        order, window, level, bounds = self._groups(n_win * m, m)
        out = np.zeros((n_win, len(self.system.outputs), len(self.system.outputs)))
        with _one_blas_thread():
            Zs = Z[order]
            grams = np.stack([_gram(Zs[a:b]) for a, b in zip(bounds[:-1], bounds[1:])])
            count = np.diff(bounds)
            for j in np.unique(level):  # every window of one load at once
                sel = np.flatnonzero(level == j)          # each window once
                out[window[sel]] += maps[j].moments(grams[sel], count[sel])
        return out / m

    def index_series(self, window: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Every index over consecutive windows of ``window`` [s], from the step means."""
        m, _, mid = self._windows(window)
        rows = [self._indices(mom) for mom in self.output_moments(m)]
        return mid, {key: np.array([r[key] for r in rows]) for key in rows[0]}

    def step_load_power(self) -> np.ndarray:
        """Mean power delivered to the load over each step, R_e E[(1/h)∫ i² dt | x_k] [W], (K,)."""
        Z, maps = self._augmented
        k = self.system.output_index("current")
        out = np.empty(self.n_samples)
        order, _, level, bounds = self._groups(self.n_samples, self.n_samples)
        for j, start, stop in zip(level, bounds[:-1], bounds[1:]):
            rows = order[start:stop]
            out[rows] = self.load_levels[j] * maps[j].quadratic(Z[rows], k)
        return out

    def _indices(self, moments: np.ndarray) -> dict[str, float]:
        i = self.system.output_index("current")
        u = self.system.output_index("load_voltage")
        mean_square = float(moments[i, i])
        load = (float(moments[i, u]) / mean_square if mean_square > 0.0
                else float(self.system.parameters["R_e"]))
        system = dataclasses.replace(self.system,
                                     parameters={**self.system.parameters, "R_e": load})
        return indices_from_output_moments(system, moments, white=self.input_kind == "white")

    def _index_replay(self) -> Any:
        return None  # the load of each window enters the formulas: index by index


@dataclass(frozen=True)
class _StepMean:
    """The exact mean of y yᵀ over one step of an LTI model, given the state at its start.

    Z(t) = e^{A t} Z₀ + (white noise part), y = C Z: (1/h)∫₀ʰ y yᵀ dt has the conditional
    mean C [W(Z₀ Z₀ᵀ) + P] Cᵀ with W(S) = (1/h)∫₀ʰ e^{At} S e^{Aᵀt} dt and P = (1/h)∫₀ʰ Qd(t)
    dt. W in the eigenvector basis, A = V Λ V⁻¹: W(S) = V [Γ ∘ (V⁻¹ S V⁻ᵀ)] Vᵀ with
    Γ_ab = (e^{(λ_a + λ_b)h} - 1)/((λ_a + λ_b)h); if V is ill-conditioned (beyond
    :data:`_MODAL_CONDITION_LIMIT`, e.g. the Jordan block of a ramp input) W comes from
    Van Loan's integral (:func:`_increment_covariance`). P from ∫₀ʰ Q̇d dt = Qd(h):
    A (hP) + (hP) Aᵀ = Qd(h) - h Q, a Lyapunov equation (A stable).
    """

    A: np.ndarray
    C: np.ndarray
    P: np.ndarray
    step: float
    modal: tuple | None

    @classmethod
    def of(cls, model: LinearSystem, disc: Discretisation, *, white: bool, slope: bool
           ) -> "_StepMean":
        """The map of ``model`` over the step of its discretisation ``disc``."""
        A = np.asarray(model.A, dtype=float)
        C = np.asarray(model.C, dtype=float)
        n = A.shape[0]
        h = disc.step
        if white:
            Q = float(model.q) * _undelayed_intensity(model)
            Qd = disc.Qd
            P = scipy.linalg.solve_continuous_lyapunov(A, Qd - h * Q) / h
            P = 0.5 * (P + P.T)
            Aa, Ca = A, C
        else:  # the held road input (and its slope) as states of the step
            B = _noise_columns(model)
            D = np.asarray(model.D, dtype=float)[:, model.noise_columns]
            k = B.shape[1]
            size = n + k * (2 if slope else 1)
            Aa = np.zeros((size, size))
            Aa[:n, :n] = A
            Aa[:n, n:n + k] = B
            if slope:
                Aa[n:n + k, n + k:] = np.eye(k)
            Ca = np.hstack([C, D] + ([np.zeros_like(D)] if slope else []))
            P = np.zeros((size, size))
        lam, V = np.linalg.eig(Aa)
        modal = None
        if np.linalg.cond(V) < _MODAL_CONDITION_LIMIT:
            z = (lam[:, None] + lam[None, :]) * h
            small = np.abs(z) < 1e-300
            gamma = np.where(small, 1.0, np.expm1(z) / np.where(small, 1.0, z))
            modal = (np.linalg.inv(V), gamma, Ca @ V, V)
        return cls(A=Aa, C=Ca, P=P, step=h, modal=modal)

    def _W(self, S: np.ndarray) -> np.ndarray:
        if self.modal is None:
            return _increment_covariance(self.A, S, self.step) / self.step
        Vi, gamma, _, V = self.modal
        return (V @ (gamma * (Vi @ S @ Vi.T)) @ V.T).real

    def moments(self, S: np.ndarray, count: np.ndarray) -> np.ndarray:
        """Σ over ``count[g]`` steps of the mean y yᵀ, from S[g] = Σ Z₀ Z₀ᵀ (stacked, (G, m, m))."""
        noise = np.asarray(count, dtype=float)[:, None, None] * (self.C @ self.P @ self.C.T)
        if self.modal is None:
            return np.stack([self.C @ self._W(s) @ self.C.T for s in S]) + noise
        Vi, gamma, CV, _ = self.modal
        return (CV @ (gamma * (Vi @ S @ Vi.T)) @ CV.T).real + noise

    def quadratic(self, Z: np.ndarray, k: int) -> np.ndarray:
        """The mean of y_k² over each step, for the start states Z (rows), (len(Z),)."""
        c = self.C[k]
        noise = float(c @ self.P @ c)
        if self.modal is None:
            return np.array([float(c @ self._W(np.outer(z, z)) @ c) for z in Z]) + noise
        Vi, gamma, CV, _ = self.modal
        Y = Z @ Vi.T                         # modal coordinates of each start state
        g = CV[k]
        H = gamma * np.outer(g, g)
        return np.einsum("ka,ab,kb->k", Y, H, Y).real + noise


def _transducer_levels(system: LinearSystem, load_range: Any) -> tuple[np.ndarray, list]:
    """The loads of ``load_range`` and the model at each (``system`` itself at its own R_e)."""
    from .model import assemble

    corners = system.structure.topology.corners
    kinds = [e.kind for c in system.structure.corners for e in c.elements]
    if len(corners) != 1 or "transducer" not in kinds or "R_e" not in system.parameters:
        raise ParameterError(
            "a controlled simulation needs a quarter car with a transducer (its load R_e is "
            f"modulated); got corners {corners} with elements {', '.join(kinds)}")
    p = system.parameters
    R_levels = load_range.resistances(float(p["R"]), float(p["k_e"]), float(p["k_t"]),
                                      float(p["M"]))
    models = [system if R == float(p["R_e"]) else
              assemble(system.structure, {**p, "R_e": float(R)}, metadata=system.metadata)
              for R in R_levels]
    return R_levels, models


def simulate_controlled(system: LinearSystem, law: Any, load_range: Any, *,
                        duration: float | None = None, fs: float | None = None,
                        seed: int | None = None, profile: RoadProfile | None = None,
                        track: int = 0) -> ControlledSimulation:
    """Simulate a transducer whose load R_e(t) in [R_min, R_max] follows a control law.

    Every sampling step h the law reads the state x[k], asks for a force f = k · x on the
    body (:mod:`regenopt.control_laws`), and the load is set to the level of ``load_range``
    nearest to the damping -f/v that realises it (clipped: the largest load when f v >= 0,
    the ends of the range beyond them); the load is held over the step, over which the model
    is then linear and is discretised exactly (:func:`discretise` of the model at that load:
    with L > 0 the load sets di/dt of the current state, with L = 0 the current
    M k_e v/(R + R_e) follows v exactly within the step). Since R_e(t) >= 0 the load never
    delivers power: R_e i² >= 0 at every instant.

    Parameters
    ----------
    system : LinearSystem
        A quarter car with a transducer (:func:`regenopt.model.build_model`), at its nominal
        load R_e: the initial state is drawn from (white input) or is the periodic steady
        state of (profile input) this passive model, and the white-noise roots are scaled
        by its covariance. With a constant range R_min = R_max = R_e (any law) the run is
        the passive :func:`simulate_white` / :func:`simulate_road` of ``system`` with the same
        seed, to round-off.
    law : ForceLaw
        :class:`~regenopt.control_laws.Skyhook`, :class:`~regenopt.control_laws.Groundhook`
        or :class:`~regenopt.control_laws.StateFeedback`.
    load_range : LoadRange
        The loads the converter can hold [Ohm].
    duration, fs, seed
        White road velocity input: simulated time [s], sampling frequency [Hz], seed (as
        :func:`simulate_white`).
    profile : RoadProfile, optional
        A synthesised profile to drive at the model's speed instead (as :func:`simulate_road`:
        fs = V/Δ, the whole periodic profile).
    track : int
        Track of ``profile``.

    Returns
    -------
    ControlledSimulation

    Notes
    -----
    The recursion is compiled with the [fast] extra (numba, :data:`COMPILED_RECURSION`);
    without it the same function runs in Python, thousands of times slower (the factor
    measured here is in docs/controlled.md, "Performance").

    Examples
    --------
    >>> import regenopt as ro
    >>> from regenopt.control_laws import LoadRange, Skyhook
    >>> from regenopt.simulate import simulate_controlled
    >>> system = ro.build_model(ro.get_vehicle("zuo2013-midsize"),
    ...                         ro.get_transducer("ref-ballscrew").with_load(5.0),
    ...                         ro.Road.iso8608_class("C"), 20.0)
    >>> sim = simulate_controlled(system, Skyhook(c_sky=3000.0), LoadRange(R_min=0, R_max=60),
    ...                           duration=20.0, fs=500.0, seed=1)
    >>> bool(sim.load_resistance.min() >= 0.0)
    True
    """
    with _one_blas_thread():  # small matrices: threaded BLAS only costs (lyapunov notes)
        return _simulate_controlled(system, law, load_range, duration, fs, seed, profile,
                                    track)


def _simulate_controlled(system: LinearSystem, law: Any, load_range: Any,
                         duration: float | None, fs: float | None, seed: int | None,
                         profile: RoadProfile | None, track: int) -> ControlledSimulation:
    if not isinstance(law, ForceLaw) or not isinstance(load_range, LoadRange):
        raise ParameterError("law must be a control law of regenopt.control_laws (Skyhook, "
                             "Groundhook, StateFeedback) and load_range a LoadRange; got "
                             f"{type(law).__name__} and {type(load_range).__name__}")
    R_levels, models = _transducer_levels(system, load_range)
    states_names = tuple(system.states)
    request = np.ascontiguousarray(law.request_row(states_names), dtype=float)
    velocity = np.ascontiguousarray(
        np.asarray(system.C, dtype=float)[system.output_index("suspension_velocity")])
    p = system.parameters
    gain = float(p["M"]) ** 2 * float(p["k_e"]) * float(p["k_t"])
    c_levels = gain / (float(p["R"]) + R_levels)
    top = len(R_levels) - 1
    inv_step = top / (c_levels[-1] - c_levels[0]) if top > 0 else 0.0
    n_states = len(states_names)
    if profile is None:
        if duration is None or fs is None:
            raise ParameterError("give duration and fs (white road input) or profile")
        h, K = _record_length(duration, fs)
        X = covariance(system)
        scale = np.sqrt(np.diag(X))
        rng = np.random.default_rng(check_seed(seed))
        x0 = _sqrt_psd(X, scale) @ rng.standard_normal(n_states)
        discs = [discretise(m, h) for m in models]
        roots = [_sqrt_psd(d.Qd, scale) for d in discs]
        r = max(root.shape[1] for root in roots)
        G = np.zeros((len(models), n_states, r))
        for j, root in enumerate(roots):
            G[j, :, :root.shape[1]] = root
        # the draws of simulate_white: chunk by chunk, one row per root column
        drive = np.hstack([rng.standard_normal((r, min(_CHUNK, K - k0)))
                           for k0 in range(0, K, _CHUNK)]).T.copy()
        road_input = road_displacement = road_slope = None
        kind = "white"
    else:
        if duration is not None or fs is not None:
            raise ParameterError("a profile run takes its duration and fs from the profile "
                                 "(fs = V/spacing); give no duration or fs")
        records, f = _road_records(system, profile, track)
        x = _channel_records(records, 1)
        K = x.shape[1]
        h = 1.0 / f
        discs = [discretise(m, h) for m in models]
        a, b = _profile_drive(system, x, h, periodic=True)
        G = np.stack([np.column_stack([d.Gamma0_channels, d.Gamma1_channels]) for d in discs])
        drive = np.vstack([a, b]).T.copy()
        nominal = discretise(system, h)
        G_nominal = np.column_stack([nominal.Gamma0_channels, nominal.Gamma1_channels])
        x0 = _periodic_state(system, nominal, G_nominal,
                             lambda k0, k1: np.vstack([a[:, k0:k1], b[:, k0:k1]]), K)
        road_input, road_displacement = a[0], x[0]
        road_slope = b.T.copy() if system.structure.road_cutoff else None
        kind = "profile"
        seed = None
    Phi = np.ascontiguousarray(np.stack([d.Phi for d in discs]))
    states = np.empty((K, n_states))
    levels = np.empty(K, dtype=np.int64)
    modulated_recursion(Phi, np.ascontiguousarray(G), drive, np.asarray(x0, dtype=float),
                         request, velocity, float(c_levels[0]), float(inv_step), int(top),
                         states, levels)
    return ControlledSimulation(
        system=system, step=h, states=states, input_kind=kind, road_input=road_input,
        road_displacement=road_displacement, seed=seed, levels=levels, load_levels=R_levels,
        level_models=tuple(models), law=law, load_range=load_range,
        step_means=tuple(_StepMean.of(m, d, white=kind == "white", slope=road_slope is not None)
                         for m, d in zip(models, discs)),
        road_slope=road_slope)


#: Columns of a simulation log: CSV name -> model output (local names; see :func:`log_columns`).
LOG_COLUMNS: dict[str, str] = {
    "stroke_m": "stroke",
    "suspension_velocity_m_s": "suspension_velocity",
    "tyre_deflection_m": "tyre_deflection",
    "body_acceleration_m_s2": "body_acceleration",
    "current_A": "current",
    "load_voltage_V": "load_voltage",
    "pitch_acceleration_rad_s2": "pitch_acceleration",
    "roll_acceleration_rad_s2": "roll_acceleration",
}


def log_columns(system: LinearSystem) -> dict[str, str]:
    """The log columns of ``system``: CSV name -> model output, in log order.

    The quarter car has the unprefixed names of :data:`LOG_COLUMNS` (``stroke_m``, ...). A
    vehicle with several corners has each corner's columns under the corner's prefix, as its
    outputs and indices are named (``front.stroke_m``, ``front.suspension_velocity_m_s``,
    ``front.body_acceleration_m_s2`` for the body point over the front axle, ...,
    ``rear.stroke_m``, ...), then the body's (``body_acceleration_m_s2``: heave at the CG,
    ``pitch_acceleration_rad_s2``), then each named point's (``driver.body_acceleration_m_s2``).
    The unit stays after the last underscore, so :func:`regenopt.measure.parse_log` reads any
    of them (``regenopt measure`` finds the per-corner strokes by themselves).
    """
    top = system.structure.topology
    prefixes = ([""] if len(top.corners) == 1
                else list(top.corners) + [""] + list(getattr(top, "points", ())))
    outputs = set(system.outputs)
    out = {}
    for prefix in prefixes:
        for column, output in LOG_COLUMNS.items():
            if corner_name(prefix, output) in outputs:
                out[corner_name(prefix, column)] = corner_name(prefix, output)
    return out


def _log_table(sim: Simulation) -> tuple[list[str], np.ndarray]:
    """Column names and the samples (one row per step) of :func:`format_log`."""
    names = ["time_s"]
    data = [sim.time]
    corners = sim.system.structure.topology.corners
    if sim.road_displacement is not None:
        for corner in corners:
            names.append(corner_name(corner, "road_m"))
            data.append(sim.road_displacement_of(corner))
    outputs = sim.outputs()
    for column, output in log_columns(sim.system).items():
        if output in outputs:
            names.append(column)
            data.append(outputs[output])
    return names, np.column_stack(data)


def _log_text(names: list[str], table: np.ndarray) -> str:
    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, table, delimiter=",", fmt="%.12g")
    return buf.getvalue()


def format_log(sim: Simulation) -> str:
    """The CSV text of a simulation log, readable by :func:`regenopt.measure.read_log`.

    A plain CSV (one header row, then one row per sample; ``pandas.read_csv`` reads it as
    is). Columns: ``time_s``, the road under each wheel (profile runs: ``road_m`` on the
    quarter car, ``front.road_m``, ``rear.road_m`` on the half car), then :func:`log_columns`.
    The provenance goes into the sidecar ``NAME.json`` (:func:`write_log`).
    """
    return _log_text(*_log_table(sim))


def write_log(sim: Simulation, path: Any, *, provenance: Mapping[str, Any] | None = None) -> Any:
    """Write :func:`format_log` to ``path`` and, with ``provenance``, the sidecar ``NAME.json``.

    Both atomically (:func:`regenopt.io.write_text`, :func:`regenopt.io.write_sidecar`); the
    sidecar holds ``file``, ``columns``, ``rows`` and ``provenance``. Returns ``path``.

    Raises
    ------
    ParameterError
        If ``path`` ends in ``.json`` while a sidecar is to be written (it would overwrite it).
    """
    from .io import sidecar_path, write_sidecar, write_text

    if provenance is not None:
        try:
            sidecar_path(path)
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
    names, table = _log_table(sim)
    written = write_text(path, _log_text(names, table))
    if provenance is not None:
        write_sidecar(path, names, table.shape[0], provenance=provenance)
    return written
