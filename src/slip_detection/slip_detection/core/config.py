"""Parameters of the slip detector: one table, typed configs, validation (no ROS here).

The node declares one ROS parameter per :data:`PARAMETERS` entry (with its description and
range) and hands the values to :func:`validate_values` and :meth:`DetectorConfig.from_values`.
Units are SI inside; the table states degrees only where the seed does, with a ``_deg``
suffix (``_deg_s`` for deg/s, ``_deg_s2`` for deg/s^2), converted once here.

Segment geometry comes from the shared subject profile (``config/subject.yaml``, keys
``subject.*``); the 2-link model of Fig. 5.2(a) is built from it by :func:`leg_geometry`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from slip_detection.core.errors import SlipConfigError

ParamValue = float | int | bool


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One parameter: name, default, description and inclusive range (None = unbounded)."""

    name: str
    default: ParamValue
    description: str
    lo: float | None = None
    hi: float | None = None


_SUBJECT = [
    ParamSpec("subject.mass", 75.0, "[kg] body mass", 20.0, 250.0),
    ParamSpec("subject.thigh_length", 0.429, "[m] hip to knee (L_2 of Fig. 5.2)", 0.2, 0.8),
    ParamSpec("subject.shank_length", 0.4305, "[m] knee to ankle", 0.2, 0.8),
    ParamSpec("subject.shank_mass", 3.4875, "[kg] one shank", 0.5, 20.0),
    ParamSpec("subject.shank_com_from_knee", 0.1864, "[m] shank COM below the knee", 0.0, 0.8),
    ParamSpec("subject.foot_mass", 1.0875, "[kg] one foot", 0.1, 10.0),
    ParamSpec("subject.ankle_height", 0.0683, "[m] ankle above the sole", 0.0, 0.2),
    ParamSpec("subject.heel_to_ankle", 0.05, "[m] back of the heel to the ankle", 0.0, 0.2),
    ParamSpec("subject.imu_thigh_proximal_from_hip", 0.08, "[m] I_t1 below the hip", 0.0, 0.8),
    ParamSpec("subject.imu_thigh_distal_from_hip", 0.33, "[m] I_t2 below the hip", 0.0, 0.8),
    ParamSpec("subject.imu_shank_proximal_from_knee", 0.08, "[m] I_s1 below the knee", 0.0, 0.8),
    ParamSpec("subject.imu_shank_distal_from_knee", 0.33, "[m] I_s2 below the knee", 0.0, 0.8),
    ParamSpec("subject.imu_heel_from_heel", 0.03, "[m] I_h forward of the heel", 0.0, 0.3),
    ParamSpec("subject.imu_heel_height", 0.04, "[m] I_h above the sole", 0.0, 0.2),
]

