"""``gait_sim`` command line: simulate trials into MCAP bags, or a whole dataset in batch.

Examples::

    gait_sim trial -o bags/slip.mcap --scenario slip --mu 0.05 --speed 1.2 --seed 3
    gait_sim --scenario normal --speed 1.4 --rate 100 --duration 10 -o normal.mcap
    gait_sim batch --out bags/dataset --normal-steps 200 --slips 40 --seed 1 --workers 2
    gait_sim benchmark --out bags/benchmark       # the fixed benchmark set of bags/README.md
    gait_sim node --speed 1.2 --rate 200        # publish live with /clock

Same arguments and seed give the same bytes.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gait_sim.core.config import load_config
from gait_sim.core.errors import GaitSimError
from gait_sim.core.trial import SlipConfig, TrialConfig, TrialSummary

# Table 2.1 soap and the μ = 0.05 surface of ch. 6.5: dynamic -> static friction
PATCH_STATIC = {0.05: 0.08, 0.1: 0.55}


def _default_path(name: str) -> str | None:
    """config/<name> of the workspace if it exists (cwd or an ancestor)."""
    here = Path.cwd()
    for d in (here, *here.parents):
        p = d / "config" / name
        if p.is_file():
            return str(p)
    return None


def add_trial_args(p: argparse.ArgumentParser) -> None:
    """Arguments shared by ``trial`` and ``node``."""
    p.add_argument("--scenario", choices=("normal", "slip"), default="normal")
    p.add_argument("--speed", type=float, default=None, help="walking speed [m/s] (0.8..1.8)")
    p.add_argument("--mu", "--slip-mu", dest="mu", type=float, default=0.05,
                   help="dynamic friction of the slippery patch (static: --mu-static)")
    p.add_argument("--mu-static", type=float, default=None,
                   help="static friction of the patch (default: 0.08 for 0.05, 0.55 for 0.1 "
                        "(soap, Table 2.1), else 1.6 mu)")
    p.add_argument("--slip-side", choices=("left", "right"), default="left")
    p.add_argument("--patch-length", type=float, default=0.4,
                   help="[m] length of the slippery patch (the heel lands ~0.23 m into it; "
                        "a short patch gives a short, recoverable slide)")
    p.add_argument("--slip-step", type=int, default=3,
                   help="the patch lies under the heel strike after this toe-off of the side")
    p.add_argument("--reaction-delay", type=float, default=None, help="[s] (ch. 6.7)")
    p.add_argument("--rate", type=float, default=None, help="sensor rate [Hz] (100..1000)")
    p.add_argument("--truth-rate", type=float, default=None,
                   help="rate of /ground_truth/{side}/slip, contact and body [Hz] (default: "
                        "--rate; events are always exact); lower it for smaller 1 kHz bags")
    p.add_argument("--duration", type=float, default=None, help="[s]")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--subject", default=None, help="subject params file (config/subject.yaml)")
    p.add_argument("--shoe", default=None, help="shoe geometry (config/shoe_geometry.yaml)")
    p.add_argument("--fit-shoe", action="store_true",
                   help="scale the shoe to the subject's foot (foot_length / 0.266 m; the "
                        "pressure cells and F/T sensors move with it)")
    p.add_argument("--config", default=None, help="gait_sim params file (config/gait_sim.yaml)")
    p.add_argument("--dt", type=float, default=None,
                   help="physics step [s] (default 0.001; 0.002 is ~2x faster, rate <= 500)")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd",
                   help="MCAP chunk compression (1 kHz bag: zstd ~1.6 MB/s, lz4 ~2.0, "
                        "none ~6.5 MB per simulated s)")
    p.add_argument("--no-noise", action="store_true", help="ideal sensors")
    p.add_argument("--no-harness", action="store_true", help="no hip guide force")
    p.add_argument("--gait", action="append", default=[], metavar="NAME=VALUE",
                   help="GaitParams override (repeatable, over the params file's gait: block; "
                        "recorded in the metadata as gait.NAME), e.g. step_kp_hip=300")


def gait_overrides(items: list[str]) -> dict[str, float]:
    """``--gait NAME=VALUE`` items as a GaitParams override dict (true/false for flags)."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not name or not value:
            raise GaitSimError(f"--gait {item!r}: expected NAME=VALUE, e.g. step_kp_hip=300")
        if value.lower() in ("true", "false"):
            out[name] = value.lower() == "true"
            continue
        try:
            out[name] = float(value)
        except ValueError as err:
            raise GaitSimError(f"--gait {item!r}: {value!r} is not a number") from err
    return out


