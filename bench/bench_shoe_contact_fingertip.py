"""Fingertip experiment of seed ch. 3.4 with the LuGre/beam network (Fig. 3.5, 3.6, 3.8).

Prints the stick-slip amplitude and period in the transient and steady regimes against the
seed's measured 6.5 N / 0.145 s and 8 N / 0.175 s, the order in which the rings of the
patch reach kinetic friction during the first loading (Fig. 3.6: outer ring first), and the
centre-line friction profile shape (Fig. 3.8: double peak while partially slipping, central
peak once sliding). Plots go to --out (default /tmp/shoe_contact_bench).

    python bench/bench_shoe_contact_fingertip.py [--duration 6] [--v-s 0.002] [--out DIR]
    python bench/bench_shoe_contact_fingertip.py --compare [--duration 4]
    python bench/bench_shoe_contact_fingertip.py --readings [--duration 12]

--readings runs the Table 3.1/3.2 readings of issue 5 session 3 (docs/shoe_contact.md,
"Table 3.2 read again") with the second-order compiled scheme and prints, per reading, the
transient / steady cycles against the seed, the ring order (Fig. 3.6) and the profile shapes
(Fig. 3.8).

--compare integrates the same network with an independent fine explicit scheme (symplectic
Euler, exact bristle update, numpy, dt --ref-dt = 2e-6 s; first order, 5e-7 s is ~4x
closer) and prints, for the verlet scheme at h, h/2, h/4 (and with --with-old-schemes the
exponential and modal schemes), the CPU real-time factor, the friction error in the first
loading (before the first slip) and the stick-slip amplitude / period (about a minute of
CPU per simulated second for the reference at 2e-6 s).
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
    ap.add_argument("--compare", action="store_true",
                    help="integrators against a fine explicit reference (see above)")
    ap.add_argument("--density", type=float, default=None,
                    help="[kg/m^3] rubber density: sets the beam tip mass m = rho a^2 h and "
                         "with it sigma1 = 2 sqrt(sigma0 m)")
    ap.add_argument("--sigma2", type=float, default=None, help="[N s/m] total sigma2")
    ap.add_argument("--scheme", choices=("verlet", "exponential"), default=None,
                    help="integrator (default verlet: lugre_verlet, compiled, second order)")
    ap.add_argument("--sigma1-decay-velocity", type=float, default=None,
                    help="[m/s] v_d of sigma1(v) = sigma1 exp(-(v/v_d)^2) (Olsson et al. 1998)")
    ap.add_argument("--k-total", type=float, default=None, help="[N/m] total bending k_b")
    ap.add_argument("--ref-dt", type=float, default=2e-6,
                    help="[s] step of the --compare symplectic-Euler reference (first order)")
    ap.add_argument("--with-old-schemes", action="store_true",
                    help="--compare also runs the exponential and modal schemes (minutes)")
    ap.add_argument("--readings", action="store_true",
                    help="the Table 3.2 readings of session 3 side by side (see above)")
    ap.add_argument("--lumped-study", action="store_true",
                    help="single-mass LuGre stick-slip against k, sigma2 and the mass")
    args = ap.parse_args()
    setup = FingertipSetup()
    if args.density is not None:
        setup.density = args.density
    if args.sigma2 is not None:
        setup.sigma2_total = args.sigma2
    if args.scheme is not None:
        setup.scheme = args.scheme
    if args.sigma1_decay_velocity is not None:
        setup.sigma1_decay_velocity = args.sigma1_decay_velocity
    if args.k_total is not None:
        setup.k_total = args.k_total
    if args.lumped_study:
        _lumped_study(setup)
        return
    if args.compare:
        _compare(setup, args.duration if args.duration != 6.0 else 4.0, args.with_old_schemes,
                 args.ref_dt)
        return
    if args.readings:
        _readings(args.duration if args.duration != 6.0 else 12.0)
        return
    if args.v_s is not None:
        setup.v_s = args.v_s
    if args.fast_step_factor is not None:
        setup.fast_step_factor = args.fast_step_factor
    if args.h_max is not None:
        setup.h_max = args.h_max
    if args.youngs_modulus is not None:
        setup.youngs_modulus = args.youngs_modulus
    run = run_fingertip(setup, args.duration, sample=0.01, profile_every=0.02)
    print(f"fingertip ({setup.scheme} scheme, load average {os.getloadavg()[0]:.1f}): "
          f"{run.x.size} beams (a = {setup.beam_side * 1e3:.0f} mm, r = "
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


def _readings(duration: float) -> None:
    """Session-3 readings of the garbled Table 3.1/3.2 values (docs: "Table 3.2 read again")."""
    import dataclasses

    # a quarter of the default step: the E = 2e5 Pa networks' first cycles are not converged
    # at the default (their amplitude grows over the first cycles; steady cycles are)
    base = FingertipSetup(step_factor=0.1875)
    # k_b such that k_b in series with sigma0 is the measured stick slope 7.38e4 N/m
    k_series = 1.0 / (1.0 / base.k_total - 1.0 / base.sigma0_total)
    readings = (
        ("R0 literal: E 2 MPa, k_b 7.38e4, sigma1 2 sqrt(sigma0 m) const", base),
        ("R1 E = 2e5 Pa (Table 3.1 value taken in Pa)", dataclasses.replace(
            base, youngs_modulus=2e5)),
        ("R2 k_b in series with sigma0 = 7.38e4 N/m (k_b 7.97e4)", dataclasses.replace(
            base, k_total=k_series)),
        ("R3 Olsson sigma1(v), v_d = v_s", dataclasses.replace(
            base, sigma1_decay_velocity=base.v_s)),
        # sigma1(v) switching over v_d = 0.4 mm/s needs a much shorter step (0.75: no
        # cycle at all, 0.1875: 16.4 N / 0.85 s, 0.09: 0.98 s, 0.045: 16.8 N / 1.0 s)
        ("R4 Olsson sigma1(v), v_d = 0.2 v_s (h = 0.045 * 2/omega_max)", dataclasses.replace(
            base, sigma1_decay_velocity=0.2 * base.v_s, step_factor=0.045)),
        ("R5 R1 + R2", dataclasses.replace(base, youngs_modulus=2e5, k_total=k_series)),
        ("R6 v_s = 0.04, sigma2 = 0.002 (swapped columns)", dataclasses.replace(
            base, v_s=0.04, sigma2_total=0.002)),
    )
    print(f"fingertip readings, {duration:g} s each, verlet scheme at h = 0.1875 * 2/omega_max "
          f"unless stated; seed transient 6.5 N / "
          f"0.145 s, steady 8 N / 0.175 s (20 %: 5.2-7.8 N / 0.116-0.174 s and 6.4-9.6 N / "
          f"0.14-0.21 s); load average {os.getloadavg()[0]:.1f}")
    for label, setup in readings:
        run = run_fingertip(setup, duration, sample=0.01, profile_every=0.02)
        print(f"{label}  [CPU {run.cpu_seconds:.1f} s, {duration / run.cpu_seconds:.1f}x]")
        for line in _summary(run, setup):
            print("    " + line)


def ring_onsets(run, setup: FingertipSetup) -> tuple[dict[str, float], float]:  # type: ignore[no-untyped-def]
    """When half of each ring of the patch has slipped (Fig. 3.6), and the whole patch [s]."""
    r = np.hypot(run.x, run.y) / setup.contact_radius
    onset = {}
    for name, mask in (("outer", r > 0.7), ("middle", (r >= 0.4) & (r <= 0.7)),
                       ("inner", r < 0.4)):
        hit = np.flatnonzero(run.slid_maps[:, mask].mean(axis=1) >= 0.5)
        onset[name] = float(run.profile_t[hit[0]]) if hit.size else float("nan")
    whole = np.flatnonzero(run.slid_maps.mean(axis=1) >= 0.999)
    t_whole = float(run.profile_t[whole[0]]) if whole.size else float("nan")
    return onset, t_whole


def _summary(run, setup: FingertipSetup) -> list[str]:  # type: ignore[no-untyped-def]
    """Cycles (transient = first 3, steady = last 3), ring order, profile shapes."""
    out = []
    cyc = stick_slip_cycles(run.t, run.friction, min_drop=0.5)
    n = cyc.amplitudes.size
    if n >= 2:
        k = min(3, n)
        for name, sl in (("transient", slice(0, k)), ("steady", slice(n - k, n))):
            amp = float(np.median(cyc.amplitudes[sl]))
            per = float(np.median(cyc.periods[sl]))
            sa, sp = SEED[name]
            out.append(f"{name:9s} (t {cyc.peak_times[sl][0]:5.2f}-{cyc.peak_times[sl][-1]:5.2f}"
                       f" s): {amp:5.2f} N ({_pct(amp, sa)}), {per:.3f} s ({_pct(per, sp)})")
    else:
        out.append(f"no stick-slip: friction levels off at {run.friction[-50:].mean():.1f} N "
                   f"(peak {run.friction.max():.1f} N)")
    onset, t_whole = ring_onsets(run, setup)
    before = [is_double_peak(run.profile_x, p) for p, t in zip(run.profiles, run.profile_t,
                                                                strict=True)
              if 0.2 < t < (t_whole if np.isfinite(t_whole) else np.inf)]
    after = [is_double_peak(run.profile_x, p) for p, t in zip(run.profiles, run.profile_t,
                                                               strict=True)
             if np.isfinite(t_whole) and t > t_whole + 1.0]
    out.append("Fig. 3.6 ring slid: " + ", ".join(f"{k} {v:.2f} s" for k, v in onset.items())
               + f", whole patch {t_whole:.2f} s; Fig. 3.8 double peak "
               f"{100 * np.mean(before) if before else float('nan'):.0f} % before, "
               f"{100 * np.mean(after) if after else float('nan'):.0f} % after")
    return out


def _explicit_reference(setup: FingertipSetup, duration: float, dt: float) -> np.ndarray:
    """Total friction (10 ms means) by symplectic Euler with the exact bristle update."""
    net, _, _ = setup.build()
    p = net.p
    k = net.K.toarray()
    n2 = 2 * net.n
    u, v, z = np.zeros(n2), np.zeros(n2), np.zeros(n2)
    fz = np.repeat(net.f_z, 2)
    sv = np.zeros(n2)
    per = round(0.01 / dt)
    out = np.zeros(round(duration / 0.01))
    t = 0.0
    for i in range(out.size):
        acc = 0.0
        for _ in range(per):
            speed = np.repeat(np.hypot(v[0::2], v[1::2]), 2)
            g = p.mu_c + (p.mu_s - p.mu_c) * np.exp(-((speed / p.v_s) ** p.alpha))
            c = p.sigma0 * speed / (g * fz)
            f = p.sigma0 * z + p.sigma1 * (v - c * z) + p.sigma2 * v
            acc += float(f[0::2].sum())
            sv[0::2] = setup.sliding_velocity * t
            v = v + dt * (-p.k_b * (u - sv) - k @ u - f) / p.mass
            u = u + dt * v
            a = np.exp(-c * dt)
            z = a * z + np.where(c * dt > 1e-12, (1.0 - a) / np.maximum(c, 1e-300), dt) * v
            t += dt
        out[i] = acc / per
    return out


def _lumped_study(setup: FingertipSetup) -> None:
    """The whole patch as one mass on the drive spring k (rigid network, uniform load).

    LSODA with rtol 1e-8, friction averaged over 10 ms like the 100 Hz sensor. Shows which
    of the values Table 3.2 leaves open move the cycle towards the seed's 6.5 N / 0.145 s.
    """
    from scipy.integrate import solve_ivp

    def cycles(mass: float, k: float, sigma2: float) -> str:
        s0, fz, vs, sd = setup.sigma0_total, setup.normal_force, setup.v_s, setup.sliding_velocity
        s1 = 2.0 * np.sqrt(s0 * mass)
        dmu = setup.mu_s - setup.mu_c

        def rhs(t: float, x: np.ndarray) -> list[float]:
            u, v, z = x
            g = setup.mu_c + dmu * np.exp(-((v / vs) ** 2))
            zd = v - s0 * abs(v) / (g * fz) * z
            return [v, (k * (sd * t - u) - (s0 * z + s1 * zd + sigma2 * v)) / mass, zd]

        ts = np.arange(0.0, 4.0, 1e-3)
        sol = solve_ivp(rhs, (0.0, 4.0), [0.0, 0.0, 0.0], method="LSODA", t_eval=ts,
                        rtol=1e-8, atol=1e-12, max_step=1e-3)
        f = (k * (sd * ts - sol.y[0])).reshape(-1, 10).mean(axis=1)
        c = stick_slip_cycles(ts.reshape(-1, 10).mean(axis=1), f, min_drop=0.5)
        if c.amplitudes.size < 2:
            return f"no stick-slip (friction levels off at {f[-50:].mean():.1f} N)"
        return (f"{c.amplitudes.size} cycles, last two {c.amplitudes[-2]:.1f} / "
                f"{c.amplitudes[-1]:.1f} N, period {np.median(c.periods[-2:]):.3f} s")

    m0 = setup.density * setup.beam_side**2 * setup.beam_height * setup.grid().inside.sum()
    print(f"single-mass LuGre (F_z {setup.normal_force:g} N, sigma0 {setup.sigma0_total:g} N/m, "
          f"v_s {setup.v_s} m/s, s_dot {setup.sliding_velocity} m/s); seed 6.5 N / 0.145 s")
    for label, mass, k, s2 in (
            ("Table 3.2 (k 7.38e4 N/m, sigma2 0.04), M = N rho a^2 h", m0, setup.k_total, 0.04),
            ("M = 0.4 kg (the whole hemisphere)", 0.4, setup.k_total, 0.04),
            ("M = 40 kg", 40.0, setup.k_total, 0.04),
            ("sigma2 = 300 N s/m", m0, setup.k_total, 300.0),
            ("sigma2 = 1000 N s/m", m0, setup.k_total, 1000.0),
            ("k = 2.4e5 N/m (2 dmu F_z / (k s_dot) = 0.145 s)", m0, 2.4e5, 0.04),
            ("k = 3.3e5 N/m", m0, 3.3e5, 0.04),
            ("k = 4.0e5 N/m", m0, 4.0e5, 0.04)):
        print(f"  {label:50s}: {cycles(mass, k, s2)}")


def _compare(setup: FingertipSetup, duration: float, with_old: bool = False,
             ref_dt: float = 2e-6) -> None:
    import time

    from shoe_contact.core.lugre_modal import ModalLugreNetwork

    sd = np.array([setup.sliding_velocity, 0.0])
    n = round(duration / 0.01)
    t: np.ndarray = np.asarray(0.01 * np.arange(1, n + 1), dtype=np.float64)
    runs: dict[str, tuple[np.ndarray, float]] = {}
    for dt in (ref_dt,):
        t0 = time.process_time()
        runs[f"explicit dt {dt:g} s"] = (_explicit_reference(setup, duration, dt),
                                         time.process_time() - t0)
    ref = runs[f"explicit dt {ref_dt:g} s"][0]
    import dataclasses

    from shoe_contact.core.lugre_verlet import warm_up

    warm_up()
    for factor in (0.75, 0.375, 0.1875):
        vnet, _, _ = dataclasses.replace(setup, scheme="verlet", step_factor=factor
                                         ).build_network()
        f = np.zeros(n)
        t0 = time.process_time()
        for i in range(n):
            vnet.advance(0.01, sd)
            f[i] = float(vnet.take_impulse()[:, 0].sum()) / 0.01
        runs[f"verlet, h = {factor:g} * 2/omega"] = (f, time.process_time() - t0)
    for label, frac in (("exponential (LugreNetwork)", 0.0), ("modal, step 1/8 period", 0.125),
                        ("modal, step 1/32 period", 1.0 / 32.0)):
        if not with_old:
            break
        net, _, _ = setup.build()
        if frac > 0.0:
            net = ModalLugreNetwork(net.K, net.p, net.f_z, step_fraction=frac)
        f = np.zeros(n)
        t0 = time.process_time()
        for i in range(n):
            t_start = net.time
            net.advance(0.01, sd)
            f[i] = float(net.take_impulse()[:, 0].sum()) / (net.time - t_start)
        runs[label] = (f, time.process_time() - t0)
    rc = stick_slip_cycles(t, ref, min_drop=0.5)
    first = float(rc.peak_times[0]) if rc.peak_times.size else duration
    load = t < first - 0.1
    print(f"fingertip (m = {setup.density * setup.beam_side**2 * setup.beam_height:.2e} kg per "
          f"beam, sigma2 {setup.sigma2_total:g} N s/m) integrators against the explicit dt "
          f"{ref_dt:g} s reference over {duration:g} s "
          f"(loading phase t < {first - 0.1:.2f} s; load average {os.getloadavg()[0]:.1f})")
    for label, (f, cpu) in runs.items():
        c = stick_slip_cycles(t, f, min_drop=0.5)
        amp = float(np.median(c.amplitudes)) if c.amplitudes.size else float("nan")
        per = float(np.median(c.periods)) if c.periods.size else float("nan")
        err = float(np.max(np.abs(f[load] - ref[load]))) if load.any() else float("nan")
        print(f"  {label:28s}: {duration / cpu:6.2f}x real time (CPU {cpu:6.1f} s), loading-"
              f"phase max |dF| {err:6.3f} N ({100 * err / max(ref[load].max(), 1e-9):.2f} % of "
              f"the peak), {c.amplitudes.size} cycles, median amplitude {amp:5.2f} N, period "
              f"{per:.3f} s")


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