_DETECTOR = [
    ParamSpec("sample_rate_hz", 1000.0, "[Hz] nominal LegImu rate (filter design)", 20.0, 5000.0),
    ParamSpec("max_gap", 0.05, "[s] a larger stamp gap resets the detector", 0.001, 10.0),
    ParamSpec("tilt_time_constant", 3.0, "[s] tilt filter: low-pass of the world specific force",
              0.05, 60.0),
    # gait events (ch. 5.4.2, 5.5.3)
    ParamSpec("events.swing_rate_threshold_deg_s", 100.0,
              "[deg/s] shank rate below minus this marks swing (arms heel-strike search)",
              5.0, 2000.0),
    ParamSpec("events.heel_strike_min_rate_deg_s", -60.0,
              "[deg/s] the first shank-rate peak after swing must reach this", -1000.0, 1000.0),
    ParamSpec("events.heel_strike_debounce", 0.012,
              "[s] a peak counts once it stays the maximum this long", 0.0, 0.1),
    ParamSpec("events.heel_rate_jump_deg_s", 143.0,
              "[deg/s] foot slap: a heel-rate change this large within jump_window is a heel "
              "strike (0 = off, seed: shank-rate peak only)", 0.0, 5000.0),
    ParamSpec("events.impact_jerk", 0.0,
              "[m/s^3] heel impact: a heel specific-force change faster than this is a heel "
              "strike (0 = off, seed: shank-rate peak only)", 0.0, 1.0e7),
    ParamSpec("events.touchdown_window", 0.05,
              "[s] an impact this soon after a shank-peak heel strike re-anchors the stance "
              "(EKF start, blanking) at the touchdown", 0.0, 0.3),
    ParamSpec("events.jump_window", 0.005, "[s] window of the foot-slap test", 0.0005, 0.05),
    ParamSpec("events.min_swing_time", 0.15,
              "[s] the foot-slap test starts this long after swing onset", 0.0, 1.0),
    ParamSpec("events.refractory_time", 0.35, "[s] no new heel strike sooner", 0.05, 2.0),
    ParamSpec("events.min_stride_time", 0.6, "[s] shortest plausible stride", 0.1, 5.0),
    ParamSpec("events.max_stride_time", 2.5,
              "[s] a longer stride starts a new walking bout (stride_time NaN)", 0.2, 30.0),
    ParamSpec("events.theta_sh_deg", 22.0, "[deg] shank rotation from heel strike (theta_Sh^thr)",
              1.0, 90.0),
    ParamSpec("events.theta_he_deg", 3.0, "[deg] heel rotation for heel off (theta_He^thr)",
              0.1, 45.0),
    ParamSpec("events.max_stance_time", 1.5, "[s] a stance ends after this without heel off",
              0.2, 10.0),
    # slip indicator (5.12), (5.13)
    ParamSpec("indicator.beta", math.e, "[-] base beta of (5.12)", 1.0001, 100.0),
    ParamSpec("indicator.gamma_deg_s2", -377.0, "[deg/s^2] offset gamma of (5.12)",
              -1.0e5, 1.0e5),
    ParamSpec("indicator.slip_threshold", 1.57, "[m/s^2] threshold S_s on S_I", 1.0e-6, 1.0e4),
    ParamSpec("indicator.cutoff_hz", 20.0,
              "[Hz] causal 2nd-order low-pass on a_hx and a_t1y (0 = off)", 0.0, 500.0),
    ParamSpec("indicator.median_window", 0.0,
              "[s] running median on a_hx and a_t1y before the low-pass (impact spikes)",
              0.0, 0.1),
    ParamSpec("indicator.gravity_compensation", False,
              "remove g*sin(tilt) from a_t1y and a_hx in (5.13) (False = seed form)"),
    ParamSpec("indicator.blanking_time", 0.0,
              "[s] no slip test this long after heel strike (impact transient; 0 = seed)",
              0.0, 0.2),
    ParamSpec("indicator.saturation", 1.0e6, "[m/s^2] |S_I| is saturated here", 1.0, 1.0e300),
    # EKF slide rule (extension): a sustained forward slide in the EKF estimate (5.5)
    ParamSpec("indicator.slide_distance", 0.0,
              "[m] EKF slide rule: also detect once x_s >= this with xdot_s >= slide_speed "
              "(0 = off, the seed's S_I test alone)", 0.0, 0.5),
    ParamSpec("indicator.slide_speed", 0.2,
              "[m/s] EKF slide rule: minimum heel slip velocity xdot_s", 0.0, 5.0),
    ParamSpec("indicator.slide_time", 0.01,
              "[s] EKF slide rule: the slide must hold this long", 0.0, 0.2),
    ParamSpec("indicator.slide_window", 0.3,
              "[s] EKF slide rule: tested up to this long after heel strike", 0.0, 2.0),
    # EKF (5.5)-(5.11)
    ParamSpec("ekf.foot_link", True,
              "add the heel-to-ankle vector rotated by the heel gyro to (5.9), (5.10)"),
    ParamSpec("ekf.hold_time", 0.4, "[s] EKF kept this long after a detection", 0.0, 5.0),
    ParamSpec("ekf.q_x", 1.0e-3, "[m/sqrt(s)] process noise of x_s", 1e-9, 10.0),
    ParamSpec("ekf.q_xdot", 0.5, "[m/s/sqrt(s)] process noise of xdot_s", 1e-9, 100.0),
    ParamSpec("ekf.q_angle", 0.02, "[rad/sqrt(s)] process noise of q1, q2", 1e-9, 10.0),
    ParamSpec("ekf.r_accel", 10.0, "[m/s^2] std of y1 = a_hx vs f_s (5.8)", 1e-6, 1000.0),
    ParamSpec("ekf.r_velocity", 0.08, "[m/s] std of the velocity constraint (5.9)", 1e-6, 100.0),
    ParamSpec("ekf.r_position", 0.004, "[m] std of the position constraint (5.10)", 1e-6, 10.0),
    ParamSpec("ekf.p0_xdot", 0.3, "[m/s] initial std of xdot_s at heel strike", 1e-6, 100.0),
    ParamSpec("ekf.p0_angle_deg", 5.0, "[deg] initial std of q1, q2 at heel strike", 1e-3, 90.0),
    ParamSpec("ekf.gate_chi2", 25.0, "[-] Mahalanobis gate on the 3-output innovation",
              1.0, 1.0e6),
    ParamSpec("ekf.gate_recovery_time", 0.02,
              "[s] after the gate rejected every update for this long the next one is applied "
              "(no lock-out on a diverged state; 0 = never)", 0.0, 5.0),
    ParamSpec("ekf.v_hip_default", 1.2, "[m/s] v_x^Hip before a non-slip stance was seen",
              0.0, 5.0),
    ParamSpec("ekf.v_hip_profile", False,
              "use the previous non-slip stance's (5.9) hip velocity as a profile over the time "
              "since heel strike instead of its mean (False = seed: constant v_x^Hip)"),
    ParamSpec("ekf.v_hip_profile_weight", 0.5,
              "[-] weight of the newest stance in the running hip-velocity profile", 0.0, 1.0),
    ParamSpec("ekf.v_hip_window", 0.0,
              "[s] average (5.9) over this much of the previous stance (0 = whole stance)",
              0.0, 5.0),
]

