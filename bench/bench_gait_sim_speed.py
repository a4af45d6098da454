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


def physics_only(duration: float) -> float:
    trial = Trial(TrialConfig(duration=duration, rate=100.0))
    w = trial.walker
    n = round(duration / w.integrator.dt)
    t0 = time.perf_counter()
    for _ in range(n):
        w.step()
    return duration / (time.perf_counter() - t0)


def with_sensors(duration: float, rate: float) -> float:
    trial = Trial(TrialConfig(duration=duration, rate=rate))
    t0 = time.perf_counter()
    for _ in trial.run():
        pass
    return duration / (time.perf_counter() - t0)


def with_bag(duration: float, rate: float) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "b.mcap"
        t0 = time.perf_counter()
        write_trial(TrialConfig(duration=duration, rate=rate), path)
        wall = time.perf_counter() - t0
        size = path.stat().st_size / 1e6
    return duration / wall, size / duration


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=4.0)
    a = ap.parse_args()
    d = a.duration
    print(f"gait_sim speed, {d:.1f} s of walking at 1.2 m/s (physics dt 1 ms), x real time:")
    print(f"  physics only (multibody + contact + controller): {physics_only(d):6.2f} x")
    print(f"  + sensors + ground truth at 1 kHz (no bag):      {with_sensors(d, 1000.0):6.2f} x")
    print(f"  + sensors + ground truth at 100 Hz (no bag):     {with_sensors(d, 100.0):6.2f} x")
    rt, mb = with_bag(d, 1000.0)
    print(f"  full bag at 1 kHz:                               {rt:6.2f} x  ({mb:.2f} MB/s)")
    rt, mb = with_bag(d, 100.0)
    print(f"  full bag at 100 Hz:                              {rt:6.2f} x  ({mb:.2f} MB/s)")


if __name__ == "__main__":
    main()
