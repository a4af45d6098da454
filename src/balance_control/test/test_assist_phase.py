"""Knee assist planner and phase tracker."""

from __future__ import annotations

import math

import pytest
from balance_control.core.assist import (
    AssistConfig,
    AssistMode,
    AssistPhase,
    KneeAssistPlanner,
)
from balance_control.core.controller import Phase
from balance_control.core.errors import ParameterError
from balance_control.core.phase import PhaseTracker
from hypothesis import given, settings
from hypothesis import strategies as st


def test_assist_sequence_primary_then_secondary(assert_within_limits) -> None:
    cfg = AssistConfig(body_mass=75.0)
    planner = KneeAssistPlanner(cfg)
    hs, det = 10.0, 10.15
    assert planner.step(10.1, False, math.nan, hs, 0.2).mode == AssistMode.DISENGAGED
    seen = []
    t = det
    while t < det + 0.5:
        cmd = planner.step(t, True, det, hs, 0.3)
        assert_within_limits(cmd, cfg)
        seen.append((t, cmd))
        t += 0.01
    prim = [c for _, c in seen if c.assist_phase == AssistPhase.PRIMARY_FLEXION]
    sec = [(t, c) for t, c in seen if c.assist_phase == AssistPhase.SECONDARY_EXTENSION]
    assert prim and sec
    assert all(c.feedforward_torque == pytest.approx(0.5 * 0.9 * 75.0) for c in prim)  # flexion
    assert all(c.feedforward_torque == pytest.approx(-0.9 * 75.0) for _, c in sec)  # extension
    assert all(c.knee_angle_target > 0.3 for c in prim)
    assert min(t for t, _ in sec) >= hs + cfg.secondary_onset - 1e-9
    # ends after the recovery window
    assert seen[-1][1].mode == AssistMode.DISENGAGED
    assert max(t for t, c in seen if c.mode == AssistMode.IMPEDANCE) <= det + cfg.recovery_window
    # slip over: disengaged at once
    assert planner.step(det + 0.1, False, det, hs, 0.3).mode == AssistMode.DISENGAGED


def test_torque_scaled_by_mass_capped_at_90() -> None:
    assert AssistConfig(body_mass=60.0).peak_torque == pytest.approx(54.0)
    assert AssistConfig(body_mass=120.0).peak_torque == pytest.approx(90.0)
    with pytest.raises(ParameterError):
        AssistConfig(torque_limit=120.0)


@settings(max_examples=150, deadline=None)
@given(
    mass=st.floats(20.0, 250.0),
    steps=st.lists(
        st.tuples(
            st.floats(-1.0, 2.0) | st.just(math.nan),
            st.booleans(),
            st.floats(-1.0, 2.0) | st.just(math.nan),
            st.floats(-4.0, 4.0) | st.just(math.nan) | st.just(math.inf),
        ),
        min_size=1,
        max_size=20,
    ),
)
def test_assist_never_outside_limits(assert_within_limits, mass, steps) -> None:
    cfg = AssistConfig(body_mass=mass)
    planner = KneeAssistPlanner(cfg)
    for t, slip, det, knee in steps:
        assert_within_limits(planner.step(t, slip, det, 0.0, knee), cfg)


def _slip(tr, side, t, in_stance=True, detected=False, v=0.0, hs=math.nan):
    o = tr.sides[side]
    o.slip_stamp, o.in_stance, o.slip_detected, o.xdot_s, o.heel_strike = (
        t,
        in_stance,
        detected,
        v,
        hs,
    )


def _contact(tr, side, t, c):
    o = tr.sides[side]
    o.contact_stamp, o.in_contact = t, c