def config_from_args(a: argparse.Namespace) -> TrialConfig:
    """TrialConfig from the parsed CLI arguments (files first, then explicit flags)."""
    cfg = load_config(a.config or _default_path("gait_sim.yaml"),
                      a.subject or _default_path("subject.yaml"),
                      a.shoe or _default_path("shoe_geometry.yaml"))
    for key in ("speed", "rate", "duration", "seed", "reaction_delay", "dt", "truth_rate"):
        value = getattr(a, key)
        if value is not None:
            setattr(cfg, key, value)
    if a.no_noise:
        cfg.noisy = False
    if a.no_harness:
        cfg.harness_max_force = 0.0
    if getattr(a, "fit_shoe", False):
        cfg.fit_shoe = True
    gait_items = getattr(a, "gait", None)   # absent in namespaces built without the parser
    if gait_items:
        cfg.gait = {**cfg.gait, **gait_overrides(gait_items)}
    if a.scenario == "slip":
        mu_s = a.mu_static if a.mu_static is not None else PATCH_STATIC.get(a.mu, 1.6 * a.mu)
        cfg.slip = SlipConfig(side=a.slip_side, step=a.slip_step, mu_static=mu_s,
                              mu_dynamic=a.mu, length=a.patch_length)
    err = cfg.validate()
    if err:
        raise GaitSimError(err)
    return cfg


def run_one(cfg: TrialConfig, path: str, compression: str = "zstd") -> dict[str, Any]:
    """Simulate and write one bag; returns a manifest row (also used by batch workers)."""
    from gait_sim.bag_output import write_trial

    t0 = time.perf_counter()
    c0 = time.process_time()
    s: TrialSummary = write_trial(cfg, path, compression=compression)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    row: dict[str, Any] = {
        "file": os.path.basename(path), "seed": cfg.seed, "speed": cfg.speed, "rate": cfg.rate,
        "duration": round(s.duration, 4), "scenario": "slip" if cfg.slip else "normal",
        "fell": s.fell, "fall_time": round(s.fall_time, 4), "outcome": s.outcome,
        "double_stance_fraction": round(s.double_stance_fraction, 4),
        "mean_speed": round(s.mean_speed, 4), "wall_time": round(wall, 3),
        "cpu_time": round(cpu, 3),
        "slips": s.slips, "patch": s.patch,
    }
    if cfg.slip is not None:
        row.update(slip_side=cfg.slip.side, mu_static=cfg.slip.mu_static,
                   mu_dynamic=cfg.slip.mu_dynamic, patch_length=cfg.slip.length,
                   reaction_delay=cfg.reaction_delay)
    return row


def cmd_trial(a: argparse.Namespace) -> int:
    """``gait_sim trial``."""
    cfg = config_from_args(a)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    row = run_one(cfg, a.out, a.compression)
    print(f"{a.out}: {row['duration']:.2f} s simulated in {row['wall_time']:.2f} s "
          f"({row['cpu_time']:.2f} s CPU), "
          f"outcome={row['outcome']}, slips={len(row['slips'])}, "
          f"DS={row['double_stance_fraction']:.3f}")
    for sl in row["slips"]:
        print(f"  slip {sl['side']}: onset {float(sl['onset']):.3f} s, "
              f"x_s {float(sl['distance']):.3f} m, peak {float(sl['peak_speed']):.2f} m/s")
    return 0


