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
# the double-stance weight-transfer law (GaitParams.ds_transfer, docs/gait_sim.md "Double
# stance", session 6) with session 6's variant L4 of the earlier swing retraction, spelled out
# (the defaults since session 7 differ only in retraction_start 0.83 and retraction_slope 0.3)
DS_LAW = {"ds_transfer": 0.17, "ds_transfer_bw": 1.0, "ds_transfer_plateau": 0.55,
          "ds_transfer_gain": 1.0, "ds_transfer_ki": 300.0, "ds_transfer_knee": 0.0,
          "retraction_start": 0.835, "retraction": 0.16, "retraction_slope": 0.5}
# the gait before session 7 (controller.SESSION5_GAIT): no weight-transfer law, the later,
# smaller retraction
LAW_OFF = {"ds_transfer": 0.0, "retraction_start": 0.85, "retraction": 0.12}


def _steps(cfg: TrialConfig, compiled: bool, n: int) -> tuple[np.ndarray, np.ndarray]:
    w = Trial(cfg, compiled=compiled).walker
    q, tau = [], []
    for _ in range(n):
        step = w.step()
        q.append(np.concatenate((w.integrator.q, w.integrator.v)))
        tau.append(step.tau.copy())
    return np.array(q), np.array(tau)


@pytest.mark.parametrize("gait", [PRESWING, DS_LAW, LAW_OFF],
                         ids=["preswing", "ds_transfer_l4", "ds_transfer_off"])
def test_timing_kernel_equals_the_python_controller(gait):
    """With the override on, the compiled torque law follows the Python one step by step."""
    cfg = TrialConfig(duration=2.0, rate=1000.0, noisy=False, gait=dict(gait))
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
    # on the pre-session-7 gait, where the trailing foot rolls off by its posture
    base, late = _walk(1.0, dict(LAW_OFF)), _walk(1.0, {**LAW_OFF, **PRESWING})
    for tr in (base, late):
        assert tr.summary.outcome == "normal" and not tr.summary.slips
    assert late.summary.double_stance_fraction > base.summary.double_stance_fraction + 0.02


def test_gait_overrides_are_validated_and_recorded(tmp_path):
    assert TrialConfig(gait={"no_such_gain": 1.0}).validate() is not None
    assert TrialConfig(gait={"speed": 1.3}).validate() is not None   # top-level key
    assert TrialConfig(gait={"preswing_phase_rate": 0.2}).validate() is not None
    assert TrialConfig(gait={"kp_ankle": float("nan")}).validate() is not None
    assert TrialConfig(gait=dict(PRESWING)).validate() is None
    assert TrialConfig(gait=dict(DS_LAW)).validate() is None
    assert "ds_transfer" in (TrialConfig(gait={"ds_transfer": 0.5}).validate() or "")
    assert "retraction_start" in (TrialConfig(gait={"retraction_start": 0.3}).validate() or "")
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


def test_weight_transfer_torques_are_the_kernels_bit_for_bit():
    """The law's J_pᵀ f (Python) equals the kernel's, on the states of a walk with the law on."""
    tr = Trial(TrialConfig(duration=3.0, rate=100.0, noisy=False, gait=dict(DS_LAW)),
               compiled=True)
    ctl = tr.walker.controller
    compiled = ctl.torques_compiled
    seen = {"law": 0, "integral": 0}

    def checked(t, q, v, com, com_vel, ankle_x, loads):
        out = compiled(t, q, v, com, com_vel, ankle_x, loads)
        tau, kp, kd = ctl.torques(t, q, v, com, com_vel,
                                  {"left": ankle_x[0], "right": ankle_x[1]},
                                  {"left": loads[0], "right": loads[1]})
        np.testing.assert_array_equal(out, np.stack((tau, kp, kd)))
        st = ctl.state
        trailing = "right" if st.lead == "left" else "left"
        if not (st.swing["left"] or st.swing["right"]) and ctl.phase(trailing, t) > 0.5:
            seen["law"] += 1
            seen["integral"] += st.ds_force[trailing] > 1.0
        return out

    ctl.torques_compiled = checked  # type: ignore[method-assign]
    for _ in tr.blocks():
        pass
    assert seen["law"] > 300 and seen["integral"] > 50


def _double_stances(gait: dict[str, float]) -> list[tuple[int, float]]:
    """Steady double stances at 1.2 m/s (after 3 s): duration [ms] and the trailing foot's
    load [BW] 140 ms after the other heel strike (ground-truth contact, 1 kHz)."""
    tr = Trial(TrialConfig(duration=7.0, rate=1000.0, speed=1.2, noisy=False, gait=gait))
    on, load = [], []
    for blk in tr.blocks():
        keep = blk.sample.t > 3.0
        on.append(blk.sample.truth[keep, :, 0] > 0.5)
        load.append(blk.sample.truth[keep, :, 8] / (75.0 * 9.81))
    c, f = np.concatenate(on), np.concatenate(load)
    out = []
    for lead in range(2):
        starts = np.flatnonzero(c[1:, lead] & ~c[:-1, lead] & c[1:, 1 - lead]) + 1
        for k in starts:
            off = np.flatnonzero(~c[k:, 1 - lead])
            if len(off) and k + 140 < len(f):
                out.append((int(off[0]), float(f[k + 140, 1 - lead])))
    return out


def test_weight_transfer_holds_the_trailing_foot_down_longer():
    """1.2 m/s: without the law (the gait before session 7) the trailing foot rolls off
    ~134 ms after the other heel strike; the law (the default) keeps it loaded (> 10 % BW at
    140 ms) and double stance lasts > 145 ms."""
    base, law = _double_stances(dict(LAW_OFF)), _double_stances({})
    assert len(base) >= 6 and len(law) >= 6
    assert max(d for d, _ in base) < 140 and max(x for _, x in base) < 0.01
    assert min(d for d, _ in law) > 145 and min(x for _, x in law) > 0.1
