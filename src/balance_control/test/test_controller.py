"""Hybrid controller: (6.9)/(6.10) closed loop, (6.11), LQR (6.12), ZMP limit, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from balance_control.core.controller import (
    ControllerConfig,
    HybridRecoveryController,
    Phase,
    closed_loop_single_stance_slip,
    lqr_gain,
    lqr_matrices,
)
from balance_control.core.errors import ParameterError
from balance_control.core.lip import LipParams, LipState, capture_point, step_lip
from hypothesis import given, settings
from hypothesis import strategies as st


@settings(max_examples=80, deadline=None)
@given(dt=st.floats(1e-3, 2.0), m2=st.floats(3.0, 30.0), z_c=st.floats(0.5, 1.5))
def test_610_eigenvalues_negative(dt: float, m2: float, z_c: float) -> None:
    p = LipParams(60.0, m2, z_c)
    a_cl, _ = closed_loop_single_stance_slip(p, dt)
    eig = np.sort(np.linalg.eigvals(a_cl).real)
    w = p.omega_s
    expected = np.sort([-w, w / (1.0 - math.exp(w * dt))])
    assert eig == pytest.approx(expected, rel=1e-9)
    assert np.all(eig < 0.0)


def test_610_closed_loop_is_the_plant_under_69(subject_lip: LipParams) -> None:
    """(6.10) is what (6.6) becomes under (6.9): check by substituting numerically."""
    p = subject_lip
    cfg = ControllerConfig()
    ctrl = HybridRecoveryController(p, cfg)
    delta, ddot = -0.3, 0.8
    out = ctrl.step(0.0, Phase.S3, delta, ddot, 1.2, slip_duration=0.3)
    xi = out.xi
    ur = out.zmp_demand
    w = p.omega_s
    xi_dot_plant = w * (xi - p.mass_ratio * ur + p.mu * p.z_c)  # (6.6)
    a_cl, b_cl = closed_loop_single_stance_slip(p, 0.3)
    xdot = a_cl @ np.array([delta, xi]) + b_cl * out.xi_desired
    assert xdot[1] == pytest.approx(xi_dot_plant, rel=1e-9)
    assert xdot[0] == pytest.approx(w * (xi - delta))


def test_69_reaches_the_desired_cp_on_the_lip(subject_lip: LipParams) -> None:
    """Closing (6.9) around the full (6.2) plant brings xi to the (6.15) target xi_d at t_s."""
    p = subject_lip
    cfg = ControllerConfig()
    beta = cfg.zmp_limit
    ctrl = HybridRecoveryController(p, cfg)
    s = LipState(-0.38, 1.1, 0.0, 0.3)
    t, dt, t_s = 0.0, 0.0005, 0.2
    out = ctrl.step(t, Phase.S3, s.x1 - s.x_s, s.v1 - s.v_s, s.v1, slip_duration=t_s)
    xi_d = out.xi_desired
    while t < t_s - cfg.min_time_to_go:
        out = ctrl.step(t, Phase.S3, s.x1 - s.x_s, s.v1 - s.v_s, s.v1)
        assert abs(out.zmp_target) <= beta + 1e-12
        # (6.15) plans the ZMP at the heel edge: the command stays there
        assert out.zmp_target == pytest.approx(-beta, abs=2e-3)
        s = step_lip(p, s, s.x_s + out.zmp_target, True, dt)
        t += dt
    while t < t_s:
        s = step_lip(p, s, s.x_s + out.zmp_target, True, dt)
        t += dt
    assert capture_point(s.x1 - s.x_s, s.v1 - s.v_s, p.omega_s) == pytest.approx(xi_d, rel=5e-3)


def test_611_double_stance_slip_converges(subject_lip: LipParams) -> None:
    p = subject_lip
    cfg = ControllerConfig()
    ctrl = HybridRecoveryController(p, cfg)
    s = LipState(-0.35, 1.0, 0.0, 1.0)
    t = 0.0
    for _ in range(1500):
        out = ctrl.step(t, Phase.S4, s.x1 - s.x_s, s.v1 - s.v_s, s.v1)
        s = step_lip(p, s, s.x_s + out.zmp_target, True, 0.001)
        t += 0.001
        if s.v_s <= 0.0:
            break
    xi = capture_point(s.x1 - s.x_s, s.v1 - s.v_s, p.omega_s)
    assert xi == pytest.approx(-cfg.k2 / (cfg.k1 - 1.0), abs=5e-3)


def test_612_lqr_stabilizes(subject_lip: LipParams) -> None:
    p = subject_lip
    cfg = ControllerConfig()
    k = lqr_gain(p, cfg.lqr_q, cfg.lqr_r)
    a, b = lqr_matrices(p)
    s_ctrb = np.hstack([b, a @ b])
    assert np.linalg.matrix_rank(s_ctrb) == 2  # (A_r, B_r) controllable
    eig = np.linalg.eigvals(a - b @ k.reshape(1, 2))
    assert np.all(eig.real < 0.0)
    # ARE residual: S solves A^T S + S A - S B R^-1 B^T S + Q = 0 (K = R^-1 B^T S)
    from scipy.linalg import solve_continuous_are

    S = solve_continuous_are(a, b, np.diag(cfg.lqr_q), np.array([[cfg.lqr_r]]))
    res = a.T @ S + S @ a - S @ b @ b.T @ S / cfg.lqr_r + np.diag(cfg.lqr_q)
    assert np.abs(res).max() < 1e-6 * np.abs(S).max()
    # closed loop on the non-slip LIP: the CP and the ZMP go to zero (stop over the ankle)
    ctrl = HybridRecoveryController(p, ControllerConfig(zmp_limit=0.3))
    st_ = LipState(-0.1, 0.4, 0.0, 0.0)
    t = 0.0
    for _ in range(3000):
        out = ctrl.step(t, Phase.S2, st_.x1, st_.v1, st_.v1)
        assert not out.step_required
        st_ = step_lip(p, st_, out.zmp_target, False, 0.001)
        t += 0.001
    assert capture_point(st_.x1, st_.v1, p.omega_w) == pytest.approx(0.0, abs=1e-3)
    assert abs(st_.v1) < 0.02


def test_612_large_cp_triggers_compensatory_step(subject_lip: LipParams) -> None:
    ctrl = HybridRecoveryController(subject_lip, ControllerConfig())
    out = ctrl.step(0.0, Phase.S2, 0.0, 1.0, 1.0)
    for i in range(1, 200):
        out = ctrl.step(i * 0.001, Phase.S2, 0.0, 1.0, 1.0)
        if out.step_required:
            break
    assert out.step_required
    assert out.zmp_target == pytest.approx(ControllerConfig().zmp_limit)


@settings(max_examples=100, deadline=None)
@given(
    phases=st.lists(st.sampled_from(list(Phase)), min_size=1, max_size=12),
    delta=st.floats(-3, 3) | st.just(math.nan),
    ddot=st.floats(-5, 5) | st.just(math.inf),
    zmp=st.floats(-2, 2) | st.just(math.nan),
    dt=st.floats(0.0, 0.2),
)
def test_zmp_target_always_inside_the_support_polygon(phases, delta, ddot, zmp, dt) -> None:
    p = LipParams(62.9, 12.1, 1.0)
    cfg = ControllerConfig()
    ctrl = HybridRecoveryController(p, cfg)
    t = 0.0
    for ph in phases:
        out = ctrl.step(t, ph, delta, ddot, 1.0, zmp_measured=zmp)
        lower, upper = ctrl.zmp_bounds_for(ph)
        assert lower - 1e-12 <= out.zmp_target <= upper + 1e-12
        assert upper <= cfg.zmp_limit
        if math.isfinite(out.xi):
            assert out.step_required == (out.zmp_demand > upper or out.zmp_demand < lower)
        else:
            assert out.zmp_target == 0.0 and not out.step_required
        t += dt


def test_nan_state_gives_ankle_zmp(subject_lip: LipParams) -> None:
    ctrl = HybridRecoveryController(subject_lip, ControllerConfig())
    out = ctrl.step(0.0, Phase.S3, math.nan, 0.3, 1.0)
    assert out.zmp_target == 0.0 and not out.step_required and math.isnan(out.xi)


def test_config_validation() -> None:
    with pytest.raises(ParameterError, match="k1"):
        ControllerConfig(k1=0.9)
    with pytest.raises(ParameterError):
        ControllerConfig(lqr_r=0.0)
