"""Fault injection through host core + simulated device in simulated time (deterministic).

Each fault must bring BOTH sides to the safe state within two watchdog periods, and after
clear_fault + arm the assist must restart from a zero setpoint (no jerk).
"""

from __future__ import annotations

from collections.abc import Callable

import can
import pytest
from rokad_driver.core.device import DeviceParams
from rokad_driver.core.host import HostConfig, RokadHost
from rokad_driver.core.link import SimulatedLink, feedforward_target
from rokad_driver.core.protocol import RokadProtocol
from rokad_driver.core.safety import SafetyConfig
from rokad_driver.core.states import Fault, RokadStateId

PROTO = RokadProtocol()
HOST_STATUS_TIMEOUT = 0.05
HOST_COMMAND_TIMEOUT = 0.1
DEVICE_COMMAND_TIMEOUT = 0.05
PERIOD = 0.002
TORQUE = 30.0


def make_link() -> SimulatedLink:
    lk = SimulatedLink(
        PROTO,
        HostConfig(command_timeout=HOST_COMMAND_TIMEOUT,
                   safety=SafetyConfig(status_timeout=HOST_STATUS_TIMEOUT)),
        # the wearer co-contracts (knee stiffness 200 N m/rad): the assist deflects, not flings
        DeviceParams(command_timeout=DEVICE_COMMAND_TIMEOUT, human_stiffness=200.0),
        command_period=PERIOD)
    lk.arm_and_assist(TORQUE, settle=0.3)
    assert lk.device.state == RokadStateId.ASSISTING
    assert lk.device.spring_torque > 0.5 * TORQUE
    return lk


def stop_commands(lk: SimulatedLink) -> None:
    lk.target = None


def inject(name: str) -> Callable[[SimulatedLink], None]:
    def apply(lk: SimulatedLink) -> None:
        setattr(lk.device.inject, name, True)
    return apply


# (scenario, injection, host bound, device bound, expected host fault bit)
SCENARIOS: list[tuple[str, Callable[[SimulatedLink], None], float, float, Fault]] = [
    ("stale_command", stop_commands, 2 * HOST_COMMAND_TIMEOUT, 2 * HOST_COMMAND_TIMEOUT,
     Fault.STALE_COMMAND),
    ("drop_status", inject("drop_status"), 2 * HOST_STATUS_TIMEOUT, 2 * HOST_STATUS_TIMEOUT,
     Fault.STALE_STATUS),
    ("drop_heartbeat", inject("drop_heartbeat"), 2 * 0.3, 2 * 0.3, Fault.STALE_STATUS),
    ("corrupt_crc", inject("corrupt_crc"), 2 * PERIOD, 3 * PERIOD, Fault.CRC),
    ("freeze_counter", inject("freeze_counter"), 2 * PERIOD, 3 * PERIOD, Fault.COUNTER),
    ("error_frame", inject("error_frame"), 2 * PERIOD, 3 * PERIOD, Fault.CAN_ERROR),
    ("bus_off", inject("bus_off"), 2 * PERIOD, 2 * DEVICE_COMMAND_TIMEOUT, Fault.BUS_OFF),
    ("drop_commands", inject("drop_commands"), 2 * DEVICE_COMMAND_TIMEOUT,
     2 * DEVICE_COMMAND_TIMEOUT, Fault.DEVICE),
    ("motor_fault", inject("motor_fault"), 2 * PERIOD, 2 * PERIOD, Fault.DEVICE),
    ("estop_button", inject("estop_button"), 2 * PERIOD, 2 * PERIOD, Fault.ESTOP),
    ("host_estop", lambda lk: lk.host.estop(lk.t, "test"), PERIOD, 2 * PERIOD, Fault.ESTOP),
    ("disarm", lambda lk: lk.host.disarm(lk.t, "test"), PERIOD, 2 * PERIOD, Fault.NONE),
    ("deactivate", lambda lk: lk.host.deactivate(lk.t, "test"), PERIOD, 2 * PERIOD,
     Fault.NONE),
]


@pytest.mark.parametrize(("name", "fault", "host_bound", "dev_bound", "bit"), SCENARIOS,
                         ids=[s[0] for s in SCENARIOS])
