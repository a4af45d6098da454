"""Turn simulated frames into ROS 2 messages and write them to an MCAP bag (node side).

Topics (ARCHITECTURE.md), all written with the bag's default offered QoS (reliable, depth
1000, what ``slip_bag play`` offers, so a replay loses nothing):

* ``/{side}/imu/{thigh_proximal,thigh_distal,shank_proximal,shank_distal,heel}``
  sensor_msgs/Imu, frame_id ``<side>_<sensor>``: specific force and angular rate in the
  sensor's own frame, orientation unknown (orientation_covariance[0] = -1); header.stamp is
  the (jittered) sample time; dropped samples are missing.
* ``/{side}/shoe/heel_wrench``, ``/{side}/shoe/forefoot_wrench`` geometry_msgs/WrenchStamped,
  frame_id ``<side>_shoe_heel_ft`` / ``<side>_shoe_forefoot_ft``: force of the floor on the
  shoe in sensor axes (= shoe axes: x forward, y left, z up) and the moment about the
  sensor origin.
* ``/{side}/shoe/pressure`` slip_msgs/PressureArray, frame_id ``<side>_shoe``.
* ``/ground_truth/{side}/slip`` GroundTruthSlip, ``/ground_truth/{side}/contact``
  GroundTruthContact, ``/ground_truth/{side}/gait_event`` GaitEvent (at the event time),
  ``/ground_truth/body`` GroundTruthBody.
* ``/clock`` rosgraph_msgs/Clock at the sample rate.

Generator parameters go into the MCAP metadata record ``gait_sim``, the outcome into
``gait_sim_result``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from builtin_interfaces.msg import Time

from gait_sim import cdr
from gait_sim.core.multibody import JOINT_NAMES
from gait_sim.core.trial import Frame, Trial, TrialConfig, TrialSummary

SIDES = ("left", "right")


def to_time(t: float) -> Time:
    """Seconds to builtin_interfaces/Time (t >= 0)."""
    ns = max(round(t * 1e9), 0)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def to_ns(t: float) -> int:
    """Seconds to integer nanoseconds."""
    return max(round(t * 1e9), 0)


TYPES = {
    "imu": "sensor_msgs/msg/Imu",
    "wrench": "geometry_msgs/msg/WrenchStamped",
    "pressure": "slip_msgs/msg/PressureArray",
    "slip": "slip_msgs/msg/GroundTruthSlip",
    "contact": "slip_msgs/msg/GroundTruthContact",
    "body": "slip_msgs/msg/GroundTruthBody",
    "event": "slip_msgs/msg/GaitEvent",
    "clock": "rosgraph_msgs/msg/Clock",
}


class FrameWriter:
    """Encodes :class:`Frame` objects (CDR, :mod:`gait_sim.cdr`) and hands them to a sink.

    ``sink.write_serialized(topic, type_name, data, log_time_ns)`` is the bag writer's method
    (:class:`slip_bringup.bag_io.BagWriter`); the node passes a publisher sink.
    """

    def __init__(self, sink: Any, cfg: TrialConfig, layout: Any, t0: float = 0.0) -> None:
        self.sink = sink
        self.cfg = cfg
        self.t0 = t0
        n = cfg.imu_noise
        a2, g2 = n.accel_noise**2, n.gyro_noise**2
        self._acc_cov = (a2, 0.0, 0.0, 0.0, a2, 0.0, 0.0, 0.0, a2)
        self._gyr_cov = (g2, 0.0, 0.0, 0.0, g2, 0.0, 0.0, 0.0, g2)
        self._cells = ([float(x) for x in layout.cell_x], [float(y) for y in layout.cell_y],
                       [float(a) for a in layout.cell_area])
        self._topics: dict[str, str] = {}
        self._truth_every = (round(cfg.rate / cfg.truth_rate) if cfg.truth_rate else 1)
        self._count = 0

    def _put(self, topic: str, kind: str, data: bytes, log: int) -> None:
        self.sink.write_serialized(topic, TYPES[kind], data, log)

    def write(self, fr: Frame) -> None:
        """Write every topic of one frame."""
        t = fr.t + self.t0
        log = to_ns(t)
        put = self._put
        truth = self._count % self._truth_every == 0
        self._count += 1
        put("/clock", "clock", cdr.clock(log), log)
        keep = fr.imu.keep
        acc = fr.imu.accel.tolist()
        gyr = fr.imu.gyro.tolist()
        stamps = fr.imu.stamps
        for k, (side, name) in enumerate(fr.imu_keys):
            if not keep[k]:
                continue
            put(f"/{side}/imu/{name}", "imu",
                cdr.imu(to_ns(float(stamps[k]) + self.t0), f"{side}_{name}", gyr[k], acc[k],
                        self._gyr_cov, self._acc_cov), log)
        for side in SIDES:
            heel, fore = fr.wrench[side]
            put(f"/{side}/shoe/heel_wrench", "wrench",
                cdr.wrench_stamped(log, f"{side}_shoe_heel_ft", heel.tolist()), log)
            put(f"/{side}/shoe/forefoot_wrench", "wrench",
                cdr.wrench_stamped(log, f"{side}_shoe_forefoot_ft", fore.tolist()), log)
            put(f"/{side}/shoe/pressure", "pressure",
                cdr.pressure_array(log, f"{side}_shoe", fr.pressure[side].tolist(),
                                   *self._cells), log)
            if not truth:
                continue
            f = fr.feet[side]
            onset = to_ns(f.slip_onset + self.t0) if f.slip_onset >= 0.0 else 0
            put(f"/ground_truth/{side}/slip", "slip",
                cdr.ground_truth_slip(log, side, bool(f.in_contact), bool(f.slipping), onset,
                                      float(f.x_s), float(f.xdot_s), float(f.y_s),
                                      float(f.mu_static), float(f.mu_dynamic)), log)
            put(f"/ground_truth/{side}/contact", "contact",
                cdr.ground_truth_contact(log, side, bool(f.in_contact), float(f.normal_force),
                                         float(f.friction_force), f.cop.tolist(),
                                         bool(f.slipping)), log)
        for ev in fr.events:
            put(f"/ground_truth/{ev.side}/gait_event", "event",
                cdr.gait_event(to_ns(ev.t + self.t0), ev.side, ev.kind, float(ev.stride_time),
                               0.0), log)
        if not truth:
            return
        put("/ground_truth/body", "body",
            cdr.ground_truth_body(log, fr.phase, (float(fr.com[0]), 0.0, float(fr.com[1])),
                                  (float(fr.com_vel[0]), 0.0, float(fr.com_vel[1])),
                                  float(fr.zmp_x), JOINT_NAMES, fr.joint_angles.tolist(),
                                  fr.joint_velocities.tolist()), log)


def summary_metadata(s: TrialSummary) -> dict[str, str]:
    """Outcome of a trial as flat string metadata."""
    out = {
        "duration": f"{s.duration:.4f}",
        "fell": str(s.fell).lower(),
        "outcome": s.outcome,
        "fall_time": f"{s.fall_time:.4f}",
        "double_stance_fraction": f"{s.double_stance_fraction:.4f}",
        "mean_speed": f"{s.mean_speed:.4f}",
        "harness_rms": f"{s.harness_rms:.3f}",
        "patch": "none" if s.patch is None else f"{s.patch[0]:.4f},{s.patch[1]:.4f}",
        "n_slips": str(len(s.slips)),
    }
    for i, sl in enumerate(s.slips):
        out[f"slip{i}"] = ",".join(f"{k}={v:.4f}" if isinstance(v, float) else f"{k}={v}"
                                   for k, v in sl.items())
    return out


def write_trial(cfg: TrialConfig, path: str | Path, t0: float = 0.0) -> TrialSummary:
    """Simulate ``cfg`` and write the bag to ``path``; returns the trial summary."""
    from slip_bringup.bag_io import BagWriter  # type: ignore[import-untyped,unused-ignore]

    trial = Trial(cfg)
    meta = {k: v for k, v in cfg.metadata().items()}
    with BagWriter(str(path), metadata={"gait_sim": meta}) as bag:
        fw = FrameWriter(bag, cfg, trial.layout, t0)
        for fr in trial.run():
            fw.write(fr)
        bag.add_metadata("gait_sim_result", summary_metadata(trial.summary))
    return trial.summary


__all__ = ["FrameWriter", "summary_metadata", "to_time", "write_trial"]
