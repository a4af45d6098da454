"""gait_sim speed: x real time of a 1 kHz trial (physics, sensors, bag) by CPU and wall clock.

Prints, for walking at 1.2 m/s:
* the stages of ``write_trial`` (the ``gait_sim trial`` bag path) by process CPU time per
  simulated second: physics + controller (``Walker.step``), per-step ground truth and
  sample recording, vectorised sensor synthesis, bulk message encoding, chunk compression
  and file writing;
* x real time (simulated s / CPU s and / wall s) of: physics only at dt 1 ms and 2 ms, the
  trial with sensors and ground truth at 1 kHz (no bag), the full 1 kHz bag (zstd, lz4,
  none: bag MB per simulated second), the full 100 Hz bag, and with ``--reference`` the old
  per-message path (FrameWriter into slip_bringup's BagWriter);
* the per-message cost of ``slip_bringup.bag_io.BagWriter.write_serialized`` (mcap Writer);
* the whole ``gait_sim trial`` command (a child process: interpreter start and imports
  included) by its CPU time (getrusage of the child).

The load average is printed with the figures: on the shared 2-core machine wall-clock
figures vary 2-4x with the load; CPU time is what one idle core gives.

With ``--dt-check`` it also compares a 2 ms physics step with the 1 ms reference (outcome,
double stance, GRF, slip distance and onset).

Run: python bench/bench_gait_sim_speed.py [--duration 8] [--reference] [--dt-check]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gait_sim.core import trial as trial_mod
from gait_sim.core import walker as walker_mod
from gait_sim.core.trial import Trial, TrialConfig

from gait_sim import bag_output, mcap_bulk

Speed = tuple[float, float]   # x real time by wall clock, by this process's CPU time


def loadavg() -> str:
    try:
        return Path("/proc/loadavg").read_text().split()[0]
    except OSError:
        return "?"


def _speed(duration: float, wall: float, cpu: float) -> Speed:
    return duration / wall, duration / max(cpu, 1e-9)


def timed(fn: Callable[[], Any]) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def physics_only(duration: float, dt: float = 0.001) -> Speed:
    trial = Trial(TrialConfig(duration=duration, rate=100.0, dt=dt))
    w = trial.walker
    n = round(duration / w.integrator.dt)

    def run() -> None:
        for _ in range(n):
            w.step()
    wall, cpu = timed(run)
    return _speed(duration, wall, cpu)


def with_sensors(duration: float, rate: float) -> Speed:
    trial = Trial(TrialConfig(duration=duration, rate=rate))

    def run() -> None:
        for _ in trial.blocks():
            pass
    wall, cpu = timed(run)
    return _speed(duration, wall, cpu)


def with_bag(duration: float, rate: float, compression: str = "zstd",
             reference: bool = False) -> tuple[Speed, float]:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "b.mcap"
        cfg = TrialConfig(duration=duration, rate=rate)
        if reference:
            wall, cpu = timed(lambda: bag_output.write_trial_frames(cfg, path))
        else:
            wall, cpu = timed(lambda: bag_output.write_trial(cfg, path, compression=compression))
        size = path.stat().st_size / 1e6
    return _speed(duration, wall, cpu), size / duration


def stages(duration: float) -> dict[str, float]:
    """CPU seconds per stage of a 1 kHz write_trial (wrapping the stage functions)."""
    acc: dict[str, float] = {}

    def wrap(owner: Any, name: str, label: str) -> Callable[[], None]:
        orig = getattr(owner, name)

        def inner(*a: Any, **k: Any) -> Any:
            c = time.process_time()
            try:
                return orig(*a, **k)
            finally:
                acc[label] = acc.get(label, 0.0) + time.process_time() - c
        setattr(owner, name, inner)
        return lambda: setattr(owner, name, orig)

    undo = [wrap(walker_mod.Walker, "step", "physics + controller (Walker.step)"),
            wrap(trial_mod.Trial, "_sense", "sensor synthesis (vectorised)"),
            wrap(bag_output.BlockEncoder, "write", "message encoding (bulk)"),
            wrap(mcap_bulk.BulkBagWriter, "_write_chunk", "compression + chunk writing")]
    try:
        with tempfile.TemporaryDirectory() as d:
            _, cpu = timed(lambda: bag_output.write_trial(
                TrialConfig(duration=duration, rate=1000.0), Path(d) / "b.mcap"))
    finally:
        for u in undo:
            u()
    # the encoder's time includes the chunk writes it triggers
    enc = "message encoding (bulk)"
    acc[enc] = acc.get(enc, 0.0) - acc.get("compression + chunk writing", 0.0)
    acc["ground truth + recording + rest"] = cpu - sum(acc.values())
    acc["total"] = cpu
    return acc


def mcap_message_cost(n: int = 20000) -> float:
    """µs of CPU per BagWriter.write_serialized call (IMU-sized message, zstd)."""
    from slip_bringup.bag_io import BagWriter  # type: ignore[import-untyped,unused-ignore]

    from gait_sim import cdr

    data = cdr.imu(1_000_000, "left_heel", [0.1] * 3, [0.2] * 3, [0.0] * 9, [0.0] * 9)
    with tempfile.TemporaryDirectory() as d, BagWriter(str(Path(d) / "c.mcap")) as bag:
        bag.write_serialized("/left/imu/heel", "sensor_msgs/msg/Imu", data, 0)
        c0 = time.process_time()
        for i in range(n):
            bag.write_serialized("/left/imu/heel", "sensor_msgs/msg/Imu", data, i * 1000)
        return (time.process_time() - c0) / n * 1e6


def kernel_compile_cost() -> tuple[float, float, float]:
    """CPU s of ``import numba`` and of compiling / cache-loading the step kernels.

    Each in a fresh child process: (import numba, kernels with an empty NUMBA_CACHE_DIR =
    first-call JIT compile, kernels with that cache warm).
    """
    code = ("import time; c = time.process_time(); import numba; a = time.process_time() - c; "
            "from gait_sim.core import kernels; c = time.process_time(); kernels.warm_up(); "
            "print(a, time.process_time() - c)")
    out = []
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", code], check=True, env=env,
                               capture_output=True, text=True)
            out.append([float(x) for x in r.stdout.split()])
    return out[0][0], out[0][1], out[1][1]


def cli_trial(duration: float) -> tuple[float, float, float]:
    """``gait_sim trial`` at 1 kHz as a child process: (CPU s, wall s, MB/s)."""
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "t.mcap"
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "gait_sim.cli", "trial", "-o", str(out),
                        "--rate", "1000", "--duration", str(duration)], check=True,
                       stdout=subprocess.DEVNULL, env=dict(os.environ))
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return cpu, wall, out.stat().st_size / 1e6 / duration


def dt_check(duration: float = 6.0) -> None:
    """Does a 2 ms physics step reproduce the 1 ms trial? (normal walking and a slip)."""
    import numpy as np
    from gait_sim.core.trial import SlipConfig

    for slip in (None, SlipConfig(side="left", step=3, mu_static=0.08, mu_dynamic=0.05,
                                  length=0.8)):
        for dt in (0.001, 0.002):
            cfg = TrialConfig(duration=duration, rate=100.0, dt=dt, seed=0, slip=slip)
            tr = Trial(cfg)
            blocks = list(tr.blocks())
            truth = np.concatenate([b.sample.truth for b in blocks])
            t = np.concatenate([b.sample.t for b in blocks])
            weight = tr.walker.biped.total_mass * 9.81
            grf = float(truth[t > 1.0, :, 8].sum(axis=1).max()) / weight
            s = tr.summary
            first = s.slips[0] if s.slips else {}
            print(f"  {'slip' if slip else 'normal':6s} dt {dt * 1e3:.0f} ms: {s.outcome:9s} "
                  f"DS {s.double_stance_fraction:.3f}, speed {s.mean_speed:.3f} m/s, "
                  f"peak vertical GRF {grf:.2f} BW, slip x_s "
                  f"{float(first.get('distance', 0.0)):.3f} m, onset "
                  f"{float(first.get('onset', -1.0)):.3f} s")


def fmt(sp: Speed) -> str:
    return f"{sp[1]:6.2f} x CPU, {sp[0]:6.2f} x wall"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=8.0)
    ap.add_argument("--reference", action="store_true",
                    help="also time the old per-message bag path (slow)")
    ap.add_argument("--dt-check", action="store_true",
                    help="also compare a 2 ms physics step with the 1 ms reference")
    a = ap.parse_args()
    d = a.duration
    imp, cold, warm = kernel_compile_cost()
    print(f"compiled kernels (numba): import numba {imp:.2f} s CPU; first-call JIT compile "
          f"{cold:.2f} s CPU (empty cache), {warm:.2f} s with the cache warm "
          f"(load {loadavg()})")
    from gait_sim.core import kernels
    kernels.warm_up()          # this process: compile or load once, outside the timings
    print(f"gait_sim speed, {d:.1f} s of walking at 1.2 m/s; x real time = simulated s per "
          f"CPU s (one core) and per wall s; load average {loadavg()}")
    st = stages(d)
    print(f"stages of write_trial at 1 kHz, CPU ms per simulated s (load {loadavg()}):")
    for k, v in st.items():
        print(f"  {k:40s} {1e3 * v / d:7.1f}")
    print(f"  => {d / st['total']:.2f} x real time by CPU")
    print(f"physics only, dt 1 ms (multibody+contact+control): {fmt(physics_only(d))}")
    print(f"physics only, dt 2 ms:                             {fmt(physics_only(d, 0.002))}")
    print(f"trial + sensors + ground truth at 1 kHz (no bag):  {fmt(with_sensors(d, 1e3))}")
    for comp in ("zstd", "lz4", "none"):
        sp, mb = with_bag(d, 1000.0, comp)
        print(f"full bag at 1 kHz, {comp:4s}:                       {fmt(sp)}  "
              f"({mb:.2f} MB per simulated s)")
    sp, mb = with_bag(d, 100.0)
    print(f"full bag at 100 Hz, zstd:                          {fmt(sp)}  ({mb:.2f} MB/s)")
    if a.reference:
        sp, mb = with_bag(d, 1000.0, reference=True)
        print(f"old per-message path, 1 kHz bag:                   {fmt(sp)}  ({mb:.2f} MB/s)")
    print(f"BagWriter.write_serialized (mcap Writer): {mcap_message_cost():.1f} µs CPU per "
          "message (x22 messages per 1 kHz sample)")
    if a.dt_check:
        print("accuracy of dt 2 ms vs the 1 ms reference (100 Hz output):")
        dt_check()
    cpu, wall, mb = cli_trial(d)
    print(f"`gait_sim trial --rate 1000 --duration {d:g}` (whole process, imports included): "
          f"{cpu:.2f} s CPU = {d / cpu:.2f} x, {wall:.2f} s wall = {d / wall:.2f} x, "
          f"{mb:.2f} MB/s (load {loadavg()})")


if __name__ == "__main__":
    main()