def test_fault_reaches_safe_state(name: str, fault: Callable[[SimulatedLink], None],
                                  host_bound: float, dev_bound: float, bit: Fault) -> None:
    lk = make_link()
    t_fault = lk.t
    fault(lk)
    res = lk.run_until_safe(t_fault, horizon=1.0)
    assert res.host is not None and res.host <= host_bound + 1e-9, res
    assert res.device is not None and res.device <= dev_bound + 1e-9, res
    # the device never applies more than what was commanded before the fault
    assert res.applied_peak <= TORQUE + 1e-6
    assert res.torque_peak <= 1.1 * TORQUE
    if bit:
        assert lk.host.safety.faults & bit, lk.host.safety.faults
    # the safe state holds: motor off, clutch released after its release delay
    lk.run(0.05)
    assert lk.device.current == 0.0 and lk.device.spring_torque == 0.0
    assert not lk.host.safety.assisting


@pytest.mark.parametrize("name", ["corrupt_crc", "freeze_counter", "drop_status", "motor_fault",
                                  "estop_button"])
def test_recovery_after_clear_and_rearm_has_no_jerk(name: str) -> None:
    lk = make_link()
    setattr(lk.device.inject, name, True)
    lk.run(0.2)
    assert lk.host.safety.state in (RokadStateId.FAULT, RokadStateId.ESTOP)
    assert not lk.host.arm(lk.t).success  # latched
    setattr(lk.device.inject, name, False)
    lk.run(0.05)
    assert lk.host.clear_fault(lk.t, "test").success
    lk.run(0.1)
    assert lk.device.state == RokadStateId.DISARMED, lk.device.last_event
    # assist command still present while re-arming: the device must start from zero
    assert lk.host.arm(lk.t).success
    applied = []
    springs = []
    for _ in range(100):
        lk.cycle()
        applied.append(lk.device.applied_torque)
        springs.append(lk.device.spring_torque)
    assert lk.device.state == RokadStateId.ASSISTING
    first = next(i for i, a in enumerate(applied) if a != 0.0)
    # slew-limited rise (4500 N m/s at 2 ms: at most 9 N m per command period)
    steps = [abs(b) - abs(a) for a, b in zip(applied[first - 1:], applied[first:], strict=False)]
    assert max(steps) <= 4500.0 * PERIOD + 1e-6
    assert abs(springs[first - 1]) < 0.5  # spring relaxed at engagement
    assert max(springs) == pytest.approx(TORQUE, rel=0.15)


def test_host_never_sends_torque_when_device_status_is_missing() -> None:
    lk = SimulatedLink(PROTO)
    lk.device.inject.drop_status = True
    lk.run(0.1)
    assert not lk.host.arm(lk.t).success
    lk.target = lambda t: feedforward_target(t, 50.0)
    lk.run(0.2)
    assert lk.device.telemetry.max_applied_torque == 0.0


def test_second_host_on_the_bus_is_a_fault() -> None:
    lk = make_link()
    intruder = RokadHost(PROTO)
    for frame in intruder.tick(lk.t, lk.t):
        lk.host.on_can_message(frame, lk.t)
    assert lk.host.safety.state == RokadStateId.FAULT
    assert "another host" in lk.host.safety.last_event
    lk.run(0.01)
    assert not lk.host.safety.assisting and lk.device.state != RokadStateId.ASSISTING


def test_foreign_frames_are_ignored() -> None:
    lk = make_link()
    lk.host.on_can_message(can.Message(arbitration_id=0x3FF, data=bytes(8),
                                       is_extended_id=False), lk.t)
    lk.host.on_can_message(can.Message(arbitration_id=0x100, data=bytes(8),
                                       is_extended_id=True), lk.t)
    lk.cycle()
    assert lk.host.safety.assisting and lk.host.counts["foreign_frames"] == 2


def test_command_expired_on_arrival_is_reported_and_not_used() -> None:
    lk = make_link()
    lk.target = None
    lk.run(0.2)
    old = feedforward_target(lk.t - 1.0, 40.0)  # stamped 1 s ago, duration 0.1 s
    lk.host.set_target(old, lk.t, ros_now=lk.t)
    lk.run(0.02)
    assert lk.host.counts["expired_on_arrival"] == 1
    assert "expired on arrival" in lk.host.last_command_problem
    assert not lk.host.safety.assisting and lk.device.applied_torque == 0.0


def test_host_estop_then_clear_rearms_both_sides() -> None:
    lk = make_link()
    lk.host.estop(lk.t, "operator")
    lk.run(0.05)
    assert lk.device.state == RokadStateId.ESTOP and lk.host.safety.state == RokadStateId.ESTOP
    assert lk.host.clear_fault(lk.t, "operator").success
    lk.run(0.1)
    assert lk.device.state == RokadStateId.DISARMED, lk.device.last_event
    assert lk.host.arm(lk.t).success
    lk.run(0.2)
    assert lk.device.state == RokadStateId.ASSISTING and lk.host.safety.assisting
