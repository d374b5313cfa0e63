"""Performance indices from one Lyapunov solve (the H2 analysis).

For ẋ = A x + B w with E[w(t) w(t+τ)] = q δ(τ) the stationary state covariance X solves

    A X + X Aᵀ + q B Bᵀ = 0,

and every index is a quadratic form of X: the mean square of an output y = c x is c X cᵀ, and a
mean power is a resistance or damping times a mean square. This module owns the Lyapunov sign
convention and the formulas of the indices, written once for floats and CasADi symbols.

Indices (per corner, SI units)
------------------------------
========================================  =====================================================
``comfort_weighted_rms_m_s2``             RMS body acceleration through the comfort weighting
``body_accel_rms_m_s2``                   unweighted RMS body acceleration
``handling_rms``                          RMS dynamic/static tyre load k1 z1/((m1 + m2) g)
``liftoff_probability``                   P(|η| >= 1) for Gaussian η (two-sided exceedance)
``stroke_rms_m``                          RMS suspension stroke x2 - x1
``suspension_velocity_rms_m_s``           RMS suspension velocity
``power_mechanical_W``                    mean power absorbed by the suspension element E[F v]
``power_electrical_W``                    mean power delivered to the load R_e E[i²]
``power_coil_loss_W``                     R E[i²]
``power_parasitic_W``                     c_p E[v²]
``power_passive_W``                       c_0 E[v²] (or c E[v²] for a passive damper)
``efficiency``                            power_electrical_W / power_mechanical_W
``current_rms_A``                         RMS coil current
``voltage_rms_V``                         RMS voltage across the load, R_e i
``emf_rms_V``                             RMS back-EMF M k_e (v2 - v1)
``force_rms_N``                           RMS electromagnetic (or damper) force
========================================  =====================================================

Electrical indices are ``None`` for a passive damper.

Examples
--------
>>> import regenopt as ro
>>> car = ro.get_vehicle("zuo2013-midsize")
>>> perf = ro.evaluate(car, ro.ViscousDamper(c=1388.0), ro.Road.zuo2013(64e-7), ro.mph(60),
...                    weighting="zuo-nayfeh")
>>> round(perf.suspension_velocity_rms_m_s, 4)   # sqrt(pi Gr V k1 / c2)
0.266
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import scipy.linalg
import scipy.special

from .errors import ModelError
from .model import LinearSystem, Suspension, build_model
from .params import QuarterCar
from .road import Road

__all__ = [
    "INDEX_UNITS",
    "Performance",
    "covariance",
    "indices_from_covariance",
    "evaluate",
]

INDEX_UNITS: dict[str, str] = {
    "comfort_weighted_rms_m_s2": "m/s^2",
    "body_accel_rms_m_s2": "m/s^2",
    "handling_rms": "-",
    "liftoff_probability": "-",
    "stroke_rms_m": "m",
    "suspension_velocity_rms_m_s": "m/s",
    "power_mechanical_W": "W",
    "power_electrical_W": "W",
    "power_coil_loss_W": "W",
    "power_parasitic_W": "W",
    "power_passive_W": "W",
    "efficiency": "-",
    "current_rms_A": "A",
    "voltage_rms_V": "V",
    "emf_rms_V": "V",
    "force_rms_N": "N",
}
"""Every index and its unit; the names are those of ``regenopt evaluate --json``."""

ELECTRICAL_INDICES = ("power_electrical_W", "power_coil_loss_W", "power_parasitic_W",
                      "efficiency", "current_rms_A", "voltage_rms_V", "emf_rms_V")

#: Damping ratio below which a mode counts as undamped in the stability test.
_STABILITY_MARGIN = 1e-10
#: Eigenvalue ratio max|λ| / min(-Re λ) above which the covariance is refused (its error
#: would be of order ratio x machine epsilon), and above which a warning is given.
_SPREAD_LIMIT = 1e16
_SPREAD_WARN = 1e12


def covariance(system: LinearSystem) -> np.ndarray:
    """Stationary state covariance X of a numeric model [state units squared].

    Solves A X + X Aᵀ + q B Bᵀ = 0 (Bartels-Stewart, :func:`scipy.linalg.solve_continuous_lyapunov`).

    Raises
    ------
    ModelError
        If A is not asymptotically stable (then no stationary covariance exists).
    """
    A = np.asarray(system.A, dtype=float)
    B = np.asarray(system.B, dtype=float)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ModelError("model matrices are not finite: a parameter is too large or too "
                         "small for double precision")
    eig = np.linalg.eigvals(A)
    # each mode must be damped: Re(lambda) < -margin |lambda| (scale-free per mode, so a very
    # fast electrical pole does not hide a slow stable one, and an undamped pair is caught)
    ratio = eig.real / np.maximum(np.abs(eig), np.finfo(float).tiny)
    k = int(np.argmax(ratio))
    if not ratio[k] < -_STABILITY_MARGIN:
        raise ModelError(
            f"model is not asymptotically stable (eigenvalue {eig[k]:.4g} 1/s has damping "
            f"ratio {-ratio[k]:.2g}): mean-square responses are unbounded; check for zero "
            "damping"
        )
    spread = float(np.max(np.abs(eig)) / np.min(-eig.real))
    if spread > _SPREAD_LIMIT:
        raise ModelError(
            f"model too stiff for double precision: eigenvalues from {np.min(-eig.real):.3g} "
            f"to {np.max(np.abs(eig)):.3g} 1/s (ratio {spread:.2g} > {_SPREAD_LIMIT:.0e}); "
            "an extreme damping, load resistance or cutoff makes the covariance meaningless"
        )
    if spread > _SPREAD_WARN:
        warnings.warn(
            f"model is very stiff (eigenvalue ratio {spread:.2g}): the covariance may lose up "
            f"to {math.log10(spread) - 12:.0f}+ significant digits", RuntimeWarning, stacklevel=2,
        )
    Bw = B[:, :1]  # the white road input; an actuator input, if any, is not noise
    # unit intensity, scaled afterwards: no overflow for extreme q
    X = scipy.linalg.solve_continuous_lyapunov(A, -(Bw @ Bw.T))
    X = float(system.q) * 0.5 * (X + X.T)
    if not np.all(np.isfinite(X)):
        raise ModelError("state covariance overflows double precision: the road intensity "
                         f"q = {float(system.q):.3g} m^2/s is too large")
    return X


class _NumpyOps:
    sqrt = staticmethod(np.sqrt)

    @staticmethod
    def erfc(x: Any) -> Any:
        return scipy.special.erfc(x)

    @staticmethod
    def is_zero(x: Any) -> bool:
        return bool(np.all(np.asarray(x, dtype=float) == 0.0))


class _CasadiOps:
    def __init__(self) -> None:
        import casadi as ca

        self.ca = ca
        self.sqrt = ca.sqrt
        self.erfc = lambda x: 1 - ca.erf(x)

    def is_zero(self, x: Any) -> bool:
        ca = self.ca
        if not isinstance(x, (ca.SX, ca.MX, ca.DM)):
            x = ca.DM(x)
        return bool(x.is_zero())


def indices_from_covariance(
    system: LinearSystem,
    X: Any,
    *,
    backend: Literal["numpy", "casadi"] = "numpy",
) -> dict[str, Any]:
    """All performance indices as functions of the state covariance ``X``.

    The same formulas serve floats (``backend="numpy"``) and CasADi expressions
    (``backend="casadi"``), e.g. with ``X`` an NLP variable constrained by the Lyapunov equation.

    Parameters
    ----------
    system : LinearSystem
    X : array or casadi matrix
        State covariance, (n, n).
    backend : {"numpy", "casadi"}

    Returns
    -------
    dict
        Keys of :data:`INDEX_UNITS` that apply (electrical ones only for a transducer; the
        comfort index only with a weighting). A mean square with white-noise feed-through is
        ``inf`` (numpy, with a warning); the CasADi path raises :class:`ModelError` instead.
    """
    ops = _NumpyOps() if backend == "numpy" else _CasadiOps()
    p = system.parameters

    def mean_square(name: str) -> Any:
        k = system.output_index(name)
        c = system.C[k, :]
        d = system.D[k, 0]
        if not ops.is_zero(d):
            if backend != "numpy":
                raise ModelError(
                    f"output {name!r} has a direct feed-through of white noise: infinite "
                    "mean square (e.g. tyre damping with an inerter)"
                )
            warnings.warn(
                f"output {name!r} has a direct feed-through of white road velocity; its "
                "mean square is infinite", RuntimeWarning, stacklevel=3,
            )
            return math.inf
        if backend == "numpy":
            c = np.asarray(c, dtype=float).reshape(1, -1)
            return float((c @ X @ c.T)[0, 0])
        return (c @ X @ c.T)[0, 0]

    def mean_product(a: str, b: str) -> Any:
        """E[y_a y_b] for two outputs without feed-through."""
        ca_, cb_ = system.C[system.output_index(a), :], system.C[system.output_index(b), :]
        if backend == "numpy":
            ca_ = np.asarray(ca_, dtype=float).reshape(1, -1)
            cb_ = np.asarray(cb_, dtype=float).reshape(1, -1)
            return float((ca_ @ X @ cb_.T)[0, 0])
        return (ca_ @ X @ cb_.T)[0, 0]

    ms_v = mean_square("suspension_velocity")
    ms_eta = mean_square("tyre_load_ratio")
    handling = ops.sqrt(ms_eta)
    out: dict[str, Any] = {}
    if system.structure.weighting is not None:
        out["comfort_weighted_rms_m_s2"] = ops.sqrt(mean_square("comfort_weighted"))
    out["body_accel_rms_m_s2"] = ops.sqrt(mean_square("body_acceleration"))
    out["handling_rms"] = handling
    out["liftoff_probability"] = ops.erfc(1.0 / (handling * math.sqrt(2.0)))
    out["stroke_rms_m"] = ops.sqrt(mean_square("stroke"))
    out["suspension_velocity_rms_m_s"] = ops.sqrt(ms_v)
    ms_force = mean_square("transducer_force")
    out["force_rms_N"] = ops.sqrt(ms_force)
    if system.structure.transducer:
        ms_i = mean_square("current")
        p_elec = p["R_e"] * ms_i
        p_coil = p["R"] * ms_i
        p_par = p["c_p"] * ms_v
        p_pas = p["c_0"] * ms_v
        # mechanical power in = E[F v]: the transducer's share is E[F_em v], which equals the
        # electrical dissipation (R + R_e) E[i²] when k_e = k_t (energy-conserving machine)
        p_mech = (p["c_p"] + p["c_0"]) * ms_v + mean_product("transducer_force",
                                                            "suspension_velocity")
        out.update(
            power_mechanical_W=p_mech,
            power_electrical_W=p_elec,
            power_coil_loss_W=p_coil,
            power_parasitic_W=p_par,
            power_passive_W=p_pas,
            efficiency=p_elec / p_mech,
            current_rms_A=ops.sqrt(ms_i),
            voltage_rms_V=ops.sqrt(mean_square("load_voltage")),
            emf_rms_V=ops.sqrt(mean_square("emf")),
        )
    else:
        p_mech = p["c"] * ms_v
        out.update(power_mechanical_W=p_mech, power_passive_W=p_mech)
    return out


@dataclass(frozen=True)
class Performance:
    """Performance indices of one design at one operating condition (per corner, SI units).

    Index attributes are those of :data:`INDEX_UNITS` (``None`` where they do not apply);
    the others record the condition: ``road_convention``, ``road_intensity_q`` [m^2/s],
    ``speed_m_s`` [m/s] (None for a model assembled without one), ``weighting``, ``road_label``.
    """

    comfort_weighted_rms_m_s2: float | None
    body_accel_rms_m_s2: float
    handling_rms: float
    liftoff_probability: float
    stroke_rms_m: float
    suspension_velocity_rms_m_s: float
    power_mechanical_W: float
    power_electrical_W: float | None
    power_coil_loss_W: float | None
    power_parasitic_W: float | None
    power_passive_W: float
    efficiency: float | None
    current_rms_A: float | None
    voltage_rms_V: float | None
    emf_rms_V: float | None
    force_rms_N: float
    road_convention: str
    road_intensity_q: float
    speed_m_s: float | None
    weighting: str | None
    road_label: str

    def as_dict(self) -> dict[str, Any]:
        """Plain dictionary (JSON-ready)."""
        return asdict(self)

    def indices(self) -> dict[str, float | None]:
        """Only the indices, keyed as in :data:`INDEX_UNITS`."""
        return {k: getattr(self, k) for k in INDEX_UNITS}


def performance_of(system: LinearSystem) -> Performance:
    """Evaluate every index of a numeric :class:`LinearSystem`."""
    X = covariance(system)
    values = {k: float(v) for k, v in indices_from_covariance(system, X).items()}
    row: dict[str, Any] = {k: values.get(k) for k in INDEX_UNITS}
    md = system.metadata
    return Performance(
        **row,
        road_convention=md.get("road_convention", ""),
        road_intensity_q=float(system.q),
        speed_m_s=md.get("speed_m_s"),
        weighting=system.structure.weighting,
        road_label=md.get("road", {}).get("label", ""),
    )


def evaluate(
    vehicle: QuarterCar,
    suspension: Suspension,
    road: Road,
    speed: float,
    *,
    weighting: str | None = "iso2631",
) -> Performance:
    """Performance indices of ``vehicle`` with ``suspension`` on ``road`` at ``speed`` [m/s].

    Parameters
    ----------
    vehicle : QuarterCar
    suspension : ViscousDamper or Transducer
    road : Road
    speed : float
        Vehicle speed [m/s] (see :func:`regenopt.mph`, :func:`regenopt.kmh`).
    weighting : {"iso2631", "zuo-nayfeh", None}
        Comfort weighting; None skips the comfort index.

    Returns
    -------
    Performance

    Raises
    ------
    ParameterError
        For invalid inputs (speed <= 0, unset load resistance ...).
    ModelError
        If the model is not asymptotically stable.
    """
    return performance_of(build_model(vehicle, suspension, road, speed, weighting=weighting))
