"""slip_pipeline replay: a bag through a composed graph, counted in and out, looped, recorded."""

import itertools
import re
import subprocess
from pathlib import Path

import pytest
from slip_bringup.bag_io import BagReader, BagWriter

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[3]
#: a committed 1 kHz trial (bags/demo_slip.mcap is only made by make demo)
BAG = ROOT / "bags" / "slip_mu0.05_recovered_right_1khz.mcap"


def short_bag(tmp_path: Path, seconds: float, source: Path = BAG) -> Path:
    """The first seconds of a trial's left-leg IMUs (default: a 1 kHz benchmark trial)."""
    out = tmp_path / f"short_{source.stem}.mcap"
    r = BagReader(source)
    topics = [t.topic for t in r.topics() if t.topic.startswith("/left/imu/")]
    with BagWriter(out) as w:
        for m in r.messages(topics, end_ns=r.start_ns + int(seconds * 1e9)):
            w.write_serialized(m.topic, m.type_name, m.data, m.log_time_ns)
    return out


def graph(tmp_path: Path) -> Path:
    p = tmp_path / "pipeline_r.yaml"
    p.write_text(f"""
graph: r
nodes:
  - label: left_imu_ingest
    package: slip_detection
    executable: imu_ingest
    namespace: /left
    params: [{ROOT / 'config' / 'subject.yaml'}, {ROOT / 'config' / 'imu_ingest.yaml'}]
    parameters: {{use_sim_time: true}}
  - label: left_slip_detector
    package: slip_detection
    executable: slip_detector
    namespace: /left
    params: [{ROOT / 'config' / 'subject.yaml'}, {ROOT / 'config' / 'slip_detector.yaml'},
             {ROOT / 'config' / 'slip_detector_gait_sim.yaml'}]
    parameters: {{use_sim_time: true}}
""")
    return p


