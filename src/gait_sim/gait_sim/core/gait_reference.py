"""Human joint-angle reference fitted to real walking data (seed ch. 4.2.2 gait profiles).

Source data: Fukuchi, Fukuchi and Duarte (2018), "A public dataset of overground and
treadmill walking kinematics and kinetics in healthy individuals", PeerJ 6:e4640,
doi 10.7717/peerj.5960, CC-BY 4.0 (one healthy adult, overground, 150 fps, as shipped in
gaitkit 1.5.0; ``/work/shared/data/fukuchi_healthy_walk.json``).

The sagittal segment angles are recomputed from the 3-D landmarks (hip, knee, ankle, heel,
toe; x forward, y up), because the file's own hip angle is not a sagittal flexion angle and
its annotated events are inconsistent (left heel strikes at frames 163 and 177, 14 frames
apart; two toe-offs per stride). Events are re-detected from the markers: heel strike when
the heel's forward speed falls below 0.5 m/s, toe-off when the toe's forward speed rises
above it. Each complete stride (heel strike to heel strike, both legs) is normalised to the
gait phase φ ∈ [0, 1) and the mean curve is fitted with a Fourier series of ``N_HARMONICS``.
The shoulder landmarks are missing (zeros) in the file, so the trunk is taken upright (the
file's trunk_angle is 0 too).

The fitted coefficients are committed as ``gait_sim/data/fukuchi_reference.json``
(:func:`fit_reference` regenerates them).
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gait_sim.core.errors import DataError

Array = NDArray[np.float64]
N_HARMONICS = 6
CHANNELS = ("thigh", "knee", "ankle", "foot")
REFERENCE_FILE = Path(__file__).resolve().parent.parent / "data" / "fukuchi_reference.json"
TABLE_SIZE = 2000
EVENT_SPEED = 0.5  # [m/s] marker forward-speed threshold for heel strike / toe-off


def _segment_angle(proximal: Array, distal: Array) -> Array:
    """Pitch of a segment pointing down from proximal to distal (multibody convention)."""
    d = distal - proximal
    return np.asarray(np.arctan2(-d[:, 0], -d[:, 1]))


def _fourier_fit(phase: Array, values: Array, n: int) -> Array:
    """Least-squares Fourier coefficients [a0, a1, b1, ..., an, bn]."""
    cols = [np.ones_like(phase)]
    for k in range(1, n + 1):
        cols += [np.cos(2 * np.pi * k * phase), np.sin(2 * np.pi * k * phase)]
    X = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(X, values, rcond=None)
    return np.asarray(coef)


def fourier_eval(coef: Array, phase: float | Array) -> Array:
    """Evaluate a Fourier series and its phase derivative at ``phase``."""
    ph = np.asarray(phase, dtype=float)
    out = np.full(ph.shape, coef[0])
    der = np.zeros(ph.shape)
    n = (len(coef) - 1) // 2
    for k in range(1, n + 1):
        w = 2 * np.pi * k
        a, b = coef[2 * k - 1], coef[2 * k]
        out = out + a * np.cos(w * ph) + b * np.sin(w * ph)
        der = der + w * (-a * np.sin(w * ph) + b * np.cos(w * ph))
    return np.stack((out, der))


def detect_events(data: dict[str, Any]) -> dict[str, dict[str, list[int]]]:
    """Heel-strike / toe-off frames per side re-detected from the heel and toe markers."""
    frames = data["angle_frames"]
    fps = float(data["fps"])
    out: dict[str, dict[str, list[int]]] = {}
    for side in ("left", "right"):
        heel = np.array([f["landmark_positions"][f"{side}_heel"] for f in frames]) / 1000.0
        toe = np.array([f["landmark_positions"][f"{side}_toe"] for f in frames]) / 1000.0
        hv = np.gradient(heel[:, 0]) * fps
        tv = np.gradient(toe[:, 0]) * fps
        hs = [i for i in range(1, len(hv)) if hv[i] < EVENT_SPEED <= hv[i - 1]]
        to = [i for i in range(1, len(tv)) if tv[i] > EVENT_SPEED >= tv[i - 1]]
        # a second crossing within 20 frames (0.13 s) is marker noise, not a new event
        out[side] = {"heel_strike": _debounce(hs, 20), "toe_off": _debounce(to, 20)}
    return out


def _debounce(events: list[int], gap: int) -> list[int]:
    kept: list[int] = []
    for e in events:
        if not kept or e - kept[-1] > gap:
            kept.append(e)
    return kept


def reference_angles(data: dict[str, Any], side: str) -> dict[str, Array]:
    """Per-frame thigh pitch, knee flexion, ankle dorsiflexion and foot pitch [rad]."""
    frames = data["angle_frames"]

    def lm(name: str) -> Array:
        return np.array([f["landmark_positions"][f"{side}_{name}"] for f in frames]) / 1000.0

    hip, knee, ankle, heel, toe = (lm(n) for n in ("hip", "knee", "ankle", "heel", "toe"))
    thigh = _segment_angle(hip, knee)
    shank = _segment_angle(knee, ankle)
    d = toe - heel
    foot = np.arctan2(-d[:, 1], d[:, 0])
    return {"thigh": thigh, "knee": shank - thigh, "ankle": shank - foot, "foot": foot,
            "hip": -thigh}


def fit_reference(path: str | Path, n_harmonics: int = N_HARMONICS) -> dict[str, Any]:
    """Fit the Fourier reference from the Fukuchi file; returns the JSON-able document."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise DataError(f"cannot read reference walking data {path}: {err}") from err
    fps = float(data["fps"])
    events = detect_events(data)
    phases: list[Array] = []
    values: dict[str, list[Array]] = {c: [] for c in CHANNELS}
    strides: list[float] = []
    stance: list[float] = []
    speeds: list[float] = []
    for side in ("left", "right"):
        ang = reference_angles(data, side)
        hs = events[side]["heel_strike"]
        to = events[side]["toe_off"]
        hip = np.array([f["landmark_positions"][f"{side}_hip"] for f in data["angle_frames"]])
        for a, b in itertools.pairwise(hs):
            n = b - a
            phases.append(np.arange(n) / n)
            for c in CHANNELS:
                values[c].append(ang[c][a:b])
            strides.append(n / fps)
            speeds.append(float(hip[b, 0] - hip[a, 0]) / 1000.0 / (n / fps))
            offs = [t for t in to if a + 0.3 * n < t < b]  # skip the heel-rocker crossing
            if offs:
                stance.append((offs[0] - a) / n)
    if not strides:
        raise DataError("no complete stride found in the reference data")
    ph = np.concatenate(phases)
    coef = {c: _fourier_fit(ph, np.concatenate(values[c]), n_harmonics).tolist()
            for c in CHANNELS}
    return {
        "source": "Fukuchi, Fukuchi and Duarte 2018, PeerJ, doi 10.7717/peerj.5960, CC-BY 4.0",
        "note": "sagittal angles from landmarks, events re-detected (see gait_reference.py)",
        "convention": "thigh/foot: pitch [rad], top forward / toes down positive; knee flexion"
                      " and ankle dorsiflexion [rad] positive; phase 0 = heel strike",
        "events": events,
        "stride_time": float(np.mean(strides)),
        "stance_fraction": float(np.mean(stance)) if stance else float("nan"),
        "speed": float(np.mean(speeds)),
        "n_strides": len(strides),
        "coefficients": coef,
    }


