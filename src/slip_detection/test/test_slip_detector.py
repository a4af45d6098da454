"""Streaming detector on synthetic walking: detection only in stance, bad input, recovery."""

import math

import numpy as np
import pytest
from slip_detection.core.config import DetectorConfig
from slip_detection.core.detector import LegSample, LegSlipDetector, replay
from slip_detection.core.errors import SlipConfigError
from slip_detection.core.synthetic import SlipSpec, synthetic_walk

CFG = DetectorConfig.from_values({})


@pytest.fixture(scope="module")
def slip_walk():
    return synthetic_walk(n_strides=6, slips={3: SlipSpec(0.15, 0.3)}, gyro_noise=0.01,
                          accel_noise=0.05, seed=7)


def test_slip_detected_shortly_after_heel_strike_and_only_there(slip_walk):
    r = replay(CFG, slip_walk.data)
    assert len(r.detections) == 1
    hs, det = r.detections[0]
    assert hs == pytest.approx(slip_walk.heel_strikes[3], abs=0.02)
    assert 0.0 <= det - hs <= 0.09
    # detected flag set only after a detection, EKF held 400 ms after it
    flagged = r.t[r.slip_detected > 0]
    assert flagged.min() >= det and flagged.max() <= det + 0.4 + 1e-9
    active = r.t[(r.ekf_active > 0) & (r.t > det) & (r.t < slip_walk.heel_strikes[4])]
    assert active.max() == pytest.approx(det + 0.4, abs=2e-3)
    assert np.all(np.isfinite(r.slip_indicator))


def test_no_detection_in_normal_walking_and_never_outside_stance():
    w = synthetic_walk(n_strides=10, gyro_noise=0.01, accel_noise=0.05, seed=11)
    r = replay(CFG, w.data)
    assert r.detections == []
    # a detector forced to always fire (S_s tiny, gamma huge) still fires only in stance
    eager = DetectorConfig.from_values({"indicator.slip_threshold": 1e-6,
                                        "indicator.gamma_deg_s2": 1e5})
    r2 = replay(eager, w.data)
    assert len(r2.detections) >= 8
    for hs, det in r2.detections:
        assert det >= hs
        i = np.searchsorted(r2.t, det)
        assert r2.in_stance[i] > 0


def test_nan_samples_are_dropped_without_false_detection(slip_walk):
    data = slip_walk.data.copy()
    rng = np.random.default_rng(2)
    bad = rng.choice(len(data), 50, replace=False)
    data[bad, rng.integers(1, 14, 50)] = np.nan
    data[bad[:5], 0] = np.nan
    r = replay(CFG, data)
    assert r.counters.invalid_samples == 50
    assert len(r.detections) == 1
    assert r.detections[0][0] == pytest.approx(slip_walk.heel_strikes[3], abs=0.02)


def test_time_jump_back_resets_and_recovers_at_next_stance(slip_walk):
    """A bag loop: the stamps restart from the beginning in the middle of a normal stance."""
    d = slip_walk.data
    cut = np.searchsorted(slip_walk.t, slip_walk.heel_strikes[2] + 0.1)
    looped = np.vstack([d[:cut], d])
    r = replay(CFG, looped)
    assert r.counters.time_jumps == 1
    # the one real slip is found again after the loop, nothing else
    assert len(r.detections) == 1
    assert r.detections[0][0] == pytest.approx(slip_walk.heel_strikes[3], abs=0.02)


def test_silent_sensor_resets_then_recovers():
    """300 ms of silence over a slip's heel strike: no detection there, recovery afterwards."""
    w = synthetic_walk(n_strides=8, slips={3: SlipSpec(), 6: SlipSpec()}, seed=7)
    t = w.t
    gap = (t > w.heel_strikes[3] - 0.2) & (t < w.heel_strikes[3] + 0.1)
    r = replay(CFG, w.data[~gap])
    assert r.counters.gaps == 1
    hs_found = [hs for hs, _ in r.detections]
    assert len(hs_found) == 1
    assert hs_found[0] == pytest.approx(w.heel_strikes[6], abs=0.02)


def test_duplicate_and_garbage_samples():
    det = LegSlipDetector(CFG)
    s = LegSample(1.0, *([0.0] * 12), 9.8)
    out, _ = det.process(s)
    assert out is not None
    out, _ = det.process(s)
    assert out is None and det.counters.duplicate_stamps == 1
    out, _ = det.process(LegSample(1.001, 1e9, *([0.0] * 11), 9.8))
    assert out is None and det.counters.invalid_samples == 1
    out, _ = det.process(LegSample(1.002, *([0.0] * 12), 9.8))
    assert out is not None and not out.in_stance and math.isnan(out.x_s)
    assert math.isnan(out.time_since_heel_strike)


@pytest.mark.parametrize(("name", "value"), [
    ("events.min_stride_time", 3.0),
    ("subject.imu_shank_distal_from_knee", 0.05),
    ("indicator.cutoff_hz", 600.0),
    ("ekf.r_accel", -1.0),
    ("ekf.foot_link", 1.0),
])
def test_bad_parameters_raise_with_a_message(name, value):
    with pytest.raises(SlipConfigError, match=name.split(".")[-1]):
        DetectorConfig.from_values({name: value})


