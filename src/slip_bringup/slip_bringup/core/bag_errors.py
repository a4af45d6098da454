"""Exception hierarchy of the bag tools (``slip_bag``, :mod:`slip_bringup.bag_io`)."""

from __future__ import annotations


class BagError(Exception):
    """Base class of every error raised by the bag library."""


class BagFormatError(BagError):
    """The file is not an MCAP file we can read at all (bad magic, no header)."""


class SchemaError(BagError):
    """A message type name or definition could not be resolved or parsed."""


class SchemaNotFoundError(SchemaError):
    """No ``.msg`` definition for a type was found in the ament index."""


class TopicError(BagError):
    """A topic was used inconsistently (unknown topic, type changed mid-bag)."""


class DecodeError(BagError):
    """A message payload could not be deserialized with its class or its stored schema."""