#: every parameter of the slip_detector node, in declaration order
PARAMETERS: tuple[ParamSpec, ...] = tuple(_SUBJECT + _DETECTOR)
_BY_NAME = {p.name: p for p in PARAMETERS}


@dataclass(frozen=True, slots=True)
class LegGeometry:
    """The 2-link model of Fig. 5.2(a) and the IMU placement of Fig. 5.2(b).

    Attributes:
        L1: [m] link 1 (from the heel contact C_l, or from the ankle with ``foot_link``).
        L2: [m] link 2, knee to hip (thigh).
        a1: [m] COM of link 1 from its lower end.
        M1: [kg] link 1 mass (shank and foot).
        M2: [kg] link 2 mass (thigh and the rest of the body, at the hip).
        d_s: [m] I_s1 to I_s2 along the shank.
        d_t: [m] I_t1 to I_t2 along the thigh.
        l_hh: [m] I_t1 to I_h with the leg straight (5.13).
        foot_x: [m] heel contact to ankle, along the foot (0 without ``foot_link``).
        foot_y: [m] heel contact to ankle, perpendicular to the sole (0 without ``foot_link``).
    """

    L1: float
    L2: float
    a1: float
    M1: float
    M2: float
    d_s: float
    d_t: float
    l_hh: float
    foot_x: float
    foot_y: float

    @property
    def M(self) -> float:  # noqa: N802 (seed notation)
        """Total mass M = M1 + M2 of (5.3)."""
        return self.M1 + self.M2

    @property
    def Ma(self) -> float:  # noqa: N802 (seed notation)
        """M_a = M1 a1 + L1 M2 of (5.3)."""
        return self.M1 * self.a1 + self.L1 * self.M2


