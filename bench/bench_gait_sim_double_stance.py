"""gait_sim double-stance figures for a set of GaitParams overrides (issue 3; docs/gait_sim.md,
"Double stance", session 6): double stance, the leading foot's weight-acceptance minimum, the
heel speed at contact and swing-foot scuffs at 1.0-1.7 m/s; three subjects at 1.0-1.7 m/s;
and the seven slip trials of bags/make_benchmark.sh (outcome, onset after the heel strike).

Run: python bench/bench_gait_sim_double_stance.py [--gait NAME=VALUE ...] [--workers 2]
    [--duration 9] [--skip subjects,slips]

Physics only (ideal sensors; the physics does not depend on the sensor seed or rate), 1 kHz
ground truth for the walks, 100 Hz for the slips.
"""

from __future__ import annotations

import argparse
import math
import resource
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from gait_sim.core.anthropometrics import Subject, load_subject, subject_from_height_mass
from gait_sim.core.ground_truth import HEEL_STRIKE
from gait_sim.core.trial import TRUTH_FIELDS, SlipConfig, Trial, TrialConfig

ROOT = Path(__file__).resolve().parents[1]
IC, NF, XD = (TRUTH_FIELDS.index(k) for k in ("in_contact", "normal_force", "xdot_s"))
SCUFF = 60   # [ms] a contact shorter than this is a swing foot touching the floor

# the slip trials of bags/make_benchmark.sh: name, speed, side, mu_d, mu_s, patch, duration,
# extra GaitParams (the bags' own --gait)
BENCHMARK = [
    ("slip_mu0.05_recovered_left", 1.2, "left", 0.05, 0.08, 0.4, 8.0, {}),
    ("slip_mu0.05_fall_right", 1.2, "right", 0.05, 0.08, 0.65, 8.0, {}),
    ("slip_mu0.10_recovered_left", 1.2, "left", 0.1, 0.55, 0.4, 8.0, {}),
    ("slip_mu0.10_fall_left", 1.2, "left", 0.1, 0.55, 0.6, 8.0, {}),
    ("slip_mu0.05_recovered_right_1khz", 1.2, "right", 0.05, 0.08, 0.4, 3.4, {}),
    ("slip_mu0.10_fall_left_1khz", 1.2, "left", 0.1, 0.55, 0.6, 8.0, {}),
    ("slip_mu0.13_recovered_s3s4s2_left", 0.88, "left", 0.13, 0.55, 0.45, 3.6,
     {"step_kp_hip": 300.0}),
]
SUBJECTS = ("1.55/50", "1.75/75", "subject_tall_heavy")


def subject(name: str) -> Subject | None:
    """A subject by name: None (config default), 'H/M' (Winter table) or a config file stem."""
    if name == "default":
        return None
    if "/" in name:
        h, m = (float(x) for x in name.split("/"))
        return subject_from_height_mass(h, m)
    return load_subject(ROOT / "config" / f"{name}.yaml")


def walk(args: tuple[Any, ...]) -> dict[str, Any]:
    """Double stance, weight acceptance, heel speed at contact and scuffs of a normal walk.

    ``args`` = (speed, gait overrides, subject name, duration[, fit the shoe to the subject]).
    """
    speed, gait, name, duration = args[:4]
    fit = bool(args[4]) if len(args) > 4 else False
    kw: dict[str, Any] = {}
    subj = subject(name)
    if subj is not None:
        kw["subject"] = subj
        kw["fit_shoe"] = fit
    tr = Trial(TrialConfig(duration=duration, rate=1000.0, speed=speed, noisy=False,
                           gait=dict(gait), **kw))
    bw = tr.cfg.subject.mass * 9.81
    ts, truth = [], []
    for blk in tr.blocks():
        ts.append(blk.sample.t)
        truth.append(blk.sample.truth)
    t, tru = np.concatenate(ts), np.concatenate(truth)
    on = tru[:, :, IC] > 0.5
    stance = on.copy()
    dips: list[float] = []
    v0: list[float] = []
    scuffs = 0
    for f in range(2):
        o = on[:, f]
        starts = np.flatnonzero(o[1:] & ~o[:-1]) + 1
        ends = np.flatnonzero(~o[1:] & o[:-1]) + 1
        for k in starts:
            later = ends[ends > k]
            if not len(later):
                continue
            e = int(later[0])
            if e - k < SCUFF:
                stance[k:e, f] = False
                scuffs += int(t[k] > 3.0)
                continue
            if t[k] < 3.0:
                continue
            rel = (t[k:e] - t[k]) / (t[e] - t[k])
            load = tru[k:e, f, NF] / bw
            dips.append(float(load[(rel > 0.03) & (rel < 0.3)].min()))
            v0.append(float(tru[k, f, XD]))
    m = t > 3.0
    s = tr.summary
    n = max(int(np.count_nonzero(m)), 1)
    return {"speed": speed, "subject": name, "fitted": fit and subj is not None,
            "fell": s.fell, "slips": len(s.slips),
            "ds": float(np.count_nonzero(on[m, 0] & on[m, 1])) / n if m.any() else math.nan,
            "ds_stance": (float(np.count_nonzero(stance[m, 0] & stance[m, 1])) / n
                          if m.any() else math.nan),
            "wa": min(dips) if dips else math.nan,
            "v0": (min(v0), max(v0)) if v0 else (math.nan, math.nan), "scuffs": scuffs}


