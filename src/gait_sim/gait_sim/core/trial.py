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
from dataclasses import asdict, dataclass, field, fields
from typing import Any, cast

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


# foot length of config/subject.yaml (1.75 m, Winter 0.152 H), the foot the 0.27 m shoe of
# config/shoe_geometry.yaml fits
REFERENCE_FOOT_LENGTH = 0.266
_SHOE_LENGTHS = ("length", "contour_x", "contour_y", "pressure_rows_x", "pressure_cols_y",
                 "heel_sensor_position", "forefoot_sensor_position")


def fitted_shoe(shoe: dict[str, Any], subject: Subject,
                reference_foot_length: float = REFERENCE_FOOT_LENGTH) -> dict[str, Any]:
    """The shoe geometry scaled to the subject's foot (a shoe that fits, issue 3 session 6b).

    Every length of the shoe (outline, pressure rows/columns, sensor positions) is scaled by
    ``k = subject.foot_length / reference_foot_length``, the cell area by k². The shared shoe
    of config/shoe_geometry.yaml is a 0.27 m shoe for the 1.75 m subject; worn by 1.55 m /
    50 kg (foot 0.236 m) its toe reaches 16 % further past the ankle per leg length and the
    swing foot scuffs the floor every stride at 1.3-1.5 m/s (docs/gait_sim.md). k = 1 for
    config/subject.yaml: the benchmark trials are unchanged.
    """
    k = float(subject.foot_length) / reference_foot_length
    if not 0.6 <= k <= 1.5:
        raise ConfigError(f"foot length {subject.foot_length} m gives a shoe scale {k:.2f} "
                          "outside 0.6..1.5 of the reference shoe")
    out = dict(shoe)
    for key in _SHOE_LENGTHS:
        if key not in out:
            continue
        v = out[key]
        out[key] = (float(v) * k if isinstance(v, (int, float))
                    else [float(x) * k for x in v])
    if "pressure_cell_area" in out:
        out["pressure_cell_area"] = float(out["pressure_cell_area"]) * k * k
    return out


# GaitParams fields a TrialConfig sets itself (not overridable through TrialConfig.gait)
_GAIT_FROM_TRIAL = ("speed", "reaction_delay", "reaction_gain", "harness_max_force")


