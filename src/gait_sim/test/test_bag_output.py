"""CDR encoding against rclpy, and a short trial written to a bag and read back."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from gait_sim import cdr
from slip_msgs.msg import (
    GaitEvent,
    GroundTruthBody,
    GroundTruthContact,
    GroundTruthSlip,
    PressureArray,
)


def test_imu_cdr_decodes_with_rclpy():
    data = cdr.imu(1_500_000_123, "left_heel", [0.1, -0.2, 0.3], [9.7, 0.1, -0.3],
                   [1e-5] * 9, [2e-3] * 9)
    m = deserialize_message(data, Imu)
    assert m.header.stamp.sec == 1 and m.header.stamp.nanosec == 500_000_123
    assert m.header.frame_id == "left_heel"
    assert m.orientation.w == 1.0 and m.orientation_covariance[0] == -1.0
    assert list(m.angular_velocity.__slots__) and m.angular_velocity.z == pytest.approx(0.3)
    assert m.linear_acceleration.x == pytest.approx(9.7)
    assert m.linear_acceleration_covariance[8] == pytest.approx(2e-3)


def test_all_message_types_decode_with_rclpy():
    w = deserialize_message(cdr.wrench_stamped(10, "right_shoe_heel_ft",
                                               [1, 2, 3, 4, 5, 6]), WrenchStamped)
    assert w.header.frame_id == "right_shoe_heel_ft" and w.wrench.torque.z == 6.0
    p = deserialize_message(cdr.pressure_array(7, "left_shoe", [1.5, 2.5], [0.1, 0.2],
                                               [0.0, 0.01], [2e-4, 2e-4]), PressureArray)
    assert list(p.pressure) == [1.5, 2.5] and p.cell_area[1] == pytest.approx(2e-4)
    s = deserialize_message(cdr.ground_truth_slip(5, "left", True, False, 3_000_000_000,
                                                  0.1, 0.2, 0.3, 1.05, 0.75), GroundTruthSlip)
    assert (s.side, s.in_contact, s.slipping) == ("left", True, False)
    assert s.slip_onset_stamp.sec == 3 and s.mu_dynamic == 0.75 and s.y_s == 0.3
    c = deserialize_message(cdr.ground_truth_contact(5, "right", True, 700.0, -50.0,
                                                     [0.1, 0.0, 0.002], True),
                            GroundTruthContact)
    assert c.header.frame_id == "right_shoe" and c.cop.x == 0.1 and c.slipping
    b = deserialize_message(cdr.ground_truth_body(5, 3, (1.0, 0.0, 0.9), (1.2, 0.0, 0.1),
                                                  0.7, ["a", "bc"], [0.1, 0.2], [1.0, 2.0]),
                            GroundTruthBody)
    assert b.phase == 3 and b.com.z == 0.9 and list(b.joint_names) == ["a", "bc"]
    assert list(b.joint_velocities) == [1.0, 2.0]
    e = deserialize_message(cdr.gait_event(9, "left", 4, math.nan, 0.0), GaitEvent)
    assert e.event == GaitEvent.SLIP_ONSET and math.isnan(e.stride_time)
    k = deserialize_message(cdr.clock(2_000_000_001), Clock)
    assert k.clock.sec == 2 and k.clock.nanosec == 1


def test_trial_bag_round_trip(tmp_path):
    from gait_sim.bag_output import write_trial
    from gait_sim.core.trial import TrialConfig
    from slip_bringup.bag_io import BagReader

    path = tmp_path / "t.mcap"
    summary = write_trial(TrialConfig(duration=1.5, rate=100.0, seed=4), path)
    assert not summary.fell
    r = BagReader(path)
    topics = {t.topic: t for t in r.topics()}
    for side in ("left", "right"):
        for imu in ("thigh_proximal", "thigh_distal", "shank_proximal", "shank_distal", "heel"):
            assert topics[f"/{side}/imu/{imu}"].type_name == "sensor_msgs/msg/Imu"
            assert topics[f"/{side}/imu/{imu}"].count == 150
        assert topics[f"/{side}/shoe/pressure"].type_name == "slip_msgs/msg/PressureArray"
        assert f"/ground_truth/{side}/gait_event" in topics
    assert topics["/ground_truth/body"].count == 150
    meta = r.metadata()
    assert meta["gait_sim"]["seed"] == "4" and meta["gait_sim"]["speed"] == "1.2"
    assert meta["gait_sim_result"]["fell"] == "false"
    msgs = list(r.messages(topics=["/right/imu/heel"]))
    m = msgs[50].msg
    assert m.header.frame_id == "right_heel"
    assert abs(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - msgs[50].log_time_ns * 1e-9) \
        < 2e-3
    events = [x.msg for x in r.messages(topics=["/ground_truth/left/gait_event",
                                               "/ground_truth/right/gait_event"])]
    kinds = {e.event for e in events}
    assert GaitEvent.HEEL_STRIKE in kinds and GaitEvent.TOE_OFF in kinds
    body = list(r.messages(topics=["/ground_truth/body"]))[-1].msg
    assert len(body.joint_angles) == 6 and 0.8 < body.com.z < 1.2
    press = list(r.messages(topics=["/left/shoe/pressure"]))[40].msg
    assert len(press.pressure) == 32 and min(press.pressure) >= 0.0
    _ = np


def test_truth_rate_thins_ground_truth_only(tmp_path):
    from gait_sim.bag_output import write_trial
    from gait_sim.core.trial import TrialConfig
    from slip_bringup.bag_io import BagReader

    path = tmp_path / "t.mcap"
    write_trial(TrialConfig(duration=1.0, rate=200.0, truth_rate=50.0, seed=1), path)
    counts = {t.topic: t.count for t in BagReader(path).topics()}
    assert counts["/left/imu/heel"] == 200
    assert counts["/ground_truth/body"] == 50
    assert counts["/ground_truth/right/slip"] == 50
    with pytest.raises(Exception, match="truth_rate"):
        write_trial(TrialConfig(duration=1.0, rate=200.0, truth_rate=70.0), tmp_path / "x.mcap")