@dataclass(frozen=True)
class GaitReference:
    """Fourier reference curves of one leg over the gait phase (0 = heel strike)."""

    coefficients: dict[str, Array]
    stride_time: float
    stance_fraction: float
    speed: float

    @classmethod
    def load(cls, path: str | Path = REFERENCE_FILE) -> GaitReference:
        """Load committed coefficients (see :func:`fit_reference`)."""
        try:
            doc = json.loads(Path(path).read_text())
        except (OSError, ValueError) as err:
            raise DataError(f"cannot read gait reference {path}: {err}") from err
        coef = {c: np.asarray(doc["coefficients"][c], dtype=float) for c in CHANNELS}
        return cls(coefficients=coef, stride_time=float(doc["stride_time"]),
                   stance_fraction=float(doc["stance_fraction"]), speed=float(doc["speed"]))

    def __post_init__(self) -> None:
        grid = np.linspace(0.0, 1.0, TABLE_SIZE + 1)
        tables: dict[str, tuple[list[float], list[float]]] = {}
        for c, coef in self.coefficients.items():
            val = fourier_eval(coef, grid)
            tables[c] = (val[0].tolist(), val[1].tolist())
        object.__setattr__(self, "_tables", tables)

    def angle(self, channel: str, phase: float) -> tuple[float, float]:
        """Reference angle [rad] and its rate d/dφ [rad per cycle] at ``phase``.

        Linear interpolation in a table of the Fourier series (TABLE_SIZE points per cycle,
        interpolation error < 1e-5 rad), which is ~50x faster than evaluating it.
        """
        val, der = self._tables[channel]  # type: ignore[attr-defined]
        x = (phase % 1.0) * TABLE_SIZE
        i = int(x)
        if i >= TABLE_SIZE:
            i = TABLE_SIZE - 1
        f = x - i
        return (val[i] + f * (val[i + 1] - val[i]), der[i] + f * (der[i + 1] - der[i]))

    def exact(self, channel: str, phase: float) -> tuple[float, float]:
        """Reference angle and rate evaluated from the Fourier series itself."""
        out = fourier_eval(self.coefficients[channel], phase % 1.0)
        return float(out[0]), float(out[1])
