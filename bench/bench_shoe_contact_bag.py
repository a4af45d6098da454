"""COP and F_n of the contact estimator against gait_sim ground truth (issue 5).

Reads a gait_sim MCAP bag (raw shoe topics + /ground_truth/{side}/contact), expresses the
wrenches in the shoe frame as shoe_ingest does (sensor axes = shoe axes, moment moved from
the sensor origin to the shoe origin), runs the estimator per frame and prints COP and
normal-force errors through mid-stance (30-70 % of each stance) and over 20-80 %; a contact
that the bag's start or end cuts is not a whole stance and is left out. Without --bag it simulates
a short normal-walking trial with ``gait_sim trial`` first (skipped when gait_sim is absent).

    python bench/bench_shoe_contact_bag.py [--bag FILE] [--side left]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from shoe_contact.core.estimator import ContactEstimator, EstimatorConfig, ShoeSample
from shoe_contact.core.geometry import Contour
from shoe_contact.core.shoe_alignment import wrench_mounting, wrench_to_shoe

ROOT = Path(__file__).resolve().parents[1]


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", type=Path, default=None)
    ap.add_argument("--side", default="left")
    ap.add_argument("--window", type=float, nargs=2, action="append", default=None,
                    help="stance fractions of an evaluated window (repeatable; default: "
                         "30-70 %% (mid-stance) and 20-80 %%)")
    args = ap.parse_args()
    bag = args.bag
    if bag is None:
        exe = shutil.which("gait_sim")
        if exe is None:
            print("gait_sim not installed: no bag to evaluate (pass --bag)")
            return
        bag = Path(tempfile.mkdtemp()) / "normal.mcap"
        subprocess.run([exe, "trial", "-o", str(bag), "--scenario", "normal", "--duration",
                        "4", "--rate", "100", "--seed", "5"], check=True, cwd=ROOT,
                       capture_output=True)
    from slip_bringup.bag_io import BagReader

    g = yaml.safe_load((ROOT / "config" / "shoe_geometry.yaml").read_text())["/**"][
        "ros__parameters"]["shoe"]
    side = args.side
    mounts = {"heel": wrench_mounting("heel_wrench", ["forward", "left", "up"],
                                      g["heel_sensor_position"]),
              "forefoot": wrench_mounting("forefoot_wrench", ["forward", "left", "up"],
                                          g["forefoot_sensor_position"])}
    contour = Contour.from_lists(g["contour_x"], g["contour_y"], mirror_y=side == "right")
    est = ContactEstimator(contour, EstimatorConfig(available_mu=0.8))
    topics = {f"/{side}/shoe/heel_wrench": "heel", f"/{side}/shoe/forefoot_wrench": "forefoot",
              f"/{side}/shoe/pressure": "pressure", f"/ground_truth/{side}/contact": "truth"}
    frames: dict[int, dict[str, Any]] = {}
    reader = BagReader(bag)
    for m in reader.messages(topics=list(topics)):
        frames.setdefault(_ns(m.msg.header.stamp), {})[topics[m.topic]] = m.msg
    rows = []
    for stamp in sorted(frames):
        f = frames[stamp]
        if not all(k in f for k in ("heel", "forefoot", "pressure", "truth")):
            continue
        w = {}
        for k in ("heel", "forefoot"):
            fo, to = f[k].wrench.force, f[k].wrench.torque
            (fx, fy, fz), (tx, ty, tz) = wrench_to_shoe(mounts[k], (fo.x, fo.y, fo.z),
                                                        (to.x, to.y, to.z))
            w[k] = (fx, fy, fz, tx, ty, tz)
        p = f["pressure"]
        s = ShoeSample(stamp * 1e-9, w["heel"], w["forefoot"], np.asarray(p.pressure, float),
                       np.asarray(p.cell_x, float), np.asarray(p.cell_y, float),
                       np.asarray(p.cell_area, float))
        e = est.process(s)
        t = f["truth"]
        rows.append((stamp * 1e-9, t.in_contact, t.normal_force, t.cop.x, t.cop.y, e.in_contact,
                     e.normal_force, e.cop[0], e.cop[1], est.health.model_cop[0],
                     est.health.model_cop[1]))
    a = np.array(rows, dtype=float)
    if a.size == 0:
        print(f"{bag}: no complete frames for {side}")
        return
    for window in args.window or [(0.3, 0.7), (0.2, 0.8)]:
        _report(bag, side, a, window)


def _report(bag: Path, side: str, a: np.ndarray, window: tuple[float, float]) -> None:
    """COP and F_n errors over ``window`` (stance fractions) of every whole stance."""
    contact = a[:, 1] > 0.5
    # stance windows from the ground truth: the window of each contiguous contact run
    mid = np.zeros(len(a), dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], contact.astype(int), [0]])))
    for s0, s1 in zip(edges[::2], edges[1::2], strict=True):
        if s0 == 0 or s1 == len(a):  # cut by the bag's start or end: not a whole stance
            continue
        n = s1 - s0
        mid[s0 + int(window[0] * n):s0 + int(window[1] * n)] = True
    both = mid & (a[:, 5] > 0.5)
    print(f"{bag.name} ({side}): {len(a)} frames, {int(contact.sum())} in contact, "
          f"{int(mid.sum())} in {window[0]:.0%}-{window[1]:.0%} of stance, "
          f"{int(both.sum())} with a patch")
    if not both.any():
        return
    cop_err = np.hypot(a[both, 7] - a[both, 3], a[both, 8] - a[both, 4])
    mcop_err = np.hypot(a[both, 9] - a[both, 3], a[both, 10] - a[both, 4])
    fn_err = np.abs(a[both, 6] - a[both, 2]) / a[both, 2]
    print(f"  F/T COP vs truth: median {np.median(cop_err) * 1e3:.2f} mm, max "
          f"{cop_err.max() * 1e3:.2f} mm (target 5 mm)")
    print(f"  load-model COP vs truth: median {np.median(mcop_err) * 1e3:.2f} mm, max "
          f"{mcop_err.max() * 1e3:.2f} mm")
    print(f"  F_n vs truth: median {100 * np.median(fn_err):.3f} %, max "
          f"{100 * fn_err.max():.3f} % (target 2 %)")


if __name__ == "__main__":
    main()
