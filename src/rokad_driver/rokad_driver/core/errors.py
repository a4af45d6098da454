"""Exception hierarchy of rokad_driver (one base class, messages say what to fix)."""

from __future__ import annotations


class RokadError(Exception):
    """Base class of every rokad_driver error."""


class ConfigError(RokadError):
    """A parameter, DBC file or bus setting is invalid."""


class ProtocolError(RokadError):
    """A CAN frame could not be encoded or decoded with the ROKAD DBC."""


class CrcError(ProtocolError):
    """A frame's CRC-8 does not match its payload (corrupted or forged frame)."""


class CounterError(ProtocolError):
    """A frame's rolling counter repeated (frozen sender) or jumped (frames lost)."""


class BusError(RokadError):
    """The CAN bus could not be opened, reported an error frame, or went bus-off."""
