"""Closed-loop walking: normal gait has no heel slip, a slippery patch makes the heel slide."""

import numpy as np
import pytest
from gait_sim.core.ground_truth import HEEL_STRIKE, SLIP_ONSET, TOE_OFF
from gait_sim.core.trial import SlipConfig, Trial, TrialConfig


def _run(cfg):
    tr = Trial(cfg)
    frames = list(tr.run())
    return tr, frames


@pytest.fixture(scope="module")
def normal():
    return _run(TrialConfig(duration=4.0, rate=100.0, noisy=False, seed=1))


@pytest.fixture(scope="module")
def slip():
    return _run(TrialConfig(duration=3.6, rate=100.0, noisy=False, seed=2,
                            slip=SlipConfig(side="left", step=3, mu_static=0.08,
                                            mu_dynamic=0.05, length=0.6)))


def test_normal_walking_is_stable_without_slip(normal):
    tr, frames = normal
    s = tr.summary
    assert not s.fell
    assert s.slips == []
    assert 1.05 < s.mean_speed < 1.35
    assert 0.12 < s.double_stance_fraction < 0.35
    events = [e for fr in frames for e in fr.events]
    assert sum(e.kind == HEEL_STRIKE for e in events) >= 6
    assert sum(e.kind == TOE_OFF for e in events) >= 6
    assert not any(e.kind == SLIP_ONSET for e in events)


def test_stance_heel_does_not_drift(normal):
    _, frames = normal
    xs = [abs(fr.feet[side].x_s) for fr in frames if fr.t > 1.0 for side in ("left", "right")
          if fr.feet[side].in_contact]
    assert max(xs) < 0.01
    # mid-stance: the loaded foot sticks
    v = [abs(fr.feet[s].xdot_s) for fr in frames if fr.t > 1.0 for s in ("left", "right")
         if fr.feet[s].normal_force > 500.0]
    assert np.median(v) < 0.01


def test_normal_gait_kinematics_and_load(normal):
    _, frames = normal
    ja = np.degrees(np.array([fr.joint_angles for fr in frames if fr.t > 1.0]))
    knee = ja[:, 1]
    assert knee.max() > 50.0 and knee.min() < 10.0        # swing flexion, stance extension
    fz = np.array([fr.feet["left"].normal_force + fr.feet["right"].normal_force
                   for fr in frames if fr.t > 1.0])
    assert np.mean(fz) == pytest.approx(75.0 * 9.81, rel=0.05)   # body weight on average


def test_slippery_patch_makes_the_heel_slide(slip):
    tr, frames = slip
    s = tr.summary
    assert s.patch is not None
    first = min(s.slips, key=lambda sl: sl["onset"])
    assert first["side"] == "left"
    assert first["distance"] > 0.05
    assert first["peak_speed"] > 0.5
    # the slip starts at the heel strike on the patch (ch. 4.4)
    hs = [e.t for fr in frames for e in fr.events
          if e.kind == HEEL_STRIKE and e.side == "left" and e.t <= first["onset"]]
    assert first["onset"] - hs[-1] < 0.06


def test_friction_during_slip_is_dynamic_coulomb(slip):
    # |F_x| = μ_d F_n while the heel slides on the patch (first 150 ms: still on it)
    tr, frames = slip
    onset = min(sl["onset"] for sl in tr.summary.slips)
    ratios = [abs(fr.feet["left"].friction_force) / fr.feet["left"].normal_force
              for fr in frames if fr.feet["left"].slipping and onset <= fr.t < onset + 0.15
              and abs(fr.feet["left"].xdot_s) > 0.3 and fr.feet["left"].normal_force > 100.0
              and fr.feet["left"].mu_dynamic < 0.1]
    assert len(ratios) >= 5
    assert np.median(ratios) == pytest.approx(0.05, abs=0.01)


@pytest.fixture(scope="module")
def normal_1khz():
    return _run(TrialConfig(duration=5.0, rate=1000.0, noisy=False, seed=3))


def test_heel_strike_is_gentle_on_dry_floor(normal_1khz):
    """Swing-leg retraction, push-off and a yielding trailing leg: a human-like heel strike.

    Every touch-down after the start-up: the heel barely skids (< 3 mm, < 0.4 m/s; the
    simulator used to skid 2-6 mm at 0.45-0.9 m/s), meets the floor moving slowly forward,
    the vertical GRF has no impact spike (< 1.5 BW in the first 10 ms; it was 2.3 BW) and the
    leading foot stays loaded through weight acceptance (> 0.35 BW over 3-30 % of stance;
    it used to unload to ~0.27 BW while the trailing leg pushed the body up).
    """
    _, frames = normal_1khz
    bw = 75.0 * 9.81
    n_checked = 0
    for side in ("left", "right"):
        t = np.array([fr.t for fr in frames])
        on = np.array([fr.feet[side].in_contact for fr in frames])
        fn = np.array([fr.feet[side].normal_force for fr in frames]) / bw
        xd = np.array([fr.feet[side].xdot_s for fr in frames])
        xs = np.array([fr.feet[side].x_s for fr in frames])
        starts = np.flatnonzero(on[1:] & ~on[:-1]) + 1
        ends = np.flatnonzero(~on[1:] & on[:-1]) + 1
        for k in starts:
            later = ends[ends > k]
            if t[k] < 1.2 or not len(later):
                continue
            e = int(later[0])
            rel = (t[k:e] - t[k]) / (t[e] - t[k])
            assert np.max(np.abs(xs[k:k + 50])) < 0.003
            assert np.max(np.abs(xd[k:k + 50])) < 0.4
            assert -0.1 < xd[k] < 0.5
            assert fn[k:k + 10].max() < 1.5
            assert fn[k:e][(rel > 0.03) & (rel < 0.3)].min() > 0.35
            n_checked += 1
    assert n_checked >= 4


