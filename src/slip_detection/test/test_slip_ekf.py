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


def test_update_equals_filterpy_extended_kalman_filter_update():
    """The gated update reuses S; the result must be filterpy's EKF update exactly."""
    from filterpy.kalman import ExtendedKalmanFilter
    from slip_detection.core.slip_ekf import SlipEKF
    from slip_detection.core.slip_model import outputs, transition

    cfg = DetectorConfig.from_values({"ekf.gate_chi2": 1e6})
    ekf = SlipEKF(cfg.geometry, cfg.ekf)
    ekf.start(-0.2, -0.4, 1.1)
    ref = ExtendedKalmanFilter(dim_x=4, dim_z=3)
    ref.x, ref.P, ref.R = ekf.x.copy(), ekf.P.copy(), ekf.kf.R.copy()
    rng = np.random.default_rng(4)
    for _ in range(50):
        w = rng.normal(0, 1, 4) * [2.0, 2.0, 20.0, 20.0]
        a_hx = float(rng.normal(0, 2))
        assert ekf.step(1e-3, *w, a_hx, 0.01, 0.001)
        x_new, F = transition(cfg.geometry, ref.x, *w, 1e-3)
        ref.x = x_new
        ref.P = F @ ref.P @ F.T + np.diag(ekf._q_rates * 1e-3)
        h, H = outputs(cfg.geometry, ref.x, *w, -0.2, -0.4, 0.01, 0.001, 1.1, ekf.elapsed)
        ref.update(np.array([a_hx, 0.0, 0.0]), HJacobian=lambda _x, H=H: H,
                   Hx=lambda _x, h=h: h)
        np.testing.assert_allclose(ekf.x, ref.x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ekf.P, ref.P, rtol=1e-7, atol=1e-14)


def test_gate_rejects_an_outlier_and_counts_it():
    from slip_detection.core.slip_ekf import SlipEKF

    cfg = DetectorConfig.from_values({})
    ekf = SlipEKF(cfg.geometry, cfg.ekf)
    ekf.start(-0.2, -0.4, 1.1)
    x_before = ekf.x.copy()
    assert not ekf.step(1e-3, 0.0, 0.0, 0.0, 0.0, 500.0, 0.0, 0.0)  # absurd heel acceleration
    assert ekf.rejected == 1 and ekf.last_nis > cfg.ekf.gate_chi2
    np.testing.assert_allclose(ekf.x[2:], x_before[2:])


def test_hip_velocity_profile_recovers_the_slip_and_integrates_the_travel():
    """ekf.v_hip_profile: (5.9) of the previous normal stance as a profile, (5.10) with its
    integral; on the synthetic walk (constant hip speed) it must do what the mean does."""
    w = synthetic_walk(n_strides=4, slips={3: SlipSpec(0.15, 0.3)}, gyro_noise=0.01,
                       accel_noise=0.05, seed=1)
    cfg = DetectorConfig.from_values({"ekf.v_hip_profile": True,
                                      "ekf.v_hip_profile_weight": 0.7})
    from slip_detection.core.detector import LegSlipDetector

    det = LegSlipDetector(cfg)
    r = replay(cfg, w.data, det)
    hs = w.heel_strikes[3]
    idx = np.searchsorted(w.t, r.t)
    m = (r.t >= hs) & (r.t <= hs + 0.2) & (r.ekf_active > 0)
    err = r.x_s[m] - w.x_s[idx[m]]
    assert np.sqrt(np.mean(err**2)) < 0.01
    prof = np.array(det.v_profile)
    assert len(prof) > 300 and np.median(prof) == pytest.approx(1.15, abs=0.1)
    # the travel is the trapezoidal integral of the profile, sample by sample
    travel = np.concatenate([[0.0], np.cumsum(0.5e-3 * (prof[1:] + prof[:-1]))])
    np.testing.assert_allclose(det._v_travel, travel, atol=1e-12)
    # blending: weight w of the newest stance
    det._update_profile([2.0] * 10)
    np.testing.assert_allclose(det.v_profile[:10], 0.7 * 2.0 + 0.3 * prof[:10])
    assert len(det.v_profile) == 10


@pytest.mark.parametrize("recovery", [0.0, 0.02])
def test_gate_recovery_pulls_a_diverged_state_back(recovery):
    """A state thrown off by a spike is not locked out by the gate (ekf.gate_recovery_time).

    The heel stands still (consistent zero-slip measurements, hip at rest); the state starts
    with a 0.8 m/s slip velocity and a tight covariance, so every update is far outside the
    gate. With recovery off the filter coasts until its growing covariance lets an update
    through (~80 ms, x_s off by > 3 cm); with 20 ms it is pulled back after 20 ms.
    """
    from slip_detection.core.slip_ekf import SlipEKF

    cfg = DetectorConfig.from_values({"ekf.gate_recovery_time": recovery})
    ekf = SlipEKF(cfg.geometry, cfg.ekf)
    ekf.start(-0.2, -0.4, 0.0)
    ekf.kf.x[1] = 0.8
    ekf.kf.P[1, 1] = 1e-6
    accepted = [ekf.step(1e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) for _ in range(200)]
    first = accepted.index(True)
    assert all(accepted[first:])
    assert abs(ekf.x[1]) < 1e-3
    if recovery == 0.0:
        assert ekf.recoveries == 0 and first > 50
        assert ekf.x[0] > 0.03
    else:
        assert ekf.recoveries == 1 and first == 20  # the 21st update: 20 ms of rejections
        assert ekf.x[0] < 0.015
