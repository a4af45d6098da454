"""Workspace-wide pytest fixtures: ROS isolation for integration tests.

Every process that starts rclpy keeps DDS discovery on loopback, and every test module that
starts ROS gets its own ``ROS_DOMAIN_ID`` so that parallel test groups never see each other.
Set ``SLIPGUARD_DOMAIN_BASE`` / ``SLIPGUARD_DOMAIN_SPAN`` to run several test sessions side by
side (each session then draws domain ids from its own range).
"""

from __future__ import annotations

import contextlib
import itertools
import os
from collections.abc import Iterator
from typing import Any

import pytest

# Never let a test multicast discovery off loopback, whatever the calling shell set.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)

_DOMAIN_BASE = int(os.environ.get("SLIPGUARD_DOMAIN_BASE", "1"))
_DOMAIN_SPAN = int(os.environ.get("SLIPGUARD_DOMAIN_SPAN", "100"))
_domain_counter = itertools.count()


def next_domain_id() -> int:
    """Return a fresh ROS domain id from this session's range (valid ids are 0..101)."""
    domain = _DOMAIN_BASE + next(_domain_counter) % _DOMAIN_SPAN
    if not 0 <= domain <= 101:
        raise RuntimeError(
            f"ROS domain id {domain} out of 0..101: fix SLIPGUARD_DOMAIN_BASE/SPAN"
        )
    return domain


@pytest.fixture(scope="module")
def ros_domain_id() -> int:
    """A ROS domain id owned by the requesting test module."""
    return next_domain_id()


@pytest.fixture(scope="module")
def ros_env(ros_domain_id: int) -> dict[str, str]:
    """Environment for subprocesses that start rclpy (loopback only, own domain id)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(ros_domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture
def ros_context(ros_domain_id: int) -> Iterator[Any]:
    """An initialised rclpy Context of its own on the module's domain id."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def spin_in_thread() -> Iterator[Any]:
    """``spin_in_thread(executor)`` spins it in a daemon thread until the test ends.

    The executor is shut down and the thread joined at teardown; a context shutdown ends
    the spin quietly.
    """
    import threading

    from rclpy.executors import ExternalShutdownException

    started: list[tuple[Any, threading.Thread]] = []

    def start(executor: Any) -> threading.Thread:
        def spin() -> None:
            with contextlib.suppress(ExternalShutdownException):
                executor.spin()

        thread = threading.Thread(target=spin, daemon=True)
        thread.start()
        started.append((executor, thread))
        return thread

    yield start
    for executor, thread in started:
        executor.shutdown()
        thread.join(timeout=5.0)


@pytest.fixture(scope="session")
def sched_fifo_allowed() -> bool:
    """Whether this host lets a process take SCHED_FIFO (CAP_SYS_NICE or an rtprio limit).

    Real-time tests check the applied policy where it is allowed and the refusal message
    where it is not; a child process probes it, so the test process keeps its own policy.
    """
    import subprocess
    import sys

    probe = subprocess.run([sys.executable, "-c", "import os; os.sched_setscheduler(0, "
                            "os.SCHED_FIFO, os.sched_param(1))"], capture_output=True)
    return probe.returncode == 0
