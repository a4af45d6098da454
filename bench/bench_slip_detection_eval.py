"""Slip detection on gait_sim bags: recall, false detections, latency, x_s error, figures.

Usage::

    python bench/bench_slip_detection_eval.py [BAG_OR_DIR ...] [--plots DIR]
        [--params-file config/slip_detector.yaml ...] [--slip-distance 0.02]

``--calibrate NORMAL_BAGS`` first derives gamma (envelope rule, or ``--rule seed``) from
normal-walking bags that are not evaluated. Without arguments it evaluates ``bags/*.mcap``
(the gait_sim benchmark set). Each bag side is replayed through the slip detector core from
its raw IMU topics (rotated into the LegImu frames with config/imu_ingest.yaml, as
imu_ingest does) or from ``/{side}/imu/leg``.
Ground truth: ``/ground_truth/{side}/gait_event`` heel strikes define the stances;
``/ground_truth/{side}/slip`` gives x_s; gait_sim's slip list (bag metadata) gives each slide's
onset, end and distance. A stance is a slip if a slide starting in it lasts at least
``--min-duration`` (30 ms) and covers ``--slip-distance`` (2 cm); it is normal if no slide
in it lasts 30 ms and covers ``--normal-distance`` (5 mm): the few-millisecond heel-strike
skids of the simulator's compliant contact do not make a stance a slip. Without a slip list
the stance is labelled from the true |x_s| within 400 ms.

Prints, per bag and pooled: slips detected / total, false detections in normal stances and
outside any stance, detection latency after the true heel strike and after the true slip
onset (median, p90, max), and the EKF heel-slip error (RMS over the first 100 ms after heel
strike; median and max over slips). ``--plots`` writes Figs. 5.5, 5.8 and 5.10 analogues.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from slip_detection.bag_data import LegData, load_leg
from slip_detection.core.calibration import calibrate, calibrate_envelope
from slip_detection.core.config import DetectorConfig
from slip_detection.core.detector import ReplayResult, replay
from slip_detection.core.gait_events import HEEL_STRIKE
from slip_detection.slip_calibrate import load_params_files, sample_rate

ROOT = Path(__file__).resolve().parents[1]
SLIP_ONSET = 4


@dataclass
class StanceEval:
    """One true stance of one leg."""

    bag: str
    side: str
    hs: float
    is_slip: bool
    is_normal: bool
    max_slip: float
    onset: float
    patch: bool = False  # the drawn slip on the low-friction patch
    after_patch: bool = False  # a reaction step after the patch slip (not scored)
    detection: float = math.nan
    xs_rms_100ms: float = math.nan
    xs_err_max_100ms: float = math.nan


@dataclass
class Totals:
    """Pooled results."""

    stances: list[StanceEval] = field(default_factory=list)
    outside: int = 0  # detections not in any true stance
    runs: list[tuple[LegData, ReplayResult, list[StanceEval]]] = field(default_factory=list)


def evaluate_leg(
    bag: str, leg: LegData, r: ReplayResult, slip_distance: float, normal_distance: float,
    min_duration: float = 0.03,
) -> tuple[list[StanceEval], int]:
    """Match the detections of one leg replay to its true stances."""
    tr = leg.truth
    hs_true = sorted(t for k, t in tr.events if k == HEEL_STRIKE)
    onsets = sorted(t for k, t in tr.events if k == SLIP_ONSET)
    out: list[StanceEval] = []
    for i, hs in enumerate(hs_true):
        nxt = hs_true[i + 1] if i + 1 < len(hs_true) else math.inf
        end = min(hs + 0.4, nxt)
        # gait_sim's slip list: a slip is a sustained slide (not an impact skid)
        near = [sl for sl in tr.slips if hs - 0.01 <= sl.get("onset", -1.0) < end]
        sustained = [sl for sl in near if sl.get("end", 0.0) - sl["onset"] >= min_duration
                     and abs(sl.get("distance", 0.0)) >= slip_distance]
        if tr.slips or not tr.t.size:
            max_slip = max((abs(sl.get("distance", 0.0)) for sl in sustained), default=0.0)
            is_slip = bool(sustained)
            is_normal = not any(sl.get("end", 0.0) - sl["onset"] >= min_duration
                                and abs(sl.get("distance", 0.0)) >= normal_distance
                                for sl in near)
        else:  # no slip list: from the x_s ground truth
            m = (tr.t >= hs) & (tr.t <= end) & (tr.in_contact > 0)
            max_slip = float(np.max(np.abs(tr.x_s[m]))) if m.any() else 0.0
            is_slip, is_normal = max_slip >= slip_distance, max_slip < normal_distance
        ons = sorted(sl["onset"] for sl in (sustained or near))
        if not ons:
            ons = [t for t in onsets if hs - 1e-3 <= t < end]
        patch = any(sl.get("mu_dynamic", 1.0) < 0.5 for sl in sustained)
        after = math.isfinite(tr.patch_onset) and hs > tr.patch_onset - 0.01 and not patch
        out.append(StanceEval(bag, leg.side, hs, is_slip and not after, is_normal and not after,
                              max_slip, ons[0] if ons else math.nan, patch, after))
    outside = 0
    for det_hs, det_t in r.detections:
        cands = [s for s in out if s.hs - 0.03 <= det_t <= s.hs + 0.45]
        if not cands:
            outside += 1
            continue
        s = min(cands, key=lambda c: abs(c.hs - det_hs))
        if math.isnan(s.detection):
            s.detection = det_t
    # EKF x_s error over the first 100 ms after the true heel strike of each slip
    for s in out:
        if not s.is_slip:
            continue
        m = (r.t >= s.hs) & (r.t <= s.hs + 0.1) & (r.ekf_active > 0)
        if m.sum() < 5:
            continue
        truth = np.interp(r.t[m], tr.t, tr.x_s)
        err = r.x_s[m] - truth
        s.xs_rms_100ms = float(np.sqrt(np.mean(err**2)))
        s.xs_err_max_100ms = float(np.max(np.abs(err)))
    return out, outside


def _dist(name: str, v: list[float], unit: str, scale: float = 1.0) -> str:
    a = np.array([x for x in v if math.isfinite(x)]) * scale
    if len(a) == 0:
        return f"{name}: none"
    p50, p90 = np.percentile(a, [50, 90])
    return (f"{name}: n={len(a)} median {p50:.1f} p90 {p90:.1f} max {a.max():.1f} "
            f"min {a.min():.1f} {unit}")


def report(tot: Totals, title: str) -> None:
    """Print the figures of the issue's "Must show" list."""
    st = tot.stances
    slips = [s for s in st if s.is_slip]
    normal = [s for s in st if s.is_normal]
    found = [s for s in slips if math.isfinite(s.detection)]
    false = [s for s in normal if math.isfinite(s.detection)]
    print(f"== {title}")
    patch = [s for s in slips if s.patch]
    after = [s for s in st if s.after_patch]
    n_patch = sum(math.isfinite(s.detection) for s in patch)
    print(f"slips detected: {len(found)}/{len(slips)} ({n_patch}"
          f"/{len(patch)} on the patch)   false detections: {len(false)} in {len(normal)} normal "
          f"stances, {tot.outside} outside any stance")
    print(f"  not scored: {len(after)} reaction stances after a patch slip "
          f"({sum(math.isfinite(s.detection) for s in after)} flagged), "
          f"{len(st) - len(slips) - len(normal) - len(after)} ambiguous")
    print("  " + _dist("latency after true heel strike",
                       [s.detection - s.hs for s in found], "ms", 1e3))
    print("  " + _dist("latency after true slip onset",
                       [s.detection - s.onset for s in found], "ms", 1e3))
    print("  " + _dist("x_s RMS error, first 100 ms", [s.xs_rms_100ms for s in slips], "mm",
                       1e3))
    print("  " + _dist("x_s max error, first 100 ms", [s.xs_err_max_100ms for s in slips],
                       "mm", 1e3))
    pooled = [s.xs_rms_100ms for s in slips if math.isfinite(s.xs_rms_100ms)]
    if pooled:
        rms = 1e3 * math.sqrt(float(np.mean(np.square(pooled))))
        print(f"  x_s RMS error pooled over slips: {rms:.1f} mm")
    missed = [s for s in slips if not math.isfinite(s.detection)]
    for s in missed[:10]:
        print(f"  missed: {s.bag} {s.side} hs {s.hs:.3f} s, slip {s.max_slip * 1e3:.0f} mm")
    for s in false[:10]:
        print(f"  false: {s.bag} {s.side} hs {s.hs:.3f} s, detected {s.detection:.3f} s, "
              f"true |x_s| {s.max_slip * 1e3:.1f} mm")


