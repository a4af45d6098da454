"""Ingest benchmark: 10 IMUs (five per leg) at 1 kHz through both imu_ingest processes.

Starts the two ``imu_ingest`` nodes as their own processes (as ``slip_pipeline`` does), a
publisher process that sends the ten raw ``sensor_msgs/Imu`` streams at 1 kHz in real time
(stamp = publication time), and counts the ``LegImu`` frames that come out. Prints the
sustained input and output rates, frames lost, stamp-to-receipt latency and the CPU share
of each ingest process (from /proc, user + system time over the measured window).

Run: ``make bench`` or ``python bench/bench_ingest.py [--seconds 20] [--rate 1000]``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
IMUS = ("thigh_proximal", "thigh_distal", "shank_proximal", "shank_distal", "heel")
CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (and its reaped children) in seconds."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def publisher(rate: float, seconds: float, ready: Any, go: Any, sent: Any) -> None:
    """Publish the ten IMU streams at ``rate`` (ready/go: mp.Event, sent: mp.Value)."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    rclpy.init()
    node = rclpy.create_node("bench_imu_publisher")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [(node.create_publisher(Imu, f"/{side}/imu/{name}", qos))
            for side in ("left", "right") for name in IMUS]
    while any(p.get_subscription_count() == 0 for p in pubs):
        time.sleep(0.05)
    ready.set()
    go.wait()
    msg = Imu()
    msg.linear_acceleration.x = 9.81
    # serialize once and patch the stamp in place: the publisher must not be the bottleneck
    template = bytearray(serialize_message(msg))
    period = 1.0 / rate
    t0 = time.monotonic()
    n = 0
    end = t0 + seconds
    while True:
        target = t0 + n * period
        if target >= end:
            break
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        sec, nsec = divmod(time.time_ns(), 1_000_000_000)
        struct.pack_into("<iI", template, 4, sec, nsec)
        data = bytes(template)
        for p in pubs:
            p.publish(data)
        n += 1
    sent.value = n * len(pubs)
    time.sleep(0.5)
    node.destroy_node()
    rclpy.try_shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=15.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    args = parser.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", "91")

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from slip_msgs.msg import LegImu

    procs = []
    for side in ("left", "right"):
        procs.append(subprocess.Popen(
            ["imu_ingest", "--ros-args", "-r", f"__ns:=/{side}",
             "--params-file", str(ROOT / "config" / "imu_ingest.yaml"),
             "-p", "input_reliability:=reliable", "-p", "input_depth:=1000"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))

    ctx = mp.get_context("spawn")
    ready, go, sent = ctx.Event(), ctx.Event(), ctx.Value("q", 0)
    pub = ctx.Process(target=publisher, args=(args.rate, args.seconds, ready, go, sent))
    pub.start()

    rclpy.init()
    node = rclpy.create_node("bench_leg_counter")
    counts = {"left": 0, "right": 0}
    lat: list[float] = []

    def on_leg(side: str) -> Any:
        def cb(data: bytes) -> None:  # raw: the counter must not be the bottleneck either
            now = time.time_ns()
            counts[side] += 1
            sec, nsec = struct.unpack_from("<iI", data, 4)
            lat.append((now - (sec * 1_000_000_000 + nsec)) * 1e-6)
        return cb

    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    for side in ("left", "right"):
        node.create_subscription(LegImu, f"/{side}/imu/leg", on_leg(side), qos, raw=True)
    # what the ingest nodes themselves say they published and dropped (their diagnostics)
    published: dict[str, dict[str, str]] = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.endswith(" frames") or st.name.endswith(" heel"):
                published[st.name] = {kv.key: kv.value for kv in st.values}

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    # the counter spins in its own thread (a spin_once loop would be the bottleneck)
    spinner = threading.Thread(target=ex.spin, daemon=True)
    spinner.start()
    deadline = time.monotonic() + 60
    while not ready.is_set() or any(node.count_publishers(f"/{s}/imu/leg") == 0
                                    for s in ("left", "right")):
        time.sleep(0.1)
        if time.monotonic() > deadline:
            sys.exit("bench_ingest: the ingest nodes did not come up within 60 s")
    cpu0 = [cpu_seconds(p.pid) for p in procs]
    assert pub.pid is not None
    pub_pid = pub.pid
    cpu_pub0, cpu_self0 = cpu_seconds(pub_pid), cpu_seconds(os.getpid())
    t0 = time.monotonic()
    go.set()
    while pub.is_alive() and time.monotonic() - t0 < args.seconds + 30:
        time.sleep(0.05)
    elapsed = time.monotonic() - t0
    cpu1 = [cpu_seconds(p.pid) for p in procs]
    cpu_pub = cpu_seconds(pub_pid) - cpu_pub0 if pub.is_alive() else float("nan")
    cpu_self = cpu_seconds(os.getpid()) - cpu_self0
    # drain what is still queued (counted, but not in the CPU window): stop after 2 s idle,
    # and at least 2.5 s so that a last diagnostics round arrives
    last_total, idle_since = -1, time.monotonic()
    drain_start = time.monotonic()
    while (time.monotonic() - idle_since < 2.0 or time.monotonic() - drain_start < 2.5) and (
            time.monotonic() - t0 < args.seconds + 60):
        time.sleep(0.05)
        total = sum(counts.values())
        if total != last_total:
            last_total, idle_since = total, time.monotonic()
    pub.join(timeout=5)
    for p in procs:
        p.terminate()
        p.wait(timeout=10)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()

    frames_expected = sent.value // len(IMUS)
    frames = sum(counts.values())
    lat.sort()
    active = args.seconds
    print(f"  (measured window {elapsed:.1f} s; machine load average "
          f"{os.getloadavg()[0]:.2f} over the last minute)")
    print(f"imu_ingest x2, {len(IMUS) * 2} IMUs at {args.rate:.0f} Hz for {args.seconds:.0f} s "
          f"(reliable QoS, one publisher process)")
    print(f"  input:  {sent.value} Imu messages = {sent.value / active:.0f} msg/s")
    print(f"  output: {frames} LegImu frames of {frames_expected} expected "
          f"(left {counts['left']}, right {counts['right']}), lost {frames_expected - frames}, "
          f"{frames / active:.0f} frames/s")
    if lat:
        print(f"  latency stamp->LegImu received: p50 {statistics.median(lat):.2f} ms, "
              f"p99 {lat[int(0.99 * (len(lat) - 1))]:.2f} ms, max {lat[-1]:.2f} ms")
    for name in sorted(published):
        v = published[name]
        if name.endswith("frames"):
            print(f"  {name}: published {v.get('frames')}, pending {v.get('pending')}")
        else:
            print(f"  {name}: accepted {v.get('accepted')}, unmatched {v.get('unmatched')}, "
                  f"rejected {v.get('rejected')}")
    for side, c0, c1 in zip(("left", "right"), cpu0, cpu1, strict=True):
        print(f"  CPU imu_ingest /{side}: {100 * (c1 - c0) / elapsed:.1f} % of one core")
    print(f"  CPU publisher: {100 * cpu_pub / elapsed:.1f} %, counter: "
          f"{100 * cpu_self / elapsed:.1f} % of one core")


if __name__ == "__main__":
    main()