def gait_override_error(gait: dict[str, float]) -> str | None:
    """Error message for a bad ``TrialConfig.gait`` override dict, else None."""
    known = {f.name for f in fields(GaitParams)} - set(_GAIT_FROM_TRIAL)
    bad = sorted(set(gait) - known)
    if bad:
        return (f"unknown gait parameter(s) {bad} (the trial's own keys "
                f"{list(_GAIT_FROM_TRIAL)} are set at the top level)")
    for key, value in gait.items():
        if not math.isfinite(float(value)):
            return f"gait.{key} = {value} is not finite"
    rate = float(gait.get("preswing_phase_rate", 1.0))
    if not 0.5 <= rate <= 1.0:
        return f"gait.preswing_phase_rate {rate} outside 0.5..1"
    toe_off = float(gait.get("toe_off_phase", 0.64))
    if not toe_off <= 0.75:
        return f"gait.toe_off_phase {toe_off} above 0.75"
    # the double-stance weight-transfer law (GaitParams.ds_transfer) and the retraction start
    ranges = {"ds_transfer": (0.0, 0.3), "ds_transfer_gain": (0.0, 5.0),
              "ds_transfer_ki": (0.0, 5000.0), "ds_transfer_shape": (0.1, 5.0),
              "ds_transfer_plateau": (0.05, 1.0), "ds_transfer_bw": (0.0, 1.0),
              "ds_transfer_knee": (-1.0, 1.0), "retraction_start": (0.6, 0.95)}
    for key, (lo, hi) in ranges.items():
        if key in gait and not lo <= float(gait[key]) <= hi:
            return f"gait.{key} {gait[key]} outside {lo}..{hi}"
    return None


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
    gait: dict[str, float] = field(default_factory=dict)  # GaitParams overrides (controller
    # gains / timing, e.g. preswing_phase_rate); empty: the defaults (and no metadata keys)
    shoe: dict[str, Any] = field(default_factory=lambda: dict(DEFAULT_SHOE))
    fit_shoe: bool = False            # scale ``shoe`` to the subject's foot (fitted_shoe); the
    # pressure cells and F/T sensors then sit at scaled shoe-frame positions, so a consumer
    # needs a matching shoe file. Recorded in the metadata only when True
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
        err = gait_override_error(self.gait)
        if err:
            return err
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
            elif k == "fit_shoe":
                if v:
                    out["fit_shoe"] = "True"
                    out["shoe.length"] = repr(float(fitted_shoe(self.shoe,
                                                                self.subject)["length"]))
            elif k == "gait":
                # only overrides are recorded (the default trial's metadata is unchanged)
                for kk, vv in sorted(v.items()):
                    out[f"gait.{kk}"] = repr(vv)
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

    def __init__(self, cfg: TrialConfig, compiled: bool | None = None) -> None:
        """Set up a trial; ``compiled`` selects the step kernels (None: the default, numba)."""
        err = cfg.validate()
        if err:
            raise ConfigError(err)
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)
        subj = cfg.subject
        shoe = fitted_shoe(cfg.shoe, subj) if cfg.fit_shoe else cfg.shoe
        self.sole = make_sole(subj, float(shoe["length"]), list(shoe["pressure_rows_x"]))
        self.floor = Floor(cfg.floor_mu_static, cfg.floor_mu_dynamic, [])
        gait = GaitParams(speed=cfg.speed, reaction_delay=cfg.reaction_delay,
                          reaction_gain=cfg.reaction_gain,
                          harness_max_force=cfg.harness_max_force,
                          **cast(dict[str, Any], cfg.gait))
        self.walker = Walker(subj, self.sole, self.floor, gait, ContactParams(), cfg.dt,
                             compiled=compiled)
        self.layout = ShoeSensorLayout.from_geometry(shoe, self.sole.shoe_x)
        split = 0.5 * (self.layout.heel_sensor[0] + self.layout.forefoot_sensor[0])
        self.truth = TruthTracker(TruthParams(), split)
        self.walker.integrator.set_heel_split(split)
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
        # shoe sensor noise: one stream per source (force, moment, pressure), so the values
        # do not depend on how the samples are blocked
        self._shoe_rng = self.rng.spawn(3)
        x, z = self.sole.shoe_x, self.sole.shoe_z
        self._shoe_x = [float(v) for v in x]
        self._shoe_z = [float(v) for v in z]
        self._heel_pt = [bool(v < split) for v in x]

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

    def run(self, block: int = 100) -> Iterator[Frame]:
        """Simulate the trial, yielding one frame per output sample.

        Frames are cut from :meth:`blocks` (``block`` samples at a time; the values do not
        depend on the block size).
        """
        for blk in self.blocks(block):
            yield from blk.frames(self.imu_keys)

    def blocks(self, block: int = 500) -> Iterator[OutputBlock]:
        """Simulate the trial, yielding the output samples ``block`` at a time.

        The physics, the controller and the per-step ground truth (which the controller's
        slip reaction reads) run step by step; each output sample records the state, the
        per-point shoe forces and the ground truth, and the sensors (IMUs, F/T, insole) are
        synthesised per block, vectorised over time (:meth:`_sense`).
        """
        cfg = self.cfg
        w = self.walker
        n = w.n
        every = round(1.0 / (cfg.rate * cfg.dt))
        n_steps = round(cfg.duration / cfg.dt)
        events: list[Event] = []
        ds_count = 0
        first_slip = -1.0
        speed_x0 = float(w.integrator.q[0])
        harness_sq = 0.0
        leg = cfg.subject.leg_length
        truth = self.truth
        feet = [truth.feet[side] for side in SIDES]
        rec = SampleRecorder(block, n)
        t = 0.0
        k = 0
        for k in range(n_steps):
            step = w.step()
            t = step.t   # start of the step: its state, its forces, its acceleration
            res = step.result
            q = w.integrator.q
            harness_sq += w.harness_force**2
            for side, kind in step.events:
                if kind == "toe_off":
                    self._lay_patch(side)
            fz_total = 0.0
            if res.truth_sums is not None:
                # compiled path: the step kernel computed _foot_sums of both feet
                rows = res.truth_sums.tolist()
                extra = rows[2]
                for i, side in enumerate(SIDES):
                    ft = feet[i]
                    heel_z = extra[2 + i]
                    if not ft.in_contact and not extra[i]:
                        ft.y_s = heel_z
                        continue
                    sums = rows[i]
                    fz_total += sums[7]
                    events += truth.update_foot_sums(
                        side, t, cfg.dt, sums[0], sums[1], sums[2], sums[5], sums[4],
                        sums[3], sums[6], sums[7], heel_z, extra[4 + 2 * i], extra[5 + 2 * i])
                    w.slipping[side] = ft.slipping
                    w.slip_onset[side] = ft.slip_onset
                    w.slip_distance[side] = ft.x_s - ft.onset_x if ft.slip_onset >= 0.0 else 0.0
                zmp_num = extra[8]
            else:
                zmp_num, fz_total = self._truth_python(res, feet, t, events)
            phase = truth.update_phase(t, float(q[1]), float(q[2 + HAT]), leg)
            if feet[0].in_contact and feet[1].in_contact:
                ds_count += 1
            if k % every == 0:
                zmp = zmp_num / fz_total if fz_total > 1.0 else math.nan
                rec.add(t, res, w.last_prep.com, w.last_prep.com_vel, zmp, phase, feet, events)
                events = []
                if rec.full:
                    yield self._sense(rec.take(), every * cfg.dt)
            if truth.fallen_at >= 0.0 and t - truth.fallen_at >= cfg.stop_after_fall:
                break
            if cfg.slip is not None and first_slip < 0.0 and (
                    truth.slip_log or feet[0].slipping or feet[1].slipping):
                first_slip = t
                w.harness_released = True
            if first_slip >= 0.0 and t - first_slip >= cfg.post_slip_duration:
                break
        if rec.count:
            yield self._sense(rec.take(), every * cfg.dt)
        self._summarise(t, k, ds_count, speed_x0, harness_sq, feet)

    def _truth_python(self, res: Any, feet: list[FootTruth], t: float,
                      events: list[Event]) -> tuple[float, float]:
        """Per-step ground truth from the step result (reference path; appends to events).

        Returns ``(Σ F_z x_world, Σ F_z world)`` over the feet touching the floor.
        """
        w, truth, n, cfg = self.walker, self.truth, self.walker.n, self.cfg
        q_start = res.q.tolist()
        forces = res.applied.ravel().tolist()
        touch = res.contact.in_contact.tolist()
        vx = None
        fz_total = 0.0
        for i, side in enumerate(SIDES):
            ft = feet[i]
            lo = i * n
            heel_z = float(res.sole.pos[lo, 1])
            if not ft.in_contact and not any(touch[lo : lo + n]):
                # swing: nothing touches, nothing to integrate (fast path)
                ft.y_s = heel_z
                continue
            if vx is None:
                vx = res.sole.vel[:, 0].tolist()
            sums = self._foot_sums(forces, vx, lo, float(q_start[2 + FOOT[side]]))
            fz_total += sums[7]
            idx = lo + sums[8]
            events += truth.update_foot_sums(
                side, t, cfg.dt, sums[0], sums[1], sums[2], sums[5], sums[4], sums[3],
                sums[6], sums[7], heel_z, float(res.contact.mu_static[idx]),
                float(res.contact.mu_dynamic[idx]))
            w.slipping[side] = ft.slipping
            w.slip_onset[side] = ft.slip_onset
            w.slip_distance[side] = ft.x_s - ft.onset_x if ft.slip_onset >= 0.0 else 0.0
        zmp_num = (float(np.dot(res.applied[:, 1], res.sole.pos[:, 0])) if fz_total > 1.0
                   else 0.0)
        return zmp_num, fz_total

    def _summarise(self, t: float, k: int, ds_count: int, speed_x0: float, harness_sq: float,
                   feet: list[FootTruth]) -> None:
        cfg, w, truth = self.cfg, self.walker, self.truth
        s = self.summary
        s.duration = t + cfg.dt
        s.fell = truth.fallen_at >= 0.0
        s.fall_time = truth.fallen_at
        s.slips = list(truth.slip_log)
        if cfg.slip is None:
            s.outcome = "fall" if s.fell else "normal"
        elif not s.slips and not any(f.slipping for f in feet):
            s.outcome = "fall" if s.fell else "no_slip"
        else:
            s.outcome = "fall" if s.fell else "recovered"
        s.double_stance_fraction = ds_count / max(k + 1, 1)
        s.mean_speed = (float(w.integrator.q[0]) - speed_x0) / max(t, 1e-9)
        s.harness_rms = math.sqrt(harness_sq / max(k + 1, 1))

    def _foot_sums(self, forces: list[float], vx: list[float], lo: int,
                   theta: float) -> tuple[float, float, float, float, float, float, float,
                                          float, int]:
        """Per-step load sums of one foot (scalar Python: cheaper than array calls at n=12).

        Args:
            forces: world floor force on every sole point, flat (x0, z0, x1, z1, ...).
            vx: world x velocity of every sole point.
            lo: index of the foot's first point.
            theta: foot pitch [rad].

        Returns:
            ``(Σ F_z, Σ F_z x, Σ F_z z, heel load, Σ loaded F_z, Σ loaded F_z ẋ,
            Σ F_x world, Σ F_z world, most loaded point)``, F_z in shoe axes
            (``F_z,shoe = F_x sin θ + F_z cos θ``), loaded = F_z,shoe > 1 N, heel = behind the
            F/T split.
        """
        c, s = math.cos(theta), math.sin(theta)
        fn = mx = mz = heel = ls = lv = tx = tz = 0.0
        best, idx = -math.inf, 0
        n = self.walker.n
        for k, (fxw, fzw, x, z, h, v) in enumerate(zip(
                forces[2 * lo : 2 * (lo + n) : 2], forces[2 * lo + 1 : 2 * (lo + n) : 2],
                self._shoe_x, self._shoe_z, self._heel_pt, vx[lo : lo + n], strict=True)):
            fz = fxw * s + fzw * c
            fn += fz
            mx += fz * x
            mz += fz * z
            if h:
                heel += fz
            if fz > 1.0:
                ls += fz
                lv += fz * v
            tx += fxw
            tz += fzw
            if fz > best:
                best, idx = fz, k
        if best <= 1.0:
            idx = 0
        return fn, mx, mz, heel, ls, lv, tx, tz, idx

    def _sense(self, rec: SampleBlock, period: float) -> OutputBlock:
        """Sensor outputs of a block of samples, vectorised over time."""
        cfg = self.cfg
        q, v, acc_q = rec.q, rec.v, rec.accel
        th = q[:, 2:]
        u = np.concatenate((np.cos(th), np.sin(th)), axis=1)
        acc = self.imu_points.accelerations(u, v, acc_q)                  # (B, 10, 2)
        theta = q[:, 2 + self.imu_links]
        omega = v[:, 2 + self.imu_links]
        f, g = self.imus.read_block(theta, omega, acc, period, cfg.noisy)
        m = len(rec.t)
        if cfg.noisy:
            stamps, keep = self.imus.stamps_block(rec.t)
        else:
            stamps = np.repeat(rec.t[:, None], len(self.imu_keys), axis=1)
            keep = np.ones(stamps.shape, dtype=bool)
        nsole = self.walker.n
        fw = rec.applied.reshape(m, 2, nsole, 2)
        thf = q[:, [2 + FOOT["left"], 2 + FOOT["right"]]][:, :, None]       # (B, 2, 1)
        cf, sf = np.cos(thf), np.sin(thf)
        fx = fw[..., 0] * cf - fw[..., 1] * sf                              # shoe axes
        fz = fw[..., 0] * sf + fw[..., 1] * cf
        wrench = self.layout.wrenches_block(self.sole.shoe_x, self.sole.shoe_z, fx, fz)
        pressure = self.layout.pressure_block(fz)
        if cfg.noisy:
            nz = cfg.shoe_noise
            wrench[..., :3] += self._shoe_rng[0].normal(0.0, nz.force, (m, 2, 2, 3))
            wrench[..., 3:] += self._shoe_rng[1].normal(0.0, nz.moment, (m, 2, 2, 3))
            pressure += self._shoe_rng[2].normal(0.0, nz.pressure, pressure.shape)
            np.maximum(pressure, 0.0, out=pressure)
        B = self.walker.biped.B
        return OutputBlock(sample=rec, imu_stamps=stamps, imu_keep=keep, imu_accel=f,
                           imu_gyro=g, wrench=wrench, pressure=pressure,
                           joint_angles=q @ B.T, joint_velocities=v @ B.T)


