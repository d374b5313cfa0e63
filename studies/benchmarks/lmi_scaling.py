"""Why regenopt.lmi scales the SDP: three formulations against the Riccati solution.

Run ``python -m studies.benchmarks.lmi_scaling`` (about 10 s). For the reference problem
(zuo2013-midsize, ISO 8608 class C, 60 mph, exact Wk, no passive damper) and a sweep of
weights it solves the H2 state-feedback SDP

* ``none``: SI units and the physical road intensity q;
* ``reference``: one pass scaled by the closed loop of the reference gain (the actuator as a
  damper √(k2 m2));
* ``self``: the default, rescaled from the previous pass until accepted;

with CLARABEL (and SCS for the unscaled one), and prints the solver status, the relative
error of the objective and of the gain against the LQR (scipy's solve_continuous_are) of
the same weighted problem. Benchmark script, not a test: it reports, it does not assert.
"""

from __future__ import annotations

import argparse
import time
import warnings
from typing import Sequence

import numpy as np
import scipy.linalg

import regenopt as ro
from regenopt import lmi


def riccati(plant: ro.LinearSystem, w: lmi.ActiveWeights) -> tuple[np.ndarray, float]:
    """LQR gain and cost of the weighted problem (the library's performance matrices)."""
    A = np.asarray(plant.A)
    Bw, Bu = np.asarray(plant.B)[:, :1], np.asarray(plant.B)[:, 1:2]
    Cz, Dz = lmi.performance_matrices(plant, w)
    Q, R, N = Cz.T @ Cz, Dz.T @ Dz, Cz.T @ Dz
    P = scipy.linalg.solve_continuous_are(A, Bu, Q, R, s=N)
    K = -np.linalg.solve(R, Bu.T @ P + N.T).ravel()
    return K, float(plant.q * (Bw.T @ P @ Bw)[0, 0])


def main(argv: Sequence[str] | None = None) -> int:
    """Status and accuracy of unscaled, reference-scaled and self-scaled SDPs."""
    parser = argparse.ArgumentParser(prog="python -m studies.benchmarks.lmi_scaling",
                                     description=main.__doc__)
    parser.add_argument("--points", type=int, default=4)
    args = parser.parse_args(argv)
    import cvxpy as cp

    probe = cp.Variable((2, 2), symmetric=True)
    sdp = cp.Problem(cp.Minimize(cp.trace(probe)), [probe >> np.eye(2)])
    sdp.solve()
    print(f"cvxpy {cp.__version__}: installed solvers {cp.installed_solvers()}; "
          f"solve() without solver= picks {sdp.solver_stats.solver_name} for an SDP; "
          f"regenopt.lmi uses {lmi.DEFAULT_SOLVER}")
    car = ro.get_vehicle("zuo2013-midsize")
    plant = lmi.active_plant(car, ro.Road.iso8608_class("C"), ro.mph(60))
    weights = (lmi.ActiveWeights(comfort=1, handling=1, stroke=1, force=1),
               *lmi.weight_sweep(args.points, handling_ratio=(1e-3, 1e3), stroke=0.1,
                                 force=1e-2))
    print(f"{'handling/comfort':>16}  {'formulation':<16} {'status':<20} {'passes':>6} "
          f"{'obj rel err':>11} {'gain rel err':>12} {'time [s]':>8}")
    for w in weights:
        K_ref, J_ref = riccati(plant, w)
        runs = [("none", "CLARABEL"), ("reference", "CLARABEL"), ("self", "CLARABEL")]
        if w is weights[0]:  # SCS (first order) is slow: one point
            runs = [("none", "SCS"), ("self", "SCS"), *runs]
        print(f"  LQR objective {J_ref:.6g}")
        for scaling, solver in runs:
            start = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    d = lmi.h2_state_feedback(plant, w, scaling=scaling, solver=solver,
                                              on_inaccurate="warn")
                    status, passes = d.status, d.passes
                    e_obj = abs(d.objective - J_ref) / J_ref
                    e_gain = float(np.max(np.abs(d.gain - K_ref)) / np.max(np.abs(K_ref)))
                    if not d.accurate:
                        status += " (rejected)"
                except ro.SolverError as exc:
                    status, passes, e_obj, e_gain = exc.status + " (error)", 0, np.nan, np.nan
                    print(f"    {solver}: {exc.hint}")
            dt = time.perf_counter() - start
            print(f"{w.handling / w.comfort:16.3g}  {scaling + '/' + solver:<16} "
                  f"{status:<20} {passes:>6} {e_obj:11.1e} {e_gain:12.1e} {dt:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
