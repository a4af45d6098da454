"""gait_sim: can a recovered slip follow ch. 6.5's S1 -> S3 -> S4 -> S2 -> S1? (issue 3, session 5)

Prints the figures of docs/gait_sim.md "Phase sequences":

1. The required COF (|F_x| / F_n of the leading foot) on the dry floor against the time
   after its heel strike, with the trailing (other) foot's toe-off: when does the loading
   peak come, before or after the trailing toe-off?
2. Slip onsets on uniform patches (μ_s / μ_d grid): onset after the heel strike against the
   trailing toe-off, and the ground-truth phase when the slip is confirmed.
3. The trial of bags/slip_mu0.13_recovered_s3s4s2_left_100hz.mcap (0.88 m/s, soapy patch
   μ_s 0.55 / μ_d 0.13, 0.45 m, step_kp_hip 300; before session 7: 1.0 m/s, μ_d 0.1,
   step_kp_hip 225) and the same with the default step gain (900):
   ground-truth phase timeline next to the physical events (slide stop, step load, flight).

Run: python bench/bench_gait_sim_phase_sequence.py [--quick]   (~20 s CPU; --quick ~6 s)
"""

from __future__ import annotations

import argparse
import resource
import time
from typing import Any

import numpy as np
from gait_sim.core.ground_truth import HEEL_STRIKE, TOE_OFF
from gait_sim.core.trial import SlipConfig, Trial, TrialConfig

PHASE = {0: "?", 1: "S1", 2: "S2", 3: "S3", 4: "S4", 5: "FALL"}


def rcof_profile(speed: float) -> dict[str, float]:
    """Mean loading-response RCOF peak and trailing toe-off of the steady stances (after 3 s)."""
    tr = Trial(TrialConfig(speed=speed, rate=1000.0, duration=7.0, noisy=False, seed=1))
    frames = list(tr.run())
    t = np.array([f.t for f in frames])
    events = sorted((e.t, e.side, e.kind) for f in frames for e in f.events)
    peaks, at, tos, dips = [], [], [], []
    for side, other in (("left", "right"), ("right", "left")):
        fn = np.array([f.feet[side].normal_force for f in frames])
        fx = np.array([f.feet[side].friction_force for f in frames])
        for h in (e[0] for e in events if e[1] == side and e[2] == HEEL_STRIKE and e[0] > 3.0):
            to = [e[0] for e in events if e[1] == other and e[2] == TOE_OFF and e[0] > h]
            i0 = int(np.searchsorted(t, h))
            if not to or i0 + 300 > len(t):
                continue
            # skip the first 10 ms (touch-down transient at a few tens of N)
            seg = slice(i0 + 10, i0 + 300)
            r = np.where(fn[seg] > 100.0, np.abs(fx[seg]) / np.maximum(fn[seg], 1.0), 0.0)
            k = int(np.argmax(r))
            peaks.append(float(r[k]))
            at.append(10.0 + k)
            tos.append(1000.0 * (to[0] - h))
            j = int(np.searchsorted(t, to[0]))
            dips.append(float(abs(fx[j]) / max(fn[j], 1.0)))
    return {"peak": float(np.mean(peaks)), "peak_ms": float(np.mean(at)),
            "to_ms": float(np.mean(tos)), "rcof_at_to": float(np.mean(dips)),
            "stances": float(len(peaks))}


def slip_trial(speed: float, mu_s: float, mu_d: float, length: float,
               rate: float = 100.0, gait: dict[str, float] | None = None) -> dict[str, Any]:
    """One left-foot slip trial (patch under the heel strike after the 2nd left toe-off)."""
    cfg = TrialConfig(speed=speed, rate=rate, duration=8.0, noisy=False, seed=1,
                      post_slip_duration=0.8, gait=gait or {},
                      slip=SlipConfig(side="left", step=2, mu_static=mu_s, mu_dynamic=mu_d,
                                      length=length))
    tr = Trial(cfg)
    frames = list(tr.run())
    out: dict[str, Any] = {"outcome": tr.summary.outcome, "frames": frames}
    slips = sorted(tr.summary.slips, key=lambda s: float(s["onset"]))
    if not slips:
        return out
    first = slips[0]
    events = sorted((e.t, e.side, e.kind) for f in frames for e in f.events)
    onset = float(first["onset"])
    side = str(first["side"])
    other = "right" if side == "left" else "left"
    hs = max(e[0] for e in events if e[1] == side and e[2] == HEEL_STRIKE and e[0] <= onset + 1e-9)
    to = min((e[0] for e in events if e[1] == other and e[2] == TOE_OFF and e[0] > hs),
             default=float("nan"))
    flagged = next((f for f in frames if f.t >= onset and f.feet[side].slipping), None)
    out.update(hs=hs, onset=onset, to=to, side=side, other=other, slip=first, events=events,
               flagged_phase=PHASE[flagged.phase] if flagged else "-",
               flagged_t=flagged.t if flagged else float("nan"))
    return out


