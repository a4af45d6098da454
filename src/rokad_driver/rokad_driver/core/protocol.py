"""ROKAD CAN protocol: config/rokad.dbc encoded and decoded with cantools, plus CRC and counters.

Every frame of the DBC carries a 4-bit rolling ``Counter`` and a ``CRC`` signal in byte 7. The
CRC-8 (see :mod:`rokad_driver.core.crc`) covers the two little-endian bytes of the arbitration
id followed by payload bytes 0..6, so a frame copied onto the wrong id also fails the check
(the AUTOSAR "data id" idea). Bytes are produced by cantools only: a frame is encoded once
with ``CRC = 0``, the CRC computed over those bytes, and the frame encoded again with it.

Counter supervision: each receiver keeps the last counter per frame id; the next one must be
``(last + 1) mod 16``. A repeat means a frozen sender, a gap larger than ``max_gap`` means lost
frames: both raise :class:`CounterError`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import cantools
from cantools.database.errors import DecodeError, EncodeError, UnsupportedDatabaseFormatError

from rokad_driver.core.crc import crc8_sae_j1850
from rokad_driver.core.errors import ConfigError, CounterError, CrcError, ProtocolError

COUNTER_MODULO = 16

ID_ESTOP = 0x001
ID_HOST_COMMAND = 0x100
ID_STATUS_STATE = 0x180
ID_STATUS_KNEE = 0x181
ID_STATUS_MOTOR = 0x182
ID_HOST_HEARTBEAT = 0x700
ID_DEVICE_HEARTBEAT = 0x701

#: Linux SocketCAN error-frame classes (linux/can/error.h), in the error frame's id.
CAN_ERR_BUSOFF = 0x00000040
CAN_ERR_RESTARTED = 0x00000100


@dataclass(frozen=True)
class HostCommand:
    """HOST_COMMAND: what the host asks the device to do."""

    mode: int
    clutch_engage: bool
    arm: bool
    torque_setpoint: float
    torque_limit: float
    clear_fault: bool = False


@dataclass(frozen=True)
class StatusState:
    """STATUS_STATE: device state, fault bits, clutch and applied torque."""

    state: int
    fault_flags: int
    clutch_state: int
    host_counter_echo: int
    applied_torque: float


@dataclass(frozen=True)
class StatusKnee:
    """STATUS_KNEE: knee potentiometer, knee velocity, spring-deflection potentiometer."""

    knee_angle: float
    knee_velocity: float
    spring_deflection: float


@dataclass(frozen=True)
class StatusMotor:
    """STATUS_MOTOR: spring torque, motor velocity and current."""

    spring_torque: float
    motor_velocity: float
    motor_current: float


@dataclass(frozen=True)
class Heartbeat:
    """HOST_HEARTBEAT or DEVICE_HEARTBEAT."""

    from_host: bool
    state: int
    uptime_ms: int
    protocol_version: int


@dataclass(frozen=True)
class EStop:
    """ESTOP: emergency stop (highest priority frame)."""

    source: int
    reason: int


Frame = HostCommand | StatusState | StatusKnee | StatusMotor | Heartbeat | EStop


@dataclass(frozen=True)
class Decoded:
    """A decoded, CRC-checked frame with its counter and arbitration id."""

    frame_id: int
    counter: int
    frame: Frame


def default_dbc_path() -> Path:
    """Locate config/rokad.dbc.

    Order: ``$ROKAD_DBC``, ``$SLIPGUARD_ROOT/config/rokad.dbc``, then the first ``config/rokad.dbc``
    found walking up from this file (works in the source tree and with --symlink-install).

    Raises:
        ConfigError: when no DBC file is found.
    """
    candidates: list[Path] = []
    if env := os.environ.get("ROKAD_DBC"):
        candidates.append(Path(env))
    if root := os.environ.get("SLIPGUARD_ROOT"):
        candidates.append(Path(root) / "config" / "rokad.dbc")
    here = Path(__file__).resolve()
    candidates.extend(parent / "config" / "rokad.dbc" for parent in here.parents)
    for cand in candidates:
        if cand.is_file():
            return cand
    raise ConfigError(
        "config/rokad.dbc not found: set the dbc_path parameter, $ROKAD_DBC or $SLIPGUARD_ROOT"
    )


class RokadProtocol:
    """Encoder/decoder of the ROKAD DBC with CRC-8 protection."""

    def __init__(self, dbc_path: str | Path | None = None) -> None:
        """Load the DBC.

        Args:
            dbc_path: path of rokad.dbc; None or "" uses :func:`default_dbc_path`.

        Raises:
            ConfigError: if the file is missing, unparsable or lacks a ROKAD frame.
        """
        path = Path(dbc_path) if dbc_path else default_dbc_path()
        self.db: Any = None
        try:
            self.db = cantools.database.load_file(str(path))
        except (OSError, UnsupportedDatabaseFormatError) as err:
            raise ConfigError(f"cannot load the ROKAD DBC {path}: {err}") from err
        self.path = path
        try:
            self._msgs: dict[int, Any] = {
                fid: self.db.get_message_by_frame_id(fid)
                for fid in (ID_ESTOP, ID_HOST_COMMAND, ID_STATUS_STATE, ID_STATUS_KNEE,
                            ID_STATUS_MOTOR, ID_HOST_HEARTBEAT, ID_DEVICE_HEARTBEAT)
            }
        except KeyError as err:
            raise ConfigError(f"{path} lacks ROKAD frame id {err}: regenerate the DBC") from err
        self._ranges: dict[int, dict[str, tuple[float, float]]] = {
            fid: {
                s.name: (float(s.minimum), float(s.maximum))
                for s in m.signals
                if s.minimum is not None and s.maximum is not None
            }
            for fid, m in self._msgs.items()
        }

    # ------------------------------------------------------------------ encode
    def _signals(self, frame: Frame) -> tuple[int, dict[str, Any]]:
        if isinstance(frame, HostCommand):
            return ID_HOST_COMMAND, {
                "Mode": int(frame.mode), "ClutchEngage": int(frame.clutch_engage),
                "Arm": int(frame.arm), "TorqueSetpoint": frame.torque_setpoint,
                "TorqueLimit": frame.torque_limit, "ClearFault": int(frame.clear_fault),
            }
        if isinstance(frame, StatusState):
            return ID_STATUS_STATE, {
                "State": int(frame.state), "FaultFlags": int(frame.fault_flags) & 0xFFFF,
                "ClutchState": int(frame.clutch_state),
                "HostCounterEcho": int(frame.host_counter_echo) % COUNTER_MODULO,
                "AppliedTorque": frame.applied_torque,
            }
        if isinstance(frame, StatusKnee):
            return ID_STATUS_KNEE, {
                "KneeAngle": frame.knee_angle, "KneeVelocity": frame.knee_velocity,
                "SpringDeflection": frame.spring_deflection,
            }
        if isinstance(frame, StatusMotor):
            return ID_STATUS_MOTOR, {
                "SpringTorque": frame.spring_torque, "MotorVelocity": frame.motor_velocity,
                "MotorCurrent": frame.motor_current,
            }
        if isinstance(frame, Heartbeat):
            fid = ID_HOST_HEARTBEAT if frame.from_host else ID_DEVICE_HEARTBEAT
            return fid, {
                "HostState" if frame.from_host else "DeviceState": int(frame.state),
                "UptimeMs": int(frame.uptime_ms) & 0xFFFFFFFF,
                "ProtocolVersion": int(frame.protocol_version),
            }
        return ID_ESTOP, {"Source": int(frame.source), "Reason": int(frame.reason)}

    def encode(self, frame: Frame, counter: int, *, saturate: bool = False,
               corrupt_crc: bool = False) -> can.Message:
        """Encode ``frame`` into a CAN message with its counter and CRC.

        Args:
            frame: the frame to send.
            counter: rolling counter (taken modulo 16).
            saturate: clamp physical values into the DBC range (telemetry: sensor saturation);
                when False an out-of-range or non-finite value raises.
            corrupt_crc: fault injection: send a wrong CRC.

        Returns:
            The CAN message (standard 11-bit id, 8 data bytes).

        Raises:
            ProtocolError: a value is non-finite or (without ``saturate``) out of range.
        """
        fid, sig = self._signals(frame)
        ranges = self._ranges[fid]
        msg = self._msgs[fid]
        for name, value in sig.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise ProtocolError(f"{msg.name}.{name} is {value}: not sent")
            if name in ranges:
                lo, hi = ranges[name]
                if saturate:
                    sig[name] = min(max(value, lo), hi)
                elif not lo <= value <= hi:
                    raise ProtocolError(f"{msg.name}.{name} = {value} outside [{lo}, {hi}]")
        sig["Counter"] = int(counter) % COUNTER_MODULO
        sig["CRC"] = 0
        try:
            # range checked above (cantools' strict check costs ~10x the encoding itself)
            raw = msg.encode(sig, strict=False)
            crc = crc8_sae_j1850(fid.to_bytes(2, "little") + raw[:7])
            sig["CRC"] = crc ^ 0x5A if corrupt_crc else crc
            data = msg.encode(sig, strict=False)
        except (EncodeError, ValueError, KeyError) as err:
            raise ProtocolError(f"cannot encode {msg.name} {sig}: {err}") from err
        return can.Message(arbitration_id=fid, is_extended_id=False, data=data)

    # ------------------------------------------------------------------ decode
    def is_rokad_id(self, frame_id: int) -> bool:
        """True if ``frame_id`` is one of the ROKAD frames."""
        return frame_id in self._msgs

    def decode(self, message: can.Message) -> Decoded:
        """Decode and CRC-check one CAN message.

        Raises:
            ProtocolError: unknown id, extended id, remote frame or wrong length.
            CrcError: the CRC does not match.
        """
        fid = message.arbitration_id
        if message.is_extended_id or message.is_remote_frame or fid not in self._msgs:
            raise ProtocolError(f"frame 0x{fid:X} is not a ROKAD frame")
        data = bytes(message.data)
        if len(data) != 8:
            raise ProtocolError(f"frame 0x{fid:X} has {len(data)} bytes, the DBC says 8")
        msg = self._msgs[fid]
        try:
            sig: dict[str, Any] = msg.decode(data, decode_choices=False)
        except (DecodeError, ValueError) as err:
            raise ProtocolError(f"cannot decode {msg.name}: {err}") from err
        expected = crc8_sae_j1850(fid.to_bytes(2, "little") + data[:7])
        if int(sig["CRC"]) != expected:
            raise CrcError(
                f"{msg.name} CRC 0x{int(sig['CRC']):02X} != 0x{expected:02X}: corrupted frame"
            )
        return Decoded(fid, int(sig["Counter"]), self._frame(fid, sig))

    @staticmethod
    def _frame(fid: int, s: dict[str, Any]) -> Frame:
        if fid == ID_HOST_COMMAND:
            return HostCommand(int(s["Mode"]), bool(s["ClutchEngage"]), bool(s["Arm"]),
                               float(s["TorqueSetpoint"]), float(s["TorqueLimit"]),
                               bool(s["ClearFault"]))
        if fid == ID_STATUS_STATE:
            return StatusState(int(s["State"]), int(s["FaultFlags"]), int(s["ClutchState"]),
                               int(s["HostCounterEcho"]), float(s["AppliedTorque"]))
        if fid == ID_STATUS_KNEE:
            return StatusKnee(float(s["KneeAngle"]), float(s["KneeVelocity"]),
                              float(s["SpringDeflection"]))
        if fid == ID_STATUS_MOTOR:
            return StatusMotor(float(s["SpringTorque"]), float(s["MotorVelocity"]),
                               float(s["MotorCurrent"]))
        if fid == ID_HOST_HEARTBEAT:
            return Heartbeat(True, int(s["HostState"]), int(s["UptimeMs"]),
                             int(s["ProtocolVersion"]))
        if fid == ID_DEVICE_HEARTBEAT:
            return Heartbeat(False, int(s["DeviceState"]), int(s["UptimeMs"]),
                             int(s["ProtocolVersion"]))
        return EStop(int(s["Source"]), int(s["Reason"]))


def is_bus_off_error(message: can.Message) -> bool:
    """True if an error frame reports bus-off (SocketCAN class CAN_ERR_BUSOFF)."""
    return bool(message.is_error_frame and message.arbitration_id & CAN_ERR_BUSOFF)


class TxCounters:
    """Rolling 4-bit transmit counters, one per frame id."""

    def __init__(self) -> None:
        """Start every counter at 0."""
        self._next: dict[int, int] = {}

    def next(self, frame_id: int, freeze: bool = False) -> int:
        """Return the counter for the next frame of ``frame_id`` (``freeze``: fault injection)."""
        value = self._next.get(frame_id, 0)
        if not freeze:
            self._next[frame_id] = (value + 1) % COUNTER_MODULO
        return value


class CounterMonitor:
    """Receive-side rolling-counter supervision, per frame id."""

    def __init__(self, max_gap: int = 1) -> None:
        """Create the monitor.

        Args:
            max_gap: largest accepted ``(counter - last) mod 16``; 1 accepts no lost frame.

        Raises:
            ConfigError: max_gap outside 1..14.
        """
        if not 1 <= max_gap <= COUNTER_MODULO - 2:
            raise ConfigError(f"max_gap {max_gap} must be in 1..14")
        self.max_gap = max_gap
        self._last: dict[int, int] = {}

    def reset(self) -> None:
        """Forget every counter (after a resynchronisation, e.g. clear_fault)."""
        self._last.clear()

    def check(self, frame_id: int, counter: int) -> None:
        """Accept ``counter`` for ``frame_id`` or raise.

        Raises:
            CounterError: repeated counter (frozen sender) or gap larger than ``max_gap``.
        """
        last = self._last.get(frame_id)
        self._last[frame_id] = counter
        if last is None:
            return
        gap = (counter - last) % COUNTER_MODULO
        if gap == 0:
            raise CounterError(f"frame 0x{frame_id:X} counter frozen at {counter}")
        if gap > self.max_gap:
            raise CounterError(
                f"frame 0x{frame_id:X} counter jumped {last} -> {counter}: {gap - 1} frame(s) lost"
            )
