"""contact_estimator's patch_rate: full model at a lower rate, F/T resultant on every frame."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.serialization import deserialize_message, serialize_message
from shoe_contact.contact_estimator import (
    PATCH_DUE_TOLERANCE,
    HeldPatchBytes,
    PatchScheduler,
    to_message,
    validate_patch_rate,
)
from shoe_contact.core.estimator import MODEL_NONE, ContactEstimator, PatchEstimate, ShoeSample
from shoe_contact.core.geometry import Contour
from shoe_contact.core.synthetic import SyntheticShoe, stance_pressure

from slip_msgs.msg import ContactPatch

GEOM = yaml.safe_load(
    (Path(__file__).resolve().parents[3] / "config" / "shoe_geometry.yaml").read_text()
)["/**"]["ros__parameters"]["shoe"]
GRIDS = ("normal_pressure", "friction_x", "friction_y", "deformation_x", "deformation_y",
         "cell_state")
RESULTANT = ("cop", "total_force", "normal_force", "tangential_force", "rcof")


def _estimator() -> ContactEstimator:
    return ContactEstimator(Contour.from_lists(GEOM["contour_x"], GEOM["contour_y"]))


def _trial(n: int = 60, period: float = 0.005) -> list[tuple[ShoeSample, dict[str, float]]]:
    """Stance (rolling COP, growing shear), 6 swing frames, stance again; 200 Hz stamps."""
    shoe = SyntheticShoe.from_geometry(GEOM["contour_x"], GEOM["contour_y"],
                                       GEOM["pressure_rows_x"], GEOM["pressure_cols_y"],
                                       GEOM["pressure_cell_area"])
    out = []
    for k in range(n):
        swing = 30 <= k < 36
        phase = 0.2 + 0.6 * (k % 30) / 30.0
        out.append(shoe.frame(100.0 + period * k, stance_pressure(phase),
                              shear=(10.0 + 3.0 * k, -2.0 + 0.1 * k),
                              normal_force=5.0 if swing else 600.0 + 5.0 * k))
    return out


def _same(a: PatchEstimate, b: PatchEstimate, fields: tuple[str, ...]) -> bool:
    for f in fields:
        x, y = getattr(a, f), getattr(b, f)
        if not np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True):
            return False
    return True


ALL_FIELDS = (*GRIDS, *RESULTANT, "model", "in_contact", "rows", "cols", "slip_ratio",
              "whole_patch_slip", "available_mu")


def test_rate_zero_is_the_estimator_on_every_frame() -> None:
    sched, ref = PatchScheduler(_estimator(), 0.0), _estimator()
    for s, _ in _trial():
        est, solved = sched.process(s)
        assert solved
        assert _same(est, ref.process(s), ALL_FIELDS)
    assert sched.held_frames == 0


def test_lower_rate_solves_on_schedule_and_holds_the_grids() -> None:
    rate = 25.0
    sched, ref = PatchScheduler(_estimator(), rate), _estimator()
    solved_k: list[int] = []
    last_solve: PatchEstimate | None = None
    last_solve_t = -math.inf
    for k, (s, truth) in enumerate(_trial()):
        est, solved = sched.process(s)
        if solved:
            solved_k.append(k)
            # what the full model gives when it sees exactly the frames the scheduler solved
            assert _same(est, ref.process(s), ALL_FIELDS)
            last_solve, last_solve_t = est, s.stamp
            continue
        # held: in stance, within one period of the last solve, grids of that solve
        assert last_solve is not None and last_solve.model != MODEL_NONE
        assert s.stamp - last_solve_t < 1.0 / rate - PATCH_DUE_TOLERANCE + 1e-12
        assert _same(est, last_solve, (*GRIDS, "model", "slip_ratio", "whole_patch_slip"))
        # this frame's own resultant, against the synthetic truth (pressure-field integrals)
        assert est.in_contact
        assert est.normal_force == pytest.approx(truth["normal_force"], rel=1e-9)
        assert est.cop[0] == pytest.approx(truth["cop_x"], abs=1e-9)
        assert est.cop[1] == pytest.approx(truth["cop_y"], abs=1e-9)
        ft = math.hypot(truth["fx"], truth["fy"])
        assert est.tangential_force == pytest.approx(ft, rel=1e-9)
        assert est.rcof == pytest.approx(ft / truth["normal_force"], rel=1e-9)
    # 40 ms at 200 Hz: every 8th stance frame; every swing frame (30..35); first stance
    # frame after the swing (36), then again every 8th
    assert solved_k == [0, 8, 16, 24, 30, 31, 32, 33, 34, 35, 36, 44, 52]
    assert sched.held_frames == 60 - len(solved_k)


def test_bad_frames_go_to_the_estimator() -> None:
    trial = _trial(12)
    sched = PatchScheduler(_estimator(), 10.0)
    assert sched.process(trial[0][0])[1]
    s1 = trial[1][0]
    nan_heel = ShoeSample(s1.stamp, (math.nan,) * 6, s1.forefoot, s1.pressure, s1.cell_x,
                          s1.cell_y, s1.cell_area)
    est, solved = sched.process(nan_heel)
    assert solved and est.model == MODEL_NONE  # the estimator rejected it
    est, solved = sched.process(trial[2][0])
    assert solved and est.model != MODEL_NONE  # nothing held after a rejected frame
    est, solved = sched.process(trial[3][0])
    assert not solved
    # a repeated stamp is not held either: the estimator drops it with a diagnostic
    est, solved = sched.process(trial[3][0])
    assert solved and est.model == MODEL_NONE


@pytest.mark.parametrize("rate,ok", [(0.0, True), (25.0, True), (1000.0, True),
                                     (-1.0, False), (1000.5, False), (math.nan, False),
                                     (math.inf, False)])
def test_validate_patch_rate(rate: float, ok: bool) -> None:
    err = validate_patch_rate(rate)
    assert (err is None) == ok
    if not ok:
        assert err is not None and "patch_rate" in err


def test_held_patch_bytes_are_the_message_of_the_held_estimate() -> None:
    sched = PatchScheduler(_estimator(), 25.0)
    held: HeldPatchBytes | None = None
    checked = 0
    for k, (s, _) in enumerate(_trial(20)):
        est, solved = sched.process(s)
        ref = to_message(est, "left")
        ref.header.stamp.sec, ref.header.stamp.nanosec = 100 + k, 1000 * k
        ref.header.frame_id = "left_shoe"
        if solved:
            held = HeldPatchBytes(serialize_message(ref))
            continue
        assert held is not None
        got = deserialize_message(held.frame(100 + k, 1000 * k, est), ContactPatch)
        assert got.header == ref.header and got.normal_force == ref.normal_force
        for f in ("cop", "total_force", "tangential_force", "rcof", "slip_ratio", "rows",
                  "cols", "model", "in_contact", "whole_patch_slip", "available_mu"):
            assert getattr(got, f) == getattr(ref, f), f
        for f in ("normal_pressure", "friction_x", "friction_y", "deformation_x",
                  "deformation_y", "cell_state"):
            assert np.array_equal(np.asarray(getattr(got, f)), np.asarray(getattr(ref, f))), f
        checked += 1
    assert checked >= 10
