"""Fast CDR reading of the smart shoe's raw inputs and writing of slip_msgs/SmartShoe.

shoe_ingest takes 3 x 1 kHz samples per shoe; building geometry_msgs/WrenchStamped and
slip_msgs/PressureArray objects (nested Header, Time, Wrench, Vector3 and four float32
arrays) and a SmartShoe to publish cost more than everything else the node does. These
functions read the needed fields from the serialized bytes and write the SmartShoe frame
directly; the pressure arrays are copied as bytes (their CDR layout, four 4-aligned float32
sequences, is the same in both messages). Layout: XCDR1 little-endian as rmw_fastrtps writes
it (4-byte encapsulation header, primitives aligned to their size relative to its end); the
unit tests check every function against rclpy's own (de)serialization.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

_ENCAPSULATION_LE = b"\x00\x01\x00\x00"
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_WRENCH = struct.Struct("<6d")
_TAIL = struct.Struct("<dI")  # max_skew, sequence (after 8-alignment)


class ShoeCdrError(ValueError):
    """A serialized message is truncated or not little-endian CDR."""


def _align(offset: int, n: int) -> int:
    return (offset + n - 1) & ~(n - 1)


def _body(data: bytes) -> memoryview:
    if len(data) < 16 or data[:2] != b"\x00\x01":
        raise ShoeCdrError("not a little-endian CDR buffer")
    return memoryview(data)[4:]


def read_wrench_stamped(data: bytes) -> tuple[int, tuple[float, float, float, float, float, float]]:
    """Stamp [ns] and (fx, fy, fz, tx, ty, tz) of a serialized geometry_msgs/WrenchStamped.

    Raises:
        ShoeCdrError: not a complete little-endian WrenchStamped.
    """
    body = _body(data)
    try:
        sec, nsec = _STAMP.unpack_from(body, 0)
        (flen,) = _U32.unpack_from(body, 8)
        values = _WRENCH.unpack_from(body, _align(12 + flen, 8))
    except struct.error as err:
        raise ShoeCdrError(f"geometry_msgs/WrenchStamped of {len(data)} bytes: {err}") from err
    fx, fy, fz, tx, ty, tz = values
    return sec * 1_000_000_000 + nsec, (fx, fy, fz, tx, ty, tz)


FloatArray32 = NDArray[np.float32]


def _pressure_sequences(body: memoryview, o: int, what: str,
                        size: int) -> tuple[list[FloatArray32], int]:
    """The four float32 sequences (pressure, cell_x, cell_y, cell_area) from offset ``o``.

    Returns read-only views of ``body`` and the offset after the last one.

    Raises:
        ShoeCdrError: a sequence runs past the end of the message.
        struct.error: a length prefix runs past the end.
    """
    arrays = []
    for _ in range(4):
        (n,) = _U32.unpack_from(body, o)
        o += 4
        if o + 4 * n > len(body):
            raise ShoeCdrError(f"slip_msgs/{what} of {size} bytes is truncated")
        arrays.append(np.frombuffer(body, dtype="<f4", count=n, offset=o))
        o += 4 * n
    return arrays, o


def read_pressure_array(data: bytes) -> tuple[int, tuple[FloatArray32, FloatArray32,
                                                        FloatArray32, FloatArray32], bytes]:
    """Stamp [ns], (pressure, cell_x, cell_y, cell_area) and the arrays' CDR bytes.

    The arrays are read-only float32 views of ``data``; the bytes are the four sequences as
    they are serialized (length prefixes included), for :func:`write_smart_shoe`.

    Raises:
        ShoeCdrError: not a complete little-endian slip_msgs/PressureArray.
    """
    body = _body(data)
    try:
        sec, nsec = _STAMP.unpack_from(body, 0)
        (flen,) = _U32.unpack_from(body, 8)
        start = _align(12 + flen, 4)
        arrays, o = _pressure_sequences(body, start, "PressureArray", len(data))
    except struct.error as err:
        raise ShoeCdrError(f"slip_msgs/PressureArray of {len(data)} bytes: {err}") from err
    p, x, y, a = arrays
    return sec * 1_000_000_000 + nsec, (p, x, y, a), bytes(body[start:o])


class SmartShoeWriter:
    """Serializer of one node's slip_msgs/SmartShoe frames (fixed frame_id and side)."""

    def __init__(self, frame_id: str, side: str) -> None:
        """Lay out header.frame_id and side once."""
        head = bytearray(8)  # stamp, packed per frame
        for s in (frame_id, side):
            raw = s.encode() + b"\x00"
            head += b"\x00" * ((-len(head)) % 4)
            head += _U32.pack(len(raw)) + raw
        head += b"\x00" * ((-len(head)) % 8)  # heel_wrench.force.x is 8-aligned
        self._head = bytes(head)

    def write(self, stamp_ns: int, heel: Sequence[float], forefoot: Sequence[float],
              pressure_arrays: bytes, max_skew: float, sequence: int) -> bytes:
        """Serialize one frame.

        Args:
            stamp_ns: header stamp [ns].
            heel: (fx, fy, fz, tx, ty, tz) of the hindfoot sensor, shoe frame.
            forefoot: the same of the forefoot sensor.
            pressure_arrays: the four float32 sequences as :func:`read_pressure_array`
                returns them.
            max_skew: [s].
            sequence: frame counter (uint32).
        """
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        if not -(2**31) <= sec < 2**31:
            raise ShoeCdrError(f"stamp {stamp_ns} ns does not fit builtin_interfaces/Time")
        buf = bytearray(self._head)
        _STAMP.pack_into(buf, 0, sec, nsec)
        buf += _WRENCH.pack(*heel)
        buf += _WRENCH.pack(*forefoot)
        buf += pressure_arrays
        buf += b"\x00" * ((-len(buf)) % 8)
        buf += _TAIL.pack(max_skew, sequence & 0xFFFFFFFF)
        return _ENCAPSULATION_LE + bytes(buf)


def read_smart_shoe(data: bytes) -> tuple[int, int, tuple[float, ...], tuple[float, ...],
                                          tuple[FloatArray32, FloatArray32, FloatArray32,
                                                FloatArray32], float]:
    """The fields contact_estimator uses, from a serialized slip_msgs/SmartShoe.

    Returns (stamp sec, nanosec, heel wrench, forefoot wrench, (pressure, cell_x, cell_y,
    cell_area), max_skew). Wrenches are (fx, fy, fz, tx, ty, tz); the arrays are read-only
    float32 views of ``data``.

    Raises:
        ShoeCdrError: not a complete little-endian SmartShoe.
    """
    body = _body(data)
    try:
        sec, nsec = _STAMP.unpack_from(body, 0)
        o = 8
        for _ in range(2):  # header.frame_id, side
            o = _align(o, 4)
            (n,) = _U32.unpack_from(body, o)
            o += 4 + n
        o = _align(o, 8)
        heel = _WRENCH.unpack_from(body, o)
        fore = _WRENCH.unpack_from(body, o + 48)
        arrays, o = _pressure_sequences(body, o + 96, "SmartShoe", len(data))
        (max_skew,) = struct.unpack_from("<d", body, _align(o, 8))
    except struct.error as err:
        raise ShoeCdrError(f"slip_msgs/SmartShoe of {len(data)} bytes: {err}") from err
    p, x, y, a = arrays
    return sec, nsec, heel, fore, (p, x, y, a), max_skew
