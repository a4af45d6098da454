"""Predicted single-stance slip duration (ch. 6.4) vs gait_sim ground truth on slip bags.

    python bench/bench_balance_control_gait_sim.py [--all] [bag.mcap ...]  (default: bags/**/*.mcap)

Only the first slip episode of each bag is used unless --all is given (later slips of a
trial are usually consequences of the first one, e.g. during a fall), and only episodes whose
heel strike comes after the first MIN_START seconds (start-up transient of the simulator).

Reads /ground_truth/{left,right}/gait_event and /ground_truth/body, finds the slips that start
right after a heel strike, and prints the prediction error distribution (the seed: 0.253 s
predicted against 0.26 s measured). Prints a notice and exits 0 when there is no bag.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from balance_control.core.evaluation import (
    BodySample,
    error_summary,
    find_episodes,
    predict_episodes,
)
from balance_control.params import build_recovery_config, default_values

ROOT = Path(__file__).resolve().parents[1]
MIN_START = 1.0
"""[s] episodes with an earlier heel strike are left out (gait not yet steady)."""


def _sec(stamp: object) -> float:
    return float(getattr(stamp, "sec", 0)) + 1e-9 * float(getattr(stamp, "nanosec", 0))


def read_bag(path: Path) -> tuple[list[tuple[float, str, int]], list[BodySample]]:
    from slip_bringup.bag_io import BagReader

    reader = BagReader(path)
    events: list[tuple[float, str, int]] = []
    body: list[BodySample] = []
    topics = ["/ground_truth/left/gait_event", "/ground_truth/right/gait_event",
              "/ground_truth/body"]
    for m in reader.messages(topics):
        msg = m.msg
        t = _sec(msg.header.stamp)
        if m.topic.endswith("gait_event"):
            events.append((t, str(msg.side), int(msg.event)))
            continue
        angles = dict(zip(list(msg.joint_names), [float(a) for a in msg.joint_angles],
                          strict=False))
        try:
            hip = {s: angles[f"{s}_hip"] for s in ("left", "right")}
            knee = {s: angles[f"{s}_knee"] for s in ("left", "right")}
        except KeyError:
            continue
        body.append(BodySample(t, float(msg.com.x), float(msg.com_velocity.x), hip, knee))
    return events, body


def main(argv: list[str]) -> None:
    use_all = "--all" in argv
    paths = [Path(a) for a in argv if a != "--all"] or sorted((ROOT / "bags").rglob("*.mcap"))
    if not paths:
        print("no gait_sim bags (bags/**/*.mcap): nothing to compare; create them with "
              "`gait_sim trial -o bags/slip.mcap --scenario slip` or `gait_sim batch ...`")
        return
    cfg = build_recovery_config(default_values())
    results = []
    for path in paths:
        events, body = read_bag(path)
        episodes = [e for e in find_episodes(events) if e.heel_strike >= MIN_START]
        if not use_all:
            episodes = episodes[:1]
        res = predict_episodes(episodes, body, cfg.lip, cfg.controller, cfg.geometry)
        for r in res:
            theta_deg = math.degrees(r.trailing_angle)
            print(f"{path.name}: {r.episode.side} heel strike {r.episode.heel_strike:.3f} s, "
                  f"actual {r.episode.duration:.3f} s, predicted {r.predicted:.3f} s "
                  f"(x1' {r.com_velocity:.2f} m/s, theta_1 {theta_deg:.1f} deg)")
        results.extend(res)
    s = error_summary(results)
    if not results:
        print(f"{len(paths)} bag(s), no single-stance slip episode after a heel strike")
        return
    print(f"{int(s['n'])} episodes: error (predicted - actual) mean {s['mean']:+.3f} s, "
          f"std {s['std']:.3f} s, mean |e| {s['mean_abs']:.3f} s, max |e| {s['max_abs']:.3f} s; "
          f"actual mean {s['actual_mean']:.3f} s, predicted mean {s['predicted_mean']:.3f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
