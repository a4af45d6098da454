"""Knee assist planner and phase tracker."""

from __future__ import annotations

import itertools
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
    cfg = AssistConfig(body_mass=75.0, preengage_window=0.0)
    planner = KneeAssistPlanner(cfg)
    hs, det = 10.0, 10.15
    assert planner.step(10.1, False, math.nan, hs, 0.2).mode == AssistMode.DISENGAGED
    seen = []
    t = det
    while t < det + 0.5:
        cmd = planner.step(t, True, det, hs, 0.3)
        assert_within_limits(cmd, cfg)
        seen.append((t, cmd))
        t += 0.001
    prim = [(t, c) for t, c in seen if c.assist_phase == AssistPhase.PRIMARY_FLEXION]
    sec = [(t, c) for t, c in seen if c.assist_phase == AssistPhase.SECONDARY_EXTENSION]
    assert prim and sec
    flex, ext = 0.5 * 0.9 * 75.0, -0.9 * 75.0
    # flexion level reached after the ramp (rate 2000 N m/s: 17 ms), extension level later
    assert max(c.feedforward_torque for _, c in prim) == pytest.approx(flex)
    assert min(c.feedforward_torque for _, c in sec) == pytest.approx(ext)
    assert all(c.feedforward_torque >= 0.0 for _, c in prim)
    assert all(c.knee_angle_target > 0.3 for _, c in prim)
    # the whole impedance law is bounded by the body-mass scale, not the device's 90 N m
    assert all(c.torque_limit == pytest.approx(0.9 * 75.0) for _, c in prim + sec)
    assert min(t for t, _ in sec) >= hs + cfg.secondary_onset - 1e-9
    # the extension level is held between the ramps
    t_ext = [t for t, c in sec if c.feedforward_torque == pytest.approx(ext)]
    assert t_ext[0] == pytest.approx(hs + cfg.secondary_onset + (flex - ext) / 2000.0, abs=2e-3)
    # ends after the recovery window, with the torque ramped to zero
    assert seen[-1][1].mode == AssistMode.DISENGAGED
    engaged = [(t, c) for t, c in seen if c.mode == AssistMode.IMPEDANCE]
    assert max(t for t, _ in engaged) <= det + cfg.recovery_window
    assert abs(engaged[-1][1].feedforward_torque) <= 2000.0 * 0.0011
    # the same detection never starts a second episode
    assert planner.step(det + 0.45, True, det, hs, 0.3).mode == AssistMode.DISENGAGED


def _ff_profile(cfg, events):
    planner = KneeAssistPlanner(cfg)
    out = []
    for t, slip, recovering, det, hs, knee in events:
        cmd = planner.step(t, slip, det, hs, knee, recovering=recovering)
        out.append((t, cmd))
    return out


@settings(max_examples=120, deadline=None)
@given(
    det=st.floats(0.0, 0.2),
    hs=st.floats(-0.2, 0.2) | st.just(math.nan),
    dt=st.sampled_from([0.001, 0.002, 0.005, 0.01]),
    flags=st.lists(st.tuples(st.booleans(), st.booleans()), min_size=5, max_size=80),
    rate=st.floats(200.0, 4500.0),
    mass=st.floats(40.0, 150.0),
)
def test_profile_is_continuous_and_never_flips_back(det, hs, dt, flags, rate, mass) -> None:
    """Phase changes (slip flag and recovery flag toggling) neither step nor restart the torque.

    Independent check on the sampled commands: |tau_ff(t2) - tau_ff(t1)| <= rate (t2 - t1),
    at most one sign change (flexion -> extension), and no flexion after extension.
    """
    cfg = AssistConfig(body_mass=mass, torque_rate=rate, preengage_window=0.0)
    events = []
    t = det
    for slip, rec in flags:
        for _ in range(5):
            events.append((t, slip, rec, det, hs, 0.3))
            t += dt
    prof = _ff_profile(cfg, events)
    prev_t, prev_ff = det - dt, 0.0
    signs: list[int] = []
    for t, cmd in prof:
        ff = cmd.feedforward_torque
        assert abs(ff - prev_ff) <= rate * (t - prev_t) + 1e-6
        if abs(ff) > 1e-9:
            sgn = 1 if ff > 0 else -1
            if not signs or signs[-1] != sgn:
                signs.append(sgn)
        prev_t, prev_ff = t, ff
    assert signs in ([], [1], [-1], [1, -1])


