"""Exception hierarchy of the slip detector (gait events, EKF, slip indicator, calibration).

Every message says what to fix. The lead's IMU ingest may define its own errors; these cover
the ch. 5 slip detection modules.
"""

from __future__ import annotations


class SlipDetectionError(Exception):
    """Base class of every slip detector error."""


class SlipConfigError(SlipDetectionError, ValueError):
    """A configuration value (subject geometry, thresholds, covariances) is out of range."""


class SlipInputError(SlipDetectionError, ValueError):
    """Input samples are unusable (wrong shape, not finite, stamps not increasing)."""


class CalibrationError(SlipDetectionError):
    """Calibration data is insufficient (too few normal stances, no first peak found)."""
