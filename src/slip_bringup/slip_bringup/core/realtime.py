"""Real-time scheduling of a node process: SCHED_FIFO for every thread, a short GIL interval.

On a shared or loaded host the 1 kHz chain's tail latency is set by the scheduler, not by
the nodes' own cost: a CPU-bound process of the same priority delays a callback by a time
slice (several ms), and a Python thread that wants the GIL waits up to the interpreter's
switch interval (5 ms by default) for a busy thread to let it go. Every SlipGuard node
process therefore runs a 1 ms switch interval, and ``slip_pipeline launch`` gives the
processes a graph marks ``rt_priority`` (meant for the control chain and the ROKAD driver)
the SCHED_FIFO policy, as real-time robot stacks do for their control loops (ros2_control's
update thread, for one). It costs these multi-threaded Python processes ~30 % more CPU
(docs/architecture.md), so config/pipeline_full.yaml leaves it off on a 2-core host.

The priority is applied by the node process itself, right before it spins, to every thread
it has then (the DDS, CAN notifier and device threads included); threads made later inherit
it. The start-up (imports, node construction: seconds of CPU) thus runs at normal priority
and cannot freeze the other processes of a small machine. slip_pipeline passes the request
down in the environment (:data:`PRIORITY_ENV`, :data:`SWITCH_INTERVAL_ENV`).

The heap a node process builds at start-up (rclpy, numpy, scipy, numba and its LLVM
objects, the nodes: ~100 000 container objects) is moved out of the cyclic garbage
collector's reach right before the process spins (:func:`freeze_startup_heap`): otherwise
each full (generation 2) collection walks all of it, a 50-110 ms stop of every thread of
the process, several times a minute at 1 kHz (measured in ``slip_pipeline replay``: a full
pass of 100-138 ms every ~11 s). Objects made later are collected as usual. The one full
pass that precedes the freeze runs before the nodes start their threads
(:func:`collect_before_threads`).

No rclpy here: Linux system calls and the interpreter's own controls only.
"""

from __future__ import annotations

import gc
import os
import sys
from collections.abc import Mapping
from pathlib import Path

#: SCHED_FIFO priority (1-99) the node process applies before it spins; unset or 0: none
PRIORITY_ENV = "SLIPGUARD_RT_PRIORITY"
#: the interpreter's switch interval [s] in the node process (sys.setswitchinterval)
SWITCH_INTERVAL_ENV = "SLIPGUARD_SWITCH_INTERVAL"
#: "0" turns the start-up heap freeze off (freeze_startup_heap)
GC_FREEZE_ENV = "SLIPGUARD_GC_FREEZE"
#: switch interval of a real-time process [s]: the default 5 ms is a whole LegImu budget
RT_SWITCH_INTERVAL_S = 1e-3
MAX_PRIORITY = 99


class RealtimeError(ValueError):
    """An invalid real-time request (the message says which value is wrong)."""


def check_priority(priority: object) -> int:
    """A SCHED_FIFO priority: an int in 0..99 (0: normal scheduling); else RealtimeError."""
    if isinstance(priority, bool) or not isinstance(priority, int) or not (
            0 <= priority <= MAX_PRIORITY):
        raise RealtimeError(f"rt_priority must be an integer 0..{MAX_PRIORITY} (0: normal "
                            f"scheduling), got {priority!r}")
    return priority


def realtime_env(priority: int, switch_interval: float = RT_SWITCH_INTERVAL_S) -> dict[str, str]:
    """The environment entries that ask a node process for real-time scheduling."""
    if check_priority(priority) == 0:
        return {}
    return {PRIORITY_ENV: str(priority), SWITCH_INTERVAL_ENV: repr(switch_interval)}


