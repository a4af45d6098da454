"""Ground-truth slip log: the μ a slip is attributed to is the one under the foot at onset."""

import pytest
from gait_sim.core.ground_truth import SLIP_END, SLIP_ONSET, TruthParams, TruthTracker

DT = 0.001


def _feed(tracker, t, fn, vx, mu_d):
    """One step of a flat, fully loaded foot sliding at vx on a floor of dynamic μ mu_d."""
    return tracker.update_foot_sums("left", t, DT, fn, fn * 0.1, 0.0, fn * vx, fn, fn * 0.4,
                                    -mu_d * fn, fn, 0.0, mu_d + 0.05, mu_d)


@pytest.mark.parametrize("mu_patch", [0.05, 0.1])
def test_slip_that_slides_off_the_patch_is_attributed_to_the_patch(mu_patch):
    tr = TruthTracker(TruthParams(), heel_split_x=0.12)
    events = []
    t = 0.0
    # heel strike on the patch, sliding at 0.8 m/s for 100 ms ...
    for _ in range(100):
        events += _feed(tr, t, 600.0, 0.8, mu_patch)
        t += DT
    # ... then onto the dry floor, where the slide continues briefly and stops
    for _ in range(20):
        events += _feed(tr, t, 600.0, 0.4, 0.75)
        t += DT
    for _ in range(60):
        events += _feed(tr, t, 600.0, 0.0, 0.75)
        t += DT
    kinds = [e.kind for e in events]
    assert SLIP_ONSET in kinds and SLIP_END in kinds
    (slip,) = tr.slip_log
    assert slip["onset"] == pytest.approx(0.0)
    assert slip["mu_dynamic"] == mu_patch            # where the slip started
    assert slip["mu_dynamic_end"] == 0.75            # where it ended
    assert float(slip["distance"]) == pytest.approx(0.8 * 0.1 + 0.4 * 0.02, abs=2e-3)
