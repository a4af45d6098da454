"""ROS integration: slip_detector node in /left on sim time; LegImu in, SlipState out."""

from __future__ import annotations

import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from slip_detection.core.synthetic import SlipSpec, synthetic_walk

from slip_msgs.msg import GaitEvent, LegImu, SlipState

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[3]
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                 reliability=ReliabilityPolicy.RELIABLE)
T0_NS = 1_700_000_000_000_000_000


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _leg_imu(row, stamp_ns: int, side: str) -> LegImu:
    m = LegImu()
    m.header.stamp = _stamp(stamp_ns)
    m.header.frame_id = f"{side}_leg"
    m.side = side
    _t, w_s, w_t, w_h, s1x, s1y, s2x, s2y, t1x, t1y, t2x, t2y, hx, hy = (float(v) for v in row)
    for sample, w, ax, ay in ((m.thigh_proximal, w_t, t1x, t1y), (m.thigh_distal, w_t, t2x, t2y),
                              (m.shank_proximal, w_s, s1x, s1y), (m.shank_distal, w_s, s2x, s2y),
                              (m.heel, w_h, hx, hy)):
        sample.stamp = m.header.stamp
        sample.angular_velocity.z = w
        sample.linear_acceleration.x = ax
        sample.linear_acceleration.y = ay
    return m


def _start_detector(ros_env, rate_hz: float) -> subprocess.Popen:
    """slip_detector in /left on sim time with the seed-default params."""
    cmd = ["slip_detector", "--ros-args", "-r", "__ns:=/left",
           "--params-file", str(ROOT / "config/subject.yaml"),
           "--params-file", str(ROOT / "config/slip_detector.yaml"),
           "-p", "use_sim_time:=true", "-p", f"sample_rate_hz:={rate_hz}"]
    return subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def _spin(node: Node, ros_context) -> SingleThreadedExecutor:
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    return executor


def _stop(proc: subprocess.Popen, executor: SingleThreadedExecutor, node: Node) -> str:
    """SIGINT the detector (kill after 15 s), stop our executor; the detector's output."""
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    executor.shutdown()
    node.destroy_node()
    return str(out)


def test_node_detects_the_slip_and_reports(ros_env, ros_context):
    walk = synthetic_walk(n_strides=3, slips={2: SlipSpec()}, gyro_noise=0.01,
                          accel_noise=0.05, seed=5, rate_hz=250.0)
    proc = _start_detector(ros_env, 250.0)
    node = Node("slip_detector_test", context=ros_context)
    states: list[SlipState] = []
    events: list[GaitEvent] = []
    diags: list[DiagnosticArray] = []
    state_sub = node.create_subscription(SlipState, "/left/slip_state", states.append, QOS)
    node.create_subscription(GaitEvent, "/left/gait_event", events.append, QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    pub = node.create_publisher(LegImu, "/left/imu/leg", QOS)
    clock = node.create_publisher(Clock, "/clock", 10)
    client = node.create_client(SetParameters, "/left/slip_detector/set_parameters")
    executor = _spin(node, ros_context)
    try:
        end = time.monotonic() + 30.0
        # both directions matched (SlipState back to us too) before streaming
        while (pub.get_subscription_count() == 0 or state_sub.get_publisher_count() == 0
               or not client.service_is_ready()):
            assert time.monotonic() < end, "slip_detector did not come up"
            assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
            time.sleep(0.1)
        # a bad value is refused with a reason, a good one accepted
        bad = Parameter(name="events.min_stride_time", value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=5.0))
        res = client.call(SetParameters.Request(parameters=[bad]), timeout_sec=10.0)
        assert res is not None and not res.results[0].successful
        assert "max_stride_time" in res.results[0].reason
        # stream the walk in real time (250 Hz) with /clock following the stamps
        n = len(walk.data)
        start = time.monotonic()
        for i, row in enumerate(walk.data):
            ns = T0_NS + round(float(row[0]) * 1e9)
            if i % 3 == 0:
                clock.publish(Clock(clock=_stamp(ns)))
            pub.publish(_leg_imu(row, ns, "left"))
            lag = start + i * 4e-3 - time.monotonic()
            if lag > 0:
                time.sleep(lag)
        # the last second of /clock keeps the diagnostics timer going
        last_ns = T0_NS + round(float(walk.data[-1, 0]) * 1e9)
        end = time.monotonic() + 15.0
        while (len(states) < n or not diags) and time.monotonic() < end:
            last_ns += 50_000_000
            clock.publish(Clock(clock=_stamp(last_ns)))
            time.sleep(0.05)
    finally:
        out = _stop(proc, executor, node)
    assert proc.returncode in (0, -signal.SIGINT), out
    assert len(states) == n, out
    assert states[0].header.stamp == _stamp(T0_NS + round(float(walk.data[0, 0]) * 1e9))
    detected = [s for s in states if s.slip_detected]
    assert detected, "the slip of stride 2 was not detected"
    det_ns = detected[0].detection_stamp.sec * 10**9 + detected[0].detection_stamp.nanosec
    hs_true_ns = T0_NS + round(walk.heel_strikes[2] * 1e9)
    assert 0 <= det_ns - hs_true_ns <= 90_000_000
    assert all(s.in_stance for s in detected if s.detection_stamp == s.header.stamp)
    kinds = [e.event for e in events]
    assert kinds.count(GaitEvent.HEEL_STRIKE) == 3
    status = [st for d in diags for st in d.status if st.name == "slip_detector: left"]
    assert status, "no diagnostics from slip_detector"
    keys = {kv.key for kv in status[-1].values}
    assert {"rate [Hz]", "gating rejects", "time since last sample [s]", "detections"} <= keys


