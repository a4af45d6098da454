"""Assist law: validation of AssistCommand, impedance law, saturation and rate limits."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rokad_driver.core.control import (
    AssistShaper,
    AssistTarget,
    range_guard,
    slew_limit,
    validate_assist,
    velocity_guard,
)
from rokad_driver.core.limits import KNEE_MAX, TORQUE_MAX, VELOCITY_MAX

BASE = AssistTarget(stamp=1.0, mode=1, knee_angle_target=0.5, knee_velocity_target=0.0,
                    stiffness=100.0, damping=2.0, feedforward_torque=5.0, torque_limit=60.0,
                    duration=0.1)


@pytest.mark.parametrize("field", ["knee_angle_target", "knee_velocity_target", "stiffness",
                                   "damping", "feedforward_torque", "torque_limit", "duration",
                                   "stamp"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected(field: str, bad: float) -> None:
    res = validate_assist(replace(BASE, **{field: bad}))
    assert res.target is None and res.error is not None and field in res.error


@pytest.mark.parametrize(("field", "value"), [("stiffness", -1.0), ("damping", -0.1),
                                               ("torque_limit", -5.0), ("duration", 0.0)])
def test_negative_rejected(field: str, value: float) -> None:
    assert validate_assist(replace(BASE, **{field: value})).target is None


def test_unknown_mode_rejected() -> None:
    assert validate_assist(replace(BASE, mode=7)).error is not None


def test_out_of_range_clamped_with_warning() -> None:
    res = validate_assist(replace(BASE, knee_angle_target=3.0, torque_limit=500.0,
                                  knee_velocity_target=-20.0, duration=9.0))
    assert res.target is not None and len(res.warnings) == 4
    assert res.target.knee_angle_target == KNEE_MAX
    assert res.target.torque_limit == TORQUE_MAX
    assert res.target.knee_velocity_target == -VELOCITY_MAX
    assert res.target.duration == 0.5


def test_valid_passes_unchanged() -> None:
    res = validate_assist(BASE)
    assert res.target == BASE and res.warnings == ()


def test_first_step_starts_at_measured_angle() -> None:
    # no jerk: theta_d starts at theta, so only tau_ff and damping act on the first cycle
    sh = AssistShaper(torque_slew_rate=1e9)
    tau = sh.step(replace(BASE, feedforward_torque=0.0, damping=0.0), theta=1.0, thetadot=0.0,
                  dt=0.002)
    # theta_d moved at most 360 deg/s * 2 ms toward 0.5 rad
    assert tau == pytest.approx(100.0 * (-VELOCITY_MAX * 0.002), rel=1e-9)


def test_impedance_law_reference() -> None:
    sh = AssistShaper(torque_slew_rate=1e9)
    tgt = replace(BASE, knee_angle_target=0.6)
    sh.theta_d = 0.6  # already converged
    theta, thetadot = 0.55, 0.3
    expected = 100.0 * 0.05 + 2.0 * (0.0 - 0.3) + 5.0  # K e + B edot + tau_ff, by hand
    assert sh.step(tgt, theta, thetadot, 0.002) == pytest.approx(expected)


@given(k=st.floats(0, 1000), b=st.floats(0, 50), ff=st.floats(-90, 90),
       lim=st.floats(0, 90), th=st.floats(0.2, 1.8), thd=st.floats(-4.0, 4.0),
       thd_target=st.floats(0.0, 2.0))
def test_output_saturated(k: float, b: float, ff: float, lim: float, th: float, thd: float,
                          thd_target: float) -> None:
    sh = AssistShaper()
    tgt = replace(BASE, stiffness=k, damping=b, feedforward_torque=ff, torque_limit=lim,
                  knee_angle_target=thd_target)
    prev = 0.0
    for _ in range(30):
        tau = sh.step(tgt, th, thd, 0.002)
        assert abs(tau) <= min(lim, TORQUE_MAX) + 1e-9
        # rise limited to 4500 N m/s
        assert abs(tau) - abs(prev) <= 4500.0 * 0.002 + 1e-9
        prev = tau


def test_disengaged_or_none_gives_zero_and_resets() -> None:
    sh = AssistShaper()
    sh.step(BASE, 0.3, 0.0, 0.002)
    assert sh.step(None, 0.3, 0.0, 0.002) == 0.0 and sh.theta_d is None
    assert sh.step(replace(BASE, mode=0), 0.3, 0.0, 0.002) == 0.0
    assert sh.step(BASE, math.nan, 0.0, 0.002) == 0.0


def test_range_guard() -> None:
    m = math.radians(5.0)
    assert range_guard(10.0, KNEE_MAX, m) == 0.0
    assert range_guard(10.0, KNEE_MAX - m / 2, m) == pytest.approx(5.0)
    assert range_guard(-10.0, KNEE_MAX, m) == -10.0  # away from the stop passes
    assert range_guard(-10.0, -0.01, m) == 0.0
    assert range_guard(10.0, -0.01, m) == 10.0


def test_velocity_guard() -> None:
    assert velocity_guard(10.0, VELOCITY_MAX) == 0.0
    assert velocity_guard(10.0, 0.9 * VELOCITY_MAX) == pytest.approx(5.0)
    assert velocity_guard(-10.0, VELOCITY_MAX) == -10.0  # braking passes
    assert velocity_guard(10.0, 0.5 * VELOCITY_MAX) == 10.0


def test_slew_limit_only_on_rise() -> None:
    assert slew_limit(90.0, 0.0, 4500.0, 0.002) == pytest.approx(9.0)
    assert slew_limit(0.0, 80.0, 4500.0, 0.002) == 0.0  # drop to zero immediate
    assert slew_limit(-50.0, 40.0, 4500.0, 0.002) == pytest.approx(-9.0)
