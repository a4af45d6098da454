"""Pure helpers of ``slip_bag``: playback timing, argument validation, info formatting.

No rclpy here; :mod:`slip_bringup.slip_bag` wires these to publishers and subscriptions.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TextIO

from slip_bringup.core.mcap_bag import TopicInfo
from slip_bringup.core.qos import parse_qos_profiles

NS_PER_S = 1_000_000_000


# ---------------------------------------------------------------------------------------------
# Timing
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlaybackTimeline:
    """Maps bag log time to wall (monotonic) time for one pass through the bag.

    A message logged at ``t`` is due at ``wall_start + (t - bag_start) / rate``; /clock at
    wall time ``w`` reads ``bag_start + (w - wall_start) * rate``.
    """

    bag_start_ns: int
    wall_start_ns: int
    rate: float

    def due_wall_ns(self, log_time_ns: int) -> int:
        """Monotonic wall time at which a message logged at ``log_time_ns`` is published."""
        return self.wall_start_ns + round((log_time_ns - self.bag_start_ns) / self.rate)

    def bag_time_at(self, wall_ns: int) -> int:
        """Bag (playback) time at a monotonic wall time, for /clock."""
        return self.bag_start_ns + round((wall_ns - self.wall_start_ns) * self.rate)


def loop_pass_ns(start_ns: int, end_ns: int, gap_ns: int) -> int:
    """Time shift between two passes of ``--loop``: the played span plus ``gap_ns``.

    Pass k (from 0) plays every message at log time + k * this, and with its header stamp
    moved by as much, so replayed time never goes back and the last message of one pass and
    the first of the next are ``gap_ns`` apart.
    """
    if gap_ns <= 0:
        raise ValueError(f"the loop gap must be > 0 ns, got {gap_ns}")
    return max(0, end_ns - start_ns) + gap_ns


def shift_header_stamp(data: bytes, offset_ns: int) -> bytes | None:
    """A serialized message whose first field is a std_msgs/Header, stamp + ``offset_ns``.

    XCDR1 little-endian (the encapsulation header 00 01, then header.stamp sec int32,
    nanosec uint32). None when the buffer is not little-endian CDR, too short, or the shifted
    stamp does not fit builtin_interfaces/Time (the caller publishes it unchanged and warns).
    """
    if len(data) < 12 or data[0] != 0 or data[1] != 1:
        return None
    sec = int.from_bytes(data[4:8], "little", signed=True)
    nsec = int.from_bytes(data[8:12], "little")
    sec, nsec = divmod(sec * NS_PER_S + nsec + offset_ns, NS_PER_S)
    if not -(2**31) <= sec < 2**31:
        return None
    return (data[:4] + sec.to_bytes(4, "little", signed=True) + nsec.to_bytes(4, "little")
            + data[12:])


def lateness_summary(lateness_ns: list[int]) -> str:
    """``p50/p99/max`` publish lateness (actual - due) in ms, for the play summary."""
    if not lateness_ns:
        return "no timed messages"
    ordered = sorted(lateness_ns)
    n = len(ordered)

    def q(f: float) -> float:
        return ordered[min(n - 1, int(f * (n - 1) + 0.5))] / 1e6

    return (
        f"publish lateness vs schedule p50 {q(0.5):.3f} ms, p99 {q(0.99):.3f} ms, "
        f"max {ordered[-1] / 1e6:.3f} ms ({n} messages)"
    )


def validate_rate(rate: float) -> str | None:
    """Error text for a bad ``--rate`` (None if fine)."""
    if not rate > 0.0 or rate != rate or rate == float("inf"):
        return f"--rate must be a finite number > 0, got {rate}"
    return None


def validate_clock_hz(hz: float) -> str | None:
    """Error text for a bad ``--clock`` frequency (None if fine)."""
    if not 0.1 <= hz <= 10_000.0:
        return f"--clock frequency must be in 0.1..10000 Hz, got {hz}"
    return None


def parse_wait_for(items: Iterable[str]) -> dict[str, int]:
    """Parse ``--wait-for TOPIC=N`` items into ``{topic: N}``.

    Raises:
        ValueError: with a message that says what to fix.
    """
    out: dict[str, int] = {}
    for item in items:
        topic, sep, count = item.rpartition("=")
        if not sep or not topic.startswith("/"):
            raise ValueError(f"--wait-for {item!r}: expected /topic=N, e.g. /left/imu/heel=1")
        try:
            n = int(count)
        except ValueError as err:
            raise ValueError(f"--wait-for {item!r}: N must be an integer") from err
        if n < 0:
            raise ValueError(f"--wait-for {item!r}: N must be >= 0")
        out[topic] = n
    return out


def wanted_subscribers(
    topics: Iterable[str], wait_for_all: int, wait_for: Mapping[str, int]
) -> dict[str, int]:
    """How many matched subscriptions each played topic needs before playback starts."""
    need = {t: wait_for_all for t in topics if wait_for_all > 0}
    need.update(wait_for)
    return {t: n for t, n in need.items() if n > 0}


def missing_subscribers(need: Mapping[str, int], have: Mapping[str, int]) -> dict[str, str]:
    """``{topic: 'have/need'}`` for every topic still short of subscribers."""
    return {t: f"{have.get(t, 0)}/{n}" for t, n in need.items() if have.get(t, 0) < n}


# ---------------------------------------------------------------------------------------------
# Topic selection for record --all
# ---------------------------------------------------------------------------------------------

DEFAULT_EXCLUDED = ("/rosout", "/parameter_events")


def record_topic_wanted(
    topic: str,
    explicit: Iterable[str] | None,
    exclude: re.Pattern[str] | None,
    include_hidden: bool = False,
) -> bool:
    """Whether ``slip_bag record`` subscribes ``topic`` (explicit list or ``--all`` rules)."""
    if explicit is not None:
        return topic in set(explicit)
    if exclude is not None and exclude.search(topic):
        return False
    if topic in DEFAULT_EXCLUDED:
        return False
    return include_hidden or "/_" not in topic


# ---------------------------------------------------------------------------------------------
# Info formatting
# ---------------------------------------------------------------------------------------------


def format_duration(ns: int) -> str:
    """``12.345 s``."""
    return f"{ns / NS_PER_S:.3f} s"


def topic_rate_hz(count: int, first_ns: int, last_ns: int) -> float | None:
    """Mean message rate ``(count - 1) / (last - first)``; None when undefined."""
    if count < 2 or last_ns <= first_ns:
        return None
    return (count - 1) * NS_PER_S / (last_ns - first_ns)


def _qos_summary(text: str) -> str:
    try:
        profiles = parse_qos_profiles(text)
    except Exception:
        return "qos: unreadable"
    if not profiles:
        return "qos: -"
    p = profiles[0]
    hist = f"keep_last({p.depth})" if p.history == "keep_last" else p.history
    more = f" +{len(profiles) - 1}" if len(profiles) > 1 else ""
    return f"qos: {p.reliability}/{p.durability}/{hist}{more}"


def format_info(
    path: str,
    size_bytes: int,
    header: tuple[str, str],
    topics: list[TopicInfo],
    per_topic_times: Mapping[str, tuple[int, int, int]] | None,
    start_ns: int,
    end_ns: int,
    metadata: Mapping[str, Mapping[str, str]],
    damage: str | None,
    indexed: bool,
) -> str:
    """The text of ``slip_bag info``.

    Args:
        path: the bag file shown.
        size_bytes: its size.
        header: (profile, library) of the MCAP header.
        topics: topics with types and counts (from the summary or a scan).
        per_topic_times: ``topic -> (count, first_ns, last_ns)`` from a full read (rates and
            counts as actually readable), or None when only the summary was read.
        start_ns: first log time.
        end_ns: last log time.
        metadata: MCAP metadata records by name.
        damage: the reader's damage report (None if intact).
        indexed: whether the summary's chunk indexes were usable.
    """
    total = sum(t.count for t in topics)
    lines = [
        f"File:       {path} ({size_bytes / 1e6:.3f} MB)",
        f"Profile:    {header[0] or '-'}    Library: {header[1] or '-'}",
        f"Index:      {'summary + chunk indexes' if indexed else 'none usable: read linearly'}",
        f"Messages:   {total}",
        f"Duration:   {format_duration(max(0, end_ns - start_ns))}",
        f"Start:      {start_ns / NS_PER_S:.9f} s    End: {end_ns / NS_PER_S:.9f} s",
        f"Topics ({len(topics)}):",
    ]
    width = max([len(t.topic) for t in topics] + [5])
    twidth = max([len(t.type_name) for t in topics] + [4])
    for t in topics:
        count = t.count
        rate = None
        if per_topic_times is not None:
            c = per_topic_times.get(t.topic)
            count = c[0] if c else 0
            rate = topic_rate_hz(*c) if c else None
        rate_text = f"{rate:10.2f} Hz" if rate is not None else "         - Hz"
        lines.append(
            f"  {t.topic:<{width}}  {t.type_name:<{twidth}}  {count:>9} msgs  {rate_text}  "
            f"{_qos_summary(t.offered_qos_profiles)}"
        )
    if metadata:
        lines.append("Metadata:")
        for name, data in sorted(metadata.items()):
            lines.append(f"  {name}:")
            for k, v in sorted(data.items()):
                shown = v if len(v) <= 200 and "\n" not in v else f"<{len(v)} chars>"
                lines.append(f"    {k}: {shown}")
    lines.append(f"Damage:     {damage if damage else 'none'}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Progress on stderr
# ---------------------------------------------------------------------------------------------


class Progress:
    """Throttled progress lines on a stream (stderr): at most one per ``period_s``."""

    def __init__(
        self, label: str, total: int | None, period_s: float = 2.0, stream: TextIO | None = None,
        enabled: bool = True,
    ) -> None:
        self.label = label
        self.total = total
        self.period_s = period_s
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self._last = time.monotonic()
        self._t0 = self._last

    def update(self, done: int, extra: str = "") -> None:
        """Print a line if the period has elapsed."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < self.period_s:
            return
        self._last = now
        pct = f" ({100.0 * done / self.total:.0f}%)" if self.total else ""
        tail = f", {extra}" if extra else ""
        print(
            f"[slip_bag] {self.label}: {done} msgs{pct}, {now - self._t0:.1f} s{tail}",
            file=self.stream,
            flush=True,
        )
