"""Ch. 6.5's recovered-slip sequence S1 -> S3 -> S4 -> S2 -> S1, from the physics (issue 3).

The trial of bags/slip_mu0.13_recovered_s3s4s2_left_100hz.mcap (bags/make_benchmark.sh):
0.88 m/s, a soapy patch μ_s 0.55 / μ_d 0.13 (Table 2.1's soap has μ_d 0.1), 0.45 m long,
reaction delay 0.2 s (ch. 6.7), compensatory-step hip gain ``step_kp_hip`` 300 N m/rad. With
the default 900 N m/rad the step's saturated swing-hip torque, reacted by the stance hip,
lifts the slipped foot off the floor at the reaction (flight, no S4).

Session 7 (the double-stance weight-transfer gait is the default): the heel lands faster
(0.17 m/s at 1.0 m/s instead of 0.06) and a soap patch slips at the heel strike from ~0.95 m/s
up, so the session-5 trial (1.0 m/s, μ_d 0.1, step_kp_hip 225) no longer shows the sequence;
at 0.88 m/s with μ_d 0.13 the heel is arrested again and the slide starts as the trailing
foot unloads (docs/gait_sim.md, "Phase sequences"). The setting is narrow: μ_d 0.125 and 0.135
fail at 0.88 m/s; 0.87-0.89 m/s, patches of 0.42-0.48 m and step_kp_hip 225-400 pass.

What happens, in ms after the heel strike on the patch (bench_gait_sim_phase_sequence.py):
- 104: the slip onset. The slide starts in the terminal double stance, when the trailing
  foot has unloaded, not at the heel strike. The loading-response RCOF peak of this walker
  comes before the trailing toe-off (docs/gait_sim.md, bench_gait_sim_phase_sequence.py), so
  on a uniform patch no slip starts after it.
- 183: the trailing toe-off, the foot still sliding: S3 (single-stance slip).
- 304: the reaction.
- 355: the swing leg lands on the patch, loaded, while the slipped foot still slides: S4.
- 451: both slides have stopped, both feet down: S2.
- 534: the stepping foot lifts for its next step: S1 on the slipped foot.
"""

import pytest
from gait_sim.core.ground_truth import (
    HEEL_STRIKE,
    PHASE_FALL,
    PHASE_S1,
    PHASE_S2,
    PHASE_S3,
    PHASE_S4,
    TOE_OFF,
)
from gait_sim.core.trial import SlipConfig, Trial, TrialConfig


def _cfg(step_kp_hip: float | None = 300.0) -> TrialConfig:
    gait = {} if step_kp_hip is None else {"step_kp_hip": step_kp_hip}
    return TrialConfig(speed=0.88, rate=1000.0, duration=3.2, noisy=False, seed=205,
                       reaction_delay=0.2, gait=gait,
                       slip=SlipConfig(side="left", step=2, mu_static=0.55, mu_dynamic=0.13,
                                       length=0.45))


def _run(cfg: TrialConfig) -> tuple[Trial, list]:
    tr = Trial(cfg)
    return tr, list(tr.run())


@pytest.fixture(scope="module")
def trial():
    return _run(_cfg())


def _timeline(frames, t0: float, t1: float) -> list[tuple[float, int]]:
    seq: list[tuple[float, int]] = []
    for fr in frames:
        if t0 <= fr.t <= t1 and (not seq or seq[-1][1] != fr.phase):
            seq.append((fr.t, fr.phase))
    return seq


def _first_slip(tr: Trial, frames) -> tuple[float, float, float]:
    """(heel strike on the patch, slip onset, trailing toe-off) of the first slip."""
    first = min(tr.summary.slips, key=lambda s: float(s["onset"]))
    assert first["side"] == "left"
    onset = float(first["onset"])
    evs = sorted((e.t, e.side, e.kind) for fr in frames for e in fr.events)
    hs = max(t for t, s, k in evs if s == "left" and k == HEEL_STRIKE and t <= onset + 1e-9)
    to = min(t for t, s, k in evs if s == "right" and k == TOE_OFF and t > hs)
    return hs, onset, to


