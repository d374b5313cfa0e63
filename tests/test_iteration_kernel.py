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
import scipy.optimize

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


def _on_a_filter_pole(structure, values, ev):
    """(rear R_e, rear k2) that put a vehicle pole on the comfort filter's pole
    -11.57 + 17.59j (fsolve on the eigenvalues of the numeric A11)."""
    target = ev._lam[np.argmin(np.abs(ev._lam - (-11.565 + 17.587j)))]

    def miss(x):
        system = assemble(structure, dict(values, **{"rear.R_e": x[0], "rear.k2": x[1]}))
        e = np.linalg.eigvals(system.A[:ev.n1, :ev.n1])
        m = e[np.argmin(np.abs(e - target))] - target
        return [m.real, m.imag]

    x = scipy.optimize.fsolve(miss, [0.108, 29300.0], xtol=1e-14)
    assert max(map(abs, miss(x))) <= 1e-10
    return x


def _fast_checks(ev, d):
    """The fast path's checks, indices and (verdict, certain, recompute) per design."""
    P = np.vstack([d[k] for k in ev.varying])
    with np.errstate(invalid="ignore"):     # the wrong X22 on the pole: a negative variance
        checks, values = ev._fast(P, ev._delayed_vectors(None, d, P, delays=ev._head(P)[1]))
    return checks, values, ev._verdicts(checks)


def _h2_reference(structure, values, d, j):
    system = assemble(structure, dict(values, **{k: float(d[k][j]) for k in VARYING}))
    return system, h2.indices_from_covariance(system, h2.covariance(system))


def test_a_filter_pole_on_a_vehicle_pole_is_handed_over_and_keeps_the_certified_verdict(
        half_car):
    # rear R_e and k2 placed so that a vehicle pole sits on a comfort-filter pole (and 1e-6
    # away, relative, in R_e): the filter part of the delayed vector is ill-conditioned,
    # the balanced amplification far over the limit (the fast path's own indices lose about
    # 4e-17 times it: measured at 60 mph 1e-1 on the pole, 1.6e-8 at 1e-6 from it), the
    # designs recomputed: against lyapunov.stability and regenopt.h2 on the numeric model.
    # The certificate (residuals passed) stands as the verdict.
    structure, values, road, ev, delay = half_car
    r_e, k2 = _on_a_filter_pole(structure, values, ev)
    n = 2
    d = {"front.R_e": np.full(n, values["front.R_e"]), "rear.R_e": r_e * np.array([1.0, 1 + 1e-6]),
         "front.k2": np.full(n, values["front.k2"]), "rear.k2": np.full(n, k2),
         "front.L": np.full(n, values["front.L"]), "speed": np.full(n, values["speed"]),
         "q": np.full(n, values["q"])}
    checks, _, (stable, certain, redo) = _fast_checks(ev, d)
    assert np.all(checks[2] > 1e2 * ev.AMPLIFICATION_LIMIT), checks[2]
    assert np.all(checks[1] <= ev.RESIDUAL_TOLERANCE) and certain.all() and stable.all()
    assert redo.all()
    res = ev(d)
    for j in range(n):
        system, ref = _h2_reference(structure, values, d, j)
        assert lyapunov.stability(system.A).stable and res.stable[j] and not res.too_stiff[j]
        for k, v in res.indices.items():
            rtol = 5e-9 if k.endswith("liftoff_probability") else 1e-9
            assert v[j] == pytest.approx(ref[k], rel=rtol, abs=1e-15), (k, j)


def test_designs_near_a_filter_pole_stay_on_the_fast_path_and_equal_h2(half_car):
    # the designs near (not on) the filter pole: 1e-3 and 1e-2 relative in rear R_e from it,
    # and the 7 designs of the half-car benchmark (seed 10, N = 1e4) the amplification in
    # the model's units (largest |A11| entry, before) handed over at 1.1e6-2.5e6, here with
    # front L, speed and q at the fixture's values: the balanced amplification is below the
    # limit, nothing is recomputed, and the fast path's indices equal regenopt.h2's (within
    # 2.5e-11 measured), the benchmark's also those of Bartels-Stewart on the balanced model
    # (the two references differ by up to 4.5e-11 there; 1e-3 from the pole the balanced one
    # is off by 7e-9 itself: the pole coincidence makes its vehicle-filter coupling
    # ill-conditioned too)
    structure, values, road, ev, delay = half_car
    r_e, k2 = _on_a_filter_pole(structure, values, ev)
    bench = {"front.R_e": [2.8714, 13.4398, 71.6861, 11.5605, 17.9225, 26.5452, 0.5086],
             "rear.R_e": [0.1079, 0.1074, 0.1082, 0.1074, 0.1105, 0.1141, 0.1122],
             "front.k2": [37150.6, 21732.1, 15390.5, 14406.2, 14457.6, 13052.3, 27526.2],
             "rear.k2": [29347.1, 29100.7, 29440.0, 29261.4, 28259.6, 28198.2, 28224.7]}
    n = 9
    d = {"front.R_e": np.r_[values["front.R_e"], values["front.R_e"], bench["front.R_e"]],
         "rear.R_e": np.r_[r_e * 1.001, r_e * 1.01, bench["rear.R_e"]],
         "front.k2": np.r_[values["front.k2"], values["front.k2"], bench["front.k2"]],
         "rear.k2": np.r_[k2, k2, bench["rear.k2"]],
         "front.L": np.full(n, values["front.L"]), "speed": np.full(n, ro.mph(60)),
         "q": np.full(n, road.intensity(ro.mph(60)))}
    checks, fast, (stable, certain, redo) = _fast_checks(ev, d)
    assert not redo.any() and certain.all() and stable.all(), checks[2]
    assert np.all(checks[2] <= ev.AMPLIFICATION_LIMIT)
    assert checks[2][0] > 1e-2 * ev.AMPLIFICATION_LIMIT      # near: within a factor 100
    for j in range(n):
        system, ref = _h2_reference(structure, values, d, j)
        for q, k in enumerate(ev.index_names):
            rtol = 5e-9 if k.endswith("liftoff_probability") else 1e-9
            assert fast[q, j] == pytest.approx(ref[k], rel=rtol, abs=1e-15), (k, j)
        if j < 2:
            continue
        D = scipy.linalg.matrix_balance(system.A, permute=False, separate=True)[1][0]
        Q = lyapunov.noise_intensity(system) / D[:, None] / D[None, :]
        Xb = scipy.linalg.solve_continuous_lyapunov(system.A / D[:, None] * D[None, :],
                                                    -system.q * Q) * D[:, None] * D[None, :]
        balanced = h2.indices_from_covariance(system, Xb)
        for q, k in enumerate(ev.index_names):
            rtol = 5e-9 if k.endswith("liftoff_probability") else 1e-9
            assert fast[q, j] == pytest.approx(balanced[k], rel=rtol, abs=1e-15), (k, j)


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
