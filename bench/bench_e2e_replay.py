"""Replay a 1 kHz gait_sim trial as fast as possible through the whole graph: speed and
message counts in vs out.

    python bench/bench_e2e_replay.py [--bag TRIAL] [--single-process] [--keep DIR]

Starts ``slip_pipeline launch config/pipeline_full.yaml`` (every node of the graph, rokad
pair in one process), ``slip_bag record --all`` of the pipeline's outputs, then
``slip_bag play --fast --clock --follow`` of the graph's input topics only (no ground truth):
as fast as the graph processes, at most ``--window`` of bag time ahead of the newest
SlipState/ContactPatch stamp, so no queue of the graph overflows (``--flood``: the open-loop
fast mode). A probe node in this process notes the wall time of the first and of the last
output message (/{side}/slip_state, /{side}/contact_patch, /rokad/assist_command), which gives
the processing time of the whole bag; speed = bag duration / that time (target >= 5x real time).

Counts: every replayed input must come out once (expected = inputs of that stage):
/{side}/imu/leg and /{side}/slip_state = IMU frames of that leg, /{side}/shoe/state and
/{side}/contact_patch = shoe frames; /balance/recovery_target = /rokad/assist_command (one of
each per control step). "lost" = expected - recorded. The recorder is part of the measurement
(a recorder that cannot keep up shows as loss). Prints the load average (shared machine) and
runs ``slip_eval report`` on the recording.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from bench_e2e_latency import trial_bag  # the same trial (bags/demo_slip.mcap or simulated)

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = int(os.environ.get("SLIPGUARD_BENCH_DOMAIN") or os.environ.get("ROS_DOMAIN_ID") or "98")
#: the deepest outputs with one message per input frame (play --follow paces on them)
FOLLOW = ("/left/slip_state", "/right/slip_state", "/left/contact_patch", "/right/contact_patch")
RAW_EXCLUDE = ("^/(left|right)/(imu/(thigh|shank|heel)|shoe/(heel_wrench|forefoot_wrench|"
               "pressure$))")


def counts(bag: Path) -> tuple[dict[str, int], float]:
    """Messages per topic and duration [s] of a bag."""
    from slip_bringup.bag_io import BagReader

    r = BagReader(bag)
    n = {ti.topic: int(ti.count) for ti in r.topics()}
    return n, (r.end_ns - r.start_ns) * 1e-9


class Probe:
    """First/last arrival of the pipeline outputs (raw subscriptions: no deserialization)."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from slip_bringup.node_utils import make_executor

        from slip_msgs.msg import AssistCommand, ContactPatch, SlipState

        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=DOMAIN)
        self.node = rclpy.create_node("e2e_replay_probe", context=self.ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.first = self.last = 0.0
        self.n = 0
        for side in ("left", "right"):
            self.node.create_subscription(SlipState, f"/{side}/slip_state", self._cb, qos,
                                          raw=True)
            self.node.create_subscription(ContactPatch, f"/{side}/contact_patch", self._cb, qos,
                                          raw=True)
        self.node.create_subscription(AssistCommand, "/rokad/assist_command", self._cb, qos,
                                      raw=True)
        self.ex = make_executor(context=self.ctx)
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def arm(self, timeout: float = 120.0) -> str:
        """Call /rokad/arm until it succeeds (the driver arms once the device is alive)."""
        from slip_msgs.srv import RokadRequest

        client = self.node.create_client(RokadRequest, "/rokad/arm")
        deadline = time.monotonic() + timeout
        answer = "no answer from /rokad/arm"
        while time.monotonic() < deadline:
            if not client.wait_for_service(timeout_sec=1.0):
                continue
            fut = client.call_async(RokadRequest.Request(reason="bench_e2e_replay"))
            end = time.monotonic() + 5.0
            while not fut.done() and time.monotonic() < end:
                time.sleep(0.05)
            res = fut.result() if fut.done() else None
            if res is not None:
                answer = f"{'ok' if res.success else 'refused'}: {res.message}"
                if res.success:
                    break
            time.sleep(0.5)
        return answer

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        with contextlib.suppress(ExternalShutdownException):
            self.ex.spin()

    def _cb(self, _data: bytes) -> None:
        now = time.monotonic()
        if not self.n:
            self.first = now
        self.last = now
        self.n += 1

    def wait_recorded(self, topics: list[str], timeout: float = 120.0) -> list[str]:
        """Wait until the recorder (node ``slip_bag``) subscribes every topic; the missing."""
        end = time.monotonic() + timeout
        missing = list(topics)
        while missing and time.monotonic() < end:
            missing = [t for t in missing if not any(
                i.node_name == "slip_bag" for i in self.node.get_subscriptions_info_by_topic(t))]
            time.sleep(0.2)
        return missing

    def close(self) -> None:
        import rclpy

        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        self.thread.join(timeout=5.0)


def sim_time_graph(graph: Path, folder: Path) -> Path:
    """A copy of ``graph`` with ``use_sim_time: true`` on every node (params paths kept)."""
    import yaml

    doc = yaml.safe_load(graph.read_text())
    for node in doc["nodes"]:
        node["params"] = [str(graph.parent / p) for p in node.get("params", [])]
        node["parameters"] = {**(node.get("parameters") or {}), "use_sim_time": True}
    out = folder / f"{graph.stem}_sim_time.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def graph_inputs(bag: Path) -> list[str]:
    """The bag's topics the graph subscribes (raw IMUs and shoe sensors; not ground truth)."""
    n, _ = counts(bag)
    return sorted(t for t in n if re.match(r"^/(left|right)/(imu|shoe)/", t))


def decimation(graph: Path) -> dict[str, int]:
    """SmartShoe decimation of each side's shoe_ingest in the graph (1 = none)."""
    from slip_bringup.core.graph import load_graph

    out = {"left": 1, "right": 1}
    for spec in load_graph(graph).nodes:
        if spec.executable == "shoe_ingest":
            side = spec.namespace.strip("/")
            out[side] = int(dict(spec.parameters).get("decimation", 1))
    return out


def process_cpu(roots: dict[str, int]) -> dict[str, float]:
    """User + system CPU [s] of each root process's descendants (and itself), by label.

    The label of a node process is its namespace + executable, of a group its process name.
    """
    tick = os.sysconf("SC_CLK_TCK")
    parent: dict[int, int] = {}
    cpu: dict[int, float] = {}
    cmd: dict[int, str] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            with contextlib.suppress(OSError, IndexError, ValueError):
                f = (d / "stat").read_text().rsplit(")", 1)[1].split()
                parent[int(d.name)] = int(f[1])
                cpu[int(d.name)] = (int(f[11]) + int(f[12])) / tick
                cmd[int(d.name)] = (d / "cmdline").read_bytes().decode(errors="replace")
    out: dict[str, float] = {}
    for label, root in roots.items():
        todo = [root]
        while todo:
            p = todo.pop()
            kids = [c for c, pp in parent.items() if pp == p]
            todo += kids
            args = cmd.get(p, "").split("\0")
            name = label
            if "--process" in args:
                name = args[args.index("--process") + 1]
            elif any(a.startswith("__ns:=") for a in args):
                ns = next(a for a in args if a.startswith("__ns:="))[6:]
                exe = args[1] if "python" in Path(args[0]).name and len(args) > 1 else args[0]
                name = f"{ns.strip('/')}_{Path(exe).name}"
            elif p != root:
                continue  # a wrapper (python -m ...) counted by its own node child
            out[name] = out.get(name, 0.0) + cpu.get(p, 0.0)
    return out


def stop(proc: subprocess.Popen[Any], timeout: float = 30.0) -> None:
    """SIGINT the process group, then SIGKILL."""
    if proc.poll() is not None:
        return
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", default=None)
    ap.add_argument("--single-process", action="store_true")
    ap.add_argument("--keep", default=None, help="keep the recording and report in DIR")
    ap.add_argument("--rate", type=float, default=None,
                    help="replay at this speed factor instead of --fast")
    ap.add_argument("--sim-time", action="store_true",
                    help="run every node of the graph with use_sim_time:=true")
    ap.add_argument("--arm", action="store_true", help="arm the ROKAD before the replay")
    ap.add_argument("--flood", action="store_true",
                    help="play --fast without --follow (open loop: floods the graph's queues)")
    ap.add_argument("--window", type=float, default=0.05,
                    help="play --follow window [s of bag time in flight]")
    ap.add_argument("--composed", action="store_true",
                    help="slip_pipeline replay: every node, the player and the recorder in one "
                    "process, intra-process transport (no DDS)")
    args = ap.parse_args()
    bag = trial_bag(args.bag)
    tmp = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="e2e_replay_"))
    tmp.mkdir(parents=True, exist_ok=True)
    rec_path = tmp / "recorded.mcap"
    rec_path.unlink(missing_ok=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    if args.composed:
        composed_replay(args, bag, tmp, env)
        return
    graph = ROOT / "config" / "pipeline_full.yaml"
    if args.sim_time:
        graph = sim_time_graph(graph, tmp)
    mode = ("single-process" if args.single_process else "multi-process") + (
        ", use_sim_time" if args.sim_time else "") + (f", rate {args.rate}" if args.rate else "")
    mode += ", open loop (flood)" if args.flood else f", play --follow window {args.window} s"
    print(f"bench_e2e_replay: {bag.name} through {graph.name} ({mode}), domain {DOMAIN}, "
          f"load average before {', '.join(f'{x:.1f}' for x in os.getloadavg())}", flush=True)
    with open(tmp / "pipeline.log", "w") as plog, open(tmp / "record.log", "w") as rlog:
        cmd = ["slip_pipeline", "launch", str(graph)] + (
            ["--single-process"] if args.single_process else [])
        pipe = subprocess.Popen(cmd, env=env, stdout=plog, stderr=subprocess.STDOUT,
                                start_new_session=True)
        rec = subprocess.Popen(["slip_bag", "record", "-o", str(rec_path), "--all",
                                "--exclude", RAW_EXCLUDE, "--drain", "5"], env=env,
                               stdout=rlog, stderr=subprocess.STDOUT, start_new_session=True)
        probe = Probe()
        try:
            # the recorder subscribes topics as their publishers appear (0.1 s discovery):
            # a replay that starts before that is missing from the recording, not the graph
            recorded = [f"/{side}/{t}" for side in ("left", "right")
                        for t in ("imu/leg", "slip_state", "shoe/state", "contact_patch")]
            missing = probe.wait_recorded([*recorded, "/balance/recovery_target"])
            if missing:
                print(f"warning: the recorder has not subscribed {missing}", flush=True)
            if args.arm:
                print(f"arm: {probe.arm()}", flush=True)
            cpu0 = process_cpu({"slip_pipeline": pipe.pid, "record": rec.pid})
            ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.monotonic()
            pace = ["--rate", str(args.rate)] if args.rate else ["--fast"]
            if not args.flood:  # closed loop on the deepest per-frame outputs of the graph
                pace += ["--follow", *FOLLOW, "--window", str(args.window)]
            play = subprocess.run(
                ["slip_bag", "play", str(bag), *pace, "--clock", "--topics", *graph_inputs(bag),
                 "--wait-for-subscribers",
                 "1", "--settle", "1.0", "--wait-timeout", "180", "--ack-timeout", "120", "-q"],
                env=env, capture_output=True, text=True, timeout=900)
            t_play = time.monotonic() - t0
            ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the player, waited for
            cpu_play = ru1.ru_utime + ru1.ru_stime - ru0.ru_utime - ru0.ru_stime
            # wait for the outputs to stop coming (the graph drains its queues)
            last_n, quiet = -1, 0.0
            while quiet < 3.0 and time.monotonic() - t0 < 1200:
                time.sleep(0.5)
                quiet = quiet + 0.5 if probe.n == last_n else 0.0
                last_n = probe.n
            load = os.getloadavg()
            cpu1 = process_cpu({"slip_pipeline": pipe.pid, "record": rec.pid})
        finally:
            stop(rec, 60.0)
            stop(pipe)
            probe.close()
    m = re.search(r"published (\d+) messages in ([\d.]+) s .*acknowledged ([\d.]+) s later",
                  play.stdout)
    _, dur = counts(bag)
    print(f"play: exit {play.returncode}, {t_play:.1f} s wall including start-up; "
          + (f"{m.group(1)} messages in {m.group(2)} s, acked {m.group(3)} s later"
             if m else f"no summary: {play.stdout[-300:]} {play.stderr[-300:]}"))
    for line in (play.stdout + play.stderr).splitlines():
        if "warning" in line or "error" in line:
            print(f"play: {line.strip()}")
    window = probe.last - probe.first
    speed = dur / window if window > 0 else float("nan")
    print(f"processing: first to last output {window:.2f} s for {dur:.2f} s of bag -> "
          f"{speed:.2f}x real time (target >= 5x); load average after "
          f"{', '.join(f'{x:.1f}' for x in load)}")
    wall = time.monotonic() - t0
    print(f"CPU [s] over the replay ({wall:.1f} s wall, play and drain), per process: " + ", ".join(
        f"{k} {cpu1[k] - cpu0.get(k, 0.0):.1f}" for k in sorted(cpu1)) + f", play {cpu_play:.1f}")
    if not rec_path.is_file():
        print(f"no recording (see {tmp / 'record.log'})")
        return
    report_counts(bag, rec_path, graph, tmp, env, args.keep)


def report_counts(bag: Path, rec_path: Path, graph: Path, tmp: Path, env: dict[str, str],
                  keep: str | None) -> None:
    """Expected vs recorded per output topic, then slip_eval report on the recording."""
    n_in, _ = counts(bag)
    n_out, _ = counts(rec_path)
    rows = []
    dec = decimation(graph)
    for side in ("left", "right"):
        frames = n_in.get(f"/{side}/imu/heel", 0)
        shoe = -(-n_in.get(f"/{side}/shoe/pressure", 0) // dec[side])  # every dec-th frame
        rows += [(f"/{side}/imu/leg", frames), (f"/{side}/slip_state", frames),
                 (f"/{side}/gait_event", None), (f"/{side}/shoe/state", shoe),
                 (f"/{side}/contact_patch", shoe), (f"/{side}/contact_patch/image", None)]
    steps = n_out.get("/rokad/assist_command", 0)
    rows += [("/balance/recovery_target", steps), ("/rokad/assist_command", None),
             ("/rokad/state", None), ("/rokad/joint_states", None), ("/diagnostics", None)]
    lost_total = 0
    print(f"{'topic':34s} {'expected':>9s} {'recorded':>9s} {'lost':>6s}")
    for topic, exp in rows:
        got = n_out.get(topic, 0)
        lost = "" if exp is None else str(exp - got)
        if exp is not None:
            lost_total += max(exp - got, 0)
        print(f"{topic:34s} {'' if exp is None else exp:>9} {got:>9d} {lost:>6s}")
    print(f"messages lost (expected - recorded, over the topics with an expectation): "
          f"{lost_total}")
    report = subprocess.run(["slip_eval", "report", "--recorded", str(rec_path), "--truth",
                             str(bag), "--out", str(tmp / "report")], env=env,
                            capture_output=True, text=True)
    print(report.stdout.strip() or report.stderr.strip()[-500:])
    if not keep:
        shutil.rmtree(tmp, ignore_errors=True)
    sys.stdout.flush()


def composed_replay(args: argparse.Namespace, bag: Path, tmp: Path, env: dict[str, str]) -> None:
    """``--composed``: slip_pipeline replay (the graph, player and recorder in one process)."""
    graph = ROOT / "config" / "pipeline_full.yaml"
    rec_path = tmp / "recorded.mcap"
    pace = ["--rate", str(args.rate)] if args.rate else []
    print(f"bench_e2e_replay --composed: {bag.name} through {graph.name} composed in one "
          f"process (slip_pipeline replay{' --arm' if args.arm else ''}), domain {DOMAIN}, "
          f"load average before {', '.join(f'{x:.1f}' for x in os.getloadavg())}", flush=True)
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    run = subprocess.run(["slip_pipeline", "replay", str(graph), str(bag), "-o", str(rec_path),
                          *pace, *(["--arm"] if args.arm else [])], env=env,
                         capture_output=True, text=True, timeout=1800)
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    for line in run.stderr.splitlines():
        if line.startswith("[slip_pipeline]"):
            print(line)
    if run.returncode != 0:
        print(f"replay failed (exit {run.returncode}): {run.stderr[-1500:]}")
        return
    print(f"process CPU of the replay incl. start-up: "
          f"{ru1.ru_utime + ru1.ru_stime - ru0.ru_utime - ru0.ru_stime:.1f} s; load average "
          f"after {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    report_counts(bag, rec_path, graph, tmp, env, args.keep)


if __name__ == "__main__":
    main()
