"""PNG plots of ``slip_eval report`` (matplotlib, Agg backend; no ROS).

One function per figure; each returns the file written or None when the run lacks the data
(the report then says which topic was missing).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from slip_bringup.core.evaluation import (
    HEEL_STRIKE,
    SIDES,
    SLIP_ONSET,
    RecordedRun,
    Verdict,
    events_of,
    foreign_time_base,
)


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt: Any, fig: Any, out: Path, name: str, title: str | None = None) -> Path:
    """Title, lay out, write ``out/name`` and close the figure."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = out / name
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _side_rows(plt: Any, n: int) -> tuple[Any, Any]:
    """One full-width row of axes per leg, sharing the time axis."""
    fig, axes = plt.subplots(n, 1, figsize=(9, 3 * n), squeeze=False, sharex=True)
    return fig, axes


def _marks(ax: Any, run: RecordedRun, v: Verdict, side: str) -> None:
    ev = run.tables.get(f"gt_event/{side}")
    for i, t in enumerate(events_of(ev, HEEL_STRIKE)):
        ax.axvline(t, color="0.6", ls=":", lw=0.8, label="true heel strike" if i == 0 else None)
    for i, t in enumerate(events_of(ev, SLIP_ONSET)):
        ax.axvline(t, color="tab:orange", ls="--", lw=1.0, label="true slip onset" if i == 0
                   else None)
    dets = [s.detection for s in v.slips if s.side == side and s.detected]
    dets += v.false_detections.get(side, [])
    for i, t in enumerate(dets):
        ax.axvline(t, color="tab:red", lw=1.2, label="detection" if i == 0 else None)


def plot_slip_indicator(run: RecordedRun, v: Verdict, out: Path) -> Path | None:
    """Slip indicator S_I (5.12) vs the threshold S_s, with true events and detections."""
    sides = [s for s in SIDES if run.has(f"slip_state/{s}")]
    if not sides:
        return None
    plt = _plt()
    fig, axes = _side_rows(plt, len(sides))
    for ax, side in zip(axes[:, 0], sides, strict=True):
        ss = run.tables[f"slip_state/{side}"]
        ax.plot(ss["t"], np.clip(ss["slip_indicator"], -5.0, 20.0), lw=0.8, label="S_I")
        ax.plot(ss["t"], ss["slip_threshold"], "k--", lw=0.8, label="threshold S_s")
        _marks(ax, run, v, side)
        ax.set_ylabel(f"{side} S_I [m/s^2]\n(clipped -5..20)")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("stamp [s]")
    return _save(plt, fig, out, "slip_indicator.png", "Slip indicator vs threshold")


def plot_slip_distance(run: RecordedRun, v: Verdict, out: Path) -> Path | None:
    """EKF heel slip x_s (5.5) vs ground truth."""
    sides = [s for s in SIDES if run.has(f"slip_state/{s}") or run.has(f"gt_slip/{s}")]
    if not sides:
        return None
    plt = _plt()
    fig, axes = _side_rows(plt, len(sides))
    for ax, side in zip(axes[:, 0], sides, strict=True):
        if run.has(f"gt_slip/{side}"):
            gt = run.tables[f"gt_slip/{side}"]
            ax.plot(gt["t"], gt["x_s"], "k-", lw=1.0, label="x_s truth")
        if run.has(f"slip_state/{side}"):
            ss = run.tables[f"slip_state/{side}"]
            xs = np.where(ss["ekf_active"] > 0.5, ss["x_s"], np.nan)
            ax.plot(ss["t"], xs, "r--", lw=1.0, label="x_s EKF (active)")
        _marks(ax, run, v, side)
        ax.set_ylabel(f"{side} x_s [m]")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("stamp [s]")
    return _save(plt, fig, out, "slip_distance.png", "Heel slip displacement: estimate vs truth")


def plot_contact(run: RecordedRun, out: Path) -> Path | None:
    """Contact patch COP x and F_n vs the simulator's contact ground truth."""
    sides = [s for s in SIDES if run.has(f"contact_patch/{s}")]
    if not sides:
        return None
    plt = _plt()
    fig, axes = plt.subplots(2, len(sides), figsize=(6 * len(sides), 5), squeeze=False,
                             sharex=True)
    for j, side in enumerate(sides):
        cp = run.tables[f"contact_patch/{side}"]
        gt = run.tables.get(f"gt_contact/{side}")
        loaded = cp["in_contact"] > 0.5
        axes[0, j].plot(cp["t"], np.where(loaded, cp["cop_x"], np.nan), "r-", lw=0.8,
                        label="COP x estimate")
        axes[1, j].plot(cp["t"], cp["normal_force"], "r-", lw=0.8, label="F_n estimate")
        if gt:
            g_on = gt["in_contact"] > 0.5
            axes[0, j].plot(gt["t"], np.where(g_on, gt["cop_x"], np.nan), "k--", lw=0.8,
                            label="COP x truth")
            axes[1, j].plot(gt["t"], gt["normal_force"], "k--", lw=0.8, label="F_n truth")
        axes[0, j].set_title(f"{side} shoe")
        axes[0, j].set_ylabel("COP x [m] (shoe frame)")
        axes[1, j].set_ylabel("F_n [N]")
        axes[1, j].set_xlabel("stamp [s]")
        for a in axes[:, j]:
            a.legend(loc="upper right", fontsize=7)
    return _save(plt, fig, out, "contact_patch.png")


