"""Tests of the slip_bag CLI: pure helpers, ``info``, and play/record over real DDS."""

from __future__ import annotations

import contextlib
import itertools
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from slip_bringup.bag_io import BagReader, BagWriter
from slip_bringup.core.mcap_bag import TopicInfo
from slip_bringup.core.playback import (
    PlaybackTimeline,
    format_info,
    lateness_summary,
    missing_subscribers,
    parse_wait_for,
    record_topic_wanted,
    topic_rate_hz,
    validate_clock_hz,
    validate_rate,
    wanted_subscribers,
)

CLI = [sys.executable, "-m", "slip_bringup.slip_bag"]


# ---------------------------------------------------------------------------------------------
# pure helpers
# ---------------------------------------------------------------------------------------------


@given(
    bag_start=st.integers(0, 10**18),
    offsets=st.lists(st.integers(0, 10**12), min_size=2, max_size=30),
    rate=st.floats(0.01, 100.0),
)
def test_timeline_is_monotone_and_scaled(bag_start, offsets, rate):
    tl = PlaybackTimeline(bag_start, 5_000, rate)
    times = sorted(bag_start + o for o in offsets)
    due = [tl.due_wall_ns(t) for t in times]
    assert due == sorted(due)
    assert tl.due_wall_ns(bag_start) == 5_000
    for t, d in zip(times, due, strict=True):
        assert abs((d - 5_000) * rate - (t - bag_start)) <= rate + 1  # rounding only
        assert abs(tl.bag_time_at(d) - t) <= rate + 1


def test_argument_validation():
    assert validate_rate(1.0) is None
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        assert "rate" in validate_rate(bad)
    assert validate_clock_hz(100.0) is None
    assert validate_clock_hz(0.0) is not None
    assert parse_wait_for(["/a=2", "/b/c=0"]) == {"/a": 2, "/b/c": 0}
    for bad in (["a=1"], ["/a"], ["/a=x"], ["/a=-1"]):
        with pytest.raises(ValueError, match="--wait-for"):
            parse_wait_for(bad)
    need = wanted_subscribers(["/a", "/b"], 1, {"/b": 3, "/clock": 1})
    assert need == {"/a": 1, "/b": 3, "/clock": 1}
    assert wanted_subscribers(["/a"], 0, {}) == {}
    assert missing_subscribers(need, {"/a": 1, "/b": 2}) == {"/b": "2/3", "/clock": "0/1"}


def test_record_topic_selection():
    import re

    assert record_topic_wanted("/x", ["/x"], None)
    assert not record_topic_wanted("/y", ["/x"], None)
    assert record_topic_wanted("/rosout", ["/rosout"], None)
    assert record_topic_wanted("/left/imu/heel", None, None)
    assert not record_topic_wanted("/rosout", None, None)
    assert not record_topic_wanted("/parameter_events", None, None)
    assert not record_topic_wanted("/a/_hidden", None, None)
    assert record_topic_wanted("/a/_hidden", None, None, include_hidden=True)
    assert not record_topic_wanted("/left/imu/heel", None, re.compile("heel$"))


def test_rates_and_info_text():
    assert topic_rate_hz(1001, 0, 10**9) == pytest.approx(1000.0)
    assert topic_rate_hz(1, 0, 10) is None
    topics = [
        TopicInfo("/a", "sensor_msgs/msg/Imu", 11, "cdr", "- history: keep_last\n  depth: 7", ""),
        TopicInfo("/b", "slip_msgs/msg/LegImu", 0, "cdr", "", ""),
    ]
    text = format_info(
        "x.mcap", 2_000_000, ("ros2", "lib"), topics, {"/a": (11, 0, 10**9)}, 0, 10**9,
        {"gait_sim": {"seed": "4"}}, None, True,
    )
    assert "Messages:   11" in text and "Duration:   1.000 s" in text
    assert "10.00 Hz" in text and "keep_last(7)" in text
    assert "seed: 4" in text and "Damage:     none" in text
    assert "/b" in text and "slip_msgs/msg/LegImu" in text
    assert "p50 1.000 ms" in lateness_summary([1_000_000] * 5)


# ---------------------------------------------------------------------------------------------
# CLI without DDS
# ---------------------------------------------------------------------------------------------


