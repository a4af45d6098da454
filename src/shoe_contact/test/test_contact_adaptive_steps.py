"""Linearly implicit kicks and the step-size controller of the implicit kicks (issue 5 s6)."""

from __future__ import annotations

import dataclasses
import functools
import sys
from pathlib import Path

import numpy as np
import pytest
from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.fingertip import FingertipRun, run_fingertip, running_in_setup
from shoe_contact.core.lugre_verlet import VerletLugreNetwork

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_contact_running_in import _window  # the cycle read-out of the profile


@functools.lru_cache(maxsize=1)
def _iterated_run() -> FingertipRun:
    """3 s of the profile with the iterated kicks at the fixed step (shared by two tests)."""
    return run_fingertip(running_in_setup(linear_kicks=False), 3.0, sample=0.01,
                         profile_every=1.0)


def _network(adaptive: float | None, step_factor: float = 0.19,
             step_range: tuple[float, float] = (0.095, 0.6)) -> VerletLugreNetwork:
    setup = running_in_setup(slaved_unloaded=False)
    net, _, _ = setup.build()
    return VerletLugreNetwork(net.K, net.p, net.f_z, step_factor=step_factor,
                              running_in=setup.running_in, implicit_friction=True,
                              adaptive_tolerance=adaptive, adaptive_step_range=step_range)


def test_pinned_controller_equals_the_fixed_step_kernel() -> None:
    # η so small that every step sits at the lower bound: the same steps as the fixed kernel
    # at that step (same predictors and Newton stop), so the same trajectory to round-off
    fixed = _network(None, step_factor=0.1)
    pinned = _network(1e-12, step_factor=0.1, step_range=(0.1, 0.3))
    assert pinned._ctl[2] == pytest.approx(fixed.h_max, rel=1e-12)
    sd = np.array([8.8e-4, 0.0])
    for _ in range(20):
        duration = 10 * fixed.h_max
        assert pinned.advance(duration, sd) == fixed.advance(duration, sd) == 10
    for a, b in ((pinned.u, fixed.u), (pinned.v, fixed.v), (pinned.z, fixed.z),
                 (pinned.impulse, fixed.impulse), (pinned.distance, fixed.distance)):
        assert np.allclose(a, b, rtol=0, atol=1e-10 * max(float(np.abs(b).max()), 1e-30))


def test_controller_integrates_the_duration_and_uses_its_range() -> None:
    net = _network(0.01)
    sd = np.array([8.8e-4, 0.0])
    lo, hi = net._ctl[2], net._ctl[3]
    seen = []
    steps = 0
    for _ in range(500):  # 1 s: partial slip, the first whole slip and its avalanche
        steps += net.advance(0.002, sd)
        seen.append(net._ctl[0])
    assert net.time == pytest.approx(1.0)
    assert net.s[0] == pytest.approx(8.8e-4 * 1.0, rel=1e-9)
    assert min(seen) == pytest.approx(lo) and max(seen) == pytest.approx(hi)
    assert steps < 0.8 * 1.0 / _network(None).h_max  # fewer steps than the fixed 0.19
    assert net.kicks == 2 * steps and net.newton_updates >= net.kicks


def test_adaptive_cycle_agrees_with_the_fixed_step() -> None:
    # the profile's first cycles (1-3 s), controller at η = 0.01 against the fixed step 0.19
    # (both with the iterated kicks)
    # (measured on 20 s runs: 4-6 s 5.76 vs 5.62 N, 15-20 s 6.85 vs 6.95 N); at η = 0.05 the
    # avalanches are not resolved and the cycle collapses to the coarse-step ~4.2 N branch
    fixed = _iterated_run()
    adapt = run_fingertip(dataclasses.replace(running_in_setup(linear_kicks=False),
                                              adaptive_tolerance=0.01),
                          3.0, sample=0.01, profile_every=1.0)
    a_f, t_f, k_f = _window(fixed.t, fixed.friction, 1.0, 3.0)
    a_a, t_a, k_a = _window(adapt.t, adapt.friction, 1.0, 3.0)
    assert adapt.steps < 0.75 * fixed.steps
    assert a_a == pytest.approx(a_f, rel=0.08)
    assert t_a == pytest.approx(t_f, rel=0.05)
    assert k_a == pytest.approx(k_f, rel=0.02)
    assert float(np.mean(adapt.friction)) == pytest.approx(float(np.mean(fixed.friction)),
                                                           rel=0.01)