def plot_recovery(run: RecordedRun, out: Path) -> Path | None:
    """Recovery phase (S1..S4) and capture point xi (6.3) vs its target xi_d (6.15)."""
    if not run.has("recovery"):
        return None
    plt = _plt()
    rt = run.tables["recovery"]
    fig, ax = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    ax[0].step(rt["t"], rt["phase"], where="post", lw=1.0, label="estimated phase")
    if run.has("gt_body"):
        b = run.tables["gt_body"]
        ax[0].step(b["t"], b["phase"], "k--", where="post", lw=0.8, label="true phase")
    ax[0].set_yticks([0, 1, 2, 3, 4, 5], ["?", "S1", "S2", "S3", "S4", "fall"])
    ax[0].legend(loc="upper right", fontsize=7)
    ax[1].plot(rt["t"], rt["capture_point"], lw=0.8, label="capture point xi")
    ax[1].plot(rt["t"], rt["capture_point_desired"], "--", lw=0.8, label="xi_d")
    ax[1].plot(rt["t"], rt["zmp_target"], ":", lw=0.8, label="ZMP target u_r")
    ax[1].set_ylabel("[m] (relative to x_s)")
    ax[1].set_xlabel("stamp [s]")
    ax[1].legend(loc="upper right", fontsize=7)
    return _save(plt, fig, out, "recovery.png", "Balance recovery")


def plot_knee(run: RecordedRun, v: Verdict, out: Path) -> Path | None:
    """Knee torque commanded vs measured, knee angle vs its target."""
    if not (run.has("rokad_state") or run.has("assist") or run.has("joint_states")):
        return None
    plt = _plt()
    fig, ax = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    if run.has("rokad_state"):
        st = run.tables["rokad_state"]
        ax[0].plot(st["t"], st["commanded_torque"], "b-", lw=0.9, label="commanded (host)")
        ax[0].plot(st["t"], st["spring_torque"], "r-", lw=0.9, label="measured (spring)")
        ax[1].plot(st["t"], np.degrees(st["knee_angle"]), "r-", lw=0.9, label="knee angle")
    elif run.has("joint_states"):
        js = run.tables["joint_states"]
        ax[0].plot(js["t"], js["effort"], "r-", lw=0.9, label="measured (joint_states)")
        ax[1].plot(js["t"], np.degrees(js["position"]), "r-", lw=0.9, label="knee angle")
    if run.has("assist"):
        a = run.tables["assist"]
        eng = a["mode"] > 0.5
        ax[0].plot(a["t"], np.where(eng, a["feedforward_torque"], np.nan), "g:", lw=0.9,
                   label="feed-forward (AssistCommand)")
        ax[1].plot(a["t"], np.where(eng, np.degrees(a["knee_angle_target"]), np.nan), "g:",
                   lw=0.9, label="target (engaged)")
    foreign = foreign_time_base(run)
    for s in [] if ("rokad_state" in foreign or "assist" in foreign) else v.slips:
        for a_ in ax:
            a_.axvline(s.onset, color="tab:orange", ls="--", lw=0.8)
            if math.isfinite(s.detection):
                a_.axvline(s.detection, color="tab:red", lw=0.8)
    ax[0].set_ylabel("knee torque [N m]\n(flexion +)")
    ax[1].set_ylabel("knee flexion [deg]")
    ax[1].set_xlabel("stamp [s] (dashed: true onset, red: detection)")
    for a_ in ax:
        a_.legend(loc="upper right", fontsize=7)
    return _save(plt, fig, out, "knee_torque.png", "ROKAD knee")


def report_plots(run: RecordedRun, v: Verdict, out: Path) -> dict[str, Path | None]:
    """All figures of the report; None where the data is missing."""
    out.mkdir(parents=True, exist_ok=True)
    return {
        "slip indicator vs threshold": plot_slip_indicator(run, v, out),
        "slip distance x_s": plot_slip_distance(run, v, out),
        "contact patch COP and F_n": plot_contact(run, out),
        "recovery phase and capture point": plot_recovery(run, out),
        "knee torque": plot_knee(run, v, out),
    }
