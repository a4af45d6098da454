"""End-to-end latency at 1 kHz: LegImu publish -> slip_detector -> balance_controller ->
rokad_driver -> HOST_COMMAND frame on the (virtual) CAN bus, multi- and single-process.

    python bench/bench_e2e_latency.py [--mode multi|grouped|single|both|all] [--seconds 5]
                                      [--rt-priority N (SCHED_FIFO; default 0: none)]

Input: the two legs' LegImu frames of a gait_sim trial (bags/demo_slip.mcap, or a trial
simulated to /tmp on first use), built from its raw IMUs exactly as imu_ingest does (mounting
rotation of config/imu_ingest.yaml, slip_detection's CDR writer) and published at 1 kHz per
leg with fresh stamps (stamp k = T0 + k ms on the wall clock, so the driver's command expiry
on the ROS clock holds). The chain measured is the 1 kHz critical path: the ingest and the
shoe/contact branch are not in it (the balance controller steps on SlipState; contact only
refines the ZMP).

Measuring points (all wall clock, ``time.time()``, one machine):
  * the LegImu stamp: the time it is published (this process only publishes);
  * t_drv: the driver accepting the AssistCommand of that stamp (``RokadHost.set_target``,
    wrapped on the driver's host object -- no rokad_driver file is changed);
  * t_can: the first HOST_COMMAND frame (id 0x100) the driver's command loop puts on the
    virtual bus after t_drv: the return of the driver bus's ``send`` (wrapped), when the
    frame is in the device's receive queue.
rokad_driver + rokad_sim run in a child process of this bench (python-can's virtual bus is
in-process). ``multi``: the two slip_detectors and the balance_controller are
separate processes (``slip_pipeline launch`` of a generated graph); ``grouped``: those three
share one process (a ``process:`` group, as in config/pipeline_full.yaml); ``single``: every
node of the chain, driver and device included, in one process, composed as ``slip_pipeline
launch --single-process`` composes it (slip_bringup.intra_process: SlipState, AssistCommand
and the driver's topics in-process, LegImu from this process over DDS). Every process spins
``slip_bringup.node_utils.make_executor`` (SLIPGUARD_EXECUTOR, events by default). The
HOST_COMMAND loop runs at 500 Hz and, with ``send_on_command`` (default), also sends a frame as
soon as a command is accepted, so t_can - t_drv is the driver's own cycle cost. Prints p50/p99/max,
the CPU time of the graph, rokad and source processes, and the load average (shared machine).
"""

from __future__ import annotations

import argparse
import contextlib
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
from slip_bringup.core.realtime import realtime_env

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = int(os.environ.get("SLIPGUARD_BENCH_DOMAIN") or os.environ.get("ROS_DOMAIN_ID") or "97")


def trial_bag(arg: str | None) -> Path:
    """The trial to take the IMU data from (simulated on first use)."""
    if arg:
        return Path(arg)
    bag = ROOT / "bags" / "demo_slip.mcap"
    if bag.is_file():
        return bag
    out = Path(tempfile.gettempdir()) / "slipguard_bench_e2e_trial.mcap"
    if not out.is_file():
        print(f"simulating {out} (gait_sim trial, slip)", flush=True)
        subprocess.run(["gait_sim", "trial", "-o", str(out), "--scenario", "slip", "--mu", "0.05",
                        "--speed", "1.2", "--seed", "3", "--duration", "4"], check=True)
    return out


def leg_frames(bag: Path, side: str) -> list[list[tuple[int, tuple[float, ...]]]]:
    """Rotated five-IMU frames (sample stamp offsets [ns], values) of one leg, by log time."""
    from slip_bringup.bag_io import BagReader
    from slip_detection.bag_data import load_mounting
    from slip_detection.core.imu_alignment import IMU_NAMES, mounting_rotation, rotate
    from slip_detection.core.imu_cdr import read_imu

    axes = load_mounting(ROOT / "config" / "imu_ingest.yaml")[side]
    rot = {n: mounting_rotation(n, side, axes[n]).tolist() for n in IMU_NAMES}
    topics = [f"/{side}/imu/{n}" for n in IMU_NAMES]
    name_of = dict(zip(topics, IMU_NAMES, strict=True))
    frames: dict[int, dict[str, tuple[float, ...]]] = {}
    for rec in BagReader(bag).messages(topics=topics):
        _, (wx, wy, wz, ax, ay, az) = read_imu(rec.data)
        r = rot[name_of[rec.topic]]
        frames.setdefault(rec.log_time_ns, {})[name_of[rec.topic]] = (
            tuple(rotate(r, wx, wy, wz)) + tuple(rotate(r, ax, ay, az)))
    return [[(0, f[n]) for n in IMU_NAMES] for _, f in sorted(frames.items())
            if len(f) == len(IMU_NAMES)]


