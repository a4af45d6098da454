"""Serialize/deserialize round trips for every slip_msgs message and service type."""

from __future__ import annotations

import importlib
import math
from pathlib import Path
from typing import Any

import pytest
from ament_index_python.packages import get_package_share_directory
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

SHARE = Path(get_package_share_directory("slip_msgs"))
MSG_NAMES = sorted(p.stem for p in (SHARE / "msg").glob("*.msg"))
SRV_NAMES = sorted(p.stem for p in (SHARE / "srv").glob("*.srv"))

_INT_RANGES = {
    "uint8": (0, 255), "int8": (-128, 127), "uint16": (0, 65535), "int16": (-32768, 32767),
    "uint32": (0, 2**32 - 1), "int32": (-(2**31), 2**31 - 1),
    "uint64": (0, 2**64 - 1), "int64": (-(2**63), 2**63 - 1), "octet": (0, 255),
}


# CDR strings are NUL-terminated UTF-8: no NUL, no lone surrogates
_CHARS = st.characters(exclude_categories=("Cs",), exclude_characters="\x00")


def _scalar(type_name: str, draw: Any) -> Any:
    if type_name in _INT_RANGES:
        lo, hi = _INT_RANGES[type_name]
        return draw(st.integers(lo, hi))
    if type_name == "float64" or type_name == "double":
        return draw(st.floats(allow_nan=False, allow_infinity=True))
    if type_name == "float32" or type_name == "float":
        return draw(st.floats(width=32, allow_nan=False, allow_infinity=True))
    if type_name == "boolean":
        return draw(st.booleans())
    if type_name == "string":
        return draw(st.text(_CHARS, max_size=12))
    raise KeyError(type_name)


def _fill(msg: Any, draw: Any) -> None:
    for name, type_str in msg.get_fields_and_field_types().items():
        base, _, rest = type_str.partition("[")
        if base.startswith("sequence<"):
            inner = base[len("sequence<"):].rstrip(">").split(",")[0]
            n = draw(st.integers(0, 4))
            if "/" in inner:
                cls = _cls(inner)
                values = []
                for _ in range(n):
                    sub = cls()
                    _fill(sub, draw)
                    values.append(sub)
                setattr(msg, name, values)
            else:
                setattr(msg, name, [_scalar(inner, draw) for _ in range(n)])
        elif rest:  # fixed array
            n = int(rest.rstrip("]"))
            setattr(msg, name, [_scalar(base, draw) for _ in range(n)])
        elif "/" in base:
            _fill(getattr(msg, name), draw)
        else:
            setattr(msg, name, _scalar(base, draw))


def _equal(a: Any, b: Any) -> bool:
    if hasattr(a, "get_fields_and_field_types"):
        return all(_equal(getattr(a, f), getattr(b, f)) for f in a.get_fields_and_field_types())
    if isinstance(a, float) or isinstance(b, float):
        return bool(a == b or (math.isnan(a) and math.isnan(b)))
    try:
        if len(a) != len(b):
            return False
        if isinstance(a, str):
            return a == b
        return all(_equal(x, y) for x, y in zip(a, b, strict=True))
    except TypeError:
        return bool(a == b)


def _types() -> list[str]:
    names = [f"slip_msgs/msg/{n}" for n in MSG_NAMES]
    for s in SRV_NAMES:
        names += [f"slip_msgs/srv/{s}_Request", f"slip_msgs/srv/{s}_Response"]
    return names


def _cls(type_name: str) -> Any:
    parts = type_name.split("/")
    pkg, kind, name = (parts[0], "msg", parts[1]) if len(parts) == 2 else parts
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def test_contract_types_exist() -> None:
    expected = {"LegImu", "PressureArray", "SmartShoe", "GaitEvent", "SlipState", "ContactPatch",
                "RecoveryTarget", "AssistCommand", "RokadState", "GroundTruthSlip",
                "GroundTruthBody", "GroundTruthContact"}
    assert expected <= set(MSG_NAMES)
    assert "RokadRequest" in SRV_NAMES


def test_every_field_is_documented_with_a_comment() -> None:
    for path in list((SHARE / "msg").glob("*.msg")) + list((SHARE / "srv").glob("*.srv")):
        for line in path.read_text().splitlines():
            body = line.strip()
            if not body or body.startswith("#") or body == "---":
                continue
            assert "#" in body, f"{path.name}: field without a comment/unit: {body!r}"


@pytest.mark.parametrize("type_name", _types())
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_roundtrip(type_name: str, data: st.DataObject) -> None:
    cls = _cls(type_name)
    msg = cls()
    _fill(msg, data.draw)
    raw = serialize_message(msg)
    back = deserialize_message(raw, cls)
    assert _equal(msg, back)
