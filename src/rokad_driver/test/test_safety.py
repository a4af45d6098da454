"""Host safety state machine (pure, simulated time)."""

from __future__ import annotations

from rokad_driver.core.safety import HostSafety, SafetyConfig
from rokad_driver.core.states import Fault, RokadStateId

CFG = SafetyConfig(status_timeout=0.05, heartbeat_timeout=0.3)


def healthy(now: float = 1.0) -> HostSafety:
    s = HostSafety(CFG)
    s.status_ok(now)
    s.heartbeat_ok(now)
    s.device_report(now, 0, 0)
    return s


def arm(s: HostSafety, now: float = 1.0) -> None:
    assert s.arm(now).success
    s.device_report(now, 1, 0)  # the device follows (ARMED)


def test_no_assist_before_device_armed_and_handshake_timeout() -> None:
    s = healthy()
    assert s.arm(1.0).success
    s.status_ok(1.1)
    s.tick(1.1, assist_requested=True, command_stale=False)
    assert s.state == RokadStateId.ARMED  # device still reports DISARMED
    s.status_ok(1.21)
    s.tick(1.21, assist_requested=True, command_stale=False)
    assert s.state == RokadStateId.FAULT and s.latched & Fault.DEVICE
    assert "did not follow" in s.last_event


def test_disarmed_at_boot_and_arm_needs_status() -> None:
    s = HostSafety(CFG)
    assert s.state == RokadStateId.DISARMED and not s.assisting
    assert not s.arm(0.0).success
    s.status_ok(0.0)
    res = s.arm(0.01)
    assert not res.success and "heartbeat" in res.message
    s.heartbeat_ok(0.01)
    assert s.arm(0.01).success and s.state == RokadStateId.ARMED


def test_arm_refused_while_device_faulted() -> None:
    s = healthy()
    s.device_report(1.0, 3, int(Fault.DEVICE))
    res = s.arm(1.0)
    assert not res.success and "device in FAULT" in res.message


def test_assist_cycle_and_stale_command_not_latched() -> None:
    s = healthy()
    arm(s)
    s.tick(1.0, assist_requested=True, command_stale=False)
    assert s.state == RokadStateId.ASSISTING
    s.tick(1.01, assist_requested=False, command_stale=True)
    assert s.state == RokadStateId.ARMED and s.faults & Fault.STALE_COMMAND
    assert s.last_event == "stale AssistCommand"
    s.tick(1.02, assist_requested=True, command_stale=False)
    assert s.state == RokadStateId.ASSISTING and not s.faults & Fault.STALE_COMMAND


def test_stale_status_latches_within_timeout() -> None:
    s = healthy(1.0)
    arm(s)
    s.tick(1.0 + 0.049, True, False)
    assert s.state == RokadStateId.ASSISTING
    s.tick(1.0 + 0.0501, True, False)
    assert s.state == RokadStateId.FAULT and s.latched & Fault.STALE_STATUS
    # a fresh status does not unlatch
    s.status_ok(1.1)
    s.tick(1.1, True, False)
    assert s.state == RokadStateId.FAULT
    assert not s.arm(1.1).success
    assert s.clear_fault(1.1).success and s.state == RokadStateId.DISARMED
    assert s.clear_fault_active(1.15) and not s.clear_fault_active(1.3)


def test_stale_status_while_disarmed_is_a_warning() -> None:
    s = healthy(1.0)
    s.tick(2.0, False, True)
    assert s.state == RokadStateId.DISARMED and s.faults & Fault.STALE_STATUS
    assert not s.latched


def test_clear_fault_refused_while_status_stale() -> None:
    s = healthy(1.0)
    s.fault(1.0, Fault.CRC, "crc")
    assert not s.clear_fault(2.0).success


def test_estop_latches_from_any_state() -> None:
    for state_setup in ("disarmed", "assisting", "fault"):
        s = healthy()
        if state_setup == "assisting":
            arm(s)
            s.tick(1.0, True, False)
        if state_setup == "fault":
            s.fault(1.0, Fault.CAN_ERROR, "x")
        s.estop(1.0, "test")
        assert s.state == RokadStateId.ESTOP and not s.assisting
        s.arm(1.0)
        assert s.state == RokadStateId.ESTOP


def test_device_fault_and_estop_propagate() -> None:
    s = healthy()
    arm(s)
    s.device_report(1.0, 3, int(Fault.LIMIT))
    assert s.state == RokadStateId.FAULT and s.latched & Fault.DEVICE
    s2 = healthy()
    s2.device_report(1.0, 4, int(Fault.ESTOP))
    assert s2.state == RokadStateId.ESTOP


def test_disarm_and_deactivate() -> None:
    s = healthy()
    arm(s)
    s.tick(1.0, True, False)
    assert s.disarm(1.0).success and s.state == RokadStateId.DISARMED
    s.arm(1.0)
    s.deactivate(1.0, "lifecycle")
    assert s.state == RokadStateId.DISARMED
    s.fault(1.0, Fault.BUS_OFF, "bus")
    s.disarm(1.0)
    assert s.state == RokadStateId.FAULT  # latched faults survive disarm


def test_only_assisting_is_unsafe() -> None:
    s = healthy()
    assert not s.assisting
    arm(s)
    assert not s.assisting and s.armed
    s.tick(1.0, True, False)
    assert s.assisting