def graph_file(folder: Path, grouped: bool = False, balance_group: bool = False,
               rt_priority: int = 0) -> Path:
    """slip_detector x2 + balance_controller (absolute params paths).

    ``grouped``: the three in one process; ``balance_group``: the balance controller alone in a
    process group (so it spins make_executor too; its own main() spins rclpy.spin);
    ``rt_priority``: every node's (as config/pipeline_full.yaml gives the control process).
    """
    cfg = ROOT / "config"
    text = ["graph: e2e_latency", "description: 1 kHz critical path for bench_e2e_latency",
            "nodes:"]
    for side in ("left", "right"):
        text += [f"  - label: {side}_slip_detector", "    package: slip_detection",
                 "    executable: slip_detector", f"    namespace: /{side}",
                 f"    params: [{cfg / 'subject.yaml'}, {cfg / 'slip_detector.yaml'}]"]
        text += ["    process: control"] if grouped else []
        text += [f"    rt_priority: {rt_priority}"] if rt_priority else []
    text += ["  - label: balance_controller", "    package: balance_control",
             "    executable: balance_controller",
             f"    params: [{cfg / 'subject.yaml'}, {cfg / 'balance_controller.yaml'}]"]
    text += ["    process: control"] if grouped else (
        ["    process: balance"] if balance_group else [])
    text += [f"    rt_priority: {rt_priority}"] if rt_priority else []
    path = folder / "pipeline_e2e_latency.yaml"
    path.write_text("\n".join(text) + "\n")
    return path


def in_process_nodes(graph: Path, context: Any) -> list[Any]:
    """The graph's nodes built in this process, as slip_pipeline --single-process does."""
    from slip_bringup.core.graph import load_graph
    from slip_bringup.slip_pipeline import node_class, write_overrides

    g = load_graph(graph)
    overrides = write_overrides(g, graph.parent)
    return [node_class(spec)(cli_args=spec.ros_args(overrides.get(spec.label)), context=context)
            for spec in g.nodes]


