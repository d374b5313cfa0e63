"""The one Lyapunov module: stability rule, delay terms, both backends, no lasting side effects."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import regenopt as ro
from regenopt import lyapunov
from regenopt.errors import ModelError

ROAD = ro.Road.iso8608_class("C")


def test_stability_rule_is_the_damping_ratio_per_mode():
    # a lightly damped pair with damping ratio just above / below the margin
    for zeta, stable in ((3 * lyapunov.STABILITY_MARGIN, True),
                         (0.3 * lyapunov.STABILITY_MARGIN, False)):
        w = 10.0
        A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
        verdict = lyapunov.stability(A)
        assert verdict.stable is stable
        assert verdict.damping_ratio == pytest.approx(zeta, rel=1e-6)
    # a very fast stable pole does not hide a slow undamped pair
    A = scipy.linalg.block_diag(np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([[-1e9]]))
    assert not lyapunov.stability(A).stable
    with pytest.raises(ModelError, match=r"not asymptotically stable"):
        lyapunov.check_stable(A)


def test_over_stiff_models_are_refused():
    A = np.diag([-1e-9, -1e9])   # spread 1e18 > SPREAD_LIMIT
    with pytest.raises(ModelError, match=r"too stiff for double precision"):
        lyapunov.check_stable(A)
    with pytest.warns(RuntimeWarning, match=r"very stiff"):
        lyapunov.check_stable(np.diag([-1e-7, -1e6]))   # 1e13: warned, not refused


def test_noise_rhs_numpy_and_casadi_agree_and_delayed_pairs():
    ca = pytest.importorskip("casadi")
    sys = ro.build_model(ro.get_vehicle("zuo2013-half-car"), ro.ViscousDamper(c=1388.0), ROAD,
                         20.0)
    pairs = lyapunov.delayed_pairs(sys.noise)
    assert pairs == ((0, pytest.approx(2.7 / 20.0, rel=1e-15)),)
    A = np.asarray(sys.A)
    B = np.asarray(sys.B)
    cols = sys.noise_columns
    delayed = {(j, d): scipy.linalg.expm(A * d) @ B[:, cols[j]] for j, d in pairs}
    Q_num = lyapunov.noise_rhs(B, sys.noise, cols, delayed)
    Q_cas = lyapunov.noise_rhs(ca.DM(B), sys.noise, cols,
                               {k: ca.DM(v) for k, v in delayed.items()})
    np.testing.assert_allclose(np.array(Q_cas), Q_num, rtol=0, atol=1e-15)
    np.testing.assert_allclose(Q_num, lyapunov.noise_intensity(sys), rtol=0, atol=0)
    # Q = B_f B_fᵀ + B_r B_rᵀ + g B_rᵀ + B_r gᵀ
    g = delayed[pairs[0]]
    bf, br = B[:, 0], B[:, 1]
    ref = np.outer(bf, bf) + np.outer(br, br) + np.outer(g, br) + np.outer(br, g)
    np.testing.assert_allclose(Q_num, ref, rtol=0, atol=1e-15)


def test_batched_pade_exponential_against_scipy():
    sys = ro.build_model(ro.get_vehicle("zuo2013-half-car"),
                         ro.get_transducer("ref-ballscrew").with_load(5.0), ROAD, 15.0)
    A = np.asarray(sys.A)[None, :, :].repeat(3, axis=0) * np.array([1.0, 0.5, 0.25])[:, None, None]
    tau = np.array([0.18, 0.18, 0.3])
    b = np.asarray(sys.B)[:, 0][None, :].repeat(3, axis=0)
    scale = np.ones(A.shape[1])
    got = lyapunov.expm_times_batch(A, tau, b, scale)
    for k in range(3):
        ref = scipy.linalg.expm(A[k] * tau[k]) @ b[k]
        assert np.max(np.abs(got[k] - ref)) <= 1e-10 * np.max(np.abs(ref))


def test_covariance_leaves_blas_threads_as_they_were():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    before = [lib["num_threads"] for lib in threadpoolctl.threadpool_info()]
    ro.evaluate(ro.get_vehicle("zuo2013-half-car"), ro.ViscousDamper(c=1388.0), ROAD, 20.0)
    after = [lib["num_threads"] for lib in threadpoolctl.threadpool_info()]
    assert after == before
