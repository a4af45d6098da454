"""The compiled EKF covariance steps equal their numpy references (ekf_kernels)."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from slip_detection.core import ekf_kernels as ek


def _case(seed: int, scale: float):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((4, 4)) * scale
    P = a @ a.T + 1e-6 * np.eye(4)  # symmetric positive definite
    F = np.eye(4) + 0.01 * rng.standard_normal((4, 4))
    Q = np.diag(rng.uniform(1e-8, 1e-3, 4))
    H = rng.standard_normal((3, 4))
    h, z = rng.standard_normal(3), rng.standard_normal(3)
    r = rng.uniform(1e-4, 1.0, 3)
    x = rng.standard_normal(4)
    return x, P, F, Q, H, h, z, r


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(1e-4, 10.0), st.booleans())
def test_predict_gate_and_update_equal_the_numpy_reference(seed, scale, predict):
    x, P, F, Q, H, h, z, r = _case(seed, scale)
    P_ref, PHT_ref, S_inv_ref, inn_ref, nis_ref = ek.predict_gate_reference(
        P.copy(), F, Q, H, h, z, r, predict)
    P_k = P.copy()
    PHT, S_inv, inn = np.zeros((4, 3)), np.zeros((3, 3)), np.zeros(3)
    nis, ok = ek.predict_gate(P_k, F, Q, H, h, z, r, predict, PHT, S_inv, inn)
    assert ok and S_inv_ref is not None
    np.testing.assert_allclose(P_k, P_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(PHT, PHT_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(S_inv, S_inv_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(inn, inn_ref)
    assert nis == math.inf or math.isclose(nis, nis_ref, rel_tol=1e-9, abs_tol=1e-12)
    x_ref, P2_ref = ek.apply_update_reference(x.copy(), P_ref, PHT_ref, S_inv_ref, H, inn_ref, r)
    x_k = x.copy()
    ek.apply_update(x_k, P_k, PHT, S_inv, H, inn, r)
    np.testing.assert_allclose(x_k, x_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(P_k, P2_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(P_k, P_k.T, rtol=1e-9, atol=1e-12)  # Joseph form: symmetric


def test_a_singular_innovation_covariance_is_reported_not_inverted():
    P = np.zeros((4, 4))
    H = np.zeros((3, 4))
    r = np.array([1.0, 0.0, 1.0])  # S = diag(1, 0, 1): singular
    PHT, S_inv, inn = np.zeros((4, 3)), np.zeros((3, 3)), np.zeros(3)
    nis, ok = ek.predict_gate(P, np.eye(4), np.zeros((4, 4)), H, np.zeros(3), np.ones(3), r,
                              False, PHT, S_inv, inn)
    assert not ok and nis == math.inf
    assert ek.predict_gate_reference(P, np.eye(4), np.zeros((4, 4)), H, np.zeros(3),
                                     np.ones(3), r, False)[2] is None
    nan_r = np.array([1.0, math.nan, 1.0])
    nis, ok = ek.predict_gate(P, np.eye(4), np.zeros((4, 4)), H, np.zeros(3), np.ones(3),
                              nan_r, False, PHT, S_inv, inn)
    assert not ok and nis == math.inf
