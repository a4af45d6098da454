"""gait_sim node mode: a short live trial publishes sensors, ground truth and /clock."""

import itertools
import os
import subprocess
import sys
import time

import pytest


@pytest.mark.ros
def test_node_publishes_live_trial(ros_context, ros_env):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from slip_msgs.msg import GroundTruthBody

    got = {"imu": [], "body": [], "clock": []}
    io = Node("gait_sim_test_io", context=ros_context)
    io.create_subscription(Imu, "/left/imu/heel", lambda m: got["imu"].append(m),
                           qos_profile_sensor_data)
    io.create_subscription(GroundTruthBody, "/ground_truth/body",
                           lambda m: got["body"].append(m), 100)
    io.create_subscription(Clock, "/clock", lambda m: got["clock"].append(m), 100)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(io)
    env = dict(ros_env)
    env.setdefault("PYTHONPATH", os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen(
        [sys.executable, "-m", "gait_sim.cli", "node", "--duration", "4.0", "--rate", "100",
         "--realtime-factor", "1.0", "--seed", "1"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 40.0
        while time.monotonic() < deadline and proc.poll() is None:
            ex.spin_once(timeout_sec=0.05)
        for _ in range(20):
            ex.spin_once(timeout_sec=0.05)
    finally:
        if proc.poll() is None:
            proc.terminate()
        out = proc.communicate(timeout=10)[0].decode(errors="replace")
        io.destroy_node()
    assert proc.returncode == 0, out
    assert len(got["imu"]) > 50, out
    assert got["imu"][0].header.frame_id == "left_heel"
    assert len(got["body"]) > 50
    assert len(got["clock"]) > 50
    stamps = [c.clock.sec + c.clock.nanosec * 1e-9 for c in got["clock"]]
    assert all(b > a for a, b in itertools.pairwise(stamps))
