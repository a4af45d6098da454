"""The compiled step kernels (numba) against the numpy/Python reference formulation.

The reference is the array formulation of multibody/contact/integrator (PointSet.evaluate_u,
PointContact.evaluate, Integrator.step with compiled=False), written independently of the
kernels' scalar loops; a trial run both ways must follow the same trajectory step by step.
"""

import math

import numpy as np
import pytest
from gait_sim.core import kernels
from gait_sim.core.contact import ContactParams, Floor, FloorPatch, PointContact
from gait_sim.core.trial import SlipConfig, Trial, TrialConfig
from hypothesis import given, settings
from hypothesis import strategies as st


def _run(compiled: bool, cfg: TrialConfig, n_steps: int):
    tr = Trial(cfg, compiled=compiled)
    w = tr.walker
    assert w.integrator.compiled is compiled
    q, f, slide, tau = [], [], [], []
    patches = []
    for _ in range(n_steps):
        step = w.step()
        for side, kind in step.events:
            if kind == "toe_off":
                tr._lay_patch(side)
        q.append(np.concatenate((w.integrator.q, w.integrator.v)))
        f.append(np.asarray(step.result.applied).copy())
        slide.append(np.asarray(step.result.contact.sliding).copy())
        tau.append(step.tau.copy())
        patches.append(len(tr.floor.patches))
    return (np.array(q), np.array(f), np.array(slide), np.array(tau), np.array(patches))


@pytest.fixture(scope="module")
def slip_runs():
    # a mu 0.05 patch under the first heel strike after the left leg's first toe-off
    cfg = TrialConfig(duration=3.0, rate=1000.0, seed=3,
                      slip=SlipConfig(side="left", step=1, mu_static=0.08, mu_dynamic=0.05,
                                      length=0.6))
    n = 2600
    return _run(False, cfg, n), _run(True, cfg, n)


def test_compiled_trial_follows_the_reference_step(slip_runs):
    (qa, fa, sa, ta, pa), (qb, fb, sb, tb, pb) = slip_runs
    assert np.array_equal(pa, pb) and pa[-1] == 1          # the patch is laid on both
    assert sa.any(), "the trial must exercise sliding points"
    assert np.array_equal(sa, sb)                          # same stick/slide modes every step
    # states: positions/angles to 1e-10, velocities relative to their size (a fall reaches
    # ~30 rad/s, where roundoff alone is ~1e-14 per step)
    assert np.max(np.abs(qa[:, :9] - qb[:, :9])) < 1e-10
    assert np.max(np.abs(qa[:, 9:] - qb[:, 9:]) / np.maximum(1.0, np.abs(qa[:, 9:]))) < 1e-10
    assert np.max(np.abs(fa - fb)) < 1e-6                  # applied forces [N] (~1e3 N scale)
    assert np.max(np.abs(ta - tb)) < 1e-7                  # joint torques [N m]


def test_compiled_and_reference_trials_have_the_same_outcome():
    """Whole trials (ground truth included) give the same slips, steps and outcome."""
    cfg = TrialConfig(duration=4.0, rate=100.0, seed=4,
                      slip=SlipConfig(side="right", step=1, mu_static=0.08, mu_dynamic=0.05,
                                      length=0.4))
    out = []
    for compiled in (False, True):
        tr = Trial(cfg, compiled=compiled)
        zmp = np.concatenate([b.sample.zmp_x for b in tr.blocks()])
        out.append((tr.summary, zmp))
    (a, za), (b, zb) = out
    assert a.slips and a.outcome == b.outcome and a.steps == b.steps
    assert len(a.slips) == len(b.slips)
    for sa, sb in zip(a.slips, b.slips, strict=True):
        assert sa["side"] == sb["side"] and sa["onset"] == sb["onset"] and sa["end"] == sb["end"]
        assert float(sa["distance"]) == pytest.approx(float(sb["distance"]), abs=1e-9)
    assert a.double_stance_fraction == b.double_stance_fraction
    np.testing.assert_allclose(za, zb, atol=1e-9, equal_nan=True)


def test_kinematics_kernel_matches_point_set():
    tr = Trial(TrialConfig(duration=1.0, rate=100.0), compiled=False)
    integ = tr.walker.integrator
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.normal(0.0, 0.5, 9)
        v = rng.normal(0.0, 2.0, 9)
        integ.q, integ.v = q, v
        ref = integ.prepare()
        kin = kernels.kinematics(q, v, integ._oa, integ._ob, integ._com_w, integ.n_sole)
        npts = integ._npts
        assert ref.jac is not None
        np.testing.assert_allclose(kin[7:npts, 0:2], ref.sole.pos, atol=1e-13)
        np.testing.assert_allclose(kin[7:npts, 2:4], ref.sole.vel, atol=1e-12)
        np.testing.assert_allclose(kin[:7, 4:6], ref.com_points.acc_bias, atol=1e-11)
        np.testing.assert_allclose(kin[:npts, 6:13], ref.jac[0::2], atol=1e-13)
        np.testing.assert_allclose(kin[:npts, 13:20], ref.jac[1::2], atol=1e-13)
        np.testing.assert_allclose(kin[npts, 0:2], ref.com, atol=1e-13)
        np.testing.assert_allclose(kin[npts, 2:4], ref.com_vel, atol=1e-12)
        n = integ.n_sole
        assert kin[npts + 1, 0] == pytest.approx(float(np.mean(ref.sole.pos[:n, 0])), abs=1e-13)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.3, 0.3), st.floats(-4e-3, 2e-3), st.floats(-1.0, 1.0),
                          st.floats(-0.5, 0.5)), min_size=2, max_size=6),
       st.integers(1, 4))
