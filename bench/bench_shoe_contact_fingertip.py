"""Fingertip experiment of seed ch. 3.4 with the LuGre/beam network (Fig. 3.5, 3.6, 3.8).

Prints the stick-slip amplitude and period in the transient and steady regimes against the
seed's measured 6.5 N / 0.145 s and 8 N / 0.175 s, the order in which the rings of the
patch reach kinetic friction during the first loading (Fig. 3.6: outer ring first), and the
centre-line friction profile shape (Fig. 3.8: double peak while partially slipping, central
peak once sliding). Plots go to --out (default /tmp/shoe_contact_bench).

    python bench/bench_shoe_contact_fingertip.py [--duration 6] [--v-s 0.002] [--out DIR]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
from pathlib import Path

import numpy as np
from shoe_contact.core.fingertip import (
    FingertipSetup,
    is_double_peak,
    run_fingertip,
    stick_slip_cycles,
)

SEED = {"transient": (6.5, 0.145), "steady": (8.0, 0.175)}


def _pct(a: float, b: float) -> str:
    return f"{100.0 * (a - b) / b:+.0f} %"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=6.0,
                    help="[s] simulated sliding time (the issue-5 numbers used 20)")
    ap.add_argument("--v-s", type=float, default=None, help="Stribeck velocity [m/s]")
    ap.add_argument("--fast-step-factor", type=float, default=None)
    ap.add_argument("--h-max", type=float, default=None, help="[s] step while sticking")
    ap.add_argument("--youngs-modulus", type=float, default=None, help="[Pa] E of the rubber")
    ap.add_argument("--out", type=Path, default=Path("/tmp/shoe_contact_bench"))
    args = ap.parse_args()
    setup = FingertipSetup()
    if args.v_s is not None:
        setup.v_s = args.v_s
    if args.fast_step_factor is not None:
        setup.fast_step_factor = args.fast_step_factor
    if args.h_max is not None:
        setup.h_max = args.h_max
    if args.youngs_modulus is not None:
        setup.youngs_modulus = args.youngs_modulus
    run = run_fingertip(setup, args.duration, sample=0.01, profile_every=0.02)
    print(f"fingertip: {run.x.size} beams (a = {setup.beam_side * 1e3:.0f} mm, r = "
          f"{setup.contact_radius * 1e3:.0f} mm), F_z = {setup.normal_force:.0f} N, "
          f"s_dot = {setup.sliding_velocity * 1e3:.2f} mm/s, v_s = {setup.v_s} m/s, "
          f"sigma2 = {setup.sigma2_total} N s/m, E = {setup.youngs_modulus:.0e} Pa, "
          f"h_max = {setup.h_max:g} s, fast step factor {setup.fast_step_factor:g}")
    print(f"  simulated {args.duration:.1f} s in {run.cpu_seconds:.2f} s CPU "
          f"({args.duration / run.cpu_seconds:.1f}x real time, {run.steps} steps)")
    cyc = stick_slip_cycles(run.t, run.friction, min_drop=0.5)
    n = cyc.amplitudes.size
    print(f"  peak friction {run.friction.max():.2f} N (mu_S F_z = "
          f"{setup.mu_s * setup.normal_force:.1f} N), {n} stick-slip cycles")
    if n >= 6:
        first = cyc.peak_times[0]
        regimes = {"transient": slice(0, 3), "steady": slice(n - 3, n)}
        for name, sl in regimes.items():
            amp = float(np.median(cyc.amplitudes[sl]))
            per = float(np.median(cyc.periods[sl]))
            sa, sp = SEED[name]
            t0, t1 = cyc.peak_times[sl][0], cyc.peak_times[sl][-1]
            print(f"  {name:9s} (t = {t0:5.2f}-{t1:5.2f} s): amplitude {amp:5.2f} N "
                  f"(seed {sa} N, {_pct(amp, sa)}), period {per:.3f} s "
                  f"(seed {sp} s, {_pct(per, sp)})")
        print(f"  first stick-slip peak at t = {first:.2f} s")
    else:
        print("  too few stick-slip cycles for the transient/steady comparison")

    # Fig. 3.6: which ring reaches kinetic friction first during the first loading
    r = np.hypot(run.x, run.y) / setup.contact_radius
    rings = {"outer (r > 0.7 R)": r > 0.7, "middle": (r >= 0.4) & (r <= 0.7),
             "inner (r < 0.4 R)": r < 0.4}
    onset = {}
    for name, mask in rings.items():
        frac = run.slid_maps[:, mask].mean(axis=1)
        hit = np.flatnonzero(frac >= 0.5)
        onset[name] = float(run.profile_t[hit[0]]) if hit.size else float("nan")
    order = " -> ".join(f"{k} at {v:.2f} s" for k, v in sorted(onset.items(),
                                                                 key=lambda kv: kv[1]))
    print(f"  partial slip (half of a ring's tips slid beyond the bristle reach): {order}")
    # Fig. 3.8: centre-line friction profile shape before and after the whole patch slides
    whole = np.flatnonzero(run.slid_maps.mean(axis=1) >= 0.999)
    t_whole = float(run.profile_t[whole[0]]) if whole.size else float("nan")
    before = [is_double_peak(run.profile_x, p) for p, t in zip(run.profiles, run.profile_t,
                                                                strict=True)
              if 0.2 < t < (t_whole if np.isfinite(t_whole) else np.inf)]
    after = [is_double_peak(run.profile_x, p) for p, t in zip(run.profiles, run.profile_t,
                                                               strict=True)
             if np.isfinite(t_whole) and t > t_whole + 1.0]
    print(f"  whole patch sliding first at t = {t_whole:.2f} s; centre-line profile double-"
          f"peaked in {100 * np.mean(before) if before else float('nan'):.0f} % of the "
          f"profiles before it, in {100 * np.mean(after) if after else float('nan'):.0f} % "
          f"of those after (Fig. 3.8: double -> central peak)")
    _plots(args.out, run, setup, cyc.peak_times)


def _plots(out: Path, run, setup: FingertipSetup, peaks: np.ndarray) -> None:  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(2, 1, figsize=(9, 6))
    ax[0].plot(run.t, run.friction, lw=0.8)
    ax[0].set_ylabel("F_fx [N]")
    ax0b = ax[0].twinx()
    ax0b.plot(run.t, run.displacement * 1e3, "k--", lw=0.8)
    ax0b.set_ylabel("s_x [mm]")
    ax[0].set_title("Fig. 3.5 (model): total friction and stage displacement")
    t_end = run.t[-1]
    for a, (t0, t1, name) in zip(ax[1:], [(t_end - 1.0, t_end, "steady")], strict=True):
        m = (run.t >= t0) & (run.t <= t1)
        a.plot(run.t[m], run.friction[m])
        a.set_xlabel("t [s]")
        a.set_ylabel(f"F_fx [N] ({name})")
    fig.tight_layout()
    fig.savefig(out / "fingertip_friction.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 5))
    sel = np.linspace(0, len(run.profile_t) - 1, 12).astype(int)
    for k in sel:
        ax.plot(run.profile_x * 1e3, run.profiles[k], label=f"t={run.profile_t[k]:.2f}s")
    ax.set_xlabel("x [mm] (y = 0)")
    ax.set_ylabel("f_fx per beam [N]")
    ax.set_title("Fig. 3.8 (model): centre-line friction profile")
    ax.legend(fontsize=6)
    fig.savefig(out / "fingertip_profiles.png", dpi=110)
    plt.close(fig)
    fig, axs = plt.subplots(1, 6, figsize=(14, 2.6))
    first = np.flatnonzero(run.slid_maps.mean(axis=1) > 0)
    k0 = int(first[0]) if first.size else 0
    for a, k in zip(axs, range(k0, k0 + 6 * 5, 5), strict=False):
        k = min(k, len(run.profile_t) - 1)
        a.scatter(run.x * 1e3, run.y * 1e3, c=run.slid_maps[k], cmap="coolwarm", vmin=0,
                  vmax=1, s=18, marker="s")
        a.set_title(f"t={run.profile_t[k]:.2f}s", fontsize=8)
        a.set_aspect("equal")
        a.axis("off")
    fig.suptitle("Fig. 3.6 (model): slipping beams (red) during the first stick-to-slip")
    fig.savefig(out / "fingertip_slip_evolution.png", dpi=110)
    plt.close(fig)
    print(f"  plots: {out}/fingertip_friction.png, fingertip_profiles.png, "
          f"fingertip_slip_evolution.png")


if __name__ == "__main__":
    main()
