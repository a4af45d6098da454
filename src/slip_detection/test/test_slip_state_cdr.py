"""SlipState CDR writer vs rclpy deserialization (padding bytes of rclpy are not zeroed)."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from slip_detection.core.slip_state_cdr import SlipStateWriter

from slip_msgs.msg import SlipState

num = st.floats(allow_nan=True, allow_infinity=False, width=64)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from([("left_leg", "left"), ("right_leg", "right"), ("x", "yz")]),
       st.integers(0, 2_000_000_000 * 10**9), st.booleans(), st.booleans(), st.booleans(), num, num,
       st.lists(num, min_size=16, max_size=16))
def test_writer_round_trips_through_rclpy(names, stamp, a, b, c, si, xs, cov):
    frame_id, side = names
    w = SlipStateWriter(frame_id, side)
    data = w.write(stamp, a, b, si, 1.57, c, stamp + 5, 0, 0.1, xs, 0.2, 0.3, -0.4, cov, 1.2,
                   -3.0, 2.0)
    m = deserialize_message(data, SlipState)
    assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == stamp
    assert m.header.frame_id == frame_id and m.side == side
    assert (m.in_stance, m.ekf_active, m.slip_detected) == (a, b, c)
    same = [(m.slip_indicator, si), (m.x_s, xs), *zip(m.covariance, cov, strict=True)]
    for got, want in same:
        assert got == want or (math.isnan(got) and math.isnan(want))
    assert m.detection_stamp.sec * 10**9 + m.detection_stamp.nanosec == stamp + 5
    assert (m.heel_strike_stamp.sec, m.heel_strike_stamp.nanosec) == (0, 0)
    assert (m.time_since_heel_strike, m.xdot_s, m.q1, m.q2) == (0.1, 0.2, 0.3, -0.4)
    assert (m.v_hip, m.theta_hh_ddot, m.heel_acceleration, m.slip_threshold) == (
        1.2, -3.0, 2.0, 1.57)
    assert len(data) == len(serialize_message(m))
