"""The core enums mirror slip_msgs/RokadState (the core may not import messages)."""

from __future__ import annotations

from rokad_driver.core.states import Fault, RokadStateId, fault_names

from slip_msgs.msg import RokadState


def test_states_equal_message_constants() -> None:
    for s in RokadStateId:
        assert getattr(RokadState, f"STATE_{s.name}") == s.value


def test_fault_bits_equal_message_constants() -> None:
    for f in Fault:
        if f.name != "NONE":
            assert getattr(RokadState, f"FAULT_{f.name}") == f.value
    names = [n[len("FAULT_"):] for n in dir(RokadState) if n.startswith("FAULT_")]
    assert {f.name for f in Fault} - {"NONE"} == set(names)


def test_fault_names() -> None:
    assert fault_names(0) == "NONE"
    assert fault_names(Fault.CRC | Fault.COUNTER) == "CRC|COUNTER"
