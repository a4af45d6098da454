"""Shared enumerations: device/host states, clutch states, command modes and fault bits.

The numeric values are the wire values of config/rokad.dbc and equal the constants of
slip_msgs/RokadState (STATE_*, FAULT_*); test_states.py checks that they stay equal.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag


class RokadStateId(IntEnum):
    """Safety state of the host driver and of the device firmware (RokadState.STATE_*)."""

    DISARMED = 0
    ARMED = 1
    ASSISTING = 2
    FAULT = 3
    ESTOP = 4


#: States whose output is the safe state (motor off, clutch released).
SAFE_STATES = frozenset({RokadStateId.DISARMED, RokadStateId.ARMED, RokadStateId.FAULT,
                         RokadStateId.ESTOP})


class ClutchState(IntEnum):
    """Disc-brake clutch state (DBC STATUS_STATE.ClutchState)."""

    RELEASED = 0
    ENGAGING = 1
    ENGAGED = 2
    RELEASING = 3


class CommandMode(IntEnum):
    """HOST_COMMAND.Mode."""

    DISENGAGED = 0
    TORQUE = 1


class EStopSource(IntEnum):
    """ESTOP.Source."""

    HOST = 0
    DEVICE = 1
    BUTTON = 2


class EStopReason(IntEnum):
    """ESTOP.Reason."""

    UNSPECIFIED = 0
    OPERATOR = 1
    HOST_FAULT = 2
    DEVICE_FAULT = 3
    BUTTON = 4


class Fault(IntFlag):
    """Fault bits (RokadState.FAULT_*); the device reports the same bits in FaultFlags.

    On the device side STALE_STATUS means "host heartbeat stale" (the peer's liveness frame).
    """

    NONE = 0
    STALE_COMMAND = 1
    STALE_STATUS = 2
    CRC = 4
    COUNTER = 8
    CAN_ERROR = 16
    BUS_OFF = 32
    DEVICE = 64
    ESTOP = 128
    LIMIT = 256
    BAD_COMMAND = 512


def fault_names(flags: int) -> str:
    """Return ``"CRC|COUNTER"`` style names of the set bits (``"NONE"`` for 0)."""
    names = [f.name for f in Fault if f and (flags & f) and f.name is not None]
    return "|".join(names) if names else "NONE"
