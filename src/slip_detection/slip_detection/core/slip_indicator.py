"""Slip indicator S_I of seed (5.12), evaluated in log space.

``S_I = xddot_s / beta^(thetaddot_HH - gamma)`` with the exponent in deg/s^2 as in the seed
(gamma = -377 deg/s^2 for IMUs). The exponent spans hundreds over a stance, so
``beta^exponent`` overflows a double; the indicator is therefore computed as
``log|S_I| = log|xddot_s| - ln(beta) (thetaddot_HH - gamma)`` and the threshold test
``S_I >= S_s`` (S_s > 0) as ``xddot_s > 0 and log|S_I| >= log S_s``. The reported value is
saturated at +-``saturation`` and is never inf or NaN; a non-finite input gives 0 and no slip.
"""

from __future__ import annotations

import math

from slip_detection.core.config import IndicatorConfig


def log_slip_indicator(
    xddot_s: float, theta_hh_ddot: float, cfg: IndicatorConfig
) -> tuple[float, float]:
    """Return (sign of S_I, log|S_I|); (0, -inf) when xddot_s is 0 or an input is not finite.

    Args:
        xddot_s: [m/s^2] heel slip acceleration (the heel accelerometer, (5.8)).
        theta_hh_ddot: [rad/s^2] hip-heel angular acceleration (5.13).
        cfg: beta, gamma (rad/s^2 inside) and the threshold.
    """
    if not (math.isfinite(xddot_s) and math.isfinite(theta_hh_ddot)) or xddot_s == 0.0:
        return 0.0, -math.inf
    exponent = cfg.exponent_per_rad_s2 * (theta_hh_ddot - cfg.gamma)
    return math.copysign(1.0, xddot_s), math.log(abs(xddot_s)) - exponent


def slip_indicator(xddot_s: float, theta_hh_ddot: float, cfg: IndicatorConfig) -> float:
    """S_I of (5.12) [m/s^2], saturated at +-cfg.saturation, finite for every input."""
    sign, log_mag = log_slip_indicator(xddot_s, theta_hh_ddot, cfg)
    if sign == 0.0:
        return 0.0
    return sign * math.exp(min(log_mag, math.log(cfg.saturation)))


def slip_condition(xddot_s: float, theta_hh_ddot: float, cfg: IndicatorConfig) -> bool:
    """The detection test S_I >= S_s of ch. 5.4.1 (exact, without saturation)."""
    sign, log_mag = log_slip_indicator(xddot_s, theta_hh_ddot, cfg)
    return sign > 0.0 and log_mag >= math.log(cfg.slip_threshold)