def timeline(r: dict[str, Any]) -> None:
    """Print the phase timeline of a slip trial next to its physical events."""
    hs, frames, side, other = r["hs"], r["frames"], r["side"], r["other"]
    seq: list[tuple[float, int]] = []
    for f in frames:
        if hs - 0.01 <= f.t <= hs + 0.6 and (not seq or seq[-1][1] != f.phase):
            seq.append((f.t, f.phase))
    print("  phases (ms after the heel strike on the patch): "
          + " ".join(f"{PHASE[p]}@{1000 * (t - hs):.0f}" for t, p in seq))
    ms = lambda t: 1000.0 * (t - hs)  # noqa: E731
    print(f"  onset {ms(r['onset']):.0f} ms, trailing toe-off {ms(r['to']):.0f} ms, "
          f"first slide {float(r['slip']['distance']):.3f} m, outcome {r['outcome']}")
    flight = next((f.t for f in frames if hs + 0.005 <= f.t <= hs + 0.6
                   and not f.feet[side].in_contact), None)
    print("  slipped foot " + (f"leaves the floor at {ms(flight):.0f} ms" if flight else
                               "stays on the floor through the first 600 ms"))
    touch = next(f for f in frames if f.t > r["to"] + 0.02 and f.feet[other].in_contact)
    both = [f for f in frames if touch.t <= f.t < hs + 0.6 and f.feet[other].normal_force > 300
            and abs(f.feet[side].xdot_s) > 0.3]
    print(f"  the other foot touches down at {ms(touch.t):.0f} ms at "
          f"{touch.feet[other].xdot_s:.2f} m/s; {len(both)} ms with it loaded (> 300 N) "
          f"while the slipped foot still slides (> 0.3 m/s)")
    stop = next((f for f in frames if f.t > touch.t and all(
        f.feet[s].in_contact and abs(f.feet[s].xdot_s) < 0.05 for s in (side, other))), None)
    if stop is not None:
        print(f"  both feet down and at rest (< 0.05 m/s) from {ms(stop.t):.0f} ms; "
              f"slipped x_s {stop.feet[side].x_s:.3f} m")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer speeds and patches")
    a = ap.parse_args()
    c0, w0 = time.process_time(), time.perf_counter()

    print("1) dry floor, leading foot: loading-response RCOF peak vs the trailing toe-off")
    print("| v [m/s] | RCOF peak (10-300 ms) | at [ms after HS] | trailing toe-off [ms] "
          "| RCOF at the toe-off | stances |")
    print("| --- | --- | --- | --- | --- | --- |")
    for v in ((1.0, 1.2) if a.quick else (1.0, 1.2, 1.5)):
        p = rcof_profile(v)
        print(f"| {v} | {p['peak']:.3f} | {p['peak_ms']:.0f} | {p['to_ms']:.0f} "
              f"| {p['rcof_at_to']:.3f} | {p['stances']:.0f} |")

    print("\n2) uniform patch (0.6 m): slip onset vs the trailing toe-off")
    print("| v | μ_s / μ_d | outcome | onset - HS [ms] | trailing TO - HS [ms] "
          "| phase when confirmed | slide [m] |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    grid = [(1.0, ms, md) for ms in (0.3, 0.55, 0.65) for md in (0.05, 0.07, 0.1, 0.2)]
    grid += [(1.2, 0.3, 0.2), (1.2, 0.55, 0.1)]
    if a.quick:
        grid = [(1.0, 0.3, 0.2), (1.0, 0.55, 0.07), (1.0, 0.55, 0.1), (1.2, 0.55, 0.1)]
    for v, ms, md in grid:
        r = slip_trial(v, ms, md, 0.6)
        if "onset" not in r:
            print(f"| {v} | {ms} / {md} | {r['outcome']} | - | - | - | - |")
            continue
        print(f"| {v} | {ms} / {md} | {r['outcome']} | {1000 * (r['onset'] - r['hs']):.0f} "
              f"| {1000 * (r['to'] - r['hs']):.0f} | {r['flagged_phase']} "
              f"({1000 * (r['flagged_t'] - r['hs']):.0f} ms) "
              f"| {float(r['slip']['distance']):.3f} |")

    for kp in (300.0, None):
        label = f"step_kp_hip {kp:.0f}" if kp else "default step_kp_hip (900)"
        print(f"\n3) 0.88 m/s, μ_s 0.55 / μ_d 0.13, patch 0.45 m, delay 0.2 s, {label} "
              "(1 kHz truth)")
        timeline(slip_trial(0.88, 0.55, 0.13, 0.45, rate=1000.0,
                            gait={"step_kp_hip": kp} if kp else None))
    ru = resource.getrusage(resource.RUSAGE_SELF)
    with open("/proc/loadavg") as fh:
        load = fh.read().split()[0]
    print(f"\nCPU {time.process_time() - c0:.1f} s, wall {time.perf_counter() - w0:.1f} s, "
          f"max RSS {ru.ru_maxrss / 1024:.0f} MB, load {load}")


if __name__ == "__main__":
    main()