def slip(args: tuple[tuple[Any, ...], dict[str, float]]) -> dict[str, Any]:
    """One benchmark slip trial: outcome, first slip's onset after its heel strike, slide."""
    (name, v, side, mu_d, mu_s, length, duration, extra), gait = args
    g = dict(gait)
    g.update(extra)
    tr = Trial(TrialConfig(speed=v, rate=100.0, duration=duration, noisy=False, gait=g,
                           slip=SlipConfig(side=side, step=2, mu_static=mu_s,
                                           mu_dynamic=mu_d, length=length)))
    hs: list[float] = []
    for blk in tr.blocks():
        hs += [e.t for evs in blk.sample.events for e in evs
               if e.side == side and e.kind == HEEL_STRIKE]
    s = tr.summary
    if not s.slips:
        return {"name": name, "outcome": s.outcome, "onset": math.nan, "slide": math.nan}
    first = min(s.slips, key=lambda x: float(x["onset"]))
    onset = float(first["onset"])
    strike = max([x for x in hs if x <= onset + 1e-9], default=math.nan)
    return {"name": name, "outcome": s.outcome, "onset": onset - strike,
            "slide": float(first["distance"])}


def _walk_line(r: dict[str, Any]) -> str:
    name = r["subject"] + (" (fitted shoe)" if r.get("fitted") else "")
    return (f"  {name:32s} {r['speed']:.1f} m/s: double stance {100 * r['ds']:.1f} % "
            f"({100 * r['ds_stance']:.1f} % without scuffs), weight acceptance min "
            f"{r['wa']:.2f} BW, xdot_s at contact {r['v0'][0]:+.2f}..{r['v0'][1]:+.2f} m/s, "
            f"{r['scuffs']} scuffs, fell={r['fell']}, slips={r['slips']}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gait", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--duration", type=float, default=9.0)
    ap.add_argument("--skip", default="", help="comma-separated: subjects, slips")
    ap.add_argument("--shoe", choices=("fitted", "shared", "both"), default="both",
                    help="the subjects' shoe: scaled to their foot (TrialConfig.fit_shoe), "
                         "the shared 0.27 m shoe of config/shoe_geometry.yaml, or both")
    a = ap.parse_args()
    gait: dict[str, float] = {}
    for item in a.gait:
        key, _, value = item.partition("=")
        gait[key.strip()] = float(value)
    skip = set(filter(None, a.skip.split(",")))
    print("GaitParams overrides:", " ".join(f"{k}={v:g}" for k, v in gait.items()) or "none")
    t0, c0 = time.perf_counter(), time.process_time()
    walks: list[tuple[Any, ...]] = [(v, gait, "default", a.duration)
                                    for v in (1.0, 1.2, 1.5, 1.7)]
    if "subjects" not in skip:
        fits = {"fitted": (True,), "shared": (False,), "both": (False, True)}[a.shoe]
        walks += [(v, gait, s, 8.0, f) for f in fits for s in SUBJECTS
                  for v in (1.0, 1.3, 1.5, 1.7)]
    with ProcessPoolExecutor(a.workers) as ex:
        res = list(ex.map(walk, walks))
        slips = [] if "slips" in skip else list(ex.map(slip, [(c, gait) for c in BENCHMARK]))
    print("normal walking (default subject 9 s, others 8 s; after 3 s):")
    for r in res:
        print(_walk_line(r))
    if slips:
        print("benchmark slips (bags/make_benchmark.sh, physics only):")
    for r in slips:
        print(f"  {r['name']:34s} {r['outcome']:9s} onset {1000 * r['onset']:.0f} ms after "
              f"the heel strike, first slide {r['slide']:.3f} m")
    child = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(f"{time.perf_counter() - t0:.1f} s wall, "
          f"{time.process_time() - c0 + child.ru_utime + child.ru_stime:.1f} s CPU "
          f"(with workers), load {Path('/proc/loadavg').read_text().split()[0]}")


if __name__ == "__main__":
    main()
