"""Read and write ROS 2 MCAP bags exactly as rosbag2's MCAP storage plugin does.

Library API used by ``slip_bag``, the simulator (gait_sim) and tests::

    from slip_bringup.bag_io import BagReader, BagWriter

    with BagWriter("out.mcap", metadata={"gait_sim": {"seed": "3"}}) as bag:
        bag.write("/left/imu/heel", imu_msg, log_time_ns=t_ns)

    reader = BagReader("out.mcap")
    for rec in reader.messages(topics=["/left/imu/heel"]):
        rec.topic, rec.type_name, rec.log_time_ns, rec.data, rec.msg

Format (see :mod:`slip_bringup.core.mcap_bag` for the container details): profile ``ros2``,
message encoding ``cdr`` (``rclpy.serialization.serialize_message``), schema encoding
``ros2msg``, schema data = the full definition built from the ``.msg`` files of the ament
index with rosbag2's algorithm (:mod:`slip_bringup.core.schema`), channel metadata
``offered_qos_profiles`` (Jazzy YAML) and ``topic_type_hash`` (RIHS01 hash from the
package's ``msg/<Type>.json``), zstd-compressed chunks, a ``rosbag2`` metadata record.

Reading decodes ``.msg`` with the installed Python class when it can be imported, else
dynamically from the schema stored in the file (``mcap_ros2``), so bags with types unknown
here still decode. Truncated or corrupt files are read up to the damage, see
:attr:`BagReader.damage`.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Callable, Iterable, Iterator
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

from slip_bringup.core.bag_errors import DecodeError, SchemaError, SchemaNotFoundError, TopicError
from slip_bringup.core.mcap_bag import (
    ROSBAG2_METADATA_NAME,
    McapBagReader,
    McapBagWriter,
    RawMessage,
    TopicInfo,
    read_rosbag2_metadata,
)
from slip_bringup.core.qos import QosProfile, dump_qos_profiles, parse_qos_profiles
from slip_bringup.core.schema import (
    build_message_definition,
    normalize_type_name,
    split_type_name,
)

__all__ = [
    "BagMessage",
    "BagReader",
    "BagWriter",
    "DecodeError",
    "QosProfile",
    "SchemaNotFoundError",
    "TopicInfo",
    "message_definition",
    "message_type_name",
    "type_hash",
]

DecodeMode = Literal["auto", "installed", "dynamic"]


# ---------------------------------------------------------------------------------------------
# Type names, definitions, classes
# ---------------------------------------------------------------------------------------------


def message_type_name(msg_or_class: Any) -> str:
    """``pkg/msg/Type`` of a ROS message instance or class (rosidl-generated)."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    module = getattr(cls, "__module__", "")
    parts = module.split(".")
    if len(parts) < 2 or parts[1] not in ("msg", "srv", "action"):
        raise SchemaError(
            f"{cls.__name__} from module {module!r} is not a rosidl message class "
            "(expected e.g. sensor_msgs.msg.Imu)"
        )
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


def _load_msg_file(pkg: str, ns: str, name: str) -> str:
    from ament_index_python.packages import (
        PackageNotFoundError,
        get_package_share_directory,
    )

    try:
        share = get_package_share_directory(pkg)
    except PackageNotFoundError as err:
        raise FileNotFoundError(f"package {pkg!r} not in the ament index") from err
    path = Path(share) / ns / f"{name}.msg"
    # rosbag2 reads the file in binary (std::ifstream); keep bytes as they are.
    with open(path, encoding="utf-8", newline="") as f:
        return f.read()


@lru_cache(maxsize=256)
def message_definition(type_name: str) -> str:
    """Full ``ros2msg`` definition of a type, as rosbag2 stores it in the schema record.

    Raises:
        SchemaNotFoundError: a ``.msg`` file is not in the ament index (package not sourced).
    """
    return build_message_definition(normalize_type_name(type_name), _load_msg_file)


