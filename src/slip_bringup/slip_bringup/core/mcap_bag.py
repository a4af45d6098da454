"""MCAP container layer of the bag tools: rosbag2-style writing and damage-tolerant reading.

No ROS imports here: payloads are CDR bytes, schemas are ``ros2msg`` texts. The ROS-aware
layer (:mod:`slip_bringup.bag_io`) adds message (de)serialization and schema lookup.

Writing (:class:`McapBagWriter`) produces what rosbag2's MCAP storage plugin writes: header
profile ``ros2``; one schema per type (name ``pkg/msg/Type``, encoding ``ros2msg``, data = the
full definition text); one channel per topic (message encoding ``cdr``, metadata
``offered_qos_profiles`` and ``topic_type_hash``); messages with log time = receive time and
publish time = send time; chunked, zstd compressed (rosbag2's ``zstd_fast`` preset; its
default is uncompressed) with chunk CRCs, message indexes, statistics and summary; and on
close a ``rosbag2`` metadata record whose ``serialized_metadata`` is the bag metadata YAML
(version 9, as Jazzy writes it) so that ``ros2 bag info/play`` on a full ROS install reads the
file without a ``metadata.yaml``.

Reading (:class:`McapBagReader`) uses the summary (chunk indexes) when the file is intact and
falls back to a strict, non-seeking scan of the records from the start when the summary is
missing or unusable (truncated file, killed recorder, garbage footer). Whatever goes wrong is
recorded in :attr:`McapBagReader.damage`; everything readable before the damage is returned.
A chunk whose content is corrupt (bad CRC, bad compression, bad inner record) is skipped,
reported, and reading goes on with the next chunk when the outer framing is intact.
"""

from __future__ import annotations

import heapq
import io
import os
import struct
import threading
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml
import zstandard
from mcap.writer import CompressionType, Writer

from slip_bringup.core.bag_errors import BagError, BagFormatError, TopicError

MCAP_MAGIC = b"\x89MCAP0\r\n"
PROFILE = "ros2"
MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"
ROSBAG2_METADATA_NAME = "rosbag2"
ROSBAG2_METADATA_VERSION = 9
LIBRARY = "slipguard-bag_io/0.1.0 (mcap-python)"
"""Header ``library`` string (rosbag2 writes ``libmcap <version>``; we name ourselves)."""

_OP_HEADER = 0x01
_OP_FOOTER = 0x02
_OP_SCHEMA = 0x03
_OP_CHANNEL = 0x04
_OP_MESSAGE = 0x05
_OP_CHUNK = 0x06
_OP_METADATA = 0x0C
_OP_DATA_END = 0x0F
_MAX_RECORD = 1 << 32


