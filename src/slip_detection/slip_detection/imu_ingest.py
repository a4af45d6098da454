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
is rejected and counted: no frame is ever built from bad or stale data.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import Imu
from slip_bringup.core.alignment import AlignedFrame, AlignmentTiming
from slip_bringup.ingest_node import AlignedIngestNode, IngestConfigError
from slip_bringup.node_utils import STATE_QOS, ns_to_stamp, stamp_to_ns

from slip_detection.core.imu_alignment import (
    IMU_NAMES,
    MountingError,
    mounting_rotation,
    rotate,
    segment_axes,
)
from slip_msgs.msg import ImuSample, LegImu

#: defaults for 100 Hz - 1 kHz IMUs: half a 1 kHz period of stamp spread, 20 ms of waiting
DEFAULT_TIMING = AlignmentTiming(
    tolerance=0.0005, max_wait=0.02, silence_timeout=0.1, time_jump_reset=1.0
)


class ImuIngest(AlignedIngestNode[Imu]):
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
            self.create_subscription(Imu, f"imu/{name}", self._callback(name), self.input_qos)
            for name in IMU_NAMES
        ]
        self._sequence = 0
        self.get_logger().info(
            f"{self.side} leg: {', '.join(IMU_NAMES)} -> {self._pub.topic_name}")

    def _callback(self, name: str) -> Callable[[Imu], None]:
        def on_imu(msg: Imu) -> None:
            w, a = msg.angular_velocity, msg.linear_acceleration
            for frame in self.offer(name, stamp_to_ns(msg.header.stamp), msg,
                                    (w.x, w.y, w.z, a.x, a.y, a.z)):
                self._publish(frame)
        return on_imu

    def _sample(self, name: str, stamp_ns: int, msg: Imu) -> ImuSample:
        r = self._rot[name]
        w, a = msg.angular_velocity, msg.linear_acceleration
        out = ImuSample(stamp=ns_to_stamp(stamp_ns))
        ov, oa = out.angular_velocity, out.linear_acceleration
        ov.x, ov.y, ov.z = rotate(r, w.x, w.y, w.z)
        oa.x, oa.y, oa.z = rotate(r, a.x, a.y, a.z)
        return out

    def _publish(self, frame: AlignedFrame[Imu]) -> None:
        s = frame.samples
        out = LegImu(
            side=self.side, max_skew=frame.max_skew_ns * 1e-9, sequence=self._sequence,
            thigh_proximal=self._sample("thigh_proximal", *s["thigh_proximal"]),
            thigh_distal=self._sample("thigh_distal", *s["thigh_distal"]),
            shank_proximal=self._sample("shank_proximal", *s["shank_proximal"]),
            shank_distal=self._sample("shank_distal", *s["shank_distal"]),
            heel=self._sample("heel", *s["heel"]),
        )
        out.header.stamp = ns_to_stamp(frame.stamp_ns)
        out.header.frame_id = f"{self.side}_leg"
        self._sequence = (self._sequence + 1) & 0xFFFFFFFF
        self._pub.publish(out)


def main(args: list[str] | None = None) -> None:
    """Run one imu_ingest node."""
    rclpy.init(args=args)
    node = None
    try:
        node = ImuIngest()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (IngestConfigError, MountingError) as err:
        print(f"imu_ingest: configuration error: {err}", file=sys.stderr)
        sys.exit(2)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
