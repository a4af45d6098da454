"""Real-time scheduling requests: validation, the environment hand-over, SCHED_FIFO applied
to every thread of a process (a child process here: the test process keeps its policy)."""

import os
import subprocess
import sys
import textwrap

import pytest
from slip_bringup.core import realtime
from slip_bringup.core.graph import NodeSpec
from slip_bringup.slip_pipeline import child_env, group_priority


@pytest.mark.parametrize("bad", [-1, 100, 1.5, "40", True, None])
def test_priority_out_of_range_or_not_an_int_is_refused(bad):
    with pytest.raises(realtime.RealtimeError, match=r"0\.\.99"):
        realtime.check_priority(bad)


def test_environment_hand_over():
    assert realtime.realtime_env(0) == {}
    env = realtime.realtime_env(40)
    assert env == {realtime.PRIORITY_ENV: "40", realtime.SWITCH_INTERVAL_ENV: "0.001"}
    specs = [NodeSpec("a", "p", "e", rt_priority=40), NodeSpec("b", "p", "e")]
    assert group_priority(specs) == 40  # a group takes its nodes' highest
    assert group_priority(specs[1:], default=7) == 7
    assert group_priority(specs[1:]) == 0
    os.environ[realtime.PRIORITY_ENV] = "12"  # inherited from the caller's shell
    try:
        assert realtime.PRIORITY_ENV not in child_env(0)  # a normal process gets none
        assert child_env(45)[realtime.PRIORITY_ENV] == "45"
        os.environ[realtime.SWITCH_INTERVAL_ENV] = "0.004"  # the user's choice is kept
        assert child_env(45)[realtime.SWITCH_INTERVAL_ENV] == "0.004"
        assert child_env(0)[realtime.SWITCH_INTERVAL_ENV] == "0.004"
    finally:
        del os.environ[realtime.PRIORITY_ENV]
        os.environ.pop(realtime.SWITCH_INTERVAL_ENV, None)


def test_bad_environment_values_are_reported_not_applied():
    before = sys.getswitchinterval()
    failed = realtime.apply_from_env({realtime.SWITCH_INTERVAL_ENV: "5",
                                      realtime.PRIORITY_ENV: "fast"})
    assert failed is not None
    assert "SLIPGUARD_SWITCH_INTERVAL='5' ignored" in failed
    assert "SLIPGUARD_RT_PRIORITY='fast' ignored" in failed
    assert sys.getswitchinterval() == before


CHILD = textwrap.dedent("""
    import os, sys, threading
    from slip_bringup.core import realtime
    started = threading.Event()
    stop = threading.Event()
    def worker():
        started.set()
        stop.wait()
    threading.Thread(target=worker).start()  # a thread that exists before: it is switched too
    started.wait()
    print(realtime.apply_from_env())
    late = threading.Thread(target=stop.wait)  # made after: it inherits the policy
    late.start()
    policies = [os.sched_getscheduler(int(t)) for t in os.listdir(f"/proc/{os.getpid()}/task")]
    prios = [os.sched_getparam(int(t)).sched_priority
             for t in os.listdir(f"/proc/{os.getpid()}/task")]
    print(len(policies), all(p == os.SCHED_FIFO for p in policies), set(prios))
    print(sys.getswitchinterval())
    stop.set()
""")


def test_fifo_reaches_every_thread_of_the_process(sched_fifo_allowed):
    env = {**os.environ, **realtime.realtime_env(7)}
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    if sched_fifo_allowed:
        assert lines[0] == "None"
        count, all_fifo, prios = lines[1].split(" ", 2)
        assert int(count) >= 3 and all_fifo == "True" and prios == "{7}"
    else:  # no CAP_SYS_NICE: a message that says how to allow it, normal scheduling
        assert "CAP_SYS_NICE" in lines[0] and "running with normal scheduling" in lines[0]
        assert lines[1].split(" ", 2)[1] == "False"
    assert float(lines[2]) == pytest.approx(0.001)  # the switch interval needs no privilege


def test_every_node_process_gets_the_short_switch_interval_unless_told_otherwise():
    before = sys.getswitchinterval()
    try:
        assert realtime.apply_from_env({}, default_interval=0.002) is None
        assert sys.getswitchinterval() == pytest.approx(0.002)
        assert realtime.apply_from_env({realtime.SWITCH_INTERVAL_ENV: "0.003"},
                                       default_interval=0.002) is None
        assert sys.getswitchinterval() == pytest.approx(0.003)  # the environment wins
    finally:
        sys.setswitchinterval(before)


HEAP_CHILD = textwrap.dedent("""
    import gc, logging
    from slip_bringup.node_utils import apply_realtime
    startup = [[i] for i in range(50000)]  # the start-up heap: lives for the whole run
    tracked_before = len(gc.get_objects())
    apply_realtime(logging.getLogger("t"))  # what every node process calls before it spins
    tracked_after = len(gc.get_objects())
    a, b = [], []
    a.append(b); b.append(a)  # a reference cycle made while running
    del a, b
    print(gc.get_freeze_count(), tracked_before, tracked_after, gc.collect())
""")


def test_node_processes_freeze_their_startup_heap_out_of_the_gc():
    """A full GC pass must not walk the start-up heap (50-110 ms per pass in a node process);
    what becomes garbage later is still collected."""
    out = subprocess.run([sys.executable, "-c", HEAP_CHILD], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    frozen, before, after, collected = (int(v) for v in out.stdout.split())
    assert frozen >= 50000 and before >= 50000
    assert after < 1000  # only what was made after the freeze is scanned
    assert collected >= 2  # the cycle made after the freeze was found and freed


def test_the_gc_freeze_can_be_turned_off_for_measurements(monkeypatch):
    import gc
    monkeypatch.setenv(realtime.GC_FREEZE_ENV, "0")
    before = gc.get_freeze_count()
    assert realtime.freeze_startup_heap() == 0
    assert gc.get_freeze_count() == before
