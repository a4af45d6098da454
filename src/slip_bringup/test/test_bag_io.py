"""Tests of slip_bringup.bag_io and its core modules (no DDS: pure file I/O)."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.writer import CompressionType, Writer
from rclpy.serialization import serialize_message
from slip_bringup.bag_io import BagReader, BagWriter, message_definition, type_hash
from slip_bringup.core.bag_errors import BagFormatError, SchemaNotFoundError, TopicError
from slip_bringup.core.qos import QosProfile, dump_qos_profiles, parse_qos_profiles
from slip_bringup.core.schema import (
    build_message_definition,
    parse_msg_dependencies,
    split_message_definition,
)

SEP = "=" * 80 + "\n"


def _msg_file(pkg: str, name: str) -> str:
    path = Path(get_package_share_directory(pkg)) / "msg" / f"{name}.msg"
    return path.read_bytes().decode("utf-8")


def _imu(i: int, ax: float = 0.0, gz: float = 0.0):
    from sensor_msgs.msg import Imu

    m = Imu()
    m.header.stamp.sec = i // 1000
    m.header.stamp.nanosec = (i % 1000) * 1_000_000
    m.header.frame_id = f"imu_{i % 5}"
    m.linear_acceleration.x = ax
    m.angular_velocity.z = gz
    m.orientation_covariance[0] = -1.0
    return m


def _leg(i: int, side: str = "left", skew: float = 0.0):
    from slip_msgs.msg import LegImu

    m = LegImu()
    m.header.stamp.sec = i
    m.header.frame_id = f"{side}_leg"
    m.side = side
    m.sequence = i
    m.max_skew = skew
    m.heel.angular_velocity.z = float(i) * 0.5
    m.thigh_proximal.stamp.nanosec = 123
    return m


# ---------------------------------------------------------------------------------------------
# Schema text: the rosbag2 format
# ---------------------------------------------------------------------------------------------


def test_imu_schema_is_rosbag2_full_text():
    # rosbag2 (LocalMessageDefinitionSource) for sensor_msgs/msg/Imu: root text, then the
    # dependencies of Imu in std::set order (geometry_msgs/Quaternion, geometry_msgs/Vector3,
    # std_msgs/Header), each after "\n" + 80 '=' + "\nMSG: <pkg>/<Type>\n", then Header's own
    # dependency builtin_interfaces/Time (depth first).
    expected = (
        _msg_file("sensor_msgs", "Imu")
        + "\n" + SEP + "MSG: geometry_msgs/Quaternion\n" + _msg_file("geometry_msgs", "Quaternion")
        + "\n" + SEP + "MSG: geometry_msgs/Vector3\n" + _msg_file("geometry_msgs", "Vector3")
        + "\n" + SEP + "MSG: std_msgs/Header\n" + _msg_file("std_msgs", "Header")
        + "\n" + SEP + "MSG: builtin_interfaces/Time\n" + _msg_file("builtin_interfaces", "Time")
    )
    text = message_definition("sensor_msgs/msg/Imu")
    assert text == expected
    # anchors known from real rosbag2 Imu schemas
    assert text.startswith(
        "# This is a message to hold data from an IMU (Inertial Measurement Unit)"
    )
    assert "\n\n" + SEP + "MSG: geometry_msgs/Quaternion\n# This represents an orientation" in text
    assert text.count(SEP) == 4
    assert "orientation_covariance # Row major about x, y, z axes" in text  # comments kept


def test_legimu_schema_dependency_order_and_no_repeats():
    text = message_definition("slip_msgs/msg/LegImu")
    names = [n for n, _ in split_message_definition(text)]
    # LegImu deps sorted: slip_msgs/ImuSample < std_msgs/Header; ImuSample brings
    # builtin_interfaces/Time and geometry_msgs/Vector3; Time is not repeated after Header.
    assert names == [
        "",
        "slip_msgs/ImuSample",
        "builtin_interfaces/Time",
        "geometry_msgs/Vector3",
        "std_msgs/Header",
    ]
    assert text.startswith(_msg_file("slip_msgs", "LegImu"))


def test_dependency_parser_handles_msg_syntax():
    text = (
        "# comment with Foo bar words\n"
        "uint8 CONST_A=3\n"
        "string NAME=\"x y\"\n"
        "Header header\n"
        "other_pkg/Thing[] things\n"
        "other_pkg/Thing[<=4] bounded_things\n"
        "Local[3] fixed\n"
        "  builtin_interfaces/Duration   timeout  # indented\n"
        "string<=10 short_name\n"
        "int32[] values [1, 2, 3]\n"
        "float64 gain 0.5\n"
        "\n"
    )
    deps = parse_msg_dependencies(text, "my_pkg")
    assert deps == [
        "builtin_interfaces/Duration",
        "my_pkg/Header",
        "my_pkg/Local",
        "other_pkg/Thing",
    ]


def test_build_definition_with_fake_loader_and_missing_type():
    files = {
        ("a", "msg", "Root"): "b/Leaf leaf\nMid mid\n",
        ("a", "msg", "Mid"): "b/Leaf again\nint8 x\n",
        ("b", "msg", "Leaf"): "float32 v\n",
    }

    def load(pkg: str, ns: str, name: str) -> str:
        return files[(pkg, ns, name)]

    text = build_message_definition("a/msg/Root", load)
    assert text == (
        "b/Leaf leaf\nMid mid\n"
        "\n" + SEP + "MSG: a/Mid\n" + "b/Leaf again\nint8 x\n"
        "\n" + SEP + "MSG: b/Leaf\n" + "float32 v\n"
    )
    partial = {k: v for k, v in files.items() if k[0] != "b"}
    with pytest.raises(SchemaNotFoundError, match="b/Leaf"):
        build_message_definition("a/msg/Root", lambda p, n, t: partial[(p, n, t)])
    with pytest.raises(SchemaNotFoundError):
        message_definition("nonexistent_pkg_xyz/msg/Nothing")


def test_type_hash_from_type_description():
    h = type_hash("sensor_msgs/msg/Imu")
    assert h.startswith("RIHS01_") and len(h) == 7 + 64
    assert type_hash("nonexistent_pkg_xyz/msg/Nothing") == ""


# ---------------------------------------------------------------------------------------------
# QoS YAML
# ---------------------------------------------------------------------------------------------


def test_qos_yaml_jazzy_form_and_humble_ints():
    p = QosProfile(depth=10)
    text = dump_qos_profiles([p])
    assert text.splitlines()[:4] == [
        "- history: keep_last",
        "  depth: 10",
        "  reliability: reliable",
        "  durability: volatile",
    ]
    assert "    sec: 9223372036\n    nsec: 854775807" in text
    assert parse_qos_profiles(text) == [p]
    humble = (
        "- history: 3\n  depth: 0\n  reliability: 2\n  durability: 2\n"
        "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
        "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n"
        "  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n"
        "    nsec: 4294967295\n  avoid_ros_namespace_conventions: false"
    )
    (q,) = parse_qos_profiles(humble)
    assert (q.history, q.reliability, q.durability, q.liveliness) == (
        "unknown", "best_effort", "volatile", "automatic"
    )
    assert parse_qos_profiles("") == []
    assert parse_qos_profiles(dump_qos_profiles([])) == []


# ---------------------------------------------------------------------------------------------
# Round trips
# ---------------------------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    items=st.lists(
        st.tuples(
            st.sampled_from(["/left/imu/heel", "/left/imu/leg", "/right/imu/heel"]),
            st.integers(min_value=0, max_value=10**12),
            finite,
            finite,
        ),
        min_size=0,
        max_size=60,
    )
)
def test_write_read_round_trip(tmp_path_factory, items):
    path = tmp_path_factory.mktemp("rt") / "rt.mcap"
    written = []
    with BagWriter(path, metadata={"gen": {"seed": "7", "note": "ü"}}, chunk_size=2048) as bag:
        for i, (topic, t, a, b) in enumerate(items):
            msg = _leg(i, skew=a) if topic.endswith("/leg") else _imu(i, a, b)
            bag.write(topic, msg, log_time_ns=t, publish_time_ns=t + 5)
            written.append((t, i, topic, bytes(serialize_message(msg)), msg))
    reader = BagReader(path)
    assert reader.damage is None
    assert reader.metadata() == {"gen": {"seed": "7", "note": "ü"}}
    assert reader.header[0] == "ros2"
    got = list(reader.messages())
    expected = sorted(written, key=lambda w: (w[0], w[1]))  # log-time order, stable
    assert [(g.topic, g.log_time_ns, g.publish_time_ns, g.data) for g in got] == [
        (e[2], e[0], e[0] + 5, e[3]) for e in expected
    ]
    for g, e in zip(got, expected, strict=True):
        assert g.msg == e[4]
    counts = {t.topic: t.count for t in reader.topics()}
    for topic in {w[2] for w in written}:
        assert counts[topic] == sum(1 for w in written if w[2] == topic)
    types = {t.topic: t.type_name for t in reader.topics()}
    for topic, tn in types.items():
        assert tn == ("slip_msgs/msg/LegImu" if topic.endswith("/leg") else "sensor_msgs/msg/Imu")
    if written:
        assert reader.start_ns == min(w[0] for w in written)
        assert reader.end_ns == max(w[0] for w in written)


def test_time_and_topic_filters(tmp_path):
    path = tmp_path / "f.mcap"
    with BagWriter(path, chunk_size=512) as bag:
        for i in range(200):
            bag.write("/a" if i % 2 else "/b", _imu(i), log_time_ns=i * 1000)
    r = BagReader(path)
    sel = list(r.messages(topics=["/a"], start_ns=50_000, end_ns=100_000))
    assert [m.log_time_ns for m in sel] == [i * 1000 for i in range(51, 100, 2)]
    assert all(m.topic == "/a" for m in sel)


def test_channel_metadata_and_rosbag2_record(tmp_path):
    path = tmp_path / "m.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/x", "sensor_msgs/Imu", qos=[QosProfile(reliability="best_effort", depth=5)])
        bag.write("/x", _imu(1), 10)
        bag.write("/x", _imu(2), 30)
    r = BagReader(path)
    (t,) = r.topics()
    assert t.type_name == "sensor_msgs/msg/Imu" and t.message_encoding == "cdr"
    assert r.qos_profiles("/x")[0].reliability == "best_effort"
    assert t.type_hash == type_hash("sensor_msgs/msg/Imu")
    meta = r.rosbag2_metadata()
    assert meta is not None and meta["version"] == 9 and meta["message_count"] == 2
    assert meta["duration"]["nanoseconds"] == 20
    tm = meta["topics_with_message_count"][0]["topic_metadata"]
    assert tm["name"] == "/x" and tm["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert r.schema_text("/x") == message_definition("sensor_msgs/msg/Imu")


def test_writer_rejects_type_change_and_bad_metadata(tmp_path):
    with BagWriter(tmp_path / "e.mcap") as bag:
        bag.write("/x", _imu(1), 1)
        with pytest.raises(TopicError):
            bag.write("/x", _leg(1), 2)
        with pytest.raises(Exception, match="reserved"):
            bag.add_metadata("rosbag2", {"a": "b"})


def test_not_an_mcap_file(tmp_path):
    p = tmp_path / "x.mcap"
    p.write_bytes(b"hello world, not a bag at all")
    with pytest.raises(BagFormatError, match="not an MCAP"):
        BagReader(p)


# ---------------------------------------------------------------------------------------------
# A file laid out as rosbag2's MCAP plugin writes it (C++ libmcap defaults of rosbag2:
# uncompressed chunks, no chunk CRC, Humble integer QoS, no rosbag2 metadata record)
# ---------------------------------------------------------------------------------------------


def test_reads_rosbag2_style_file(tmp_path):
    path = tmp_path / "rosbag2_2026_01_01-00_00_00_0.mcap"
    humble_qos = (
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n"
        "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n"
        "    nsec: 854775807\n  avoid_ros_namespace_conventions: false"
    )
    msgs = [_imu(i, ax=i * 0.25) for i in range(30)]
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.NONE, enable_crcs=False, chunk_size=1000)
        w.start(profile="ros2", library="libmcap 1.4.0")
        sid = w.register_schema(
            "sensor_msgs/msg/Imu", "ros2msg", message_definition("sensor_msgs/msg/Imu").encode()
        )
        cid = w.register_channel("/imu", "cdr", sid, {"offered_qos_profiles": humble_qos})
        for i, m in enumerate(msgs):
            w.add_message(cid, 1_700_000_000_000_000_000 + i * 10**6, serialize_message(m),
                          1_700_000_000_000_000_000 + i * 10**6 - 100, i + 1)
        w.finish()
    r = BagReader(path)
    assert r.damage is None
    assert r.header == ("ros2", "libmcap 1.4.0")
    assert [(t.topic, t.type_name, t.count) for t in r.topics()] == [
        ("/imu", "sensor_msgs/msg/Imu", 30)
    ]
    assert r.qos_profiles("/imu")[0].reliability == "reliable"
    got = list(r.messages())
    assert [g.msg for g in got] == msgs
    assert got[3].publish_time_ns == got[3].log_time_ns - 100
    assert got[3].sequence == 4


# ---------------------------------------------------------------------------------------------
# Damage
# ---------------------------------------------------------------------------------------------


def _write_many(path: Path, n: int = 400) -> list[bytes]:
    out = []
    with BagWriter(path, chunk_size=4096, metadata={"gen": {"n": str(n)}}) as bag:
        for i in range(n):
            m = _imu(i, ax=float(i))
            bag.write("/imu", m, log_time_ns=1000 + i * 1000)
            out.append(bytes(serialize_message(m)))
    return out


@pytest.mark.parametrize("fraction", [0.0, 0.003, 0.1, 0.37, 0.5, 0.77, 0.95, 0.999])
def test_truncated_file_returns_readable_prefix(tmp_path, fraction):
    full = tmp_path / "full.mcap"
    original = _write_many(full)
    blob = full.read_bytes()
    cut = max(9, int(len(blob) * fraction))
    p = tmp_path / "cut.mcap"
    p.write_bytes(blob[:cut])
    r = BagReader(p)
    got = [m.data for m in r.messages()]
    assert got == original[: len(got)]  # a prefix, in order, byte-identical
    assert r.damage is not None
    assert "truncated" in r.damage or "footer" in r.damage
    if fraction >= 0.5:
        assert len(got) >= len(original) // 3
    assert sum(t.count for t in r.topics()) == len(got)


def test_more_bytes_never_fewer_messages(tmp_path):
    full = tmp_path / "full.mcap"
    _write_many(full, 300)
    blob = full.read_bytes()
    previous = 0
    for cut in range(200, len(blob), max(1, len(blob) // 23)):
        p = tmp_path / "c.mcap"
        p.write_bytes(blob[:cut])
        n = sum(1 for _ in BagReader(p).messages())
        assert n >= previous
        previous = n


def test_corrupt_chunk_is_reported_and_skipped(tmp_path):
    full = tmp_path / "full.mcap"
    original = _write_many(full)
    blob = bytearray(full.read_bytes())
    # find the second chunk record (opcode 0x06) by walking the top-level records
    pos, chunks = 8, []
    while pos + 9 <= len(blob):
        op, length = struct.unpack_from("<BQ", blob, pos)
        if op == 0x06:
            chunks.append((pos, length))
        if op == 0x02:
            break
        pos += 9 + length
    assert len(chunks) >= 3
    start, length = chunks[len(chunks) // 2]
    mid = start + 9 + length // 2
    blob[mid : mid + 16] = b"\xff" * 16
    p = tmp_path / "bad.mcap"
    p.write_bytes(bytes(blob))
    r = BagReader(p)
    got = [m.data for m in r.messages()]
    assert r.damage is not None and "chunk" in r.damage
    # exactly one chunk (a dozen messages) is lost; the rest comes in order, unchanged
    assert 0 < len(original) - len(got) <= 20
    assert got == [o for o in original if o in set(got)]
    assert got[0] == original[0]
    assert got[-1] == original[-1]  # reading went on after the bad chunk


def test_killed_writer_after_flush_is_readable(tmp_path):
    p = tmp_path / "killed.mcap"
    bag = BagWriter(p)
    for i in range(50):
        bag.write("/imu", _imu(i), 1000 + i)
    bag.flush()
    snapshot = p.read_bytes()  # what a SIGKILLed process leaves on disk
    bag.close()
    q = tmp_path / "snap.mcap"
    q.write_bytes(snapshot)
    r = BagReader(q)
    assert len(list(r.messages())) == 50
    assert r.damage is not None and "footer" in r.damage
    assert [t.topic for t in r.topics()] == ["/imu"]


# ---------------------------------------------------------------------------------------------
# Dynamic decoding from the stored schema
# ---------------------------------------------------------------------------------------------


def _cdr_thing(x: float, name: str, items: list[int]) -> bytes:
    # Hand-built little-endian CDR (independent of any ROS library): encapsulation header,
    # then fields aligned to their size relative to the end of the header.
    body = bytearray()

    def align(n: int) -> None:
        while len(body) % n:
            body.append(0)

    align(8)
    body += struct.pack("<d", x)
    align(4)
    raw = name.encode() + b"\0"
    body += struct.pack("<I", len(raw)) + raw
    align(4)
    body += struct.pack("<I", len(items))
    for a in items:
        align(4)
        body += struct.pack("<i", a)
    return b"\x00\x01\x00\x00" + bytes(body)


def test_dynamic_decoding_of_unknown_type(tmp_path):
    schema = (
        "float64 x  # a value\nstring name\nfake_msgs/Inner[] items\n"
        "\n" + SEP + "MSG: fake_msgs/Inner\nint32 a\n"
    )
    p = tmp_path / "dyn.mcap"
    with BagWriter(p) as bag:
        bag.write_serialized("/thing", "fake_msgs/msg/Thing", _cdr_thing(2.5, "abc", [3, -4]),
                             10, schema_text=schema)
        bag.write_serialized("/thing", "fake_msgs/msg/Thing", _cdr_thing(-1.0, "", []), 20)
    r = BagReader(p)
    a, b = list(r.messages())
    assert a.type_name == "fake_msgs/msg/Thing"
    assert a.msg.x == 2.5 and a.msg.name == "abc" and [i.a for i in a.msg.items] == [3, -4]
    assert b.msg.x == -1.0 and b.msg.name == "" and list(b.msg.items) == []
    with pytest.raises(Exception, match="no installed Python class"):
        _ = next(iter(BagReader(p, decode="installed").messages())).msg


def test_dynamic_decoding_matches_installed_class(tmp_path):
    p = tmp_path / "leg.mcap"
    with BagWriter(p) as bag:
        for i in range(5):
            bag.write("/left/imu/leg", _leg(i, skew=1e-4 * i), 100 + i)
    installed = [m.msg for m in BagReader(p).messages()]
    dynamic = [m.msg for m in BagReader(p, decode="dynamic").messages()]
    for a, b in zip(installed, dynamic, strict=True):
        assert type(a).__module__.startswith("slip_msgs")
        assert b.side == a.side and b.sequence == a.sequence
        assert math.isclose(b.max_skew, a.max_skew)
        assert b.heel.angular_velocity.z == a.heel.angular_velocity.z
        assert b.thigh_proximal.stamp.nanosec == a.thigh_proximal.stamp.nanosec
        assert b.header.frame_id == a.header.frame_id


# ---------------------------------------------------------------------------------------------
# Every contract type: schema builds, installed and dynamic decoding agree
# ---------------------------------------------------------------------------------------------


def _all_msg_types() -> list[str]:
    share = Path(get_package_share_directory("slip_msgs")) / "msg"
    names = sorted(p.stem for p in share.glob("*.msg"))
    return [f"slip_msgs/msg/{n}" for n in names] + [
        "geometry_msgs/msg/WrenchStamped",
        "sensor_msgs/msg/Imu",
        "sensor_msgs/msg/JointState",
        "diagnostic_msgs/msg/DiagnosticArray",
        "rosgraph_msgs/msg/Clock",
    ]


def _field_values(obj, depth=0):
    """Flatten a message (installed or dynamic) into comparable leaf values."""
    if depth > 10:
        return obj
    if hasattr(obj, "get_fields_and_field_types"):
        fields = obj.get_fields_and_field_types()
        return {k: _field_values(getattr(obj, k), depth + 1) for k in fields}
    if hasattr(obj, "__slots__") and not isinstance(obj, (str, bytes)):
        return {k.lstrip("_"): _field_values(getattr(obj, k.lstrip("_")), depth + 1)
                for k in obj.__slots__ if k.lstrip("_")}
    if isinstance(obj, (list, tuple)) or type(obj).__name__ == "ndarray" or (
        hasattr(obj, "tolist") and not isinstance(obj, (int, float))
    ):
        seq = obj.tolist() if hasattr(obj, "tolist") else list(obj)
        return [_field_values(x, depth + 1) for x in seq]
    if isinstance(obj, bytes):
        return list(obj)
    return obj


@pytest.mark.parametrize("type_name", _all_msg_types())
def test_every_type_round_trips_installed_and_dynamic(tmp_path, type_name):
    import importlib

    pkg, ns, name = type_name.split("/")
    cls = getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    msg = cls()
    # fill a few fields generically so that the payload is not all zeros
    for field, ftype in msg.get_fields_and_field_types().items():
        if ftype in ("float64", "float32"):
            setattr(msg, field, 1.25)
        elif ftype in ("uint32", "int32", "uint8", "int64", "uint16", "int8", "uint64"):
            setattr(msg, field, 3)
        elif ftype == "string":
            setattr(msg, field, "x")
        elif ftype.startswith("sequence<float") and "," not in ftype:
            setattr(msg, field, [0.5, -2.0])
    p = tmp_path / "t.mcap"
    with BagWriter(p) as bag:
        bag.write("/t", msg, 42)
    text = BagReader(p).schema_text("/t")
    assert text == message_definition(type_name)
    (installed,) = [m.msg for m in BagReader(p).messages()]
    (dynamic,) = [m.msg for m in BagReader(p, decode="dynamic").messages()]
    assert installed == msg
    assert _field_values(dynamic) == _field_values(installed)
