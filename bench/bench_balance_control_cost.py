"""Cost of one balance_control step (issue 6: at most 50 us median).

Prints the median and p99 wall time of (a) the hybrid controller step alone and (b) the full
recovery step (phase tracker + estimator + controller + assist planner) on a replayed slip
sequence, on this machine.
"""

from __future__ import annotations

import math
import statistics
import time

from balance_control.core.controller import HybridRecoveryController, Phase
from balance_control.core.recovery import BalanceRecovery
from balance_control.params import build_recovery_config, default_values


def _percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def bench_controller(n: int = 20000) -> list[float]:
    cfg = build_recovery_config(default_values())
    ctrl = HybridRecoveryController(cfg.lip, cfg.controller)
    phases = [Phase.S1, Phase.S3, Phase.S4, Phase.S2]
    costs = []
    for i in range(n):
        phase = phases[(i // 250) % 4]
        t0 = time.perf_counter()
        ctrl.step(0.001 * i, phase, -0.3 + 1e-5 * i % 0.2, 0.8, 1.1, zmp_measured=0.02)
        costs.append(time.perf_counter() - t0)
    return costs


def bench_recovery(n: int = 20000) -> list[float]:
    rec = BalanceRecovery(build_recovery_config(default_values()))
    costs = []
    for i in range(n):
        t = 1.0 + 0.001 * i
        cycle = (i % 1000) * 0.001
        slipping = 0.1 <= cycle < 0.45
        rec.on_slip_state("right", t, True, slipping, t - cycle + 0.1 if cycle >= 0.1 else 0.0,
                          t - cycle, 0.05 * cycle, 0.6 if slipping else 0.0, 0.1, -0.2, 1.2)
        rec.on_contact_patch("right", t, True, 0.06, 600.0)
        rec.on_slip_state("left", t, cycle < 0.1, False, 0.0, t - cycle - 0.5, 0.0, 0.0,
                          -0.2, 0.1, 1.2)
        rec.on_contact_patch("left", t, cycle < 0.1, 0.15, 200.0)
        t0 = time.perf_counter()
        rec.step(t)
        costs.append(time.perf_counter() - t0)
    return costs


def main() -> None:
    for name, fn in (("controller step (HybridRecoveryController.step)", bench_controller),
                     ("recovery step (phases + estimator + controller + assist)", bench_recovery)):
        costs = fn()
        med = statistics.median(costs) * 1e6
        p99 = _percentile(costs, 0.99) * 1e6
        print(f"{name}: median {med:.1f} us, p99 {p99:.1f} us over {len(costs)} steps"
              f" ({'OK' if med <= 50.0 else 'ABOVE'} the 50 us budget)")
    assert not math.isnan(med)


if __name__ == "__main__":
    main()
