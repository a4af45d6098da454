"""EKF slip estimation of seed ch. 5.3.3 on filterpy's ExtendedKalmanFilter.

State x = [x_s, xdot_s, q1, q2] (5.5), input w = gyros and the IMU-pair angular
accelerations (5.6), (5.7), outputs y = [a_hx, 0, 0] against h = [f_s, h_s, g_s]
(5.8)-(5.11). The prediction is the nonlinear discrete transition of
:func:`slip_model.transition` (our own predict; filterpy's is linear); the update is
filterpy's EKF update equations (Joseph form) with the analytic Jacobian, after a Mahalanobis
gate on the innovation; the innovation covariance S the gate needs is reused for the gain
(test_slip_ekf checks the result against ``ExtendedKalmanFilter.update``).
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from slip_detection.core import ekf_kernels
from slip_detection.core.config import EkfConfig, LegGeometry
from slip_detection.core.slip_model import FloatArray, outputs, transition


class SlipEKF:
    """One stance's slip EKF: started at heel strike, stepped once per IMU sample."""

    def __init__(self, geo: LegGeometry, cfg: EkfConfig) -> None:
        """Create an inactive filter with the covariances of ``cfg``."""
        self.geo = geo
        self.cfg = cfg
        self.kf = ExtendedKalmanFilter(dim_x=4, dim_z=3)
        self.kf.R = np.diag([cfg.r_accel**2, cfg.r_velocity**2, cfg.r_position**2])
        self._q_rates = np.array([cfg.q_x**2, cfg.q_xdot**2, cfg.q_angle**2, cfg.q_angle**2])
        self._r_diag = np.array([cfg.r_accel**2, cfg.r_velocity**2, cfg.r_position**2])
        self._q_dt = math.nan
        self._q_step = np.zeros((4, 4))
        self._eye_f = np.eye(4)  # F of an update-only step (dt = 0: the kernel ignores it)
        self._z = np.zeros(3)
        self._pht = np.zeros((4, 3))  # kernel work arrays (ekf_kernels)
        self._s_inv = np.zeros((3, 3))
        self._innovation = np.zeros(3)
        ekf_kernels.warm_up()
        self.active = False
        self.q1_0 = 0.0
        self.q2_0 = 0.0
        self.v_hip = 0.0
        self.elapsed = 0.0
        self.rejected = 0  # gated updates in this run
        self.recoveries = 0  # updates forced through the gate after gate_recovery_time
        self._reject_since = math.nan  # elapsed time of the first of consecutive rejects
        self.last_nis = math.nan  # normalised innovation squared of the last update

    @property
    def x(self) -> FloatArray:
        """State [x_s, xdot_s, q1, q2]."""
        return self.kf.x  # type: ignore[no-any-return]

    @property
    def P(self) -> FloatArray:  # noqa: N802 (Kalman notation)
        """State covariance (4x4)."""
        return self.kf.P  # type: ignore[no-any-return]

    def start(self, q1_0: float, q2_0: float, v_hip: float) -> None:
        """Start at heel strike: x_s = 0, xdot_s = 0 (uncertain), q from the IMU tilts."""
        cfg = self.cfg
        self.kf.x = np.array([0.0, 0.0, q1_0, q2_0])
        self.kf.P = np.diag([1e-8, cfg.p0_xdot**2, cfg.p0_angle**2, cfg.p0_angle**2])
        self.q1_0 = q1_0
        self.q2_0 = q2_0
        self.v_hip = v_hip
        self.elapsed = 0.0
        self.rejected = 0
        self.recoveries = 0
        self._reject_since = math.nan
        self.last_nis = math.nan
        self.active = True

    def stop(self) -> None:
        """End this run (hold time over, heel off, reset)."""
        self.active = False

    def step(
        self, dt: float, w_s: float, w_t: float, alpha_s: float, alpha_t: float, a_hx: float,
        foot_rate: float, foot_delta: float, v_hip: float | None = None,
        hip_travel: float | None = None,
    ) -> bool:
        """Predict over dt, then update with (5.8)-(5.10); return False if the gate rejected.

        The Mahalanobis gate rejects an update whose normalised innovation squared exceeds
        ``gate_chi2``. A filter whose state has left the measurements (a prediction thrown off
        by an impact spike at a low IMU rate) would otherwise reject every later update and
        coast on its prediction for the rest of the stance (seen at 100 Hz: x_s growing at
        0.8 m/s through a normal stance); so once updates have been rejected without a break
        for ``gate_recovery_time``, the next one is applied regardless (counted in
        :attr:`recoveries`; 0 disables this).

        ``dt = 0`` (the heel-strike sample itself) only updates. ``v_hip`` and ``hip_travel``
        (its integral since the start) override the constant v_x^Hip given to :meth:`start`
        (a hip-velocity profile over the stance).
        """
        kf = self.kf
        F = self._eye_f
        if dt > 0.0:
            x_new, F = transition(self.geo, kf.x, w_s, w_t, alpha_s, alpha_t, dt)
            kf.x = x_new
            if dt != self._q_dt:  # the process noise of the usual (constant) step, cached
                self._q_dt = dt
                self._q_step = np.diag(self._q_rates * dt)
            self.elapsed += dt
        h, H = outputs(
            self.geo, kf.x, w_s, w_t, alpha_s, alpha_t, self.q1_0, self.q2_0, foot_rate,
            foot_delta, self.v_hip if v_hip is None else v_hip, self.elapsed, hip_travel,
        )
        z = self._z
        z[0] = a_hx
        # P <- F P F^T + Q, S = H P H^T + R, S^-1, nu = z - h and the NIS, compiled
        # (ekf_kernels; the numpy reference there)
        nis, invertible = ekf_kernels.predict_gate(
            kf.P, F, self._q_step, H, h, z, self._r_diag, dt > 0.0, self._pht, self._s_inv,
            self._innovation)
        self.last_nis = nis
        if not nis <= self.cfg.gate_chi2:
            if math.isnan(self._reject_since):
                self._reject_since = self.elapsed
            recovery = self.cfg.gate_recovery_time
            if (not invertible or recovery <= 0.0
                    or self.elapsed - self._reject_since < recovery - 1e-9):
                self.rejected += 1
                return False
            self.recoveries += 1
        self._reject_since = math.nan
        # the update of filterpy's ExtendedKalmanFilter.update (Joseph form), reusing the S^-1
        # the gate needed instead of recomputing it (cost per sample); x and P in place
        ekf_kernels.apply_update(kf.x, kf.P, self._pht, self._s_inv, H, self._innovation,
                                 self._r_diag)
        return True
