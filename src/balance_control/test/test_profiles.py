"""Recovery profiles of ch. 6.4 against direct ODE integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from balance_control.core.errors import ProfileError
from balance_control.core.lip import LipParams, LipState, capture_point, step_lip
from balance_control.core.profiles import (
    back_swing_duration,
    compensatory_step_length,
    normal_step_duration,
    predict_slip_duration,
    slip_capture_point_target,
    swing_duration,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp


def test_compensatory_step_length_law() -> None:
    # d_csl = h (0.9003 v / sqrt(g h) - 0.0622) for h = 1.75 m, v = 1.2 m/s, by hand:
    # sqrt(9.81 * 1.75) = 4.14337; 0.9003 * 1.2 / 4.14337 = 0.260747; -0.0622 -> 0.198547
    assert compensatory_step_length(1.2, 1.75) == pytest.approx(1.75 * 0.198547, rel=1e-4)
    assert compensatory_step_length(0.05, 1.75) == 0.0
    with pytest.raises(ProfileError):
        compensatory_step_length(math.nan, 1.75)


@settings(max_examples=40, deadline=None)
@given(
    theta=st.floats(-0.8, -0.02),
    v=st.floats(0.2, 2.0),
    lp=st.floats(0.7, 1.2),
    w=st.floats(3.0, 10.0),
)
def test_back_swing_ends_where_the_angular_rate_vanishes(theta, v, lp, w) -> None:
    dt1, theta_f = back_swing_duration(theta, v, lp, w)
    assert 0.0 < dt1 < math.pi / (2 * w) + 1e-12
    sol = solve_ivp(
        lambda _t, y: [y[1], -w * w * y[0]], (0, dt1), [theta, -v / lp], rtol=1e-11, atol=1e-13
    )
    assert sol.y[1, -1] == pytest.approx(0.0, abs=1e-7)
    assert sol.y[0, -1] == pytest.approx(theta_f, abs=1e-8)
    assert theta_f < theta  # the trailing leg swings further back first


@settings(max_examples=40, deadline=None)
@given(
    theta=st.floats(-0.6, -0.05),
    xh=st.floats(1.0, 5.0),
    d=st.floats(0.05, 0.5),
    lp=st.floats(0.8, 1.2),
)
def test_swing_reaches_the_step_target(theta, xh, d, lp) -> None:
    dt2, ok = swing_duration(theta, xh, d, lp)
    if not ok:
        return
    wp = math.sqrt(9.81 / lp)
    sol = solve_ivp(
        lambda _t, y: [y[1], -wp * wp * y[0]], (0, dt2), [theta, xh / lp], rtol=1e-11, atol=1e-13
    )
    assert sol.y[0, -1] == pytest.approx(theta + d / lp, abs=1e-7)
    # first crossing: the swing is still moving forward
    assert sol.y[1, -1] > 0.0


def test_predicted_duration_is_in_the_seed_range(subject_lip: LipParams) -> None:
    pred = predict_slip_duration(subject_lip, -0.35, 1.2, 3.0, 1.0, 1.75)
    assert pred.total == pytest.approx(pred.dt1 + pred.dt2)
    assert 0.05 < pred.total < 0.5  # seed: 0.253 s predicted, 0.26 s measured
    assert pred.reachable


def test_615_matches_the_plant_with_zmp_at_the_heel_edge(subject_lip: LipParams) -> None:
    p = subject_lip
    beta, dt = 0.15, 0.1
    s = LipState(-0.3, 1.1, 0.0, 0.5)
    xi0 = capture_point(s.x1 - s.x_s, s.v1 - s.v_s, p.omega_s)
    for _ in range(1000):
        s = step_lip(p, s, s.x_s - beta, True, dt / 1000)
    assert s.v_s > 0.0
    xi = capture_point(s.x1 - s.x_s, s.v1 - s.v_s, p.omega_s)
    # ZMP held per 0.1 ms sample while the foot moves: O(dt) discretisation error only
    assert xi == pytest.approx(slip_capture_point_target(p, xi0, dt, beta), abs=1e-4)


def test_normal_step_duration(subject_lip: LipParams) -> None:
    dt = normal_step_duration(subject_lip, 0.1, 0.7)
    assert 0.1 * np.exp(subject_lip.omega_w * dt) == pytest.approx(0.7)
    assert math.isnan(normal_step_duration(subject_lip, -0.1, 0.7))
    assert math.isnan(normal_step_duration(subject_lip, 0.8, 0.7))