def rokad_side(mode: str, graph: Path, out: Path) -> None:
    """Child process: rokad_driver + rokad_sim (+ every graph node in ``single`` mode).

    Hooks the driver's acceptance of each AssistCommand (``RokadHost.set_target``) and every
    HOST_COMMAND frame on the virtual bus (python-can Notifier on a third bus of the channel),
    prints READY once armed and writes what it saw to ``out`` (npz) on SIGINT.
    """
    import can
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rokad_driver.core.protocol import ID_HOST_COMMAND
    from rokad_driver.mock_pair import make_pair
    from slip_bringup.core.realtime import (
        RT_SWITCH_INTERVAL_S,
        apply_from_env,
        collect_before_threads,
        freeze_startup_heap,
    )
    from slip_bringup.intra_process import IntraProcessBus
    from slip_bringup.node_utils import make_executor

    collect_before_threads()  # as every node process: the one full GC pass, before threads
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    chan = f"e2e_{os.getpid()}"
    driver, sim = make_pair(context=ctx, channel=chan, sim_params={"wearer_stiffness": 200.0})
    nodes: list[Any] = [driver, sim]
    if mode == "single":
        nodes += in_process_nodes(graph, ctx)
    ex = make_executor(context=ctx)  # SLIPGUARD_EXECUTOR, events by default (as the graph)
    accepted: list[tuple[float, float]] = []  # (stamp, t_drv)
    host = driver.host
    assert host is not None, "driver did not configure"
    original = host.set_target

    def set_target(raw: Any, *args: Any, **kwargs: Any) -> Any:
        accepted.append((raw.stamp, time.time()))
        return original(raw, *args, **kwargs)

    host.set_target = set_target  # type: ignore[method-assign]
    frames_t: list[float] = []
    # the driver's own send, wrapped: a listener bus on the channel cost the process ~7 % of
    # a core (python-can's virtual bus deep-copies every frame for every receiver, ~25 us)
    drv_bus = driver.bus
    assert drv_bus is not None, "driver has no bus"
    bus_send = drv_bus.send

    def send(msg: can.Message, timeout: float | None = None) -> None:
        bus_send(msg, timeout)
        if msg.arbitration_id == ID_HOST_COMMAND:  # on the bus: queued to the device
            frames_t.append(time.time())

    drv_bus.send = send  # type: ignore[method-assign]
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())

    def spin() -> None:
        if mode == "single":  # composed, as slip_pipeline launch --single-process does
            bus = IntraProcessBus()  # owned by this thread, which spins the nodes
            bus.compose(nodes)
            nodes[0].create_timer(1e-2, bus.drain, clock=Clock(clock_type=ClockType.STEADY_TIME))
        for nd in nodes:
            ex.add_node(nd)
        with contextlib.suppress(ExternalShutdownException):
            ex.spin()

    # as a node process of the graph does (node_utils.apply_realtime): the heap frozen, a 1 ms
    # GIL interval, SCHED_FIFO for every thread made so far if asked (the spinner inherits it)
    freeze_startup_heap()  # and its start-up heap out of the GC, as node_utils.apply_realtime
    failed = apply_from_env(default_interval=RT_SWITCH_INTERVAL_S)
    if failed:
        print(f"rokad side: {failed}", file=sys.stderr, flush=True)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    c0 = time.process_time()
    try:
        while not stop.is_set() and driver.count_publishers("/rokad/assist_command") < 1:
            stop.wait(0.2)
        for _ in range(50):
            if host.arm(time.monotonic(), "bench_e2e_latency").success:
                break
            time.sleep(0.1)
        print(f"READY {host.safety.state.name}", flush=True)
        c0 = time.process_time()
        while not stop.wait(0.2):
            pass
    finally:
        cpu = time.process_time() - c0
        state = f"{host.safety.state.name} 0x{int(host.safety.faults):x} {host.safety.last_event}"
        ex.shutdown()
        for nd in nodes:
            nd.destroy_node()
        rclpy.try_shutdown(context=ctx)
        spinner.join(timeout=5.0)
        np.savez(out, accepted=np.array(accepted, dtype=float).reshape(-1, 2),
                 frames=np.array(frames_t, dtype=float), cpu=cpu, state=state)


def _tree(pid: int) -> tuple[list[int], dict[int, float]]:
    """A process and all its descendants, and every process's user + system CPU [s]."""
    tick = os.sysconf("SC_CLK_TCK")
    parent: dict[int, int] = {}
    cpu: dict[int, float] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            with contextlib.suppress(OSError, IndexError, ValueError):
                f = (d / "stat").read_text().rsplit(")", 1)[1].split()
                parent[int(d.name)] = int(f[1])
                cpu[int(d.name)] = (int(f[11]) + int(f[12])) / tick
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += [c for c, pp in parent.items() if pp == p]
    return out, cpu


def child_cpu(pid: int) -> float:
    """User + system CPU [s] of a process and all its descendants (from /proc)."""
    pids, cpu = _tree(pid)
    return sum(cpu.get(p, 0.0) for p in pids)


def fifo_priorities(pid: int) -> set[int]:
    """SCHED_FIFO priorities (0: not FIFO) of the busy threads of a process tree."""
    out: set[int] = set()
    for p in _tree(pid)[0]:
        for task in Path(f"/proc/{p}/task").glob("*"):
            with contextlib.suppress(OSError):
                t = int(task.name)
                out.add(os.sched_getparam(t).sched_priority
                        if os.sched_getscheduler(t) == os.SCHED_FIFO else 0)
    return out


def renice(pid: int, nice: int) -> None:
    """Set the nice value of a process and all its descendants (threads included).

    With sched_autogroup (on here) the CPU is first shared between sessions (autogroups),
    nice only ranks tasks inside one: the autogroup nice (/proc/PID/autogroup) of every
    session leader below ``pid`` is set too (not this process's: that is the caller's session).
    """
    todo = [pid]
    while todo:
        p = todo.pop()
        with contextlib.suppress(OSError, IndexError, ValueError):
            sid = int(Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[3])
            if sid == p and p != os.getpid():
                Path(f"/proc/{p}/autogroup").write_text(str(nice))
        for task in Path(f"/proc/{p}/task").glob("*"):
            with contextlib.suppress(OSError, ValueError):
                os.setpriority(os.PRIO_PROCESS, int(task.name), nice)
        with contextlib.suppress(OSError):
            todo += [int(c) for c in Path(f"/proc/{p}/task/{p}/children").read_text().split()]


