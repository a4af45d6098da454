"""rokad_mock: rokad_driver and rokad_sim in ONE process on python-can's virtual bus.

python-can's ``virtual`` interface is an in-process queue per channel: two processes never
see each other's frames. The mock-bus setup therefore runs both nodes in one process and one
SingleThreadedExecutor (this module, also used by the tests and the benches). On a machine
with SocketCAN run ``rokad_driver`` and ``rokad_sim`` as separate processes with
``interface:=socketcan channel:=vcan0`` instead.

Parameters come from the usual ``--ros-args --params-file config/rokad_driver.yaml
--params-file config/rokad_sim.yaml``; the CAN channel of both is forced to the same value.
"""

from __future__ import annotations

import uuid
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from rokad_driver.driver_node import RokadDriverNode
from rokad_driver.sim_node import RokadSimNode
from rokad_driver.threads import (
    collect_before_threads,
    prepare_to_spin,
    python_signal_handlers,
)


def make_pair(context: Context | None = None, channel: str | None = None,
              driver_params: dict[str, Any] | None = None,
              sim_params: dict[str, Any] | None = None) -> tuple[RokadDriverNode, RokadSimNode]:
    """Create a simulated device and a driver on a shared virtual CAN channel.

    The device is created first so the driver finds a live bus when it configures.

    Args:
        context: rclpy context (None = the default one).
        channel: virtual channel name (None = a unique one).
        driver_params: parameter overrides of rokad_driver.
        sim_params: parameter overrides of rokad_sim.
    """
    chan = channel or f"rokad_{uuid.uuid4().hex[:8]}"
    common = {"interface": "virtual", "channel": chan}

    def overrides(extra: dict[str, Any] | None) -> list[Parameter]:
        merged = {**(extra or {}), **common}
        return [Parameter(k, value=v) for k, v in merged.items()]

    sim = RokadSimNode(context=context, parameter_overrides=overrides(sim_params))
    driver = RokadDriverNode(context=context, parameter_overrides=overrides(driver_params))
    return driver, sim


def main(args: list[str] | None = None) -> None:
    """Run driver + simulated device in one process."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    python_signal_handlers()
    collect_before_threads()
    driver, sim = make_pair(channel="rokad0")
    executor = SingleThreadedExecutor()
    executor.add_node(sim)
    executor.add_node(driver)
    prepare_to_spin()
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        driver.destroy_node()
        sim.destroy_node()
        rclpy.try_shutdown()
