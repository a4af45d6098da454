"""slip_pipeline: bring up a SlipGuard node graph, or run one executable as ``ros2 run`` does.

Usage::

    slip_pipeline launch ingest                    # config/pipeline_ingest.yaml, a process per node
    slip_pipeline launch ingest --single-process   # all nodes in one process, one executor
    slip_pipeline launch ingest --duration 10      # stop after 10 s
    slip_pipeline launch full --nice -10           # every node at nice -10 (shared host)
    slip_pipeline launch full --no-realtime        # ignore the graph's rt_priority
    slip_pipeline launch full --exclude left_imu_ingest,right_imu_ingest   # all but these
    slip_pipeline replay full BAG -o OUT.mcap      # the graph composed in one process with
                                                   # the bag player and a recorder (no DDS)
    slip_pipeline replay full BAG --only left_imu_ingest,right_imu_ingest,left_shoe_ingest,\
        right_shoe_ingest --rate 1 --loop --duration 600   # a composed sensor front end
    slip_pipeline show ingest                      # print the command of every node
    slip_pipeline run slip_detection imu_ingest --ros-args -r __ns:=/left

``replay`` composes the graph's nodes (or ``--only`` some of them) in one process with an
in-process bag player and recorder, connected by slip_bringup.intra_process (no DDS hop, no
message lost, sim-time timers fired at the bag's time): see slip_bringup.replay.

``launch`` forwards SIGINT/SIGTERM to the nodes, stops them cleanly (SIGINT, then SIGTERM,
then SIGKILL after a grace period) and fails loudly, naming the node, when a required node
dies. Node processes whose graph entry sets ``rt_priority`` (or all, with ``--rt-priority
N``) switch every thread to SCHED_FIFO right before they spin (slip_bringup.core.realtime;
without CAP_SYS_NICE they log a warning and run with normal scheduling; pipeline_full sets
none, its comment says why); every node process runs a 1 ms GIL switch interval. There is
no ``ros2`` CLI or ``launch`` on PyPI: on a full ROS 2 install the launch files in
slip_bringup/launch start the same graph with the same params files.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib
import importlib.metadata
import inspect
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from types import FrameType, ModuleType
from typing import Any

from slip_bringup.core import realtime
from slip_bringup.core.graph import (
    Graph,
    GraphError,
    NodeSpec,
    load_graph,
    process_groups,
    resolve_graph_path,
)

GRACE_S = 5.0


class PipelineError(RuntimeError):
    """The graph could not be started or a required node failed."""


def config_dir() -> Path:
    """The workspace's config/ folder ($SLIPGUARD_ROOT/config, else ./config)."""
    root = os.environ.get("SLIPGUARD_ROOT")
    return Path(root) / "config" if root else Path.cwd() / "config"


def executable_path(package: str, executable: str) -> Path:
    """Resolve an executable through the ament index, as ``ros2 run`` does."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError as err:
        raise PipelineError(
            f"package {package!r} is not in the ament index (AMENT_PREFIX_PATH): build the "
            "workspace (make setup) and source setup.bash"
        ) from err
    path = prefix / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        found = sorted(p.name for p in (prefix / "lib" / package).glob("*")) if (
            prefix / "lib" / package).is_dir() else []
        raise PipelineError(
            f"package {package!r} has no executable {executable!r} "
            f"(it has: {', '.join(found) or 'none'})"
        )
    return path


def write_overrides(graph: Graph, folder: Path) -> dict[str, Path]:
    """Write every node's inline parameters as a node-keyed params file; label -> path."""
    out: dict[str, Path] = {}
    for spec in graph.nodes:
        if spec.parameters:
            path = folder / f"{spec.label}.overrides.yaml"
            path.write_text(spec.overrides_yaml())
            out[spec.label] = path
    return out


def node_command(spec: NodeSpec, overrides: dict[str, Path]) -> list[str]:
    """The command line of a node in multi-process mode."""
    return [str(executable_path(spec.package, spec.executable)), *spec.args,
            *spec.ros_args(overrides.get(spec.label))]


# -- multi-process --------------------------------------------------------------------------
def set_priority(pid: int, nice: int) -> str | None:
    """Give a process (a session leader) the nice value ``nice``; None or what failed.

    The kernel here schedules with sched_autogroup: CPU is shared between sessions first,
    and a task's nice only ranks it inside its session, so the session's autogroup nice is
    set as well (``/proc/PID/autogroup``). Negative values need CAP_SYS_NICE (root).
    """
    try:
        os.setpriority(os.PRIO_PROCESS, pid, nice)
        autogroup = Path(f"/proc/{pid}/autogroup")
        if autogroup.exists():
            autogroup.write_text(str(nice))
    except OSError as err:
        return f"nice {nice}: {err}"
    return None


