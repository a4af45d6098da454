"""Protocol: CRC-8 table, DBC layout, encode/decode round trips, CRC and counter supervision."""

from __future__ import annotations

import math
from pathlib import Path

import can
import pytest
from crccheck.crc import Crc8SaeJ1850  # independent reference implementation
from hypothesis import given, settings
from hypothesis import strategies as st
from rokad_driver.core import dbc_doc
from rokad_driver.core.crc import crc8_sae_j1850
from rokad_driver.core.errors import ConfigError, CounterError, CrcError, ProtocolError
from rokad_driver.core.protocol import (
    ID_ESTOP,
    ID_HOST_COMMAND,
    CounterMonitor,
    EStop,
    Heartbeat,
    HostCommand,
    RokadProtocol,
    StatusKnee,
    StatusMotor,
    StatusState,
    TxCounters,
    default_dbc_path,
    is_bus_off_error,
)

PROTO = RokadProtocol()
ROOT = Path(__file__).resolve().parents[3]


def test_crc_check_value() -> None:
    # standard check value of CRC-8/SAE-J1850 (AUTOSAR E2E profile 1)
    assert crc8_sae_j1850(b"123456789") == 0x4B


@given(st.binary(min_size=0, max_size=64))
def test_crc_matches_crccheck(data: bytes) -> None:
    assert crc8_sae_j1850(data) == Crc8SaeJ1850.calc(data)


def test_dbc_layout() -> None:
    msgs = PROTO.db.messages
    assert min(m.frame_id for m in msgs) == ID_ESTOP  # e-stop wins arbitration
    for m in msgs:
        assert m.length == 8 and not m.is_extended_frame  # classic CAN
        names = {s.name for s in m.signals}
        assert {"Counter", "CRC"} <= names
        crc = m.get_signal_by_name("CRC")
        assert crc.start == 56 and crc.length == 8
        used = sum(s.length for s in m.signals)
        assert used <= 64
    assert PROTO.db.get_message_by_frame_id(ID_HOST_COMMAND).cycle_time == 2


def test_default_dbc_path_is_config() -> None:
    assert default_dbc_path().resolve() == (ROOT / "config" / "rokad.dbc").resolve()


