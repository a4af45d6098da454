"""gait_sim gait and slip figures: double stance, joint-angle RMS against the Fukuchi et al.
(2018) reference, vertical GRF, required COF, heel-strike skid and impact on the dry floor,
and the benchmark slips (x_s, peak ẋ_s, outcome).

Run: python bench/bench_gait_sim_gait.py [--duration 10] [--workers 2] [--speeds 1.0,1.2,1.5]
    [--gait NAME=VALUE ...]   (GaitParams overrides, e.g. the double-stance weight-transfer
    law of docs/gait_sim.md, "Double stance", session 6)
"""

from __future__ import annotations

import argparse
import itertools
import math
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from gait_sim.core.gait_reference import GaitReference
from gait_sim.core.ground_truth import HEEL_STRIKE, TOE_OFF
from gait_sim.core.trial import SlipConfig, Trial, TrialConfig

BW = 75.0 * 9.81


def normal_walk(speed: float, duration: float,
                gait: dict[str, float] | None = None) -> dict[str, Any]:
    tr = Trial(TrialConfig(duration=duration, rate=1000.0, speed=speed, noisy=False,
                           gait=dict(gait or {})))
    t, ja, fz, fx, inc = [], [], [], [], []
    feet: dict[str, list[tuple[float, ...]]] = {"left": [], "right": []}
    hs: list[float] = []
    to: list[float] = []
    hs_r: list[float] = []
    to_r: list[float] = []
    for fr in tr.run():
        t.append(fr.t)
        ja.append(fr.joint_angles[:3])
        f = fr.feet["left"]
        fz.append(f.normal_force)
        fx.append(f.friction_force)
        inc.append([fr.feet[s].in_contact for s in ("left", "right")])
        for side, rows in feet.items():
            g = fr.feet[side]
            rows.append((fr.t, float(g.in_contact), g.normal_force, g.xdot_s, g.x_s))
        for e in fr.events:
            if e.side == "left" and e.kind == HEEL_STRIKE:
                hs.append(e.t)
            if e.side == "left" and e.kind == TOE_OFF:
                to.append(e.t)
            if e.side == "right" and e.kind == HEEL_STRIKE:
                hs_r.append(e.t)
            if e.side == "right" and e.kind == TOE_OFF:
                to_r.append(e.t)
    ta = np.array(t)
    ja_a = np.degrees(np.array(ja))
    fz_a, fx_a = np.array(fz), np.array(fx)
    inc_a = np.array(inc)
    steady = [h for h in hs if h > 3.0]
    strides = list(itertools.pairwise(steady))
    ref = GaitReference.load()
    grid = np.linspace(0.0, 1.0, 101, endpoint=False)
    curves = []
    for a, b in strides:
        m = (ta >= a) & (ta < b)
        ph = (ta[m] - a) / (b - a)
        curves.append([np.interp(grid, ph, ja_a[m, k]) for k in range(3)])
    mean = np.mean(np.array(curves), axis=0)
    refc = np.degrees(np.array([[-ref.exact("thigh", p)[0] for p in grid],
                                [ref.exact("knee", p)[0] for p in grid],
                                [ref.exact("ankle", p)[0] for p in grid]]))
    rms = np.sqrt(np.mean((mean - refc) ** 2, axis=1))
    m = ta > 3.0
    ds = float(np.mean(inc_a[m, 0] & inc_a[m, 1]))
    stance = []
    peaks1, peaks2, valley, rcof = [], [], [], []
    # RCOF by gait phase (Perry & Burnfield 2010): single support = opposite toe-off to
    # opposite heel strike; mid-stance = opposite toe-off to 30 % of the cycle (the COM over
    # the forefoot), terminal stance = 30 % of the cycle to the opposite heel strike
    rcof_ss: list[float] = []
    rcof_ms: list[float] = []
    rcof_ts: list[float] = []
    for a, b in strides:
        off = [x for x in to if a < x < b]
        if not off:
            continue
        stance.append((off[0] - a) / (b - a))
        sm = (ta >= a) & (ta < off[0])
        st = ta[sm]
        load = fz_a[sm] / BW
        rel = (st - a) / (off[0] - a)
        peaks1.append(float(load[(rel > 0.1) & (rel < 0.4)].max()))
        peaks2.append(float(load[(rel > 0.6) & (rel < 0.95)].max()))
        valley.append(float(load[(rel > 0.35) & (rel < 0.65)].min()))
        mid = (rel > 0.2) & (rel < 0.8)
        ratio = np.abs(fx_a[sm]) / np.maximum(fz_a[sm], 1.0)
        rcof.append(float(np.max(ratio[mid])))
        o_to = [x for x in to_r if a < x < off[0]]
        o_hs = [x for x in hs_r if o_to and o_to[0] < x < off[0]]
        if o_to and o_hs:
            t30 = a + 0.3 * (b - a)
            for out, lo, hi in ((rcof_ss, o_to[0], o_hs[0]), (rcof_ms, o_to[0], t30),
                                (rcof_ts, t30, o_hs[0])):
                w = (st >= lo) & (st <= hi)
                if w.any():
                    out.append(float(np.max(ratio[w])))
    hs_stats = heel_strikes(feet)
    return {"speed": speed, "mean_speed": tr.summary.mean_speed, "ds": ds, **hs_stats,
            "stance": float(np.mean(stance)), "rms": rms, "range": (mean.min(1), mean.max(1)),
            "peak1": float(np.mean(peaks1)), "peak2": float(np.mean(peaks2)),
            "valley": float(np.mean(valley)), "rcof_mid": float(np.max(rcof)),
            "rcof_ss": max(rcof_ss, default=math.nan), "rcof_ms": max(rcof_ms, default=math.nan),
            "rcof_ts": max(rcof_ts, default=math.nan),
            "stride": float(np.mean([b - a for a, b in strides])), "fell": tr.summary.fell,
            "slips": len(tr.summary.slips)}


