"""End-to-end ingest test: raw-sensor bag -> slip_bag play -> both ingest nodes (slip_pipeline)
-> slip_bag record; every input sample must come out exactly once, in order, with the right
content (mounting rotations applied, wrenches moved to the shoe origin).
"""

from __future__ import annotations

import itertools
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import Imu
from slip_bringup.bag_io import BagReader, BagWriter
from slip_bringup.node_utils import ns_to_stamp

from slip_msgs.msg import PressureArray

pytestmark = [pytest.mark.ros, pytest.mark.slow]

IMUS = ("thigh_proximal", "thigh_distal", "shank_proximal", "shank_distal", "heel")
N = 300  # samples per sensor
PERIOD_NS = 1_000_000  # 1 kHz
T0_NS = 1_700_000_000_000_000_000
OUT_TOPICS = ["/left/imu/leg", "/right/imu/leg", "/left/shoe/state", "/right/shoe/state"]


def imu_value(side: str, imu: int, k: int) -> tuple[float, ...]:
    base = k * 0.001 + imu * 10.0 + (100.0 if side == "right" else 0.0)
    return (base + 0.1, base + 0.2, base + 0.3, base + 0.4, base + 0.5, base + 0.6)


def write_raw_bag(path: Path) -> None:
    rng = np.random.default_rng(7)
    with BagWriter(path, metadata={"test": {"what": "raw ingest fixture"}}) as bag:
        for k in range(N):
            t = T0_NS + k * PERIOD_NS
            for side in ("left", "right"):
                for i, name in enumerate(IMUS):
                    jitter = int(rng.integers(-150_000, 150_000))  # within the 0.5 ms tolerance
                    m = Imu()
                    m.header.stamp = ns_to_stamp(t + jitter)
                    m.header.frame_id = f"{side}_{name}"
                    v = imu_value(side, i, k)
                    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = v[:3]
                    (m.linear_acceleration.x, m.linear_acceleration.y,
                     m.linear_acceleration.z) = v[3:]
                    bag.write(f"/{side}/imu/{name}", m, t + jitter)
                for j, wname in enumerate(("heel_wrench", "forefoot_wrench")):
                    w = WrenchStamped()
                    w.header.stamp = ns_to_stamp(t)
                    w.wrench.force.x, w.wrench.force.z = 10.0 + j, 100.0 + k
                    w.wrench.torque.y = 1.0
                    bag.write(f"/{side}/shoe/{wname}", w, t)
                p = PressureArray()
                p.header.stamp = ns_to_stamp(t)
                p.pressure = [float(k + c) for c in range(32)]
                p.cell_x = [0.01 * c for c in range(32)]
                p.cell_y = [0.0] * 32
                p.cell_area = [2e-4] * 32
                bag.write(f"/{side}/shoe/pressure", p, t)


