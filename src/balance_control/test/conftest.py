from __future__ import annotations

import math
from collections.abc import Callable

import pytest
from balance_control.core.assist import (
    DEVICE_MAX_TORQUE,
    KNEE_MAX_ANGLE,
    AssistConfig,
    AssistMode,
    AssistPhase,
    KneeAssist,
)
from balance_control.core.lip import LipParams, lip_params_from_subject


@pytest.fixture(scope="session")
def subject_lip() -> LipParams:
    # default subject of config/subject.yaml (Winter 2009 table, 1.75 m, 75 kg)
    return lip_params_from_subject(
        mass=75.0,
        thigh_mass=7.5,
        shank_mass=3.4875,
        foot_mass=1.0875,
        hat_mass=50.85,
        hip_height=0.0683 + 0.4305 + 0.429,
        hat_com_above_hip=0.1885,
        thigh_length=0.429,
        thigh_com_from_hip=0.1857,
        shank_com_from_knee=0.1864,
        ankle_height=0.0683,
    )


def _check_limits(cmd: KneeAssist, cfg: AssistConfig) -> None:
    values = [
        cmd.knee_angle_target,
        cmd.knee_velocity_target,
        cmd.stiffness,
        cmd.damping,
        cmd.feedforward_torque,
        cmd.torque_limit,
        cmd.duration,
    ]
    assert all(math.isfinite(v) for v in values)
    assert cmd.mode in (AssistMode.DISENGAGED, AssistMode.IMPEDANCE)
    assert 0.0 <= cmd.torque_limit <= DEVICE_MAX_TORQUE
    assert abs(cmd.feedforward_torque) <= cmd.torque_limit
    assert 0.0 <= cmd.knee_angle_target <= KNEE_MAX_ANGLE
    assert cmd.stiffness >= 0.0 and cmd.damping >= 0.0
    assert 0.0 < cmd.duration <= cfg.command_duration
    if cmd.mode == AssistMode.DISENGAGED:
        assert cmd.feedforward_torque == 0.0 and cmd.stiffness == 0.0
        assert cmd.assist_phase == AssistPhase.NONE


@pytest.fixture(scope="session")
def assert_within_limits() -> Callable[[KneeAssist, AssistConfig], None]:
    return _check_limits
