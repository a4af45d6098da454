"""shoe_cdr against rclpy's own (de)serialization of WrenchStamped, PressureArray, SmartShoe."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from slip_bringup.core.shoe_cdr import (
    ShoeCdrError,
    SmartShoeWriter,
    read_pressure_array,
    read_smart_shoe,
    read_wrench_stamped,
)

from slip_msgs.msg import PressureArray, SmartShoe

floats = st.floats(allow_nan=False, width=64)
f32 = st.floats(allow_nan=False, allow_infinity=False, width=32)
names = st.text(alphabet="abcdefghij_/", max_size=13)
stamps = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))


@settings(max_examples=200, deadline=None)
@given(stamps, names, st.lists(floats, min_size=6, max_size=6))
def test_read_wrench_stamped(stamp, frame_id, v) -> None:
    m = WrenchStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id = frame_id
    m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = v[:3]
    m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z = v[3:]
    ns, values = read_wrench_stamped(serialize_message(m))
    assert ns == stamp[0] * 10**9 + stamp[1]
    assert values == tuple(v)


def _pressure(stamp, frame_id, cells) -> PressureArray:
    m = PressureArray()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id = frame_id
    m.pressure = [c[0] for c in cells]
    m.cell_x = [c[1] for c in cells]
    m.cell_y = [c[2] for c in cells]
    m.cell_area = [c[3] for c in cells]
    return m


cells = st.lists(st.tuples(f32, f32, f32, f32), max_size=40)


@settings(max_examples=200, deadline=None)
@given(stamps, names, cells)
def test_read_pressure_array(stamp, frame_id, cs) -> None:
    m = _pressure(stamp, frame_id, cs)
    ns, (p, x, y, a), _ = read_pressure_array(serialize_message(m))
    assert ns == stamp[0] * 10**9 + stamp[1]
    for got, want in ((p, m.pressure), (x, m.cell_x), (y, m.cell_y), (a, m.cell_area)):
        assert got.dtype == np.float32 and np.array_equal(got, np.asarray(want, np.float32))


@settings(max_examples=200, deadline=None)
@given(stamps, names, cells, st.lists(floats, min_size=12, max_size=12), floats,
       st.integers(0, 2**32 - 1), st.sampled_from(["left", "right", ""]))
def test_smart_shoe_writer_matches_rclpy(stamp, frame_id, cs, w, skew, seq, side) -> None:
    _, _, arrays = read_pressure_array(serialize_message(_pressure((1, 2), "x", cs)))
    data = SmartShoeWriter(frame_id, side).write(stamp[0] * 10**9 + stamp[1], w[:6], w[6:],
                                                 arrays, skew, seq)
    ref = SmartShoe()
    ref.header.stamp.sec, ref.header.stamp.nanosec = stamp
    ref.header.frame_id = frame_id
    ref.side = side
    h, f = ref.heel_wrench, ref.forefoot_wrench
    h.force.x, h.force.y, h.force.z, h.torque.x, h.torque.y, h.torque.z = w[:6]
    f.force.x, f.force.y, f.force.z, f.torque.x, f.torque.y, f.torque.z = w[6:]
    ref.pressure = [c[0] for c in cs]
    ref.cell_x = [c[1] for c in cs]
    ref.cell_y = [c[2] for c in cs]
    ref.cell_area = [c[3] for c in cs]
    ref.max_skew = skew
    ref.sequence = seq
    # same length and fields (rclpy leaves its padding bytes uninitialised: no byte compare)
    assert len(data) == len(serialize_message(ref))
    assert deserialize_message(data, SmartShoe) == ref
    # and the reader gives back what rclpy serialized
    sec, nsec, heel, fore, (p, x, y, a), skew_back = read_smart_shoe(serialize_message(ref))
    assert (sec, nsec) == stamp and heel == tuple(w[:6]) and fore == tuple(w[6:])
    assert skew_back == skew
    for got, want in ((p, ref.pressure), (x, ref.cell_x), (y, ref.cell_y), (a, ref.cell_area)):
        assert np.array_equal(got, np.asarray(want, np.float32))


def test_malformed_buffers_raise() -> None:
    good = serialize_message(_pressure((1, 2), "left_shoe", [(1.0, 2.0, 3.0, 4.0)] * 32))
    with pytest.raises(ShoeCdrError):
        read_pressure_array(good[:-8])
    with pytest.raises(ShoeCdrError):
        read_pressure_array(b"\x01\x00" + good[2:])  # big-endian: not what we read
    with pytest.raises(ShoeCdrError):
        read_smart_shoe(serialize_message(SmartShoe())[:-6])
    w = serialize_message(WrenchStamped())
    with pytest.raises(ShoeCdrError):
        read_wrench_stamped(w[:-1])
    with pytest.raises(ShoeCdrError):
        SmartShoeWriter("a", "left").write(2**31 * 10**9, (0.0,) * 6, (0.0,) * 6, b"", 0.0, 0)