def test_contact_law_kernel_matches_reference(points, steps):
    """Forces, linearisation and modes equal to PointContact over a few steps (slide too)."""
    params = ContactParams()
    floor = Floor(1.05, 0.75, [FloorPatch(0.0, 0.2, 0.08, 0.05)])
    n = len(points)
    ref = PointContact(n, params)
    anchor = np.full(n, math.nan)
    sliding = np.zeros(n, dtype=np.bool_)
    slide_dir = np.zeros(n)
    cpar = np.array([params.k_normal, params.c_normal, 1.0 / params.damping_ramp,
                     params.k_tangent, params.c_tangent, 1.0 / params.v_stribeck,
                     params.v_stick])
    patches = np.array([[0.0, 0.2, 0.08, 0.05]])
    p = np.array(points, dtype=float)
    for k in range(steps):
        pos = np.stack((p[:, 0] + 0.01 * k * p[:, 2], p[:, 1]), axis=1)
        vel = p[:, 2:4] * (1.0 - 0.3 * k)
        kin = np.zeros((n, kernels.KIN_COLS))
        kin[:, 0:2] = pos
        kin[:, 2:4] = vel
        cont = np.empty((n, kernels.CONT_COLS))
        kernels.contact_law(kin, 0, n, cpar, np.array([1.05, 0.75]), patches, anchor,
                            sliding, slide_dir, cont)
        cf = ref.evaluate(pos, vel, floor)
        np.testing.assert_allclose(cont[:, 0:2], cf.force, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(cont[:, 2:4], cf.stiffness)
        np.testing.assert_allclose(cont[:, 4:6], cf.damping, rtol=1e-12)
        np.testing.assert_array_equal(cont[:, 6] > 0.5, cf.in_contact)
        np.testing.assert_array_equal(cont[:, 7] > 0.5, cf.sliding)
        np.testing.assert_array_equal(cont[:, 8], cf.mu_static)
        np.testing.assert_array_equal(sliding, ref.sliding)
        np.testing.assert_allclose(anchor, ref.anchor, rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 9), st.integers(0, 10_000))
def test_cholesky_solve_matches_numpy(n, seed):
    rng = np.random.default_rng(seed)
    m = rng.normal(size=(n, n))
    a = m @ m.T + n * np.eye(n)
    b = rng.normal(size=n)
    x = kernels.cholesky_solve(np.triu(a), b)     # the kernel reads the upper triangle only
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)


def test_cholesky_solve_rejects_an_indefinite_matrix():
    a = np.array([[1.0, 2.0], [2.0, 1.0]])
    assert not np.isfinite(kernels.cholesky_solve(a, np.ones(2))).any()


def test_python_reference_is_selectable(monkeypatch):
    monkeypatch.setenv("GAIT_SIM_KERNELS", "python")
    assert Trial(TrialConfig(duration=1.0, rate=100.0)).walker.integrator.compiled is False
    monkeypatch.setenv("GAIT_SIM_KERNELS", "numba")
    assert Trial(TrialConfig(duration=1.0, rate=100.0)).walker.integrator.compiled is True


def test_controller_kernel_equals_the_python_law():
    """gait_torques gives GaitController.torques bit for bit, through a slip and reaction."""
    # a 0.4 m patch: a recovered slide with a compensatory step (a 0.6 m patch's slide
    # overwhelms the reaction: no step)
    cfg = TrialConfig(duration=4.0, rate=100.0, seed=3,
                      slip=SlipConfig(side="left", step=1, mu_static=0.08, mu_dynamic=0.05,
                                      length=0.4))
    tr = Trial(cfg, compiled=True)
    ctl = tr.walker.controller
    compiled = ctl.torques_compiled
    seen = {"calls": 0, "reacting": 0, "double": 0}

    def checked(t, q, v, com, com_vel, ankle_x, loads):
        out = compiled(t, q, v, com, com_vel, ankle_x, loads)
        tau, kp, kd = ctl.torques(t, q, v, com, com_vel,
                                  {"left": ankle_x[0], "right": ankle_x[1]},
                                  {"left": loads[0], "right": loads[1]})
        np.testing.assert_array_equal(out, np.stack((tau, kp, kd)))
        seen["calls"] += 1
        seen["reacting"] += bool(ctl.state.reacting)
        seen["double"] += not (ctl.state.swing["left"] or ctl.state.swing["right"])
        return out

    ctl.torques_compiled = checked  # type: ignore[method-assign]
    for _ in tr.blocks():
        pass
    assert tr.summary.slips, "the trial must slip"
    # every branch of the law ran: slip reaction (the compensatory step lasts ~80 ms, from
    # the reaction onset to its touch-down), double stance
    assert seen["reacting"] > 40 and seen["double"] > 100 and seen["calls"] > 2000