def _imu(i: int):
    from sensor_msgs.msg import Imu

    m = Imu()
    m.header.stamp.sec = i
    m.header.frame_id = "heel"
    m.linear_acceleration.z = 9.81 + i * 1e-3
    return m


def _leg(i: int):
    from slip_msgs.msg import LegImu

    m = LegImu()
    m.side = "left"
    m.sequence = i
    m.heel.angular_velocity.z = float(i)
    return m


def _make_bag(path: Path, n: int = 300, period_ns: int = 1_000_000) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with BagWriter(path, metadata={"test": {"n": str(n)}}, chunk_size=8192) as bag:
        for i in range(n):
            t = 1_000_000_000 + i * period_ns
            for topic, msg in (("/left/imu/heel", _imu(i)), ("/left/imu/thigh_proximal", _imu(-i))):
                bag.write(topic, msg, t)
                out.setdefault(topic, []).append(bytes(serialize_message(msg)))
            if i % 5 == 0:
                bag.write("/left/imu/leg", _leg(i), t)
                out.setdefault("/left/imu/leg", []).append(bytes(serialize_message(_leg(i))))
    return out


def test_info_cli_reports_topics_and_damage(tmp_path, capsys):
    from slip_bringup.slip_bag import main

    bag = tmp_path / "b.mcap"
    _make_bag(bag)
    assert main(["info", str(bag), "-q"]) == 0
    out = capsys.readouterr().out
    assert "/left/imu/leg" in out and "slip_msgs/msg/LegImu" in out
    assert "1000.00 Hz" in out and "Damage:     none" in out and "n: 300" in out
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bag.read_bytes()[: bag.stat().st_size // 2])
    assert main(["info", str(cut), "-q"]) == 1
    assert "Damage:     no footer" in capsys.readouterr().out
    bad = tmp_path / "bad.mcap"
    bad.write_text("not a bag")
    assert main(["info", str(bad)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
    res = subprocess.run([*CLI, "--help"], capture_output=True, text=True, timeout=30)
    assert res.returncode == 0 and "play" in res.stdout and "record" in res.stdout


# ---------------------------------------------------------------------------------------------
# ROS integration: play while record records it
# ---------------------------------------------------------------------------------------------


def _record_and_play(
    tmp_path: Path, env: dict[str, str], bag: Path, rec_topics: list[str], play_args: list[str]
) -> tuple[BagReader, subprocess.CompletedProcess[str]]:
    out = tmp_path / "rec.mcap"
    recorder = subprocess.Popen(
        [*CLI, "record", "-o", str(out), *rec_topics],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        play = subprocess.run(
            [*CLI, "play", str(bag), "-q", "--wait-timeout", "30", *play_args],
            env=env, capture_output=True, text=True, timeout=90,
        )
        assert play.returncode == 0, play.stderr
    finally:
        recorder.send_signal(signal.SIGINT)
        rec_out, rec_err = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, rec_err
    assert "recorded" in rec_out
    return BagReader(out), play


@pytest.mark.ros
def test_fast_play_is_recorded_exactly_once_in_order(tmp_path, ros_env):
    bag = tmp_path / "in.mcap"
    expected = _make_bag(bag, n=400)
    rec, play = _record_and_play(
        tmp_path, ros_env, bag, list(expected), ["--fast", "--wait-for-subscribers", "1"]
    )
    assert rec.damage is None
    assert f"published {sum(len(v) for v in expected.values())} messages" in play.stdout
    for topic, payloads in expected.items():
        got = [m.data for m in rec.messages([topic])]
        assert got == payloads, f"{topic}: {len(got)} of {len(payloads)} or order/bytes differ"
    types = {t.topic: t.type_name for t in rec.topics()}
    assert types["/left/imu/leg"] == "slip_msgs/msg/LegImu"
    assert types["/left/imu/heel"] == "sensor_msgs/msg/Imu"
    assert rec.schema_text("/left/imu/leg") == BagReader(bag).schema_text("/left/imu/leg")


@pytest.mark.ros
def test_timed_play_with_clock_offset_topics_and_truncated_bag(tmp_path, ros_env):
    bag = tmp_path / "in.mcap"
    expected = _make_bag(bag, n=300, period_ns=2_000_000)  # 0.6 s of bag time
    blob = bag.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(blob[: int(len(blob) * 0.7)])
    readable = [m for m in BagReader(cut).messages(["/left/imu/heel"])]
    assert 0 < len(readable) < len(expected["/left/imu/heel"])
    start_offset = 0.1
    t0 = 1_000_000_000 + int(start_offset * 1e9)
    want = [m.data for m in readable if m.log_time_ns >= t0]
    rec, play = _record_and_play(
        tmp_path, ros_env, cut, ["/left/imu/heel", "/clock"],
        ["--rate", "2", "--clock", "50", "--start-offset", str(start_offset),
         "--topics", "/left/imu/heel", "--wait-for", "/clock=1", "--wait-for", "/left/imu/heel=1"],
    )
    assert "bag is damaged" in play.stderr and "damage:" in play.stdout
    got = [m.data for m in rec.messages(["/left/imu/heel"])]
    assert got == want
    assert {t.topic for t in rec.topics()} == {"/left/imu/heel", "/clock"}
    heel = list(rec.messages(["/left/imu/heel"]))
    # publish time = the player's DDS source timestamp: its schedule, not our receive latency
    span_s = (heel[-1].publish_time_ns - heel[0].publish_time_ns) / 1e9
    bag_span_s = (readable[-1].log_time_ns - t0) / 1e9
    assert span_s == pytest.approx(bag_span_s / 2.0, abs=0.1)  # --rate 2
    clocks = [m.msg.clock.sec * 10**9 + m.msg.clock.nanosec for m in rec.messages(["/clock"])]
    assert len(clocks) >= 3 and clocks == sorted(clocks)
    assert clocks[0] >= t0 and clocks[-1] <= readable[-1].log_time_ns


@pytest.mark.ros
def test_play_times_out_without_subscribers(tmp_path, ros_env):
    bag = tmp_path / "in.mcap"
    _make_bag(bag, n=10)
    res = subprocess.run(
        [*CLI, "play", str(bag), "-q", "--wait-for", "/left/imu/heel=1", "--wait-timeout", "1"],
        env=ros_env, capture_output=True, text=True, timeout=60,
    )
    assert res.returncode == 3
    assert "did not match" in res.stderr and "/left/imu/heel 0/1" in res.stderr


@pytest.mark.ros
def test_killed_sim_time_recorder_leaves_readable_file(tmp_path, ros_env):
    bag = tmp_path / "in.mcap"
    expected = _make_bag(bag, n=250, period_ns=4_000_000)  # 1 s of bag time
    heel = list(BagReader(bag).messages(["/left/imu/heel"]))
    out = tmp_path / "killed.mcap"
    recorder = subprocess.Popen(
        [*CLI, "record", "-o", str(out), "/left/imu/heel", "--flush-period", "0.2",
         "--ros-args", "-p", "use_sim_time:=true"],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        # /clock=1: the recorder's time source subscribes /clock; heel: its raw subscription
        play = subprocess.run(
            [*CLI, "play", str(bag), "-q", "--clock", "100", "--topics", "/left/imu/heel",
             "--wait-for", "/clock=1", "--wait-for", "/left/imu/heel=1", "--wait-timeout", "30"],
            env=ros_env, capture_output=True, text=True, timeout=60,
        )
        assert play.returncode == 0, play.stderr
        time.sleep(1.0)  # > flush period, and the recorder has drained its reader
    finally:
        recorder.kill()  # SIGKILL: no clean close, no summary
        recorder.communicate(timeout=30)
    assert recorder.returncode == -signal.SIGKILL
    rec = BagReader(out)
    assert rec.damage is not None and "footer" in rec.damage
    got = list(rec.messages(["/left/imu/heel"]))
    assert [m.data for m in got] == expected["/left/imu/heel"]
    # sim time: log time = latest /clock (100 Hz, playback time) at reception, so it is in
    # bag time (~1 s, not wall time ~1.8e18 ns), never more than a clock period early and
    # late only by the reception latency (generous bound: this machine is shared)
    log_times = [m.log_time_ns for m in got]
    assert log_times == sorted(log_times)
    for m, orig in zip(got, heel, strict=True):
        assert -30_000_000 <= m.log_time_ns - orig.log_time_ns <= 500_000_000


@pytest.mark.ros
def test_fast_play_following_a_slow_node_loses_nothing(tmp_path, ros_domain_id, ros_env):
    """--follow paces a fast replay on a node's output: a slow depth-5 consumer gets all."""
    import threading

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    n = 300
    bag = tmp_path / "in.mcap"
    with BagWriter(bag) as w:
        for i in range(n):
            t = 1_000_000_000 + i * 1_000_000
            m = Imu()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
            w.write("/follow_in", m, t)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    node = rclpy.create_node("slow_consumer", context=ctx)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                     reliability=ReliabilityPolicy.RELIABLE)
    echo = node.create_publisher(Imu, "/follow_out", qos)
    got: list[int] = []

    def on_in(data: bytes) -> None:
        time.sleep(0.002)  # a node four times slower than the fast replay would like
        got.append(int.from_bytes(data[8:12], "little"))
        echo.publish(data)

    node.create_subscription(Imu, "/follow_in", on_in, qos, raw=True)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)

    def spin() -> None:
        with contextlib.suppress(ExternalShutdownException):
            ex.spin()

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        play = subprocess.run(
            [*CLI, "play", str(bag), "-q", "--fast", "--follow", "/follow_out", "--window",
             "0.002", "--wait-for-subscribers", "1", "--wait-timeout", "30"],
            env=ros_env, capture_output=True, text=True, timeout=90)
        assert play.returncode == 0, play.stderr
        assert "no longer followed" not in play.stderr
        deadline = time.monotonic() + 10.0
        while len(got) < n and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        spinner.join(timeout=5.0)
    assert got == [i * 1_000_000 for i in range(n)]


def test_loop_shift_helpers():
    from slip_bringup.core.playback import loop_pass_ns, shift_header_stamp

    assert loop_pass_ns(1_000, 5_000, 10) == 4_010
    with pytest.raises(ValueError):
        loop_pass_ns(0, 1, 0)
    data = bytes(serialize_message(_imu(7)))
    moved = shift_header_stamp(data, 2_500_000_000)
    assert moved is not None and len(moved) == len(data) and moved[12:] == data[12:]
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Imu

    back = deserialize_message(moved, Imu)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (9, 500_000_000)
    assert back.header.frame_id == "heel"
    assert shift_header_stamp(data, -(2**31) * 10**9 - 10**10) is None  # out of Time range
    assert shift_header_stamp(data[:10], 1) is None
    assert shift_header_stamp(b"\x00\x00" + data[2:], 1) is None  # big-endian CDR


@pytest.mark.ros
def test_loop_shifts_stamps_and_clock_never_goes_back(tmp_path, ros_env):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Imu

    bag = tmp_path / "in.mcap"
    expected = _make_bag(bag, n=100, period_ns=1_000_000)  # 99 ms of bag time
    out = tmp_path / "rec.mcap"
    recorder = subprocess.Popen(
        [*CLI, "record", "-o", str(out), "/left/imu/heel", "/clock"],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        play = subprocess.Popen(
            [*CLI, "play", str(bag), "-q", "--loop", "--clock", "200", "--topics",
             "/left/imu/heel", "--wait-for", "/left/imu/heel=1", "--wait-for", "/clock=1",
             "--wait-timeout", "30"],
            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(3.0)  # start-up + a few passes of 0.1 s
        play.send_signal(signal.SIGINT)
        p_out, p_err = play.communicate(timeout=30)
        assert play.returncode == 0, p_err
    finally:
        recorder.send_signal(signal.SIGINT)
        recorder.communicate(timeout=30)
    assert "passes" in p_out
    heel = [m.data for m in BagReader(out).messages(["/left/imu/heel"])]
    orig = expected["/left/imu/heel"]
    assert len(heel) > 2 * len(orig)
    pass_ns = 99_000_000 + 1_000_000  # played span + the default 1 ms gap
    for j, data in enumerate(heel):
        k, i = divmod(j, len(orig))
        m = deserialize_message(data, Imu)
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == i * 10**9 + k * pass_ns
        assert data[12:] == orig[i][12:]
    clocks = [m.msg.clock.sec * 10**9 + m.msg.clock.nanosec for m in
              BagReader(out).messages(["/clock"])]
    assert len(clocks) > 20 and all(b >= a for a, b in itertools.pairwise(clocks))
    assert clocks[-1] > 1_000_000_000 + 2 * pass_ns  # /clock went on past the bag's end
