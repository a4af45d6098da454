"""ROKAD fault-injection table: fault, time to the safe state on each side, torque peak.

Two runs of the same scenarios:
  * nodes: real rokad_driver + rokad_sim in one process on a python-can virtual bus, wall
    clock (includes this machine's scheduling), watchdogs ``--watchdog`` (config default 50 ms);
  * cores: host core + simulated device in simulated time (deterministic, 2 ms host period).
Each scenario: arm, assist 20 N m (wearer holding the knee), inject, then record when the host
stops assisting, when the device is safe (motor current 0, clutch release commanded), the
largest |spring torque| at the knee from the injection on, and the device's limit-violation
counter (Table 6.1 limits, see RokadDevice._violates). Usage:
python bench/bench_rokad_driver_faults.py [--watchdog 0.05]
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Callable

import rclpy
from rclpy.context import Context
from rokad_driver.core.device import DeviceParams
from rokad_driver.core.host import HostConfig
from rokad_driver.core.link import SimulatedLink
from rokad_driver.core.safety import SafetyConfig
from rokad_driver.harness import MockBench

TORQUE = 20.0

NODE_FAULTS: list[tuple[str, Callable[[MockBench], object]]] = [
    ("stale AssistCommand", lambda b: b.stop_assist()),
    ("status CRC corrupted", lambda b: b.inject("corrupt_crc")),
    ("status counter frozen", lambda b: b.inject("freeze_counter")),
    ("status frames dropped", lambda b: b.inject("drop_status")),
    ("host commands lost (device watchdog)", lambda b: b.inject("drop_commands")),
    ("CAN error frame", lambda b: b.inject("error_frame")),
    ("bus-off", lambda b: b.inject("bus_off")),
    ("motor driver fault", lambda b: b.inject("motor_fault")),
    ("device e-stop button", lambda b: b.inject("estop_button")),
    ("host e-stop service", lambda b: b.call("estop")),
    ("disarm service", lambda b: b.call("disarm")),
    ("lifecycle deactivate", lambda b: b.driver.trigger_deactivate()),
]

LINK_FAULTS: dict[str, Callable[[SimulatedLink], object]] = {
    "stale AssistCommand": lambda lk: setattr(lk, "target", None),
    "status CRC corrupted": lambda lk: setattr(lk.device.inject, "corrupt_crc", True),
    "status counter frozen": lambda lk: setattr(lk.device.inject, "freeze_counter", True),
    "status frames dropped": lambda lk: setattr(lk.device.inject, "drop_status", True),
    "host commands lost (device watchdog)":
        lambda lk: setattr(lk.device.inject, "drop_commands", True),
    "CAN error frame": lambda lk: setattr(lk.device.inject, "error_frame", True),
    "bus-off": lambda lk: setattr(lk.device.inject, "bus_off", True),
    "motor driver fault": lambda lk: setattr(lk.device.inject, "motor_fault", True),
    "device e-stop button": lambda lk: setattr(lk.device.inject, "estop_button", True),
    "host e-stop service": lambda lk: lk.host.estop(lk.t, "bench"),
    "disarm service": lambda lk: lk.host.disarm(lk.t, "bench"),
    "lifecycle deactivate": lambda lk: lk.host.deactivate(lk.t, "bench"),
}


def ms(value: float | None) -> str:
    return "never" if value is None else f"{1e3 * value:.1f}"


def run_nodes(watchdog: float) -> tuple[dict[str, tuple[str, str, str, int, str]], list[str]]:
    """Each scenario on fresh nodes; retried (up to 3 x) if the link tripped before injection."""
    domain = int(os.environ.get("ROS_DOMAIN_ID", "90"))
    out: dict[str, tuple[str, str, str, int, str]] = {}
    false_trips: list[str] = []
    for name, action in NODE_FAULTS:
        for _attempt in range(3):
            ctx = Context()
            rclpy.init(context=ctx, domain_id=domain)
            bench = MockBench(ctx, watchdog=watchdog)
            try:
                bench.arm_and_assist(TORQUE)
                time.sleep(0.2)
                host = bench.driver.host
                if host is None or not host.safety.assisting:
                    why = host.safety.last_event if host else "no host"
                    false_trips.append(f"{name}: before injection: {why}")
                    continue
                t0 = time.monotonic()
                action(bench)
                res = bench.wait_safe(horizon=1.5, since=t0)
                time.sleep(0.1)
                violations = bench.sim.device.telemetry.limit_violations
                out[name] = (ms(res.host), ms(res.device), f"{res.torque_peak:.1f}", violations,
                             host.safety.last_event)
                break
            except (TimeoutError, RuntimeError) as err:
                false_trips.append(f"{name}: {str(err)[:80]}")
            finally:
                bench.close()
                rclpy.try_shutdown(context=ctx)
        out.setdefault(name, ("error", "error", "-", -1, "no valid attempt"))
    return out, false_trips


def run_cores(watchdog: float) -> dict[str, tuple[str, str, str, int]]:
    out: dict[str, tuple[str, str, str, int]] = {}
    start = math.radians(30.0)
    for name, action in LINK_FAULTS.items():
        lk = SimulatedLink(
            host=HostConfig(command_timeout=watchdog,
                            safety=SafetyConfig(status_timeout=watchdog)),
            device=DeviceParams(command_timeout=watchdog, human_stiffness=200.0,
                                human_rest_angle=start, initial_knee_angle=start))
        lk.arm_and_assist(TORQUE, settle=0.4)
        t0 = lk.t
        action(lk)
        res = lk.run_until_safe(t0, horizon=1.0)
        out[name] = (ms(res.host), ms(res.device), f"{res.torque_peak:.1f}",
                     lk.device.telemetry.limit_violations)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--watchdog", type=float, default=0.05,
                        help="status and command watchdogs of both sides [s]")
    args = parser.parse_args()
    nodes, false_trips = run_nodes(args.watchdog)
    cores = run_cores(args.watchdog)
    w = 1e3 * args.watchdog
    print(f"rokad_driver fault injection (assist {TORQUE:.0f} N m; watchdogs {w:.0f} ms both "
          f"sides, 2 x watchdog = {2 * w:.0f} ms; an AssistCommand is stale {w:.0f} ms after "
          f"its arrival; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)")
    print("| fault | host safe [ms] nodes / cores | device safe [ms] nodes / cores "
          "| torque peak [N m] nodes / cores | limit violations | host's last event (nodes) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, _ in NODE_FAULTS:
        n, c = nodes[name], cores[name]
        print(f"| {name} | {n[0]} / {c[0]} | {n[1]} / {c[1]} | {n[2]} / {c[2]} "
              f"| {n[3]} / {c[3]} | {n[4]} |")
    print(f"false trips before injection (scheduling on this machine, retried): "
          f"{len(false_trips)}")
    for line in false_trips:
        print(f"  - {line}")


if __name__ == "__main__":
    main()
