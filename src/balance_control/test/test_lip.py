"""Two-mass LIP (6.1)-(6.7) against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from balance_control.core.errors import ParameterError, StateError
from balance_control.core.lip import (
    LipParams,
    LipState,
    accelerations,
    capture_point,
    simulate_zmp_profile,
    step_lip,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp


@settings(max_examples=60, deadline=None)
@given(
    m1=st.floats(20.0, 150.0),
    m2=st.floats(3.0, 30.0),
    z_c=st.floats(0.5, 1.5),
    x1=st.floats(-1, 1),
    xs=st.floats(-1, 1),
    u=st.floats(-1, 1),
    fx=st.floats(-100, 100),
)
def test_accelerations_solve_angular_and_linear_momentum(m1, m2, z_c, x1, xs, u, fx) -> None:
    """(6.2) equals the solution of the momentum balances of the point masses (independent)."""
    g = 9.81
    p = LipParams(m1, m2, z_c, 0.05, g)
    a1, a_s = accelerations(p, x1, xs, u, fx, slipping=True)
    M = m1 + m2
    xc = (m1 * x1 + m2 * xs) / M
    zc_com = m1 * z_c / M
    # unknowns [x1'', xs'']: linear momentum and angular momentum about the COM C, with the
    # floor force (fx, M g) at the ZMP (u, 0): dL/dt = sum (r_F - r_C) x F (y component)
    # L_y = sum m_i (z_i - z_C)(x_i' - x_c'), torque_y = (0 - z_C) fx - (u - x_c) M g
    w1 = m1 * (z_c - zc_com)
    w2 = m2 * (0.0 - zc_com)
    # x_i'' - x_c'' expressed with the unknowns
    A = np.array(
        [
            [m1, m2],
            [w1 * (1 - m1 / M) - w2 * m1 / M, -w1 * m2 / M + w2 * (1 - m2 / M)],
        ]
    )
    b = np.array([fx, -zc_com * fx - (u - xc) * M * g])
    ref = np.linalg.solve(A, b)
    # sign of the angular momentum convention: L_y = z p_x - x p_z
    assert a1 == pytest.approx(ref[0], rel=1e-9, abs=1e-9)
    assert a_s == pytest.approx(ref[1], rel=1e-9, abs=1e-9)


def test_nonslip_constraint_keeps_the_foot(subject_lip: LipParams) -> None:
    a1, a_s = accelerations(subject_lip, 0.1, 0.0, 0.0, 0.0, slipping=False)
    assert a_s == 0.0
    assert a1 == pytest.approx(9.81 / subject_lip.z_c * 0.1)


def test_subject_derivation(subject_lip: LipParams) -> None:
    assert subject_lip.m2 == pytest.approx(7.5 + 3.4875 + 1.0875)
    assert subject_lip.m1 == pytest.approx(75.0 - 12.075)
    # HAT at hip + 0.1885, other limb straight below the hip (computed by hand)
    hip = 0.0683 + 0.4305 + 0.429
    z = (
        50.85 * (hip + 0.1885)
        + 7.5 * (hip - 0.1857)
        + 3.4875 * (hip - 0.429 - 0.1864)
        + 1.0875 * 0.0683 / 2
    ) / 62.925
    assert subject_lip.z_c == pytest.approx(z)
    assert subject_lip.omega_w == pytest.approx(math.sqrt(9.81 / z))
    assert subject_lip.omega_s == pytest.approx(math.sqrt(75.0 / 12.075 * 9.81 / z))


def _simulate(p: LipParams, y0: list[float], u: float, slipping: bool, t_end: float) -> np.ndarray:
    def f(_t: float, y: np.ndarray) -> list[float]:
        fx = -math.copysign(p.mu * p.total_mass * p.g, y[3]) if slipping else 0.0
        a1, a_s = accelerations(p, y[0], y[2], u, fx, slipping)
        return [y[1], a1, y[3] if slipping else 0.0, a_s]

    sol = solve_ivp(f, (0.0, t_end), y0, rtol=1e-10, atol=1e-12)
    return sol.y[:, -1]


@settings(max_examples=25, deadline=None)
@given(
    delta=st.floats(-0.3, 0.3),
    v=st.floats(0.2, 1.5),
    ur=st.floats(-0.15, 0.15),
    dt=st.floats(0.05, 0.5),
)
def test_sigma_ns_solution_613(subject_lip, delta, v, ur, dt) -> None:
    """CP of the (6.2) non-slip motion follows the closed form (6.13) of Sigma_ns (6.5)."""
    p = subject_lip
    w = p.omega_w
    xi0 = capture_point(delta, v, w)
    y = _simulate(p, [delta, v, 0.0, 0.0], ur, False, dt)
    xi = capture_point(y[0] - y[2], y[1], w)
    b = math.exp(w * dt)
    assert xi == pytest.approx(b * xi0 + (1 - b) * p.mass_ratio * ur, abs=1e-6)


@settings(max_examples=25, deadline=None)
@given(
    delta=st.floats(-0.4, 0.1),
    v1=st.floats(0.5, 1.5),
    vs=st.floats(0.3, 1.0),
    ur=st.floats(-0.15, 0.15),
    dt=st.floats(0.02, 0.15),
)
def test_sigma_s_solution_68(subject_lip, delta, v1, vs, ur, dt) -> None:
    """CP (omega_s) of the slipping (6.2) motion follows (6.8); COM decelerates at mu g (6.7)."""
    p = subject_lip
    w = p.omega_s
    xi0 = capture_point(delta, v1 - vs, w)

    # u moves with the foot: u - x_s = ur constant, so integrate with u as a function of x_s
    def f(_t: float, y: np.ndarray) -> list[float]:
        fx = -p.mu * p.total_mass * p.g
        a1, a_s = accelerations(p, y[0], y[2], y[2] + ur, fx, True)
        return [y[1], a1, y[3], a_s]

    sol = solve_ivp(f, (0.0, dt), [delta, v1, 0.0, vs], rtol=1e-10, atol=1e-12)
    y = sol.y[:, -1]
    if y[3] <= 0.0:
        return  # the slip would have stopped: (6.6) assumes v_s > 0
    xi = capture_point(y[0] - y[2], y[1] - y[3], w)
    b = math.exp(w * dt)
    delta_u = p.mass_ratio * ur - p.mu * p.z_c
    assert xi == pytest.approx(b * xi0 + (1 - b) * delta_u, abs=1e-6)
    vc0 = (p.m1 * v1 + p.m2 * vs) / p.total_mass
    vc = (p.m1 * y[1] + p.m2 * y[3]) / p.total_mass
    assert vc == pytest.approx(vc0 - p.mu * p.g * dt, abs=1e-8)


def test_simulate_zmp_profile_stops_slip_without_reversal(subject_lip) -> None:
    t = np.arange(0.0, 1.0, 0.001)
    out = simulate_zmp_profile(
        subject_lip, LipState(0.0, 0.0, 0.0, 0.2), t, np.zeros_like(t), np.ones_like(t, dtype=bool)
    )
    # no ZMP offset, body above the foot: friction stops the slip, which never reverses
    assert np.all(out[:, 3] >= 0.0)
    assert out[-1, 3] == 0.0


def test_bad_inputs() -> None:
    with pytest.raises(ParameterError):
        LipParams(-1.0, 10.0, 1.0)
    with pytest.raises(ParameterError):
        LipParams(60.0, 10.0, float("nan"))
    with pytest.raises(StateError):
        step_lip(LipParams(60.0, 10.0, 1.0), LipState(0, 0, 0, 0), 0.0, False, 0.0)
    with pytest.raises(StateError):
        simulate_zmp_profile(
            LipParams(60.0, 10.0, 1.0),
            LipState(math.nan, 0, 0, 0),
            np.array([0.0, 0.1]),
            np.zeros(2),
            np.zeros(2, dtype=bool),
        )