def test_phase_sequence_s1_s3_s4_s2_s1() -> None:
    tr = PhaseTracker()
    seq = []
    # normal single stance on the left
    _slip(tr, "left", 0.40, hs=0.0)
    _contact(tr, "left", 0.40, True)
    _contact(tr, "right", 0.40, False)
    seq.append(tr.update(0.40).phase)
    # right heel strike on the slippery floor at 0.51, left still down (first sub-phase)
    _slip(tr, "right", 0.55, detected=True, v=0.5, hs=0.51)
    _contact(tr, "right", 0.55, True)
    _slip(tr, "left", 0.55, hs=0.0)
    _contact(tr, "left", 0.55, True)
    d = tr.update(0.55)
    seq.append(d.phase)
    assert d.stance_side == "right" and d.slip_active and d.slipping_side == "right"
    # left toe-off
    _slip(tr, "right", 0.6, detected=True, v=0.8, hs=0.51)
    _contact(tr, "right", 0.6, True)
    _slip(tr, "left", 0.6, in_stance=False)
    _contact(tr, "left", 0.6, False)
    seq.append(tr.update(0.6).phase)
    # compensatory step lands at 0.77 while the right foot still slides
    _slip(tr, "right", 0.8, detected=True, v=0.6, hs=0.51)
    _contact(tr, "right", 0.8, True)
    _slip(tr, "left", 0.8, hs=0.77)
    _contact(tr, "left", 0.8, True)
    d = tr.update(0.8)
    seq.append(d.phase)
    assert d.stance_side == "right"  # x_s stays the slipping foot
    # slip stops at 0.97
    _slip(tr, "right", 1.0, detected=True, v=0.0, hs=0.51)
    _contact(tr, "right", 1.0, True)
    _slip(tr, "left", 1.0, hs=0.77)
    _contact(tr, "left", 1.0, True)
    seq.append(tr.update(1.0).phase)
    # left lifts for the compensatory step
    _slip(tr, "right", 1.25, detected=True, v=0.0, hs=0.51)
    _contact(tr, "right", 1.25, True)
    _slip(tr, "left", 1.25, in_stance=False)
    _contact(tr, "left", 1.25, False)
    seq.append(tr.update(1.25).phase)
    assert seq == [Phase.S1, Phase.S3, Phase.S3, Phase.S4, Phase.S2, Phase.S1]
    # left touches down: recovery over, new stance leg
    _slip(tr, "left", 1.4, hs=1.39)
    _contact(tr, "left", 1.4, True)
    _slip(tr, "right", 1.4, detected=False, v=0.0, hs=0.51)
    _contact(tr, "right", 1.4, True)
    d = tr.update(1.4)
    assert not d.slip_active and d.stance_side == "left" and d.phase == Phase.S2


def test_contradictory_inputs_are_reported_and_safe() -> None:
    tr = PhaseTracker()
    # slip flagged on a leg that is not in stance and has no contact
    _slip(tr, "right", 1.0, in_stance=False, detected=True, v=1.0, hs=0.9)
    _contact(tr, "right", 1.0, False)
    _slip(tr, "left", 1.0, hs=0.5)
    _contact(tr, "left", 1.0, True)
    d = tr.update(1.0)
    assert not d.slip_active and d.phase == Phase.S1 and d.contradictions
    # stale inputs only: unknown phase
    d = tr.update(5.0)
    assert d.phase == Phase.UNKNOWN and d.stance_side == ""


@settings(max_examples=100, deadline=None)
@given(
    mass=st.floats(20.0, 250.0),
    t=st.floats(0.0, 0.6),
    knee=st.floats(-1.0, 3.0) | st.just(math.nan),
    slip=st.booleans(),
)
def test_commands_pass_the_rokad_driver_validation_unclamped(mass, t, knee, slip) -> None:
    """Contract with rokad_driver: our commands are accepted without any clamp warning."""
    control = pytest.importorskip("rokad_driver.core.control")
    planner = KneeAssistPlanner(AssistConfig(body_mass=mass))
    planner.step(0.1, slip, 0.1, 0.0, knee)
    cmd = planner.step(0.1 + t, slip, 0.1, 0.0, knee)
    raw = control.AssistTarget(
        stamp=0.1 + t,
        mode=int(cmd.mode),
        knee_angle_target=cmd.knee_angle_target,
        knee_velocity_target=cmd.knee_velocity_target,
        stiffness=cmd.stiffness,
        damping=cmd.damping,
        feedforward_torque=cmd.feedforward_torque,
        torque_limit=cmd.torque_limit,
        duration=cmd.duration,
    )
    result = control.validate_assist(raw)
    assert result.target is not None, result.error
    assert result.warnings == ()
