"""rokad_driver lifecycle, parameters and diagnostics with real nodes (virtual bus)."""

from __future__ import annotations

import math
import threading
import time
import uuid
from typing import Any

import pytest
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rokad_driver.driver_node import RokadDriverNode
from rokad_driver.harness import MockBench

from slip_msgs.srv import RokadRequest

pytestmark = pytest.mark.ros


def call(node: Node, srv_type: Any, name: str, request: Any) -> Any:
    cli = node.create_client(srv_type, name)
    assert cli.wait_for_service(timeout_sec=3.0)
    fut = cli.call_async(request)
    end = time.monotonic() + 3.0
    while not fut.done() and time.monotonic() < end:
        time.sleep(0.005)
    assert fut.done()
    return fut.result()


def test_manual_lifecycle_through_services(ros_context: Any) -> None:
    chan = f"lc_{uuid.uuid4().hex[:6]}"
    drv = RokadDriverNode(context=ros_context, parameter_overrides=[
        Parameter("autostart", value=False), Parameter("channel", value=chan)])
    client = Node("lc_client", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(drv)
    ex.add_node(client)
    th = threading.Thread(target=ex.spin, daemon=True)
    th.start()
    try:
        assert drv.host is None and drv.bus is None  # unconfigured: bus closed
        state = call(client, GetState, "/rokad_driver/get_state", GetState.Request())
        assert state.current_state.label == "unconfigured"
        res = call(client, ChangeState, "/rokad_driver/change_state",
                   ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE)))
        assert res.success and drv.host is not None and drv.bus is not None
        time.sleep(0.1)
        assert not drv.loop_times  # inactive: no command loop
        # arming is refused while inactive
        arm = call(client, RokadRequest, "/rokad/arm", RokadRequest.Request(reason="test"))
        assert not arm.success and "not configured/active" in arm.message
        res = call(client, ChangeState, "/rokad_driver/change_state",
                   ChangeState.Request(transition=Transition(id=Transition.TRANSITION_ACTIVATE)))
        assert res.success
        end = time.monotonic() + 3.0
        while len(drv.loop_times) <= 20 and time.monotonic() < end:
            time.sleep(0.01)
        assert len(drv.loop_times) > 20  # active: the command loop runs
        # bus parameters are frozen while active, bad values always refused
        assert not drv.set_parameters([Parameter("channel", value="other")])[0].successful
        assert not drv.set_parameters([Parameter("status_timeout", value=-1.0)])[0].successful
        for t in (Transition.TRANSITION_DEACTIVATE, Transition.TRANSITION_CLEANUP):
            res = call(client, ChangeState, "/rokad_driver/change_state",
                       ChangeState.Request(transition=Transition(id=t)))
            assert res.success
        assert drv.bus is None and drv.host is None
    finally:
        ex.shutdown(timeout_sec=1.0)
        th.join(timeout=2.0)
        drv.destroy_node()
        client.destroy_node()


def test_configure_fails_cleanly_on_a_bad_dbc(ros_context: Any, tmp_path: Any) -> None:
    drv = RokadDriverNode(context=ros_context, parameter_overrides=[
        Parameter("autostart", value=False),
        Parameter("dbc_path", value=str(tmp_path / "missing.dbc"))])
    try:
        assert drv.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert drv.bus is None and drv.host is None
    finally:
        drv.destroy_node()


def test_diagnostics_report_rejected_commands(ros_context: Any) -> None:
    bench = MockBench(ros_context, watchdog=0.1)
    try:
        bench.wait_link()
        for _ in range(5):
            bench.pub.publish(bench.make_command(math.nan))
            time.sleep(0.01)

        def reported() -> bool:
            for arr in bench.diagnostics:
                for st in arr.status:
                    values = {kv.key: kv.value for kv in st.values}
                    if (st.name.startswith("rokad_driver") and "non-finite" in
                            values.get("last_command_problem", "")):
                        return int(values["rejected_commands"]) >= 1
            return False

        assert bench.wait_for(reported, 3.0) is not None
        names = {st.name for arr in bench.diagnostics for st in arr.status}
        assert any(n.startswith("rokad_sim") for n in names)
    finally:
        bench.close()
