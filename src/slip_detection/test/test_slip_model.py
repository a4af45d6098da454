"""2-link slip model (5.3)-(5.13): Jacobians, Newton check, IMU-pair angular acceleration."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from slip_detection.core.config import DetectorConfig
from slip_detection.core.slip_model import (
    angular_acceleration,
    outputs,
    slip_acceleration,
    transition,
)
from slip_detection.core.synthetic import SlipSpec, synthetic_walk

GEO = DetectorConfig.from_values({}).geometry
angle = st.floats(-1.2, 1.2)
rate = st.floats(-8.0, 8.0)
acc = st.floats(-60.0, 60.0)


def _num_jac(fun, x, eps=1e-6):
    cols = []
    for i in range(len(x)):
        dx = np.zeros_like(x)
        dx[i] = eps
        cols.append((fun(x + dx) - fun(x - dx)) / (2 * eps))
    return np.column_stack(cols)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.2, 0.2), st.floats(-2, 2), angle, angle, rate, rate, acc, acc)
def test_transition_jacobian_matches_finite_differences(xs, xd, q1, q2, ws, wt, al_s, al_t):
    x = np.array([xs, xd, q1, q2])
    dt = 1e-3
    _, F = transition(GEO, x, ws, wt, al_s, al_t, dt)
    num = _num_jac(lambda v: transition(GEO, v, ws, wt, al_s, al_t, dt)[0], x)
    np.testing.assert_allclose(F, num, atol=1e-7)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.2, 0.2), st.floats(-2, 2), angle, angle, rate, rate, acc, acc,
       st.floats(0.0, 2.0), st.floats(0.0, 0.5))
def test_output_jacobian_matches_finite_differences(xs, xd, q1, q2, ws, wt, al_s, al_t, v, el):
    x = np.array([xs, xd, q1, q2])
    args = (ws, wt, al_s, al_t, 0.1, -0.2, 0.3, 0.01, v, el)
    _, H = outputs(GEO, x, *args)
    num = _num_jac(lambda s: outputs(GEO, s, *args)[0], x)
    np.testing.assert_allclose(H, num, atol=1e-6)


def test_slip_acceleration_is_newtons_law_for_the_com():
    """(5.3) with F_t = 0 says the horizontal COM does not accelerate: check by differencing."""
    M1, M2, a1, L1, L2 = GEO.M1, GEO.M2, GEO.a1, GEO.L1, GEO.L2

    def q1(t):
        return 0.2 * math.sin(3 * t) - 0.1

    def q2(t):
        return -0.3 + 0.4 * t + 0.1 * math.cos(5 * t)

    h = 1e-4
    t = 0.37
    d1 = (q1(t + h) - q1(t - h)) / (2 * h)
    d2 = (q2(t + h) - q2(t - h)) / (2 * h)
    dd1 = (q1(t + h) - 2 * q1(t) + q1(t - h)) / h**2
    dd2 = (q2(t + h) - 2 * q2(t) + q2(t - h)) / h**2
    xdd = slip_acceleration(GEO, q1(t), q2(t), d1, d2, dd1, dd2)

    # COM of the two masses with the heel following x_s'' = xdd: M x_com'' must vanish
    def rel_com(tt):
        return (M1 * a1 * math.sin(q1(tt)) + M2 * (L1 * math.sin(q1(tt)) + L2 * math.sin(q2(tt))))

    com_rel_dd = (rel_com(t + h) - 2 * rel_com(t) + rel_com(t - h)) / h**2
    total = (M1 + M2) * xdd + com_rel_dd  # = M x_com''
    assert abs(total) < 1e-3 * (M1 + M2)


@pytest.mark.parametrize("which", ["shank", "thigh"])
def test_imu_pair_gives_the_segment_angular_acceleration(which):
    """(5.7) in the LegImu frames: (a_y proximal - a_y distal) / d, vs the true derivative."""
    w = synthetic_walk(n_strides=2, slips={1: SlipSpec()})
    d = w.data
    if which == "shank":
        alpha = angular_acceleration(d[:, 5], d[:, 7], GEO.d_s)
        true = np.gradient(d[:, 1], w.t)
    else:
        alpha = angular_acceleration(d[:, 9], d[:, 11], GEO.d_t)
        true = np.gradient(d[:, 2], w.t)
    inner = slice(5, -5)
    scale = np.max(np.abs(true))
    assert np.max(np.abs(alpha[inner] - true[inner])) < 0.02 * scale
