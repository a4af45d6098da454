"""shoe_ingest: the smart shoe's two F/T sensors and pressure array -> slip_msgs/SmartShoe.

Run one instance per shoe, in namespace /left or /right.

Subscribes (relative names):
    shoe/heel_wrench, shoe/forefoot_wrench   geometry_msgs/WrenchStamped (sensor axes, force of
                                             the floor on the shoe, moment about the sensor)
    shoe/pressure                            slip_msgs/PressureArray
        QoS from ``input_reliability`` (best_effort = sensor-data QoS, or reliable for replay).
Publishes:
    shoe/state     slip_msgs/SmartShoe, reliable, depth 100: wrenches in the shoe frame about
                   the shoe origin, pressure cells as received; every ``decimation``-th
                   aligned frame (default 1: all)
    /diagnostics   diagnostic_msgs/DiagnosticArray at 1 Hz

Sensor poses come from config/shoe_geometry.yaml (positions) and config/shoe_ingest.yaml (axes).
Non-finite, malformed, repeated or backwards samples are rejected and counted; a frame is
only built when all three inputs have a sample within the stamp tolerance.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from geometry_msgs.msg import Wrench, WrenchStamped
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from slip_bringup.core.alignment import AlignedFrame, AlignmentTiming
from slip_bringup.ingest_node import AlignedIngestNode, float_descriptor, run_ingest
from slip_bringup.node_utils import STATE_QOS, ns_to_stamp, stamp_to_ns

from shoe_contact.core.shoe_alignment import (
    SHOE_INPUTS,
    ShoeGeometryError,
    WrenchMounting,
    pressure_problem,
    wrench_mounting,
    wrench_to_shoe,
)
from slip_msgs.msg import PressureArray, SmartShoe

DEFAULT_TIMING = AlignmentTiming(
    tolerance=0.0009, max_wait=0.5, silence_timeout=0.1, time_jump_reset=1.0
)

_SENSOR_POSITION_DEFAULTS = {
    "heel_wrench": [0.045, 0.0, 0.015],
    "forefoot_wrench": [0.195, 0.0, 0.015],
}
_POSITION_KEYS = {
    "heel_wrench": "shoe.heel_sensor_position",
    "forefoot_wrench": "shoe.forefoot_sensor_position",
}


class ShoeIngest(AlignedIngestNode[Any]):
    """Align the smart shoe's inputs and express the wrenches in the shoe frame."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("shoe_ingest", SHOE_INPUTS, DEFAULT_TIMING, **kwargs)
        self._mount: dict[str, WrenchMounting] = {}
        for name in ("heel_wrench", "forefoot_wrench"):
            axes = self.declare_parameter(
                f"mounting.{name}.axes", ["forward", "left", "up"], ParameterDescriptor(
                    description=f"shoe-frame directions (forward, backward, left, right, up, "
                                f"down) of the {name} sensor's x, y, z axes",
                    read_only=True)).value
            position = self.declare_parameter(
                _POSITION_KEYS[name], _SENSOR_POSITION_DEFAULTS[name], ParameterDescriptor(
                    description=f"[m] {name} sensor origin in the shoe frame "
                                "(config/shoe_geometry.yaml)", read_only=True)).value
            self._mount[name] = wrench_mounting(name, list(axes), list(position))
        self.declare_parameter("pressure_cells", 32, ParameterDescriptor(
            description="number of pressure cells expected (0 = accept any)", read_only=True))
        self.declare_parameter("negative_pressure_limit", 5000.0, float_descriptor(
            "[Pa] a cell below minus this is a sensor fault (smaller negatives are noise)",
            0.0, 1e6))
        self.declare_parameter("decimation", 1, ParameterDescriptor(
            description="publish every n-th aligned frame (1 = all); the contact models need "
                        "a few ms per frame, 1 kHz is more than they can follow", read_only=True,
            integer_range=[IntegerRange(from_value=1, to_value=100, step=1)]))
        self._decimation = int(self.get_parameter("decimation").value)
        self._aligned = 0
        self._pub = self.create_publisher(SmartShoe, "shoe/state", STATE_QOS)
        self._subs = [
            self.create_subscription(WrenchStamped, f"shoe/{name}", self._on_wrench(name),
                                     self.input_qos)
            for name in ("heel_wrench", "forefoot_wrench")
        ]
        self._subs.append(self.create_subscription(
            PressureArray, "shoe/pressure", self._on_pressure, self.input_qos))
        self.output_publisher = self._pub
        self._sequence = 0
        self.get_logger().info(f"{self.side} shoe: {', '.join(SHOE_INPUTS)} -> "
                               f"{self._pub.topic_name}")

    def _on_wrench(self, name: str) -> Callable[[WrenchStamped], None]:
        def on_wrench(msg: WrenchStamped) -> None:
            f, t = msg.wrench.force, msg.wrench.torque
            for frame in self.offer(name, stamp_to_ns(msg.header.stamp), msg,
                                    (f.x, f.y, f.z, t.x, t.y, t.z)):
                self._publish(frame)
        return on_wrench

    def _on_pressure(self, msg: PressureArray) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        problem = pressure_problem(
            msg.pressure, msg.cell_x, msg.cell_y, msg.cell_area,
            int(self.get_parameter("pressure_cells").value),
            float(self.get_parameter("negative_pressure_limit").value))
        if problem:
            self.aligner.reject("pressure", stamp, problem)
            return
        for frame in self.offer("pressure", stamp, msg, ()):
            self._publish(frame)

    def _wrench(self, name: str, msg: WrenchStamped) -> Wrench:
        f, t = msg.wrench.force, msg.wrench.torque
        (fx, fy, fz), (tx, ty, tz) = wrench_to_shoe(self._mount[name], (f.x, f.y, f.z),
                                                    (t.x, t.y, t.z))
        out = Wrench()
        out.force.x, out.force.y, out.force.z = fx, fy, fz
        out.torque.x, out.torque.y, out.torque.z = tx, ty, tz
        return out

    def _publish(self, frame: AlignedFrame[Any]) -> None:
        self._aligned += 1
        if (self._aligned - 1) % self._decimation:
            return
        s = frame.samples
        p: PressureArray = s["pressure"][1]
        out = SmartShoe(
            side=self.side, max_skew=frame.max_skew_ns * 1e-9, sequence=self._sequence,
            heel_wrench=self._wrench("heel_wrench", s["heel_wrench"][1]),
            forefoot_wrench=self._wrench("forefoot_wrench", s["forefoot_wrench"][1]),
            pressure=p.pressure, cell_x=p.cell_x, cell_y=p.cell_y, cell_area=p.cell_area,
        )
        out.header.stamp = ns_to_stamp(frame.stamp_ns)
        out.header.frame_id = f"{self.side}_shoe"
        self._sequence = (self._sequence + 1) & 0xFFFFFFFF
        self._pub.publish(out)


def main(args: list[str] | None = None) -> None:
    """Run one shoe_ingest node."""
    run_ingest(ShoeIngest, "shoe_ingest", (ShoeGeometryError,), args)


if __name__ == "__main__":
    main()
