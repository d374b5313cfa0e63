"""Comfort weighting filters as state-space realisations.

Two filters weight the body acceleration for ride comfort:

``iso2631``
    The exact ISO 2631-1:1997 Wk weighting (Annex A): band limiting high-pass (f1 = 0.4 Hz) and
    low-pass (f2 = 100 Hz) Butterworth sections, the acceleration-velocity transition
    (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step (f5 = 2.37 Hz, Q5 = 0.91,
    f6 = 3.35 Hz, Q6 = 0.91). Eighth order, strictly proper.
``zuo-nayfeh``
    The third-order fit of Zuo & Nayfeh (2003) used by the seed paper (Eq. 7):
    H(s) = (80.03 s² + 989 s + 0.02108)/(s³ + 78.92 s² + 2412 s + 5614).

A third filter weights body rotations (pitch, roll) for the full car's comfort indices:

``iso2631-we``
    The ISO 2631-1:1997 We weighting for rotational vibration (Annex A, Table A.2): the same
    band limiting (0.4 Hz, 100 Hz) and the acceleration-velocity transition f3 = f4 = 1 Hz,
    Q4 = 0.63, no upward step. Sixth order. It is not a choice of ``weighting``: the full car
    always applies it to pitch and roll (:data:`ROTATIONAL_WEIGHTING`).

All are realised as cascades of first- and second-order sections with balanced state scaling:
one companion-form polynomial of order 8 is badly conditioned.

Examples
--------
>>> import numpy as np
>>> from regenopt.weighting import comfort_filter
>>> wk = comfort_filter("iso2631")
>>> wk.order
8
>>> round(float(abs(wk.frequency_response(np.array([1.0]))[0])), 3)   # Table 3: 0.482
0.482
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

__all__ = ["StateSpaceFilter", "comfort_filter", "WEIGHTINGS", "ROTATIONAL_WEIGHTING"]

WEIGHTINGS = ("iso2631", "zuo-nayfeh")
#: The weighting of body rotations (pitch, roll): ISO 2631-1 We.
ROTATIONAL_WEIGHTING = "iso2631-we"


@dataclass(frozen=True)
class StateSpaceFilter:
    """A SISO filter ẋ = A x + B u, y = C x + D u with constant coefficients.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        Shapes (n, n), (n, 1), (1, n), (1, 1); stored as read-only float copies (the filters
        are cached and shared, so an in-place change would alter every later result).
    name : str
        Name of the weighting.

    Raises
    ------
    ParameterError
        If a matrix is not finite or the shapes do not fit together.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    name: str

    def __post_init__(self) -> None:
        arrays = {}
        for key in ("A", "B", "C", "D"):
            a = np.array(getattr(self, key), dtype=float)  # a copy: callers keep theirs
            if a.ndim != 2:
                raise ParameterError(f"filter {self.name!r}: {key} must be a 2-D array; got "
                                     f"shape {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ParameterError(f"filter {self.name!r}: {key} has non-finite entries")
            a.setflags(write=False)
            arrays[key] = a
        n = arrays["A"].shape[0]
        expected = {"A": (n, n), "B": (n, 1), "C": (1, n), "D": (1, 1)}
        for key, shape in expected.items():
            if arrays[key].shape != shape:
                raise ParameterError(
                    f"filter {self.name!r}: {key} must have shape {shape} (A is {n} x {n}, "
                    f"one input, one output); got {arrays[key].shape}")
        for key, a in arrays.items():
            object.__setattr__(self, key, a)

    @property
    def order(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def frequency_response(self, frequency_hz: np.ndarray) -> np.ndarray:
        """Complex gain at ``frequency_hz`` [Hz]."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        n = self.order
        out = np.empty(f.shape, dtype=complex)
        for k, fk in enumerate(f):
            s = 2j * math.pi * fk
            x = np.linalg.solve(s * np.eye(n) - self.A, self.B)
            out[k] = (self.C @ x + self.D)[0, 0]
        return out


def _section(num: list[float], den: list[float]) -> tuple[np.ndarray, ...]:
    """State space of one proper section num/den (den monic or not), balanced."""
    den = np.asarray(den, dtype=float)
    num = np.asarray(num, dtype=float) / den[0]
    den = den / den[0]
    order = len(den) - 1
    num = np.concatenate([np.zeros(order + 1 - len(num)), num])
    d = num[0]
    rem = num[1:] - d * den[1:]
    # controllable canonical form
    A = np.zeros((order, order))
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(order - 1)
    B = np.zeros((order, 1))
    B[0, 0] = 1.0
    C = rem.reshape(1, order)
    D = np.array([[d]])
    # diagonal similarity scaling: each state scaled to the section's natural frequency
    import scipy.linalg  # here, not at the top: ``import regenopt`` does not need scipy

    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    T = np.diag(scale)
    Ti = np.diag(1.0 / scale)
    return Ti @ A @ T, Ti @ B, C @ T, D


def _cascade(sections: list[tuple[np.ndarray, ...]], name: str) -> StateSpaceFilter:
    """Series connection: u -> section[0] -> section[1] -> ... -> y."""
    A, B, C, D = sections[0]
    for A2, B2, C2, D2 in sections[1:]:
        n1, n2 = A.shape[0], A2.shape[0]
        A = np.block([[A, np.zeros((n1, n2))], [B2 @ C, A2]])
        B = np.vstack([B, B2 @ D])
        C = np.hstack([D2 @ C, C2])
        D = D2 @ D
    return StateSpaceFilter(A=A, B=B, C=C, D=D, name=name)


def _iso2631(name: str, f3: float, f4: float, step: bool) -> StateSpaceFilter:
    """An ISO 2631-1 Annex A weighting: band limits 0.4-100 Hz, the acceleration-velocity
    transition (f3, f4, Q4 = 0.63) and, for Wk, the upward step."""
    w = lambda f: 2.0 * math.pi * f  # noqa: E731
    q1 = 1.0 / math.sqrt(2.0)
    w1, w2, w3, w4, w5, w6 = w(0.4), w(100.0), w(f3), w(f4), w(2.37), w(3.35)
    q4, q5, q6 = 0.63, 0.91, 0.91
    sections = [
        # low-pass band limit first, so the cascade is strictly proper from its first section
        _section([w2**2], [1.0, w2 / q1, w2**2]),
        # acceleration-velocity transition (1 + s/w3)/(1 + s/(Q4 w4) + s^2/w4^2)
        _section([w4**2 / w3, w4**2], [1.0, w4 / q4, w4**2]),
    ]
    if step:
        # upward step (s^2 + w5 s/Q5 + w5^2)/(s^2 + w6 s/Q6 + w6^2): gain (f5/f6)^2 below
        # f5, 1 above f6 (this reproduces the standard's Table 3; with an extra (f6/f5)^2 the
        # weighting would be twice the tabulated values)
        sections.append(_section([1.0, w5 / q5, w5**2], [1.0, w6 / q6, w6**2]))
    # high-pass band limit s^2/(s^2 + w1 s/Q1 + w1^2)
    sections.append(_section([1.0, 0.0, 0.0], [1.0, w1 / q1, w1**2]))
    return _cascade(sections, name)


def _iso2631_wk() -> StateSpaceFilter:
    return _iso2631("iso2631", 12.5, 12.5, step=True)


def _iso2631_we() -> StateSpaceFilter:
    return _iso2631(ROTATIONAL_WEIGHTING, 1.0, 1.0, step=False)


def _zuo_nayfeh() -> StateSpaceFilter:
    num = np.array([80.03, 989.0, 0.02108])
    den = np.array([1.0, 78.92, 2412.0, 5614.0])
    poles = np.roots(den)
    real = poles[np.abs(poles.imag) < 1e-9].real
    if real.size == 3:
        # three real poles: one first-order section carrying the numerator's gain
        p = np.sort(real)
        quad = np.poly(p[1:])
        sections = [_section([1.0], [1.0, -p[0]]), _section(list(num), list(quad))]
    else:
        p_real = real[0]
        quad = np.real(np.poly(poles[np.abs(poles.imag) >= 1e-9]))
        sections = [_section([1.0], [1.0, -p_real]), _section(list(num), list(quad))]
    return _cascade(sections, "zuo-nayfeh")


_BUILDERS = {"iso2631": _iso2631_wk, "zuo-nayfeh": _zuo_nayfeh, ROTATIONAL_WEIGHTING: _iso2631_we}
_CACHE: dict[str, StateSpaceFilter] = {}


def comfort_filter(name: str) -> StateSpaceFilter:
    """The comfort weighting ``name`` (``"iso2631"`` or ``"zuo-nayfeh"``) in state space.

    Raises
    ------
    ParameterError
        If ``name`` is not a known weighting.
    """
    if name not in _BUILDERS:  # (iso2631-we is internal: not offered as a choice)
        raise ParameterError(
            f"weighting must be one of {', '.join(WEIGHTINGS)}; got {name!r}"
        )
    if name not in _CACHE:
        _CACHE[name] = _BUILDERS[name]()
    return _CACHE[name]