def batch_jobs(a: argparse.Namespace, base: TrialConfig) -> list[tuple[TrialConfig, str]]:
    """Deterministic random draw of the dataset (normal trials, then slip trials)."""
    rng = np.random.default_rng(a.seed)
    jobs: list[tuple[TrialConfig, str]] = []
    out = Path(a.out)
    normal_duration = 10.0
    steps_per_trial = max(int(2 * (normal_duration - 1.0) / 1.15), 1)
    n_normal = math.ceil(a.normal_steps / steps_per_trial) if a.normal_steps > 0 else 0
    for i in range(n_normal):
        cfg = replace(base, speed=float(rng.uniform(1.0, 1.5)), duration=normal_duration,
                      seed=int(rng.integers(2**31)), slip=None)
        jobs.append((cfg, str(out / f"normal_{i:03d}.mcap")))
    for i in range(a.slips):
        mu_d = float(rng.choice([0.05, 0.1]))
        slip = SlipConfig(side=str(rng.choice(["left", "right"])),
                          step=int(rng.integers(2, 5)), mu_static=PATCH_STATIC[mu_d],
                          mu_dynamic=mu_d, length=float(rng.uniform(0.2, 0.65)))
        cfg = replace(base, speed=float(rng.uniform(1.0, 1.5)), duration=7.0,
                      seed=int(rng.integers(2**31)), slip=slip,
                      reaction_delay=float(rng.uniform(0.15, 0.4)))
        jobs.append((cfg, str(out / f"slip_{i:03d}.mcap")))
    return jobs


BENCHMARK_SET: list[tuple[str, dict[str, Any]]] = [
    # name, TrialConfig overrides (slip: (mu_d, patch length, side), reaction delay)
    ("normal_v1.0_100hz", {"speed": 1.0, "rate": 100.0, "duration": 7.0}),
    ("normal_v1.2_100hz", {"speed": 1.2, "rate": 100.0, "duration": 7.0}),
    ("normal_v1.5_100hz", {"speed": 1.5, "rate": 100.0, "duration": 7.0}),
    ("slip_mu0.05_recovered_left_100hz", {"slip": (0.05, 0.4, "left"), "rate": 100.0}),
    ("slip_mu0.05_fall_right_100hz", {"slip": (0.05, 0.6, "right"), "rate": 100.0}),
    ("slip_mu0.10_recovered_left_100hz", {"slip": (0.1, 0.4, "left"), "rate": 100.0}),
    ("slip_mu0.10_fall_left_100hz", {"slip": (0.1, 0.6, "left"), "rate": 100.0}),
    ("slip_mu0.05_recovered_right_1khz", {"slip": (0.05, 0.4, "right"), "rate": 1000.0,
                                          "truth_rate": 200.0, "duration": 3.4}),
    ("slip_mu0.10_fall_left_1khz", {"slip": (0.1, 0.6, "left"), "rate": 1000.0,
                                    "truth_rate": 200.0}),
]


def cmd_benchmark(a: argparse.Namespace) -> int:
    """``gait_sim benchmark``: the fixed benchmark set of bags/README.md (+ index.json)."""
    base = load_config(a.config or _default_path("gait_sim.yaml"),
                       a.subject or _default_path("subject.yaml"),
                       a.shoe or _default_path("shoe_geometry.yaml"))
    jobs: list[tuple[TrialConfig, str]] = []
    for k, (name, over) in enumerate(BENCHMARK_SET):
        o = dict(over)
        slip = o.pop("slip", None)
        cfg = replace(base, seed=a.seed + k, duration=o.pop("duration", 8.0), **o)
        if slip is not None:
            mu_d, length, side = slip
            cfg.slip = SlipConfig(side=side, step=2, mu_static=PATCH_STATIC[mu_d],
                                  mu_dynamic=mu_d, length=length)
        jobs.append((cfg, str(Path(a.out) / f"{name}.mcap")))
    return _run_jobs(jobs, a.out, a.workers)