def run(args, env):
    proc = subprocess.run(["slip_pipeline", "replay", *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_every_sample_comes_out_once_and_timers_follow_the_bag(tmp_path, ros_env):
    bag = short_bag(tmp_path, 2.3)
    out = tmp_path / "out.mcap"
    proc = run([graph(tmp_path), bag, "-o", out, "--linger", "1.5"], ros_env)
    counts = {t.topic: int(t.count) for t in BagReader(out).topics()}
    frames = counts["/left/imu/leg"]
    raw = {t.topic: int(t.count) for t in BagReader(bag).topics()}
    # the aligner emits a frame per complete sample set: all but the last few of 2300
    assert raw["/left/imu/heel"] - 10 <= frames <= raw["/left/imu/heel"]
    assert counts["/left/slip_state"] == frames  # one SlipState per LegImu: none lost
    # --linger: the nodes' 1 Hz diagnostics (steady clock) report the final counters
    final: dict[str, dict[str, str]] = {}
    for m in BagReader(out).messages(["/diagnostics"]):
        for st in m.msg.status:
            final[st.name] = {kv.key: kv.value for kv in st.values}
    assert int(final["imu_ingest: left frames"]["frames"]) == frames
    assert int(final["slip_detector: left"]["samples"]) == frames
    assert re.search(r"replayed 2\.\d+ s of bag", proc.stderr)
    assert f"/left/imu/heel  played {raw['/left/imu/heel']}" in proc.stdout


def test_a_100_hz_bag_and_a_coarse_clock_play_through(tmp_path, ros_env):
    # 10 ms between samples, more than a fast turn's 2 ms chunk: the turns must move on
    bag = short_bag(tmp_path, 1.5, ROOT / "bags" / "normal_v1.2_100hz.mcap")
    out = tmp_path / "out100.mcap"
    run([graph(tmp_path), bag, "-o", out, "--clock-period", "0.05"], ros_env)
    counts = {t.topic: int(t.count) for t in BagReader(out).topics()}
    assert 145 <= counts["/left/imu/leg"] == counts["/left/slip_state"] <= 150


def test_loop_moves_every_pass_forward_in_time(tmp_path, ros_env):
    bag = short_bag(tmp_path, 1.0)
    out = tmp_path / "loop.mcap"
    run([graph(tmp_path), bag, "-o", out, "--loop", "--duration", "3.2"], ros_env)
    stamps = [m.msg.header.stamp.sec * 10**9 + m.msg.header.stamp.nanosec
              for m in BagReader(out).messages(["/left/imu/leg"])]
    assert len(stamps) > 3000  # four passes (the fourth cut at 3.2 s), none lost
    assert all(b > a for a, b in itertools.pairwise(stamps))  # time never goes back
    assert stamps[-1] > 3.0e9


def test_bad_requests_name_the_fix(tmp_path, ros_env):
    g = graph(tmp_path)
    bad = subprocess.run(["slip_pipeline", "replay", str(g), str(BAG), "--only", "nope"],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and "no node labelled nope" in bad.stderr
    loop = subprocess.run(["slip_pipeline", "replay", str(g), str(BAG), "--loop"],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert loop.returncode != 0 and "--loop needs a --duration" in loop.stderr
    empty = tmp_path / "empty.mcap"
    with BagWriter(empty) as w:
        w.write_serialized("/other", "std_msgs/msg/Empty", b"\x00\x01\x00\x00", 0)
    none = subprocess.run(["slip_pipeline", "replay", str(g), str(empty)], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert none.returncode != 0 and "none of the topics" in none.stderr
    fast_rt = subprocess.run(["slip_pipeline", "replay", str(g), str(BAG), "--rt-priority", "5"],
                             env=ros_env, capture_output=True, text=True, timeout=60)
    assert fast_rt.returncode != 0 and "--rt-priority needs a paced replay" in fast_rt.stderr


def test_a_paced_replay_can_run_at_a_real_time_priority(tmp_path, ros_env, sched_fifo_allowed):
    import os

    can_fifo = sched_fifo_allowed
    bag = short_bag(tmp_path, 0.5)
    proc = run([graph(tmp_path), bag, "--rate", "1", "--rt-priority", "6"], ros_env)
    assert ("real-time: SCHED_FIFO priority 6" if can_fifo else "CAP_SYS_NICE") in proc.stderr
    assert os.sched_getscheduler(0) != os.SCHED_FIFO  # the caller keeps its own policy


def test_ros_clock_timers_of_sim_time_nodes_are_taken_over(ros_context):
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from slip_bringup.replay import take_sim_timers

    sim = Node("sim_t", context=ros_context,
               parameter_overrides=[Parameter("use_sim_time", value=True)])
    wall = Node("wall_t", context=ros_context)
    ticks: list[str] = []
    sim.create_timer(0.5, lambda: ticks.append("sim"))
    sim.create_timer(0.5, lambda: ticks.append("steady"),
                     clock=Clock(clock_type=ClockType.STEADY_TIME))
    wall.create_timer(0.5, lambda: ticks.append("wall"))
    taken = take_sim_timers([sim, wall])
    assert [(t.node, t.period_ns) for t in taken] == [("/sim_t", 500_000_000)]
    assert len(list(sim.timers)) == 1 and len(list(wall.timers)) == 1  # the others stay
    taken[0].callback()
    assert ticks == ["sim"]
    sim.destroy_node()
    wall.destroy_node()


def test_launched_process_composes_its_nodes_and_outside_gets_every_message(
        tmp_path, ros_domain_id, ros_env, spin_in_thread):
    import signal
    import time

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from slip_msgs.msg import SlipState

    bag = short_bag(tmp_path, 1.0)
    g = graph(tmp_path)
    g.write_text(g.read_text().replace("parameters: {use_sim_time: true}",
                                       "parameters: {use_sim_time: true, input_reliability: "
                                       "reliable, input_depth: 1000}", 1)
                 .replace("    parameters: {use_sim_time: true}\n",
                          "    parameters: {use_sim_time: true}\n    process: ctl\n")
                 .replace("input_depth: 1000}\n", "input_depth: 1000}\n    process: ctl\n"))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    node = rclpy.create_node("outside_probe", context=ctx)
    got: list[bytes] = []
    node.create_subscription(SlipState, "/left/slip_state", got.append, QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE),
        raw=True)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    spin_in_thread(ex)
    launch = subprocess.Popen(["slip_pipeline", "launch", str(g)], env=ros_env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # play only once the detector's SlipState publisher is matched here: what it
        # publishes before discovery is gone (volatile), which is not what is tested
        deadline = time.monotonic() + 60.0
        while node.count_publishers("/left/slip_state") < 1 and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)  # the match is mutual only after both sides saw each other
        play = subprocess.run(["slip_bag", "play", str(bag), "-q", "--clock", "--rate", "0.5",
                               "--wait-for-subscribers", "1", "--wait-timeout", "60"],
                              env=ros_env, capture_output=True, text=True, timeout=120)
        assert play.returncode == 0, play.stderr
        deadline = time.monotonic() + 15.0
        while len(got) < 990 and time.monotonic() < deadline:
            time.sleep(0.1)
    finally:
        launch.send_signal(signal.SIGINT)
        out, _ = launch.communicate(timeout=60)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert "2 nodes in one process, intra-process: /left/imu/leg" in out, out[-2000:]
    # 1000 samples of five IMUs -> ~1000 LegImu -> one SlipState each, all of them outside
    assert 990 <= len(got) <= 1000, out[-2000:]


def test_truncated_bag_and_interrupted_replay_keep_what_was_recorded(tmp_path, ros_env):
    import signal
    import time

    bag = short_bag(tmp_path, 2.0)
    cut = tmp_path / "cut.mcap"
    data = bag.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])  # a recording whose writer was killed
    out = tmp_path / "cut_out.mcap"
    proc = run([graph(tmp_path), cut, "-o", out], ros_env)
    assert "the bag is damaged" in proc.stderr
    frames = {t.topic: int(t.count) for t in BagReader(out).topics()}
    assert frames["/left/slip_state"] == frames["/left/imu/leg"] > 0
    # SIGINT in the middle of a paced replay: exit 130, the recording is complete and readable
    live = tmp_path / "live.mcap"
    p = subprocess.Popen(["slip_pipeline", "replay", str(graph(tmp_path)), str(bag), "-o",
                          str(live), "--rate", "0.5"], env=ros_env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert p.stderr is not None
    for line in p.stderr:
        if "replaying" in line:
            break
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err[-2000:]
    assert "interrupted" in err
    got = {t.topic: int(t.count) for t in BagReader(live).topics()}
    assert 0 < got["/left/slip_state"] == got["/left/imu/leg"] < 2000
