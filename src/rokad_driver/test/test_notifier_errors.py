"""A failing CAN receive reaches the host core through the listener's on_error (no ROS init)."""

from __future__ import annotations

import time
from typing import Any

import can
from rokad_driver.core.host import RokadHost
from rokad_driver.core.protocol import RokadProtocol
from rokad_driver.core.states import Fault, RokadStateId
from rokad_driver.driver_node import _RxListener


class BrokenBus(can.BusABC):
    """A bus whose receive fails like an interface that went down."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(channel="broken", **kwargs)
        self.calls = 0

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        raise can.CanOperationError("interface down")

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        self.calls += 1
        time.sleep(0.001)
        raise can.CanOperationError("read failed: network is down")


def test_receive_error_latches_can_fault() -> None:
    host = RokadHost(RokadProtocol())
    assert host.safety.state == RokadStateId.DISARMED
    listener = _RxListener(host)
    bus = BrokenBus()
    notifier = can.Notifier(bus, [listener], timeout=0.01)
    try:
        end = time.monotonic() + 2.0
        while listener.errors == 0 and time.monotonic() < end:
            time.sleep(0.005)
    finally:
        notifier.stop(timeout=1.0)
        bus.shutdown()
    assert listener.errors >= 1
    assert host.safety.state == RokadStateId.FAULT
    assert host.safety.latched & Fault.CAN_ERROR
    assert "CAN receive failed" in host.safety.last_event


def test_send_error_latches_bus_off() -> None:
    host = RokadHost(RokadProtocol())
    host.on_send_error(can.CanOperationError("No buffer space available"), 1.0)
    assert host.safety.state == RokadStateId.FAULT and host.safety.latched & Fault.BUS_OFF