@dataclass(frozen=True, slots=True)
class EventConfig:
    """Gait event thresholds (SI)."""

    swing_rate: float = math.radians(100.0)
    heel_strike_min_rate: float = math.radians(-60.0)
    debounce: float = 0.012
    heel_rate_jump: float = math.radians(143.0)
    jump_window: float = 0.005
    impact_jerk: float = 0.0
    touchdown_window: float = 0.05
    min_swing_time: float = 0.15
    refractory: float = 0.35
    min_stride: float = 0.6
    max_stride: float = 2.5
    theta_sh: float = math.radians(22.0)
    theta_he: float = math.radians(3.0)
    max_stance: float = 1.5


@dataclass(frozen=True, slots=True)
class IndicatorConfig:
    """Slip indicator (5.12): S_I = xddot_s / beta^((thetaddot_HH - gamma) in deg/s^2)."""

    beta: float = math.e
    gamma: float = math.radians(-377.0)  # [rad/s^2]
    slip_threshold: float = 1.57
    cutoff_hz: float = 20.0
    median_window: float = 0.0
    gravity_compensation: bool = False
    blanking_time: float = 0.0
    saturation: float = 1.0e6
    slide_distance: float = 0.0  # [m] EKF slide rule, 0 = off
    slide_speed: float = 0.2  # [m/s]
    slide_time: float = 0.01  # [s]
    slide_window: float = 0.3  # [s]

    @property
    def exponent_per_rad_s2(self) -> float:
        """ln(beta) per rad/s^2 of (thetaddot_HH - gamma), the exponent being in deg/s^2."""
        return math.log(self.beta) * 180.0 / math.pi


@dataclass(frozen=True, slots=True)
class EkfConfig:
    """EKF noise, gating and timing (SI)."""

    hold_time: float = 0.4
    q_x: float = 1.0e-3
    q_xdot: float = 0.5
    q_angle: float = 0.02
    r_accel: float = 10.0
    r_velocity: float = 0.08
    r_position: float = 0.004
    p0_xdot: float = 0.3
    p0_angle: float = math.radians(5.0)
    gate_chi2: float = 25.0
    gate_recovery_time: float = 0.02
    v_hip_default: float = 1.2
    v_hip_window: float = 0.0
    v_hip_profile: bool = False
    v_hip_profile_weight: float = 0.5


