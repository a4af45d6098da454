"""Knee assist command for the ROKAD (seed ch. 6.6-6.7).

Normal walking: disengaged (clutch released, free knee). On a detected slip of the leg that
wears the device, the command follows the human reaction of ch. 6.7 ([84, 86]):

* primary response: a knee *flexion* moment that brings the slipping foot back under the COM
  (Medial Hamstring onset about 175-200 ms after heel contact);
* secondary response: knee *extension* support of the slipping leg (Vastus Lateralis onset
  about 240 ms after heel contact), until the slip ends or the recovery window closes.

Each is an impedance target (knee angle, stiffness, damping) plus a feed-forward torque. The
torque scale is the slip-normal difference of the peak knee moment, 0.9 N m/kg (ch. 6.6),
times the body mass, never above the device's 90 N m (Table 6.1). Sign convention of
slip_msgs/AssistCommand: knee angle 0 = extension, flexion positive; torque flexion positive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from balance_control.core.errors import ParameterError

DEVICE_MAX_TORQUE = 90.0
"""[N m] ROKAD maximum torque (Table 6.1)."""
KNEE_MAX_ANGLE = math.radians(120.0)
"""[rad] knee range 0..120 deg (ch. 6.7)."""
DEVICE_MAX_VELOCITY = math.radians(360.0)
"""[rad/s] ROKAD maximum angular velocity (Table 6.1)."""
SLIP_NORMAL_TORQUE_PER_KG = 0.9
"""[N m/kg] peak knee moment difference slip vs normal walking (ch. 6.6)."""


class AssistMode(IntEnum):
    """AssistCommand.mode."""

    DISENGAGED = 0
    IMPEDANCE = 1


class AssistPhase(IntEnum):
    """AssistCommand.assist_phase."""

    NONE = 0
    PRIMARY_FLEXION = 1
    SECONDARY_EXTENSION = 2


@dataclass(frozen=True)
class AssistConfig:
    """Assist planner settings.

    Attributes:
        body_mass: [kg] subject mass (scales the torque).
        torque_per_kg: [N m/kg] torque scale (0.9 from ch. 6.6).
        torque_limit: [N m] command torque bound (<= 90).
        primary_fraction: [-] flexion feed-forward as a fraction of the scaled torque.
        secondary_fraction: [-] extension feed-forward as a fraction of the scaled torque.
        secondary_onset: [s] after heel strike the secondary (extension) response starts.
        min_primary_duration: [s] shortest primary response after the detection.
        recovery_window: [s] after the detection the assist ends at the latest.
        primary_flexion_offset: [rad] knee angle target above the current angle (primary).
        primary_stiffness: [N m/rad] K in the primary response.
        secondary_stiffness: [N m/rad] K in the secondary response.
        damping: [N m s/rad] B in both responses.
        command_duration: [s] expiry of one command (the driver falls back to safe after it).
    """

    body_mass: float = 75.0
    torque_per_kg: float = SLIP_NORMAL_TORQUE_PER_KG
    torque_limit: float = DEVICE_MAX_TORQUE
    primary_fraction: float = 0.5
    secondary_fraction: float = 1.0
    secondary_onset: float = 0.24
    min_primary_duration: float = 0.05
    recovery_window: float = 0.4
    primary_flexion_offset: float = math.radians(15.0)
    primary_stiffness: float = 40.0
    secondary_stiffness: float = 80.0
    damping: float = 2.0
    command_duration: float = 0.05

    def __post_init__(self) -> None:
        """Validate the configuration."""
        error = validate_assist_config(self)
        if error is not None:
            raise ParameterError(error)

    @property
    def peak_torque(self) -> float:
        """[N m] body-mass scaled torque, min(0.9 N m/kg * mass, torque_limit, 90)."""
        return min(self.torque_per_kg * self.body_mass, self.torque_limit, DEVICE_MAX_TORQUE)


def validate_assist_config(cfg: AssistConfig) -> str | None:
    """Return why an assist configuration is invalid, or None."""
    values = [getattr(cfg, f) for f in cfg.__dataclass_fields__]
    if not all(isinstance(v, float | int) and math.isfinite(v) for v in values):
        return "assist parameters must be finite numbers"
    if not 20.0 <= cfg.body_mass <= 250.0:
        return f"body_mass={cfg.body_mass} kg outside 20..250 kg: check config/subject.yaml"
    if not 0.0 < cfg.torque_limit <= DEVICE_MAX_TORQUE:
        return f"torque_limit={cfg.torque_limit} N m must be in (0, {DEVICE_MAX_TORQUE}]"
    if (
        cfg.torque_per_kg < 0.0
        or not 0.0 <= cfg.primary_fraction <= 1.0
        or not 0.0 <= cfg.secondary_fraction <= 1.0
    ):
        return "torque_per_kg must be >= 0 and the response fractions in 0..1"
    if cfg.recovery_window <= 0.0 or cfg.command_duration <= 0.0 or cfg.secondary_onset < 0.0:
        return "recovery_window and command_duration must be positive, secondary_onset >= 0"
    if (
        min(cfg.primary_stiffness, cfg.secondary_stiffness, cfg.damping, cfg.min_primary_duration)
        < 0.0
    ):
        return "stiffness, damping and min_primary_duration must be >= 0"
    if not 0.0 <= cfg.primary_flexion_offset <= KNEE_MAX_ANGLE:
        return "primary_flexion_offset must be within the knee range"
    return None


@dataclass(frozen=True)
class KneeAssist:
    """One AssistCommand's content (see slip_msgs/AssistCommand)."""

    mode: AssistMode
    assist_phase: AssistPhase
    knee_angle_target: float
    knee_velocity_target: float
    stiffness: float
    damping: float
    feedforward_torque: float
    torque_limit: float
    duration: float