def test_a_dip_of_the_slip_velocity_right_after_the_start_does_not_end_the_episode() -> None:
    """Final gait_sim batch, slip_004 left: the episode started on one sample (|xdot_s| 0.08),
    the next samples were under the 0.05 m/s stop threshold, and the episode (2 N m by then)
    ended for good: that slip got no torque at all."""
    cfg = AssistConfig(preengage_window=0.0)
    planner = KneeAssistPlanner(cfg)
    hs, det = 4.498, 4.504
    ff = []
    for k in range(60):
        t = det + 0.001 * (k + 1)
        slipping = k == 0 or k >= 8  # slides, 7 samples under the threshold, slides again
        cmd = planner.step(t, slipping, det, hs, 0.3, recovering=True)
        ff.append(cmd.feedforward_torque)
        if 1 <= k < 8:
            assert cmd.mode == AssistMode.IMPEDANCE and cmd.feedforward_torque <= 2.0 + 1e-9
    assert max(ff) == pytest.approx(0.5 * cfg.peak_torque)  # the flexion level is reached
    # without the recovery going on, the same dip ends the episode for good
    p2 = KneeAssistPlanner(cfg)
    out = [p2.step(det + 0.001 * (k + 1), k == 0 or k >= 8, det, hs, 0.3, recovering=False)
           for k in range(60)]
    assert all(c.feedforward_torque == 0.0 for c in out[2:])


def test_standby_is_zero_authority_within_the_stance_window(assert_within_limits) -> None:
    cfg = AssistConfig(preengage_window=0.3)
    planner = KneeAssistPlanner(cfg)
    hs = 5.0
    cmd = planner.step(5.1, False, math.nan, hs, 0.2, device_stance=True)
    assert_within_limits(cmd, cfg)
    assert cmd.mode == AssistMode.IMPEDANCE and cmd.assist_phase == AssistPhase.NONE
    assert cmd.torque_limit == 0.0 and cmd.stiffness == 0.0 and cmd.feedforward_torque == 0.0
    assert planner.step(5.31, False, math.nan, hs, 0.2, device_stance=True).mode == (
        AssistMode.DISENGAGED)  # window over
    assert planner.step(5.1, False, math.nan, hs, 0.2, device_stance=False).mode == (
        AssistMode.DISENGAGED)  # swing
    assert planner.step(5.1, False, math.nan, hs, math.nan, device_stance=True).mode == (
        AssistMode.DISENGAGED)  # no knee angle
    off = KneeAssistPlanner(AssistConfig(preengage_window=0.0))
    assert off.step(5.1, False, math.nan, hs, 0.2, device_stance=True).mode == (
        AssistMode.DISENGAGED)


def test_early_end_releases_at_the_rate_and_invalid_input_disengages_at_once() -> None:
    cfg = AssistConfig(preengage_window=0.0)
    planner = KneeAssistPlanner(cfg)
    hs, det = 0.0, 0.05
    t = det
    while t < 0.2:
        planner.step(t, True, det, hs, 0.3)
        t += 0.002
    held = planner.step(t, True, det, hs, 0.3).feedforward_torque
    assert held == pytest.approx(33.75)
    # recovery over (e.g. the slipping foot lifted): released at torque_rate, not cut
    rel = []
    for k in range(1, 40):
        rel.append(planner.step(t + 0.001 * k, False, det, hs, 0.3, recovering=False))
    ff = [c.feedforward_torque for c in rel]
    assert ff[0] > 0.0 and all(b <= a for a, b in itertools.pairwise(ff))
    assert rel[-1].mode == AssistMode.DISENGAGED
    assert held - ff[0] <= cfg.torque_rate * 0.001 + 1e-9
    # no knee angle at all: never push blind
    p2 = KneeAssistPlanner(cfg)
    assert p2.step(0.06, True, det, hs, math.nan).mode == AssistMode.DISENGAGED
    # non-finite time: disengaged at once
    assert planner.step(math.nan, True, det, hs, 0.3).mode == AssistMode.DISENGAGED


