"""Per-sample filters: low-pass, running median, tilt filter."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.signal import butter, lfilter
from slip_detection.core.filters import LowPass2, RunningMedian, TiltFilter
from slip_detection.core.slip_model import GRAVITY


def test_lowpass_matches_scipy_after_a_steady_start():
    rng = np.random.default_rng(0)
    x = 3.0 + rng.normal(0, 1, 500)
    lp = LowPass2(20.0, 1000.0)
    got = np.array([lp(v) for v in x])
    b, a = butter(2, 20.0 / 500.0)
    zi = np.array([x[0] - b[0] * x[0], b[2] * x[0] - a[2] * x[0]])
    ref, _ = lfilter(b, a, x, zi=zi)
    np.testing.assert_allclose(got, ref, atol=1e-12)
    assert LowPass2(0.0, 1000.0)(5.0) == 5.0


@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=30), st.integers(1, 9))
def test_running_median_is_the_median_of_the_window(xs, n):
    med = RunningMedian(n)
    for i, x in enumerate(xs):
        got = med(x)
        window = xs[max(0, i - n + 1):i + 1]
        assert got == pytest.approx(float(np.median(window)))


def test_running_median_removes_a_spike():
    med = RunningMedian(5)
    out = [med(v) for v in [0.0, 0.0, 0.0, 200.0, 0.0, 0.0, 0.0]]
    assert max(out) == 0.0


@pytest.mark.parametrize("heel", [False, True])
@pytest.mark.parametrize("angle_deg", [-30.0, 5.0, 40.0])
def test_tilt_filter_finds_a_static_angle_despite_gyro_bias_and_swinging(heel, angle_deg):
    """A segment swinging about a mean angle: the filter tracks the true angle."""
    tf = TiltFilter(3.0, heel=heel)
    dt = 1e-3
    err = []
    for k in range(8000):
        t = k * dt
        ang = math.radians(angle_deg) + 0.3 * math.sin(2 * math.pi * t)
        rate = 0.3 * 2 * math.pi * math.cos(2 * math.pi * t)
        if heel:  # specific force of gravity in the heel frame (x anterior, y inferior)
            fx, fy = -GRAVITY * math.sin(ang), -GRAVITY * math.cos(ang)
        else:  # thigh/shank frame (x proximal, y anterior)
            fx, fy = GRAVITY * math.cos(ang), -GRAVITY * math.sin(ang)
        est = tf.update(0.0 if k == 0 else dt, rate + 0.01, fx, fy)
        err.append(est - ang)
    assert abs(err[0]) < 1e-9
    assert max(abs(e) for e in err[-2000:]) < math.radians(2.0)


def test_tilt_filter_angle_stays_wrapped_with_a_drifting_gyro():
    """A gyro bias of 0.05 rad/s over 150 s turns the gyro integral by more than a turn; the
    estimate stays the true (constant) tilt in (-pi, pi] (the low-pass lags the bias by
    bias * tau = 0.01 rad), not that plus 2 pi k."""
    import math

    from slip_detection.core.filters import TiltFilter

    tilt = math.radians(-17.0)
    f_x, f_y = 9.80665 * math.cos(tilt), -9.80665 * math.sin(tilt)  # static shank at tilt
    flt = TiltFilter(tau=0.2)
    angles = [flt.update(1e-2, 0.05, f_x, f_y) for _ in range(15000)]
    assert all(-math.pi < a <= math.pi for a in angles)
    assert abs(angles[-1] - tilt) < math.radians(1.0)
