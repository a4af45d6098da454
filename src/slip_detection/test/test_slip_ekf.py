"""EKF on synthetic 2-link slips: x_s recovered within 1 cm (independent forward model)."""

import numpy as np
import pytest
from slip_detection.core.config import DetectorConfig
from slip_detection.core.detector import replay
from slip_detection.core.synthetic import SlipSpec, synthetic_walk


@pytest.mark.parametrize(("distance", "duration"), [(0.15, 0.3), (0.05, 0.15), (0.30, 0.35)])
def test_ekf_recovers_heel_slip_within_a_centimetre(distance, duration):
    w = synthetic_walk(n_strides=4, slips={3: SlipSpec(distance, duration)},
                       gyro_noise=0.01, accel_noise=0.05, seed=1)
    cfg = DetectorConfig.from_values({})
    r = replay(cfg, w.data)
    hs = w.heel_strikes[3]
    idx = np.searchsorted(w.t, r.t)
    m = (r.t >= hs) & (r.t <= hs + 0.2) & (r.ekf_active > 0)
    assert m.sum() > 150
    err = r.x_s[m] - w.x_s[idx[m]]
    assert np.sqrt(np.mean(err**2)) < 0.01
    assert np.max(np.abs(err)) < 0.015
    # v_x^Hip learnt from the normal stances before the slip
    assert r.v_hip[-1] == pytest.approx(1.15, abs=0.05)


def test_ekf_angles_follow_the_true_angles():
    """Once the tilt filters have converged (after 2 s), q1^0, q2^0 and the EKF angles agree."""
    w = synthetic_walk(n_strides=5, slips={4: SlipSpec()})
    r = replay(DetectorConfig.from_values({}), w.data)
    idx = np.searchsorted(w.t, r.t)
    m = (r.ekf_active > 0) & (r.t > 2.0)
    assert np.max(np.abs(r.q1[m] - w.q1[idx[m]])) < np.radians(5.0)
    assert np.max(np.abs(r.q2[m] - w.q2[idx[m]])) < np.radians(5.0)
