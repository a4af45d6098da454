"""Small causal per-sample filters: a 2nd-order Butterworth low-pass and a tilt estimator."""

from __future__ import annotations

import math
from collections import deque


class LowPass2:
    """Causal 2nd-order Butterworth low-pass (transposed direct form II), one sample a call.

    A cutoff of 0 passes the signal through unchanged. The first sample initialises the
    state at steady state, so a constant input gives a constant output.
    """

    def __init__(self, cutoff_hz: float, sample_rate_hz: float) -> None:
        """Design the filter for ``cutoff_hz`` at ``sample_rate_hz``."""
        self.enabled = cutoff_hz > 0.0
        self._b = (1.0, 0.0, 0.0)
        self._a = (0.0, 0.0)
        if self.enabled:
            # bilinear transform with pre-warping (what scipy.signal.butter(2, ...) returns;
            # computed here so the node does not import scipy.signal at start-up)
            k = math.tan(math.pi * cutoff_hz / sample_rate_hz)
            norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
            b0 = k * k * norm
            self._b = (b0, 2.0 * b0, b0)
            self._a = (2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm)
        self._z1 = 0.0
        self._z2 = 0.0
        self._primed = False

    def reset(self) -> None:
        """Forget the state (the next sample re-initialises it)."""
        self._primed = False

    def __call__(self, x: float) -> float:
        """Filter one sample."""
        if not self.enabled:
            return x
        b0, b1, b2 = self._b
        a1, a2 = self._a
        if not self._primed:
            # steady state for a constant input x: y = x
            self._z1 = x - b0 * x
            self._z2 = b2 * x - a2 * x
            self._primed = True
        y = b0 * x + self._z1
        self._z1 = b1 * x - a1 * y + self._z2
        self._z2 = b2 * x - a2 * y
        return y


class RunningMedian:
    """Causal running median over the last ``n`` samples (n = 1 passes through).

    Removes the one- or two-sample impact spikes of a heel strike before the low-pass, so
    they do not ring through it; a sustained acceleration (a slip) passes after n/2 samples.
    """

    def __init__(self, n: int) -> None:
        """Create an empty window of ``n`` samples."""
        self.n = max(1, int(n))
        self._buf: deque[float] = deque(maxlen=self.n)

    def reset(self) -> None:
        """Empty the window."""
        self._buf.clear()

    def __call__(self, x: float) -> float:
        """Add one sample and return the median of the window."""
        if self.n == 1:
            return x
        buf = self._buf
        buf.append(x)
        ordered = sorted(buf)
        k = len(ordered)
        if k % 2:
            return ordered[k // 2]
        return 0.5 * (ordered[k // 2 - 1] + ordered[k // 2])


class TiltFilter:
    """Absolute angle of one segment (clockwise positive, [rad]) from its gyro and accelerometer.

    The gyro is integrated (``angle_gyro``); each specific force is rotated into the world
    with that angle and low-passed (time constant ``tau``). Over whole strides the mean
    acceleration of any body point vanishes, so the low-passed world specific force is
    gravity: its deviation ``delta`` from the vertical is the gyro angle's error, and the
    estimate is ``angle_gyro - delta``. The low-pass is a running mean until ``tau`` worth of
    samples has been seen, so the start-up takes strides, not time constants. Unlike an
    angle-domain complementary filter this has no bias from the walking accelerations (they
    average out as vectors).
    """

    def __init__(self, tau: float, heel: bool = False) -> None:
        """Create an uninitialised filter; ``heel`` selects the heel frame (x ant., y inf.)."""
        self.tau = tau
        self.heel = heel
        self.angle = math.nan
        self._gyro = 0.0
        self._fx = 0.0
        self._fy = 0.0
        self._n = 0

    def reset(self) -> None:
        """Forget the angle."""
        self.angle = math.nan

    def _world(self, angle: float, f_x: float, f_y: float) -> tuple[float, float]:
        s, c = math.sin(angle), math.cos(angle)
        if self.heel:  # e_x = (c, -s) anterior, e_y = (-s, -c) inferior
            return f_x * c - f_y * s, -f_x * s - f_y * c
        # e_x = (s, c) proximal, e_y = (c, -s) anterior
        return f_x * s + f_y * c, f_x * c - f_y * s

    def update(self, dt: float, rate: float, f_x: float, f_y: float) -> float:
        """Advance by dt with the gyro rate and the specific force; return the angle."""
        if math.isnan(self.angle):
            tilt = heel_tilt(f_x, f_y) if self.heel else segment_tilt(f_x, f_y)
            self._gyro = tilt
            self._fx, self._fy = self._world(tilt, f_x, f_y)
            self.angle = tilt
            self._n = 1
            return tilt
        self._gyro += rate * dt
        wx, wy = self._world(self._gyro, f_x, f_y)
        self._n += 1
        k = min(1.0, max(dt / self.tau, 1.0 / self._n))  # running mean until tau is reached
        self._fx += k * (wx - self._fx)
        self._fy += k * (wy - self._fy)
        # wrapped to (-pi, pi]: the gyro integral drifts with the gyro bias, and once the
        # low-passed world force has turned past +-pi with it the difference is off by 2 pi
        # (a shank at -377 deg was published on a long gait_sim trial)
        angle = self._gyro - math.atan2(self._fx, self._fy)
        self.angle = math.atan2(math.sin(angle), math.cos(angle))
        return self.angle


def segment_tilt(f_x: float, f_y: float) -> float:
    """Thigh/shank angle from a quasi-static specific force (x proximal, y anterior) [rad]."""
    return math.atan2(-f_y, f_x)


def heel_tilt(f_x: float, f_y: float) -> float:
    """Heel (foot) angle from a quasi-static specific force (x anterior, y inferior) [rad]."""
    return math.atan2(-f_x, -f_y)
