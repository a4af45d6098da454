import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu
from slip_detection.core.imu_cdr import CdrError, read_imu, write_leg_imu

from slip_msgs.msg import LegImu

fl = st.floats(allow_nan=False, width=64)
names = st.text(st.characters(min_codepoint=32, max_codepoint=0x7FF), max_size=20)


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999), names,
       st.tuples(*[fl] * 6), st.lists(fl, min_size=9, max_size=9))
def test_read_imu_matches_rclpy(sec, nsec, frame_id, v, cov):
    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
    m.header.frame_id = frame_id
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = v[:3]
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = v[3:]
    m.angular_velocity_covariance = cov
    m.orientation.w = 0.5
    stamp, values = read_imu(serialize_message(m))
    assert stamp == sec * 1_000_000_000 + nsec
    assert values == v


def test_truncated_or_foreign_buffers_are_refused():
    raw = serialize_message(Imu())
    for cut in (0, 3, 15, 100, len(raw) - 1):
        with pytest.raises(CdrError):
            read_imu(raw[:cut])
    with pytest.raises(CdrError):
        read_imu(b"\x00\x00" + raw[2:])  # big-endian encapsulation


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**31 * 10**9 - 1), names, st.sampled_from(["left", "right"]),
       st.lists(st.tuples(st.integers(0, 2**31 * 10**9 - 1), st.tuples(*[fl] * 6)), min_size=5,
                max_size=5),
       st.floats(0, 1), st.integers(0, 2**32 - 1))
def test_write_leg_imu_matches_rclpy(stamp, frame_id, side, samples, skew, seq):
    raw = write_leg_imu(stamp, frame_id, side, samples, skew, seq)
    m = deserialize_message(raw, LegImu)
    assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == stamp
    assert m.header.frame_id == frame_id and m.side == side
    assert m.max_skew == skew and m.sequence == seq
    fields = [m.thigh_proximal, m.thigh_distal, m.shank_proximal, m.shank_distal, m.heel]
    for f, (t, v) in zip(fields, samples, strict=True):
        assert f.stamp.sec * 1_000_000_000 + f.stamp.nanosec == t
        got = (f.angular_velocity.x, f.angular_velocity.y, f.angular_velocity.z,
               f.linear_acceleration.x, f.linear_acceleration.y, f.linear_acceleration.z)
        assert got == v


def test_stamp_out_of_range_is_refused():
    with pytest.raises(CdrError):
        write_leg_imu(2**31 * 10**9, "", "left", [(0, (0.0,) * 6)] * 5, 0.0, 0)