def test_linear_kicks_against_the_converged_reference() -> None:
    # one Newton update per kick from the extrapolated speed: its error is that of one
    # Newton step, O(predictor error^2). Measured against the bisection reference: slow drag
    # (the profile's 0.88 mm/s, 0.1 s) 7e-12; fast drag (30 mm/s, 10 ms) u 2e-9, v 2e-7.
    # Here 10 ms and 5 ms (the numpy reference bisects every kick: ~1 s per 1000 steps)
    setup = running_in_setup(slaved_unloaded=False)
    net, _, _ = setup.build()
    for sd, dur, tol_u, tol_v in ((np.array([8.8e-4, 0.0]), 0.005, 1e-9, 1e-9),
                                  (np.array([0.03, 0.01]), 0.0025, 1e-6, 1e-4)):
        a = VerletLugreNetwork(net.K, net.p, net.f_z, 0.19, running_in=setup.running_in,
                               implicit_friction=True, kick_updates=1)
        b = VerletLugreNetwork(net.K, net.p, net.f_z, 0.19, running_in=setup.running_in,
                               implicit_friction=True, compiled=False)
        for _ in range(2):
            a.advance(dur, sd)
            b.advance(dur, sd)
        assert a.newton_updates == a.kicks
        for x, y, tol in ((a.u, b.u, tol_u), (a.z, b.z, tol_u), (a.impulse, b.impulse, tol_u),
                          (a.v, b.v, tol_v)):
            assert np.allclose(x, y, rtol=0, atol=tol * float(np.abs(y).max()))


def test_linear_kicks_keep_the_cycle() -> None:
    # the profile's default (linearly implicit kicks) against the iterated kicks, 1-3 s
    # (measured on 20 s runs: 4-6 s 5.74 vs 5.62 N, 15-20 s 6.87 vs 6.95 N)
    it = _iterated_run()
    lin = run_fingertip(running_in_setup(slaved_unloaded=False), 3.0, sample=0.01,
                        profile_every=1.0)
    a_i, t_i, k_i = _window(it.t, it.friction, 1.0, 3.0)
    a_l, t_l, k_l = _window(lin.t, lin.friction, 1.0, 3.0)
    assert lin.steps == it.steps
    assert a_l == pytest.approx(a_i, rel=0.08)
    assert t_l == pytest.approx(t_i, rel=0.05)
    assert k_l == pytest.approx(k_i, rel=0.02)


def test_bad_adaptive_settings() -> None:
    setup = running_in_setup(slaved_unloaded=False)
    net, _, _ = setup.build()
    with pytest.raises(ModelParameterError, match="implicit_friction"):
        VerletLugreNetwork(net.K, net.p, net.f_z, adaptive_tolerance=0.01)
    with pytest.raises(ModelParameterError, match="> 0"):
        VerletLugreNetwork(net.K, net.p, net.f_z, implicit_friction=True,
                           adaptive_tolerance=-1.0)
    with pytest.raises(ModelParameterError, match="kick_updates"):
        VerletLugreNetwork(net.K, net.p, net.f_z, implicit_friction=True,
                           adaptive_tolerance=0.01, kick_updates=1)
    with pytest.raises(ModelParameterError, match="kick_updates"):
        VerletLugreNetwork(net.K, net.p, net.f_z, implicit_friction=True, kick_updates=0)
    for bad in ((0.3, 0.2), (0.0, 0.3), (0.1, 0.9)):  # 0.9: beyond the single-root bound
        with pytest.raises(ModelParameterError, match="adaptive_step_range"):
            VerletLugreNetwork(net.K, net.p, net.f_z, implicit_friction=True,
                               running_in=setup.running_in, adaptive_tolerance=0.01,
                               adaptive_step_range=bad)
