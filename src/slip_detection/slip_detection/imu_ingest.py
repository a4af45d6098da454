"""imu_ingest: the five raw IMUs of one leg -> one slip_msgs/LegImu per sample instant.

Run one instance per leg, in namespace /left or /right.

Subscribes (relative names):
    imu/thigh_proximal, imu/thigh_distal, imu/shank_proximal, imu/shank_distal, imu/heel
        sensor_msgs/Imu; QoS from ``input_reliability``: ``best_effort`` (sensor-data QoS,
        matches live drivers) or ``reliable`` (lossless replay from ``slip_bag play``).
Publishes:
    imu/leg        slip_msgs/LegImu, reliable, depth 100
    /diagnostics   diagnostic_msgs/DiagnosticArray at 1 Hz: per-sensor rate, accepted,
                   rejected (with the reason), unmatched, silence.

Each sensor's mounting rotation (``mounting.<imu>.axes``: anatomical axis names, checked at
start-up) is applied, the five samples of one instant are matched by stamp
(slip_bringup.core.alignment), and a sample that is non-finite, repeats or goes back in time
is rejected and counted: no frame is ever built from bad or stale data. Samples are read
from and frames written to serialized CDR directly (slip_detection.core.imu_cdr): message
objects cost more than the whole alignment at 10 x 1 kHz.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from sensor_msgs.msg import Imu
from slip_bringup.core.alignment import AlignedFrame, AlignmentTiming
from slip_bringup.ingest_node import AlignedIngestNode, run_ingest
from slip_bringup.node_utils import STATE_QOS

from slip_detection.core.imu_alignment import (
    IMU_NAMES,
    MountingError,
    mounting_rotation,
    rotate,
    segment_axes,
)
from slip_detection.core.imu_cdr import CdrError, read_imu, write_leg_imu
from slip_msgs.msg import LegImu

Values = tuple[float, float, float, float, float, float]

#: defaults for 100 Hz - 1 kHz IMUs: samples within 0.9 ms of their frame's median stamp; a
#: complete frame
#: goes out at once, an incomplete one waits up to 0.5 s (receive time) for a late topic
DEFAULT_TIMING = AlignmentTiming(
    tolerance=0.0009, max_wait=0.5, silence_timeout=0.1, time_jump_reset=1.0
)


class ImuIngest(AlignedIngestNode[Values]):
    """Align, rotate and validate the five IMUs of one leg into LegImu frames."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("imu_ingest", IMU_NAMES, DEFAULT_TIMING, **kwargs)
        self._rot: dict[str, list[list[float]]] = {}
        for name in IMU_NAMES:
            axes = self.declare_parameter(
                f"mounting.{name}.axes", segment_axes(name), ParameterDescriptor(
                    description=f"anatomical directions (anterior, posterior, superior, inferior,"
                                f" left, right, medial, lateral) of the {name} IMU's x, y, z axes",
                    read_only=True)).value
            rpy_deg = self.declare_parameter(
                f"mounting.{name}.misalignment_rpy_deg", [0.0, 0.0, 0.0], ParameterDescriptor(
                    description=f"[deg] measured roll, pitch, yaw correction of the {name} IMU",
                    read_only=True)).value
            rot = mounting_rotation(name, self.side, list(axes),
                                    [math.radians(v) for v in rpy_deg])
            self._rot[name] = rot.tolist()
        self._pub = self.create_publisher(LegImu, "imu/leg", STATE_QOS)
        self._subs = [
            self.create_subscription(Imu, f"imu/{name}", self._callback(name), self.input_qos,
                                     raw=True)
            for name in IMU_NAMES
        ]
        self.output_publisher = self._pub
        self._sequence = 0
        self._frame_id = f"{self.side}_leg"
        self.get_logger().info(
            f"{self.side} leg: {', '.join(IMU_NAMES)} -> {self._pub.topic_name}")

    def _callback(self, name: str) -> Callable[[bytes], None]:
        def on_imu(data: bytes) -> None:
            try:
                stamp, values = read_imu(data)
            except CdrError as err:
                self.aligner.reject(name, -1, f"malformed message: {err}")
                return
            for frame in self.offer(name, stamp, values, values):
                self._publish(frame)
        return on_imu

    def _publish(self, frame: AlignedFrame[Values]) -> None:
        samples = []
        for name in IMU_NAMES:
            stamp, (wx, wy, wz, ax, ay, az) = frame.samples[name]
            r = self._rot[name]
            samples.append((stamp, rotate(r, wx, wy, wz) + rotate(r, ax, ay, az)))
        self._pub.publish(write_leg_imu(
            frame.stamp_ns, self._frame_id, self.side, samples, frame.max_skew_ns * 1e-9,
            self._sequence))
        self._sequence = (self._sequence + 1) & 0xFFFFFFFF


def main(args: list[str] | None = None) -> None:
    """Run one imu_ingest node."""
    run_ingest(ImuIngest, "imu_ingest", (MountingError,), args)


if __name__ == "__main__":
    main()
