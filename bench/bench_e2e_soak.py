"""Soak of the 1 kHz control chain or the whole graph: lost messages, memory, safety events.

    python bench/bench_e2e_soak.py [--minutes 0.5] [--per-node] [--rate 1000] [--bag TRIAL]
    python bench/bench_e2e_soak.py --graph full [--minutes 10] [--bag bags/X_1khz.mcap] [--nice N]

``--graph full``: config/pipeline_full.yaml as ``slip_pipeline launch`` starts it (4 ingest
processes, control, left_contact, right_contact, rokad), fed by ``slip_bag play --loop
--clock`` of a 1 kHz bag's raw sensor topics at 1x (every pass shifted in time: stamps never
go back), ROKAD armed. Counted per stage from the nodes' own /diagnostics counters (no extra
subscription to the 1 kHz topics, so the bench adds almost no load): raw samples played ->
received by the ingest nodes -> LegImu / SmartShoe published -> received by the detectors /
contact estimators -> SlipState / ContactPatch -> received by balance_controller ->
AssistCommand published -> received by this process and taken by rokad_driver -> CAN frames
(driver tx/rx, CRC and counter errors); RSS and CPU of every process every ``--every``
seconds; safety events as below. Default ``--graph chain`` is the control chain soak:

The chain of bench_e2e_latency.py, run for ``--minutes`` (default 0.5 so ``make bench``
stays short; the issue's figure is ``--minutes 10``): LegImu of both legs at ``--rate`` per
leg (a gait_sim trial's IMUs, looped, fresh wall-clock stamps) -> slip_detector x2 ->
balance_controller -> rokad_driver (ARMED) -> HOST_COMMAND frames on the virtual CAN bus to
the simulated ROKAD. The detectors and the balance controller run in one process (the
``control`` group of config/pipeline_full.yaml; ``--per-node``: one process each), driver +
device in the ``rokad`` process as in config/pipeline_full.yaml (1 s watchdogs, 0.2 s
command life: non-real-time host); this process only publishes and counts. Every process
spins ``make_executor`` (events by default).

Prints, every ``--every`` seconds and at the end: LegImu sent, SlipState received per leg
(lost = sent - received after a drain), the samples each detector processed (its
/diagnostics), AssistCommands, publisher lateness, the RSS [MiB] and CPU [s] of every
process, the ROKAD state (/rokad/state). A safety event is a /rokad/state in FAULT or ESTOP
or with a fault flag other than STALE_COMMAND (an expired AssistCommand, counted apart);
the boot state (DISARMED, "boot: ...", no device status yet) is not one.
Latency LegImu publish -> SlipState probe is kept as a 0.1 ms histogram (fixed memory).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = int(os.environ.get("SLIPGUARD_BENCH_DOMAIN") or os.environ.get("ROS_DOMAIN_ID") or "60")
BIN_S = 1e-4
N_BINS = 100_000  # 0.1 ms bins up to 10 s


def _latency_module() -> Any:
    spec = importlib.util.spec_from_file_location("bench_e2e_latency",
                                                  ROOT / "bench" / "bench_e2e_latency.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def rss_mib(pid: int) -> float:
    """Resident set size of a process [MiB] (nan if it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def cpu_of(pid: int) -> float:
    """User + system CPU time of a process [s] (nan if it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (from /proc)."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            with contextlib.suppress(OSError, IndexError, ValueError):
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def soak_graph(chain: Path) -> Path:
    """The latency chain plus the rokad process of config/pipeline_full.yaml."""
    cfg = ROOT / "config"
    text = chain.read_text().replace(
        f"params: [{cfg / 'subject.yaml'}, {cfg / 'balance_controller.yaml'}]",
        f"params: [{cfg / 'subject.yaml'}, {cfg / 'balance_controller.yaml'}]\n"
        "    parameters: {assist.command_duration: 0.2}")
    text += (
        "  - label: rokad_driver\n    package: rokad_driver\n    executable: rokad_driver\n"
        f"    params: [{cfg / 'subject.yaml'}, {cfg / 'rokad_driver.yaml'}]\n"
        "    parameters: {status_timeout: 1.0, heartbeat_timeout: 1.0}\n    process: rokad\n"
        "  - label: rokad_sim\n    package: rokad_driver\n    executable: rokad_sim\n"
        f"    params: [{cfg / 'subject.yaml'}, {cfg / 'rokad_sim.yaml'}]\n"
        "    parameters: {command_timeout: 1.0, heartbeat_timeout: 1.0}\n    process: rokad\n")
    chain.write_text(text)
    return chain


def pct(hist: np.ndarray, q: float) -> float:
    """Percentile q (0-100) of a histogram of BIN_S bins [s]."""
    total = int(hist.sum())
    if total == 0:
        return float("nan")
    k = int(np.searchsorted(np.cumsum(hist), q / 100.0 * total))
    return (k + 0.5) * BIN_S


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=0.5)
    ap.add_argument("--rate", type=float, default=1000.0, help="LegImu per leg [Hz]")
    ap.add_argument("--per-node", action="store_true", help="a process per node")
    ap.add_argument("--every", type=float, default=60.0, help="report period [s]")
    ap.add_argument("--bag", default=None)
    ap.add_argument("--nice", type=int, default=0,
                    help="slip_pipeline --nice for the graph processes and their autogroups, "
                    "setpriority for this one (default 0)")
    ap.add_argument("--graph", choices=("chain", "full"), default="chain",
                    help="chain: LegImu -> control -> rokad (default); full: pipeline_full.yaml "
                    "fed by slip_bag play --loop of a 1 kHz bag")
    ap.add_argument("--front", choices=("dds", "composed", "split"), default="dds",
                    help="with --graph full: dds = slip_bag play publishes the raw sensors to "
                    "the four ingest processes (default); composed = the four ingest nodes "
                    "and the bag player in one process (slip_pipeline replay --only, "
                    "intra-process: the raw samples never cross DDS), the rest as launched; "
                    "split = two composed processes, each with its own player of the bag "
                    "(started together): IMU ingest + slip detectors + balance_controller, "
                    "and shoe ingest + contact estimators; the rokad pair as launched")
    ap.add_argument("--graph-file", default=None,
                    help="with --graph full: another graph file "
                    "(default config/pipeline_full.yaml)")
    args = ap.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if args.graph == "full":
        full_graph_soak(args)
        return
    lat = _latency_module()

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from slip_bringup.node_utils import make_executor
    from slip_detection.core.imu_cdr import write_leg_imu

    from slip_msgs.msg import AssistCommand, LegImu, RokadState, SlipState
    from slip_msgs.srv import RokadRequest

    bag = lat.trial_bag(args.bag)
    frames = {s: lat.leg_frames(bag, s) for s in ("left", "right")}
    n_bag = min(len(v) for v in frames.values())
    tmp = Path(tempfile.mkdtemp(prefix="e2e_soak_"))
    graph = soak_graph(lat.graph_file(tmp, grouped=not args.per_node))
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN))
    log = (tmp / "pipeline.log").open("w")
    print(f"bench_e2e_soak: {args.minutes:g} min, LegImu {args.rate:.0f} Hz per leg from "
          f"{bag.name}, {'a process per node' if args.per_node else 'control group'}, domain "
          f"{DOMAIN}, nice {args.nice}, load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    if args.nice:  # this process only (its session's autogroup is the caller's)
        os.setpriority(os.PRIO_PROCESS, 0, args.nice)
    proc = subprocess.Popen(["slip_pipeline", "launch", str(graph), "--nice", str(args.nice)],
                            env=env,
                            stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    src = rclpy.create_node("e2e_soak_source", context=ctx)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {s: src.create_publisher(LegImu, f"/{s}/imu/leg", qos) for s in ("left", "right")}
    pub_time: dict[int, float] = {}  # stamp ns -> publish wall time (pruned as we go)
    hist = np.zeros(N_BINS, dtype=np.int64)
    received = {"left": 0, "right": 0, "assist": 0}
    lock = threading.Lock()

    def on_slip(side: str) -> Any:
        def cb(data: bytes) -> None:
            ns = int.from_bytes(data[4:8], "little", signed=True) * 1_000_000_000 + \
                int.from_bytes(data[8:12], "little")
            now = time.time()
            with lock:
                received[side] += 1
                t = pub_time.get(ns)
            if t is not None:
                hist[min(int((now - t) / BIN_S), N_BINS - 1)] += 1
        return cb

    for side in ("left", "right"):
        src.create_subscription(SlipState, f"/{side}/slip_state", on_slip(side), qos, raw=True)

    def on_assist(_data: bytes) -> None:
        received["assist"] += 1

    src.create_subscription(AssistCommand, "/rokad/assist_command", on_assist, qos, raw=True)
    safety_events: list[str] = []
    rokad = {"state": -1, "flags": 0, "stale_command_samples": 0, "states": 0}
    names = {0: "DISARMED", 1: "ARMED", 2: "ASSISTING", 3: "FAULT", 4: "ESTOP"}
    last_ev = [""]

    def on_state(msg: RokadState) -> None:
        rokad["states"] += 1
        rokad["state"], rokad["flags"] = int(msg.state), int(msg.fault_flags)
        if msg.fault_flags & ~RokadState.FAULT_STALE_COMMAND == 0 and msg.fault_flags:
            rokad["stale_command_samples"] += 1  # an expired AssistCommand: safe output
        boot = msg.state == RokadState.STATE_DISARMED and msg.last_safety_event.startswith("boot")
        bad = not boot and (msg.state in (RokadState.STATE_FAULT, RokadState.STATE_ESTOP) or (
            msg.fault_flags & ~RokadState.FAULT_STALE_COMMAND))
        ev = (f"{names.get(int(msg.state), msg.state)} flags 0x{msg.fault_flags:x}: "
              f"{msg.last_safety_event}") if bad else ""
        if ev and ev != last_ev[0]:
            safety_events.append(f"t+{time.time() - t_start:.1f} s {ev}")
        last_ev[0] = ev

    src.create_subscription(RokadState, "/rokad/state", on_state, qos)
    detector_samples = {"left": 0, "right": 0}
    balance_steps = [0]

    def on_diag(arr: DiagnosticArray) -> None:
        for st in arr.status:
            kv = {v.key: v.value for v in st.values}
            if st.name.startswith("slip_detector: ") and kv.get("samples", "").isdigit():
                detector_samples[st.name.split(": ")[1]] = int(kv["samples"])
            elif "balance" in st.name and kv.get("steps", "").isdigit():
                balance_steps[0] = int(kv["steps"])

    src.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
    ex = make_executor(context=ctx)
    ex.add_node(src)

    def spin() -> None:
        with contextlib.suppress(ExternalShutdownException):
            ex.spin()

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    samples: list[tuple[float, dict[str, float], dict[str, float]]] = []
    sent = [0]
    late = [0]

    def snapshot() -> tuple[dict[str, float], dict[str, float]]:
        pids = {"bench (source + probes)": os.getpid()}
        for i, p in enumerate(descendants(proc.pid)):
            cmd = Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ").decode()[-60:]
            pids[f"child{i} {cmd.strip()}"] = p
        return ({k: rss_mib(p) for k, p in pids.items()}, {k: cpu_of(p) for k, p in pids.items()})

    def arm(timeout: float = 60.0) -> str:
        client = src.create_client(RokadRequest, "/rokad/arm")
        answer = "no answer from /rokad/arm"
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if client.wait_for_service(timeout_sec=1.0):
                fut = client.call_async(RokadRequest.Request(reason="bench_e2e_soak"))
                t_end = time.monotonic() + 5.0
                while not fut.done() and time.monotonic() < t_end:
                    time.sleep(0.05)
                res = fut.result() if fut.done() else None
                if res is not None:
                    answer = res.message
                    if res.success:
                        return f"armed ({answer})"
            time.sleep(0.5)
        return f"NOT armed: {answer}"

    t_start = time.time()
    try:
        deadline = time.monotonic() + 120.0
        while not (all(p.get_subscription_count() >= 1 for p in pubs.values())
                   and src.count_publishers("/rokad/state") >= 1):
            if time.monotonic() > deadline:
                raise RuntimeError(f"graph did not come up in 120 s (see {tmp})")
            time.sleep(0.2)
        time.sleep(1.0)
        print(f"ROKAD: {arm()}", flush=True)
        rss0, cpu0 = snapshot()
        samples.append((0.0, rss0, cpu0))
        period = 1.0 / args.rate
        n = int(args.minutes * 60.0 * args.rate)
        t0 = time.time() + 0.2
        t_start = t0
        next_report = t0 + args.every
        for k in range(n):
            target = t0 + k * period
            delay = target - time.time()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.005:
                late[0] += 1
            ns = round(target * 1e9)
            now = time.time()
            with lock:
                pub_time[ns] = now
                if k >= 20_000:  # keep 10 s of publish times per leg pair
                    pub_time.pop(round((t0 + (k - 20_000) * period) * 1e9), None)
            for side in ("left", "right"):
                f = frames[side][k % n_bag]
                pubs[side].publish(write_leg_imu(ns, f"{side}_leg", side,
                                                 [(ns, v) for _, v in f], 0.0, k))
            sent[0] = k + 1
            if now >= next_report:
                next_report += args.every
                rss, cpu = snapshot()
                samples.append((now - t0, rss, cpu))
                print(f"t+{now - t0:6.0f} s sent {sent[0]} x2, SlipState {received['left']}/"
                      f"{received['right']} (detector samples {detector_samples['left']}/"
                      f"{detector_samples['right']}), AssistCommand {received['assist']}, "
                      f"late {late[0]}, RSS [MiB] "
                      + " ".join(f"{v:.0f}" for v in rss.values())
                      + f", ROKAD {names.get(rokad['state'])} 0x{rokad['flags']:x}, load "
                      f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
        quiet, last = 0.0, -1
        while quiet < 2.0 and time.time() < t0 + n * period + 30.0:  # drain
            time.sleep(0.25)
            got = received["left"] + received["right"]
            quiet = quiet + 0.25 if got == last else 0.0
            last = got
        rss1, cpu1 = snapshot()
        samples.append((time.time() - t0, rss1, cpu1))
        time.sleep(1.5)  # the last diagnostics
        state_end = f"{names.get(rokad['state'])} flags 0x{rokad['flags']:x}"
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        ex.shutdown()
        src.destroy_node()
        rclpy.try_shutdown(context=ctx)
        spinner.join(timeout=5.0)
        log.close()
    wall = samples[-1][0]
    print(f"== soak {wall:.0f} s: LegImu sent {sent[0]} per leg, SlipState received "
          f"left {received['left']} right {received['right']} -> lost "
          f"{2 * sent[0] - received['left'] - received['right']}; samples the detectors "
          f"processed left {detector_samples['left']} right {detector_samples['right']} -> lost "
          f"before the detectors {2 * sent[0] - sum(detector_samples.values())}; balance "
          f"steps {balance_steps[0]}, AssistCommands {received['assist']}; publishes >5 ms "
          f"late {late[0]}")
    print(f"  LegImu -> SlipState latency: p50 {1e3 * pct(hist, 50):.2f} ms, p99 "
          f"{1e3 * pct(hist, 99):.2f} ms, max bin {1e3 * BIN_S * np.nonzero(hist)[0].max():.1f}"
          f" ms" if hist.any() else "  no SlipState matched a publish time")
    print(f"  safety events (FAULT/ESTOP or a fault flag other than STALE_COMMAND): "
          f"{len(safety_events)}; ROKAD at the end {state_end}; /rokad/state samples with only "
          f"STALE_COMMAND (an AssistCommand expired: safe output) {rokad['stale_command_samples']}"
          f" of {rokad['states']}")
    for ev in safety_events[:10]:
        print(f"    {ev}")
    print("  RSS [MiB] start -> end (max) and CPU [s] over the run, per process:")
    for key in samples[0][1]:
        series = [s[1].get(key, float("nan")) for s in samples]
        used = samples[-1][2].get(key, float("nan")) - samples[0][2].get(key, float("nan"))
        print(f"    {series[0]:7.1f} -> {series[-1]:7.1f} (max {np.nanmax(series):7.1f})  "
              f"CPU {used:7.1f} s  {key}")
    print(f"  load average at the end {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    sys.stdout.flush()


FULL_BAG = ROOT / "bags" / "slip_mu0.05_recovered_right_1khz.mcap"
SIDES = ("left", "right")


def _label(pid: int) -> str:
    """A readable name of a graph process (its --process group or executable + namespace)."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return f"pid {pid}"
    args = [a.decode(errors="replace") for a in argv if a]
    if "--process" in args:
        return args[args.index("--process") + 1]
    ns = next((a.split(":=")[1] for a in args if a.startswith("__ns:=")), "")
    exe = Path(args[0]).name if args else "?"
    if exe.startswith("python") and len(args) > 1:
        exe = Path(args[1]).name
    return f"{ns.strip('/')}_{exe}" if ns else exe


def full_graph_soak(args: argparse.Namespace) -> None:
    """``--graph full``: config/pipeline_full.yaml live at 1x from a looped 1 kHz bag."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from slip_bringup.core.graph import load_graph
    from slip_bringup.node_utils import make_executor
    from slip_bringup.slip_pipeline import group_priority, set_priority

    from slip_msgs.msg import AssistCommand, RokadState
    from slip_msgs.srv import RokadRequest

    sys.path.insert(0, str(ROOT / "bench"))
    from bench_e2e_replay import counts, graph_inputs

    bag = Path(args.bag) if args.bag else FULL_BAG
    graph = Path(args.graph_file) if args.graph_file else ROOT / "config" / "pipeline_full.yaml"
    dec = {s: 1 for s in SIDES}
    for spec in load_graph(graph).nodes:
        if spec.executable == "shoe_ingest":
            dec[spec.namespace.strip("/")] = int(dict(spec.parameters).get("decimation", 1))
    inputs = graph_inputs(bag)
    n_topics, dur = counts(bag)
    per_bag_s = sum(n_topics[t] for t in inputs) / dur  # raw samples per second of bag
    tmp = Path(tempfile.mkdtemp(prefix="e2e_soak_full_"))
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), PYTHONUNBUFFERED="1")
    print(f"bench_e2e_soak --graph full: {args.minutes:g} min of {bag.name} ({dur:.2f} s, "
          f"{len(inputs)} raw topics, looped with shifted stamps) at 1x through {graph.name}, "
          f"domain {DOMAIN}, nice {args.nice}, load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    if args.nice:
        os.setpriority(os.PRIO_PROCESS, 0, args.nice)
    plog = (tmp / "pipeline.log").open("w")
    composed = args.front in ("composed", "split")
    specs = load_graph(graph).nodes
    ingest = [spec.label for spec in specs if spec.executable in ("imu_ingest", "shoe_ingest")]
    # split: the control chain and the contact chain, each composed with a player
    chain_a = [spec.label for spec in specs if spec.executable in (
        "imu_ingest", "slip_detector", "balance_controller")]
    chain_b = [spec.label for spec in specs if spec.executable in (
        "shoe_ingest", "contact_estimator")]
    in_replay = [*chain_a, *chain_b] if args.front == "split" else ingest
    exclude = ["--exclude", ",".join(in_replay)] if composed else []
    pipe = subprocess.Popen(["slip_pipeline", "launch", str(graph), "--nice", str(args.nice),
                             *exclude], env=env, stdout=plog, stderr=subprocess.STDOUT,
                            start_new_session=True)
    # what the graph's first stage subscribes: the raw topics, or the ingest outputs
    first = ([] if args.front == "split" else
             [f"/{s}/{t}" for s in SIDES for t in ("imu/leg", "shoe/state")] if composed
             else inputs)
    player_label = "replay (ingest + player)" if composed else "slip_bag play"
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    node = rclpy.create_node("e2e_soak_probe", context=ctx)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    diag: dict[str, dict[str, str]] = {}
    lock = threading.Lock()

    def on_diag(arr: DiagnosticArray) -> None:
        with lock:
            for st in arr.status:
                diag[st.name] = {v.key: v.value for v in st.values}

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
    got = {"assist": 0}

    def on_assist(_data: bytes) -> None:
        got["assist"] += 1

    node.create_subscription(AssistCommand, "/rokad/assist_command", on_assist, qos, raw=True)
    safety_events: list[str] = []
    rokad = {"state": -1, "flags": 0, "stale_command_samples": 0, "states": 0}
    names = {0: "DISARMED", 1: "ARMED", 2: "ASSISTING", 3: "FAULT", 4: "ESTOP"}
    last_ev = [""]
    t_start = [time.time()]

    def on_state(msg: RokadState) -> None:
        rokad["states"] += 1
        rokad["state"], rokad["flags"] = int(msg.state), int(msg.fault_flags)
        if msg.fault_flags & ~RokadState.FAULT_STALE_COMMAND == 0 and msg.fault_flags:
            rokad["stale_command_samples"] += 1
        boot = msg.state == RokadState.STATE_DISARMED and msg.last_safety_event.startswith("boot")
        bad = not boot and (msg.state in (RokadState.STATE_FAULT, RokadState.STATE_ESTOP) or (
            msg.fault_flags & ~RokadState.FAULT_STALE_COMMAND))
        ev = (f"{names.get(int(msg.state), msg.state)} flags 0x{msg.fault_flags:x}: "
              f"{msg.last_safety_event}") if bad else ""
        if ev and ev != last_ev[0]:
            safety_events.append(f"t+{time.time() - t_start[0]:.1f} s {ev}")
        last_ev[0] = ev

    node.create_subscription(RokadState, "/rokad/state", on_state, qos)
    clock_ns = [0]

    def on_clock(msg: Clock) -> None:
        clock_ns[0] = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec

    node.create_subscription(Clock, "/clock", on_clock, 10)
    ex = make_executor(context=ctx)
    ex.add_node(node)

    def spin() -> None:
        with contextlib.suppress(ExternalShutdownException):
            ex.spin()

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    clock_stop = threading.Event()

    def clock_on() -> None:
        """/clock on after the player stopped: the graph's timers (diagnostics) run on it."""
        pub = node.create_publisher(Clock, "/clock", QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE))
        base, t_base = clock_ns[0], time.monotonic_ns()
        while not clock_stop.wait(0.01):
            sec, nsec = divmod(base + time.monotonic_ns() - t_base, 1_000_000_000)
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = sec, nsec
            pub.publish(msg)

    def val(name: str, key: str) -> int:
        with lock:
            v = diag.get(name, {}).get(key, "")
        return int(v) if v.lstrip("-").isdigit() else -1

    def stages() -> dict[str, int]:
        out: dict[str, int] = {}
        for s in SIDES:
            with lock:
                imu = [k for k in diag if k.startswith(f"imu_ingest: {s} ") and
                       not k.endswith("frames")]
                shoe = [k for k in diag if k.startswith(f"shoe_ingest: {s} ") and
                        not k.endswith("frames")]
            out[f"{s} raw IMU samples in"] = sum(val(k, "accepted") + val(k, "rejected")
                                                 for k in imu)
            out[f"{s} raw shoe samples in"] = sum(val(k, "accepted") + val(k, "rejected")
                                                  for k in shoe)
            out[f"{s} LegImu out"] = val(f"imu_ingest: {s} frames", "frames")
            out[f"{s} LegImu in (detector samples)"] = val(f"slip_detector: {s}", "samples")
            out[f"{s} LegImu sequence gaps"] = val(
                f"slip_detector: {s}", "sequence gaps (LegImu lost upstream or in the queue)")
            frames = val(f"shoe_ingest: {s} frames", "frames")
            out[f"{s} SmartShoe out"] = -(-frames // dec[s]) if frames >= 0 else -1
            out[f"{s} SmartShoe in (contact)"] = val(f"contact_estimator: {s}", "frames_in")
            out[f"{s} SlipState in (balance)"] = val("balance_controller: recovery",
                                                     f"slip_states_in_{s}")
            out[f"{s} ContactPatch in (balance)"] = val("balance_controller: recovery",
                                                        f"contact_patches_in_{s}")
        out["AssistCommand out (balance)"] = val("balance_controller: recovery",
                                                 "assist_commands_out")
        out["AssistCommand in (bench)"] = got["assist"]
        for k in ("rejected_commands", "expired_on_arrival", "tx", "rx", "crc_errors",
                  "counter_errors", "error_frames"):
            out[f"driver {k}"] = val("rokad_driver: ROKAD link", k)
        out["device send_errors"] = val("rokad_sim: simulated ROKAD", "send_errors")
        out["device limit_violations"] = val("rokad_sim: simulated ROKAD", "limit_violations")
        return out

    def snapshot() -> tuple[dict[str, float], dict[str, float]]:
        pids = {_label(p): p for p in descendants(pipe.pid)
                if _label(p) not in ("slip_pipeline",)}
        pids["bench probe"] = os.getpid()
        if play is not None and play.poll() is None:
            pids[player_label] = play.pid
        if play_b is not None and play_b.poll() is None:
            pids["replay B (shoe + contact)"] = play_b.pid
        return ({k: rss_mib(p) for k, p in pids.items()}, {k: cpu_of(p) for k, p in pids.items()})

    def arm(timeout: float = 60.0) -> str:
        client = node.create_client(RokadRequest, "/rokad/arm")
        answer = "no answer from /rokad/arm"
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if client.wait_for_service(timeout_sec=1.0):
                fut = client.call_async(RokadRequest.Request(reason="bench_e2e_soak"))
                t_end = time.monotonic() + 5.0
                while not fut.done() and time.monotonic() < t_end:
                    time.sleep(0.05)
                res = fut.result() if fut.done() else None
                if res is not None:
                    answer = res.message
                    if res.success:
                        return f"armed ({answer})"
            time.sleep(0.5)
        return f"NOT armed: {answer}"

    play: subprocess.Popen[str] | None = None
    play_b: subprocess.Popen[str] | None = None
    samples: list[tuple[float, dict[str, float], dict[str, float]]] = []
    loads: list[tuple[float, ...]] = []
    play_out = ""
    try:
        deadline = time.monotonic() + 180.0
        while not (node.count_publishers("/rokad/state") >= 1 and all(
                node.count_subscribers(t) >= 1 for t in first)):
            if time.monotonic() > deadline:
                raise RuntimeError(f"graph did not come up in 180 s (see {tmp})")
            time.sleep(0.2)
        time.sleep(1.0)
        print(f"ROKAD: {arm()}", flush=True)
        nice = args.nice

        def niced() -> None:  # in the player's own new session: its autogroup too
            if nice:
                set_priority(os.getpid(), nice)

        replay = ["slip_pipeline", "replay", str(graph), str(bag), "--rate", "1", "--loop",
                  "--duration", f"{args.minutes * 60:g}", "--linger", "2.5"]
        if args.front == "split":
            # both players start at the same wall time: the chains share the bag's time line
            start_at = f"{time.time() + 20.0:.3f}"
            player_label = "replay A (imu + detectors + balance)"
            # the control chain at the SCHED_FIFO priority pipeline_full gives its process
            rt = group_priority([n for n in load_graph(graph).nodes if n.label in chain_a])
            command = [*replay, "--only", ",".join(chain_a), "--start-at", start_at,
                       "--wait-for", "/rokad/assist_command=1", "--rt-priority", str(rt)]
            play_b = subprocess.Popen(
                [*replay, "--only", ",".join(chain_b), "--start-at", start_at, "--no-clock-out",
                 *(f"--wait-for=/{s}/contact_patch=1" for s in SIDES)], env=env,
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                start_new_session=True, preexec_fn=niced)
        elif composed:  # ends by itself after its --duration of bag time
            command = [*replay, "--only", ",".join(ingest), "--wait-for", "/clock=1",
                       *(f"--wait-for={t}=1" for t in first)]
        else:
            command = ["slip_bag", "play", str(bag), "--loop", "--clock", "--topics", *inputs,
                       "--wait-for-subscribers", "1", "--settle", "0.5", "-q"]
        play = subprocess.Popen(command, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True,
                                preexec_fn=niced)
        t0 = time.time()
        t_start[0] = t0
        rss0, cpu0 = snapshot()
        samples.append((0.0, rss0, cpu0))
        loads.append(os.getloadavg())
        end = t0 + args.minutes * 60.0
        next_report = t0 + args.every
        while time.time() < end:
            time.sleep(min(1.0, max(0.0, end - time.time())))
            if play.poll() is not None:
                text = play.stdout.read() if play.stdout else ""
                if not composed:
                    raise RuntimeError(f"slip_bag play ended early: {text}")
                play_out = text
                break
            if time.time() >= next_report:
                next_report += args.every
                rss, cpu = snapshot()
                samples.append((time.time() - t0, rss, cpu))
                loads.append(os.getloadavg())
                st = stages()
                print(f"t+{time.time() - t0:5.0f} s LegImu out/in "
                      f"{st['left LegImu out']}/{st['left LegImu in (detector samples)']} "
                      f"{st['right LegImu out']}/{st['right LegImu in (detector samples)']}, "
                      f"SmartShoe {st['left SmartShoe out']}/{st['left SmartShoe in (contact)']} "
                      f"{st['right SmartShoe out']}/{st['right SmartShoe in (contact)']}, "
                      f"AssistCommand {st['AssistCommand out (balance)']}/"
                      f"{st['AssistCommand in (bench)']}, CPU [s] "
                      + " ".join(f"{k} {v:.0f}" for k, v in cpu.items()) + ", RSS [MiB] "
                      + " ".join(f"{k} {v:.0f}" for k, v in rss.items())
                      + f", ROKAD {names.get(rokad['state'])} 0x{rokad['flags']:x}, load "
                      f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
        rss1, cpu1 = snapshot()  # the graph's CPU over the played time (play still running)
        t_cpu = time.time() - t0
        if composed:  # the replay ends by itself after its --duration of bag time
            if play.poll() is None:
                play_out, _ = play.communicate(timeout=args.minutes * 60 + 300)
            if play_b is not None:
                out_b, _ = play_b.communicate(timeout=300)
                play_out += "\n" + out_b
        else:
            os.killpg(play.pid, signal.SIGINT)
            play_out, _ = play.communicate(timeout=120)
        clocker = threading.Thread(target=clock_on, daemon=True)
        clocker.start()
        # drain: the message counters stop moving (diagnostics come at 1 Hz; the CAN link
        # counters run on: heartbeats and status frames), at most 60 s
        last, quiet = None, 0.0
        drain_end = time.time() + 60.0
        while quiet < 3.0 and time.time() < drain_end:
            time.sleep(0.5)
            now_st = {k: v for k, v in stages().items() if not k.startswith(("driver", "device"))}
            quiet = quiet + 0.5 if now_st == last else 0.0
            last = now_st
        final = stages()
        state_end = f"{names.get(rokad['state'])} flags 0x{rokad['flags']:x}"
        clock_stop.set()
    finally:
        clock_stop.set()
        for p in (play, play_b):
            if p is not None and p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
        os.killpg(pipe.pid, signal.SIGINT)
        try:
            pipe.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(pipe.pid, signal.SIGKILL)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        spinner.join(timeout=5.0)
        plog.close()
    played: dict[str, int] = {}
    for line in play_out.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0].startswith("/") and parts[1].isdigit():
            played[parts[0]] = int(parts[1])  # slip_bag play: "  /topic  N"
        elif len(parts) == 3 and parts[0].startswith("/") and parts[1] == "played":
            played[parts[0]] = int(parts[2])  # slip_pipeline replay: "  /topic  played N"
    summary = "; ".join(ln.strip() for ln in play_out.splitlines()
                        if "published" in ln or "replayed" in ln) or play_out[-300:]
    bag_s = sum(played.values()) / per_bag_s
    print(f"== full-graph soak {t_cpu:.0f} s at 1x: {summary.strip()}; {bag_s:.0f} s of bag "
          f"played in {t_cpu:.0f} s wall ({bag_s / t_cpu:.2f}x: below 1 means the player fell "
          "behind, nothing is lost by that)")
    for line in play_out.splitlines():
        if "timing" in line or "warning" in line or line.startswith("[slip_pipeline]"):
            print(f"  play: {line.strip()}")
    print(f"  {'stage':44s} {'count':>10s}")
    lost_total = 0
    for s in SIDES:
        raw_imu = sum(v for t, v in played.items() if t.startswith(f"/{s}/imu/"))
        raw_shoe = sum(v for t, v in played.items() if t.startswith(f"/{s}/shoe/"))
        pairs = [
            (f"{s} raw IMU samples played", raw_imu, f"{s} raw IMU samples in"),
            (f"{s} raw shoe samples played", raw_shoe, f"{s} raw shoe samples in"),
            (f"{s} LegImu out", final[f"{s} LegImu out"], f"{s} LegImu in (detector samples)"),
            (f"{s} SlipState out (= detector samples)", final[f"{s} LegImu in (detector samples)"],
             f"{s} SlipState in (balance)"),
            (f"{s} SmartShoe out", final[f"{s} SmartShoe out"], f"{s} SmartShoe in (contact)"),
            (f"{s} ContactPatch out (one per SmartShoe)", final[f"{s} SmartShoe in (contact)"],
             f"{s} ContactPatch in (balance)"),
        ]
        for what, n_out, key in pairs:
            lost = n_out - final[key]
            lost_total += max(lost, 0)
            print(f"  {what:44s} {n_out:10d} -> {key}: {final[key]} (lost {lost})")
        print(f"  {s} LegImu sequence gaps at the detector: {final[f'{s} LegImu sequence gaps']}")
    lost = final["AssistCommand out (balance)"] - final["AssistCommand in (bench)"]
    lost_total += max(lost, 0)
    print(f"  {'AssistCommand out (balance)':44s} {final['AssistCommand out (balance)']:10d} -> "
          f"received here {final['AssistCommand in (bench)']} (lost {lost}); driver rejected "
          f"{final['driver rejected_commands']}, expired on arrival "
          f"{final['driver expired_on_arrival']}")
    print(f"  CAN: driver tx {final['driver tx']} rx {final['driver rx']} frames, CRC errors "
          f"{final['driver crc_errors']}, counter errors {final['driver counter_errors']}, error "
          f"frames {final['driver error_frames']}; device send errors "
          f"{final['device send_errors']}, limit violations {final['device limit_violations']}")
    print(f"  messages lost over the counted stages: {lost_total} (the raw -> ingest stage "
          "counts what the ingest nodes received; frames the aligner cannot complete are not "
          "losses: see unmatched in its diagnostics)")
    print(f"  safety events (FAULT/ESTOP or a fault flag other than STALE_COMMAND): "
          f"{len(safety_events)}; ROKAD at the end {state_end}; /rokad/state samples with only "
          f"STALE_COMMAND {rokad['stale_command_samples']} of {rokad['states']}")
    for ev in safety_events[:10]:
        print(f"    {ev}")
    print(f"  RSS [MiB] every {args.every:g} s, and CPU [cores] over the {t_cpu:.0f} s played:")
    graph_cores = 0.0
    for key in samples[0][1]:
        series = [smp[1].get(key, float("nan")) for smp in samples] + [rss1.get(key, float("nan"))]
        cores = (cpu1.get(key, float("nan")) - samples[0][2].get(key, float("nan"))) / t_cpu
        if key not in ("bench probe", "slip_bag play"):  # the composed replay is graph too
            graph_cores += cores
        print(f"    {key:22s} " + " ".join(f"{v:6.1f}" for v in series)
              + f"   CPU {cores:.3f}")
    print(f"  graph CPU without {'bench' if composed else 'player and bench'}: "
          f"{graph_cores:.2f} cores = core-s per bag-s (1x)"
          + (" (the composed process hosts the ingest nodes and the player)" if composed else ""))
    print("  load average (1, 5, 15 min) at each report: "
          + "; ".join(", ".join(f"{x:.2f}" for x in ld) for ld in loads)
          + f"; at the end {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"  logs: {tmp}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
