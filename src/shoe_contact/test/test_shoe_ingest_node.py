"""shoe_ingest in-process: frames built from callbacks, decimation, bad pressure rejected."""

from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped
from slip_bringup.node_utils import ns_to_stamp

from slip_msgs.msg import PressureArray

pytestmark = pytest.mark.ros

CONFIG = Path(__file__).resolve().parents[3] / "config"


def _feed(node, k, pressure=1000.0):
    t = ns_to_stamp(1_000_000_000 + k * 1_000_000)
    for name in ("heel_wrench", "forefoot_wrench"):
        w = WrenchStamped()
        w.header.stamp = t
        w.wrench.force.z = 300.0
        node._on_wrench(name)(w)
    p = PressureArray()
    p.header.stamp = t
    p.pressure = [pressure] * 32
    p.cell_x = [0.01 * c for c in range(32)]
    p.cell_y = [0.0] * 32
    p.cell_area = [2e-4] * 32
    node._on_pressure(p)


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
    sent = []
    node._pub.publish = sent.append
    try:
        for k in range(10):
            _feed(node, k)
        _feed(node, 10, pressure=-1e5)  # a faulty cell reading: rejected, counted
        assert len(sent) == expected
        assert [m.sequence for m in sent] == list(range(expected))
        assert node.aligner.frames == 10
        assert node.aligner.stats["pressure"].rejected_total == 1
    finally:
        node.destroy_node()