def _run_jobs(jobs: list[tuple[TrialConfig, str]], out: str, workers: int) -> int:
    # imported here: the process pool's import costs ~40 ms of every `gait_sim trial`
    from concurrent.futures import ProcessPoolExecutor, as_completed

    Path(out).mkdir(parents=True, exist_ok=True)
    # compile (or load from the numba cache) the step kernels once here: the forked workers
    # inherit them instead of each compiling (~5 s CPU cold) or loading (~0.3 s) on its own
    from gait_sim.core import kernels

    kernels.warm_up()
    rows: list[dict[str, Any]] = [{} for _ in jobs]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(run_one, cfg, path): k for k, (cfg, path) in enumerate(jobs)}
        for done, fut in enumerate(as_completed(futures), start=1):
            k = futures[fut]
            rows[k] = fut.result()
            r = rows[k]
            print(f"[{done}/{len(jobs)}] {r['file']} {r['outcome']} "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    (Path(out) / "index.json").write_text(json.dumps(rows, indent=1, default=str))
    return 0


def cmd_batch(a: argparse.Namespace) -> int:
    """``gait_sim batch``: a dataset of bags plus ``index.json``, on several processes."""
    base = load_config(a.config or _default_path("gait_sim.yaml"),
                       a.subject or _default_path("subject.yaml"),
                       a.shoe or _default_path("shoe_geometry.yaml"))
    if a.rate is not None:
        base.rate = a.rate
    if a.truth_rate is not None:
        base.truth_rate = a.truth_rate
    jobs = batch_jobs(a, base)
    return _run_jobs(jobs, a.out, a.workers)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gait_sim`` executable."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--ros-args" in argv:
        from gait_sim.node import main as node_main

        return node_main(argv)
    if not argv or argv[0] not in ("trial", "batch", "benchmark", "node", "-h", "--help"):
        argv = ["trial", *argv]   # the form: gait_sim --scenario slip ... -o FILE
    parser = argparse.ArgumentParser(prog="gait_sim", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    pt = sub.add_parser("trial", help="simulate one trial into a bag")
    pt.add_argument("-o", "--out", required=True, help="output .mcap")
    add_trial_args(pt)
    pb = sub.add_parser("batch", help="simulate a dataset (random draw) on several processes")
    pb.add_argument("--out", required=True, help="output directory")
    pb.add_argument("--normal-steps", type=int, default=200)
    pb.add_argument("--slips", type=int, default=40)
    pb.add_argument("--seed", type=int, default=0)
    pb.add_argument("--workers", type=int, default=2)
    pb.add_argument("--rate", type=float, default=None)
    pb.add_argument("--truth-rate", type=float, default=None)
    pb.add_argument("--subject", default=None)
    pb.add_argument("--shoe", default=None)
    pb.add_argument("--config", default=None)
    pk = sub.add_parser("benchmark", help="write the fixed benchmark set (bags/README.md)")
    pk.add_argument("--out", default="bags/benchmark", help="output directory")
    pk.add_argument("--seed", type=int, default=0)
    pk.add_argument("--workers", type=int, default=2)
    pk.add_argument("--subject", default=None)
    pk.add_argument("--shoe", default=None)
    pk.add_argument("--config", default=None)
    pn = sub.add_parser("node", help="publish a trial live (ROS 2, /clock)")
    add_trial_args(pn)
    pn.add_argument("--realtime-factor", type=float, default=1.0)
    a = parser.parse_args(argv)
    try:
        if a.cmd == "trial":
            return cmd_trial(a)
        if a.cmd == "batch":
            return cmd_batch(a)
        if a.cmd == "benchmark":
            return cmd_benchmark(a)
        from gait_sim.node import run_node

        return run_node(config_from_args(a), a.realtime_factor)
    except GaitSimError as err:
        print(f"gait_sim: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
