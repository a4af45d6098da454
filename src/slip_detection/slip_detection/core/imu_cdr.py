"""Fast CDR reading of sensor_msgs/Imu and writing of slip_msgs/LegImu for the 1 kHz ingest.

Building and parsing rclpy message objects costs ~25-50 us each (measured on the 2-core
target), which at 10 IMUs x 1 kHz is most of a core; reading the six numbers we need out of
the serialized sample and writing the LegImu frame directly takes a few microseconds.
Layouts follow XCDR1 little-endian as rmw_fastrtps writes for ROS 2 (4-byte encapsulation
header, every primitive aligned to its size relative to the end of that header). The unit
tests check both directions against rclpy's own (de)serialization.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

_ENCAPSULATION_LE = b"\x00\x01\x00\x00"
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_VEC6 = struct.Struct("<3d72x3d")  # angular_velocity, its covariance (skipped), linear_acc


class CdrError(ValueError):
    """A serialized message is too short or not little-endian CDR."""


def _align(offset: int, n: int) -> int:
    return (offset + n - 1) & ~(n - 1)


def read_imu(data: bytes) -> tuple[int, tuple[float, float, float, float, float, float]]:
    """Stamp [ns] and (wx, wy, wz, ax, ay, az) of a serialized sensor_msgs/Imu.

    Raises:
        CdrError: the buffer is not a complete little-endian sensor_msgs/Imu.
    """
    if len(data) < 16 or data[:2] != b"\x00\x01":
        raise CdrError("not a little-endian CDR buffer")
    body = memoryview(data)[4:]
    sec, nsec = _STAMP.unpack_from(body, 0)
    (slen,) = _U32.unpack_from(body, 8)
    # orientation (4 doubles) + its covariance (9) precede angular_velocity
    o = _align(12 + slen, 8) + 13 * 8
    if len(body) < o + _VEC6.size + 72:  # + linear_acceleration_covariance
        raise CdrError(f"sensor_msgs/Imu buffer of {len(data)} bytes is truncated")
    wx, wy, wz, ax, ay, az = _VEC6.unpack_from(body, o)
    return sec * 1_000_000_000 + nsec, (wx, wy, wz, ax, ay, az)


class _Writer:
    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray()

    def pad(self, n: int) -> None:
        self.buf.extend(b"\x00" * ((-len(self.buf)) % n))

    def stamp(self, ns: int) -> None:
        self.pad(4)
        sec, nsec = divmod(ns, 1_000_000_000)
        if not -(2**31) <= sec < 2**31:
            raise CdrError(f"stamp {ns} ns does not fit builtin_interfaces/Time")
        self.buf.extend(_STAMP.pack(sec, nsec))

    def string(self, s: str) -> None:
        raw = s.encode() + b"\x00"
        self.pad(4)
        self.buf.extend(_U32.pack(len(raw)))
        self.buf.extend(raw)

    def doubles(self, values: Sequence[float]) -> None:
        self.pad(8)
        self.buf.extend(struct.pack(f"<{len(values)}d", *values))

    def u32(self, v: int) -> None:
        self.pad(4)
        self.buf.extend(_U32.pack(v))


def write_leg_imu(
    stamp_ns: int,
    frame_id: str,
    side: str,
    samples: Sequence[tuple[int, Sequence[float]]],
    max_skew: float,
    sequence: int,
) -> bytes:
    """Serialize a slip_msgs/LegImu.

    Args:
        stamp_ns: header stamp.
        frame_id: header frame id.
        side: 'left' or 'right'.
        samples: five (stamp_ns, (wx, wy, wz, ax, ay, az)) in LegImu field order.
        max_skew: [s].
        sequence: frame counter (uint32).
    """
    if len(samples) != 5:
        raise CdrError(f"LegImu needs five samples, got {len(samples)}")
    w = _Writer()
    w.stamp(stamp_ns)
    w.string(frame_id)
    w.string(side)
    for t, v in samples:
        w.stamp(t)
        w.doubles(v)
    w.doubles((max_skew,))
    w.u32(sequence & 0xFFFFFFFF)
    return _ENCAPSULATION_LE + bytes(w.buf)
