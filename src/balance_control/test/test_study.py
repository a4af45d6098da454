"""Fig. 6.7 / 6.8 perturbation study outcomes."""

from __future__ import annotations

import numpy as np
import pytest
from balance_control.core.controller import ControllerConfig, Phase
from balance_control.core.lip import LipParams
from balance_control.core.study import nominal_scenarios, run_scenario


@pytest.fixture(scope="module")
def results(subject_lip: LipParams):
    cfg = ControllerConfig()
    return {sc.name: run_scenario(subject_lip, cfg, sc) for sc in nominal_scenarios()}


def _names(r):
    return [e for _, e in r.events]


def test_nominal_fig67_sequence(results) -> None:
    r = results["nominal"]
    assert not r.fell
    assert _names(r)[:6] == ["S1", "S3", "S4", "S2", "S1", "S2"]  # S1 -> S3 -> S4 -> S2 -> S1
    times = [t for t, _ in r.events]
    assert times[1:4] == pytest.approx([0.51, 0.77, 0.97], abs=2e-3)
    assert 0.97 < times[4] < times[5] < 2.0
    # CP falls during S3 (backward fall tendency) and jumps positive when the slip stops
    s3 = r.phase == Phase.S3
    assert r.xi[s3][-1] < r.xi[s3][0] < 0.0
    i_s2 = int(np.argmax(r.phase == Phase.S2))
    assert r.xi[i_s2] > 0.0
    assert r.max_zmp_excess <= 1e-12


@pytest.mark.parametrize("name", ["a_reduced_heel_strike_angle", "b_doubled_slip_velocity"])
def test_fig68ab_recover_to_a_stop_in_double_stance(results, name) -> None:
    r = results[name]
    assert not r.fell and r.stopped
    assert _names(r)[-1] == "S2"  # no compensatory step: stops within S2
    i_s2 = int(np.argmax(r.phase == Phase.S2))
    assert r.xi[i_s2] < results["nominal"].xi[int(np.argmax(results["nominal"].phase == Phase.S2))]
    assert r.max_zmp_excess <= 1e-12


def test_fig68c_longer_single_slip_falls(results) -> None:
    r = results["c_longer_single_slip"]
    assert r.fell
    assert r.events[-1][1] == "fall"
    assert Phase.S4 not in set(r.phase.astype(int))  # falls before the slip stops


def test_fig68d_long_double_slip_is_stable(results) -> None:
    r = results["d_long_double_slip"]
    cfg = ControllerConfig()
    assert not r.fell and r.stopped
    s4 = r.phase == Phase.S4
    tail = r.xi[s4][-300:]
    assert np.all(np.abs(tail - (-cfg.k2 / (cfg.k1 - 1.0))) < 0.01)  # xi settles near zero
    assert np.all(np.abs(r.x1[s4][-300:] - r.x_s[s4][-300:]) < 0.2)  # x_s stays under the COM


def test_study_command_writes_plots_and_summary(tmp_path) -> None:
    import json

    from balance_control.cli import main

    main(["study", "--out", str(tmp_path), "--only", "c_longer_single_slip"])
    summary = json.loads((tmp_path / "summary.json").read_text())
    outcome = {s["scenario"]: (s["fell"], s["stopped"]) for s in summary}
    assert outcome == {"c_longer_single_slip": (True, False)}
    for name in [*outcome, "overview"]:
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
