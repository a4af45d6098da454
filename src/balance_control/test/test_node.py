"""balance_controller node on loopback: messages in, RecoveryTarget/AssistCommand out."""

from __future__ import annotations

import math
import threading
import time

import pytest

pytestmark = pytest.mark.ros


def _stamp(msg, t: float) -> None:
    msg.sec = math.floor(t)
    msg.nanosec = round((t - math.floor(t)) * 1e9)


def test_node_slip_replay(ros_context) -> None:
    from balance_control.balance_controller import STATE_QOS, BalanceController
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from slip_msgs.msg import AssistCommand, ContactPatch, RecoveryTarget, SlipState

    node = BalanceController(
        context=ros_context,
        parameter_overrides=[Parameter("diagnostics_period", value=0.2)],
    )
    io = Node("bc_test_io", context=ros_context)
    targets: list = []
    commands: list = []
    diags: list = []
    io.create_subscription(RecoveryTarget, "/balance/recovery_target", targets.append, STATE_QOS)
    io.create_subscription(AssistCommand, "/rokad/assist_command", commands.append, STATE_QOS)
    io.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    pub_r = io.create_publisher(SlipState, "/right/slip_state", STATE_QOS)
    pub_l = io.create_publisher(SlipState, "/left/slip_state", STATE_QOS)
    pub_c = io.create_publisher(ContactPatch, "/right/contact_patch", STATE_QOS)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(io)
    th = threading.Thread(target=ex.spin, daemon=True)
    th.start()
    try:
        deadline = time.time() + 10.0
        while (
            pub_r.get_subscription_count() == 0 or not io.count_publishers("/rokad/assist_command")
        ) and time.time() < deadline:
            time.sleep(0.05)
        # a parameter outside its range is refused with a reason
        res = node.set_parameters([Parameter("control.k1", value=0.5)])[0]
        assert not res.successful and "k1" in res.reason
        res = node.set_parameters([Parameter("control.k1", value=2.0)])[0]
        assert res.successful and node.recovery.config.controller.k1 == 2.0
        res = node.set_parameters([Parameter("assist.device_side", value="middle")])[0]
        assert not res.successful and "device_side" in res.reason
        for i in range(120):
            t = 100.0 + 0.005 * i
            slipping = 100.1 <= t < 100.45
            m = SlipState()
            _stamp(m.header.stamp, t)
            m.side = "right"
            m.in_stance = True
            m.slip_detected = slipping
            if t >= 100.1:
                _stamp(m.detection_stamp, 100.1)
            _stamp(m.heel_strike_stamp, 100.0)
            m.xdot_s = 0.6 if slipping else 0.0
            m.x_s = 0.05 * (t - 100.0)
            m.q1, m.q2, m.v_hip = 0.1, -0.2, 1.2
            m.q1 = math.nan if i == 60 else m.q1  # one bad EKF sample
            pub_r.publish(m)
            other = SlipState()
            _stamp(other.header.stamp, t)
            other.side = "left"
            other.in_stance = False
            pub_l.publish(other)
            if i < 40:  # ContactPatch stops: model ZMP fallback
                c = ContactPatch()
                _stamp(c.header.stamp, t)
                c.side = "right"
                c.in_contact = True
                c.cop.x = 0.06
                c.normal_force = 600.0
                pub_c.publish(c)
            time.sleep(0.002)
        deadline = time.time() + 10.0
        seen = -1
        while time.time() < deadline:  # until the outputs stop arriving
            time.sleep(0.3)
            if len(commands) == seen and len(targets) == seen and diags:
                break
            seen = len(commands)

        def last_kv() -> dict:
            return {v.key: v.value for v in diags[-1].status[0].values} if diags else {}

        end = time.time() + 3.0  # a diagnostics period after the last input
        while time.time() < end and (last_kv().get("slip_states_in_right") != "120" or int(
                last_kv().get("assist_commands_out", "0")) < len(commands)):
            time.sleep(0.1)
        counts = last_kv()
    finally:
        ex.shutdown()
        node.destroy_node()
        io.destroy_node()
    # idle steps at output_rate_idle (100 Hz: every other 5 ms sample), every step in a recovery
    # or while the clutch is pre-engaged (zero-authority standby in the device leg's stance)
    assert 60 <= len(targets) <= 125 and len(commands) == len(targets)
    engaged = [c for c in commands if c.mode == AssistCommand.MODE_IMPEDANCE
               and c.torque_limit > 0.0]
    assert engaged, "slip on the device leg must engage the assist"
    phases = {c.assist_phase for c in engaged}
    assert AssistCommand.ASSIST_PRIMARY_FLEXION in phases
    assert AssistCommand.ASSIST_SECONDARY_EXTENSION in phases
    for c in commands:
        assert c.side == "right"
        assert 0.0 <= c.torque_limit <= 90.0 and abs(c.feedforward_torque) <= c.torque_limit
        assert 0.0 <= c.knee_angle_target <= math.radians(120.0)
        assert c.duration > 0.0
    # header stamps are the input sample times (replay-safe), not wall clock
    assert all(99.0 < c.header.stamp.sec < 102.0 for c in commands)
    assert any(t.phase == RecoveryTarget.PHASE_S3 and t.slip_active for t in targets)
    # before the detection: disengaged or the zero-authority standby (torque limit 0)
    assert all(
        c.mode == AssistCommand.MODE_DISENGAGED
        or (c.torque_limit == 0.0 and c.stiffness == 0.0 and c.feedforward_torque == 0.0)
        for c in commands
        if c.header.stamp.sec + 1e-9 * c.header.stamp.nanosec < 100.099
    )
    status = diags[-1].status[0]
    kv = {v.key: v.value for v in status.values}
    assert int(kv["zmp_fallback_steps"]) > 0
    assert int(kv["steps"]) > 0
    # raw SlipState / ContactPatch readers: every input counted, per side
    assert counts["slip_states_in_right"] == "120" and counts["slip_states_in_left"] == "120"
    assert counts["contact_patches_in_right"] == "40"
    assert counts["contact_patches_in_left"] == "0" and counts["malformed_inputs"] == "0"
    assert int(counts["assist_commands_out"]) == len(commands)


def test_executable_loads_the_params_files_with_sim_time(ros_env) -> None:
    import shutil
    import signal
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    exe = shutil.which("balance_controller") or str(
        root / "install/balance_control/lib/balance_control/balance_controller"
    )
    proc = subprocess.Popen(
        [
            exe,
            "--ros-args",
            "--params-file",
            str(root / "config/subject.yaml"),
            "--params-file",
            str(root / "config/balance_controller.yaml"),
            "-p",
            "use_sim_time:=true",
        ],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: list[str] = []
    try:
        deadline = time.time() + 20.0
        assert proc.stdout is not None
        while time.time() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "m1=" in line:
                break
        assert any("m1=62.92 kg" in ln and "z_c=1.008 m" in ln for ln in lines), lines
        assert proc.poll() is None
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