def test_worn_rokad_follows_the_profile_without_a_safety_event() -> None:
    """Contract with rokad_driver: a full episode on the simulated, worn ROKAD (host safety,
    slew limits, firmware, series-elastic physics) produces no fault and tracks the profile."""
    link_mod = pytest.importorskip("rokad_driver.core.link")
    control = pytest.importorskip("rokad_driver.core.control")
    cfg = AssistConfig(body_mass=75.0)
    planner = KneeAssistPlanner(cfg)
    knee = math.radians(20.0)
    link = link_mod.SimulatedLink(device=link_mod.worn_device_params(),
                                  wearer=lambda t: (knee, 0.0))
    link.run(0.05)
    assert link.host.arm(link.t, "test").success
    hs, det = 0.1, 0.16
    cmds: dict[int, object] = {}

    def target(t: float):
        a = planner.step(t, det <= t < 0.5, det if t >= det else math.nan, hs, knee,
                         recovering=t < 0.5, device_stance=True)
        return control.AssistTarget(t, int(a.mode), a.knee_angle_target,
                                    a.knee_velocity_target, a.stiffness, a.damping,
                                    a.feedforward_torque, a.torque_limit, a.duration)

    link.target = target
    spring = []
    while link.t < 0.7:
        link.cycle()
        snap = link.host.snapshot(link.t, link.t)
        assert int(snap.state) < 3, snap.last_event  # never FAULT / ESTOP
        spring.append((link.t, link.device.spring_torque))
        cmds[len(spring)] = snap.commanded_torque
    assert max(s for _, s in spring) > 0.8 * 33.75  # flexion delivered
    assert min(s for _, s in spring) < -0.8 * 67.5  # extension delivered
    assert max(abs(s) for _, s in spring) < 90.0
    first = next(t for t, s in spring if abs(s) > 1.0)
    assert first - det < 0.015  # clutch pre-engaged: torque within a few command periods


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


def test_slip_of_the_compensatory_step_starts_its_own_recovery() -> None:
    """benchmark bag slip_mu0.05_recovered_left_100hz: a right recovery was active when the
    left heel struck the patch and slid; the left slip must become the reference at once."""
    tr = PhaseTracker()
    _slip(tr, "right", 3.0, detected=True, v=0.4, hs=2.95)
    _contact(tr, "right", 3.0, True)
    _slip(tr, "left", 3.0, in_stance=False)
    _contact(tr, "left", 3.0, False)
    d = tr.update(3.0)
    assert d.slip_active and d.slipping_side == "right"
    # left heel strike at 3.12 on the patch, sliding; the right foot still creeps
    _slip(tr, "left", 3.13, detected=True, v=0.6, hs=3.12)
    _contact(tr, "left", 3.13, True)
    _slip(tr, "right", 3.13, detected=True, v=0.2, hs=2.95)
    _contact(tr, "right", 3.13, True)
    d = tr.update(3.13)
    assert d.slipping_side == "left" and d.stance_side == "left" and d.slip_onset == 3.13
    assert d.phase in (Phase.S3, Phase.S4)
    # a trailing foot that slid before the recovery began does not take it over
    tr2 = PhaseTracker()
    _slip(tr2, "left", 1.0, detected=True, v=0.3, hs=0.5)
    _contact(tr2, "left", 1.0, True)
    _slip(tr2, "right", 1.0, detected=True, v=0.6, hs=0.9)
    _contact(tr2, "right", 1.0, True)
    d = tr2.update(1.0)
    assert d.slipping_side == "right"  # newest heel strike
    _slip(tr2, "left", 1.01, detected=True, v=0.3, hs=0.5)
    _slip(tr2, "right", 1.01, detected=True, v=0.6, hs=0.9)
    _contact(tr2, "left", 1.01, True)
    _contact(tr2, "right", 1.01, True)
    assert tr2.update(1.01).slipping_side == "right"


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


def test_a_contact_patch_stamped_just_after_the_step_still_counts() -> None:
    """Double stance with the other shoe's ContactPatch 0.1 ms newer than the SlipState that
    triggers the step (different clocks, IMU stamp jitter): S2, not S1; a patch far ahead
    (clock jumped back) does not count."""
    tr = PhaseTracker()
    _slip(tr, "right", 0.2899, hs=0.25)
    _contact(tr, "right", 0.2850, True)
    _slip(tr, "left", 0.2899, in_stance=False)
    _contact(tr, "left", 0.2900, True)
    tr.sides["left"].last_toe_off_event = 0.1  # the gait events alone would say: swing
    tr.sides["left"].last_heel_strike_event = 0.0
    assert tr.update(0.2899).phase == Phase.S2
    _contact(tr, "left", 0.5, True)  # 0.21 s in the future
    assert tr.update(0.2899).phase == Phase.S1
