"""Config files, CLI argument handling, batch draw and byte-identical output."""

import argparse
from pathlib import Path

import pytest
from gait_sim.cli import batch_jobs, config_from_args, main
from gait_sim.core.config import load_config
from gait_sim.core.errors import ConfigError, GaitSimError

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "config"


def test_workspace_config_files_load():
    cfg = load_config(CONFIG / "gait_sim.yaml", CONFIG / "subject.yaml",
                      CONFIG / "shoe_geometry.yaml")
    assert cfg.validate() is None
    assert cfg.subject.thigh_length == pytest.approx(0.429)
    assert cfg.axes["right"]["heel"] == ("anterior", "superior", "right")
    assert len(cfg.shoe["pressure_rows_x"]) * len(cfg.shoe["pressure_cols_y"]) == 32


def test_bad_config_values_are_rejected(tmp_path):
    p = tmp_path / "g.yaml"
    p.write_text("/**/gait_sim:\n  ros__parameters:\n    rate: 333.0\n")
    with pytest.raises(ConfigError, match="divide"):
        load_config(p)
    p.write_text("/**/gait_sim:\n  ros__parameters:\n    imu: {acel_noise: 0.1}\n")
    with pytest.raises(ConfigError, match="unknown imu noise"):
        load_config(p)
    p.write_text("/**/gait_sim:\n  ros__parameters:\n    mounting:\n"
                 "      left: {heel: [anterior, anterior, left]}\n")
    cfg = load_config(p)
    from gait_sim.core.trial import Trial
    with pytest.raises(ConfigError, match="right-handed"):
        Trial(cfg)


def _args(**kw):
    base = dict(scenario="normal", speed=None, mu=0.05, mu_static=None, slip_side="left",
                slip_step=3, patch_length=0.4, reaction_delay=None, rate=None, duration=None,
                seed=None, subject=None, shoe=None, config=None, no_noise=False,
                no_harness=False, dt=None, truth_rate=None)
    base.update(kw)
    return argparse.Namespace(**base)


def test_cli_arguments_override_files():
    cfg = config_from_args(_args(scenario="slip", mu=0.1, speed=1.4, rate=200.0, seed=9,
                                 config=str(CONFIG / "gait_sim.yaml")))
    assert cfg.slip is not None and cfg.slip.mu_static == 0.55 and cfg.slip.mu_dynamic == 0.1
    assert (cfg.speed, cfg.rate, cfg.seed) == (1.4, 200.0, 9)
    with pytest.raises(GaitSimError):
        config_from_args(_args(speed=3.0))
    assert not cfg.fit_shoe and config_from_args(_args(fit_shoe=True)).fit_shoe


def test_cli_reports_errors_with_exit_code(capsys):
    assert main(["trial", "-o", "/tmp/never.mcap", "--speed", "5"]) == 2
    assert "speed" in capsys.readouterr().err


def test_batch_draw_is_deterministic():
    a = argparse.Namespace(out="/tmp/x", normal_steps=30, slips=5, seed=3)
    base = load_config()
    j1 = batch_jobs(a, base)
    j2 = batch_jobs(a, base)
    assert [(c.speed, c.seed, c.slip) for c, _ in j1] == [(c.speed, c.seed, c.slip)
                                                           for c, _ in j2]
    assert sum(c.slip is not None for c, _ in j1) == 5
    assert len({p for _, p in j1}) == len(j1)


def test_same_seed_same_bytes(tmp_path):
    from gait_sim.bag_output import write_trial
    from gait_sim.core.trial import TrialConfig

    for d in ("a", "b"):
        (tmp_path / d).mkdir()
        write_trial(TrialConfig(duration=0.6, rate=100.0, seed=11), tmp_path / d / "t.mcap")
    assert (tmp_path / "a" / "t.mcap").read_bytes() == (tmp_path / "b" / "t.mcap").read_bytes()
    write_trial(TrialConfig(duration=0.6, rate=100.0, seed=12), tmp_path / "c.mcap")
    assert (tmp_path / "c.mcap").read_bytes() != (tmp_path / "a" / "t.mcap").read_bytes()


def test_node_refuses_runtime_changes_of_trial_parameters():
    from gait_sim.node import validate_change

    assert validate_change(["speed"]) is not None
    assert validate_change(["use_sim_time"]) is None