def plots(tot: Totals, out_dir: Path, thr: float) -> None:
    """Figs. 5.5 (EKF vs truth), 5.8 (S_I profiles) and 5.10 (distance and detection time)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    slips = [(leg, r, s) for leg, r, sts in tot.runs for s in sts
             if s.is_slip and s.patch and math.isfinite(s.detection)]
    if slips:
        # a typical case: the detected patch slip of median distance
        slips.sort(key=lambda x: x[2].max_slip)
        leg, r, s = slips[len(slips) // 2]
        m = (r.t >= s.hs - 0.05) & (r.t <= s.hs + 0.45)
        tt = r.t[m] - s.hs
        fig, ax = plt.subplots(3, 1, figsize=(6, 7), sharex=True)
        mt = (leg.truth.t >= s.hs - 0.05) & (leg.truth.t <= s.hs + 0.45)
        ax[0].plot(leg.truth.t[mt] - s.hs, leg.truth.x_s[mt], "k-", label="ground truth")
        ax[0].plot(tt, r.x_s[m], "r--", label="EKF")
        ax[0].set_ylabel("x_s [m]")
        ax[0].legend()
        ax[1].plot(tt, np.degrees(r.q1[m]), "r--")
        ax[1].set_ylabel("q1 [deg]")
        ax[2].plot(tt, np.degrees(r.q2[m]), "r--")
        ax[2].set_ylabel("q2 [deg]")
        ax[2].set_xlabel("time since heel strike [s]")
        fig.suptitle(f"Fig. 5.5 analogue: {s.bag} {s.side}")
        fig.tight_layout()
        fig.savefig(out_dir / "slip_detection_fig5_5.png", dpi=100)
        plt.close(fig)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for k, (want, label) in enumerate(((False, "normal walking"), (True, "walking with slip"))):
        for _leg, r, sts in tot.runs:
            for s in sts:
                if (s.is_slip if want else s.is_normal):
                    # S_I inside the detector's stance window, as the test sees it
                    m = (r.t >= s.hs - 0.01) & (r.t <= s.hs + 0.6) & (r.in_stance > 0)
                    ax[k].plot(r.t[m] - s.hs, np.clip(r.slip_indicator[m], -2.0, 10.0), ".",
                               ms=1.0)
        ax[k].axhline(thr, color="k", ls=":")
        ax[k].set_title(f"Fig. 5.8 analogue: {label}")
        ax[k].set_xlabel("time since heel strike [s]")
    ax[0].set_ylabel("S_I in the stance window [m/s^2] (clipped to -2..10)")
    fig.tight_layout()
    fig.savefig(out_dir / "slip_detection_fig5_8.png", dpi=100)
    plt.close(fig)
    found = [s for _, _, sts in tot.runs for s in sts if s.is_slip]
    if found:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        idx = np.arange(len(found))
        det = np.array([(s.detection - s.hs) * 1e3 for s in found])
        ax[0].bar(idx, [s.max_slip * 1e3 for s in found])
        ax[0].set_ylabel("true slip distance within 400 ms [mm]")
        ax[1].bar(idx, np.nan_to_num(det, nan=0.0))
        ax[1].axhline(90.0, color="k", ls=":")
        ax[1].set_ylabel("detection time after heel strike [ms] (0 = missed)")
        for a in ax:
            a.set_xlabel("slip #")
        fig.suptitle("Fig. 5.10 analogue")
        fig.tight_layout()
        fig.savefig(out_dir / "slip_detection_fig5_10.png", dpi=100)
        plt.close(fig)
    print(f"figures written to {out_dir}")


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("bags", nargs="*", help="bags or directories (default: bags/)")
    ap.add_argument("--params-file", action="append", default=None)
    ap.add_argument("--mounting", default=str(ROOT / "config/imu_ingest.yaml"))
    ap.add_argument("--slip-distance", type=float, default=0.02, help="[m]")
    ap.add_argument("--normal-distance", type=float, default=0.005, help="[m]")
    ap.add_argument("--min-duration", type=float, default=0.03, help="[s] of a slide")
    ap.add_argument("--plots", default=None, help="directory for the figures")
    ap.add_argument("--calibrate", nargs="+", default=None,
                    help="normal-walking bags or dirs: derive gamma (and S_s) from them first")
    ap.add_argument("--rule", choices=["seed", "envelope"], default="envelope",
                    help="calibration rule for --calibrate")
    ap.add_argument("--quiet", action="store_true", help="pooled figures only")
    args = ap.parse_args(argv)
    params = args.params_file or [str(ROOT / "config/subject.yaml"),
                                  str(ROOT / "config/slip_detector.yaml")]
    paths: list[Path] = []
    for b in args.bags or [str(ROOT / "bags")]:
        p = Path(b)
        paths += sorted(p.rglob("*.mcap")) if p.is_dir() else [p]
    if not paths:
        print("bench_slip_detection_eval: no bags found (generate them with gait_sim)")
        return 0
    values = load_params_files(params)
    if args.calibrate:
        cal_paths: list[Path] = []
        for b in args.calibrate:
            p = Path(b)
            cal_paths += sorted(p.rglob("*.mcap")) if p.is_dir() else [p]
        runs = []
        for path in cal_paths:
            for side in ("left", "right"):
                leg = load_leg(path, side, args.mounting)
                values["sample_rate_hz"] = sample_rate(leg.data)
                runs.append(replay(DetectorConfig.from_values(values), leg.data))
        cfg0 = DetectorConfig.from_values(values)
        if args.rule == "seed":
            cal = calibrate(runs)
        else:
            cal = calibrate_envelope(runs, cfg0.indicator.slip_threshold, cfg0.indicator.beta,
                                     blanking=cfg0.indicator.blanking_time)
        values["indicator.gamma_deg_s2"] = cal.gamma_deg_s2
        values["indicator.slip_threshold"] = cal.slip_threshold
        print(f"calibrated ({args.rule} rule) on {len(cal_paths)} bags, {cal.n_stances} stances: "
              f"gamma = {cal.gamma_deg_s2:.1f} deg/s^2, S_s = {cal.slip_threshold:.3f} m/s^2")
    tot = Totals()
    for path in paths:
        per_bag = Totals()
        for side in ("left", "right"):
            try:
                leg = load_leg(path, side, args.mounting)
            except ValueError as err:
                print(f"skip {path.name} {side}: {err}")
                continue
            values["sample_rate_hz"] = sample_rate(leg.data)
            r = replay(DetectorConfig.from_values(values), leg.data)
            sts, outside = evaluate_leg(path.name, leg, r, args.slip_distance,
                                        args.normal_distance, args.min_duration)
            for t_ in (per_bag, tot):
                t_.stances += sts
                t_.outside += outside
            tot.runs.append((leg, r, sts))
        if not args.quiet:
            report(per_bag, f"{path.name}")
    report(tot, f"all {len(paths)} bags")
    if args.plots:
        plots(tot, Path(args.plots), float(values.get("indicator.slip_threshold", 1.57)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
