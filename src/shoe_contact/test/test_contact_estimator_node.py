"""contact_estimator node on loopback: SmartShoe in, ContactPatch + image + diagnostics out."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros

GEOM = yaml.safe_load(
    (Path(__file__).resolve().parents[3] / "config" / "shoe_geometry.yaml").read_text()
)["/**"]["ros__parameters"]["shoe"]


def _wait(pred, timeout: float = 10.0) -> bool:
    end = time.time() + timeout
    while time.time() < end:
        if pred():
            return True
        time.sleep(0.02)
    return False


def test_node_publishes_patches_and_diagnostics(ros_context) -> None:
    import numpy as np
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Image
    from shoe_contact.contact_estimator import ContactEstimatorNode
    from shoe_contact.core.synthetic import SyntheticShoe, stance_pressure
    from slip_bringup.node_utils import STATE_QOS

    from slip_msgs.msg import ContactPatch, SmartShoe

    node = ContactEstimatorNode(
        context=ros_context, namespace="/left",
        parameter_overrides=[Parameter("shoe.contour_x", value=GEOM["contour_x"]),
                             Parameter("shoe.contour_y", value=GEOM["contour_y"])])
    bad = ContactEstimatorNode(
        context=ros_context, namespace="/right",
        parameter_overrides=[Parameter("shoe.contour_x", value=[0.0, 0.1, 0.2]),
                             Parameter("shoe.contour_y", value=[0.0, 0.0, 0.0])])
    io = Node("ce_test_io", context=ros_context)
    patches: list = []
    bad_patches: list = []
    images: list = []
    diags: list = []
    io.create_subscription(ContactPatch, "/left/contact_patch", patches.append, STATE_QOS)
    io.create_subscription(ContactPatch, "/right/contact_patch", bad_patches.append, STATE_QOS)
    io.create_subscription(Image, "/left/contact_patch/image", images.append, 10)
    io.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    pub = io.create_publisher(SmartShoe, "/left/shoe/state", STATE_QOS)
    pub_r = io.create_publisher(SmartShoe, "/right/shoe/state", STATE_QOS)
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (node, bad, io):
        ex.add_node(n)
    th = threading.Thread(target=ex.spin, daemon=True)
    th.start()
    try:
        assert _wait(lambda: pub.get_subscription_count() > 0 and
                     io.count_publishers("/left/contact_patch") > 0)
        res = node.set_parameters([Parameter("available_mu", value=-1.0)])[0]
        assert not res.successful
        shoe = SyntheticShoe.from_geometry(GEOM["contour_x"], GEOM["contour_y"],
                                           GEOM["pressure_rows_x"], GEOM["pressure_cols_y"],
                                           GEOM["pressure_cell_area"])
        for k in range(6):
            fn = 5.0 if k == 5 else 700.0  # last frame: swing
            s, _ = shoe.frame(10.0 + 0.01 * k, stance_pressure(0.4), shear=(50.0, 0.0),
                              normal_force=fn)
            m = SmartShoe()
            m.header.stamp.sec = 10
            m.header.stamp.nanosec = int(k * 1e7)
            m.header.frame_id = "left_shoe"
            m.side = "left"
            h, f = s.heel, s.forefoot
            m.heel_wrench.force.x, m.heel_wrench.force.y, m.heel_wrench.force.z = h[:3]
            m.heel_wrench.torque.x, m.heel_wrench.torque.y, m.heel_wrench.torque.z = h[3:]
            m.forefoot_wrench.force.x, m.forefoot_wrench.force.y, m.forefoot_wrench.force.z = f[:3]
            m.forefoot_wrench.torque.x, m.forefoot_wrench.torque.y = f[3], f[4]
            m.forefoot_wrench.torque.z = f[5]
            m.pressure = s.pressure.astype(np.float32)
            m.cell_x = s.cell_x.astype(np.float32)
            m.cell_y = s.cell_y.astype(np.float32)
            m.cell_area = s.cell_area.astype(np.float32)
            pub.publish(m)
            pub_r.publish(m)
        # default patch_rate 10 Hz, frames 10 ms apart: solves at 0 ms and the swing frame
        # (50 ms); 10-40 ms hold the first patch's grids; image_rate 10 Hz: the first solve's
        assert _wait(lambda: len(patches) >= 6 and len(bad_patches) >= 6 and len(images) >= 1)
        p = patches[0]
        assert p.model == ContactPatch.MODEL_QUASI_STATIC and p.in_contact
        assert p.header.frame_id == "left_shoe" and p.header.stamp.sec == 10
        assert len(p.normal_pressure) == p.rows * p.cols == len(p.cell_state)
        assert abs(p.normal_force - 700.0) < 1e-6 and abs(p.rcof - 50.0 / 700.0) < 1e-6
        assert all(np.array_equal(q.normal_pressure, p.normal_pressure) for q in patches[1:5])
        assert [q.header.stamp.nanosec for q in patches[:4]] == [0, 10**7, 2 * 10**7, 3 * 10**7]
        assert all(abs(q.normal_force - 700.0) < 1e-6 for q in patches[1:5])
        last = patches[5]
        assert last.model == ContactPatch.MODEL_NONE and not last.in_contact
        assert len(last.normal_pressure) == 0
        assert all(b.model == ContactPatch.MODEL_NONE and b.rows == 0 for b in bad_patches)
        img = images[0]
        assert img.encoding == "rgb8" and len(img.data) == img.height * img.step
        assert _wait(lambda: any(
            st.name == "contact_estimator: right" and st.level == b"\x02" and
            "contour" in st.message for d in diags for st in d.status), timeout=5.0)
        assert any(st.name == "contact_estimator: left" for d in diags for st in d.status)
    finally:
        ex.shutdown()
        th.join(timeout=5.0)
        for n in (node, bad, io):
            n.destroy_node()
