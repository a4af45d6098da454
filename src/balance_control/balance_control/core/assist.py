"""Knee assist command for the ROKAD (seed ch. 6.6-6.7).

Normal walking: disengaged (clutch released, free knee). On a detected slip of the leg that
wears the device, the command follows the human reaction of ch. 6.7 ([84, 86]):

* primary response: a knee *flexion* moment that brings the slipping foot back under the COM
  (Medial Hamstring onset about 175-200 ms after heel contact);
* secondary response: knee *extension* support of the slipping leg (Vastus Lateralis onset
  about 240 ms after heel contact), until the slip ends or the recovery window closes.

Each is an impedance target (knee angle, stiffness, damping) plus a feed-forward torque. The
torque scale is the slip-normal difference of the peak knee moment, 0.9 N m/kg (ch. 6.6),
times the body mass, never above the device's 90 N m (Table 6.1); it is also the torque limit
of every command, so the impedance terms cannot add torque beyond it. Sign convention of
slip_msgs/AssistCommand: knee angle 0 = extension, flexion positive; torque flexion positive.

Profile (this package's design, not the seed's): the torque of an episode is a continuous,
piecewise-linear function of the time since the detection whose slope never exceeds
``torque_rate`` (default 2000 N m/s, below the ROKAD's 4500 N m/s host and firmware slew, so the
device reproduces it without clipping): a rise to the flexion level, one ramp from flexion
through zero to the extension level at the secondary onset, a ramp to zero at the end of the
recovery window. Stiffness, damping and the angle target are blended over the same ramps. An
episode belongs to one detection: it runs once and is never restarted by a phase change. While
the foot stops sliding the torque is released at ``torque_rate`` (a gate that reopens at the
same rate if the foot slides again, so a dip of the slip velocity only dents the torque); the
episode ends when the gate is closed and the recovery of that slip is over, or when the
window closes. Only invalid input, i.e. no knee angle or a non-finite time, disengages at
once.

Stance pre-engagement (``preengage_window`` > 0): during the first part of each stance of the
device leg the command is a zero-authority impedance command (K = B = tau_ff = 0, torque limit
0): the clutch is closed and the series-elastic torque loop holds zero torque, so that on a
detection the torque starts within one command period instead of after the clutch's engage
delay (30 ms in the simulated ROKAD). It can never push: the torque limit of the command is 0.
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
DEVICE_TORQUE_SLEW = 4500.0
"""[N m/s] torque slew limit of the ROKAD host driver and firmware (rokad_driver)."""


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
        torque_rate: [N m/s] largest slope of the feed-forward torque profile (<= the
            device slew, 4500 N m/s).
        preengage_window: [s] after the device leg's heel strike the clutch is held closed at
            zero torque (0 = off: the clutch closes only on a detection).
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
    torque_rate: float = 2000.0
    preengage_window: float = 0.35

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
    if not 0.0 < cfg.torque_rate <= DEVICE_TORQUE_SLEW:
        return (f"torque_rate={cfg.torque_rate} N m/s must be in (0, {DEVICE_TORQUE_SLEW}] "
                "(the ROKAD slew limit)")
    if not 0.0 <= cfg.preengage_window <= 1.0:
        return f"preengage_window={cfg.preengage_window} s must be in 0..1 s"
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


#: the commands of an episode expire at its end, but not sooner than this after their stamp [s]
END_EXPIRY_FLOOR = 0.01


def _episode_expiry(cfg: AssistConfig, remaining: float) -> float:
    """Expiry of an episode command ``remaining`` seconds before the episode's end [s].

    ``command_duration`` at most, the episode's end, but never less than
    :data:`END_EXPIRY_FLOOR`: the command that ends the episode (DISENGAGED) reaches the
    driver 1-3 ms after its stamp through the pipeline, and a last command that expired
    first made the driver leave ASSISTING as "stale AssistCommand" instead of "assist
    released" (the demo trial of session 7). What the floor extends is small: a command
    ``remaining`` before the end carries an envelope of at most ``torque_rate * remaining``
    (2 N m per ms at the default rate) and outlives the episode by ``floor - remaining``
    at most, and only if the ending command never arrives.
    """
    return min(cfg.command_duration, max(END_EXPIRY_FLOOR, remaining))


def disengaged(duration: float) -> KneeAssist:
    """The safe command: motor off, clutch released."""
    return KneeAssist(
        AssistMode.DISENGAGED, AssistPhase.NONE, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, duration
    )


def standby(knee_angle: float, duration: float) -> KneeAssist:
    """Clutch closed, zero authority (K = B = tau_ff = 0, torque limit 0): transparent knee."""
    target = min(max(knee_angle, 0.0), KNEE_MAX_ANGLE)
    return KneeAssist(
        AssistMode.IMPEDANCE, AssistPhase.NONE, target, 0.0, 0.0, 0.0, 0.0, 0.0, duration
    )


def _clamp01(x: float) -> float:
    return min(max(x, 0.0), 1.0)


def _wrap_angle(angle: float) -> float:
    """Angle in (-pi, pi]."""
    return math.remainder(angle, 2.0 * math.pi)


class KneeAssistPlanner:
    """Turns the recovery state into knee assist commands for the leg that wears the ROKAD."""

    def __init__(self, config: AssistConfig) -> None:
        """Create the planner."""
        self.config = config
        self.reset()

    def reset(self) -> None:
        """Forget the current assist episode."""
        self._episode_detection = math.nan
        self._episode_heel_strike = math.nan
        self._episode_running = False
        self._episode_begin = math.nan
        self._start_angle = math.nan
        self._hold_angle = math.nan
        self._gate = math.inf
        self._gate_time = math.nan
        self._last_torque = 0.0

    def profile_torque(
        self, t: float, detection_time: float, heel_strike_time: float, begin: float
    ) -> float:
        """Feed-forward torque [N m] of an episode at time t (no release), flexion positive.

        Piecewise linear and continuous, slope at most ``torque_rate``: 0 when the episode
        begins (``begin`` >= the detection), rise to the flexion level, at the secondary start
        one ramp to the extension level, and 0 again at the end of the recovery window.
        """
        cfg = self.config
        rate = cfg.torque_rate
        flex = cfg.primary_fraction * cfg.peak_torque
        ext = -cfg.secondary_fraction * cfg.peak_torque
        start = self._secondary_start(detection_time, heel_strike_time)
        ramp_from = max(start, begin)
        end = detection_time + cfg.recovery_window
        if t < ramp_from:
            nominal = flex
        else:
            # from the flexion level reached at the secondary start, down at the full rate
            reached = min(flex, rate * (start - begin)) if start > begin else 0.0
            nominal = max(reached - rate * (t - ramp_from), ext)
        bound = max(min(rate * (t - begin), rate * (end - t)), 0.0)
        return min(max(nominal, -bound), bound)

    def _secondary_start(self, detection_time: float, heel_strike_time: float) -> float:
        cfg = self.config
        hs = heel_strike_time if math.isfinite(heel_strike_time) else detection_time
        return max(hs + cfg.secondary_onset, detection_time + cfg.min_primary_duration)

    def step(
        self,
        t: float,
        slip_on_device_leg: bool,
        detection_time: float,
        heel_strike_time: float,
        knee_angle: float,
        recovering: bool | None = None,
        device_stance: bool = False,
    ) -> KneeAssist:
        """Command for the sample at time t.

        Args:
            t: [s] sample time.
            slip_on_device_leg: the leg wearing the device slides now (S3/S4 of a recovery):
                starts an episode for ``detection_time`` (once per detection).
            detection_time: [s] first slip detection of this stance (NaN if none).
            heel_strike_time: [s] heel strike of this stance (NaN if unknown).
            knee_angle: [rad] current knee flexion (NaN if unknown).
            recovering: the recovery of the device leg's slip goes on (the leg is still on the
                floor). While the foot does not slide (``slip_on_device_leg`` False) the torque
                is released at ``torque_rate``; the episode ends once the torque is zero and
                the recovery is over, so a slip velocity dipping under the stop threshold for a
                few samples (while ``recovering``) only dents the torque. None: same as
                ``slip_on_device_leg``.
            device_stance: the device leg is in its stance window (for the pre-engagement).

        Returns:
            A command inside the device limits in every case.
        """
        cfg = self.config
        sustain = slip_on_device_leg
        alive = slip_on_device_leg if recovering is None else (recovering or slip_on_device_leg)
        if not math.isfinite(t):
            self.reset()
            return disengaged(cfg.command_duration)
        knee = _wrap_angle(knee_angle) if math.isfinite(knee_angle) else math.nan
        if (
            not self._episode_running
            and slip_on_device_leg
            and math.isfinite(detection_time)
            and detection_time != self._episode_detection
            and -1e-6 <= t - detection_time < cfg.recovery_window
        ):
            self._episode_detection = detection_time
            self._episode_heel_strike = heel_strike_time
            self._episode_running = True
            self._episode_begin = t
            self._start_angle = knee
            self._hold_angle = math.nan
            self._gate = math.inf
            self._gate_time = t
        if self._episode_running:
            cmd = self._episode_command(t, knee, sustain, alive)
            if cmd is not None:
                return cmd
        if (
            cfg.preengage_window > 0.0
            and device_stance
            and math.isfinite(heel_strike_time)
            and math.isfinite(knee)
            and 0.0 <= t - heel_strike_time <= cfg.preengage_window
        ):
            self._last_torque = 0.0
            return standby(knee, cfg.command_duration)
        self._last_torque = 0.0
        return disengaged(cfg.command_duration)

    def _episode_command(
        self, t: float, knee: float, sustain: bool, alive: bool
    ) -> KneeAssist | None:
        """The running episode's command, or None when it has ended (then it stays ended)."""
        cfg = self.config
        det = self._episode_detection
        hs = self._episode_heel_strike
        end = det + cfg.recovery_window
        angle = knee if math.isfinite(knee) else self._start_angle
        if math.isfinite(knee) and not math.isfinite(self._start_angle):
            self._start_angle = knee
        if not math.isfinite(angle) or t >= end or t < self._episode_begin - 1e-6:
            self._episode_running = False  # no knee angle: never push blind
            return None
        rate = cfg.torque_rate
        # release gate: closes at torque_rate while the foot does not slide (from the torque
        # reached), reopens at the same rate if it slides again; the episode ends when it is
        # closed and the recovery is over
        dt = max(t - self._gate_time, 0.0) if math.isfinite(self._gate_time) else 0.0
        self._gate_time = t
        if sustain:
            self._gate = self._gate + rate * dt
            if self._gate >= cfg.peak_torque:
                self._gate = math.inf
        else:
            start_from = min(self._gate, abs(self._last_torque) + rate * dt)
            self._gate = max(start_from - rate * dt, 0.0)
            if self._gate <= 0.0 and not alive:
                self._episode_running = False
                return None
        bound = self._gate
        if bound <= 0.0:
            # paused (foot not sliding, recovery still on): clutch kept closed at zero authority
            self._last_torque = 0.0
            return standby(angle, _episode_expiry(cfg, end - t))
        begin = self._episode_begin
        nominal = self.profile_torque(t, det, hs, begin)
        torque = min(max(nominal, -bound), bound)
        # gains and targets blended over the same ramps (continuous commands)
        start = self._secondary_start(det, hs)
        peak = max(cfg.peak_torque, 1e-9)
        envelope = _clamp01(min(rate * (t - begin), rate * (end - t), bound) / peak)
        # |tau| of the whole impedance law (K, B terms included) stays within the body-mass
        # scale of ch. 6.6 (0.9 N m/kg x mass <= 90 N m), not just the feed-forward
        limit = cfg.peak_torque
        flex_target = angle + cfg.primary_flexion_offset
        if t < start:
            phase = AssistPhase.PRIMARY_FLEXION
            target = flex_target
            stiffness = cfg.primary_stiffness
        else:
            phase = AssistPhase.SECONDARY_EXTENSION
            if not math.isfinite(self._hold_angle):
                self._hold_angle = angle  # support the knee at the angle reached
            span = (cfg.primary_fraction + cfg.secondary_fraction) * cfg.peak_torque / rate
            s = _clamp01((t - max(start, begin)) / span) if span > 0.0 else 1.0
            target = (1.0 - s) * flex_target + s * self._hold_angle
            stiffness = (1.0 - s) * cfg.primary_stiffness + s * cfg.secondary_stiffness
        self._last_torque = torque
        return KneeAssist(
            mode=AssistMode.IMPEDANCE,
            assist_phase=phase,
            knee_angle_target=min(max(target, 0.0), KNEE_MAX_ANGLE),
            knee_velocity_target=0.0,
            stiffness=stiffness * envelope,
            damping=cfg.damping * envelope,
            feedforward_torque=min(max(torque, -limit), limit),
            torque_limit=limit,
            duration=_episode_expiry(cfg, end - t),
        )
