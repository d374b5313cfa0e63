"""The left/right mirror of a full car: its vehicle block splits into an even and an odd half.

A full car whose left and right corners are equal is invariant under the mirror y -> -y. Let
S be the mirror on the vehicle states x1 (every state but the comfort filters'):
``front_left.*`` <-> ``front_right.*``, ``rear_left.*`` <-> ``rear_right.*``, the roll rate
and every ``*.track_difference`` odd (:meth:`regenopt.vehicles.FullCarTopology.mirror`,
``mirror_odd_states``, :data:`regenopt.tracks.MIRROR_ODD_STATES`), every other state even. The
rear-right stroke is not a state (:class:`~regenopt.vehicles.FullCarTopology`, Notes): the
mirror of ``rear_left.stroke`` is the model's output row ``rear_right.stroke`` restricted to
the states, so S is a linear involution (S² = I), not a signed permutation.

If S A11 = A11 S and the noise inputs are mirrored among themselves (S b_j = σ_j b_{π(j)}, with
equal delays and I_{s_j s_k} σ_j σ_k = I_{s_π(j) s_π(k)}: for the isotropic tracks the
intensity between the common and the difference source is zero), then S X11 Sᵀ = X11 for the
stationary covariance X11 of the vehicle block. In z = T⁻¹ x1, T = [T_e, T_o] with bases of
the +1 and -1 eigenspaces of S, the vehicle block is block diagonal and

    X11 = T_e X_e T_eᵀ + T_o X_o T_oᵀ,   A_h X_h + X_h A_hᵀ + q Q_h = 0   (h = e, o),

two independent Lyapunov equations (X_eo = 0; 12 and 10 states on the full car with a
transducer and isotropic tracks, against 22). Q_h is the right-hand side of
:func:`regenopt.lyapunov.noise_intensity` built from the rows of T⁻¹ B of that half alone,
since e^{A11 τ} is block diagonal as well. The weighting filters are downstream
(A21 = Σ b_f c_f): they are left as they are, with c_f -> c_f T; a seat off the centre line
is driven by both halves.

:func:`mirror_split` finds T at the numeric values of a model (None, with the reason from
:func:`check_mirror`, where the model is not mirror-symmetric there); :func:`transform` gives
the model in the coordinates (z, x2), numpy or CasADi, with the off blocks structural zeros.

Examples
--------
>>> import regenopt as ro
>>> from regenopt.symmetry import mirror_split
>>> car = ro.get_vehicle("zuo2013-full-car")
>>> system = ro.build_model(car, ro.ViscousDamper(c=1388.0), ro.Road.iso8608_class("C"), 20.0)
>>> split = mirror_split(system)
>>> split.n_even, split.n_odd
(10, 8)
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np

from .errors import ModelError
from .model import _frozen_array
from .tracks import MIRROR_ODD_STATES

__all__ = ["MirrorSplit", "MirrorCheck", "vehicle_state_count", "mirror_matrix",
           "check_mirror", "mirror_split", "transform", "split_covariance",
           "mirror_parameter"]

#: A comfort filter's state (downstream of the vehicle: not mirrored).
FILTER_STATE = re.compile(r"^(?:(?P<point>.+)\.)?comfort_filter_\d+$")


def vehicle_state_count(states: Sequence[str]) -> int:
    """n1: the number of leading states that are not comfort-filter states."""
    n1 = 0
    for s in states:
        if FILTER_STATE.match(s):
            break
        n1 += 1
    return n1


@dataclass(frozen=True)
class MirrorSplit:
    """The even/odd split of a mirror-symmetric model's vehicle block.

    Attributes
    ----------
    S : numpy.ndarray
        The mirror on the n1 vehicle states (n1, n1), S² = I.
    T, T_inv : numpy.ndarray
        z = T⁻¹ x1; columns ``T[:, :n_even]`` span the even, ``T[:, n_even:]`` the odd
        eigenspace of S.
    n_even, n_odd : int
        States of each half (n_even + n_odd = n1).
    even_channels, odd_channels : tuple of int
        The noise channels (positions in ``system.noise.channels``) with a nonzero part in
        the even and in the odd half.
    states : tuple of str
        Names of the coordinates z: ``even:<state>``, ``odd:<state>`` (the state whose
        projection (x ± S x)/2 the coordinate is).
    rtol : float
        Relative tolerance the checks used [-].
    """

    S: np.ndarray
    T: np.ndarray
    T_inv: np.ndarray
    n_even: int
    n_odd: int
    even_channels: tuple[int, ...]
    odd_channels: tuple[int, ...]
    states: tuple[str, ...]
    rtol: float

    @property
    def n1(self) -> int:
        """Vehicle states [-]."""
        return self.n_even + self.n_odd

    def halves(self) -> tuple[tuple[slice, tuple[int, ...]], ...]:
        """(rows of z, noise channels) of the even and of the odd half."""
        return ((slice(0, self.n_even), self.even_channels),
                (slice(self.n_even, self.n1), self.odd_channels))


@dataclass(frozen=True)
class MirrorCheck:
    """The result of :func:`check_mirror`: the split, or None and why."""

    split: MirrorSplit | None
    reason: str


def mirror_parameter(topology: Any, name: str) -> str:
    """The flat parameter name the mirror maps ``name`` to (``front_left.R_e`` ->
    ``front_right.R_e``; names of no corner map to themselves)."""
    corner, dot, local = name.partition(".")
    if dot and corner in getattr(topology, "corners", ()) and hasattr(topology, "mirror"):
        return f"{topology.mirror(corner)}.{local}"
    return name


def _state_mirror(topology: Any, state: str) -> tuple[str, float] | None:
    """(name of the mirrored quantity, sign) of a vehicle state, None if it has none."""
    prefix, dot, local = state.partition(".")
    if dot and prefix in topology.corners:
        return f"{topology.mirror(prefix)}.{local}", 1.0
    if dot and prefix in {topology.axle(c) for c in topology.corners}:
        return state, (-1.0 if local in MIRROR_ODD_STATES else 1.0)
    if state in topology.body_states:
        return state, (-1.0 if state in topology.mirror_odd_states() else 1.0)
    return None


def mirror_matrix(system: Any) -> tuple[np.ndarray | None, str]:
    """S on the vehicle states of a numeric model, or (None, reason)."""
    topology = system.structure.topology
    if not hasattr(topology, "mirror"):
        return None, f"the {topology.kind} topology has no left/right mirror"
    states = tuple(system.states)
    n1 = vehicle_state_count(states)
    if any(not FILTER_STATE.match(s) for s in states[n1:]):
        return None, "the comfort filter states are not last"
    pos = {s: i for i, s in enumerate(states[:n1])}
    C = np.asarray(system.C, dtype=float)
    D = np.asarray(system.D, dtype=float)
    S = np.zeros((n1, n1))
    for i, s in enumerate(states[:n1]):
        image = _state_mirror(topology, s)
        if image is None:
            return None, f"state {s!r} has no mirror image"
        name, sign = image
        if name in pos:
            S[i, pos[name]] = sign
            continue
        if not system.has_output(name):
            return None, f"the mirror image {name!r} of state {s!r} is neither a state nor an output"
        k = system.output_index(name)
        if np.any(C[k, n1:] != 0.0) or np.any(D[k] != 0.0):
            return None, (f"the mirror image {name!r} of state {s!r} is not a combination of "
                          "the vehicle states")
        S[i] = sign * C[k, :n1]
    return S, ""


def _independent_rows(P: np.ndarray, tol: float) -> list[int]:
    """Rows of P, in order, that are linearly independent of the rows before them."""
    chosen: list[int] = []
    basis = np.zeros((0, P.shape[1]))
    for i, row in enumerate(P):
        if np.max(np.abs(row)) <= tol:
            continue
        trial = np.vstack([basis, row])
        if np.linalg.matrix_rank(trial, tol=tol) > basis.shape[0]:
            basis = trial
            chosen.append(i)
    return chosen


def _asymmetric_parameters(system: Any) -> list[str]:
    """Parameters whose value differs from that of their mirror image (for the message)."""
    p = system.parameters
    topology = system.structure.topology
    out = []
    for name, value in p.items():
        other = mirror_parameter(topology, name)
        if other != name and other in p and name < other:
            try:
                if float(value) != float(p[other]):
                    out.append(f"{name} = {float(value):g} vs {other} = {float(p[other]):g}")
            except (TypeError, ValueError):
                continue
    return out


def check_mirror(system: Any, rtol: float = 1e-10) -> MirrorCheck:
    """Whether a numeric model is mirror-symmetric, and its split if it is.

    Parameters
    ----------
    system : LinearSystem
        A numeric model (numpy matrices).
    rtol : float
        Relative tolerance [-] of every check, against the size of the terms that make the
        entry (for the coupling of the halves, the largest of |T⁻¹| |A11| |T| in its row and
        in its column, geometric mean; |S| |b| for the mirror of a noise column).

    Returns
    -------
    MirrorCheck
        ``split`` (None where a check fails) and ``reason`` (empty when it holds).

    Notes
    -----
    Checked: S² = I; the off blocks of T⁻¹ A11 T are zero; no filter state drives the vehicle
    (A12 = 0); every noise column b_j has a mirror column, S b_j = σ_j b_π(j), of the same
    delay, and the intensities between the sources are invariant, I_{s_j s_k} σ_j σ_k =
    I_{s_π(j) s_π(k)} (isotropic tracks: the intensity between the common and the difference
    source is zero).
    """
    if not isinstance(system.A, np.ndarray):
        raise ModelError("check_mirror needs a numeric model (numpy matrices); for CasADi "
                         "values split the numeric model at representative values and use "
                         "transform()")
    S, why = mirror_matrix(system)
    if S is None:
        return MirrorCheck(None, why)
    n1 = S.shape[0]
    if not np.allclose(S @ S, np.eye(n1), rtol=0.0, atol=rtol * max(1.0, np.max(np.abs(S)))):
        return MirrorCheck(None, "the mirror map is not an involution (S² != I)")
    tol = 1e-9
    even = _independent_rows(0.5 * (np.eye(n1) + S), tol)
    odd = _independent_rows(0.5 * (np.eye(n1) - S), tol)
    if len(even) + len(odd) != n1:
        return MirrorCheck(None, "the eigenspaces of the mirror do not span the vehicle states")
    Tinv = np.vstack([0.5 * (np.eye(n1) + S)[even], 0.5 * (np.eye(n1) - S)[odd]])
    T = np.linalg.inv(Tinv)
    T[np.abs(T) < 1e-14 * np.max(np.abs(T))] = 0.0
    ne = len(even)
    A = np.asarray(system.A, dtype=float)
    A11 = A[:n1, :n1]
    if np.any(A[:n1, n1:] != 0.0):
        return MirrorCheck(None, "a comfort filter state drives the vehicle (A12 != 0)")
    M = Tinv @ A11 @ T
    size = np.abs(Tinv) @ np.abs(A11) @ np.abs(T)
    off = np.zeros((n1, n1), dtype=bool)
    off[:ne, ne:] = off[ne:, :ne] = True
    # against the size of the terms of row i and column j (the mass solve of an inertance
    # leaves round-off relative to the row, not to each entry)
    scale = np.sqrt(np.outer(size.max(axis=1), size.max(axis=0)))
    ratio = np.where(off & (scale > 0), np.abs(M) / np.where(scale > 0, scale, 1.0), 0.0)
    if np.max(ratio) > rtol:
        states = system.states
        i, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        differ = _asymmetric_parameters(system)
        hint = f" ({'; '.join(differ[:3])})" if differ else ""
        return MirrorCheck(None, (
            f"the vehicle is not left/right symmetric{hint}: A couples the "
            f"{'even' if i < ne else 'odd'} part of {states[(even + odd)[i]]!r} with the "
            f"{'even' if j < ne else 'odd'} part of {states[(even + odd)[j]]!r} "
            f"(relative {ratio[i, j]:.2g} > {rtol:g})"))
    B = np.asarray(system.B, dtype=float)
    noise = system.noise
    cols = system.noise_columns
    delays = [float(d) for d in noise.delays]
    b = [B[:n1, c] for c in cols]
    image: list[tuple[int, float]] = []
    for j, bj in enumerate(b):
        Sb, scale = S @ bj, np.abs(S) @ np.abs(bj)
        found = None
        for l, bl in enumerate(b):
            for sign in (1.0, -1.0):
                if np.all(np.abs(Sb - sign * bl) <= rtol * np.maximum(scale, np.abs(bl))):
                    found = (l, sign)
                    break
            if found:
                break
        if found is None:
            return MirrorCheck(None, f"noise channel {noise.channels[j]!r} has no mirror image "
                                     "among the noise channels")
        if delays[found[0]] != delays[j]:
            return MirrorCheck(None, f"noise channels {noise.channels[j]!r} and "
                                     f"{noise.channels[found[0]]!r} mirror each other but have "
                                     f"different delays ({delays[j]:g}, {delays[found[0]]:g} s)")
        image.append(found)
    inten = noise.intensity
    for j in range(len(b)):
        for k in range(len(b)):
            (l, sj), (m, sk) = image[j], image[k]
            a = float(inten[noise.sources[j]][noise.sources[k]]) * sj * sk
            c = float(inten[noise.sources[l]][noise.sources[m]])
            if abs(a - c) > rtol * max(abs(a), abs(c)):
                sa, sb = noise.sources[j], noise.sources[k]
                return MirrorCheck(None, (
                    f"the road inputs are not mirror-invariant: the intensity between sources "
                    f"{sa} and {sb} (channels {noise.channels[j]!r}, {noise.channels[k]!r}) is "
                    f"{float(inten[sa][sb]):g}, the mirror needs {c * sj * sk:g}"))
    halves = []
    for rows in (slice(0, ne), slice(ne, n1)):
        part = [j for j, bj in enumerate(b)
                if np.any(np.abs(Tinv[rows] @ bj) > rtol * (np.abs(Tinv[rows]) @ np.abs(bj)))]
        halves.append(tuple(part))
    names = tuple(f"even:{system.states[i]}" for i in even) + tuple(
        f"odd:{system.states[i]}" for i in odd)
    split = MirrorSplit(S=_frozen_array("S", S), T=_frozen_array("T", T),
                        T_inv=_frozen_array("T_inv", Tinv), n_even=ne,
                        n_odd=n1 - ne, even_channels=halves[0], odd_channels=halves[1],
                        states=names, rtol=float(rtol))
    return MirrorCheck(split, "")


def mirror_split(system: Any, rtol: float = 1e-10) -> MirrorSplit | None:
    """The even/odd split of a numeric model, or None where it is not mirror-symmetric
    (:func:`check_mirror` gives the reason)."""
    return check_mirror(system, rtol).split


def _casadi(x: Any) -> bool:
    return not isinstance(x, np.ndarray)


def _dm(M: np.ndarray) -> Any:
    """A constant matrix as a sparse CasADi DM (no products with its zeros)."""
    import casadi as ca
    import scipy.sparse

    return ca.DM(scipy.sparse.csc_matrix(np.asarray(M, dtype=float)))


def transform(system: Any, split: MirrorSplit) -> Any:
    """The model in the coordinates (z = T⁻¹ x1, x2), numpy or CasADi (SX or MX) alike.

    A11 -> blockdiag(A_e, A_o) with the off blocks structural zeros, A21 -> A21 T,
    B1 -> T⁻¹ B1 (a noise channel's part in a half where it has none, a structural zero),
    C1 -> C1 T; A22, B2, C2, D, q and the noise inputs unchanged. The state names become
    ``split.states`` for the vehicle part. For CasADi values the symmetry itself is not
    checked here: ``split`` must come from the numeric model at values for which the symbolic
    one is mirror-symmetric for every value of its symbols (the batch evaluator gives left
    and right one symbol).
    """
    n1, ne = split.n1, split.n_even
    n = len(system.states)
    if vehicle_state_count(system.states) != n1:
        raise ModelError(f"the split has {n1} vehicle states, the model "
                         f"{vehicle_state_count(system.states)}")
    T, Tinv = split.T, split.T_inv
    A, B, C = system.A, system.B, system.C
    cols = system.noise_columns
    keep = [(rows, set(ch)) for rows, ch in split.halves()]
    if not _casadi(A):
        A = np.asarray(A, dtype=float)
        A1 = Tinv @ A[:n1, :n1] @ T
        A1[:ne, ne:] = 0.0
        A1[ne:, :ne] = 0.0
        An = np.zeros((n, n))
        An[:n1, :n1] = A1
        An[n1:, :n1] = A[n1:, :n1] @ T
        An[n1:, n1:] = A[n1:, n1:]
        Bn = np.array(B, dtype=float)
        Bn[:n1] = Tinv @ Bn[:n1]
        for rows, channels in keep:
            for j, c in enumerate(cols):
                if j not in channels:
                    Bn[rows, c] = 0.0
        Cn = np.array(C, dtype=float)
        Cn[:, :n1] = Cn[:, :n1] @ T
    else:
        import casadi as ca

        T_, Ti = _dm(T), _dm(Tinv)
        A1 = ca.mtimes(ca.mtimes(Ti, A[:n1, :n1]), T_)
        A11 = ca.diagcat(A1[:ne, :ne], A1[ne:, ne:])
        A21 = ca.mtimes(A[n1:, :n1], T_) if n > n1 else A[n1:, :n1]
        zero12 = type(A)(n1, n - n1)
        An = ca.vertcat(ca.horzcat(A11, zero12), ca.horzcat(A21, A[n1:, n1:]))
        B1 = ca.mtimes(Ti, B[:n1, :])
        columns = []
        for c in range(B.shape[1]):
            col = B1[:, c]
            if c in cols:
                j = cols.index(c)
                parts = [col[rows] if j in channels else type(A)(rows.stop - rows.start, 1)
                         for rows, channels in keep]
                col = ca.vertcat(*parts)
            columns.append(col)
        Bn = ca.vertcat(ca.horzcat(*columns), B[n1:, :])
        Cn = ca.horzcat(ca.mtimes(C[:, :n1], T_), C[:, n1:])
    return replace(system, A=An, B=Bn, C=Cn,
                   states=tuple(split.states) + tuple(system.states[n1:]))


def split_covariance(system: Any, split: MirrorSplit) -> np.ndarray:
    """The state covariance of a numeric mirror-symmetric model with its vehicle block from
    the two halves [state units squared].

    X_e and X_o solve their own Lyapunov equations (module notes; the right-hand side of
    :func:`regenopt.lyapunov.noise_rhs` from each half's rows of T⁻¹ B and its own
    e^{A_h τ}), X11 = T_e X_e T_eᵀ + T_o X_o T_oᵀ; the filter blocks then follow from X11 by
    their Sylvester and Lyapunov equations (A22 X21 + X21 A11ᵀ + A21 X11 + q Q21 = 0,
    A22 X22 + X22 A22ᵀ + A21 X21ᵀ + X21 A21ᵀ + q Q22 = 0), with Q21, Q22 those of
    :func:`regenopt.lyapunov.noise_intensity` (the delayed vectors' filter parts).
    """
    import scipy.linalg

    from . import lyapunov

    model = transform(system, split)
    A = np.asarray(model.A, dtype=float)
    B = np.asarray(model.B, dtype=float)
    n1 = split.n1
    q = float(model.q)
    cols = model.noise_columns
    lyapunov.check_stable(A)
    X11 = np.zeros((n1, n1))
    for rows, _ in split.halves():
        Ah = A[rows, rows]
        Bh = B[rows]
        delayed = {(j, d): scipy.linalg.expm(Ah * d) @ Bh[:, cols[j]]
                   for j, d in lyapunov.delayed_pairs(model.noise)}
        Qh = lyapunov.noise_rhs(Bh, model.noise, cols, delayed)
        X11[rows, rows] = q * lyapunov.accurate_unit_covariance(Ah, Qh)
    n = A.shape[0]
    X = np.zeros((n, n))
    X[:n1, :n1] = X11
    if n > n1:
        Q = lyapunov.noise_intensity(model)
        A21, A22 = A[n1:, :n1], A[n1:, n1:]
        X21 = scipy.linalg.solve_sylvester(A22, A[:n1, :n1].T, -(A21 @ X11 + q * Q[n1:, :n1]))
        R = A21 @ X21.T
        X22 = lyapunov.solve_unit(A22, R + R.T + q * Q[n1:, n1:])
        X[n1:, :n1], X[:n1, n1:], X[n1:, n1:] = X21, X21.T, X22
    Tf = np.eye(n)
    Tf[:n1, :n1] = split.T
    return Tf @ X @ Tf.T
