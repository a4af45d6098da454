"""Cost of the contact models (issue 5): quasi-static solve per frame, LuGre real-time factor.

Prints, for a ~300-beam patch, the Algorithm 1 solve time and the whole estimator frame
(normal-load fit + solve + grids) over a stance sweep at several tangential loads, and the
simulated-seconds per CPU-second of the fingertip LuGre/beam network (ch. 3.4).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dataclasses
import time
from pathlib import Path

import numpy as np
import yaml
from shoe_contact.core.beam_spring import QuasiStaticSolver
from shoe_contact.core.estimator import ContactEstimator, EstimatorConfig, ShoeSample
from shoe_contact.core.fingertip import FingertipSetup, running_in_setup
from shoe_contact.core.geometry import spring_stiffness
from shoe_contact.core.lugre_modal import ModalLugreNetwork
from shoe_contact.core.synthetic import SyntheticShoe, stance_pressure

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-lugre", action="store_true", help="quasi-static figures only")
    ap.add_argument("--with-old-schemes", action="store_true",
                    help="also the exponential / split / modal LuGre schemes (minutes)")
    args = ap.parse_args()
    g = yaml.safe_load((ROOT / "config" / "shoe_geometry.yaml").read_text())["/**"][
        "ros__parameters"]["shoe"]
    shoe = SyntheticShoe.from_geometry(g["contour_x"], g["contour_y"], g["pressure_rows_x"],
                                       g["pressure_cols_y"], g["pressure_cell_area"])
    cfg = EstimatorConfig(cell_size=0.0075, available_mu=0.5)
    est = ContactEstimator(shoe.contour, cfg)
    frames: list[tuple[ShoeSample, int]] = []
    for k, ph in enumerate(np.linspace(0.3, 0.6, 8)):
        for ratio in (0.2, 0.6, 0.9):
            s, _ = shoe.frame(1.0 + 0.01 * len(frames), stance_pressure(ph),
                              shear=(ratio * 0.5 * 700.0, 0.1 * ratio * 700.0),
                              normal_force=700.0)
            frames.append((s, k))
    solve_ms: list[float] = []
    frame_ms: list[float] = []
    beams: list[int] = []
    slip: list[float] = []
    for _ in range(2):
        for s, _k in frames:
            t0 = time.process_time()
            e = est.process(s)
            frame_ms.append((time.process_time() - t0) * 1e3)
            solve_ms.append(est.health.last_solve_ms)
            beams.append(est.health.loaded_beams)
            slip.append(e.slip_ratio)
    print(f"quasi-static patch: {np.min(beams)}-{np.max(beams)} loaded beams "
          f"(c = {cfg.cell_size * 1e3:.1f} mm), slip ratio {np.min(slip):.2f}-{np.max(slip):.2f}")
    print(f"  whole estimator frame (CPU):  median {np.median(frame_ms):.2f} ms, "
          f"p95 {np.percentile(frame_ms, 95):.2f} ms, max {np.max(frame_ms):.2f} ms")

    # solve only, fixed 300-beam rectangle-ish patch at increasing load
    idx = np.flatnonzero(np.ones(est._px.size, dtype=bool))[:300]
    loaded = np.zeros(est._px.size, dtype=bool)
    loaded[idx] = True
    i, j, e_ = est._edges
    keep = loaded[i] & loaded[j]
    remap = -np.ones(loaded.size, dtype=np.int64)
    remap[idx] = np.arange(idx.size)
    k_op = spring_stiffness(idx.size, remap[i[keep]], remap[j[keep]], e_[keep], 4e6 * 0.005)
    solver = QuasiStaticSolver(k_op, cfg.cell_size, (0.27, 0.09))
    fz = np.exp(-((est._px[idx] - 0.1) / 0.05) ** 2) + 0.05
    fz *= 700.0 / fz.sum()
    times: list[float] = []
    best: list[float] = []
    rng = np.random.default_rng(5)
    for shape in range(4):  # heel, mid-foot, forefoot and a random load distribution
        if shape < 3:
            fz = np.exp(-((est._px[idx] - (0.05, 0.12, 0.19)[shape]) / 0.05) ** 2) + 0.05
        else:
            fz = rng.uniform(0.2, 1.0, idx.size)
        fz *= 700.0 / fz.sum()
        for ratio in np.linspace(0.05, 1.0, 40):
            ang = rng.uniform(-0.5, 0.5)
            load = ratio * 0.5 * 700.0 * np.array([np.cos(ang), np.sin(ang)])
            reps = []
            for _ in range(3):  # the same frame three times: the spread is the shared machine
                t0 = time.process_time()
                solver.solve(fz, load, 0.5)
                reps.append((time.process_time() - t0) * 1e3)
            times.append(reps[0])
            best.append(min(reps))
    print(f"  300-beam solve, {len(times)} frames (4 load shapes, RCOF/mu 0.05-1.0): CPU "
          f"median {np.median(times):.2f} ms, p99 {np.percentile(times, 99):.2f} ms, "
          f"max {np.max(times):.2f} ms (target <= 5 ms); best of 3 repeats per frame: "
          f"median {np.median(best):.2f} ms, p99 {np.percentile(best, 99):.2f} ms, max "
          f"{np.max(best):.2f} ms; load average {os.getloadavg()[0]:.1f}")

    if args.skip_lugre:
        return
    from shoe_contact.core.lugre_verlet import warm_up

    warm_up()
    s6 = running_in_setup(slaved_unloaded=False)  # the session-6 figures' setting
    for label, setup in (
            ("verlet scheme (lugre_verlet, compiled, h = 0.75 * 2 / omega_max; converged)",
             FingertipSetup()),
            ("verlet scheme, E = 2e5 Pa reading (softer springs: larger stable step)",
             FingertipSetup(youngs_modulus=2e5)),
            ("verlet scheme with the running-in option (Table 3.2 network + the profile's "
             "RunningIn: the option's own cost)",
             dataclasses.replace(FingertipSetup(), running_in=running_in_setup().running_in)),
            ("running_in_setup(explicit_damping=True): the session-5 profile, explicit-"
             "damping kicks at their converged step (factor 0.047, sigma1 557 N s/m)",
             running_in_setup(explicit_damping=True)),
            ("running_in_setup(): the figures' setting (session 7): linearly implicit kicks, "
             "slaved-bristle kicks on the unloaded beams, factor 0.38, (lambda0, d_c, E) "
             "re-identified for that integrator", running_in_setup()),
            ("running_in_setup(slaved_unloaded=False): linearly implicit friction kicks (one "
             "Newton update each) at factor 0.19, session-5 constants (the session-6 figures' "
             "setting)", running_in_setup(slaved_unloaded=False)),
            ("running_in_setup(linear_kicks=False): the kicks iterated to the Newton stop "
             "test (session 5b scheme, session-6 kernel)", running_in_setup(linear_kicks=False)),
            ("running_in_setup(linear_kicks=False) + step-size controller eta 0.008, step "
             "factors 0.095-0.6 (session 6 option; cliff at eta 0.012)",
             dataclasses.replace(running_in_setup(linear_kicks=False), adaptive_tolerance=0.008)),
            ("session-6 setting + slaved-bristle unloaded beams (refine_unloaded, session "
             "6b option): the fixed step 0.19 (5.24 N / 6.74 N, -19 % / -16 %)",
             dataclasses.replace(s6, refine_unloaded=True)),
            ("session-6 setting + refine_unloaded + step-size controller eta 0.006, step "
             "factors 0.095-0.6 (session 6b option: every kick linear; transient 5.97 N at "
             "eta 0.006 but 5.22-5.33 N at 0.0059 / 0.0061: NOT the figures)",
             dataclasses.replace(s6, refine_unloaded=True,
                                 adaptive_tolerance=0.006)),
            ("session-6 setting + refine_unloaded + controller eta 0.01 (session 6b: "
             "transient 5.51 N, -15 %: NOT the figures)",
             dataclasses.replace(s6, refine_unloaded=True,
                                 adaptive_tolerance=0.01)),
            ("session-6 setting + refine_unloaded at factor 0.4 = the kick's cap (session "
             "6b: linear kicks now run there; 5.14 N / 6.42 N, -21 % / -20 %: NOT the "
             "figures)",
             dataclasses.replace(s6, refine_unloaded=True, step_factor=0.4)),
            ("running_in_setup(mirror=True): the y >= 0 half network (session 6 option: the "
             "symmetric orbit, cycles +40 % long: NOT the figures)",
             running_in_setup(mirror=True)),
            ("running_in_setup(linear_kicks=False) at factor 0.4 = the kick's step cap (NOT "
             "converged: cycles 20-30 % small; what the step costs)",
             dataclasses.replace(running_in_setup(linear_kicks=False), step_factor=0.4))):
        vnet, _, _ = setup.build_network()
        sd = np.array([setup.sliding_velocity, 0.0])
        vnet.advance(1.0, sd)
        runs = []
        for _ in range(3):  # best of three consecutive 2 s windows (session 6b)
            t0 = time.process_time()
            w0 = time.perf_counter()
            steps = vnet.advance(2.0, sd)
            runs.append((time.process_time() - t0, time.perf_counter() - w0, steps))
        cpu, wall, steps = min(runs)
        kicks = int(getattr(vnet, "kicks", 0))
        upd = (f", {getattr(vnet, 'newton_updates', 0) / kicks:.2f} Newton updates per kick"
               if kicks else "")
        print(f"LuGre fingertip ({vnet.n} beams), {label}: {2.0 / cpu:.2f}x real time "
              f"(best of 3: CPU {cpu:.2f} s, wall {wall:.2f} s for 2 s; worst "
              f"{2.0 / max(r[0] for r in runs):.2f}x), {steps / 2.0:.0f} steps/s, "
              f"{cpu / steps * 1e6:.2f} us/step{upd} (target >= 10x); load average "
              f"{os.getloadavg()[0]:.1f}")
    if not args.with_old_schemes:
        return
    for label, setup, scheme in (
            ("exponential scheme (h_max 1e-3 s, fast factor 0.15; matches the explicit "
             "reference)", FingertipSetup(), "exponential"),
            ("split scheme (h_max 1e-3 s, fast factor 0.1; what the node uses, distorts the "
             "cycles)", FingertipSetup(fast_step_factor=0.1), "split"),
            ("modal split-exact scheme, step 1/8 of the beam period (lugre_modal; wrong "
             "cycles, see docs)", FingertipSetup(), "modal")):
        net, _, _ = setup.build()
        if scheme == "modal":
            net = ModalLugreNetwork(net.K, net.p, net.f_z, step_fraction=0.125)
        net.scheme = scheme if scheme != "modal" else "split"
        sd = np.array([setup.sliding_velocity, 0.0])
        net.advance(1.0, sd)  # into the stick-slip regime
        t0 = time.process_time()
        w0 = time.perf_counter()
        steps = net.advance(2.0, sd)
        cpu = time.process_time() - t0
        wall = time.perf_counter() - w0
        print(f"LuGre fingertip ({net.n} beams), {label}: {2.0 / cpu:.2f}x real time "
              f"(CPU {cpu:.1f} s, wall {wall:.1f} s for 2 s), {steps / 2.0:.0f} steps/s, "
              f"{cpu / steps * 1e6:.0f} us/step (target >= 10x); load average "
              f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