def test_missing_dbc_raises(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot load"):
        RokadProtocol(tmp_path / "none.dbc")


def test_protocol_doc_is_generated_from_dbc() -> None:
    text = (ROOT / "docs" / "rokad_protocol.md").read_text(encoding="utf-8")
    assert text == dbc_doc.render(ROOT / "config" / "rokad.dbc"), \
        "regenerate: python -m rokad_driver.core.dbc_doc -o docs/rokad_protocol.md"


torques = st.floats(-90.0, 90.0)


@given(mode=st.integers(0, 1), clutch=st.booleans(), arm=st.booleans(), tau=torques,
       limit=st.floats(0.0, 90.0), clear=st.booleans(), counter=st.integers(0, 100))
def test_host_command_round_trip(mode: int, clutch: bool, arm: bool, tau: float, limit: float,
                                 clear: bool, counter: int) -> None:
    frame = HostCommand(mode, clutch, arm, tau, limit, clear)
    dec = PROTO.decode(PROTO.encode(frame, counter))
    assert dec.counter == counter % 16 and dec.frame_id == ID_HOST_COMMAND
    got = dec.frame
    assert isinstance(got, HostCommand)
    assert (got.mode, got.clutch_engage, got.arm, got.clear_fault) == (mode, clutch, arm, clear)
    assert abs(got.torque_setpoint - tau) <= 0.005 + 1e-9  # 0.01 N m resolution
    assert abs(got.torque_limit - limit) <= 0.25 + 1e-9


@given(state=st.integers(0, 4), faults=st.integers(0, 1023), clutch=st.integers(0, 3),
       echo=st.integers(0, 15), applied=torques, angle=st.floats(-0.5, 2.6),
       vel=st.floats(-32.0, 32.0), defl=st.floats(-1.5, 1.5), spring=st.floats(-250, 250),
       mvel=st.floats(-1600, 1600), cur=st.floats(-300, 300))
def test_status_round_trip(state: int, faults: int, clutch: int, echo: int, applied: float,
                           angle: float, vel: float, defl: float, spring: float, mvel: float,
                           cur: float) -> None:
    s = PROTO.decode(PROTO.encode(StatusState(state, faults, clutch, echo, applied), 3)).frame
    assert s == StatusState(state, faults, clutch, echo, s.applied_torque)  # type: ignore[union-attr]
    assert abs(s.applied_torque - applied) <= 0.005 + 1e-9  # type: ignore[union-attr]
    k = PROTO.decode(PROTO.encode(StatusKnee(angle, vel, defl), 4)).frame
    assert isinstance(k, StatusKnee)
    assert abs(k.knee_angle - angle) <= 5e-5 + 1e-9
    assert abs(k.knee_velocity - vel) <= 5e-4 + 1e-9
    assert abs(k.spring_deflection - defl) <= 5e-5 + 1e-9
    m = PROTO.decode(PROTO.encode(StatusMotor(spring, mvel, cur), 5)).frame
    assert isinstance(m, StatusMotor)
    assert abs(m.spring_torque - spring) <= 0.005 + 1e-9
    assert abs(m.motor_velocity - mvel) <= 0.025 + 1e-9
    assert abs(m.motor_current - cur) <= 0.005 + 1e-9


def test_heartbeat_and_estop_round_trip() -> None:
    hb = PROTO.decode(PROTO.encode(Heartbeat(True, 2, 123456, 1), 9)).frame
    assert hb == Heartbeat(True, 2, 123456, 1)
    hb = PROTO.decode(PROTO.encode(Heartbeat(False, 3, 7, 1), 9)).frame
    assert hb == Heartbeat(False, 3, 7, 1)
    assert PROTO.decode(PROTO.encode(EStop(2, 4), 0)).frame == EStop(2, 4)


@pytest.mark.parametrize("bad", [math.nan, math.inf, 90.5, -120.0])
def test_command_out_of_range_or_nan_never_encoded(bad: float) -> None:
    with pytest.raises(ProtocolError):
        PROTO.encode(HostCommand(1, True, True, bad, 90.0), 0)


def test_status_saturates_to_sensor_range() -> None:
    k = PROTO.decode(PROTO.encode(StatusKnee(5.0, -99.0, 0.0), 0, saturate=True)).frame
    assert isinstance(k, StatusKnee)
    assert k.knee_angle == pytest.approx(2.6) and k.knee_velocity == pytest.approx(-32.0)


@settings(max_examples=200)
@given(byte=st.integers(0, 7), bit=st.integers(0, 7), tau=torques)
def test_any_single_bit_flip_is_detected(byte: int, bit: int, tau: float) -> None:
    msg = PROTO.encode(HostCommand(1, True, True, tau, 90.0), 5)
    data = bytearray(msg.data)
    data[byte] ^= 1 << bit
    with pytest.raises(CrcError):
        PROTO.decode(can.Message(arbitration_id=msg.arbitration_id, data=bytes(data),
                                 is_extended_id=False))


def test_crc_covers_the_id() -> None:
    msg = PROTO.encode(StatusKnee(0.1, 0.0, 0.0), 1)
    moved = can.Message(arbitration_id=0x182, data=msg.data, is_extended_id=False)
    with pytest.raises(CrcError):
        PROTO.decode(moved)


def test_corrupt_crc_injection() -> None:
    with pytest.raises(CrcError):
        PROTO.decode(PROTO.encode(StatusKnee(0.1, 0.0, 0.0), 1, corrupt_crc=True))


def test_bad_frames_rejected() -> None:
    with pytest.raises(ProtocolError, match="not a ROKAD frame"):
        PROTO.decode(can.Message(arbitration_id=0x123, data=bytes(8), is_extended_id=False))
    with pytest.raises(ProtocolError, match="bytes"):
        PROTO.decode(can.Message(arbitration_id=0x100, data=bytes(4), is_extended_id=False))


def test_counter_monitor() -> None:
    mon = CounterMonitor(max_gap=1)
    for c in [14, 15, 0, 1]:  # wraps
        mon.check(0x180, c)
    with pytest.raises(CounterError, match="frozen"):
        mon.check(0x180, 1)
    mon.reset()
    mon.check(0x180, 5)
    with pytest.raises(CounterError, match="1 frame"):
        mon.check(0x180, 7)
    tolerant = CounterMonitor(max_gap=2)
    tolerant.check(0x181, 0)
    tolerant.check(0x181, 2)
    with pytest.raises(ConfigError):
        CounterMonitor(max_gap=0)


def test_tx_counters_freeze() -> None:
    tx = TxCounters()
    assert [tx.next(1) for _ in range(17)][-2:] == [15, 0]
    assert tx.next(2, freeze=True) == tx.next(2, freeze=True) == 0


def test_bus_off_error_frame() -> None:
    assert is_bus_off_error(can.Message(arbitration_id=0x40, is_error_frame=True))
    assert not is_bus_off_error(can.Message(arbitration_id=0x04, is_error_frame=True))
    assert not is_bus_off_error(can.Message(arbitration_id=0x40))