# ---------------------------------------------------------------------------------------------
# Data classes
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SchemaInfo:
    """One MCAP schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelInfo:
    """One MCAP channel record."""

    id: int
    topic: str
    schema_id: int
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class TopicInfo:
    """What ``slip_bag info`` shows per topic.

    Attributes:
        topic: topic name.
        type_name: ``pkg/msg/Type`` (the schema name).
        count: number of messages (from the statistics, or counted when the file is damaged).
        message_encoding: ``cdr`` for ROS 2 bags.
        offered_qos_profiles: the channel's ``offered_qos_profiles`` YAML ('' if absent).
        type_hash: the channel's ``topic_type_hash`` ('' if absent).
    """

    topic: str
    type_name: str
    count: int
    message_encoding: str
    offered_qos_profiles: str
    type_hash: str


@dataclass(slots=True)
class RawMessage:
    """One message record with its channel resolved."""

    topic: str
    channel_id: int
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass
class _ScanResult:
    header: tuple[str, str] | None = None
    schemas: dict[int, SchemaInfo] = field(default_factory=dict)
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    # (log_time, order, channel_id, publish_time, sequence, data)
    messages: list[tuple[int, int, int, int, int, bytes]] = field(default_factory=list)
    damage: list[str] = field(default_factory=list)
    footer_seen: bool = False


# ---------------------------------------------------------------------------------------------
# Strict record parsing (every length is checked against the bytes available)
# ---------------------------------------------------------------------------------------------


class _RecordParseError(ValueError):
    pass


class _Cursor:
    __slots__ = ("buf", "pos")

    def __init__(self, buf: bytes) -> None:
        self.buf = buf
        self.pos = 0

    def take(self, n: int) -> bytes:
        end = self.pos + n
        if n < 0 or end > len(self.buf):
            raise _RecordParseError(
                f"field of {n} bytes runs past the end of a {len(self.buf)}-byte record"
            )
        out = self.buf[self.pos : end]
        self.pos = end
        return out

    def u16(self) -> int:
        return int(struct.unpack_from("<H", self.take(2))[0])

    def u32(self) -> int:
        return int(struct.unpack_from("<I", self.take(4))[0])

    def u64(self) -> int:
        return int(struct.unpack_from("<Q", self.take(8))[0])

    def string(self) -> str:
        raw = self.take(self.u32())
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as err:
            raise _RecordParseError(f"string field is not UTF-8: {err}") from err

    def string_map(self) -> dict[str, str]:
        length = self.u32()
        end = self.pos + length
        if end > len(self.buf):
            raise _RecordParseError("map field runs past the end of its record")
        out: dict[str, str] = {}
        while self.pos < end:
            key = self.string()
            out[key] = self.string()
        if self.pos != end:
            raise _RecordParseError("map field length does not match its entries")
        return out


def _parse_schema(body: bytes) -> SchemaInfo:
    c = _Cursor(body)
    sid = c.u16()
    name = c.string()
    encoding = c.string()
    data = c.take(c.u32())
    return SchemaInfo(sid, name, encoding, data)


def _parse_channel(body: bytes) -> ChannelInfo:
    c = _Cursor(body)
    cid = c.u16()
    sid = c.u16()
    topic = c.string()
    enc = c.string()
    meta = c.string_map()
    return ChannelInfo(cid, topic, sid, enc, meta)


def _parse_message(body: bytes) -> tuple[int, int, int, int, bytes]:
    if len(body) < 22:
        raise _RecordParseError(f"message record of {len(body)} bytes is shorter than 22")
    cid, seq, log_t, pub_t = struct.unpack_from("<HIQQ", body)
    return cid, seq, log_t, pub_t, body[22:]


def _parse_metadata(body: bytes) -> tuple[str, dict[str, str]]:
    c = _Cursor(body)
    name = c.string()
    return name, c.string_map()


def _decode_chunk(body: bytes) -> tuple[int, int, bytes]:
    """Return (message_start_time, message_end_time, uncompressed records) of a chunk body."""
    c = _Cursor(body)
    start = c.u64()
    end = c.u64()
    usize = c.u64()
    crc = c.u32()
    compression = c.string()
    data = c.take(c.u64())
    if compression == "zstd":
        try:
            raw = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
        except zstandard.ZstdError as err:
            raise _RecordParseError(f"zstd decompression failed: {err}") from err
    elif compression == "lz4":
        try:
            import lz4.frame  # type: ignore[import-not-found,import-untyped,unused-ignore]

            raw = lz4.frame.decompress(data)
        except Exception as err:
            raise _RecordParseError(f"lz4 decompression failed: {err}") from err
    elif compression == "":
        raw = data
    else:
        raise _RecordParseError(f"unsupported chunk compression {compression!r}")
    if len(raw) != usize:
        raise _RecordParseError(
            f"chunk decompressed to {len(raw)} bytes, its header says {usize}"
        )
    if crc != 0 and zlib.crc32(raw) != crc:
        raise _RecordParseError("chunk CRC mismatch (content corrupted)")
    return start, end, raw


def _iter_chunk_records(raw: bytes) -> Iterator[tuple[int, bytes]]:
    pos = 0
    n = len(raw)
    while pos < n:
        if pos + 9 > n:
            raise _RecordParseError("truncated record header inside chunk")
        op, length = struct.unpack_from("<BQ", raw, pos)
        pos += 9
        if pos + length > n:
            raise _RecordParseError(
                f"record (opcode 0x{op:02x}, {length} bytes) runs past the end of its chunk"
            )
        yield op, raw[pos : pos + length]
        pos += length


# ---------------------------------------------------------------------------------------------
# Writer
# ---------------------------------------------------------------------------------------------


class McapBagWriter:
    """Thread-safe writer of rosbag2-compatible MCAP files (see module docstring).

    Args:
        path: output ``.mcap`` file (parent directories are created).
        chunk_size: uncompressed bytes per chunk before it is compressed and written.
        compression: ``zstd`` (default), ``lz4`` or ``none``.
        library: the header's library string.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        chunk_size: int = 1024 * 1024,
        compression: str = "zstd",
        library: str = LIBRARY,
    ) -> None:
        comp = {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
        }.get(compression)
        if comp is None:
            raise BagError(f"unknown compression {compression!r}: use zstd, lz4 or none")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=comp)
        self._writer.start(profile=PROFILE, library=library)
        self._lock = threading.Lock()
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}  # topic -> (channel id, type)
        self._topic_meta: dict[str, dict[str, str]] = {}
        self._counts: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._closed = False

    # -- topics ---------------------------------------------------------------------------
    def has_topic(self, topic: str) -> bool:
        """Whether ``topic`` has a channel already."""
        return topic in self._channels

    def add_topic(
        self,
        topic: str,
        type_name: str,
        schema_text: str,
        offered_qos_profiles: str = "",
        type_hash: str = "",
        schema_encoding: str = SCHEMA_ENCODING,
    ) -> int:
        """Register a channel (and its schema, once per type). Idempotent for the same type.

        Raises:
            TopicError: if the topic exists with another type.
        """
        with self._lock:
            self._check_open()
            if topic in self._channels:
                cid, existing = self._channels[topic]
                if existing != type_name:
                    raise TopicError(
                        f"topic {topic!r} already has type {existing!r}, cannot write "
                        f"{type_name!r} to it"
                    )
                return cid
            sid = self._schema_ids.get(type_name)
            if sid is None:
                sid = self._writer.register_schema(
                    name=type_name, encoding=schema_encoding, data=schema_text.encode("utf-8")
                )
                self._schema_ids[type_name] = sid
            meta = {"offered_qos_profiles": offered_qos_profiles, "topic_type_hash": type_hash}
            cid = self._writer.register_channel(
                topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=sid, metadata=meta
            )
            self._channels[topic] = (cid, type_name)
            self._topic_meta[topic] = meta
            self._counts[topic] = 0
            self._sequence[topic] = 0
            return cid

    # -- messages ---------------------------------------------------------------------------
    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Append one serialized message to a registered topic.

        Raises:
            TopicError: unknown topic.
            BagError: negative time or closed writer.
        """
        if log_time_ns < 0 or (publish_time_ns is not None and publish_time_ns < 0):
            raise BagError(f"negative timestamp on {topic!r}: log {log_time_ns}")
        with self._lock:
            self._check_open()
            entry = self._channels.get(topic)
            if entry is None:
                raise TopicError(f"topic {topic!r} has no channel: call add_topic first")
            seq = self._sequence[topic]
            self._sequence[topic] = seq + 1
            self._writer.add_message(
                channel_id=entry[0],
                log_time=log_time_ns,
                data=data,
                publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                sequence=seq & 0xFFFFFFFF,
            )
            self._counts[topic] += 1
            self._start_ns = log_time_ns if self._start_ns is None else min(
                self._start_ns, log_time_ns
            )
            self._end_ns = log_time_ns if self._end_ns is None else max(self._end_ns, log_time_ns)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write an MCAP metadata record (name ``rosbag2`` is reserved)."""
        if name == ROSBAG2_METADATA_NAME:
            raise BagError("metadata name 'rosbag2' is reserved for the bag metadata record")
        bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise BagError(f"metadata {name!r}: keys and values must be str (bad keys: {bad})")
        with self._lock:
            self._check_open()
            self._writer.add_metadata(name, dict(data))

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        with self._lock:
            return dict(self._counts)

    def flush(self) -> None:
        """Close the current chunk and push everything to the OS.

        A process killed after this still leaves every message written so far readable
        (through the non-seeking fallback of the reader).
        """
        with self._lock:
            if not self._closed:
                self._writer.flush()  # type: ignore[no-untyped-call]

    def close(self) -> None:
        """Write the rosbag2 metadata record and the summary, and close the file."""
        with self._lock:
            if self._closed:
                return
            try:
                self._writer.add_metadata(
                    ROSBAG2_METADATA_NAME,
                    {
                        "serialized_metadata": self._rosbag2_metadata_yaml(),
                        "ROS_DISTRO": os.environ.get("ROS_DISTRO", "jazzy"),
                    },
                )
                self._writer.finish()  # type: ignore[no-untyped-call]
            finally:
                self._closed = True
                self._file.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self.path} is already closed")

    def _rosbag2_metadata_yaml(self) -> str:
        from slip_bringup.core.qos import parse_qos_profiles, qos_profile_to_dict

        start = self._start_ns or 0
        duration = (self._end_ns or 0) - start
        total = sum(self._counts.values())
        topics: list[dict[str, Any]] = []
        for topic, (_cid, type_name) in self._channels.items():
            meta = self._topic_meta[topic]
            try:
                qos = [qos_profile_to_dict(p) for p in parse_qos_profiles(
                    meta["offered_qos_profiles"])]
            except BagError:
                qos = []
            topics.append(
                {
                    "topic_metadata": {
                        "name": topic,
                        "type": type_name,
                        "serialization_format": MESSAGE_ENCODING,
                        "offered_qos_profiles": qos,
                        "type_description_hash": meta["topic_type_hash"],
                    },
                    "message_count": self._counts[topic],
                }
            )
        doc = {
            "version": ROSBAG2_METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.path.name],
            "files": [
                {
                    "path": self.path.name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": total,
                }
            ],
            "custom_data": {},
            "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
        }
        return str(yaml.safe_dump(doc, sort_keys=False, default_flow_style=False))

    def __enter__(self) -> McapBagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------------
