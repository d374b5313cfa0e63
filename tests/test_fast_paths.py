"""Tests of the fast evaluation paths of regenopt.batch: the compiled kernel (regenopt.compiled)
and the numpy replay, against the reference path.

Reference: the per-design H2 analysis of regenopt.h2 on the numeric model of THE builder
(``regenopt.h2.covariance``, scipy Bartels-Stewart on the full 13-state model, then
``indices_from_covariance``, which is what ``regenopt.h2.evaluate`` runs), and the verdict of
``regenopt.lyapunov.stability`` on the numeric A (stable, and refused as too stiff above
``SPREAD_LIMIT``). The benchmark ``python -m studies.benchmarks.batch_vs_control`` runs the
same check on all 10^4 designs; here every path evaluates all 10^4 and a stratified sample of
them is compared with the reference.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
import scipy.linalg

import regenopt as ro
from regenopt import h2, lyapunov
from regenopt.batch import BatchEvaluator
from regenopt.errors import ModelError, ParameterError
from regenopt.model import assemble, model_parameters, model_structure
# the benchmark's mix of designs: stable, unstable, near-stiff, very stiff, over-stiff
from studies.benchmarks.batch_vs_control import check_designs

SPEED = ro.mph(60)
VARYING = ("R_e", "M", "k2", "c_0", "L")


@pytest.fixture(scope="module")
def setup():
    car = ro.get_vehicle("zuo2013-midsize")
    tr = ro.get_transducer("ref-ballscrew").with_load(5.0)
    road = ro.Road.iso8608_class("C")
    return model_structure(car, tr, road, "iso2631"), model_parameters(car, tr, road, SPEED)


@pytest.fixture(scope="module")
def compiled(setup, kernel_cache):
    return BatchEvaluator(*setup, VARYING, backend="compiled")


@pytest.fixture(scope="module")
def replay(setup):
    return BatchEvaluator(*setup, VARYING, backend="replay")


def balanced_covariance(system) -> np.ndarray:
    """The covariance by Bartels-Stewart on the balanced model D⁻¹ A D (a second method)."""
    D = scipy.linalg.matrix_balance(system.A, permute=False, separate=True)[1][0]
    A = system.A / D[:, None] * D[None, :]
    B = system.B[:, system.noise_columns] / D[:, None]
    X = scipy.linalg.solve_continuous_lyapunov(A, -system.q * B @ B.T)
    return X * D[:, None] * D[None, :]


def evaluate_quietly(evaluator, designs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return evaluator(designs)


def test_compiled_and_replay_equal_the_reference_on_random_designs(setup, compiled, replay):
    structure, values = setup
    designs, kind = check_designs(10_000, 20261215)
    fast = evaluate_quietly(compiled, designs)
    slow = evaluate_quietly(replay, designs)
    assert fast.metadata["path"] == "compiled" and slow.metadata["path"] == "replay"
    # the two paths on all 10^4 designs: same verdicts, the same numbers
    np.testing.assert_array_equal(fast.stable, slow.stable)
    np.testing.assert_array_equal(fast.too_stiff, slow.too_stiff)
    for k in fast.indices:
        atol = 1e-15 if k == "liftoff_probability" else 0.0
        np.testing.assert_allclose(fast.indices[k], slow.indices[k], rtol=1e-10, atol=atol,
                                   err_msg=k)
    # a stratified sample against the reference: every kind of design
    rng = np.random.default_rng(7)
    sample = np.concatenate([rng.choice(np.flatnonzero(kind == k), size, replace=False)
                             for k, size in ((0, 100), (1, 30), (2, 30), (3, 20), (4, 10))])
    seen = set()
    for j in sample:
        v = dict(values, **{k: float(designs[k][j]) for k in VARYING})
        system = assemble(structure, v)
        verdict = lyapunov.stability(system.A)
        refused = verdict.stable and verdict.spread > lyapunov.SPREAD_LIMIT
        assert bool(fast.stable[j]) == verdict.stable, j
        assert bool(fast.too_stiff[j]) == refused, j
        seen.add((verdict.stable, refused,
                  verdict.stable and verdict.spread > lyapunov.SPREAD_WARN))
        if not verdict.stable or refused:
            assert all(np.isinf(x[j]) for x in fast.indices.values()), j
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)   # "very stiff": digits may be lost
            ref = h2.indices_from_covariance(system, h2.covariance(system))
            balanced = h2.indices_from_covariance(system, balanced_covariance(system))
        # Two second methods: h2.covariance (Bartels-Stewart on the model as built) and
        # Bartels-Stewart on the balanced model. They differ from each other by up to 2.5e-10
        # on the box designs (design 4890: stroke 0.0078223529921 and 0.0078223529941, the
        # batch 0.0078223529941; design 8730: comfort 0.93057233365 and 0.93057233349, the
        # batch 0.93057233367), and h2.covariance loses digits as the spread grows (design
        # 3744, L = 1.8e-10 H, spread 3.6e9: comfort 3.528033 against 3.5281116 balanced, the
        # batch 3.5281117). Above SPREAD_WARN all of them lose digits (h2's answers for
        # L = 1e-13 and 3e-14 H differ by 4 % where the physics changes by 1e-10). The batch
        # is within 1e-10 of one of the two up to a spread of 1e7 (every box design) and
        # within 1e-9 of h2 there; within 1e-4 of one of them up to SPREAD_WARN (3744: stroke
        # 2e-5 from both); finite and
        # within 50 % above it.
        for k, x in fast.indices.items():
            # the lift-off probability erfc(1/(sqrt(2) s)) of the RMS tyre-load ratio s turns
            # a relative error e of s into about (2/s^2) e (20 e at s = 0.3), and its CasADi
            # form 1 - erf(.) has an absolute error of 1e-16
            scale = 1e2 if k == "liftoff_probability" else 1.0
            atol = 1e-15 if k == "liftoff_probability" else 0.0
            if verdict.spread > lyapunov.SPREAD_WARN:
                assert x[j] == pytest.approx(ref[k], rel=0.5), (k, j, kind[j])
                continue
            rtol = 1e-10 if verdict.spread <= 1e7 else 1e-4
            if verdict.spread <= 1e7:
                assert x[j] == pytest.approx(ref[k], rel=1e-9 * scale, abs=atol), (k, j)
            best = min(abs(x[j] - ref[k]), abs(x[j] - balanced[k]))
            assert best <= rtol * scale * abs(ref[k]) + atol, (k, j, kind[j])
    # the sample has stable, unstable, very stiff and refused designs
    assert {(True, False, False), (False, False, False), (True, False, True),
            (True, True, True)} <= seen


def test_partial_blocks_and_threads_give_the_same_numbers(setup, compiled, replay,
                                                          kernel_cache):
    designs, _ = check_designs(13, 3)       # 13 = one block of 8 designs and a partial one
    a, b = evaluate_quietly(compiled, designs), evaluate_quietly(replay, designs)
    for k in a.indices:
        np.testing.assert_allclose(a.indices[k], b.indices[k], rtol=1e-12, atol=1e-16)
    two = BatchEvaluator(*setup, VARYING, backend="compiled", threads=2)
    assert two.metadata["detail"].startswith("cached ")        # compiled once, by `compiled`
    designs, _ = check_designs(2 * 4096 + 5, 4)
    one, both = evaluate_quietly(compiled, designs), evaluate_quietly(two, designs)
    for k in one.indices:
        np.testing.assert_array_equal(one.indices[k], both.indices[k])


def test_auto_compiles_at_the_first_large_batch(setup, kernel_cache, monkeypatch):
    structure, values = setup
    ev = BatchEvaluator(structure, values, ("R_e", "k2"))
    assert ev.metadata["path"] == "replay", (ev.metadata, os.environ.get("REGENOPT_CACHE_DIR"))
    assert f"first batch of {ev.AUTO_COMPILE_DESIGNS} designs" in ev.metadata["detail"]
    small = ev({"R_e": [1.0, 5.0], "k2": [2e4, 3e4]})
    assert small.metadata["path"] == "replay"
    n = ev.AUTO_COMPILE_DESIGNS
    big = ev({"R_e": np.geomspace(0.1, 100, n), "k2": np.linspace(1e4, 4e4, n)})
    assert big.metadata["path"] == "compiled" and ev.metadata["path"] == "compiled"
    ref = BatchEvaluator(structure, values, ("R_e", "k2"), backend="replay")(
        {"R_e": np.geomspace(0.1, 100, n), "k2": np.linspace(1e4, 4e4, n)})
    for k in ref.indices:
        np.testing.assert_allclose(big.indices[k], ref.indices[k], rtol=1e-12, atol=1e-16)
    # the next evaluator of this graph finds the kernel in the cache
    assert BatchEvaluator(structure, values, ("R_e", "k2")).metadata["path"] == "compiled"


def test_no_compiler_falls_back_to_the_replay_and_says_why(setup, tmp_path, monkeypatch):
    structure, values = setup
    monkeypatch.setenv("REGENOPT_CACHE_DIR", str(tmp_path))   # nothing compiled before
    monkeypatch.setenv("PATH", str(tmp_path))                   # no cc, no gcc
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.delenv("REGENOPT_CC", raising=False)
    ev = BatchEvaluator(structure, values, ("R_e",))
    n = ev.AUTO_COMPILE_DESIGNS
    res = ev({"R_e": np.geomspace(0.1, 100, n)})
    assert res.metadata["path"] == "replay"
    assert "no C compiler found" in res.metadata["detail"]
    one = h2.performance_of(assemble(structure, dict(values, R_e=0.1)))
    assert res.indices["power_electrical_W"][0] == pytest.approx(one.power_electrical_W,
                                                                 rel=1e-10)
    with pytest.raises(ModelError, match="backend='compiled' is not available: no C compiler "
                                         "found"):
        BatchEvaluator(structure, values, ("R_e",), backend="compiled")
    monkeypatch.setenv("REGENOPT_CC", "none")
    with pytest.raises(ModelError, match=r"compilation disabled \(REGENOPT_CC='none'\)"):
        BatchEvaluator(structure, values, ("R_e",), backend="compiled")
    assert list(tmp_path.iterdir()) == []


def test_bad_backend_and_threads_are_errors(setup):
    with pytest.raises(ParameterError, match="backend must be one of auto, compiled, replay; "
                                             "got 'fast'"):
        BatchEvaluator(*setup, ("R_e",), backend="fast")
    with pytest.raises(ParameterError, match="threads must be an integer >= 1; got 0"):
        BatchEvaluator(*setup, ("R_e",), threads=0)