@dataclass(frozen=True, slots=True)
class DetectorConfig:
    """Everything one leg's slip detector needs."""

    geometry: LegGeometry
    events: EventConfig
    indicator: IndicatorConfig
    ekf: EkfConfig
    sample_rate_hz: float = 1000.0
    max_gap: float = 0.05
    tilt_time_constant: float = 3.0

    @staticmethod
    def from_values(values: Mapping[str, ParamValue]) -> DetectorConfig:
        """Build the config from parameter values (missing names take their defaults).

        Raises:
            SlipConfigError: a value is out of range or inconsistent (message says which).
        """
        merged = default_values()
        merged.update(values)
        err = validate_values(merged)
        if err is not None:
            raise SlipConfigError(err)
        v = {k: float(x) for k, x in merged.items()}
        foot_link = bool(merged["ekf.foot_link"])
        return DetectorConfig(
            geometry=leg_geometry(merged, foot_link=foot_link),
            events=EventConfig(
                swing_rate=math.radians(v["events.swing_rate_threshold_deg_s"]),
                heel_strike_min_rate=math.radians(v["events.heel_strike_min_rate_deg_s"]),
                debounce=v["events.heel_strike_debounce"],
                heel_rate_jump=math.radians(v["events.heel_rate_jump_deg_s"]),
                jump_window=v["events.jump_window"],
                impact_jerk=v["events.impact_jerk"],
                touchdown_window=v["events.touchdown_window"],
                min_swing_time=v["events.min_swing_time"],
                refractory=v["events.refractory_time"],
                min_stride=v["events.min_stride_time"],
                max_stride=v["events.max_stride_time"],
                theta_sh=math.radians(v["events.theta_sh_deg"]),
                theta_he=math.radians(v["events.theta_he_deg"]),
                max_stance=v["events.max_stance_time"],
            ),
            indicator=IndicatorConfig(
                beta=v["indicator.beta"],
                gamma=math.radians(v["indicator.gamma_deg_s2"]),
                slip_threshold=v["indicator.slip_threshold"],
                cutoff_hz=v["indicator.cutoff_hz"],
                median_window=v["indicator.median_window"],
                gravity_compensation=bool(merged["indicator.gravity_compensation"]),
                saturation=v["indicator.saturation"],
                blanking_time=v["indicator.blanking_time"],
                slide_distance=v["indicator.slide_distance"],
                slide_speed=v["indicator.slide_speed"],
                slide_time=v["indicator.slide_time"],
                slide_window=v["indicator.slide_window"],
            ),
            ekf=EkfConfig(
                hold_time=v["ekf.hold_time"],
                q_x=v["ekf.q_x"],
                q_xdot=v["ekf.q_xdot"],
                q_angle=v["ekf.q_angle"],
                r_accel=v["ekf.r_accel"],
                r_velocity=v["ekf.r_velocity"],
                r_position=v["ekf.r_position"],
                p0_xdot=v["ekf.p0_xdot"],
                p0_angle=math.radians(v["ekf.p0_angle_deg"]),
                gate_chi2=v["ekf.gate_chi2"],
                gate_recovery_time=v["ekf.gate_recovery_time"],
                v_hip_default=v["ekf.v_hip_default"],
                v_hip_window=v["ekf.v_hip_window"],
                v_hip_profile=bool(merged["ekf.v_hip_profile"]),
                v_hip_profile_weight=v["ekf.v_hip_profile_weight"],
            ),
            sample_rate_hz=v["sample_rate_hz"],
            max_gap=v["max_gap"],
            tilt_time_constant=v["tilt_time_constant"],
        )


def default_values() -> dict[str, ParamValue]:
    """Name -> default value of every parameter."""
    return {p.name: p.default for p in PARAMETERS}


def validate_values(values: Mapping[str, ParamValue]) -> str | None:
    """Check parameter values; return an error message saying what to fix, or None.

    Pure function, used by the node's set-parameters callback and by :class:`DetectorConfig`.
    Unknown names are ignored (the node only passes its own parameters).
    """
    for name, value in values.items():
        spec = _BY_NAME.get(name)
        if spec is None:
            continue
        if isinstance(spec.default, bool):
            if not isinstance(value, bool):
                return f"{name} must be a bool, got {value!r}"
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            return f"{name} must be a number, got {value!r}"
        if not math.isfinite(float(value)):
            return f"{name} must be finite, got {value!r}"
        if spec.lo is not None and value < spec.lo:
            return f"{name} = {value} is below its minimum {spec.lo}"
        if spec.hi is not None and value > spec.hi:
            return f"{name} = {value} is above its maximum {spec.hi}"
    merged = default_values()
    merged.update(values)
    v = {k: float(x) for k, x in merged.items() if not isinstance(x, bool)}
    if v["subject.imu_thigh_distal_from_hip"] <= v["subject.imu_thigh_proximal_from_hip"]:
        return "subject.imu_thigh_distal_from_hip must exceed imu_thigh_proximal_from_hip (d_t > 0)"
    if v["subject.imu_shank_distal_from_knee"] <= v["subject.imu_shank_proximal_from_knee"]:
        return (
            "subject.imu_shank_distal_from_knee must exceed imu_shank_proximal_from_knee (d_s > 0)"
        )
    if v["subject.imu_thigh_distal_from_hip"] > v["subject.thigh_length"]:
        return "subject.imu_thigh_distal_from_hip lies beyond the knee: check thigh_length"
    if v["subject.imu_shank_distal_from_knee"] > v["subject.shank_length"]:
        return "subject.imu_shank_distal_from_knee lies beyond the ankle: check shank_length"
    if v["subject.mass"] <= v["subject.shank_mass"] + v["subject.foot_mass"]:
        return "subject.mass must exceed shank_mass + foot_mass"
    if v["events.min_stride_time"] >= v["events.max_stride_time"]:
        return "events.min_stride_time must be below events.max_stride_time"
    if v["events.refractory_time"] > v["events.min_stride_time"]:
        return "events.refractory_time must not exceed events.min_stride_time"
    if v["indicator.cutoff_hz"] >= 0.45 * v["sample_rate_hz"]:
        return "indicator.cutoff_hz must stay below 0.45 * sample_rate_hz (or be 0 = off)"
    if v["max_gap"] < 1.5 / v["sample_rate_hz"]:
        return "max_gap must be at least 1.5 sample periods (1.5 / sample_rate_hz)"
    if v["indicator.slide_distance"] > 0.0 and (
            v["indicator.slide_window"] <= v["indicator.blanking_time"]):
        return ("indicator.slide_window must exceed indicator.blanking_time when the EKF slide "
                "rule is on (indicator.slide_distance > 0)")
    return None


