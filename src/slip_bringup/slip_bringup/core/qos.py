"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``), without rclpy.

rosbag2 (Jazzy, bag metadata version 9) stores in each MCAP channel's metadata, key
``offered_qos_profiles``, the QoS the recorded publishers offered, as a YAML sequence emitted
by yaml-cpp, policies spelled with their rmw string names::

    - history: keep_last
      depth: 1000
      reliability: reliable
      durability: volatile
      deadline:
        sec: 9223372036
        nsec: 854775807
      ...

Older bags (metadata version <= 8, Humble) store the policies as integers (rmw enum values);
:func:`parse_qos_profiles` reads both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml

from slip_bringup.core.bag_errors import BagError

INFINITE_DURATION = (9223372036, 854775807)
"""RMW_DURATION_INFINITE as (sec, nsec): what DDS reports for 'no deadline/lifespan'."""

_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {
    0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"
}
_DURABILITY = {
    0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"
}
_LIVELINESS = {
    0: "system_default", 1: "automatic", 2: "manual_by_node", 3: "manual_by_topic",
    4: "unknown", 5: "best_available",
}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile (the fields of rmw_qos_profile_t that rosbag2 stores).

    Attributes:
        history: ``keep_last`` | ``keep_all`` | ``system_default`` | ``unknown``.
        depth: history depth (keep_last only; DDS discovery often reports 0).
        reliability: ``reliable`` | ``best_effort`` | ...
        durability: ``volatile`` | ``transient_local`` | ...
        deadline: (sec, nsec).
        lifespan: (sec, nsec).
        liveliness: ``automatic`` | ``manual_by_topic`` | ...
        liveliness_lease_duration: (sec, nsec).
        avoid_ros_namespace_conventions: as in rmw.
    """

    history: str = "keep_last"
    depth: int = 1000
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = INFINITE_DURATION
    lifespan: tuple[int, int] = INFINITE_DURATION
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = INFINITE_DURATION
    avoid_ros_namespace_conventions: bool = False


def _dump_one(p: QosProfile) -> str:
    def dur(name: str, value: tuple[int, int]) -> str:
        return f"  {name}:\n    sec: {value[0]}\n    nsec: {value[1]}"

    lines = [
        f"- history: {p.history}",
        f"  depth: {p.depth}",
        f"  reliability: {p.reliability}",
        f"  durability: {p.durability}",
        dur("deadline", p.deadline),
        dur("lifespan", p.lifespan),
        f"  liveliness: {p.liveliness}",
        dur("liveliness_lease_duration", p.liveliness_lease_duration),
        "  avoid_ros_namespace_conventions: "
        + ("true" if p.avoid_ros_namespace_conventions else "false"),
    ]
    return "\n".join(lines)


def dump_qos_profiles(profiles: list[QosProfile]) -> str:
    """Serialize profiles the way rosbag2 writes ``offered_qos_profiles`` (yaml-cpp style)."""
    if not profiles:
        return "[]"
    return "\n".join(_dump_one(p) for p in profiles)


def qos_profile_to_dict(p: QosProfile) -> dict[str, Any]:
    """The profile as the plain mapping rosbag2 puts in ``serialized_metadata`` (version 9)."""

    def dur(value: tuple[int, int]) -> dict[str, int]:
        return {"sec": value[0], "nsec": value[1]}

    return {
        "history": p.history,
        "depth": p.depth,
        "reliability": p.reliability,
        "durability": p.durability,
        "deadline": dur(p.deadline),
        "lifespan": dur(p.lifespan),
        "liveliness": p.liveliness,
        "liveliness_lease_duration": dur(p.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": p.avoid_ros_namespace_conventions,
    }


def _policy(value: Any, names: dict[int, str], what: str) -> str:
    if isinstance(value, bool):
        raise BagError(f"bad QoS {what} {value!r} in offered_qos_profiles")
    if isinstance(value, int):
        if value not in names:
            raise BagError(f"unknown QoS {what} enum value {value} in offered_qos_profiles")
        return names[value]
    if isinstance(value, str) and value in names.values():
        return value
    raise BagError(f"unknown QoS {what} {value!r} in offered_qos_profiles")


def _duration(value: Any) -> tuple[int, int]:
    if isinstance(value, dict) and "sec" in value and "nsec" in value:
        return int(value["sec"]), int(value["nsec"])
    raise BagError(f"bad QoS duration {value!r} in offered_qos_profiles (need sec and nsec)")


def parse_qos_profiles(text: str) -> list[QosProfile]:
    """Parse an ``offered_qos_profiles`` string (Jazzy string form or Humble integer form).

    Raises:
        BagError: if the text is not a YAML sequence of QoS mappings.
    """
    if not text.strip():
        return []
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise BagError(f"offered_qos_profiles is not valid YAML: {err}") from err
    if data is None:
        return []
    if not isinstance(data, list):
        raise BagError("offered_qos_profiles must be a YAML sequence of QoS mappings")
    out = []
    for item in data:
        if not isinstance(item, dict):
            raise BagError(f"offered_qos_profiles entry {item!r} is not a mapping")
        out.append(
            QosProfile(
                history=_policy(item.get("history", 1), _HISTORY, "history"),
                depth=int(item.get("depth", 0)),
                reliability=_policy(item.get("reliability", 1), _RELIABILITY, "reliability"),
                durability=_policy(item.get("durability", 2), _DURABILITY, "durability"),
                deadline=_duration(item.get("deadline", {"sec": 0, "nsec": 0})),
                lifespan=_duration(item.get("lifespan", {"sec": 0, "nsec": 0})),
                liveliness=_policy(item.get("liveliness", 1), _LIVELINESS, "liveliness"),
                liveliness_lease_duration=_duration(
                    item.get("liveliness_lease_duration", {"sec": 0, "nsec": 0})
                ),
                avoid_ros_namespace_conventions=bool(
                    item.get("avoid_ros_namespace_conventions", False)
                ),
            )
        )
    return out
