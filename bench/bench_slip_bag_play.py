"""Benchmark: ``slip_bag play --fast`` throughput with a subscriber counting arrivals.

Generates (in a temp dir) a bag of sensor_msgs/Imu at 1 kHz on 10 topics (the five IMUs of
both legs), plays it with ``slip_bag play --fast --wait-for-subscribers 1`` in a subprocess,
and counts in this process, with reliable keep-all raw subscriptions, what arrives. Prints the
player's publish rate, the end-to-end delivery rate, and lost / duplicated / out-of-order
counts. Also plays the bag in real time (``--rate 1``) and prints the publish lateness.

    python bench/bench_slip_bag_play.py [--seconds 5] [--skip-realtime]
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import os
import re
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

SIDES = ("left", "right")
IMUS = ("thigh_proximal", "thigh_distal", "shank_proximal", "shank_distal", "heel")
TOPICS = [f"/{s}/imu/{i}" for s in SIDES for i in IMUS]


def make_bag(path: Path, seconds: float) -> int:
    from sensor_msgs.msg import Imu
    from slip_bringup.bag_io import BagWriter

    n = int(seconds * 1000)
    with BagWriter(path, metadata={"bench": {"rate_hz": "1000", "topics": "10"}}) as bag:
        for i in range(n):
            t = 1_000_000_000 + i * 1_000_000
            for k, topic in enumerate(TOPICS):
                m = Imu()
                m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
                m.header.frame_id = topic
                m.orientation_covariance[0] = -1.0
                m.angular_velocity.z = float(i)  # sample index, recovered by the counter
                m.linear_acceleration.x = float(k)
                bag.write(topic, m, t)
    return n * len(TOPICS)


class Counter:
    """Raw keep-all reliable subscriptions; records the sample index of every arrival."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Imu

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("bench_counter", context=self.context)
        self.arrivals: dict[str, list[int]] = {t: [] for t in TOPICS}
        self.first: float | None = None
        self.last = 0.0
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        for topic in TOPICS:
            self.node.create_subscription(Imu, topic, self._cb(topic), qos, raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _cb(self, topic: str) -> Any:
        # angular_velocity.z offset in the CDR of an Imu whose frame_id is the topic name
        frame = topic.encode() + b"\0"
        off = 4 + 8 + 4 + len(frame)
        off += (-(off - 4)) % 8  # align 8 (relative to the CDR body)
        off += 32 + 72 + 16  # orientation, orientation_covariance, angular_velocity x, y
        arrivals = self.arrivals[topic]

        def callback(data: bytes) -> None:
            now = time.monotonic()
            if self.first is None:
                self.first = now
            self.last = now
            arrivals.append(int(struct.unpack_from("<d", data, off)[0]))

        return callback

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        with contextlib.suppress(ExternalShutdownException):
            self.executor.spin()

    def total(self) -> int:
        return sum(len(v) for v in self.arrivals.values())

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.thread.join(timeout=2.0)
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def run_play(bag: Path, env: dict[str, str], extra: list[str]) -> str:
    cmd = [sys.executable, "-m", "slip_bringup.slip_bag", "play", str(bag), "-q",
           "--wait-for-subscribers", "1", "--wait-timeout", "60", "--ack-timeout", "60", *extra]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    if res.returncode != 0:
        raise SystemExit(f"slip_bag play failed ({res.returncode}): {res.stderr}")
    return res.stdout


def measure(bag: Path, n_expected: int, domain: int, env: dict[str, str], extra: list[str],
            label: str) -> None:
    counter = Counter(domain)
    try:
        out = run_play(bag, env, extra)
        # wait until arrivals stop (keep-all readers may still hold a backlog)
        quiet_since = time.monotonic()
        seen = -1
        while time.monotonic() - quiet_since < 1.0:
            total = counter.total()
            if total != seen:
                seen = total
                quiet_since = time.monotonic()
            time.sleep(0.05)
    finally:
        counter.close()
    per_n = n_expected // len(TOPICS)
    lost = dup = disorder = 0
    for arr in counter.arrivals.values():
        unique = set(arr)
        lost += per_n - len(unique & set(range(per_n)))
        dup += len(arr) - len(unique)
        disorder += sum(1 for a, b in itertools.pairwise(arr) if b <= a)
    m = re.search(r"published (\d+) messages in ([\d.]+) s \((\d+) msg/s\)", out)
    pub_rate = m.group(3) if m else "?"
    received = counter.total()
    span = (counter.last - counter.first) if counter.first is not None else 0.0
    e2e = received / span if span > 0 else 0.0
    print(f"[{label}] bag: {n_expected} sensor_msgs/Imu on {len(TOPICS)} topics at 1 kHz")
    print(f"[{label}] slip_bag play publish rate: {pub_rate} msg/s")
    print(f"[{label}] delivered to a raw reliable keep-all subscriber: {received} "
          f"({e2e:.0f} msg/s first-to-last arrival)")
    print(f"[{label}] lost: {lost}, duplicated: {dup}, out of order: {disorder}")
    timing = re.search(r"timing: (.*)", out)
    if timing:
        print(f"[{label}] {timing.group(1)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="bag length (1 kHz x 10)")
    parser.add_argument("--skip-realtime", action="store_true", help="only the --fast run")
    args = parser.parse_args()
    base = int(os.environ.get("SLIPGUARD_DOMAIN_BASE", "90"))
    domain = int(os.environ.get("ROS_DOMAIN_ID", str(min(101, base + 11))))
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "imu_10x1khz.mcap"
        t0 = time.monotonic()
        n = make_bag(bag, args.seconds)
        print(f"[gen] wrote {n} messages ({bag.stat().st_size / 1e6:.1f} MB) in "
              f"{time.monotonic() - t0:.2f} s")
        measure(bag, n, domain, env, ["--fast"], "fast")
        if not args.skip_realtime:
            measure(bag, n, domain, env, [], "rate 1")


if __name__ == "__main__":
    main()
