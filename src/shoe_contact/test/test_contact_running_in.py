"""Running-in friction of the LuGre/beam network (issue 5 s5; seed ch. 3.4.2, last paragraph)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from shoe_contact.core.errors import ModelParameterError
from shoe_contact.core.fingertip import (
    FingertipSetup,
    run_fingertip,
    running_in_setup,
    stick_slip_cycles,
)
from shoe_contact.core.lugre import LugreParams
from shoe_contact.core.lugre_verlet import RunningIn, VerletLugreNetwork, implicit_step_cap


def _one_beam(mu_s0: float, mu_c0: float, d_c: float,
              compiled: bool = True) -> tuple[VerletLugreNetwork, LugreParams]:
    p = LugreParams.from_totals(1, 7e-3, 7.38e4, 1e6, 5.0, 0.76, 0.57, 0.002, 2.0, 0.0)
    net = VerletLugreNetwork(sp.csr_matrix((2, 2)), p, np.array([80.0]), compiled=compiled,
                             running_in=RunningIn(mu_s0, mu_c0, d_c))
    return net, p


def test_static_level_rises_with_the_sliding_distance_towards_table_3_1() -> None:
    # one beam dragged at constant speed: its sliding distance grows with the travelled path
    # and the friction follows the steady state (3.9) of the CURRENT coefficients
    net, p = _one_beam(0.40, 0.30, 2e-3)
    v = 0.01  # 5 v_s: the steady friction is ~μ_C(d) f_z
    mu_s, mu_c = net.coefficients()
    assert mu_s[0] == pytest.approx(0.40) and mu_c[0] == pytest.approx(0.30)
    last_mu = 0.40
    tip_path = 0.0
    u_prev = 0.0
    for _ in range(40):
        net.advance(0.05, np.array([v, 0.0]))
        tip_path += abs(float(net.u[0, 0]) - u_prev)
        u_prev = float(net.u[0, 0])
        mu_s, mu_c = net.coefficients()
        assert mu_s[0] >= last_mu  # monotone
        last_mu = float(mu_s[0])
        assert mu_c[0] <= mu_s[0] <= 0.76
    d = float(net.distance[0])
    # the distance is the tip's path on the floor (it only moves forwards here)
    assert d == pytest.approx(tip_path, rel=1e-3)
    # the stage went 2 v; the tip lags it by the bending deflection that carries the
    # sliding friction, f_f / k_b
    assert d == pytest.approx(v * 2.0 - float(net.total_friction[0]) / p.k_b, rel=2e-3)
    # 10 d_c slid: within e^-10 of Table 3.1
    assert mu_s[0] == pytest.approx(0.76, abs=0.36 * np.exp(-9.0))
    assert mu_c[0] == pytest.approx(0.57, abs=0.27 * np.exp(-9.0))
    g = mu_c[0] + (mu_s[0] - mu_c[0]) * np.exp(-((v / p.v_s) ** 2))
    assert net.total_friction[0] == pytest.approx(80.0 * g + p.sigma2 * v, rel=2e-3)


def test_friction_after_one_decay_distance_is_between_the_levels() -> None:
    # stop the drag when the beam has slid ~d_c: μ there is 1 - e^-1 of the way (from the
    # distance the network recorded), and the sliding friction is that μ_C times f_z
    net, p = _one_beam(0.38, 0.285, 4e-3)
    v = 0.02
    net.advance(0.2, np.array([v, 0.0]))
    d = float(net.distance[0])
    assert 0.8 * 4e-3 < d < 1.05 * 4e-3
    frac = 1.0 - np.exp(-d / 4e-3)
    mu_c = 0.285 + (0.57 - 0.285) * frac
    assert net.total_friction[0] == pytest.approx(80.0 * mu_c + p.sigma2 * v, rel=3e-3)


def test_no_change_gives_the_constant_network() -> None:
    # μ_0 = μ_∞: the running-in kernel reproduces the constant-coefficient kernel
    net, _, _ = FingertipSetup().build()
    sd = np.array([0.02, 0.005])
    a = VerletLugreNetwork(net.K, net.p, net.f_z)
    b = VerletLugreNetwork(net.K, net.p, net.f_z,
                           running_in=RunningIn(net.p.mu_s, net.p.mu_c, 1e-3))
    for _ in range(5):
        a.advance(0.01, sd)
        b.advance(0.01, sd)
    assert np.allclose(a.u, b.u, rtol=1e-12, atol=1e-15)
    assert np.allclose(a.impulse, b.impulse, rtol=1e-12, atol=1e-15)
    assert np.all(a.distance == 0.0) and np.all(b.distance > 0.0)
    assert np.array_equal(a.slipping(), b.slipping())


@settings(max_examples=10, deadline=None)
@given(st.floats(0.1, 0.76), st.floats(0.3, 1.0), st.floats(1e-4, 1e-2), st.floats(1e-3, 5e-2),
       st.floats(-1.0, 1.0))
def test_running_in_kernel_equals_reference(mu_s0: float, c_frac: float, d_c: float,
                                            speed: float, direction: float) -> None:
    net, _, _ = FingertipSetup().build()
    ri = RunningIn(mu_s0, c_frac * mu_s0, d_c)
    sd = speed * np.array([np.cos(direction), np.sin(direction)])
    a = VerletLugreNetwork(net.K, net.p, net.f_z, running_in=ri)
    b = VerletLugreNetwork(net.K, net.p, net.f_z, running_in=ri, compiled=False)
    dur = 300 * a.h_max
    a.advance(dur, sd)
    b.advance(dur, sd)
    for x, y in ((a.u, b.u), (a.z, b.z), (a.impulse, b.impulse)):
        assert np.allclose(x, y, rtol=1e-7, atol=1e-8 * max(float(np.abs(y).max()), 1e-15))
    assert np.allclose(a.distance, b.distance, rtol=1e-7,
                       atol=1e-8 * max(float(b.distance.max()), 1e-15))


def test_bad_running_in() -> None:
    net, _, _ = FingertipSetup().build()
    for ri in (RunningIn(0.4, 0.5, 1e-3), RunningIn(0.4, 0.3, 0.0),
               RunningIn(float("nan"), 0.3, 1e-3), RunningIn(0.4, -0.1, 1e-3)):
        with pytest.raises(ModelParameterError):
            VerletLugreNetwork(net.K, net.p, net.f_z, running_in=ri)
    with pytest.raises(ModelParameterError):
        dataclasses.replace(FingertipSetup(), scheme="exponential",
                            running_in=RunningIn(0.4, 0.3, 1e-3)).build_network()
    p = RunningIn.proportional(net.p, 0.5, 2e-3)
    assert (p.mu_s0, p.mu_c0) == pytest.approx((0.38, 0.285))


def test_fingertip_records_the_patch_level() -> None:
    # off: the records are the constants; on: the load-weighted μ_S starts at μ_S0 and rises
    off = run_fingertip(FingertipSetup(), 0.5, sample=0.01, profile_every=0.25)
    assert np.all(off.static_level == 0.76) and np.all(off.sliding_distance == 0.0)
    on = run_fingertip(dataclasses.replace(running_in_setup(), step_factor=0.19), 1.5,
                       sample=0.01, profile_every=0.25)
    ri = running_in_setup().running_in
    assert ri is not None
    assert on.static_level[0] == pytest.approx(ri.mu_s0, abs=2e-3)
    assert np.all(np.diff(on.static_level) >= -1e-12)
    assert on.static_level[-1] > ri.mu_s0 + 0.02 and on.static_level[-1] < 0.76
    assert np.all(on.kinetic_level <= on.static_level)
    assert on.sliding_distance[-1] > 0.3e-3  # the patch slid (whole slip ~1 s)


def _window(t: np.ndarray, f: np.ndarray, lo: float, hi: float) -> tuple[float, float, float]:
    """Median amplitude, mean period and median stick slope of the cycles peaking in [lo, hi]."""
    cyc = stick_slip_cycles(t, f, min_drop=0.5)
    sel = np.flatnonzero((cyc.peak_times >= lo) & (cyc.peak_times <= hi))
    assert sel.size >= 3
    slopes = []
    for i in sel:
        a = int(np.searchsorted(t, cyc.peak_times[i]))
        b = int(np.searchsorted(t, cyc.peak_times[i] + cyc.periods[i]))
        trough = a + int(np.argmin(f[a:b + 1]))
        slopes.append((f[b] - f[trough]) / (t[b] - t[trough]))
    span = cyc.peak_times[sel[-1]] + cyc.periods[sel[-1]] - cyc.peak_times[sel[0]]
    return float(np.median(cyc.amplitudes[sel])), float(span / sel.size), float(np.median(slopes))


def test_profile_is_the_session7_setting_and_session6_stays_reachable() -> None:
    # the figures' setting (session 7): linear kicks, slaved unloaded beams, step factor 0.38
    # with the constants identified for that integrator; the step stays under the kick's cap
    # with a 5 % margin (the robustness checks of docs "Session 7" run at 0.361 and 0.399)
    prof = running_in_setup()
    assert prof.implicit_friction and prof.kick_updates == 1 and prof.refine_unloaded
    assert prof.step_factor == 0.38 and prof.youngs_modulus == 4.52e5
    assert prof.running_in is not None
    assert (prof.running_in.mu_s0, prof.running_in.mu_c0, prof.running_in.distance) == \
        pytest.approx((0.645 * 0.76, 0.645 * 0.57, 7.47e-3), rel=1e-12)
    net, _, _ = prof.build_network()
    assert isinstance(net, VerletLugreNetwork)
    assert net.h_max == pytest.approx(2.0 * 0.38 / net.omega_max, rel=1e-12)  # not capped
    assert 1.05 * net.h_max < implicit_step_cap(net.p, prof.running_in)
    # slaved_unloaded=False: the session-6 setting, field for field
    old = running_in_setup(slaved_unloaded=False)
    base = FingertipSetup()
    assert old == dataclasses.replace(
        base, youngs_modulus=4.34e5, sigma1_total=557.0, step_factor=0.19,
        implicit_friction=True, kick_updates=1,
        running_in=RunningIn(0.61 * base.mu_s, 0.61 * base.mu_c, 5.1e-3))
    # the other schemes keep the session-5 constants whatever slaved_unloaded says
    for kw in ({"linear_kicks": False}, {"mirror": True}, {"explicit_damping": True}):
        a = running_in_setup(**kw)  # type: ignore[arg-type]
        assert a == running_in_setup(slaved_unloaded=False, **kw)  # type: ignore[arg-type]
        assert a.youngs_modulus == 4.34e5 and not a.refine_unloaded


def test_fingertip_profile_transient_cycle_and_growth() -> None:
    # seed Fig. 3.5(c): transient cycles (~5 s) of 6.5 N / 0.145 s, growing with the sliding
    # distance at a constant stick slope; the steady figures (15-20 s) take a 20 s run and are
    # printed by bench/bench_shoe_contact_running_in.py. The profile is the session-7 setting
    # and it is read as the bench reads it: the bench's 2 ms samples (so the same steps, the
    # same trajectory: a run's cycles depend on the symmetry-broken state it lands in, and
    # 10 ms samples take other steps) averaged to the sensor's 100 Hz. Measured: 4-6 s
    # 5.83 N / 0.159 s, 1-3 s 4.78 N / 0.132 s (with 10 ms samples 5.38 / 0.152, 4.65 / 0.133)
    run = run_fingertip(running_in_setup(), 6.0, sample=0.002, profile_every=1.0)
    n10 = run.t.size // 5
    t10 = run.t[4:5 * n10:5]
    f10 = run.friction[:5 * n10].reshape(n10, 5).mean(axis=1)
    a_tr, t_tr, k_tr = _window(t10, f10, 4.0, 6.0)
    assert a_tr == pytest.approx(6.5, rel=0.2) and t_tr == pytest.approx(0.145, rel=0.2)
    a_1, t_1, k_1 = _window(t10, f10, 1.0, 3.0)
    # the cycle grows (the constant-coefficient network grows by ~10 % from 1-3 s to 4-6 s
    # while it settles, bench --no-running-in) ...
    assert a_tr > 1.15 * a_1 and t_tr > 1.08 * t_1
    assert k_tr == pytest.approx(k_1, rel=0.05)  # ... at a constant stick slope