def disengaged(duration: float) -> KneeAssist:
    """The safe command: motor off, clutch released."""
    return KneeAssist(
        AssistMode.DISENGAGED, AssistPhase.NONE, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, duration
    )


class KneeAssistPlanner:
    """Turns the recovery state into knee assist commands for the leg that wears the ROKAD."""

    def __init__(self, config: AssistConfig) -> None:
        """Create the planner."""
        self.config = config
        self._episode_detection = math.nan
        self._hold_angle = math.nan
        self._secondary_started = False

    def reset(self) -> None:
        """Forget the current assist episode."""
        self._episode_detection = math.nan
        self._hold_angle = math.nan
        self._secondary_started = False

    def step(
        self,
        t: float,
        slip_on_device_leg: bool,
        detection_time: float,
        heel_strike_time: float,
        knee_angle: float,
    ) -> KneeAssist:
        """Command for the sample at time t.

        Args:
            t: [s] sample time.
            slip_on_device_leg: the leg wearing the device slides now (S3/S4 of a recovery).
            detection_time: [s] first slip detection of this stance (NaN if none).
            heel_strike_time: [s] heel strike of this stance (NaN if unknown).
            knee_angle: [rad] current knee flexion (NaN if unknown).

        Returns:
            A command inside the device limits in every case.
        """
        cfg = self.config
        finite_t = math.isfinite(t)
        if not (finite_t and slip_on_device_leg and math.isfinite(detection_time)):
            self.reset()
            return disengaged(cfg.command_duration)
        if detection_time != self._episode_detection:
            self._episode_detection = detection_time
            self._hold_angle = knee_angle if math.isfinite(knee_angle) else math.nan
            self._secondary_started = False
        elapsed = t - detection_time
        remaining = cfg.recovery_window - elapsed
        if elapsed < -1e-6 or remaining <= 0.0:
            return disengaged(cfg.command_duration)
        angle = knee_angle if math.isfinite(knee_angle) else self._hold_angle
        if not math.isfinite(angle):
            return disengaged(cfg.command_duration)  # no knee angle: never push blind
        hs = heel_strike_time if math.isfinite(heel_strike_time) else detection_time
        secondary_start = max(hs + cfg.secondary_onset, detection_time + cfg.min_primary_duration)
        peak = cfg.peak_torque
        limit = min(cfg.torque_limit, DEVICE_MAX_TORQUE)
        if t < secondary_start:
            phase = AssistPhase.PRIMARY_FLEXION
            target = angle + cfg.primary_flexion_offset
            stiffness = cfg.primary_stiffness
            torque = cfg.primary_fraction * peak
        else:
            phase = AssistPhase.SECONDARY_EXTENSION
            if not self._secondary_started or not math.isfinite(self._hold_angle):
                self._hold_angle = angle  # support the knee at the angle reached
                self._secondary_started = True
            target = self._hold_angle
            stiffness = cfg.secondary_stiffness
            torque = -cfg.secondary_fraction * peak
        return KneeAssist(
            mode=AssistMode.IMPEDANCE,
            assist_phase=phase,
            knee_angle_target=min(max(target, 0.0), KNEE_MAX_ANGLE),
            knee_velocity_target=0.0,
            stiffness=stiffness,
            damping=cfg.damping,
            feedforward_torque=min(max(torque, -limit), limit),
            torque_limit=limit,
            duration=max(1e-3, min(cfg.command_duration, remaining)),
        )
