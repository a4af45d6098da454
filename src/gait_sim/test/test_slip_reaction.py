"""Slip reaction (ch. 6.4-6.7): a compensatory step of the trailing leg lands like a human's.

The seed measures the single-stance slip phase (slipping heel strike to the touch-down of
the other foot) at 0.26 s (ch. 6.5, Fig. 6.5: 0.51 -> 0.77 s; Fig. 5.4: 0.27 s); the
reaction starts ~200 ms after the slip onset (ch. 5.3, 6.7). Before this fix the reaction
of a recovered slip never started (the slide had stopped within the delay) and the
trailing foot touched down only after a 0.6 s swing (0.78 s after the heel strike).
"""

import numpy as np
import pytest
from gait_sim.core.controller import GaitController, GaitParams
from gait_sim.core.gait_reference import GaitReference
from gait_sim.core.ground_truth import HEEL_STRIKE, PHASE_S1, PHASE_S3, PHASE_S4, TOE_OFF
from gait_sim.core.trial import SlipConfig, Trial, TrialConfig

DELAY = 0.2


def _recovered_cfg(gain: float = 1.0) -> TrialConfig:
    # the benchmark's slip_mu0.05_recovered_left trial (bags/make_benchmark.sh), ideal sensors
    return TrialConfig(speed=1.2, rate=100.0, duration=3.4, noisy=False, seed=201,
                       reaction_delay=DELAY, reaction_gain=gain,
                       slip=SlipConfig(side="left", step=2, mu_static=0.08, mu_dynamic=0.05,
                                       length=0.4))


@pytest.fixture(scope="module")
def recovered():
    tr = Trial(_recovered_cfg())
    frames = list(tr.run())
    return tr, frames


def _events(frames):
    return sorted((e.t, e.side, e.kind) for fr in frames for e in fr.events)


def test_trailing_foot_touches_down_within_the_human_range(recovered):
    tr, frames = recovered
    assert tr.summary.outcome == "recovered"
    first = min(tr.summary.slips, key=lambda s: float(s["onset"]))
    onset = float(first["onset"])
    evs = _events(frames)
    t_hs = max(t for t, s, k in evs if s == "left" and k == HEEL_STRIKE and t <= onset + 1e-9)
    assert onset - t_hs < 0.02                       # the slip starts at the heel strike
    toe_off = min(t for t, s, k in evs if s == "right" and k == TOE_OFF and t > t_hs)
    touch = min(t for t, s, k in evs if s == "right" and k == HEEL_STRIKE and t > toe_off)
    # human compensatory steps land ~0.25-0.4 s after the slip onset (seed 0.26 / 0.27 s);
    # the old controller: 0.78 s
    assert 0.25 <= touch - t_hs <= 0.40
    # and after the reaction onset, not by the normal swing clock before it
    assert touch > onset + DELAY


def test_phase_sequence_of_a_recovered_slip(recovered):
    """S4 (heel strike on the patch in double stance) -> S3 (trailing foot lifted) -> ...
    -> S1 again (ch. 4.4: S1 -> S4 -> S3 -> S1), no fall."""
    tr, frames = recovered
    onset = min(float(s["onset"]) for s in tr.summary.slips)
    seq: list[int] = []
    for fr in frames:
        if onset <= fr.t <= onset + 0.8 and (not seq or seq[-1] != fr.phase):
            seq.append(fr.phase)
    # the truth flags the slip once it has slid 1 cm (PHASE_S2 until then)
    seq = seq[seq.index(PHASE_S4):]
    assert seq[:2] == [PHASE_S4, PHASE_S3]
    assert PHASE_S1 in seq[2:]
    assert 5 not in seq


def test_nothing_changes_before_the_reaction_onset(recovered):
    """The reaction acts only from slip onset + delay: a trial without it is the same before."""
    tr, frames = recovered
    onset = min(float(s["onset"]) for s in tr.summary.slips)
    other = Trial(_recovered_cfg(gain=0.0))
    ref = [fr for fr in other.run() if fr.t < onset + DELAY]
    mine = [fr for fr in frames if fr.t < onset + DELAY]
    assert len(ref) == len(mine) > 100
    for a, b in zip(ref, mine, strict=True):
        assert np.array_equal(a.joint_angles, b.joint_angles)
        assert np.array_equal(a.com, b.com)


def test_reaction_is_latched_to_a_short_slip():
    """A slip that stopped within the delay still gets its reaction (the CNS perceived the
    onset); with reaction_latch False it does not (the old behaviour)."""
    ref = GaitReference.load()
    for latch, expect in ((True, True), (False, False)):
        ctl = GaitController(ref, GaitParams(reaction_latch=latch))
        ctl.state.swing = {"left": False, "right": False}   # the right foot toes off at once
        load = {"left": 700.0, "right": 0.0}
        reacted_at = -1.0
        for k in range(400):
            t = 1.0 + 0.001 * k
            sliding = 1.0 <= t < 1.1          # a 0.1 s slide of the left foot
            ev = ctl.update_events(t, load, {"left": sliding, "right": False},
                                   {"left": 1.0 if sliding else -1.0, "right": -1.0},
                                   (0.0, -0.4))
            if ("left", "reaction") in ev:
                reacted_at = t
        assert (reacted_at > 0.0) is expect
        if expect:
            assert reacted_at == pytest.approx(1.0 + DELAY, abs=1.5e-3)
            # the step target: d_csl beyond where the stepping foot left the floor, at the
            # commanded 1.14 m/s of t = 1.2 s (ramp 1.1 -> 1.2 m/s over 3 s)
            assert ctl.state.toe_off_x["right"] == -0.4
            assert ctl.state.step_target_x == pytest.approx(-0.4 + 0.32464, abs=2e-4)


def test_compensatory_step_length_is_the_seed_fit():
    """d_csl = h (0.9003 v / sqrt(g h) - 0.0622) (ch. 6.4, from [123]): 1.75 m at 1.2 m/s."""
    ctl = GaitController(GaitReference.load(), GaitParams(), height=1.75)
    assert ctl.compensatory_step_length(1.2) == pytest.approx(0.34745, abs=2e-4)
    assert ctl.compensatory_step_length(0.05) == 0.0


@pytest.mark.parametrize(("slide", "still_sliding", "expect"), [
    (0.03, False, False),   # a small slip, recovered by postural control alone: no step
    (0.12, False, True),    # a stopped slide beyond reaction_min_slide: the step follows
    (0.12, True, True),
    (0.30, True, False),    # too severe at the reaction onset: overwhelmed (a fall)
])
def test_reaction_depends_on_the_slide(slide, still_sliding, expect):
    ctl = GaitController(GaitReference.load(), GaitParams())
    load = {"left": 700.0, "right": 0.0}
    reacted = False
    for k in range(400):
        t = 1.0 + 0.001 * k
        sliding = 1.0 <= t < (1.5 if still_sliding else 1.1)
        ev = ctl.update_events(t, load, {"left": sliding, "right": False},
                               {"left": 1.0, "right": -1.0}, (0.0, -0.4),
                               {"left": slide, "right": 0.0})
        reacted |= ("left", "reaction") in ev
    assert reacted is expect
