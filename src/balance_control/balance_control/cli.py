"""``balance_control`` command line: the seed's simulation study with plots.

    balance_control study --out results/fig6_8 [--subject config/subject.yaml]
                          [--config config/balance_controller.yaml]

Runs the nominal recovery of Fig. 6.7 and the four perturbations of Fig. 6.8 on the two-mass
LIP under the hybrid controller, writes one PNG per case plus an overview, and a summary.json
with the outcome (recovered to a stop / compensatory step / fall) of each case.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from balance_control.core.controller import Phase
from balance_control.core.study import StudyResult, nominal_scenarios, run_scenario
from balance_control.params import build_recovery_config, default_values, validate_parameters

_PHASE_COLOURS = {1: "#e8f4e8", 2: "#e8eef8", 3: "#fbe9e7", 4: "#fff4d6"}


def load_values(subject: Path | None, config: Path | None) -> dict[str, Any]:
    """Parameter values from ROS params files (``/**`` or node keys), over the defaults."""
    import yaml

    values = default_values()
    for path in (subject, config):
        if path is None:
            continue
        doc = yaml.safe_load(path.read_text()) or {}
        for params in doc.values():
            flat: dict[str, Any] = {}
            _flatten(params.get("ros__parameters", {}), "", flat)
            values.update({k: v for k, v in flat.items() if k in values})
    return values


def _flatten(tree: dict[str, Any], prefix: str, out: dict[str, Any]) -> None:
    for k, v in tree.items():
        if isinstance(v, dict):
            _flatten(v, f"{prefix}{k}.", out)
        else:
            out[f"{prefix}{k}"] = v


def plot_result(result: StudyResult, path: Path) -> None:
    """Plot positions, capture point, ZMP and velocities with the phase bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    t = result.t
    for ax in axes:
        start = 0
        for i in range(1, len(t) + 1):
            if i == len(t) or result.phase[i] != result.phase[start]:
                ax.axvspan(
                    t[start],
                    t[i - 1],
                    color=_PHASE_COLOURS.get(int(result.phase[start]), "white"),
                    lw=0,
                )
                start = i
        for te, _label in result.events[1:]:
            ax.axvline(te, color="grey", lw=0.6, ls="--")
    axes[0].plot(t, result.x1, label="x1 (body)")
    axes[0].plot(t, result.x_s, label="x_s (stance ankle)")
    axes[0].plot(t, result.x_c, label="x_c (COM)", ls=":")
    axes[0].plot(t, result.zmp, label="u (ZMP)", lw=0.8)
    axes[0].set_ylabel("position [m]")
    axes[0].legend(loc="upper left", fontsize=8)
    axes[1].plot(t, result.xi, label="xi (CP rel. x_s)")
    axes[1].plot(t, result.zmp_target, label="u_r = u - x_s")
    axes[1].axhline(0.0, color="k", lw=0.5)
    axes[1].set_ylabel("[m]")
    axes[1].legend(loc="lower left", fontsize=8)
    axes[2].plot(t, result.v_c, label="v_c")
    axes[2].plot(t, result.v_s, label="v_s (slip)")
    axes[2].set_ylabel("velocity [m/s]")
    axes[2].set_xlabel("t [s]  (bands: green S1, blue S2, red S3, yellow S4)")
    axes[2].legend(loc="upper right", fontsize=8)
    outcome = "FALL" if result.fell else ("stop" if result.stopped else "recovered")
    events = ", ".join(f"{te:.2f} {name}" for te, name in result.events[1:])
    fig.suptitle(f"{result.scenario.name}: {outcome}\n{events}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_overview(results: list[StudyResult], path: Path) -> None:
    """Fig. 6.8-like overview: x1, x_s and xi of every case side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        2, len(results), figsize=(3.2 * len(results), 5.5), sharex=True, squeeze=False
    )
    for col, r in enumerate(results):
        top, bottom = axes[0][col], axes[1][col]
        top.plot(r.t, r.x1, label="x1")
        top.plot(r.t, r.x_s, label="x_s")
        bottom.plot(r.t, r.xi, color="C2", label="xi")
        bottom.axhline(0.0, color="k", lw=0.5)
        for te, _name in r.events[1:]:
            top.axvline(te, color="grey", lw=0.5, ls="--")
            bottom.axvline(te, color="grey", lw=0.5, ls="--")
        outcome = "FALL" if r.fell else ("stop" if r.stopped else "recovered")
        top.set_title(f"{r.scenario.name}\n{outcome}", fontsize=8)
        bottom.set_xlabel("t [s]")
        if col == 0:
            top.set_ylabel("[m]")
            bottom.set_ylabel("xi [m]")
            top.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run_study(
    out: Path, values: dict[str, Any], only: list[str] | None = None
) -> list[dict[str, Any]]:
    """Run all scenarios, write plots and summary.json, return the summaries."""
    error = validate_parameters(values)
    if error is not None:
        raise SystemExit(f"balance_control study: bad parameters: {error}")
    cfg = build_recovery_config(values)
    out.mkdir(parents=True, exist_ok=True)
    summaries: list[dict[str, Any]] = []
    results: list[StudyResult] = []
    scenarios = [sc for sc in nominal_scenarios() if not only or sc.name in only]
    if not scenarios:
        raise SystemExit(f"balance_control study: no scenario among {only}")
    for scenario in scenarios:
        result = run_scenario(cfg.lip, cfg.controller, scenario)
        results.append(result)
        plot_result(result, out / f"{scenario.name}.png")
        summary: dict[str, Any] = dict(result.summary())
        summary["events"] = [[round(te, 3), name] for te, name in result.events]
        summary["phases_seen"] = sorted({Phase(int(p)).name for p in result.phase})
        summaries.append(summary)
    plot_overview(results, out / "overview.png")
    (out / "summary.json").write_text(
        json.dumps(
            summaries,
            indent=2,
            default=lambda v: None if isinstance(v, float) and math.isnan(v) else str(v),
        )
        + "\n"
    )
    return summaries


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``balance_control``."""
    parser = argparse.ArgumentParser(
        prog="balance_control",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)
    study = sub.add_parser("study", help="Fig. 6.7/6.8 closed-loop study with plots")
    study.add_argument("--out", type=Path, default=Path("results/fig6_8"))
    study.add_argument("--subject", type=Path, default=None, help="config/subject.yaml")
    study.add_argument("--config", type=Path, default=None, help="config/balance_controller.yaml")
    study.add_argument(
        "--only",
        action="append",
        default=None,
        metavar="NAME",
        help="run only this scenario (repeatable): nominal, a_reduced_heel_strike_angle,"
        " b_doubled_slip_velocity, c_longer_single_slip, d_long_double_slip",
    )
    args = parser.parse_args(argv)
    values = load_values(args.subject, args.config)
    for s in run_study(args.out, values, args.only):
        outcome = "FALL" if s["fell"] else ("stopped" if s["stopped"] else "recovered")
        events = " ".join(f"{te:.2f}:{name}" for te, name in s["events"])
        print(
            f"{s['scenario']:<30} {outcome:<9} final xi={s['final_xi']:+.3f} m  "
            f"v_c={s['final_com_velocity']:+.3f} m/s  predicted S3 "
            f"{s['predicted_single_slip_duration']:.3f} s (actual "
            f"{s['actual_single_slip_duration']:.2f} s)  events {events}"
        )
    print(f"plots and summary.json in {args.out}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