class _Child:
    """One supervised process: a node, or a process group of several nodes."""

    def __init__(self, label: str, what: str, command: list[str], required: bool,
                 nice: int = 0, env: dict[str, str] | None = None) -> None:
        self.label, self.what, self.required = label, what, required
        self.proc = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True, text=True, bufsize=1, env=env,
        )
        if nice:  # before the node creates its threads: they inherit it
            failed = set_priority(self.proc.pid, nice)
            if failed:
                _log(f"node {label!r}: {failed} (running at the default priority)",
                     error=True)
        self.thread = threading.Thread(target=self._pump, daemon=True)
        self.thread.start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            sys.stderr.write(f"[{self.label}] {line}")
        sys.stderr.flush()

    def signal(self, sig: int) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)


def group_priority(specs: Sequence[NodeSpec], default: int = 0) -> int:
    """The SCHED_FIFO priority of a process.

    Its nodes' highest ``rt_priority``, else ``default`` (0: normal scheduling).
    """
    return max(s.rt_priority for s in specs) or default


def child_env(priority: int) -> dict[str, str]:
    """The environment of a node process: this one's, with the real-time request.

    The priority is the launcher's to give (an inherited one is dropped); a switch interval
    the user set (SLIPGUARD_SWITCH_INTERVAL) wins over the real-time default.
    """
    env = {k: v for k, v in os.environ.items() if k != realtime.PRIORITY_ENV}
    return {**realtime.realtime_env(priority), **env}


def launch_processes(graph: Graph, overrides: dict[str, Path], duration: float | None,
                     nice: int = 0, intra_process: bool = True, rt_default: int = 0,
                     use_realtime: bool = True) -> int:
    """Start every node as its own process and supervise them; returns the exit status.

    A process whose nodes ask for ``rt_priority`` (or ``rt_default`` for the others) makes
    its threads SCHED_FIFO right before it spins (slip_bringup.core.realtime); with
    ``use_realtime`` False none does.
    """
    stop = threading.Event()
    received: list[int] = []

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        received.append(signum)
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    children: list[_Child] = []
    status = 0
    try:
        for name, specs in process_groups(graph):
            priority = group_priority(specs, rt_default) if use_realtime else 0
            env = child_env(priority)
            # a real-time node runs through the process-group path even alone: that path
            # applies the priority for any node class (rokad_driver's own main() does not)
            if len(specs) == 1 and not specs[0].process and not priority:
                spec = specs[0]
                children.append(_Child(spec.label, f"{spec.package}/{spec.executable}",
                                       node_command(spec, overrides), spec.required, nice,
                                       env))
            else:
                command = [sys.executable, "-m", "slip_bringup.slip_pipeline", "launch",
                           str(graph.path), "--single-process", "--process", name,
                           *(["--no-intra-process"] if not intra_process else [])]
                children.append(_Child(name, "process of " + ", ".join(s.label for s in specs),
                                       command, any(s.required for s in specs), nice, env))
        _log(f"graph {graph.name!r}: started {len(children)} processes "
             f"({', '.join(c.label for c in children)})")
        deadline = time.monotonic() + duration if duration else None
        while not stop.is_set():
            for c in children:
                rc = c.proc.poll()
                if rc is not None and c.required:
                    _log(f"node {c.label!r} ({c.what}) died with exit code {rc}: "
                         "stopping the graph", error=True)
                    status = 1
                    stop.set()
            if deadline is not None and time.monotonic() >= deadline:
                stop.set()
            stop.wait(0.05)
    finally:
        _stop_children(children)
        for s, h in old.items():
            signal.signal(s, h)
    if received:
        _log(f"stopped on signal {signal.Signals(received[0]).name}")
    return status


