"""Fast CDR writing of slip_msgs/SlipState (published once per IMU sample, 1 kHz per leg).

Building a SlipState object and converting it in rclpy's publish costs ~100 us a sample on
the 2-core target; frame_id and side are fixed per node, so the layout is computed once and
each sample only packs its numbers. XCDR1 little-endian as rmw_fastrtps writes it; the unit
test checks the bytes against rclpy's own serialization.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

_ENCAPSULATION_LE = b"\x00\x01\x00\x00"


def _align(offset: int, n: int) -> int:
    return (offset + n - 1) & ~(n - 1)


def _time(ns: int) -> tuple[int, int]:
    sec, nsec = divmod(ns, 1_000_000_000)
    return sec, nsec


class SlipStateWriter:
    """Serializer of one node's SlipState messages (fixed frame_id and side)."""

    def __init__(self, frame_id: str, side: str) -> None:
        """Lay out the message for this frame_id and side."""
        head = bytearray(8)
        fid = frame_id.encode() + b"\x00"
        head += struct.pack("<I", len(fid)) + fid
        head += b"\x00" * ((-len(head)) % 4)
        sd = side.encode() + b"\x00"
        head += struct.pack("<I", len(sd)) + sd
        self._head = bytes(head)
        o = len(head)
        self._o_flags = o  # in_stance, ekf_active
        o = _align(o + 2, 8)
        self._o_ind = o  # slip_indicator, slip_threshold
        o += 16
        self._o_det = o  # slip_detected
        o = _align(o + 1, 4)
        self._o_stamps = o  # detection_stamp, heel_strike_stamp
        o = _align(o + 16, 8)
        self._o_tail = o  # 5 doubles, covariance[16], 3 doubles
        o += 8 * 24
        self.size = o
        self._tail = struct.Struct("<24d")
        self._stamps = struct.Struct("<iIiI")

    def write(
        self, stamp_ns: int, in_stance: bool, ekf_active: bool, slip_indicator: float,
        slip_threshold: float, slip_detected: bool, detection_ns: int, heel_strike_ns: int,
        time_since_heel_strike: float, x_s: float, xdot_s: float, q1: float, q2: float,
        covariance: Sequence[float], v_hip: float, theta_hh_ddot: float,
        heel_acceleration: float,
    ) -> bytes:
        """Serialize one SlipState (stamps in ns, 0 = zero Time)."""
        buf = bytearray(self.size)
        buf[: len(self._head)] = self._head
        struct.pack_into("<iI", buf, 0, *_time(stamp_ns))
        buf[self._o_flags] = 1 if in_stance else 0
        buf[self._o_flags + 1] = 1 if ekf_active else 0
        struct.pack_into("<2d", buf, self._o_ind, slip_indicator, slip_threshold)
        buf[self._o_det] = 1 if slip_detected else 0
        self._stamps.pack_into(buf, self._o_stamps, *_time(detection_ns), *_time(heel_strike_ns))
        cov = list(covariance) if len(covariance) == 16 else [math.nan] * 16
        self._tail.pack_into(buf, self._o_tail, time_since_heel_strike, x_s, xdot_s, q1, q2,
                             *cov, v_hip, theta_hh_ddot, heel_acceleration)
        return _ENCAPSULATION_LE + bytes(buf)
