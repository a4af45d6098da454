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
only built when all three inputs have a sample within the stamp tolerance. Inputs are read
from and frames written to serialized CDR directly (raw subscriptions,
slip_bringup.core.shoe_cdr): the message objects cost more than the alignment at 3 x 1 kHz;
the pressure arrays go from the PressureArray into the SmartShoe as bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, cast

from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from slip_bringup.core.alignment import AlignedFrame, AlignmentTiming
from slip_bringup.core.shoe_cdr import (
    ShoeCdrError,
    SmartShoeWriter,
    read_pressure_array,
    read_wrench_stamped,
)
from slip_bringup.ingest_node import AlignedIngestNode, float_descriptor, run_ingest
from slip_bringup.node_utils import STATE_QOS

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
                                     self.input_qos, raw=True)
            for name in ("heel_wrench", "forefoot_wrench")
        ]
        self._subs.append(self.create_subscription(
            PressureArray, "shoe/pressure", self._on_pressure, self.input_qos, raw=True))
        self.output_publisher = self._pub
        self._sequence = 0
        self._expected_cells = int(self.get_parameter("pressure_cells").value)
        self._writer = SmartShoeWriter(f"{self.side}_shoe", self.side)
        self.get_logger().info(f"{self.side} shoe: {', '.join(SHOE_INPUTS)} -> "
                               f"{self._pub.topic_name}")

    def _on_wrench(self, name: str) -> Callable[[bytes], None]:
        def on_wrench(data: bytes) -> None:
            try:
                stamp, values = read_wrench_stamped(data)
            except ShoeCdrError as err:
                self.aligner.reject(name, -1, f"malformed message: {err}")
                return
            for frame in self.offer(name, stamp, values, values):
                self._publish(frame)
        return on_wrench

    def _on_pressure(self, data: bytes) -> None:
        try:
            stamp, (p, x, y, a), arrays = read_pressure_array(data)
        except ShoeCdrError as err:
            self.aligner.reject("pressure", -1, f"malformed message: {err}")
            return
        seq = cast(Sequence[float], p), cast(Sequence[float], x), cast(Sequence[float], y)
        problem = pressure_problem(
            *seq, cast(Sequence[float], a), self._expected_cells,
            float(self.get_parameter("negative_pressure_limit").value))
        if problem:
            self.aligner.reject("pressure", stamp, problem)
            return
        for frame in self.offer("pressure", stamp, arrays, ()):
            self._publish(frame)

    def _wrench(self, name: str, v: tuple[float, ...]) -> tuple[float, ...]:
        f, t = wrench_to_shoe(self._mount[name], (v[0], v[1], v[2]), (v[3], v[4], v[5]))
        return f + t

    def _publish(self, frame: AlignedFrame[Any]) -> None:
        self._aligned += 1
        if (self._aligned - 1) % self._decimation:
            return
        s = frame.samples
        self._pub.publish(self._writer.write(
            frame.stamp_ns, self._wrench("heel_wrench", s["heel_wrench"][1]),
            self._wrench("forefoot_wrench", s["forefoot_wrench"][1]), s["pressure"][1],
            frame.max_skew_ns * 1e-9, self._sequence))
        self._sequence = (self._sequence + 1) & 0xFFFFFFFF


def main(args: list[str] | None = None) -> None:
    """Run one shoe_ingest node."""
    run_ingest(ShoeIngest, "shoe_ingest", (ShoeGeometryError,), args)


if __name__ == "__main__":
    main()
