"""Minimal CDR (XCDR1, little endian) encoder for the message types gait_sim writes.

Why not ``rclpy.serialization.serialize_message``: it leaves the alignment padding bytes
uninitialised (same trial, different bytes) and building message objects costs ~30 µs each,
which dominates a 1 kHz bag. The layouts below follow the .msg definitions field by field;
``test_bag_output.py`` checks every type against rclpy's deserializer.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

_ENCAPSULATION = b"\x00\x01\x00\x00"   # CDR_LE


class CdrWriter:
    """Append-only CDR buffer; alignment is relative to the byte after the encapsulation."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(_ENCAPSULATION)

    def _align(self, n: int) -> None:
        pad = (-(len(self.buf) - 4)) % n
        if pad:
            self.buf += b"\x00" * pad

    def u8(self, v: int) -> None:
        """uint8 / byte."""
        self.buf.append(v & 0xFF)

    def boolean(self, v: bool) -> None:
        """Bool (one byte)."""
        self.buf.append(1 if v else 0)

    def i32(self, v: int) -> None:
        """int32."""
        self._align(4)
        self.buf += struct.pack("<i", v)

    def u32(self, v: int) -> None:
        """uint32."""
        self._align(4)
        self.buf += struct.pack("<I", v)

    def f64(self, *vals: float) -> None:
        """One or more float64."""
        self._align(8)
        self.buf += struct.pack(f"<{len(vals)}d", *vals)

    def string(self, s: str) -> None:
        """string: uint32 length including the terminating NUL, bytes, NUL."""
        data = s.encode()
        self.u32(len(data) + 1)
        self.buf += data + b"\x00"

    def f32_seq(self, vals: Sequence[float]) -> None:
        """float32[] (unbounded sequence)."""
        self.u32(len(vals))
        if vals:
            self.buf += struct.pack(f"<{len(vals)}f", *vals)

    def f64_seq(self, vals: Sequence[float]) -> None:
        """float64[] (unbounded sequence)."""
        self.u32(len(vals))
        if vals:
            self._align(8)
            self.buf += struct.pack(f"<{len(vals)}d", *vals)

    def string_seq(self, vals: Sequence[str]) -> None:
        """string[] (unbounded sequence)."""
        self.u32(len(vals))
        for v in vals:
            self.string(v)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        """std_msgs/Header."""
        self.time(stamp_ns)
        self.string(frame_id)

    def time(self, ns: int) -> None:
        """builtin_interfaces/Time."""
        self.i32(ns // 1_000_000_000)
        self.u32(ns % 1_000_000_000)

    def bytes(self) -> bytes:
        """The encoded message."""
        return bytes(self.buf)


def header_prefix(stamp_ns: int, frame_id: str, align: int = 8) -> bytes:
    """Encapsulation + std_msgs/Header, padded so that the next field is ``align``-aligned."""
    data = frame_id.encode()
    out = (_ENCAPSULATION + struct.pack("<iI", stamp_ns // 1_000_000_000,
                                        stamp_ns % 1_000_000_000)
           + struct.pack("<I", len(data) + 1) + data + b"\x00")
    pad = (-(len(out) - 4)) % align
    return out + b"\x00" * pad


_IMU_BODY = struct.Struct("<4d9d3d9d3d9d")
_WRENCH_BODY = struct.Struct("<6d")
_IMU_ORIENTATION = (0.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def imu(stamp_ns: int, frame_id: str, gyro: Sequence[float], accel: Sequence[float],
        gyro_cov: Sequence[float], accel_cov: Sequence[float]) -> bytes:
    """sensor_msgs/Imu without orientation (orientation_covariance[0] = -1)."""
    return header_prefix(stamp_ns, frame_id) + _IMU_BODY.pack(
        *_IMU_ORIENTATION, *gyro, *gyro_cov, *accel, *accel_cov)


def wrench_stamped(stamp_ns: int, frame_id: str, wrench: Sequence[float]) -> bytes:
    """geometry_msgs/WrenchStamped from [Fx, Fy, Fz, Mx, My, Mz]."""
    return header_prefix(stamp_ns, frame_id) + _WRENCH_BODY.pack(*wrench)


def pressure_array(stamp_ns: int, frame_id: str, pressure: Sequence[float],
                   cell_x: Sequence[float], cell_y: Sequence[float],
                   cell_area: Sequence[float]) -> bytes:
    """slip_msgs/PressureArray."""
    w = CdrWriter()
    w.header(stamp_ns, frame_id)
    w.f32_seq(pressure)
    w.f32_seq(cell_x)
    w.f32_seq(cell_y)
    w.f32_seq(cell_area)
    return w.bytes()


def ground_truth_slip(stamp_ns: int, side: str, in_contact: bool, slipping: bool,
                      onset_ns: int, x_s: float, xdot_s: float, y_s: float, mu_s: float,
                      mu_d: float) -> bytes:
    """slip_msgs/GroundTruthSlip (frame_id "world")."""
    w = CdrWriter()
    w.header(stamp_ns, "world")
    w.string(side)
    w.boolean(in_contact)
    w.boolean(slipping)
    w.time(onset_ns)
    w.f64(x_s, xdot_s, y_s, mu_s, mu_d)
    return w.bytes()


def ground_truth_contact(stamp_ns: int, side: str, in_contact: bool, normal: float,
                         friction: float, cop: Sequence[float], slipping: bool) -> bytes:
    """slip_msgs/GroundTruthContact (frame_id "<side>_shoe")."""
    w = CdrWriter()
    w.header(stamp_ns, f"{side}_shoe")
    w.string(side)
    w.boolean(in_contact)
    w.f64(normal, friction)
    w.f64(*cop)
    w.boolean(slipping)
    return w.bytes()


def ground_truth_body(stamp_ns: int, phase: int, com: Sequence[float],
                      com_vel: Sequence[float], zmp_x: float, names: Sequence[str],
                      angles: Sequence[float], velocities: Sequence[float]) -> bytes:
    """slip_msgs/GroundTruthBody (frame_id "world"); com/com_vel are (x, y, z)."""
    w = CdrWriter()
    w.header(stamp_ns, "world")
    w.u8(phase)
    w.f64(*com)
    w.f64(*com_vel)
    w.f64(zmp_x)
    w.string_seq(names)
    w.f64_seq(angles)
    w.f64_seq(velocities)
    return w.bytes()


def gait_event(stamp_ns: int, side: str, event: int, stride_time: float,
               detection_delay: float) -> bytes:
    """slip_msgs/GaitEvent (frame_id "<side>_leg")."""
    w = CdrWriter()
    w.header(stamp_ns, f"{side}_leg")
    w.string(side)
    w.u8(event)
    w.f64(stride_time, detection_delay)
    return w.bytes()


def clock(ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    w = CdrWriter()
    w.time(ns)
    return w.bytes()