def test_node_survives_bad_input_and_recovers_at_the_next_stance(ros_env, ros_context):
    """NaN samples, a bag loop (stamps jump back), a silent sensor: no crash, no false
    detection, diagnostics that say so, and the slip after them all is still detected."""
    rate = 250.0
    walk = synthetic_walk(n_strides=7, slips={5: SlipSpec()}, gyro_noise=0.01,
                          accel_noise=0.05, seed=6, rate_hz=rate)
    hs = walk.heel_strikes
    t = walk.data[:, 0]
    data = walk.data.copy()
    nan_rows = np.nonzero((t > hs[0] + 0.1) & (t < hs[0] + 0.2))[0]  # inside stance 0
    data[nan_rows, 1:] = np.nan
    # stream: strides 0-1, then a loop back to the start of the bag (0.6 s of old stamps),
    # then the rest; before stride 3 the sensor goes silent for 2 s of /clock: longer than
    # the 1 s diagnostics period plus the 0.5 s 'no LegImu' threshold, so a report falls in
    # the silence with the sample overdue whatever the timer's phase (with 1.2 s it missed
    # in about one run of three)
    silence_s = 2.0
    loop_at = int(np.searchsorted(t, hs[1] + 0.2))
    loop = np.arange(0, int(np.searchsorted(t, t[0] + 0.6)))
    order = np.concatenate([np.arange(loop_at), loop, np.arange(loop_at, len(t))])
    silent_after = float(hs[3] - 0.3)
    proc = _start_detector(ros_env, rate)
    node = Node("slip_detector_bad_input_test", context=ros_context)
    states: list[SlipState] = []
    diags: list[DiagnosticArray] = []
    state_sub = node.create_subscription(SlipState, "/left/slip_state", states.append, QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 100)
    pub = node.create_publisher(LegImu, "/left/imu/leg", QOS)
    clock = node.create_publisher(Clock, "/clock", 10)
    executor = _spin(node, ros_context)
    try:
        end = time.monotonic() + 30.0
        while pub.get_subscription_count() == 0 or state_sub.get_publisher_count() == 0:
            assert time.monotonic() < end, "slip_detector did not come up"
            assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
            time.sleep(0.1)
        clock_ns = T0_NS
        silenced = False
        for k, i in enumerate(order):
            row = data[i]
            ns = T0_NS + round(float(walk.data[i, 0]) * 1e9)
            clock_ns = max(clock_ns, ns)
            if not silenced and k > loop_at + len(loop) and walk.data[i, 0] > silent_after:
                silenced = True  # silence_s of /clock without LegImu
                for _ in range(round(silence_s / 0.05)):
                    clock_ns += 50_000_000
                    clock.publish(Clock(clock=_stamp(clock_ns)))
                    time.sleep(0.05)
                continue
            if silenced and walk.data[i, 0] <= silent_after + silence_s:
                continue  # the samples of the silent stretch are lost
            if k % 3 == 0:
                clock.publish(Clock(clock=_stamp(clock_ns)))
            pub.publish(_leg_imu(row, ns, "left"))
            time.sleep(1.0 / rate)
        end = time.monotonic() + 10.0
        while time.monotonic() < end:
            clock_ns += 50_000_000
            clock.publish(Clock(clock=_stamp(clock_ns)))
            time.sleep(0.05)
            if diags and any(kv.key == "time jumps" for d in diags[-1:] for st in d.status
                             for kv in st.values) and len(diags) > 8:
                break
    finally:
        out = _stop(proc, executor, node)
    assert proc.returncode in (0, -signal.SIGINT), out
    detections = {(s.heel_strike_stamp.sec, s.heel_strike_stamp.nanosec, s.detection_stamp.sec,
                   s.detection_stamp.nanosec) for s in states if s.slip_detected}
    assert len(detections) == 1, f"expected only the slip of stride 5, got {detections}"
    _, _, dsec, dnsec = detections.pop()
    det_ns = dsec * 10**9 + dnsec
    assert 0 <= det_ns - (T0_NS + round(hs[5] * 1e9)) <= 90_000_000
    status = [st for d in diags for st in d.status if st.name == "slip_detector: left"]
    silent = [k for k, st in enumerate(status)
              if st.level == DiagnosticStatus.ERROR and "no LegImu" in st.message]
    assert silent, "the silent sensor was not reported"
    # data back after the silence: a warning (recovered, the counters say why), not OK
    back = [st for st in status[silent[0]:] if st.level == DiagnosticStatus.WARN]
    assert back and "input problems" in back[0].message
    last = {kv.key: kv.value for kv in status[-1].values}
    assert int(last["invalid samples"]) >= len(nan_rows) - 1
    assert int(last["time jumps"]) >= 1
