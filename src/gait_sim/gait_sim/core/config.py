"""Build a :class:`TrialConfig` from the YAML params files (config/gait_sim.yaml etc.)."""

from __future__ import annotations

from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import yaml

from gait_sim.core.anthropometrics import load_shoe_geometry, load_subject
from gait_sim.core.errors import ConfigError
from gait_sim.core.sensors import IMU_NAMES, ImuNoise
from gait_sim.core.trial import SensorNoise, TrialConfig

SCALARS = ("speed", "rate", "duration", "seed", "floor_mu_static", "floor_mu_dynamic",
           "reaction_delay", "harness_max_force", "truth_rate")


def _params(path: str | Path) -> dict[str, Any]:
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"cannot read {path}: {err}") from err
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: not a ROS params file")
    for key, node in doc.items():
        if str(key).endswith("gait_sim") and isinstance(node, dict):
            params = node.get("ros__parameters")
            if isinstance(params, dict):
                return params
    raise ConfigError(f"{path}: no '/**/gait_sim: ros__parameters:' block")


def _gait_value(key: str, value: Any) -> float:
    """A GaitParams override from YAML: bool fields stay bool, numbers become float."""
    if isinstance(value, bool):
        return value
    try:
        return float(value)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"gait.{key}: {value!r} is not a number") from err


def load_config(config: str | Path | None = None, subject: str | Path | None = None,
                shoe: str | Path | None = None) -> TrialConfig:
    """A TrialConfig from optional gait_sim, subject and shoe params files."""
    cfg = TrialConfig()
    if subject is not None:
        cfg.subject = load_subject(subject)
        cfg.subject_name = Path(subject).stem
    if shoe is not None:
        cfg.shoe = load_shoe_geometry(shoe)
    if config is None:
        return cfg
    p = _params(config)
    for key in SCALARS:
        if key in p:
            value = p[key]
            setattr(cfg, key, int(value) if key == "seed" else float(value))
    if isinstance(p.get("imu"), dict):
        known = {f.name for f in fields(ImuNoise)}
        bad = set(p["imu"]) - known
        if bad:
            raise ConfigError(f"unknown imu noise keys {sorted(bad)}; known: {sorted(known)}")
        cfg.imu_noise = replace(ImuNoise(), **{k: float(v) for k, v in p["imu"].items()})
    if p.get("gait") is not None:
        if not isinstance(p["gait"], dict):
            raise ConfigError(f"{config}: gait must be a mapping of GaitParams overrides")
        cfg.gait = {str(k): _gait_value(k, v) for k, v in p["gait"].items()}
    if isinstance(p.get("shoe_noise"), dict):
        cfg.shoe_noise = replace(SensorNoise(),
                                 **{k: float(v) for k, v in p["shoe_noise"].items()})
    if isinstance(p.get("mounting"), dict):
        for side in ("left", "right"):
            for name in IMU_NAMES:
                axes = p["mounting"].get(side, {}).get(name)
                if axes is not None:
                    if not (isinstance(axes, list) and len(axes) == 3):
                        raise ConfigError(f"mounting.{side}.{name} must be 3 directions")
                    cfg.axes[side][name] = (str(axes[0]), str(axes[1]), str(axes[2]))
    err = cfg.validate()
    if err:
        raise ConfigError(f"{config}: {err}")
    return cfg