# Reader
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _ChunkRef:
    start: int
    end: int
    offset: int
    length: int
    channel_ids: frozenset[int]


class McapBagReader:
    """Read an MCAP bag, tolerating truncation and corruption (see module docstring).

    Args:
        path: the ``.mcap`` file.

    Raises:
        BagFormatError: the file does not start with the MCAP magic and header.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        try:
            self._size = self.path.stat().st_size
        except OSError as err:
            raise BagFormatError(f"cannot open bag {self.path}: {err}") from err
        self._damage: list[str] = []
        self.header: tuple[str, str] = ("", "")
        self.schemas: dict[int, SchemaInfo] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self._metadata: dict[str, dict[str, str]] = {}
        self._counts: dict[int, int] | None = None
        self._start_ns = 0
        self._end_ns = 0
        self._chunks: list[_ChunkRef] | None = None
        self._scan: _ScanResult | None = None
        with open(self.path, "rb") as f:
            magic = f.read(8)
            if magic != MCAP_MAGIC:
                if len(magic) < 8 and MCAP_MAGIC.startswith(magic):
                    self._empty(f"file truncated to {len(magic)} bytes (inside the MCAP magic)")
                    return
                raise BagFormatError(
                    f"{self.path} is not an MCAP file (first bytes {magic[:8]!r}); "
                    "slip_bag reads MCAP bags only (rosbag2 -s mcap)"
                )
            header = self._read_header(f)
            if header is None:
                self._empty(f"file truncated to {self._size} bytes (inside the MCAP header)")
                return
            self.header = header
            reason = self._try_index(f)
        if reason is not None:
            self._scan_file(reason)

    def _empty(self, why: str) -> None:
        self._scan = _ScanResult()
        self._add_damage(why)

    # -- public ----------------------------------------------------------------------------
    @property
    def damage(self) -> str | None:
        """What went wrong reading the file (None if nothing), updated while reading."""
        return "; ".join(self._damage) if self._damage else None

    @property
    def indexed(self) -> bool:
        """True when messages are read through the summary's chunk indexes."""
        return self._chunks is not None

    @property
    def message_count(self) -> int:
        """Total number of messages (statistics, or counted in a damaged file)."""
        return sum(self._channel_counts().values())

    @property
    def start_ns(self) -> int:
        """Log time of the first message (0 if none)."""
        return self._start_ns

    @property
    def end_ns(self) -> int:
        """Log time of the last message (0 if none)."""
        return self._end_ns

    def topics(self) -> list[TopicInfo]:
        """Every topic with its type and message count, sorted by topic name."""
        counts = self._channel_counts()
        out = []
        for cid, ch in self.channels.items():
            schema = self.schemas.get(ch.schema_id)
            out.append(
                TopicInfo(
                    topic=ch.topic,
                    type_name=schema.name if schema else "",
                    count=counts.get(cid, 0),
                    message_encoding=ch.message_encoding,
                    offered_qos_profiles=ch.metadata.get("offered_qos_profiles", ""),
                    type_hash=ch.metadata.get("topic_type_hash", ""),
                )
            )
        return sorted(out, key=lambda t: t.topic)

    def schema_for_topic(self, topic: str) -> SchemaInfo | None:
        """The schema record of a topic's channel."""
        for ch in self.channels.values():
            if ch.topic == topic:
                return self.schemas.get(ch.schema_id)
        return None

    def metadata(self) -> dict[str, dict[str, str]]:
        """MCAP metadata records by name (including ``rosbag2`` when present)."""
        return {k: dict(v) for k, v in self._metadata.items()}

    def iter_raw(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[RawMessage]:
        """Messages in log-time order (file order among equal times), ``start <= t < end``.

        Damage met on the way is appended to :attr:`damage`; iteration then goes on with
        what is still readable.
        """
        wanted: set[int] | None = None
        if topics is not None:
            names = set(topics)
            wanted = {cid for cid, ch in self.channels.items() if ch.topic in names}
        if self._chunks is not None:
            yield from self._iter_indexed(wanted, start_ns, end_ns)
        else:
            assert self._scan is not None
            for log_t, _o, cid, pub_t, seq, data in self._scan.messages:
                if wanted is not None and cid not in wanted:
                    continue
                if start_ns is not None and log_t < start_ns:
                    continue
                if end_ns is not None and log_t >= end_ns:
                    continue
                yield RawMessage(self._topic_of(cid), cid, log_t, pub_t, seq, data)

    def verify(self) -> dict[str, tuple[int, int, int]]:
        """Read every message once; return ``topic -> (count, first_ns, last_ns)``.

        Detects damage inside chunks of an indexed file (``damage`` is updated).
        """
        out: dict[str, tuple[int, int, int]] = {}
        for m in self.iter_raw():
            c = out.get(m.topic)
            if c is None:
                out[m.topic] = (1, m.log_time_ns, m.log_time_ns)
            else:
                out[m.topic] = (c[0] + 1, min(c[1], m.log_time_ns), max(c[2], m.log_time_ns))
        return out

    # -- internals -------------------------------------------------------------------------
    def _topic_of(self, cid: int) -> str:
        ch = self.channels.get(cid)
        return ch.topic if ch else f"<unknown channel {cid}>"

    def _channel_counts(self) -> dict[int, int]:
        if self._counts is not None:
            return self._counts
        counts: dict[int, int] = {}
        if self._scan is not None:
            for m in self._scan.messages:
                counts[m[2]] = counts.get(m[2], 0) + 1
        self._counts = counts
        return counts

    def _add_damage(self, text: str) -> None:
        if text not in self._damage:
            self._damage.append(text)

    def _read_header(self, f: IO[bytes]) -> tuple[str, str] | None:
        """The (profile, library) of the header record; None if the file ends inside it."""
        head = f.read(9)
        if len(head) < 9:
            if head and head[0] != _OP_HEADER:
                raise BagFormatError(f"{self.path}: first record is not an MCAP header")
            return None
        op, length = struct.unpack("<BQ", head)
        if op != _OP_HEADER:
            raise BagFormatError(f"{self.path}: first record is not an MCAP header")
        body = f.read(length)
        if len(body) < length:
            return None
        try:
            c = _Cursor(body)
            return c.string(), c.string()
        except _RecordParseError as err:
            raise BagFormatError(f"{self.path}: bad MCAP header: {err}") from err

    def _try_index(self, f: IO[bytes]) -> str | None:
        """Load the summary; return why it cannot be used, or None."""
        from mcap.reader import SeekingReader

        try:
            f.seek(0)
            summary = SeekingReader(f, record_size_limit=self._size).get_summary()
        except Exception as err:
            return (
                "no footer/summary at the end of the file (truncated, or its writer was "
                f"killed before closing it; {type(err).__name__})"
            )
        if summary is None:
            return "file has no summary section"
        if summary.statistics is None:
            return "summary has no statistics record"
        if not summary.chunk_indexes and summary.statistics.message_count > 0:
            return "summary has no chunk indexes (unchunked file)"
        chunks = []
        for ci in summary.chunk_indexes:
            if ci.chunk_start_offset + ci.chunk_length > self._size:
                return "a chunk index points past the end of the file"
            chunks.append(
                _ChunkRef(
                    ci.message_start_time,
                    ci.message_end_time,
                    ci.chunk_start_offset,
                    ci.chunk_length,
                    frozenset(ci.message_index_offsets),
                )
            )
        self.schemas = {
            sid: SchemaInfo(sid, s.name, s.encoding, bytes(s.data))
            for sid, s in summary.schemas.items()
        }
        self.channels = {
            cid: ChannelInfo(cid, c.topic, c.schema_id, c.message_encoding, dict(c.metadata))
            for cid, c in summary.channels.items()
        }
        stats = summary.statistics
        self._counts = {int(k): int(v) for k, v in stats.channel_message_counts.items()}
        self._start_ns = int(stats.message_start_time)
        self._end_ns = int(stats.message_end_time)
        for mi in summary.metadata_indexes:
            try:
                f.seek(mi.offset)
                head = f.read(9)
                op, length = struct.unpack("<BQ", head)
                body = f.read(length)
                if op != _OP_METADATA or len(body) < length:
                    raise _RecordParseError("metadata index does not point to a metadata record")
                name, data = _parse_metadata(body)
                self._metadata[name] = data
            except (struct.error, _RecordParseError) as err:
                self._add_damage(f"metadata record {mi.name!r} unreadable: {err}")
        chunks.sort(key=lambda c: (c.start, c.offset))
        self._chunks = chunks
        return None

    def _read_chunk(self, f: IO[bytes], ref: _ChunkRef) -> list[tuple[int, int, int, int, bytes]]:
        f.seek(ref.offset)
        blob = f.read(ref.length)
        if len(blob) < ref.length or len(blob) < 9:
            raise _RecordParseError("chunk truncated")
        op, length = struct.unpack_from("<BQ", blob)
        if op != _OP_CHUNK or 9 + length > len(blob):
            raise _RecordParseError("chunk index does not point to a chunk record")
        _s, _e, raw = _decode_chunk(blob[9 : 9 + length])
        out = []
        for op, body in _iter_chunk_records(raw):
            if op == _OP_MESSAGE:
                out.append(_parse_message(body))
        return out

    def _iter_indexed(
        self, wanted: set[int] | None, start_ns: int | None, end_ns: int | None
    ) -> Iterator[RawMessage]:
        assert self._chunks is not None
        chunks = [
            c
            for c in self._chunks
            if (start_ns is None or c.end >= start_ns)
            and (end_ns is None or c.start < end_ns)
            and (wanted is None or not c.channel_ids or (c.channel_ids & wanted))
        ]
        heap: list[tuple[int, int, int, RawMessage]] = []
        i = 0
        with open(self.path, "rb") as f:
            while True:
                while i < len(chunks) and (not heap or chunks[i].start <= heap[0][0]):
                    ref = chunks[i]
                    i += 1
                    try:
                        records = self._read_chunk(f, ref)
                    except (_RecordParseError, struct.error, OSError) as err:
                        self._add_damage(
                            f"chunk at byte {ref.offset} ({ref.start}..{ref.end} ns) "
                            f"unreadable, its messages are skipped: {err}"
                        )
                        continue
                    for k, (cid, seq, log_t, pub_t, data) in enumerate(records):
                        if wanted is not None and cid not in wanted:
                            continue
                        if start_ns is not None and log_t < start_ns:
                            continue
                        if end_ns is not None and log_t >= end_ns:
                            continue
                        msg = RawMessage(self._topic_of(cid), cid, log_t, pub_t, seq, data)
                        heapq.heappush(heap, (log_t, ref.offset, k, msg))
                if not heap:
                    return
                yield heapq.heappop(heap)[3]

    def _scan_file(self, reason: str) -> None:
        """Non-seeking strict read of every record from the start (fallback path)."""
        res = _ScanResult()
        order = 0
        with open(self.path, "rb") as f:
            f.seek(8)
            while True:
                pos = f.tell()
                head = f.read(9)
                if not head:
                    res.damage.append(f"file ends at byte {pos} without a footer")
                    break
                if len(head) < 9:
                    res.damage.append(f"truncated record header at byte {pos}")
                    break
                op, length = struct.unpack("<BQ", head)
                if length > self._size - pos - 9:
                    res.damage.append(
                        f"record at byte {pos} (opcode 0x{op:02x}) claims {length} bytes, only "
                        f"{self._size - pos - 9} left: file truncated or corrupt"
                    )
                    break
                body = f.read(length)
                if len(body) < length:
                    res.damage.append(f"truncated record at byte {pos}")
                    break
                try:
                    if op == _OP_CHUNK:
                        try:
                            _s, _e, raw = _decode_chunk(body)
                            inner = list(_iter_chunk_records(raw))
                        except (_RecordParseError, struct.error) as err:
                            res.damage.append(
                                f"chunk at byte {pos} unreadable, its messages are skipped: {err}"
                            )
                            continue
                        for iop, ibody in inner:
                            order = self._scan_record(res, iop, ibody, order, pos)
                    elif op == _OP_FOOTER:
                        res.footer_seen = True
                        break
                    else:
                        order = self._scan_record(res, op, body, order, pos)
                except (_RecordParseError, struct.error) as err:
                    res.damage.append(f"bad record at byte {pos} (opcode 0x{op:02x}): {err}")
                    break
        res.messages.sort(key=lambda m: (m[0], m[1]))
        self.schemas = res.schemas
        self.channels = res.channels
        self._metadata = res.metadata
        if res.messages:
            self._start_ns = res.messages[0][0]
            self._end_ns = res.messages[-1][0]
        self._scan = res
        if res.footer_seen and not res.damage:
            # intact but not indexed (e.g. rosbag2 'fastwrite' preset): not damage.
            return
        self._add_damage(reason)
        for d in res.damage:
            self._add_damage(d)

    def _scan_record(self, res: _ScanResult, op: int, body: bytes, order: int, pos: int) -> int:
        if op == _OP_MESSAGE:
            cid, seq, log_t, pub_t, data = _parse_message(body)
            if cid not in res.channels:
                res.damage.append(f"message at byte {pos} on undeclared channel {cid}, skipped")
                return order
            res.messages.append((log_t, order, cid, pub_t, seq, data))
            return order + 1
        if op == _OP_SCHEMA:
            s = _parse_schema(body)
            res.schemas[s.id] = s
        elif op == _OP_CHANNEL:
            c = _parse_channel(body)
            res.channels[c.id] = c
        elif op == _OP_METADATA:
            name, entries = _parse_metadata(body)
            res.metadata[name] = entries
        return order


def read_rosbag2_metadata(reader: McapBagReader) -> dict[str, Any] | None:
    """Parse the ``rosbag2`` metadata record's ``serialized_metadata`` (None if absent)."""
    rec = reader.metadata().get(ROSBAG2_METADATA_NAME)
    if not rec or "serialized_metadata" not in rec:
        return None
    try:
        data = yaml.safe_load(io.StringIO(rec["serialized_metadata"]))
    except yaml.YAMLError:
        return None
    return data if isinstance(data, dict) else None