def _stop_children(children: Sequence[_Child]) -> None:
    for sig, wait_s in ((signal.SIGINT, GRACE_S), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        alive = [c for c in children if c.proc.poll() is None]
        if not alive:
            break
        for c in alive:
            c.signal(sig)
        end = time.monotonic() + wait_s
        while time.monotonic() < end and any(c.proc.poll() is None for c in alive):
            time.sleep(0.02)
        if sig != signal.SIGINT:
            for c in alive:
                if c.proc.poll() is None or c.proc.returncode < 0:
                    _log(f"node {c.label!r} did not stop on SIGINT; sent "
                         f"{signal.Signals(sig).name}", error=True)
    for c in children:
        c.thread.join(timeout=1.0)


# -- single process -------------------------------------------------------------------------
def node_class(spec: NodeSpec) -> type[Any]:
    """The Node subclass behind an executable (the one defined in its entry point's module)."""
    from rclpy.node import Node

    eps = [e for e in importlib.metadata.entry_points(group="console_scripts")
           if e.name == spec.executable and e.value.split(".")[0] == spec.package]
    if not eps:
        raise PipelineError(f"node {spec.label!r}: no console script {spec.executable!r} in "
                            f"package {spec.package!r}")
    module: ModuleType = importlib.import_module(eps[0].value.split(":")[0])
    classes = [c for _, c in inspect.getmembers(module, inspect.isclass)
               if issubclass(c, Node) and c.__module__ == module.__name__]
    if len(classes) != 1:
        raise PipelineError(
            f"node {spec.label!r}: {module.__name__} must define exactly one Node subclass to run "
            f"in --single-process mode (found {[c.__name__ for c in classes]})"
        )
    return classes[0]


def create_nodes(graph: Graph, overrides: dict[str, Path]) -> list[Any]:
    """Create every node of the graph in this process (rclpy initialised); in graph order.

    A node that fails to start destroys the ones created before it and raises PipelineError.
    """
    nodes: list[Any] = []
    try:
        for spec in graph.nodes:
            cls = node_class(spec)
            try:
                nodes.append(cls(cli_args=spec.ros_args(overrides.get(spec.label))))
            except TypeError as err:
                raise PipelineError(
                    f"node {spec.label!r}: {cls.__name__}.__init__ must accept **kwargs and pass "
                    "them to Node.__init__ to run in one process"
                ) from err
            except Exception as err:
                raise PipelineError(f"node {spec.label!r} failed to start: {err}") from err
    except PipelineError:
        for n in nodes:
            n.destroy_node()
        raise
    return nodes


def launch_single_process(graph: Graph, overrides: dict[str, Path],
                          duration: float | None, intra_process: bool = True) -> int:
    """Run every node in this process on one executor (``make_executor``: events by default).

    The EventsExecutor runs the callbacks one at a time in C++'s event queue at a fraction of
    the CPU of rclpy's other executors (bench/bench_e2e_callback_cost.py); the nodes that
    need concurrency (rokad_driver, rokad_sim) run their loops in their own threads.
    ``SLIPGUARD_EXECUTOR=multi`` selects a MultiThreadedExecutor.

    With ``intra_process`` (the default, not with the MultiThreadedExecutor, whose callbacks
    run in its worker threads) the nodes exchange their messages through
    slip_bringup.intra_process instead of DDS (the control process's 2 kHz SlipState, say);
    other processes still get every topic over DDS.
    """
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

    from slip_bringup.intra_process import IntraProcessBus
    from slip_bringup.node_utils import EXECUTOR_ENV, apply_realtime, make_executor, profiled

    rclpy.init(args=["--ros-args"])
    if os.environ.get(EXECUTOR_ENV) == "multi":
        # enough threads that a busy node (a 1 kHz device simulation) cannot starve the
        # others; the default is the number of CPUs (2 here)
        executor: Any = MultiThreadedExecutor(num_threads=max(4, len(graph.nodes) + 2))
        intra_process = False
    else:
        executor = make_executor()
    nodes: list[Any] = []
    try:
        realtime.collect_before_threads()  # the one full GC pass, before the nodes' threads
        nodes.extend(create_nodes(graph, overrides))
        composed = ""
        if intra_process and len(nodes) > 1:
            bus = IntraProcessBus()
            bus.compose(nodes)
            if bus.topics():
                # what other threads (CAN notifiers, device loops) publish, every 10 ms (an
                # event every 2 ms cost the control process ~2 % of a core for nothing:
                # its nodes publish from the executor thread, which drains at once)
                nodes[0].create_timer(1e-2, bus.drain,
                                      clock=Clock(clock_type=ClockType.STEADY_TIME))
                composed = f", intra-process: {', '.join(sorted(bus.topics()))}"
        for node in nodes:
            executor.add_node(node)
        _log(f"graph {graph.name!r}: {len(nodes)} nodes in one process{composed}")
        if duration:  # wall time (a node on /clock would never see it without a player)
            nodes[0].create_timer(duration, lambda: rclpy.try_shutdown(),
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        if nodes:
            apply_realtime(nodes[0].get_logger())
        with profiled(graph.nodes[0].process or graph.name if graph.nodes else graph.name):
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:  # a node's destroy_node does its own clean-up (the driver: safe state)
            n.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0


def select_nodes(graph: Graph, only: str = "", exclude: str = "") -> Graph:
    """The graph with only the labelled nodes, or without them (comma-separated labels)."""
    labels = {s.label for s in graph.nodes}
    for text in (only, exclude):
        unknown = sorted({x.strip() for x in text.split(",") if x.strip()} - labels)
        if unknown:
            raise PipelineError(f"no node labelled {', '.join(unknown)} in graph {graph.name!r} "
                                f"(labels: {', '.join(sorted(labels))})")
    keep = {x.strip() for x in only.split(",") if x.strip()} or labels
    drop = {x.strip() for x in exclude.split(",") if x.strip()}
    nodes = tuple(s for s in graph.nodes if s.label in keep and s.label not in drop)
    if not nodes:
        raise PipelineError(f"no node of graph {graph.name!r} left to start")
    return dataclasses.replace(graph, nodes=nodes)


def cmd_replay(graph: Graph, overrides: dict[str, Path], ns: argparse.Namespace) -> int:
    """``slip_pipeline replay``: run the replay and print what came in and out."""
    from slip_bringup.core.playback import parse_wait_for
    from slip_bringup.replay import ReplayError, replay

    if ns.only:
        graph = select_nodes(graph, only=ns.only)
    try:
        wait_for = parse_wait_for(ns.wait_for) if ns.wait_for else None
        result = replay(graph, overrides, ns.bag, ns.out, rate=ns.rate, loop=ns.loop,
                        duration=ns.duration, clock_period=ns.clock_period,
                        wait_for=wait_for, arm=ns.arm, linger=ns.linger,
                        clock_out=not ns.no_clock_out, start_at=ns.start_at,
                        rt_priority=ns.rt_priority, log=_log)
    except (ReplayError, ValueError) as err:
        raise PipelineError(str(err)) from err
    _log(f"replayed {result.bag_duration_s:.2f} s of bag"
         + (f" ({result.passes} passes)" if ns.loop else "")
         + f" in {result.wall_s:.2f} s ({result.speed:.2f}x real time), "
         f"{result.cpu_s:.2f} s CPU ({result.cpu_per_bag_s:.3f} per bag second)"
         + ("; interrupted" if result.interrupted else ""))
    for topic in sorted(set(result.played) | set(result.published)):
        played = result.played.get(topic)
        rec = result.recorded.get(topic)
        print(f"  {topic}  " + (f"played {played}" if played is not None else
                                f"published {result.published.get(topic, 0)}")
              + (f", recorded {rec}" if rec is not None else ""))
    if result.damage:
        _log(f"the bag is damaged: {result.damage}; replayed everything readable", error=True)
    if ns.out is not None:
        _log(f"recorded {sum(result.recorded.values())} messages to {ns.out}")
    return 130 if result.interrupted else 0


def _priority(text: str) -> int:
    """Parse --rt-priority (argparse type)."""
    try:
        return realtime.check_priority(int(text))
    except (ValueError, realtime.RealtimeError) as err:
        raise argparse.ArgumentTypeError(str(err)) from err


def _log(msg: str, error: bool = False) -> None:
    prefix = "[slip_pipeline] error: " if error else "[slip_pipeline] "
    print(f"{prefix}{msg}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["run"]:
        if len(args) < 3:
            sys.exit("usage: slip_pipeline run <package> <executable> [args...]")
        try:
            exe = executable_path(args[1], args[2])
        except PipelineError as err:
            sys.exit(f"slip_pipeline run: {err}")
        os.execv(str(exe), [str(exe), *args[3:]])

    parser = argparse.ArgumentParser(prog="slip_pipeline", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    p_launch = sub.add_parser("launch", help="bring up a graph")
    p_launch.add_argument("graph", help="graph name (config/pipeline_<name>.yaml) or file")
    p_launch.add_argument("--single-process", action="store_true",
                          help="all nodes in one process on one executor")
    p_launch.add_argument("--duration", type=float, default=None,
                          help="stop after this many seconds")
    p_launch.add_argument("--nice", type=int, default=0,
                          help="nice value of every node process (and of its session's "
                          "autogroup), e.g. -10 on a shared non-real-time host; needs "
                          "CAP_SYS_NICE for negative values (default 0: unchanged)")
    p_launch.add_argument("--rt-priority", type=_priority, default=0, metavar="N",
                          help="SCHED_FIFO priority (1..99) of every node process whose graph "
                          "entry sets no rt_priority (default 0: normal scheduling)")
    p_launch.add_argument("--no-realtime", action="store_true",
                          help="ignore the graph's rt_priority: normal scheduling everywhere")
    p_launch.add_argument("--process", default=None, help=argparse.SUPPRESS)  # one group only
    p_launch.add_argument("--no-intra-process", action="store_true",
                          help="nodes sharing a process talk over DDS (default: directly, "
                          "through slip_bringup.intra_process)")
    p_launch.add_argument("--exclude", default="", metavar="LABELS",
                          help="comma-separated labels of nodes not to start (e.g. the ones "
                          "a composed `replay --only` runs)")
    p_replay = sub.add_parser("replay", help="replay a bag through the graph composed in "
                              "this process (intra-process transport, in-process recorder)")
    p_replay.add_argument("graph", help="graph name (config/pipeline_<name>.yaml) or file")
    p_replay.add_argument("bag", type=Path, help="the MCAP to play")
    p_replay.add_argument("-o", "--out", type=Path, default=None,
                          help="record every message the nodes publish to this MCAP")
    p_replay.add_argument("--rate", type=float, default=None,
                          help="bag seconds per wall second (default: as fast as possible)")
    p_replay.add_argument("--loop", action="store_true",
                          help="play the bag again and again (each pass shifted in time)")
    p_replay.add_argument("--duration", type=float, default=None,
                          help="stop after this much bag time [s]")
    p_replay.add_argument("--only", default="", metavar="LABELS",
                          help="compose only these nodes (comma-separated labels)")
    p_replay.add_argument("--wait-for", action="append", default=[], metavar="TOPIC=N",
                          help="wait for N DDS subscribers of TOPIC in other "
                          "processes before playing")
    p_replay.add_argument("--arm", action="store_true",
                          help="arm the ROKAD (/rokad/arm) before playing, as make demo does")
    p_replay.add_argument("--linger", type=float, default=0.0,
                          help="keep the nodes up this many wall seconds after the end, so "
                          "that their 1 Hz diagnostics report the final counters")
    p_replay.add_argument("--no-clock-out", action="store_true",
                          help="/clock for this process's nodes only, not over DDS (another "
                          "replay of the same bag drives the graph's clock)")
    p_replay.add_argument("--start-at", type=float, default=None, metavar="UNIX_S",
                          help="start playing at this UNIX time (players of one bag in several "
                          "processes start together)")
    p_replay.add_argument("--rt-priority", type=_priority, default=0, metavar="N",
                          help="SCHED_FIFO priority of this process once playing (a paced "
                          "replay standing in for a live real-time process; default 0: none)")
    p_replay.add_argument("--clock-period", type=float, default=1e-2,
                          help="/clock granularity [s of bag time] (default 0.01)")
    p_show = sub.add_parser("show", help="print the command line of every node")
    p_show.add_argument("graph")
    sub.add_parser("run", help="run <package> <executable> [args...] (as ros2 run)")
    ns = parser.parse_args(args)
    try:
        graph = load_graph(resolve_graph_path(ns.graph, config_dir()))
        with tempfile.TemporaryDirectory(prefix=f"slip_pipeline_{graph.name}_") as tmp:
            overrides = write_overrides(graph, Path(tmp))
            if ns.cmd == "show":
                for spec in graph.nodes:
                    print(f"{spec.label}: {' '.join(node_command(spec, overrides))}")
                    if spec.label in overrides:
                        print(f"  {overrides[spec.label].name}: {spec.overrides_yaml()!r}")
                return
            if ns.cmd == "replay":
                sys.exit(cmd_replay(graph, overrides, ns))
            if ns.exclude:
                graph = select_nodes(graph, exclude=ns.exclude)
            if ns.process is not None:
                graph = dataclasses.replace(graph, nodes=tuple(
                    s for s in graph.nodes if (s.process or s.label) == ns.process))
                if not graph.nodes:
                    raise PipelineError(f"no process {ns.process!r} in the graph")
            if ns.single_process:
                if ns.process is None:  # the whole graph (not a group a launch started)
                    if ns.nice:  # this process only (not the caller's session autogroup)
                        os.setpriority(os.PRIO_PROCESS, 0, ns.nice)
                    env = child_env(group_priority(graph.nodes, ns.rt_priority)
                                    if not ns.no_realtime else 0)
                    os.environ.pop(realtime.PRIORITY_ENV, None)  # this process is the child:
                    os.environ.update(env)  # launch_single_process applies it
                sys.exit(launch_single_process(graph, overrides, ns.duration,
                                               not ns.no_intra_process))
            sys.exit(launch_processes(graph, overrides, ns.duration, ns.nice,
                                      not ns.no_intra_process, ns.rt_priority,
                                      not ns.no_realtime))
    except (GraphError, PipelineError) as err:
        sys.exit(f"slip_pipeline: {err}")
    except BrokenPipeError:  # `slip_pipeline show ... | head`
        sys.stderr.close()


if __name__ == "__main__":
    main()