def _wait_graph(node: Any, pred: Any, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _stop(proc: subprocess.Popen[str], timeout: float = 20.0) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


@pytest.mark.parametrize("mode", ["multi", "single"])
def test_every_sample_once_in_order(tmp_path: Path, ros_env: dict[str, str],
                                    ros_context: Any, mode: str) -> None:
    import rclpy

    raw = tmp_path / "raw.mcap"
    out = tmp_path / "out.mcap"
    write_raw_bag(raw)
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    node = rclpy.create_node("ingest_test_observer", context=ros_context)
    diagnostics: dict[str, str] = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            diagnostics[st.name] = st.message + " " + ", ".join(
                f"{v.key}={v.value}" for v in st.values)

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    launch = ["slip_pipeline", "launch", "ingest"] + (["--single-process"] if mode == "single"
                                                       else [])
    pipeline = subprocess.Popen(launch, env=ros_env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    recorder = subprocess.Popen(["slip_bag", "record", "-o", str(out), *OUT_TOPICS],
                                env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
    try:
        # the recorder subscribed, and every ingest node's own publisher has matched it (from
        # its diagnostics): frames published before that match would be lost (volatile)
        frames_keys = [f"{n}: {s} frames" for n in ("imu_ingest", "shoe_ingest")
                       for s in ("left", "right")]
        _wait_graph(node, lambda: all("output_subscribers=1" in diagnostics.get(k, "")
                                      for k in frames_keys),
                    90, "the ingest nodes' outputs to match the recorder")
        play = subprocess.run(
            # every played topic must have matched its ingest subscriber before the first message
            ["slip_bag", "play", str(raw), "-q", "--wait-for-subscribers", "1", "--settle", "2"],
            env=ros_env, capture_output=True, text=True, timeout=120)
        assert play.returncode == 0, play.stdout + play.stderr
        # the nodes may still work through their queues: wait until every ingest reports all
        # N frames in its diagnostics (or nothing moved for 15 s), then give the recorder 2 s
        last, since = "", time.monotonic()
        while time.monotonic() - since < 15.0:
            now = " ".join(diagnostics.get(k, "") for k in frames_keys)
            if all(f"frames={N}," in diagnostics.get(k, "") for k in frames_keys):
                break
            if now != last:
                last, since = now, time.monotonic()
            time.sleep(0.2)
        time.sleep(2.0)
    finally:
        rec_log = _stop(recorder)
        pipe_log = _stop(pipeline)
        executor.shutdown()
        node.destroy_node()
    report = "\n".join(f"{k}: {v}" for k, v in sorted(diagnostics.items()))
    report += "\nplay: " + play.stdout + play.stderr
    assert pipeline.returncode == 0, pipe_log
    assert out.exists(), rec_log

    reader = BagReader(out)
    by_topic: dict[str, list[Any]] = {t: [] for t in OUT_TOPICS}
    for rec in reader.messages():
        by_topic[rec.topic].append(rec.msg)
    assert reader.damage is None

    for side in ("left", "right"):
        legs = by_topic[f"/{side}/imu/leg"]
        got_k = sorted(round((m.heel.angular_velocity.x - 40.1 - (100 if side == "right" else 0))
                             / 0.001) for m in legs)
        missing = sorted(set(range(N)) - set(got_k))
        report += f"\n{side}: missing samples {missing[:40]}"
        assert len(legs) == N, f"{side}: {len(legs)} LegImu frames for {N} samples\n{report}"
        assert [m.sequence for m in legs] == list(range(N))
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in legs]
        assert all(b > a for a, b in itertools.pairwise(stamps))
        for k, m in enumerate(legs):
            assert abs(stamps[k] - (T0_NS + k * PERIOD_NS)) <= 150_000
            for i, name in enumerate(IMUS):
                s = getattr(m, name)
                v = np.array(imu_value(side, i, k))
                got = np.array([s.angular_velocity.x, s.angular_velocity.y,
                                s.angular_velocity.z, s.linear_acceleration.x,
                                s.linear_acceleration.y, s.linear_acceleration.z])
                # config/imu_ingest.yaml: left = segment frame; right leg sensors are turned
                # 180 deg about the segment x axis (y, z flip)
                expected = v if side == "left" else v * np.array([1, -1, -1, 1, -1, -1])
                assert np.allclose(got, expected), (side, k, name, got, expected)
        shoes = by_topic[f"/{side}/shoe/state"]
        assert len(shoes) == N
        assert [m.sequence for m in shoes] == list(range(N))
        for k, m in enumerate(shoes):
            assert list(m.pressure) == [float(k + c) for c in range(32)]
            # heel sensor at x = 0.045, z = 0.015: M_y(origin) = M_y + z F_x - x F_z
            assert m.heel_wrench.force.z == 100.0 + k
            assert np.isclose(m.heel_wrench.torque.y, 1.0 + 0.015 * 10.0 - 0.045 * (100.0 + k))
            assert np.isclose(m.forefoot_wrench.torque.y,
                              1.0 + 0.015 * 11.0 - 0.195 * (100.0 + k))
