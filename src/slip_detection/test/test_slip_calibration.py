"""Calibration rules of gamma and S_s on synthetic walking (ch. 5.5.3 and the envelope rule)."""

import math

import numpy as np
import pytest
from slip_detection.core.calibration import calibrate, calibrate_envelope, params_yaml
from slip_detection.core.config import DetectorConfig
from slip_detection.core.detector import replay
from slip_detection.core.errors import CalibrationError
from slip_detection.core.synthetic import SlipSpec, synthetic_walk


@pytest.fixture(scope="module")
def normal_runs():
    cfg = DetectorConfig.from_values({})
    walks = [synthetic_walk(n_strides=6, gyro_noise=0.01, accel_noise=0.05, seed=s)
             for s in (21, 22)]
    return walks, [replay(cfg, w.data) for w in walks]


def test_seed_rule_uses_the_trough_of_the_mean_profile(normal_runs):
    _, runs = normal_runs
    cal = calibrate(runs, window=0.15, k=2.0)
    mean = cal.theta_profiles.mean(axis=0)
    i = int(np.argmin(mean))
    vals = np.degrees(cal.theta_profiles[:, i])
    assert cal.peak_time == pytest.approx(cal.grid[i])
    assert cal.gamma_deg_s2 == pytest.approx(vals.mean() - 2 * vals.std(ddof=1))
    assert "gamma_deg_s2" in params_yaml(cal, ["a.mcap"], 2.0)


def test_envelope_rule_flags_no_calibration_stance_and_still_detects_a_slip(normal_runs):
    walks, runs = normal_runs
    cal = calibrate_envelope(runs, slip_threshold=1.57, k=2.0)
    assert math.isfinite(cal.gamma_deg_s2)
    tuned = DetectorConfig.from_values({"indicator.gamma_deg_s2": cal.gamma_deg_s2})
    for walk in walks:
        assert replay(tuned, walk.data).detections == []
    slip = synthetic_walk(n_strides=4, slips={3: SlipSpec(0.15, 0.3)}, gyro_noise=0.01,
                          accel_noise=0.05, seed=23)
    found = [hs for hs, _ in replay(tuned, slip.data).detections]
    assert any(abs(hs - slip.heel_strikes[3]) < 0.02 for hs in found)


def test_too_little_data_is_an_error():
    cfg = DetectorConfig.from_values({})
    run = replay(cfg, synthetic_walk(n_strides=2).data)
    with pytest.raises(CalibrationError, match="normal stances"):
        calibrate([run])
    with pytest.raises(CalibrationError, match="normal stances"):
        calibrate_envelope([run], 1.57)
