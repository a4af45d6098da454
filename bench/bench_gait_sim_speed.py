"""gait_sim speed: simulated seconds per wall second (x real time) for physics only, physics +
sensors + ground truth at 1 kHz, and full bag writing at 1 kHz and 100 Hz.

Run: python bench/bench_gait_sim_speed.py [--duration 4]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from gait_sim.bag_output import write_trial
from gait_sim.core.trial import Trial, TrialConfig

Speed = tuple[float, float]   # x real time by wall clock, by this process's CPU time


def _speed(duration: float, wall: float, cpu: float) -> Speed:
    return duration / wall, duration / max(cpu, 1e-9)


def physics_only(duration: float, dt: float = 0.001) -> Speed:
    trial = Trial(TrialConfig(duration=duration, rate=100.0, dt=dt))
    w = trial.walker
    n = round(duration / w.integrator.dt)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        w.step()
    return _speed(duration, time.perf_counter() - t0, time.process_time() - c0)


def with_sensors(duration: float, rate: float) -> Speed:
    trial = Trial(TrialConfig(duration=duration, rate=rate))
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in trial.run():
        pass
    return _speed(duration, time.perf_counter() - t0, time.process_time() - c0)


def with_bag(duration: float, rate: float) -> tuple[Speed, float]:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "b.mcap"
        t0, c0 = time.perf_counter(), time.process_time()
        write_trial(TrialConfig(duration=duration, rate=rate), path)
        sp = _speed(duration, time.perf_counter() - t0, time.process_time() - c0)
        size = path.stat().st_size / 1e6
    return sp, size / duration


def fmt(sp: Speed) -> str:
    return f"{sp[0]:6.2f} x wall, {sp[1]:6.2f} x CPU"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=4.0)
    a = ap.parse_args()
    d = a.duration
    print(f"gait_sim speed, {d:.1f} s of walking at 1.2 m/s, x real time (wall clock; and by "
          "process CPU time, which is what one idle core would give):")
    print(f"  physics only, dt 1 ms (multibody+contact+control): {fmt(physics_only(d))}")
    print(f"  physics only, dt 2 ms:                             "
          f"{fmt(physics_only(d, 0.002))}")
    print(f"  + sensors + ground truth at 1 kHz (no bag):        {fmt(with_sensors(d, 1e3))}")
    print(f"  + sensors + ground truth at 100 Hz (no bag):       {fmt(with_sensors(d, 1e2))}")
    sp, mb = with_bag(d, 1000.0)
    print(f"  full bag at 1 kHz:                                 {fmt(sp)}  ({mb:.2f} MB/s)")
    sp, mb = with_bag(d, 100.0)
    print(f"  full bag at 100 Hz:                                {fmt(sp)}  ({mb:.2f} MB/s)")


if __name__ == "__main__":
    main()