def set_fifo(priority: int, pid: int = 0) -> str | None:
    """SCHED_FIFO at ``priority`` for every thread of process ``pid`` (0: this one).

    Returns None, or what failed and how to allow it (the process then keeps its policy).
    """
    check_priority(priority)
    task_dir = Path(f"/proc/{pid or os.getpid()}/task")
    try:
        tids = [int(t.name) for t in task_dir.iterdir()]
    except OSError:
        tids = [pid]
    policy, param = (os.SCHED_FIFO, os.sched_param(priority)) if priority else (
        os.SCHED_OTHER, os.sched_param(0))
    done = 0
    for tid in tids:
        try:
            os.sched_setscheduler(tid, policy, param)
            done += 1
        except ProcessLookupError:  # a thread that ended meanwhile
            continue
        except PermissionError as err:
            return (f"SCHED_FIFO priority {priority} refused ({err.strerror}): it needs "
                    "CAP_SYS_NICE or an rtprio limit for this user (e.g. '@realtime - rtprio "
                    "90' in /etc/security/limits.conf, or `ulimit -r 90`); running with "
                    "normal scheduling")
        except OSError as err:
            return f"SCHED_FIFO priority {priority}: {err}; running with normal scheduling"
    return None if done else f"SCHED_FIFO priority {priority}: no thread of process {pid} found"


def apply_from_env(environ: Mapping[str, str] | None = None,
                   default_interval: float | None = None) -> str | None:
    """Apply what :func:`realtime_env` asked for to this process; None or the failure.

    Called by a node process right before it spins (slip_bringup.node_utils), with
    ``default_interval`` = :data:`RT_SWITCH_INTERVAL_S`: every SlipGuard node process runs a
    1 ms switch interval unless :data:`SWITCH_INTERVAL_ENV` says otherwise, real-time or not.
    A process with threads (the ROKAD driver's command loop and CAN notifier, a process
    group's device simulation) otherwise lets a busy thread keep the GIL for up to 5 ms;
    measured (bench_e2e_latency --mode single, load ~1): LegImu -> CAN frame p99 5.7-49 ms
    with 5 ms, 2.0-2.4 ms with 1 ms, and 10 % less CPU.
    """
    env = os.environ if environ is None else environ
    problems: list[str] = []
    interval = env.get(SWITCH_INTERVAL_ENV, "")
    if not interval and default_interval is not None:
        sys.setswitchinterval(default_interval)
    if interval:
        try:
            value = float(interval)
            if not 1e-5 <= value <= 0.1:
                raise ValueError("outside 1e-5..0.1 s")
            sys.setswitchinterval(value)
        except ValueError as err:
            problems.append(f"{SWITCH_INTERVAL_ENV}={interval!r} ignored: {err}")
    raw = env.get(PRIORITY_ENV, "")
    if raw:
        try:
            priority = check_priority(int(raw))
        except (ValueError, RealtimeError) as err:
            problems.append(f"{PRIORITY_ENV}={raw!r} ignored: {err}")
        else:
            if priority:
                failed = set_fifo(priority)
                if failed:
                    problems.append(failed)
    return "; ".join(problems) or None


def collect_before_threads() -> None:
    """A full GC pass now, while the process has no Python threads yet (start of a main()).

    It walks the whole start-up heap (50-110 ms with the imports done) and holds the GIL
    meanwhile, so it must come before the nodes start their threads (a device simulation's
    firmware loop, the driver's command loop, CAN notifiers): run later it starves them and
    a ROKAD process faults on a stale status. What it frees is not frozen by
    :func:`freeze_startup_heap` later.
    """
    if os.environ.get(GC_FREEZE_ENV, "1") != "0":
        gc.collect()


def freeze_startup_heap() -> int:
    """Exempt every object alive now from later GC passes (gc.freeze), without a pass.

    Called right before a process spins, after its nodes exist. What the start-up built
    stays alive for the whole run anyway, so scanning it is pure cost: a full pass over it
    stops the process for 50-110 ms (module docstring). No collection here: the nodes'
    threads already run (:func:`collect_before_threads` comes first); the little garbage
    made since stays frozen. Returns the number of objects frozen (0 when
    :data:`GC_FREEZE_ENV` is ``0``: for A/B measurements). A second call freezes what was
    made in between.
    """
    if os.environ.get(GC_FREEZE_ENV, "1") == "0":
        return 0
    gc.freeze()
    return gc.get_freeze_count()


def fifo_priority(pid: int = 0) -> int:
    """The SCHED_FIFO priority of a process's main thread (0 if it is not SCHED_FIFO)."""
    if os.sched_getscheduler(pid) != os.SCHED_FIFO:
        return 0
    return int(os.sched_getparam(pid).sched_priority)
