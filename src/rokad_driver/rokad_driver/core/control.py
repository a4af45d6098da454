"""Host-side assist law: AssistCommand validation, impedance law, saturation and rate limits.

The seed (ch. 6.7, last paragraphs) chooses impedance control between the subject and the
device; slip_msgs/AssistCommand fixes the law as

    tau = K (theta_d - theta) + B (thetadot_d - thetadot) + tau_ff,          (AssistCommand)

saturated to min(torque_limit, 90 N m) (Table 6.1). On top of it :class:`AssistShaper` applies

* a rate limit on the angle target: theta_d moves toward the commanded target at most at
  360 deg/s (Table 6.1) and starts from the measured knee angle when an assist begins, so an
  engagement never produces a step in K (theta_d - theta);
* a range guard: torque pushing the knee beyond 0-120 deg is faded to zero over the last
  ``range_margin`` rad before a stop;
* a velocity guard: torque in the direction of motion fades to zero between 80 % and 100 % of
  360 deg/s;
* a torque slew limit on increases of |tau| only (decreases, and the safe state, are immediate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from rokad_driver.core.limits import KNEE_MAX, KNEE_MIN, TORQUE_MAX, VELOCITY_MAX
from rokad_driver.core.states import CommandMode


@dataclass(frozen=True)
class AssistTarget:
    """The content of one slip_msgs/AssistCommand in SI units (no message type here)."""

    stamp: float
    mode: int
    knee_angle_target: float
    knee_velocity_target: float
    stiffness: float
    damping: float
    feedforward_torque: float
    torque_limit: float
    duration: float


@dataclass(frozen=True)
class AssistLimits:
    """Acceptance bounds of AssistCommand fields (beyond them: clamp with a warning)."""

    max_stiffness: float = 1000.0
    max_damping: float = 50.0
    max_duration: float = 0.5


@dataclass(frozen=True)
class Validation:
    """Result of :func:`validate_assist`: the accepted target or an error, plus warnings."""

    target: AssistTarget | None
    error: str | None
    warnings: tuple[str, ...]


def validate_assist(raw: AssistTarget, limits: AssistLimits | None = None) -> Validation:
    """Reject or clamp an AssistCommand before it can reach the device.

    Rejected (never forwarded): any non-finite field, unknown mode, negative stiffness, damping,
    torque_limit, or a non-positive duration. Clamped with a warning: angle target outside
    0-120 deg, |velocity target| above 360 deg/s, torque_limit above 90 N m, stiffness, damping
    or duration above ``limits``.

    Args:
        raw: the converted message.
        limits: clamp bounds (defaults: :class:`AssistLimits`).

    Returns:
        The validation result.
    """
    lim = limits or AssistLimits()
    fields = {
        "stamp": raw.stamp, "knee_angle_target": raw.knee_angle_target,
        "knee_velocity_target": raw.knee_velocity_target, "stiffness": raw.stiffness,
        "damping": raw.damping, "feedforward_torque": raw.feedforward_torque,
        "torque_limit": raw.torque_limit, "duration": raw.duration,
    }
    bad = [name for name, value in fields.items() if not math.isfinite(value)]
    if bad:
        return Validation(None, f"non-finite {', '.join(bad)}: command rejected", ())
    if raw.mode not in (CommandMode.DISENGAGED, 1):
        return Validation(None, f"unknown mode {raw.mode} (0 DISENGAGED, 1 IMPEDANCE)", ())
    for name in ("stiffness", "damping", "torque_limit"):
        if fields[name] < 0.0:
            return Validation(None, f"{name} {fields[name]} < 0: command rejected", ())
    if raw.duration <= 0.0:
        return Validation(None, f"duration {raw.duration} s <= 0: command rejected", ())
    warnings: list[str] = []
    out = raw

    def clamp(name: str, value: float, lo: float, hi: float) -> float:
        if value < lo or value > hi:
            clamped = min(max(value, lo), hi)
            warnings.append(f"{name} {value:.4g} clamped to {clamped:.4g}")
            return clamped
        return value

    out = replace(
        out,
        knee_angle_target=clamp("knee_angle_target", raw.knee_angle_target, KNEE_MIN, KNEE_MAX),
        knee_velocity_target=clamp("knee_velocity_target", raw.knee_velocity_target,
                                   -VELOCITY_MAX, VELOCITY_MAX),
        torque_limit=clamp("torque_limit", raw.torque_limit, 0.0, TORQUE_MAX),
        stiffness=clamp("stiffness", raw.stiffness, 0.0, lim.max_stiffness),
        damping=clamp("damping", raw.damping, 0.0, lim.max_damping),
        duration=clamp("duration", raw.duration, 0.0, lim.max_duration),
        feedforward_torque=clamp("feedforward_torque", raw.feedforward_torque,
                                 -TORQUE_MAX, TORQUE_MAX),
    )
    return Validation(out, None, tuple(warnings))


def impedance_torque(target: AssistTarget, theta_d: float, theta: float,
                     thetadot: float) -> float:
    """Impedance law of AssistCommand (unsaturated), with the (rate-limited) ``theta_d``."""
    return (target.stiffness * (theta_d - theta)
            + target.damping * (target.knee_velocity_target - thetadot)
            + target.feedforward_torque)


def saturate(value: float, bound: float) -> float:
    """Clamp ``value`` to [-bound, bound]."""
    return min(max(value, -bound), bound)


def range_guard(tau: float, theta: float, margin: float) -> float:
    """Fade torque that pushes the knee toward a stop to zero over the last ``margin`` rad."""
    if tau > 0.0 and theta > KNEE_MAX - margin:
        return tau * min(max((KNEE_MAX - theta) / margin, 0.0), 1.0)
    if tau < 0.0 and theta < KNEE_MIN + margin:
        return tau * min(max((theta - KNEE_MIN) / margin, 0.0), 1.0)
    return tau


def velocity_guard(tau: float, thetadot: float, velocity_max: float = VELOCITY_MAX,
                   fade_start: float = 0.8) -> float:
    """Fade torque in the direction of motion to zero between fade_start and 1 x velocity_max."""
    if tau * thetadot <= 0.0:
        return tau
    speed = abs(thetadot)
    start = fade_start * velocity_max
    if speed <= start:
        return tau
    return tau * max((velocity_max - speed) / (velocity_max - start), 0.0)


def slew_limit(tau: float, previous: float, max_rate: float, dt: float) -> float:
    """Limit increases of |tau| to ``max_rate`` (N m/s); decreases pass immediately."""
    if abs(tau) <= abs(previous) and tau * previous >= 0.0:
        return tau
    base = previous if tau * previous > 0.0 else 0.0
    step = max_rate * dt
    if tau > base:
        return min(tau, base + step)
    return max(tau, base - step)


class AssistShaper:
    """Stateful host-side torque computation (rate limits need the previous output)."""

    def __init__(self, torque_slew_rate: float = 4500.0, range_margin: float = math.radians(5.0),
                 velocity_max: float = VELOCITY_MAX) -> None:
        """Create the shaper.

        Args:
            torque_slew_rate: max rise rate of |tau| [N m/s].
            range_margin: fade zone before each knee stop [rad].
            velocity_max: knee velocity limit [rad/s].
        """
        self.torque_slew_rate = torque_slew_rate
        self.range_margin = range_margin
        self.velocity_max = velocity_max
        self.output = 0.0
        self.theta_d: float | None = None

    def reset(self) -> None:
        """Zero the setpoints (before enabling, after any safe state): no jerk on re-arm."""
        self.output = 0.0
        self.theta_d = None

    def step(self, target: AssistTarget | None, theta: float, thetadot: float,
             dt: float) -> float:
        """Return the torque setpoint for this cycle (0 when no active target).

        Args:
            target: the active, validated IMPEDANCE target, or None.
            theta: measured knee angle [rad].
            thetadot: measured knee velocity [rad/s].
            dt: time since the previous step [s].
        """
        if (target is None or target.mode != 1 or not math.isfinite(theta)
                or not math.isfinite(thetadot)):
            self.reset()
            return 0.0
        if self.theta_d is None:
            self.theta_d = min(max(theta, KNEE_MIN), KNEE_MAX)
        max_step = self.velocity_max * max(dt, 0.0)
        self.theta_d += saturate(target.knee_angle_target - self.theta_d, max_step)
        tau = impedance_torque(target, self.theta_d, theta, thetadot)
        tau = saturate(tau, min(target.torque_limit, TORQUE_MAX))
        tau = range_guard(tau, theta, self.range_margin)
        tau = velocity_guard(tau, thetadot, self.velocity_max)
        tau = slew_limit(tau, self.output, self.torque_slew_rate, dt)
        self.output = tau
        return tau