def leg_geometry(values: Mapping[str, ParamValue], *, foot_link: bool) -> LegGeometry:
    """Build the 2-link model of Fig. 5.2 from the subject profile.

    Link 1 is the shank with the foot (seed: locked ankle). With ``foot_link`` it starts at
    the ankle (L1 = shank length) and the heel-to-ankle vector of the foot, rotated by the
    integrated heel gyro, is added to the kinematic outputs (5.9), (5.10); without it, it
    starts at the heel contact (L1 = heel-to-knee distance), as in the seed.
    M2 is the rest of the body, concentrated at the hip (seed: "close to the COM").
    a1 places the shank COM and a foot COM at half the ankle height on link 1.
    l_HH is the I_t1-to-I_h distance with the leg straight and the foot flat.
    """
    g = {k: float(values[k]) for k in values if k.startswith("subject.")}
    shank = g["subject.shank_length"]
    ankle_h = g["subject.ankle_height"]
    heel_ankle = g["subject.heel_to_ankle"]
    m_shank = g["subject.shank_mass"]
    m_foot = g["subject.foot_mass"]
    M1 = m_shank + m_foot
    M2 = g["subject.mass"] - M1
    shank_com_from_ankle = shank - g["subject.shank_com_from_knee"]
    if foot_link:
        L1 = shank
        a1 = (m_shank * shank_com_from_ankle - m_foot * 0.5 * ankle_h) / M1
        foot_x, foot_y = heel_ankle, ankle_h
    else:
        L1 = math.hypot(heel_ankle, shank + ankle_h)
        a1 = (m_shank * (shank_com_from_ankle + ankle_h) + m_foot * 0.5 * ankle_h) / M1
        foot_x, foot_y = 0.0, 0.0
    thigh = g["subject.thigh_length"]
    # I_t1 above the sole, straight leg: (thigh - t1_from_hip) + shank + ankle height - I_h height
    vertical = (thigh - g["subject.imu_thigh_proximal_from_hip"]) + shank + ankle_h
    vertical -= g["subject.imu_heel_height"]
    horizontal = heel_ankle - g["subject.imu_heel_from_heel"]
    return LegGeometry(
        L1=L1,
        L2=thigh,
        a1=a1,
        M1=M1,
        M2=M2,
        d_s=g["subject.imu_shank_distal_from_knee"] - g["subject.imu_shank_proximal_from_knee"],
        d_t=g["subject.imu_thigh_distal_from_hip"] - g["subject.imu_thigh_proximal_from_hip"],
        l_hh=math.hypot(vertical, horizontal),
        foot_x=foot_x,
        foot_y=foot_y,
    )