def test_recovered_slip_runs_s3_s4_s2_s1(trial):
    tr, frames = trial
    assert tr.summary.outcome == "recovered"
    hs, onset, to = _first_slip(tr, frames)
    # not a heel-strike slip: the slide starts in the terminal double stance, as the trailing
    # foot unloads (80-160 ms), and the foot is still sliding at the trailing toe-off
    assert 0.08 <= onset - hs < to - hs
    at_to = next(fr for fr in frames if fr.t >= to)
    assert at_to.feet["left"].slipping and not at_to.feet["right"].in_contact
    seq = _timeline(frames, to, to + 0.6)
    phases = [p for _, p in seq]
    assert phases[:4] == [PHASE_S3, PHASE_S4, PHASE_S2, PHASE_S1]
    assert PHASE_FALL not in phases
    t_s4, t_s2, t_s1 = seq[1][0], seq[2][0], seq[3][0]
    # the single-stance slip lasts like the seed's (0.26 s, ch. 6.5) and the step comes
    # after the reaction onset (slip onset + 0.2 s), not by the normal swing clock
    assert 0.15 <= t_s4 - to <= 0.3
    assert t_s4 > onset + 0.2
    assert t_s2 - t_s4 >= 0.03 and t_s1 - t_s2 >= 0.03


def test_double_stance_slip_is_physical(trial):
    """In S4 the step carries load while the slipped foot still slides (not the truth's
    SLIP_END hysteresis on a stopped foot); in S2 both feet are down and at rest; S1 begins
    with the stepping foot leaving the floor, the slipped foot down all along."""
    tr, frames = trial
    hs, _, to = _first_slip(tr, frames)
    seq = _timeline(frames, to, to + 0.6)
    t_s4, t_s2, t_s1 = seq[1][0], seq[2][0], seq[3][0]
    s4 = [fr for fr in frames if t_s4 <= fr.t < t_s2]
    both = [fr for fr in s4 if fr.feet["right"].normal_force > 300.0
            and abs(fr.feet["left"].xdot_s) > 0.3]
    assert len(both) >= 5          # >= 5 ms of a loaded step on a still-sliding foot
    s2 = [fr for fr in frames if t_s2 <= fr.t < t_s1]
    assert all(fr.feet["left"].in_contact and fr.feet["right"].in_contact for fr in s2)
    assert all(abs(fr.feet[s].xdot_s) < 0.1 for fr in s2 for s in ("left", "right"))
    at_s1 = next(fr for fr in frames if fr.t >= t_s1)
    assert at_s1.feet["left"].in_contact and not at_s1.feet["right"].in_contact
    assert all(fr.feet["left"].in_contact for fr in frames if hs + 0.005 <= fr.t <= t_s1)


def test_default_step_gain_lifts_the_slipped_foot():
    """The same patch with the default step_kp_hip (900): the slipped foot leaves the floor
    after the reaction, so the sequence S3 -> S4 -> S2 -> S1 does not occur."""
    tr, frames = _run(_cfg(None))
    hs, _, to = _first_slip(tr, frames)
    flight = [fr.t for fr in frames if hs + 0.005 <= fr.t <= hs + 0.6
              and not fr.feet["left"].in_contact]
    assert flight and flight[0] > to
    phases = [p for _, p in _timeline(frames, to, to + 0.6)]
    assert phases[:4] != [PHASE_S3, PHASE_S4, PHASE_S2, PHASE_S1]


def test_cli_gait_overrides(tmp_path):
    from gait_sim.cli import gait_overrides, main
    from gait_sim.core.errors import GaitSimError

    assert gait_overrides(["step_kp_hip=225", "step_keeps_lead=false"]) == {
        "step_kp_hip": 225.0, "step_keeps_lead": False}
    for bad in ("step_kp_hip", "step_kp_hip=", "=3", "step_kp_hip=fast"):
        with pytest.raises(GaitSimError):
            gait_overrides([bad])
    # unknown names and the trial's own keys are refused with exit code 2
    out = str(tmp_path / "x.mcap")
    assert main(["trial", "-o", out, "--duration", "0.5", "--gait", "no_such_gain=1"]) == 2
    assert main(["trial", "-o", out, "--duration", "0.5", "--gait", "speed=1.3"]) == 2