def heel_strikes(feet: dict[str, list[tuple[float, ...]]]) -> dict[str, float]:
    """Heel-strike figures over both feet's touch-downs after 3 s (dry floor).

    Per touch-down (ground-truth contact on): skid = max |x_s| and peak |ẋ_s| over the first
    50 ms, ẋ_s at contact, the largest vertical GRF within 10 ms, the first GRF peak (largest
    over the first 45 % of stance) and its time, and the lowest GRF over 3-30 % of stance.
    """
    skid, peak_v, v0, f10, p1, p1_at, dip, dip_at = ([] for _ in range(8))
    short = 0
    for rows in feet.values():
        a = np.array(rows)
        tt, on, fn, xd, xs = a[:, 0], a[:, 1] > 0.5, a[:, 2] / BW, a[:, 3], a[:, 4]
        starts = np.flatnonzero(on[1:] & ~on[:-1]) + 1
        ends = np.flatnonzero(~on[1:] & on[:-1]) + 1
        for k in starts:
            later = ends[ends > k]
            if tt[k] >= 3.0 and len(later) and later[0] - k < 60:
                short += 1      # a scuff (a swing toe touching the floor), not a stance
            if tt[k] < 3.0 or not len(later) or later[0] - k < 100:
                continue
            e = int(later[0])
            rel = (tt[k:e] - tt[k]) / (tt[e] - tt[k])
            load = fn[k:e]
            skid.append(float(np.max(np.abs(xs[k:k + 50]))))
            peak_v.append(float(np.max(np.abs(xd[k:k + 50]))))
            v0.append(float(xd[k]))
            f10.append(float(load[:10].max()))
            j = int(np.argmax(np.where(rel < 0.45, load, -1.0)))
            p1.append(float(load[j]))
            p1_at.append(float(rel[j]))
            m = (rel > 0.03) & (rel < 0.3)
            jj = int(np.argmin(np.where(m, load, np.inf)))
            dip.append(float(load[jj]))
            dip_at.append(float(rel[jj]))
    def mean(x: list[float]) -> float:
        return float(np.mean(x)) if x else math.nan

    return {"n_hs": float(len(skid)), "skid": mean(skid),
            "skid_max": max(skid) if skid else math.nan, "peak_v": mean(peak_v),
            "peak_v_max": max(peak_v) if peak_v else math.nan, "v0": mean(v0),
            "f10": mean(f10), "p1": mean(p1), "p1_at": mean(p1_at), "dip": mean(dip),
            "dip_at": mean(dip_at), "dip_min": min(dip) if dip else math.nan,
            "v0_min": min(v0) if v0 else math.nan, "v0_max": max(v0) if v0 else math.nan,
            "short": float(short)}