def test_blanking_time_delays_the_slip_test_after_heel_strike(slip_walk):
    blank = DetectorConfig.from_values({"indicator.blanking_time": 0.016})
    r = replay(blank, slip_walk.data)
    assert len(r.detections) == 1
    hs, det = r.detections[0]
    assert det - hs >= 0.016 - 1e-6 > replay(CFG, slip_walk.data).detections[0][1] - hs


SLIDE = {"indicator.slide_distance": 0.01, "indicator.slide_speed": 0.2}


@pytest.mark.parametrize(("distance", "duration"), [(0.08, 0.4), (0.06, 0.5)])
def test_slide_rule_flags_a_slow_slide_that_the_indicator_misses(distance, duration):
    """A slow slide keeps thetaddot_HH above gamma: S_I never crosses S_s; the EKF slide
    rule (x_s >= 1 cm at >= 0.2 m/s for 10 ms) flags it inside the stance, once."""
    w = synthetic_walk(n_strides=6, slips={3: SlipSpec(distance, duration)}, gyro_noise=0.01,
                       accel_noise=0.05, seed=7)
    assert replay(CFG, w.data).detections == []
    r = replay(DetectorConfig.from_values(SLIDE), w.data)
    assert len(r.detections) == 1 and r.counters.slide_detections == 1
    hs, det = r.detections[0]
    assert hs == pytest.approx(w.heel_strikes[3], abs=0.02)
    # the true slide has reached the rule's distance 10 ms before the detection
    i = np.searchsorted(w.t, det - 0.01)
    assert w.x_s[i] >= 0.006
    assert det - hs <= 0.3


def test_slide_rule_needs_a_learnt_hip_velocity_and_a_fast_enough_slide():
    # a slide in the very first stance: v_x^Hip is still the default, the rule stays off
    first = synthetic_walk(n_strides=4, slips={0: SlipSpec(0.08, 0.4)}, seed=3)
    assert replay(DetectorConfig.from_values(SLIDE), first.data).counters.slide_detections == 0
    # a creep below slide_speed (4 cm over 0.6 s, peak 0.125 m/s) is not flagged
    creep = synthetic_walk(n_strides=6, slips={3: SlipSpec(0.04, 0.6)}, seed=3)
    assert replay(DetectorConfig.from_values(SLIDE), creep.data).detections == []
    # normal walking: no detection with the rule on
    w = synthetic_walk(n_strides=10, gyro_noise=0.01, accel_noise=0.05, seed=11)
    r = replay(DetectorConfig.from_values(SLIDE), w.data)
    assert r.detections == [] and r.counters.v_hip_updates >= 8


def test_slide_window_must_exceed_blanking():
    with pytest.raises(SlipConfigError, match="slide_window"):
        DetectorConfig.from_values({**SLIDE, "indicator.blanking_time": 0.05,
                                    "indicator.slide_window": 0.04})


#: the 100 Hz gait_sim profile's slide rule (config/slip_detector_gait_sim_100hz.yaml)
SLIDE_100HZ = {"sample_rate_hz": 100.0, "indicator.median_window": 0.05,
               "indicator.gamma_deg_s2": -800.0, "indicator.slide_distance": 0.015,
               "indicator.slide_speed": 0.5, "indicator.slide_time": 0.01,
               "indicator.blanking_time": 0.03}


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_slide_rule_hold_is_counted_in_samples_despite_stamp_jitter(sign):
    """At 100 Hz a 10 ms hold is two samples; +-0.2 ms of stamp jitter puts every other
    pair 9.6 ms apart, which must not cost the detection (a fast 3 cm slide the EKF
    follows over 30-40 ms after the heel strike)."""
    w = synthetic_walk(n_strides=6, rate_hz=100.0, slips={3: SlipSpec(0.03, 0.06)}, seed=7)
    data = w.data.copy()
    data[:, 0] += sign * 2e-4 * (-1.0) ** np.arange(len(data))
    r = replay(DetectorConfig.from_values(SLIDE_100HZ), data)
    assert len(r.detections) == 1 and r.counters.slide_detections == 1
    hs, det = r.detections[0]
    assert hs == pytest.approx(w.heel_strikes[3], abs=0.02)
    assert det - hs <= 0.05


def test_slide_rule_hold_runs_through_the_blanking():
    """The blanking guards S_I against the impact ring; the slide rule's hold may start in
    it, and its detection comes at the blanking's end: a 4 cm slide that the EKF has at
    x_s >= 15 mm, xdot_s >= 0.5 m/s only at 30 and 40 ms is found with a 40 ms blanking."""
    w = synthetic_walk(n_strides=6, rate_hz=100.0, slips={3: SlipSpec(0.04, 0.06)}, seed=7)
    blank40 = DetectorConfig.from_values({**SLIDE_100HZ, "indicator.blanking_time": 0.04})
    r = replay(blank40, w.data)
    assert len(r.detections) == 1 and r.counters.slide_detections == 1
    hs, det = r.detections[0]
    assert 0.04 - 1e-6 <= det - hs <= 0.045
    i = np.searchsorted(r.t, det)
    assert r.x_s[i - 1] >= 0.015 and r.xdot_s[i - 1] >= 0.5  # the hold began in the blanking