TRUTH_FIELDS = ("in_contact", "slipping", "slip_onset", "x_s", "xdot_s", "y_s", "mu_static",
                "mu_dynamic", "normal_force", "friction_force", "cop_x", "cop_y", "cop_z")


@dataclass
class SampleBlock:
    """The recorded samples of a block (arrays over the block's samples)."""

    t: Array                 # (B,)
    q: Array                 # (B, 9) state at the sample
    v: Array                 # (B, 9)
    accel: Array             # (B, 9) acceleration of the step starting at the sample
    applied: Array           # (B, 2 n, 2) world (x, z) floor force on each sole point
    com: Array               # (B, 2)
    com_vel: Array           # (B, 2)
    zmp_x: Array             # (B,)
    phase: NDArray[np.int64]  # (B,)
    truth: Array             # (B, 2 sides, len(TRUTH_FIELDS))
    events: list[list[Event]]  # per sample


class SampleRecorder:
    """Per-sample records of :meth:`Trial.blocks`, stacked into arrays once per block.

    The state, acceleration and force arrays of a step are fresh objects (the integrator
    never writes into them), so a sample keeps references and the block stacks them in one
    call per quantity, cheaper than a row copy per sample.
    """

    def __init__(self, size: int, n_sole: int) -> None:
        self.size = max(int(size), 1)
        self.n = n_sole
        self._alloc()

    def _alloc(self) -> None:
        self.t: list[float] = []
        self.q: list[Array] = []
        self.v: list[Array] = []
        self.accel: list[Array] = []
        self.applied: list[Array] = []
        self.com: list[Array] = []
        self.com_vel: list[Array] = []
        self.zmp: list[float] = []
        self.phase: list[int] = []
        self.truth: list[list[float]] = []
        self.events: list[list[Event]] = []

    @property
    def count(self) -> int:
        """Samples recorded in the current block."""
        return len(self.t)

    @property
    def full(self) -> bool:
        """Whether the block is complete."""
        return len(self.t) >= self.size

    def add(self, t: float, res: Any, com: Array, com_vel: Array, zmp: float,
            phase: int, feet: list[FootTruth], events: list[Event]) -> None:
        """Record one output sample."""
        self.t.append(t)
        self.q.append(res.q)
        self.v.append(res.v)
        self.accel.append(res.accel)
        self.applied.append(res.applied)
        self.com.append(com)
        self.com_vel.append(com_vel)
        self.zmp.append(zmp)
        self.phase.append(phase)
        a, b = feet
        self.truth.append([
            a.in_contact, a.slipping, a.slip_onset, a.x_s, a.xdot_s, a.y_s, a.mu_static,
            a.mu_dynamic, a.normal_force, a.friction_force, a.cop[0], a.cop[1], a.cop[2],
            b.in_contact, b.slipping, b.slip_onset, b.x_s, b.xdot_s, b.y_s, b.mu_static,
            b.mu_dynamic, b.normal_force, b.friction_force, b.cop[0], b.cop[1], b.cop[2]])
        self.events.append(list(events))

    def take(self) -> SampleBlock:
        """The recorded samples (the recorder starts a new block)."""
        m = len(self.t)
        blk = SampleBlock(t=np.array(self.t), q=np.array(self.q), v=np.array(self.v),
                          accel=np.array(self.accel), applied=np.array(self.applied),
                          com=np.array(self.com), com_vel=np.array(self.com_vel),
                          zmp_x=np.array(self.zmp), phase=np.array(self.phase, dtype=np.int64),
                          truth=np.array(self.truth, dtype=float).reshape(m, 2,
                                                                          len(TRUTH_FIELDS)),
                          events=self.events)
        self._alloc()
        return blk