def run(mode: str, bag: Path, seconds: float, rate: float = 1000.0,
        nice: int = 0, rt_priority: int = 0) -> dict[str, Any]:
    """Measure one mode: graph process(es) + rokad process, LegImu from this process."""
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from slip_detection.core.imu_cdr import write_leg_imu

    from slip_msgs.msg import LegImu

    frames = {s: leg_frames(bag, s) for s in ("left", "right")}
    n_bag = min(len(v) for v in frames.values())
    period = 1.0 / rate
    n = int(seconds * rate)
    tmp = Path(tempfile.mkdtemp(prefix="e2e_lat_"))
    graph = graph_file(tmp, grouped=mode == "grouped", balance_group=mode == "split",
                       rt_priority=rt_priority)
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    # the rokad side as config/pipeline_full.yaml's rokad process: 5 above the chain (in
    # single mode it is the whole chain's process)
    side_prio = rt_priority + 5 if rt_priority and mode != "single" else rt_priority
    side_env = {**env, **realtime_env(min(99, side_prio))}
    proc = None
    log = (tmp / "pipeline.log").open("w")
    if mode in ("multi", "grouped", "split"):
        proc = subprocess.Popen(["slip_pipeline", "launch", str(graph)], env=env,
                                stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    result = tmp / "rokad_side.npz"
    side = subprocess.Popen([sys.executable, __file__, "--role", "rokad", "--mode", mode,
                             "--graph", str(graph), "--out", str(result)], env=side_env,
                            stdout=subprocess.PIPE, stderr=log, text=True,
                            start_new_session=True)  # its own session, as a graph node
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    client = rclpy.create_node("e2e_latency_source", context=ctx)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {s: client.create_publisher(LegImu, f"/{s}/imu/leg", qos) for s in ("left", "right")}
    late = 0
    pub_t = np.full(n, np.nan)
    cpu: dict[str, float] = {}
    try:
        assert side.stdout is not None
        ready = side.stdout.readline().strip()
        if not ready.startswith("READY"):
            raise RuntimeError(f"rokad side did not start (see {tmp / 'pipeline.log'})")
        deadline = time.monotonic() + 120.0
        while not all(p.get_subscription_count() >= 1 for p in pubs.values()):
            if time.monotonic() > deadline:
                raise RuntimeError("graph did not come up in 120 s")
            time.sleep(0.2)
        time.sleep(1.0)
        policy = {"graph": sorted(fifo_priorities(proc.pid)) if proc else [],
                  "rokad": sorted(fifo_priorities(side.pid))}  # what the processes really run
        if nice:  # every process and thread of the chain, this one included
            for pid in [os.getpid(), side.pid] + ([proc.pid] if proc else []):
                renice(pid, nice)
        cpu0 = {"graph": child_cpu(proc.pid) if proc else 0.0, "rokad": child_cpu(side.pid),
                "source": time.process_time()}
        warm = int(0.5 * rate)
        t0 = time.time() + 0.2
        for k in range(n + warm):  # stamp = the publish time (wall clock)
            delay = t0 + k * period - time.time()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.005:
                late += 1
            now = time.time()
            ns = round(now * 1e9)
            if k >= warm:
                pub_t[k - warm] = ns * 1e-9
            for s_ in ("left", "right"):
                f = frames[s_][k % n_bag]
                pubs[s_].publish(write_leg_imu(ns, f"{s_}_leg", s_,
                                               [(ns, v) for _, v in f], 0.0, k))
        time.sleep(3.0)  # drain
        cpu = {"graph": (child_cpu(proc.pid) if proc else 0.0) - cpu0["graph"],
               "rokad": child_cpu(side.pid) - cpu0["rokad"],
               "source": time.process_time() - cpu0["source"]}
    finally:
        side.send_signal(signal.SIGINT)
        try:
            side.wait(timeout=30)
        except subprocess.TimeoutExpired:
            side.kill()
        if proc is not None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
        client.destroy_node()
        rclpy.try_shutdown(context=ctx)
        log.close()
    seen = np.load(result)
    first = pub_t[0]
    acc = seen["accepted"]
    acc = acc[acc[:, 0] >= first - 1e-6] if len(acc) else acc
    ft = np.sort(seen["frames"])
    to_drv = acc[:, 1] - acc[:, 0] if len(acc) else np.array([])
    j = np.searchsorted(ft, acc[:, 1]) if len(acc) else np.array([], dtype=int)
    ok = j < len(ft)
    to_can = ft[j[ok]] - acc[ok, 0] if len(acc) else np.array([])
    wall = n * period + 3.0
    return {"mode": mode, "sent": n, "commands": len(to_drv), "to_driver": to_drv,
            "to_can": to_can, "late": late, "rate": rate, "load": os.getloadavg(),
            "cpu": cpu, "wall": wall, "state": str(seen["state"]), "nice": nice,
            "rt": rt_priority, "policy": policy}


def show(r: dict[str, Any]) -> None:
    def dist(a: np.ndarray) -> str:
        if len(a) == 0:
            return "none"
        p50, p99 = np.percentile(a, [50, 99]) * 1e3
        return f"p50 {p50:.2f} ms  p99 {p99:.2f} ms  max {a.max() * 1e3:.1f} ms"
    la = ", ".join(f"{x:.1f}" for x in r["load"])
    cpu = ", ".join(f"{k} {v:.1f} s ({100 * v / r['wall']:.0f} %)" for k, v in r["cpu"].items())
    nice = f" (nice {r['nice']})" if r["nice"] else ""
    pol = ", ".join(f"{k} {'/'.join(map(str, v))}" for k, v in r["policy"].items() if v)
    nice += (f" (rt_priority {r['rt']}; SCHED_FIFO priorities of the threads: {pol})"
             if r["rt"] else "")
    print(f"== {r['mode']}{nice}: {r['sent']} LegImu per leg at {r['rate']:.0f} Hz, "
          f"{r['commands']} AssistCommands reached the driver, {r['late']} publishes >5 ms late;"
          f" load average {la}")
    print(f"  CPU over the run (user+sys, incl. children): {cpu}; ROKAD at the end {r['state']}")
    print(f"  LegImu stamp (= publish time) -> driver accepts AssistCommand: "
          f"{dist(r['to_driver'])}")
    print(f"  LegImu stamp (= publish time) -> HOST_COMMAND frame on CAN:    {dist(r['to_can'])}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("multi", "split", "grouped", "single", "both", "all"),
                    default="all", help="multi: a process per node; split: a process per node, "
                    "the balance controller's as a process group (events executor); grouped: "
                    "detectors and balance controller in one process; both: multi + single; "
                    "all: the four")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--bag", default=None)
    ap.add_argument("--rate", type=float, action="append", default=None,
                    help="LegImu rate [Hz] per leg (repeatable; default 1000)")
    ap.add_argument("--nice", type=int, default=0,
                    help="nice value for every process of the chain (e.g. -10: the chain gets "
                    "the CPU it needs on a shared machine; needs CAP_SYS_NICE)")
    ap.add_argument("--rt-priority", type=int, default=0, metavar="N",
                    help="SCHED_FIFO priority of the chain's processes (rt_priority in the "
                    "generated graph), rokad side N+5 (slip_bringup.core.realtime; the line "
                    "printed says what the threads really got); the source keeps normal "
                    "scheduling; default 0: normal scheduling, as config/pipeline_full.yaml")
    ap.add_argument("--role", default="main", help=argparse.SUPPRESS)
    ap.add_argument("--graph", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if args.role == "rokad":
        rokad_side(args.mode, Path(args.graph), Path(args.out))
        return
    bag = trial_bag(args.bag)
    print(f"bench_e2e_latency: {bag}, targets p50 <= 2 ms, p99 <= 10 ms; cpus {os.cpu_count()}")
    modes = {"both": ("multi", "single"), "all": ("multi", "split", "grouped", "single")}.get(
        args.mode, (args.mode,))
    for mode, rate in [(m, r) for m in modes for r in (args.rate or [1000.0])]:
        try:
            show(run(mode, bag, args.seconds, rate, args.nice, args.rt_priority))
        except Exception as err:  # a bench prints what failed, the next mode still runs
            print(f"== {mode}-process at {rate:.0f} Hz: FAILED: {err!r}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
