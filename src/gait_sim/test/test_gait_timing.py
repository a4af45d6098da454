"""Gait-timing overrides (TrialConfig.gait): the pre-swing virtual-constraint timing, its
compiled kernel against the Python controller, the YAML block, and the default bags.

The default (no override) must reproduce the committed benchmark bags byte for byte: the
bags of bags/README.md are measured by every other package, so a change of the simulator
defaults must come with regenerated bags (bags/make_benchmark.sh).
"""

from pathlib import Path

import numpy as np
import pytest
from gait_sim.cli import main
from gait_sim.core.config import load_config
from gait_sim.core.errors import ConfigError
from gait_sim.core.trial import Trial, TrialConfig

ROOT = Path(__file__).resolve().parents[3]
PRESWING = {"preswing_phase_rate": 0.8, "toe_off_phase": 0.65}


def _steps(cfg: TrialConfig, compiled: bool, n: int) -> tuple[np.ndarray, np.ndarray]:
    w = Trial(cfg, compiled=compiled).walker
    q, tau = [], []
    for _ in range(n):
        step = w.step()
        q.append(np.concatenate((w.integrator.q, w.integrator.v)))
        tau.append(step.tau.copy())
    return np.array(q), np.array(tau)


def test_preswing_timing_kernel_equals_the_python_controller():
    """With the override on, the compiled torque law follows the Python one step by step."""
    cfg = TrialConfig(duration=2.0, rate=1000.0, noisy=False, gait=dict(PRESWING))
    (qa, ta), (qb, tb) = (_steps(cfg, c, 1600) for c in (False, True))
    assert np.max(np.abs(qa[:, :9] - qb[:, :9])) < 1e-10
    assert np.max(np.abs(qa[:, 9:] - qb[:, 9:])) < 1e-9
    assert np.max(np.abs(ta - tb)) < 1e-7


def _walk(speed: float, gait: dict[str, float]) -> Trial:
    tr = Trial(TrialConfig(duration=7.0, rate=100.0, speed=speed, noisy=False, gait=gait))
    for _ in tr.blocks():
        pass
    return tr


def test_slower_preswing_lengthens_double_stance():
    """The trailing leg's later toe-off posture keeps it on the floor longer (1.0 m/s)."""
    base, late = _walk(1.0, {}), _walk(1.0, dict(PRESWING))
    for tr in (base, late):
        assert tr.summary.outcome == "normal" and not tr.summary.slips
    assert late.summary.double_stance_fraction > base.summary.double_stance_fraction + 0.02


def test_gait_overrides_are_validated_and_recorded(tmp_path):
    assert TrialConfig(gait={"no_such_gain": 1.0}).validate() is not None
    assert TrialConfig(gait={"speed": 1.3}).validate() is not None   # top-level key
    assert TrialConfig(gait={"preswing_phase_rate": 0.2}).validate() is not None
    assert TrialConfig(gait={"kp_ankle": float("nan")}).validate() is not None
    assert TrialConfig(gait=dict(PRESWING)).validate() is None
    assert not any(k.startswith("gait") for k in TrialConfig().metadata())
    md = TrialConfig(gait=dict(PRESWING)).metadata()
    assert md["gait.preswing_phase_rate"] == "0.8" and md["gait.toe_off_phase"] == "0.65"
    cfg_file = tmp_path / "g.yaml"
    cfg_file.write_text("/**/gait_sim:\n  ros__parameters:\n    speed: 1.1\n"
                        "    gait:\n      preswing_phase_rate: 0.8\n      reaction_latch: false\n")
    cfg = load_config(cfg_file)
    assert cfg.gait == {"preswing_phase_rate": 0.8, "reaction_latch": False}
    assert Trial(cfg).walker.controller.p.preswing_phase_rate == 0.8
    cfg_file.write_text("/**/gait_sim:\n  ros__parameters:\n    gait:\n      bogus: 1\n")
    with pytest.raises(ConfigError, match="bogus"):
        load_config(cfg_file)


def test_default_simulator_reproduces_the_committed_normal_bag(tmp_path):
    """bags/normal_v1.2_100hz.mcap is what bags/make_benchmark.sh writes with the defaults."""
    committed = ROOT / "bags" / "normal_v1.2_100hz.mcap"
    if not committed.is_file():
        pytest.skip("benchmark bags not present")
    out = tmp_path / committed.name   # the file name is part of the bag's metadata
    cfg = ROOT / "config"
    rc = main(["trial", "-o", str(out), "--scenario", "normal", "--speed", "1.2", "--rate",
               "100", "--duration", "7", "--seed", "102", "--config",
               str(cfg / "gait_sim.yaml"), "--subject", str(cfg / "subject.yaml"),
               "--shoe", str(cfg / "shoe_geometry.yaml")])
    assert rc == 0
    assert out.read_bytes() == committed.read_bytes(), (
        "the simulator defaults changed: regenerate the benchmark bags with "
        "bags/make_benchmark.sh and update bags/README.md")