@dataclass
class OutputBlock:
    """Sensor and ground-truth outputs of a block of samples."""

    sample: SampleBlock
    imu_stamps: Array        # (B, 10) jittered stamps
    imu_keep: NDArray[np.bool_]  # (B, 10) False = dropped sample
    imu_accel: Array         # (B, 10, 3) specific force, sensor frame
    imu_gyro: Array          # (B, 10, 3)
    wrench: Array            # (B, 2 sides, [heel, forefoot], 6) [Fx, Fy, Fz, Mx, My, Mz]
    pressure: Array          # (B, 2 sides, 32)
    joint_angles: Array      # (B, 6)
    joint_velocities: Array  # (B, 6)

    def frames(self, imu_keys: list[tuple[str, str]]) -> Iterator[Frame]:
        """The block as per-sample :class:`Frame` objects."""
        s = self.sample
        names = [(name, 2 + idx) for name, idx in (
            ("hat", HAT), ("left_thigh", THIGH["left"]), ("left_shank", SHANK["left"]),
            ("left_foot", FOOT["left"]), ("right_thigh", THIGH["right"]),
            ("right_shank", SHANK["right"]), ("right_foot", FOOT["right"]))]
        for i in range(len(s.t)):
            feet = {}
            for j, side in enumerate(SIDES):
                tr = s.truth[i, j]
                feet[side] = FootTruth(
                    in_contact=bool(tr[0]), slipping=bool(tr[1]), slip_onset=float(tr[2]),
                    x_s=float(tr[3]), xdot_s=float(tr[4]), y_s=float(tr[5]),
                    mu_static=float(tr[6]), mu_dynamic=float(tr[7]),
                    normal_force=float(tr[8]), friction_force=float(tr[9]),
                    cop=tr[10:13].copy())
            q = s.q[i]
            yield Frame(
                t=float(s.t[i]),
                imu=ImuFrame(stamps=self.imu_stamps[i], keep=self.imu_keep[i],
                             accel=self.imu_accel[i], gyro=self.imu_gyro[i]),
                imu_keys=imu_keys,
                wrench={side: (self.wrench[i, j, 0], self.wrench[i, j, 1])
                        for j, side in enumerate(SIDES)},
                pressure={side: self.pressure[i, j] for j, side in enumerate(SIDES)},
                feet=feet, phase=int(s.phase[i]), com=s.com[i], com_vel=s.com_vel[i],
                zmp_x=float(s.zmp_x[i]), joint_angles=self.joint_angles[i],
                joint_velocities=self.joint_velocities[i], events=s.events[i],
                segment_angles={name: float(q[k]) for name, k in names})


__all__ = ["JOINT_NAMES", "REFERENCE_FOOT_LENGTH", "Frame", "OutputBlock", "SampleBlock",
           "SlipConfig", "Trial", "TrialConfig", "TrialSummary", "fitted_shoe"]
