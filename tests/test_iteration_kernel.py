"""Tests of the compiled loop kernels (regenopt.compiled.Iteration) and of the half car's
delayed-vector kernel built on them (regenopt.lyapunov.expm_times_iteration).

References: for the small iteration, R0^(2^count) of a scaled rotation in closed form; for
the half car, e^{A11 τ} b1 by scipy.linalg.expm per design, the verdict of
regenopt.lyapunov.stability on the numeric A, and the indices of regenopt.h2 on the numeric
model (h2.covariance: Bartels-Stewart with the exact delay term, what regenopt.h2.evaluate
runs). The kernels are compiled into a cache directory of this module's own.
"""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

import regenopt as ro
from regenopt import h2, lyapunov
from regenopt.batch import BatchEvaluator, _Replay
from regenopt.compiled import Iteration, compile_functions, find_compiler
from regenopt.model import assemble, model_parameters, model_structure

pytestmark = pytest.mark.skipif(find_compiler()[0] is None, reason="no C compiler")


def _squaring_iteration(max_steps: int) -> Iteration:
    """inputs (a, b, c, d, count) -> R0 = [[a, b], [c, d]] squared count times, and a + d."""
    x = ca.SX.sym("x", 5)
    R0 = ca.reshape(x[:4], 2, 2)
    init = ca.Function("init", [x], [ca.vec(R0), x[4], x[0] + x[3]])
    r = ca.SX.sym("r", 4)
    Rm = ca.reshape(r, 2, 2)
    step = ca.Function("step", [r], [ca.vec(ca.mtimes(Rm, Rm))])
    carry = ca.SX.sym("c", 1)
    finish = ca.Function("finish", [r, carry], [r, carry])
    return Iteration(init, step, finish, max_steps)


def test_iteration_kernel_squares_each_point_its_own_number_of_times(kernel_cache):
    it = _squaring_iteration(max_steps=5)
    compiled, detail = compile_functions({"sq": it}, threads=2)
    assert compiled is not None, detail
    rng = np.random.default_rng(3)
    # 8203 points: two threads (4096 points each at least), windows of 64 and a partial one
    N = 2 * 4096 + 11
    # R0 = s [[cos t, -sin t], [sin t, cos t]]: R0^(2^k) = s^(2^k) rotation by 2^k t
    s, t = rng.uniform(0.9, 1.1, N), rng.uniform(-np.pi, np.pi, N)
    R0 = np.vstack([s * np.cos(t), s * np.sin(t), -s * np.sin(t), s * np.cos(t)])
    count = rng.integers(0, 8, N).astype(float)        # 6 and 7: capped at max_steps = 5
    count[::97] = np.nan                                # no step
    got_R, got_trace = compiled["sq"](np.vstack([R0, count]))
    steps = np.where(np.isnan(count), 0, np.minimum(count, 5)).astype(int)
    p = 2.0 ** steps
    ref = s ** p * np.vstack([np.cos(p * t), np.sin(p * t), -np.sin(p * t), np.cos(p * t)])
    assert np.max(np.abs(got_R - ref) / s ** p) <= 1e-13
    np.testing.assert_array_equal(got_trace[0], R0[0] + R0[3])
    # the numpy replay of the same iteration: the same numbers to the last bit
    rep_R, rep_trace = it.replay(_Replay)(np.vstack([R0, count]))
    np.testing.assert_array_equal(got_R, rep_R)
    np.testing.assert_array_equal(got_trace, rep_trace)
    # a small batch (one partial block) gives the same numbers as within the large one
    few_R, _ = compiled["sq"](np.vstack([R0, count])[:, 100:105])
    np.testing.assert_array_equal(few_R, got_R[:, 100:105])


def test_iteration_parts_must_fit_together():
    it = _squaring_iteration(3)
    bad = Iteration(it.init, it.finish, it.finish, 3)        # a step with two inputs
    with pytest.raises(ValueError, match="iteration 'bad': init, step and finish do not fit"):
        compile_functions({"bad": bad})


# --- the half car's delayed vector --------------------------------------------------------

VARYING = ("front.R_e", "rear.R_e", "front.k2", "rear.k2", "front.L", "speed", "q")


