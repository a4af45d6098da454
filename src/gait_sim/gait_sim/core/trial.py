"""One simulated trial: walker + floor + slip patch + sensors + ground truth, at a sample rate.

Everything here is numpy; :mod:`gait_sim.bag_output` turns the frames into ROS messages.
A slip trial places a slippery patch under one chosen heel strike: when the chosen leg
toes off for the ``step``-th time, the patch [x_heel,other + 0.3 m, + length] is laid ahead
of the other (stance) foot, so only the chosen leg's next heel strike lands on it (the patch
is static from then on and recorded in the metadata).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gait_sim.core.anthropometrics import Subject
from gait_sim.core.contact import ContactParams, Floor, FloorPatch
from gait_sim.core.controller import GaitParams
from gait_sim.core.errors import ConfigError
from gait_sim.core.foot import make_sole
from gait_sim.core.ground_truth import Event, FootTruth, TruthParams, TruthTracker
from gait_sim.core.multibody import FOOT, HAT, JOINT_NAMES, SHANK, THIGH
from gait_sim.core.sensors import (
    DEFAULT_AXES,
    IMU_NAMES,
    ImuArray,
    ImuNoise,
    ImuSensor,
    ShoeSensorLayout,
    mounting_matrix,
)
from gait_sim.core.walker import Walker

Array = NDArray[np.float64]
SIDES = ("left", "right")

DEFAULT_SHOE: dict[str, Any] = {
    "length": 0.27,
    "contour_x": [0.0, 0.01, 0.04, 0.08, 0.13, 0.18, 0.22, 0.25, 0.265, 0.27, 0.262, 0.24,
                  0.2, 0.15, 0.1, 0.06, 0.03, 0.008],
    "contour_y": [0.0, -0.025, -0.035, -0.036, -0.04, -0.046, -0.048, -0.04, -0.022, 0.0,
                  0.025, 0.043, 0.05, 0.044, 0.036, 0.036, 0.032, 0.02],
    "pressure_rows_x": [0.02, 0.05, 0.08, 0.11, 0.14, 0.17, 0.205, 0.24],
    "pressure_cols_y": [-0.027, -0.009, 0.009, 0.027],
    "pressure_cell_area": 0.0002,
    "heel_sensor_position": [0.045, 0.0, 0.015],
    "forefoot_sensor_position": [0.195, 0.0, 0.015],
}


@dataclass(frozen=True)
class SlipConfig:
    """A slippery patch under one heel strike of ``side``."""

    side: str = "left"
    step: int = 3                    # which toe-off of ``side`` lays the patch (1-based)
    mu_static: float = 0.08
    mu_dynamic: float = 0.05
    length: float = 0.8              # [m]
    offset: float = 0.45             # [m] patch start ahead of the other foot's heel


@dataclass(frozen=True)
class SensorNoise:
    """Shoe sensor errors (IMU errors in :class:`ImuNoise`)."""

    force: float = 1.0               # [N] white noise std
    moment: float = 0.05             # [N m]
    pressure: float = 300.0          # [Pa]


@dataclass
class TrialConfig:
    """Everything that defines a trial (all of it goes into the bag metadata)."""

    speed: float = 1.2
    duration: float = 8.0
    rate: float = 1000.0
    seed: int = 0
    dt: float = 0.001
    floor_mu_static: float = 1.05
    floor_mu_dynamic: float = 0.75
    slip: SlipConfig | None = None
    reaction_delay: float = 0.2
    reaction_gain: float = 1.0
    harness_max_force: float = 60.0
    imu_noise: ImuNoise = field(default_factory=ImuNoise)
    shoe_noise: SensorNoise = field(default_factory=SensorNoise)
    noisy: bool = True
    stop_after_fall: float = 0.5
    post_slip_duration: float = 2.0   # [s] a slip trial ends this long after the first slip
    truth_rate: float = 0.0           # [Hz] ground-truth slip/contact/body rate (0: = rate)
    subject: Subject = field(default_factory=Subject)
    subject_name: str = "default"
    shoe: dict[str, Any] = field(default_factory=lambda: dict(DEFAULT_SHOE))
    axes: dict[str, dict[str, tuple[str, str, str]]] = field(
        default_factory=lambda: {s: dict(a) for s, a in DEFAULT_AXES.items()})
    misalignment_rpy: dict[str, Array] | None = None

    def validate(self) -> str | None:
        """Return an error message for an out-of-range value, else None."""
        if not 0.8 <= self.speed <= 1.8:
            return f"speed {self.speed} m/s outside 0.8..1.8"
        if not 0.5 <= self.duration <= 600.0:
            return f"duration {self.duration} s outside 0.5..600"
        if not 100.0 <= self.rate <= 1000.0:
            return f"rate {self.rate} Hz outside 100..1000"
        steps = 1.0 / (self.rate * self.dt)
        if abs(steps - round(steps)) > 1e-6:
            return f"rate {self.rate} Hz must divide the physics rate {1.0 / self.dt:.0f} Hz"
        if self.truth_rate:
            ratio = self.rate / self.truth_rate
            if self.truth_rate > self.rate or abs(ratio - round(ratio)) > 1e-6:
                return f"truth_rate {self.truth_rate} Hz must divide rate {self.rate} Hz"
        if self.slip is not None:
            if self.slip.side not in SIDES:
                return f"slip side {self.slip.side!r} must be left or right"
            if not 0.0 < self.slip.mu_dynamic <= self.slip.mu_static:
                return "slip patch needs 0 < mu_dynamic <= mu_static"
            if self.slip.step < 1:
                return "slip step must be >= 1"
        if not 0.0 <= self.reaction_delay <= 2.0:
            return f"reaction_delay {self.reaction_delay} s outside 0..2"
        return self.subject.validate()

    def metadata(self) -> dict[str, str]:
        """Flat string metadata of the generator parameters."""
        d = asdict(self)
        out: dict[str, str] = {}
        for k, v in d.items():
            if k in ("subject", "imu_noise", "shoe_noise", "slip") and isinstance(v, dict):
                for kk, vv in v.items():
                    out[f"{k}.{kk}"] = repr(vv)
            elif k in ("slip",) and v is None:
                out["slip"] = "none"
            elif k in ("shoe", "axes", "misalignment_rpy"):
                continue
            else:
                out[k] = repr(v)
        return out


@dataclass
class ImuFrame:
    """All IMU readings of one sample."""

    stamps: Array        # (10,) jittered stamps
    keep: NDArray[np.bool_]  # (10,) False = dropped sample
    accel: Array         # (10, 3) specific force, sensor frame
    gyro: Array          # (10, 3)


@dataclass
class Frame:
    """One output sample (sensor rate)."""

    t: float
    imu: ImuFrame
    imu_keys: list[tuple[str, str]]
    wrench: dict[str, tuple[Array, Array]]       # side -> (heel, forefoot) [Fx..Mz]
    pressure: dict[str, Array]
    feet: dict[str, FootTruth]
    phase: int
    com: Array
    com_vel: Array
    zmp_x: float
    joint_angles: Array
    joint_velocities: Array
    events: list[Event]
    segment_angles: dict[str, float]


@dataclass
class TrialSummary:
    """What happened in a trial."""

    duration: float = 0.0
    steps: dict[str, int] = field(default_factory=lambda: {"left": 0, "right": 0})
    fell: bool = False
    fall_time: float = -1.0
    slips: list[dict[str, float | str | bool]] = field(default_factory=list)
    patch: tuple[float, float] | None = None
    double_stance_fraction: float = 0.0
    mean_speed: float = 0.0
    max_heel_slip_normal: float = 0.0
    harness_rms: float = 0.0
    outcome: str = ""                 # normal | no_slip | recovered | fall


class Trial:
    """Runs a :class:`TrialConfig` and yields :class:`Frame` objects at the sample rate."""

    def __init__(self, cfg: TrialConfig) -> None:
        err = cfg.validate()
        if err:
            raise ConfigError(err)
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)
        subj = cfg.subject
        shoe = cfg.shoe
        self.sole = make_sole(subj, float(shoe["length"]), list(shoe["pressure_rows_x"]))
        self.floor = Floor(cfg.floor_mu_static, cfg.floor_mu_dynamic, [])
        gait = GaitParams(speed=cfg.speed, reaction_delay=cfg.reaction_delay,
                          reaction_gain=cfg.reaction_gain,
                          harness_max_force=cfg.harness_max_force)
        self.walker = Walker(subj, self.sole, self.floor, gait, ContactParams(), cfg.dt)
        self.layout = ShoeSensorLayout.from_geometry(shoe, self.sole.shoe_x)
        split = 0.5 * (self.layout.heel_sensor[0] + self.layout.forefoot_sensor[0])
        self.truth = TruthTracker(TruthParams(), split)
        self.imu_keys: list[tuple[str, str]] = []
        sensors: list[ImuSensor] = []
        for side in SIDES:
            for name in IMU_NAMES:
                link, local = self._imu_point(side, name)
                sensors.append(ImuSensor(name=name, side=side, link=link, local=local,
                                         frame=mounting_matrix(cfg.axes[side][name])))
                self.imu_keys.append((side, name))
        self.imus = ImuArray(sensors, cfg.imu_noise, self.rng, cfg.misalignment_rpy)
        self.imu_points = self.walker.biped.point_set([s.link for s in sensors],
                                                      np.array([s.local for s in sensors]))
        self.imu_links = np.array([s.link for s in sensors])
        self.summary = TrialSummary()
        self._toe_offs = {"left": 0, "right": 0}

    def _imu_point(self, side: str, name: str) -> tuple[int, Array]:
        s = self.cfg.subject
        if name == "thigh_proximal":
            return THIGH[side], np.array([0.0, -s.imu_thigh_proximal_from_hip])
        if name == "thigh_distal":
            return THIGH[side], np.array([0.0, -s.imu_thigh_distal_from_hip])
        if name == "shank_proximal":
            return SHANK[side], np.array([0.0, -s.imu_shank_proximal_from_knee])
        if name == "shank_distal":
            return SHANK[side], np.array([0.0, -s.imu_shank_distal_from_knee])
        local = self.sole.shoe_to_local(np.array([s.imu_heel_from_heel, s.imu_heel_height]))
        return FOOT[side], local

    def _lay_patch(self, side: str) -> None:
        slip = self.cfg.slip
        if slip is None or side != slip.side or self.summary.patch is not None:
            return
        self._toe_offs[side] += 1
        if self._toe_offs[side] != slip.step:
            return
        other = "right" if side == "left" else "left"
        w = self.walker
        c, s = w.biped.trig(w.integrator.q)
        pos = w.integrator.sole_points.evaluate(c, s, w.integrator.q, w.integrator.v).pos
        heel_x = float(pos[0 if other == "left" else w.n, 0])
        x0 = heel_x + slip.offset
        patch = FloorPatch(x0, x0 + slip.length, slip.mu_static, slip.mu_dynamic)
        err = patch.validate()
        if err:
            raise ConfigError(err)
        self.floor.patches.append(patch)
        self.summary.patch = (x0, x0 + slip.length)

    def run(self) -> Iterator[Frame]:
        """Simulate the trial, yielding one frame per output sample."""
        cfg = self.cfg
        w = self.walker
        n = w.n
        every = round(1.0 / (cfg.rate * cfg.dt))
        n_steps = round(cfg.duration / cfg.dt)
        period = every * cfg.dt
        events: list[Event] = []
        ds_count = 0
        first_slip = -1.0
        speed_x0 = float(w.integrator.q[0])
        harness_sq = 0.0
        leg = cfg.subject.leg_length
        sole_x, sole_z = self.sole.shoe_x, self.sole.shoe_z
        zeros_n = np.zeros(n)
        for k in range(n_steps):
            step = w.step()
            t = step.t   # start of the step: its state, its forces, its acceleration
            res = step.result
            q, v = w.integrator.q, w.integrator.v
            harness_sq += w.harness_force**2
            for side, kind in step.events:
                if kind == "toe_off":
                    self._lay_patch(side)
            shoe_forces = {}
            for i, side in enumerate(SIDES):
                sl = slice(i * n, (i + 1) * n)
                heel_z = float(res.sole.pos[i * n, 1])
                foot_truth = self.truth.feet[side]
                if not foot_truth.in_contact and not res.contact.in_contact[sl].any():
                    # swing: nothing touches, nothing to integrate (fast path)
                    shoe_forces[side] = (zeros_n, zeros_n)
                    foot_truth.y_s = heel_z
                    continue
                th_f = float(res.q[2 + FOOT[side]])
                cf, sf = math.cos(th_f), math.sin(th_f)
                F = res.applied[sl]
                fx_shoe = F[:, 0] * cf - F[:, 1] * sf
                fz_shoe = F[:, 0] * sf + F[:, 1] * cf
                shoe_forces[side] = (fx_shoe, fz_shoe)
                loaded = fz_shoe > 1.0
                idx = int(np.argmax(fz_shoe)) if loaded.any() else 0
                mu_s = float(res.contact.mu_static[sl][idx])
                mu_d = float(res.contact.mu_dynamic[sl][idx])
                events += self.truth.update_foot(side, t, cfg.dt, sole_x, sole_z, fx_shoe,
                                                 fz_shoe, res.sole.vel[sl, 0], heel_z, mu_s,
                                                 mu_d, floor_force=(float(F[:, 0].sum()),
                                                                    float(F[:, 1].sum())))
                w.slipping[side] = self.truth.feet[side].slipping
            phase = self.truth.update_phase(t, float(q[1]), float(q[2 + HAT]), leg)
            if all(self.truth.feet[s].in_contact for s in SIDES):
                ds_count += 1
            if k % every == 0:
                yield self._frame(t, res, q, v, events, phase, period, shoe_forces)
                events = []
            if self.truth.fallen_at >= 0.0 and t - self.truth.fallen_at >= cfg.stop_after_fall:
                break
            if cfg.slip is not None and first_slip < 0.0 and (
                    self.truth.slip_log or any(f.slipping for f in self.truth.feet.values())):
                first_slip = t
                w.harness_released = True
            if first_slip >= 0.0 and t - first_slip >= cfg.post_slip_duration:
                break
        s = self.summary
        s.duration = t + cfg.dt
        s.fell = self.truth.fallen_at >= 0.0
        s.fall_time = self.truth.fallen_at
        s.slips = list(self.truth.slip_log)
        if cfg.slip is None:
            s.outcome = "fall" if s.fell else "normal"
        elif not s.slips and not any(f.slipping for f in self.truth.feet.values()):
            s.outcome = "fall" if s.fell else "no_slip"
        else:
            s.outcome = "fall" if s.fell else "recovered"
        s.double_stance_fraction = ds_count / max(k + 1, 1)
        s.mean_speed = (float(w.integrator.q[0]) - speed_x0) / max(t, 1e-9)
        s.harness_rms = math.sqrt(harness_sq / max(k + 1, 1))

    def _frame(self, t: float, res: Any, q: Array, v: Array, events: list[Event], phase: int,
               period: float, shoe_forces: dict[str, tuple[Array, Array]]) -> Frame:
        cfg = self.cfg
        w = self.walker
        n = w.n
        c, s = w.biped.trig(res.q)
        pk = self.imu_points.evaluate(c, s, res.q, res.v)
        acc = pk.acceleration(res.accel)
        theta = res.q[2 + self.imu_links]
        omega = res.v[2 + self.imu_links]
        q, v = res.q, res.v
        f, g = self.imus.read(theta, omega, acc, period, cfg.noisy)
        stamps, keep = self.imus.stamps(t) if cfg.noisy else (np.full(10, t), np.ones(10, bool))
        wrench: dict[str, tuple[Array, Array]] = {}
        pressure: dict[str, Array] = {}
        zmp_num = 0.0
        zmp_den = 0.0
        nz = cfg.shoe_noise
        for i, side in enumerate(SIDES):
            sl = slice(i * n, (i + 1) * n)
            F = res.applied[sl]
            fx_shoe, fz_shoe = shoe_forces[side]
            heel, fore = self.layout.wrenches(self.sole.shoe_x, self.sole.shoe_z, fx_shoe,
                                              fz_shoe)
            p = self.layout.pressure(fz_shoe)
            if cfg.noisy:
                for wr in (heel, fore):
                    wr[:3] += self.rng.normal(0.0, nz.force, 3)
                    wr[3:] += self.rng.normal(0.0, nz.moment, 3)
                p = np.maximum(p + self.rng.normal(0.0, nz.pressure, p.shape), 0.0)
            wrench[side] = (heel, fore)
            pressure[side] = p
            zmp_num += float(F[:, 1] @ res.sole.pos[sl, 0])
            zmp_den += float(F[:, 1].sum())
        com, com_vel = w.last_prep.com, w.last_prep.com_vel
        feet = {side: FootTruth(**{k: getattr(ft, k) for k in (
            "in_contact", "slipping", "slip_onset", "x_s", "xdot_s", "y_s", "mu_static",
            "mu_dynamic", "normal_force", "friction_force")}, cop=ft.cop.copy())
            for side, ft in self.truth.feet.items()}
        seg = {name: float(q[2 + idx]) for name, idx in (
            ("hat", HAT), ("left_thigh", THIGH["left"]), ("left_shank", SHANK["left"]),
            ("left_foot", FOOT["left"]), ("right_thigh", THIGH["right"]),
            ("right_shank", SHANK["right"]), ("right_foot", FOOT["right"]))}
        return Frame(t=t, imu=ImuFrame(stamps=stamps, keep=keep, accel=f, gyro=g),
                     imu_keys=self.imu_keys, wrench=wrench, pressure=pressure, feet=feet,
                     phase=phase, com=com, com_vel=com_vel,
                     zmp_x=zmp_num / zmp_den if zmp_den > 1.0 else math.nan,
                     joint_angles=w.biped.joint_angles(q),
                     joint_velocities=w.biped.B @ v, events=list(events),
                     segment_angles=seg)


__all__ = ["JOINT_NAMES", "Frame", "SlipConfig", "Trial", "TrialConfig", "TrialSummary"]
