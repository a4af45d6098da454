"""shoe_ingest in-process: frames built from callbacks, decimation, bad pressure rejected."""

from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from slip_bringup.node_utils import ns_to_stamp

from slip_msgs.msg import PressureArray, SmartShoe

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[3] / "config"


def _feed(node, k, pressure=1000.0):
    t = ns_to_stamp(1_000_000_000 + k * 1_000_000)
    for name in ("heel_wrench", "forefoot_wrench"):
        w = WrenchStamped()
        w.header.stamp = t
        w.wrench.force.z = 300.0
        w.wrench.force.x = 0.1 * k
        w.wrench.torque.y = -2.0 - k
        node._on_wrench(name)(serialize_message(w))
    p = PressureArray()
    p.header.stamp = t
    p.pressure = [pressure] * 32
    p.cell_x = [0.01 * c for c in range(32)]
    p.cell_y = [0.0] * 32
    p.cell_area = [2e-4] * 32
    node._on_pressure(serialize_message(p))


@pytest.mark.parametrize("decimation, expected", [(1, 10), (5, 2)])
def test_decimation_publishes_every_nth_frame(ros_context, tmp_path, decimation, expected):
    from shoe_contact.shoe_ingest import ShoeIngest

    # as slip_pipeline passes inline parameters: a last params file (a -p would lose against
    # the node section of shoe_ingest.yaml)
    override = tmp_path / "o.yaml"
    override.write_text(f"/**/*:\n  ros__parameters:\n    decimation: {decimation}\n")
    node = ShoeIngest(context=ros_context, cli_args=[
        "--ros-args", "-r", "__ns:=/left", "--params-file", str(CONFIG / "shoe_geometry.yaml"),
        "--params-file", str(CONFIG / "shoe_ingest.yaml"), "--params-file", str(override)])
    raw: list[bytes] = []
    node._pub.publish = raw.append
    try:
        for k in range(10):
            _feed(node, k)
        _feed(node, 10, pressure=-1e5)  # a faulty cell reading: rejected, counted
        node._on_pressure(b"\x00\x01\x00\x00" + bytes(8))  # malformed: rejected, counted
        sent = [deserialize_message(b, SmartShoe) for b in raw]
        assert len(sent) == expected
        assert [m.sequence for m in sent] == list(range(expected))
        assert node.aligner.frames == 10
        assert node.aligner.stats["pressure"].rejected_total == 2
        m = sent[-1]
        k = (expected - 1) * decimation
        assert m.header.stamp.nanosec == k * 1_000_000 and m.header.frame_id == "left_shoe"
        assert m.side == "left" and len(m.pressure) == 32 and m.pressure[0] == 1000.0
        assert list(m.cell_x) == pytest.approx([0.01 * c for c in range(32)], rel=1e-6)
        # sensor axes forward/left/up: the force is the sensor's; the moment moves to the
        # shoe origin: t_y' = t_y + p_z f_x - p_x f_z with the heel sensor at (0.045, 0, 0.015)
        fx = 0.1 * k
        assert m.heel_wrench.force.x == pytest.approx(fx)
        assert m.heel_wrench.force.z == pytest.approx(300.0)
        hp = node._mount["heel_wrench"].position
        assert m.heel_wrench.torque.y == pytest.approx(-2.0 - k + hp[2] * fx - hp[0] * 300.0)
    finally:
        node.destroy_node()