def _half_car_designs(n: int, seed: int, road: ro.Road) -> tuple[dict, np.ndarray]:
    """n designs: R_e 0.01-1000 Ohm and L 0.2-20 mH (log-uniform), k2 5-60 kN/m, speed
    2-40 m/s; kind 0 the box, 1 a negative rear k2 (unstable), 2 front L 1e-7-1e-6 H (a pole of
    1e7-1e9 1/s: more squarings than the kernel holds, handed to numpy; spread 1e7-1e9)."""
    rng = np.random.default_rng(seed)
    d = {"front.R_e": 10 ** rng.uniform(-2, 3, n), "rear.R_e": 10 ** rng.uniform(-2, 3, n),
         "front.k2": rng.uniform(5e3, 6e4, n), "rear.k2": rng.uniform(5e3, 6e4, n),
         "front.L": 10 ** rng.uniform(np.log10(2e-4), np.log10(2e-2), n),
         "speed": rng.uniform(2.0, 40.0, n)}
    kind = np.zeros(n, dtype=int)
    kind[: n // 10] = 1
    d["rear.k2"][: n // 10] = -rng.uniform(1e4, 3e4, n // 10)
    kind[n // 10: n // 5] = 2
    d["front.L"][n // 10: n // 5] = 10 ** rng.uniform(-7, -6, n // 10)
    d["q"] = np.array([road.intensity(v) for v in d["speed"]])
    return d, kind


@pytest.fixture(scope="module")
def half_car(kernel_cache):
    """The half car's batch evaluator (replayed main graph) and its compiled delay kernel."""
    car = ro.get_vehicle("zuo2013-half-car")
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    structure = model_structure(car, tr, road, "iso2631")
    values = model_parameters(car, tr, road, 20.0)
    ev = BatchEvaluator(structure, values, VARYING, backend="replay")
    assert isinstance(ev._delay_function, Iteration)
    kernels, detail = compile_functions({"delay": ev._delay_function})
    assert kernels is not None, detail
    return structure, values, road, ev, kernels["delay"]


def test_half_car_delay_kernel_equals_scipy_expm_and_hands_over_the_rest(half_car,
                                                                        monkeypatch):
    structure, values, road, ev, delay = half_car
    d, kind = _half_car_designs(1000, 20261215, road)
    P = np.vstack([d[k] for k in ev.varying])
    out = ev._model(P)
    G, nu = delay(P)
    # the replay of the same iteration: the same numbers to the last bit
    G_r, nu_r = ev._delay_function.replay(_Replay)(P)
    np.testing.assert_array_equal(G, G_r)
    np.testing.assert_array_equal(nu, nu_r)
    covered = nu[0] <= lyapunov.PADE7_TARGET
    n1 = ev.n1
    dl = out[ev._mo["delays"]]
    b1 = out[ev._mo["b1"]].reshape(ev._n_channels, n1, -1)
    # covered: the designs whose ‖D⁻¹ A11 D τ‖₁ needs at most DELAY_SQUARINGS squarings of
    # the degree-7 approximant (the others, most stiff ones among them, are handed over to
    # numpy)
    D = ev._balance
    needed = []
    for j in range(P.shape[1]):
        A11 = np.zeros((n1, n1))
        A11[ev._a11_at] = out[0][:, j]
        norm = np.abs(A11 / D[:, None] * D[None, :]).sum(axis=0).max() * (dl[1, j] - dl[0, j])
        needed.append(lyapunov.squarings_for(norm, lyapunov.PADE7_TARGET))
    np.testing.assert_array_equal(covered, np.array(needed) <= ev.DELAY_SQUARINGS)
    assert covered.sum() > 700 and (~covered[kind == 2]).sum() > 50
    # rounding in up to 16 squarings, on the stable designs: 1.8e-10 of max |g1| at worst
    # (design 901, R_e 135 / 0.025 Ohm; lyapunov.expm_times_batch 5e-11 there; the 16 masked
    # squarings of lyapunov.expm_times_casadi up to 1.4e-10 on these designs), 2.5e-13
    # typically (the unstable ones' exponentials lose more: 5e-10, numpy's 4e-10)
    errors = []
    for j in np.flatnonzero(covered & (kind != 1)):
        A11 = np.zeros((n1, n1))
        A11[ev._a11_at] = out[0][:, j]
        ref = scipy.linalg.expm(A11 * (dl[1, j] - dl[0, j])) @ b1[0, :, j]
        errors.append(np.max(np.abs(G[:, j] - ref)) / np.max(np.abs(ref)))
    assert max(errors) <= 3e-10 and np.median(errors) <= 1e-12
    # the evaluator takes the kernel's vectors where they are covered, numpy's elsewhere
    monkeypatch.setattr(ev, "_delay", delay)
    with_kernel = ev._delayed_vectors(out, d, P)
    monkeypatch.setattr(ev, "_delay", None)
    numpy_only = ev._delayed_vectors(out, d, P)
    np.testing.assert_array_equal(with_kernel[:, covered], G[:, covered])
    np.testing.assert_array_equal(with_kernel[:, ~covered], numpy_only[:, ~covered])


def test_half_car_with_the_delay_kernel_equals_h2_with_the_same_verdicts(half_car, monkeypatch):
    structure, values, road, ev, delay = half_car
    d, kind = _half_car_designs(1000, 7, road)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        numpy_delay = ev(d)
        monkeypatch.setattr(ev, "_delay", delay)
        res = ev(d)
    np.testing.assert_array_equal(res.stable, numpy_delay.stable)
    P = np.vstack([d[k] for k in ev.varying])
    covered = delay(P)[1][0] <= lyapunov.PADE7_TARGET      # g1 from the kernel
    for k in res.indices:
        np.testing.assert_allclose(res.indices[k], numpy_delay.indices[k], rtol=1e-10,
                                   atol=1e-16, err_msg=k)
    # against regenopt.h2 on the numeric model: every unstable and stiff design, 100 others
    rng = np.random.default_rng(1)
    sample = np.concatenate([np.flatnonzero(kind != 0),
                             rng.choice(np.flatnonzero(kind == 0), 100, replace=False)])
    worst = 0.0
    for j in sample:
        system = assemble(structure, dict(values, **{k: float(d[k][j]) for k in VARYING}))
        verdict = lyapunov.stability(system.A)
        assert bool(res.stable[j]) == verdict.stable, j
        assert verdict.stable == (kind[j] != 1), j
        if not verdict.stable:
            assert all(np.isinf(v[j]) for v in res.indices.values()), j
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            ref = h2.indices_from_covariance(system, h2.covariance(system))
        for k, v in res.indices.items():
            # lift-off probability: erfc of 1/(sqrt(2) s) amplifies the error of s, and its
            # CasADi form 1 - erf(.) has an absolute error of 1e-16 (regenopt.batch Notes)
            # the stiff designs (their delayed vectors by numpy: more than 16 squarings) and
            # those with a spread above 1e7 lose digits in every double-precision method
            # (tests/test_fast_paths.py; design 133, front L = 2.4e-7 H: 1.4e-8 from h2 on
            # main as well)
            tight = covered[j] and verdict.spread <= 1e7
            rtol = (5e-9 if k.endswith("liftoff_probability") else 1e-9) * (
                1.0 if tight else 1e5)
            assert v[j] == pytest.approx(ref[k], rel=rtol, abs=1e-15), (k, j, kind[j])
            if tight and ref[k] != 0.0 and not k.endswith("liftoff_probability"):
                worst = max(worst, abs(v[j] - ref[k]) / abs(ref[k]))
    print(f"largest relative difference from regenopt.h2, spread <= 1e7: {worst:.1e}")


def test_designs_recomputed_for_the_amplification_check_keep_the_certified_verdict(half_car):
    # rear R_e near 0.1 Ohm puts a vehicle pole near a comfort-filter pole: the fast path
    # hands such designs to the robust path for the amplification check alone; their
    # certificate (residuals passed) stands as the verdict, the covariance is the robust
    # path's: against lyapunov.stability and regenopt.h2 on the numeric model
    structure, values, road, ev, delay = half_car
    rng = np.random.default_rng(5)
    n = 400
    d = {"front.R_e": 10 ** rng.uniform(-1, 2, n), "rear.R_e": rng.uniform(0.1, 0.12, n),
         "front.k2": rng.uniform(1e4, 4e4, n), "rear.k2": rng.uniform(1e4, 4e4, n),
         "front.L": np.full(n, 2e-3), "speed": np.full(n, 26.8)}
    d["q"] = np.array([road.intensity(v) for v in d["speed"]])
    P = np.vstack([d[k] for k in ev.varying])
    checks, _ = ev._fast(P, ev._delayed_vectors(None, d, P, delays=ev._head(P)[1]))
    stable, certain, redo = ev._verdicts(checks)
    amplified = np.flatnonzero(certain & stable & (checks[1] <= ev.RESIDUAL_TOLERANCE)
                               & ~(checks[2] <= ev.AMPLIFICATION_LIMIT))
    assert amplified.size >= 5
    res = ev(d)
    for j in amplified[:5]:
        system = assemble(structure, dict(values, **{k: float(d[k][j]) for k in VARYING}))
        assert lyapunov.stability(system.A).stable and res.stable[j] and not res.too_stiff[j]
        ref = h2.indices_from_covariance(system, h2.covariance(system))
        for k, v in res.indices.items():
            rtol = 5e-9 if k.endswith("liftoff_probability") else 1e-9
            assert v[j] == pytest.approx(ref[k], rel=rtol, abs=1e-15), (k, j)


def test_half_car_evaluator_comes_back_from_the_graph_cache(half_car):
    # the built half-car evaluator (its Iteration and head graph) pickled into the graph cache
    # and loaded again, kernels made anew: the same numbers as the evaluator built here
    from regenopt import batch

    structure, values, road, ev, _ = half_car
    d, _ = _half_car_designs(40, 11, road)
    first = batch.cached_evaluator(structure, values, VARYING)
    batch._EVALUATORS.clear()
    again = batch.cached_evaluator(structure, values, VARYING)
    assert first.metadata["graph"].startswith("built, cached")
    assert again.metadata["graph"].startswith("cached ")
    assert isinstance(again._delay_function, Iteration)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        a, b = ev(d), again(d)
    for k in a.indices:
        np.testing.assert_array_equal(a.indices[k], b.indices[k])
