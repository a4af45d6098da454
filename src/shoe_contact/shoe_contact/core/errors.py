"""Exception hierarchy of shoe_contact's contact models (seed ch. 2-3)."""

from __future__ import annotations


class ContactModelError(Exception):
    """Base class of every error raised by the contact-patch models."""


class GeometryError(ContactModelError):
    """The shoe contour, beam grid or pressure-cell layout is unusable (fix the config)."""


class ContactInputError(ContactModelError):
    """A sample cannot be used (non-finite wrench, mismatched array lengths...)."""


class ModelParameterError(ContactModelError):
    """A model parameter is out of its physical range."""