@lru_cache(maxsize=256)
def type_hash(type_name: str) -> str:
    """RIHS01 type description hash from ``share/<pkg>/<ns>/<Type>.json`` ('' if unknown)."""
    pkg, ns, name = split_type_name(type_name)
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory(pkg)) / ns / f"{name}.json"
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
        full = f"{pkg}/{ns}/{name}"
        for entry in doc.get("type_hashes", []):
            if entry.get("type_name") == full:
                return str(entry.get("hash_string", ""))
    except Exception:
        return ""
    return ""


@lru_cache(maxsize=256)
def message_class(type_name: str) -> Any | None:
    """The installed Python class of a type, or None if it cannot be imported."""
    try:
        pkg, ns, name = split_type_name(type_name)
        module = importlib.import_module(f"{pkg}.{ns}")
        return getattr(module, name, None)
    except (ImportError, SchemaError):
        return None


def _serialize(msg: Any) -> bytes:
    from rclpy.serialization import serialize_message

    return bytes(serialize_message(msg))


# ---------------------------------------------------------------------------------------------
# Writer
# ---------------------------------------------------------------------------------------------


class BagWriter:
    """Write ROS 2 messages to an MCAP bag (context manager).

    Args:
        path: output file (``.mcap``).
        metadata: MCAP metadata records to write, ``{name: {key: value}}`` (e.g. simulator
            generator parameters).
        default_qos: offered QoS recorded for topics added implicitly by :meth:`write`
            (default: reliable, volatile, keep_last 1000 -- what ``slip_bag play`` offers).
        chunk_size: uncompressed bytes per chunk.
        compression: ``zstd`` | ``lz4`` | ``none``.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        metadata: dict[str, dict[str, str]] | None = None,
        default_qos: QosProfile | None = None,
        chunk_size: int = 1024 * 1024,
        compression: str = "zstd",
    ) -> None:
        self._bag = McapBagWriter(path, chunk_size=chunk_size, compression=compression)
        self._default_qos = default_qos or QosProfile()
        self.path = self._bag.path
        self._types: dict[str, str] = {}
        for name, data in (metadata or {}).items():
            self.add_metadata(name, data)

    def add_topic(
        self,
        topic: str,
        type_name: str,
        qos: Iterable[QosProfile] | str | None = None,
        schema_text: str | None = None,
    ) -> None:
        """Declare a topic (optional: :meth:`write` declares topics on first use).

        Args:
            topic: topic name.
            type_name: ``pkg/msg/Type`` (``pkg/Type`` accepted).
            qos: offered QoS profiles, or an ``offered_qos_profiles`` YAML string as
                found in another bag (kept verbatim).
            schema_text: full ``ros2msg`` definition; default: built from the ament index.
                Give it for types that are not installed here.

        Raises:
            SchemaNotFoundError: no schema_text and the type's ``.msg`` is not installed.
            TopicError: the topic exists with another type.
        """
        type_name = normalize_type_name(type_name)
        text = schema_text if schema_text is not None else message_definition(type_name)
        if qos is None:
            qos_yaml = dump_qos_profiles([self._default_qos])
        elif isinstance(qos, str):
            qos_yaml = qos
        else:
            qos_yaml = dump_qos_profiles(list(qos))
        self._bag.add_topic(topic, type_name, text, qos_yaml, type_hash(type_name))
        self._types[topic] = type_name

    def write(
        self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Serialize (CDR) and write one ROS message; publish time defaults to log time."""
        type_name = self._types.get(topic)
        msg_type = message_type_name(msg)
        if type_name is None:
            self.add_topic(topic, msg_type)
        elif type_name != msg_type:
            raise TopicError(f"topic {topic!r} has type {type_name}, got a {msg_type}")
        self._bag.write(topic, _serialize(msg), log_time_ns, publish_time_ns)

    def write_serialized(
        self,
        topic: str,
        type_name: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        qos: Iterable[QosProfile] | str | None = None,
        schema_text: str | None = None,
    ) -> None:
        """Write already-serialized CDR bytes (the recorder's path: no deserialization)."""
        if topic not in self._types:
            self.add_topic(topic, type_name, qos=qos, schema_text=schema_text)
        elif self._types[topic] != normalize_type_name(type_name):
            raise TopicError(f"topic {topic!r} has type {self._types[topic]}, got {type_name}")
        self._bag.write(topic, data, log_time_ns, publish_time_ns)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write an MCAP metadata record (values must be strings)."""
        self._bag.add_metadata(name, data)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return self._bag.counts

    def flush(self) -> None:
        """Write the current chunk to disk (a killed process keeps what was flushed)."""
        self._bag.flush()

    def close(self) -> None:
        """Finish the file (summary, indexes, rosbag2 metadata)."""
        self._bag.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------------
# Reader
# ---------------------------------------------------------------------------------------------


class BagMessage:
    """One message of a bag; :attr:`msg` deserializes lazily on first access."""

    __slots__ = ("_decoder", "_msg", "data", "log_time_ns", "publish_time_ns", "sequence",
                 "topic", "type_name")

    def __init__(
        self,
        topic: str,
        type_name: str,
        log_time_ns: int,
        publish_time_ns: int,
        sequence: int,
        data: bytes,
        decoder: Callable[[bytes], Any],
    ) -> None:
        self.topic = topic
        self.type_name = type_name
        self.log_time_ns = log_time_ns
        self.publish_time_ns = publish_time_ns
        self.sequence = sequence
        self.data = data
        self._decoder = decoder
        self._msg: Any = None

    @property
    def msg(self) -> Any:
        """The deserialized message (installed class, or a dynamic object from the schema)."""
        if self._msg is None:
            self._msg = self._decoder(self.data)
        return self._msg

    def __repr__(self) -> str:
        return (
            f"BagMessage({self.topic!r}, {self.type_name!r}, log={self.log_time_ns}, "
            f"{len(self.data)} bytes)"
        )


class BagReader:
    """Read an MCAP bag written by rosbag2 or by :class:`BagWriter`.

    Args:
        path: the ``.mcap`` file (or a rosbag2 directory holding exactly one ``.mcap``).
        decode: ``auto`` (installed class if importable, else dynamic from the stored
            schema), ``installed`` (fail if the class is missing) or ``dynamic`` (always
            decode from the stored schema with ``mcap_ros2``).

    Raises:
        BagFormatError: not an MCAP file.
    """

    def __init__(self, path: str | os.PathLike[str], decode: DecodeMode = "auto") -> None:
        p = Path(path)
        if p.is_dir():
            files = sorted(p.glob("*.mcap"))
            if len(files) != 1:
                raise TopicError(
                    f"{p} is a directory with {len(files)} .mcap files; give one file"
                )
            p = files[0]
        self.path = p
        self._raw = McapBagReader(p)
        self._decode_mode: DecodeMode = decode
        self._type_by_topic: dict[str, str] = {}
        self._schema_by_topic: dict[str, tuple[str, str, bytes]] = {}
        for ch in self._raw.channels.values():
            schema = self._raw.schemas.get(ch.schema_id)
            if schema is not None:
                self._type_by_topic[ch.topic] = schema.name
                self._schema_by_topic[ch.topic] = (schema.name, schema.encoding, schema.data)
        self._decoders: dict[str, Callable[[bytes], Any]] = {}

    @property
    def damage(self) -> str | None:
        """What is wrong with the file (None if nothing found so far)."""
        return self._raw.damage

    @property
    def header(self) -> tuple[str, str]:
        """(profile, library) of the MCAP header."""
        return self._raw.header

    @property
    def message_count(self) -> int:
        """Total messages."""
        return self._raw.message_count

    @property
    def start_ns(self) -> int:
        """First log time."""
        return self._raw.start_ns

    @property
    def end_ns(self) -> int:
        """Last log time."""
        return self._raw.end_ns

    @property
    def raw(self) -> McapBagReader:
        """The container-level reader."""
        return self._raw

    def topics(self) -> list[TopicInfo]:
        """Topics with type names and message counts."""
        return self._raw.topics()

    def metadata(self) -> dict[str, dict[str, str]]:
        """User metadata records by name (the ``rosbag2`` record is left out)."""
        return {k: v for k, v in self._raw.metadata().items() if k != ROSBAG2_METADATA_NAME}

    def rosbag2_metadata(self) -> dict[str, Any] | None:
        """The parsed ``rosbag2`` bag metadata, when present."""
        return read_rosbag2_metadata(self._raw)

    def qos_profiles(self, topic: str) -> list[QosProfile]:
        """The offered QoS profiles recorded for a topic ([] if absent or unreadable)."""
        for t in self._raw.topics():
            if t.topic == topic:
                try:
                    return parse_qos_profiles(t.offered_qos_profiles)
                except Exception:
                    return []
        return []

    def schema_text(self, topic: str) -> str:
        """The ``ros2msg`` definition stored for a topic."""
        entry = self._schema_by_topic.get(topic)
        if entry is None:
            raise TopicError(f"no schema for topic {topic!r} in {self.path}")
        return entry[2].decode("utf-8", errors="replace")

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages in log-time order with ``start_ns <= log_time < end_ns``."""
        topic_list = list(topics) if topics is not None else None
        for raw in self._raw.iter_raw(topic_list, start_ns, end_ns):
            yield self._wrap(raw)

    def _wrap(self, raw: RawMessage) -> BagMessage:
        decoder = self._decoders.get(raw.topic)
        if decoder is None:
            decoder = self._make_decoder(raw.topic)
            self._decoders[raw.topic] = decoder
        return BagMessage(
            raw.topic,
            self._type_by_topic.get(raw.topic, ""),
            raw.log_time_ns,
            raw.publish_time_ns,
            raw.sequence,
            raw.data,
            decoder,
        )

    def _make_decoder(self, topic: str) -> Callable[[bytes], Any]:
        type_name = self._type_by_topic.get(topic, "")
        cls = message_class(type_name) if self._decode_mode != "dynamic" and type_name else None
        if cls is None and self._decode_mode == "installed":
            raise DecodeError(
                f"no installed Python class for {type_name!r} (topic {topic!r}): source the "
                "package that defines it, or read with decode='auto'"
            )
        dynamic: list[Callable[[bytes], Any]] = []

        def dynamic_decoder() -> Callable[[bytes], Any]:
            if not dynamic:
                dynamic.append(self._dynamic_decoder(topic))
            return dynamic[0]

        if cls is None:
            return lambda data: dynamic_decoder()(data)

        from rclpy.serialization import deserialize_message

        def decode_installed(data: bytes) -> Any:
            try:
                return deserialize_message(data, cls)
            except Exception as err:
                if self._decode_mode == "installed":
                    raise DecodeError(
                        f"cannot deserialize a {type_name} on {topic!r}: {err}"
                    ) from err
                return dynamic_decoder()(data)

        return decode_installed

    def _dynamic_decoder(self, topic: str) -> Callable[[bytes], Any]:
        entry = self._schema_by_topic.get(topic)
        if entry is None:
            raise DecodeError(f"topic {topic!r} has no schema: cannot decode dynamically")
        name, encoding, data = entry
        if encoding != "ros2msg":
            raise DecodeError(
                f"topic {topic!r}: schema encoding {encoding!r} cannot be decoded here "
                "(only ros2msg)"
            )
        from mcap_ros2._dynamic import generate_dynamic

        try:
            decoders = generate_dynamic(name, data.decode("utf-8"))
        except Exception as err:
            raise DecodeError(
                f"stored schema of {name} on {topic!r} does not parse: {err}"
            ) from err
        if name not in decoders:
            raise DecodeError(f"stored schema of {topic!r} does not define {name}")
        fn: Callable[[bytes], Any] = decoders[name]

        def decode(payload: bytes) -> Any:
            try:
                return fn(payload)
            except Exception as err:
                raise DecodeError(
                    f"cannot decode a {name} on {topic!r} with its stored schema: {err}"
                ) from err

        return decode