def slip_trial(args: tuple[float, float, float, str, dict[str, float]]) -> dict[str, Any]:
    mu_d, length, delay, side, gait = args
    mu_s = {0.05: 0.08, 0.1: 0.55}[mu_d]
    cfg = TrialConfig(duration=8.0, rate=1000.0, noisy=False, reaction_delay=delay,
                      gait=dict(gait),
                      slip=SlipConfig(side=side, step=3, mu_static=mu_s, mu_dynamic=mu_d,
                                      length=length))
    tr = Trial(cfg)
    hs_t = -1.0
    first: dict[str, Any] = {}
    acc_ok = False
    vel: list[tuple[float, float]] = []
    for fr in tr.run():
        for e in fr.events:
            if e.side == side and e.kind == HEEL_STRIKE and tr.summary.patch is not None \
                    and hs_t < 0.0:
                hs_t = e.t
        if hs_t >= 0.0 and fr.t - hs_t <= 0.15:
            vel.append((fr.t - hs_t, fr.feet[side].xdot_s))
    s = tr.summary
    if s.slips:
        first = min(s.slips, key=lambda x: float(x["onset"]))
    v = np.array(vel) if vel else np.zeros((0, 2))
    if len(v):
        w = (v[:, 0] >= 0.02) & (v[:, 0] <= 0.1)
        acc_ok = bool(np.all(np.diff(v[w, 1]) > -0.05)) and float(v[w, 1][-1]) > float(
            v[w, 1][0])
    return {"mu": mu_d, "length": length, "delay": delay, "side": side,
            "outcome": s.outcome, "x_s": float(first.get("distance", math.nan)),
            "peak": float(first.get("peak_speed", math.nan)),
            "onset_after_hs": float(first.get("onset", math.nan)) - hs_t,
            "accelerating_20_100ms": acc_ok}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--speeds", default="1.0,1.2,1.5", help="comma-separated [m/s]")
    ap.add_argument("--gait", action="append", default=[], metavar="NAME=VALUE",
                    help="GaitParams override (repeatable)")
    ap.add_argument("--no-slips", action="store_true", help="normal walking only")
    a = ap.parse_args()
    gait = {}
    for item in a.gait:
        name, _, value = item.partition("=")
        gait[name.strip()] = float(value)
    if gait:
        print("GaitParams overrides:", " ".join(f"{k}={v:g}" for k, v in gait.items()))
    speeds = [float(x) for x in a.speeds.split(",")]
    jobs = [(0.05, 0.3, 0.2, "left"), (0.05, 0.6, 0.2, "left"), (0.1, 0.3, 0.2, "right"),
            (0.1, 0.4, 0.15, "left"), (0.1, 0.4, 0.3, "left"), (0.05, 0.8, 0.2, "right")]
    with ProcessPoolExecutor(a.workers) as ex:
        walks = list(ex.map(normal_walk, speeds, [a.duration] * len(speeds),
                            [gait] * len(speeds)))
        slips = [] if a.no_slips else list(ex.map(slip_trial,
                                                  [(*j, gait) for j in jobs]))
    print("normal walking (left leg, steady strides after 3 s):")
    for r in walks:
        print(f"  v_cmd {r['speed']:.1f} m/s: mean speed {r['mean_speed']:.2f} m/s, stride "
              f"{r['stride']:.3f} s, stance {100 * r['stance']:.1f} %, double stance "
              f"{100 * r['ds']:.1f} %, fell={r['fell']}, slips={r['slips']}")
        print(f"    joint-angle RMS vs Fukuchi (hip, knee, ankle): "
              f"{r['rms'][0]:.1f}, {r['rms'][1]:.1f}, {r['rms'][2]:.1f} deg; ranges "
              + ", ".join(f"{lo:.0f}..{hi:.0f}" for lo, hi in zip(*r["range"], strict=True)))
        print(f"    vertical GRF peaks {r['peak1']:.2f} / {r['peak2']:.2f} BW, valley "
              f"{r['valley']:.2f} BW; max RCOF 20-80 % stance {r['rcof_mid']:.3f}, single "
              f"support {r['rcof_ss']:.3f} (mid-stance {r['rcof_ms']:.3f}, terminal stance "
              f"{r['rcof_ts']:.3f})")
        print(f"    heel strikes (n={r['n_hs']:.0f}, both feet): skid {1000 * r['skid']:.1f} mm "
              f"(max {1000 * r['skid_max']:.1f}), peak |xdot_s| {r['peak_v']:.2f} m/s (max "
              f"{r['peak_v_max']:.2f}), xdot_s at contact {r['v0']:+.2f} m/s; GRF max in "
              f"10 ms {r['f10']:.2f} BW, first peak {r['p1']:.2f} BW at "
              f"{100 * r['p1_at']:.0f} % stance, min 3-30 % {r['dip']:.2f} BW at "
              f"{100 * r['dip_at']:.0f} % (worst touch-down {r['dip_min']:.2f} BW); "
              f"xdot_s at contact {r['v0_min']:+.2f}..{r['v0_max']:+.2f} m/s; "
              f"{r['short']:.0f} contacts < 60 ms")
    print("slips (patch under the 3rd heel strike of the side, 1.2 m/s):")
    for s in slips:
        print(f"  mu_d {s['mu']:.2f} patch {s['length']:.1f} m delay {s['delay']:.2f} s "
              f"{s['side']:5s}: x_s {s['x_s']:.3f} m, peak xdot_s {s['peak']:.2f} m/s, onset "
              f"{1000 * s['onset_after_hs']:.0f} ms after HS, heel accelerating 20-100 ms: "
              f"{s['accelerating_20_100ms']}, outcome {s['outcome']}")


if __name__ == "__main__":
    main()
