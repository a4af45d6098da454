"""Episode extraction and ch. 6.4 prediction against ground truth (synthetic events)."""

from __future__ import annotations

import math

import pytest
from balance_control.core.evaluation import (
    BodySample,
    error_summary,
    find_episodes,
    predict_episodes,
)
from balance_control.core.profiles import predict_slip_duration
from balance_control.params import build_recovery_config, default_values

HS, TO, ONSET = 1, 3, 4


def test_episode_is_heel_strike_to_the_other_legs_touchdown() -> None:
    events = [
        (0.00, "left", HS),
        (0.12, "right", TO),
        (0.51, "right", HS),
        (0.53, "right", ONSET),
        (0.62, "left", TO),
        (0.77, "left", HS),
        (1.21, "right", TO),
        (1.39, "right", HS),
        (2.0, "left", ONSET),  # no heel strike just before: not a single-stance slip episode
    ]
    eps = find_episodes(events)
    assert len(eps) == 1
    assert eps[0].side == "right" and eps[0].duration == pytest.approx(0.26)


def test_prediction_uses_the_trailing_leg_at_heel_strike() -> None:
    cfg = build_recovery_config(default_values())
    events = [(0.51, "right", HS), (0.52, "right", ONSET), (0.6, "left", TO), (0.77, "left", HS)]
    # trailing (left) leg: hip extended 20 deg, knee flexed 10 deg; trunk upright
    body = [
        BodySample(
            0.51,
            0.3,
            1.2,
            {"left": math.radians(-20), "right": 0.3},
            {"left": math.radians(10), "right": 0.1},
        )
    ]
    res = predict_episodes(find_episodes(events), body, cfg.lip, cfg.controller, cfg.geometry)
    assert len(res) == 1
    thigh, shank = math.radians(20), math.radians(30)
    offset = cfg.geometry.shank * math.sin(shank) + cfg.geometry.thigh * math.sin(thigh)
    theta = -math.atan2(offset, cfg.controller.pendulum_length)
    assert res[0].trailing_angle == pytest.approx(theta)
    ref = predict_slip_duration(
        cfg.lip,
        theta,
        1.2,
        cfg.controller.toe_off_heel_velocity,
        cfg.controller.pendulum_length,
        cfg.controller.height,
    )
    assert res[0].predicted == pytest.approx(ref.total)
    s = error_summary(res)
    assert s["n"] == 1 and s["mean"] == pytest.approx(ref.total - 0.26)
    assert error_summary([]) == {"n": 0.0}
