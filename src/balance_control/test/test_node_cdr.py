"""balance_controller's raw readers against rclpy's serialization of SlipState/ContactPatch."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from balance_control.balance_controller import read_contact_patch, read_slip_state
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message

from slip_msgs.msg import ContactPatch, SlipState

floats = st.floats(allow_nan=False, width=64)
stamps = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))
names = st.text(alphabet="abcdefgh_/", max_size=11)


def _s(t: tuple[int, int]) -> float:
    return t[0] + 1e-9 * t[1]


@settings(max_examples=300, deadline=None)
@given(stamps, stamps, stamps, names, names, st.booleans(), st.booleans(), st.booleans(),
       st.lists(floats, min_size=12, max_size=12))
def test_read_slip_state(stamp, det, hs, frame_id, side, in_stance, ekf, detected, v) -> None:
    m = SlipState()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id, m.side = frame_id, side
    m.in_stance, m.ekf_active, m.slip_detected = in_stance, ekf, detected
    m.slip_indicator, m.slip_threshold = v[0], v[1]
    m.detection_stamp.sec, m.detection_stamp.nanosec = det
    m.heel_strike_stamp.sec, m.heel_strike_stamp.nanosec = hs
    m.time_since_heel_strike, m.x_s, m.xdot_s, m.q1, m.q2 = v[2:7]
    m.covariance = [float(k) for k in range(16)]
    m.v_hip, m.theta_hh_ddot, m.heel_acceleration = v[7:10]
    got = read_slip_state(serialize_message(m))
    assert got == (_s(stamp), in_stance, detected, _s(det), _s(hs), v[3], v[4], v[5], v[6],
                   v[7], ekf)


@settings(max_examples=200, deadline=None)
@given(stamps, names, names, st.booleans(), st.integers(0, 12), st.integers(0, 9),
       st.lists(floats, min_size=8, max_size=8))
def test_read_contact_patch(stamp, frame_id, side, in_contact, rows, cols, v) -> None:
    m = ContactPatch()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.header.frame_id, m.side = frame_id, side
    m.model, m.in_contact, m.rows, m.cols = 1, in_contact, rows, cols
    m.cell_size, m.origin_x, m.origin_y = 0.0075, v[6], v[7]
    n = rows * cols
    rng = np.random.default_rng(n)
    for name in ("normal_pressure", "friction_x", "friction_y", "deformation_x",
                 "deformation_y"):
        setattr(m, name, rng.normal(size=n).astype(np.float32))
    m.cell_state = bytes(rng.integers(0, 3, size=n).astype(np.uint8))
    m.cop.x, m.cop.y = v[0], v[1]
    m.total_force.x, m.total_force.y, m.total_force.z = v[2], v[3], v[4]
    m.normal_force = v[5]
    m.tangential_force, m.rcof, m.slip_ratio = 1.0, math.nan, 0.5
    assert read_contact_patch(serialize_message(m)) == (_s(stamp), in_contact, v[0], v[5])


def test_short_buffers_raise() -> None:
    for data in (serialize_message(SlipState()), serialize_message(ContactPatch())):
        for reader in (read_slip_state, read_contact_patch):
            with pytest.raises((struct.error, IndexError)):
                reader(data[: len(data) // 3])
