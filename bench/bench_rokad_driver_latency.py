"""ROKAD: AssistCommand -> torque at the simulated knee latency, and command-loop jitter.

Real rokad_driver + rokad_sim nodes in one process on a python-can virtual bus (see
rokad_driver/mock_pair.py). For N torque steps (0 -> 20 N m feed-forward, wearer holding the
knee) it measures from the publication of the first step AssistCommand to
  * setpoint: the device firmware applying a non-zero torque setpoint (ROS + host loop + CAN),
  * torque:   the spring torque at the simulated knee reaching 90 % of the step,
and the command loop's period statistics over the run. A simulated-time run of the same
cores (no ROS, no scheduling) gives the mechanical part of the torque latency.
Usage: python bench/bench_rokad_driver_latency.py [--steps 30] [--rate 500]
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import time
from collections.abc import Callable

import rclpy
from rclpy.context import Context
from rokad_driver.core.device import DeviceParams
from rokad_driver.core.link import SimulatedLink, feedforward_target
from rokad_driver.harness import MockBench, percentile

STEP = 20.0


def simulated_time_latency() -> tuple[float, float]:
    """Setpoint and 90 % torque latency of the cores alone (2 ms host period)."""
    # same load as the node run (MockBench: wearer 200 N m/rad holding 30 deg)
    start = math.radians(30.0)
    lk = SimulatedLink(device=DeviceParams(human_stiffness=200.0, human_rest_angle=start,
                                           initial_knee_angle=start))
    lk.arm_and_assist(0.0, settle=0.2)
    t0 = lk.t
    lk.target = lambda t: feedforward_target(t, STEP)
    t_set = t_tq = None
    while t_tq is None and lk.t < t0 + 1.0:
        lk.cycle()
        if t_set is None and lk.device.applied_torque > 0.05:
            t_set = lk.t - t0
        if lk.device.spring_torque >= 0.9 * STEP:
            t_tq = lk.t - t0
    return float(t_set or "nan"), float(t_tq or "nan")


def until(bench: MockBench, predicate: Callable[[], bool], timeout: float = 1.0) -> float | None:
    """Poll at 0.5 ms; return the monotonic time at which ``predicate`` became true."""
    start = time.monotonic()
    elapsed = bench.wait_for(predicate, timeout, poll=0.0005)
    return None if elapsed is None else start + elapsed


def device_rise_time(bench: MockBench) -> float:
    """Setpoint -> 90 % spring torque of the last step on the device's own (simulated) clock."""
    with bench.sim.lock:
        hist = list(bench.sim.device.telemetry.history)
    t_on = next((t for t, a, _, _ in reversed(hist) if a <= 0.05), None)
    if t_on is None:
        return float("nan")
    t90 = next((t for t, _, s, _ in hist if t > t_on and s >= 0.9 * STEP), None)
    return float("nan") if t90 is None else t90 - t_on


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--rate", type=float, default=500.0, help="driver command_rate [Hz]")
    args = parser.parse_args()
    domain = int(os.environ.get("ROS_DOMAIN_ID", "90"))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    bench = MockBench(ctx, watchdog=0.1, driver_params={"command_rate": args.rate})
    setpoint: list[float] = []
    torque: list[float] = []
    rise: list[float] = []
    try:
        bench.wait_link()
        bench.call("arm")
        bench.start_assist(0.0)
        time.sleep(0.5)
        drv = bench.driver
        drv.loop_times.clear()
        for _ in range(args.steps):
            bench.stop_assist()
            bench.start_assist(STEP)
            t_set = until(bench, lambda: bench.device()[2] > 0.05)
            t_tq = until(bench, lambda: bench.device()[1] >= 0.9 * STEP)
            first = bench.first_publish
            if first is not None and t_set is not None and t_tq is not None:
                setpoint.append(t_set - first)
                torque.append(t_tq - first)
                rise.append(device_rise_time(bench))
            bench.stop_assist()
            bench.start_assist(0.0)
            bench.wait_for(lambda: abs(bench.device()[1]) < 1.0, 1.0)
            time.sleep(0.1)
        times = list(drv.loop_times)
        host = drv.host
        state = host.safety.state.name if host else "?"
        event = host.safety.last_event if host else ""
    finally:
        bench.close()
        rclpy.try_shutdown(context=ctx)
    nominal = 1.0 / args.rate
    periods = [b - a for a, b in itertools.pairwise(times)]
    jitter = [abs(p - nominal) for p in periods]
    sim_set, sim_tq = simulated_time_latency()
    print(f"rokad_driver latency bench ({len(setpoint)}/{args.steps} steps of {STEP:.0f} N m, "
          f"final host state {state} ({event}), load average {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} CPUs)")
    print("| quantity | p50 [ms] | p99 [ms] | max [ms] |")
    print("| --- | --- | --- | --- |")
    for name, vals in (("AssistCommand -> device setpoint (ROS + host loop + CAN)", setpoint),
                       ("AssistCommand -> 90 % torque at the simulated knee", torque)):
        print(f"| {name} | {1e3 * percentile(vals, 0.5):.2f} | {1e3 * percentile(vals, 0.99):.2f}"
              f" | {1e3 * max(vals, default=float('nan')):.2f} |")
    print(f"| device setpoint -> 90 % torque on the sim's clock (SEA + knee dynamics) "
          f"| {1e3 * percentile(rise, 0.5):.2f} | {1e3 * percentile(rise, 0.99):.2f} "
          f"| {1e3 * max(rise, default=float('nan')):.2f} |")
    print(f"| command loop period (nominal {1e3 * nominal:g} ms, {len(periods)} periods) "
          f"| {1e3 * percentile(periods, 0.5):.3f} | {1e3 * percentile(periods, 0.99):.3f} "
          f"| {1e3 * max(periods, default=float('nan')):.3f} |")
    worst = max(jitter, default=float("nan"))
    print(f"| command loop jitter abs(period - nominal) | {1e3 * percentile(jitter, 0.5):.3f} "
          f"| {1e3 * percentile(jitter, 0.99):.3f} | {1e3 * worst:.3f} |")
    print(f"simulated time (cores only, no scheduling): setpoint {1e3 * sim_set:.1f} ms, "
          f"90 % torque {1e3 * sim_tq:.1f} ms")


if __name__ == "__main__":
    main()