def test_dynamic_similarity_is_the_identity_for_the_reference_leg():
    from gait_sim.core.controller import GaitController, GaitParams
    from gait_sim.core.gait_reference import GaitReference

    ref = GaitReference.load()
    p = GaitParams()
    ctl = GaitController(ref, p, leg_length=p.reference_leg_length)
    for v in (1.0, 1.2, 1.7):
        assert ctl.stride_time(v) == p.stride_time(ref, v)          # bit for bit
    # a longer leg at the same speed: Froude-equivalent speed v sqrt(L0/L), times x sqrt(L/L0)
    # -> stride time x (L/L0)^(3/4), thigh excursion x (L0/L)^(1/4) above the reference speed
    tall = GaitController(ref, p, leg_length=1.2 * p.reference_leg_length)
    assert tall.stride_time(1.2) == pytest.approx(p.stride_time(ref, 1.2) * 1.2**0.75)
    assert tall.excursion_scale(1.7) == pytest.approx(ctl.excursion_scale(1.7) * 1.2**-0.25)


@pytest.mark.parametrize("speed", [1.0, 1.5])
def test_tall_subject_walks_without_dry_floor_slips(speed):
    """1.85 m / 90 kg: without the leg-length scaling of the gait clock its heels skid on the
    dry floor at every few strikes (8 slips in 8 s at 1.0 m/s)."""
    from gait_sim.core.anthropometrics import subject_from_height_mass

    tr = Trial(TrialConfig(duration=6.0, rate=100.0, speed=speed, noisy=False,
                           subject=subject_from_height_mass(1.85, 90.0)))
    for _ in tr.blocks():
        pass
    assert tr.summary.outcome == "normal"
    assert tr.summary.slips == []


def test_fitted_shoe_scales_every_shoe_length():
    """fitted_shoe: identity for the config/subject.yaml foot, lengths x k and the cell area
    x k² for another foot (k = foot length / 0.266 m), out-of-range feet refused."""
    from dataclasses import replace

    from gait_sim.core.anthropometrics import Subject, subject_from_height_mass
    from gait_sim.core.errors import ConfigError
    from gait_sim.core.trial import DEFAULT_SHOE, fitted_shoe

    assert fitted_shoe(DEFAULT_SHOE, Subject()) == DEFAULT_SHOE
    small = subject_from_height_mass(1.55, 50.0)
    k = small.foot_length / Subject().foot_length
    shoe = fitted_shoe(DEFAULT_SHOE, small)
    assert shoe["length"] == pytest.approx(0.27 * k)
    assert shoe["pressure_rows_x"][-1] == pytest.approx(0.24 * k)
    assert shoe["heel_sensor_position"][0] == pytest.approx(0.045 * k)
    assert shoe["pressure_cell_area"] == pytest.approx(2e-4 * k * k)
    assert DEFAULT_SHOE["length"] == 0.27            # the shared geometry is not touched
    with pytest.raises(ConfigError, match="shoe scale"):
        fitted_shoe(DEFAULT_SHOE, replace(small, foot_length=0.1))


def test_small_subject_walks_in_a_fitted_shoe():
    """1.55 m / 50 kg at 1.7 m/s: in the shared 0.27 m shoe (a 0.266 m foot's) the swing toe
    scuffs the floor (every stride from 1.3 m/s) and the walker falls; in a shoe fitted to its
    0.236 m foot it walks without a slip or a scuff (docs/gait_sim.md, session 6b)."""
    from gait_sim.core.anthropometrics import subject_from_height_mass

    def walk(fit: bool) -> Trial:
        tr = Trial(TrialConfig(duration=6.0, rate=100.0, speed=1.7, noisy=False,
                               subject=subject_from_height_mass(1.55, 50.0), fit_shoe=fit))
        for _ in tr.blocks():
            pass
        return tr

    shared, fitted = walk(False), walk(True)
    assert shared.summary.fell
    assert fitted.summary.outcome == "normal" and fitted.summary.slips == []
    assert fitted.sole.length == pytest.approx(0.27 * 0.2356 / 0.266)
    md = TrialConfig(fit_shoe=True, subject=subject_from_height_mass(1.55, 50.0)).metadata()
    assert md["fit_shoe"] == "True" and float(md["shoe.length"]) == fitted.sole.length
    assert "fit_shoe" not in TrialConfig().metadata()
