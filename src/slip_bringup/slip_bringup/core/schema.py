r"""ROS 2 message definition text in the ``ros2msg`` schema encoding, built as rosbag2 does.

rosbag2 (``rosbag2_cpp`` LocalMessageDefinitionSource, used by the MCAP storage plugin) stores
for every topic type the *full* message definition: the raw text of the root ``.msg`` file
followed by every type it depends on, recursively, each dependency appearing once, preceded by
a newline and the two-line delimiter::

    ================================================================================
    MSG: pkg/Type

The algorithm reproduced here (so that our files are byte-identical to what ``ros2 bag
record`` writes on a full ROS install):

* the text of each ``.msg`` file is kept verbatim (comments, constants, default values and
  blank lines included, no stripping);
* a file's dependencies are the field types found by the regular expression
  ``(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+`` that are not primitive types; a
  bare ``Type`` resolves to the file's own package (``pkg/Type``); bounded strings
  (``string<=10``) never match and are primitive anyway;
* dependencies of one file are visited in lexicographic order (rosbag2 keeps them in a
  ``std::set``), depth first, and a type already emitted anywhere is not repeated;
* the delimiter names a dependency as written after resolution (``std_msgs/Header``, no
  ``/msg/``), the root type carries no delimiter.

This module has no ROS imports: the caller supplies the function that loads a ``.msg`` file.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from slip_bringup.core.bag_errors import SchemaError, SchemaNotFoundError

MSG_DELIMITER_LINE = "=" * 80 + "\n"
"""First line of the delimiter between definitions (exactly 80 ``=``)."""

PRIMITIVE_TYPES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string",
    }
)
"""The names rosbag2 treats as primitive (``wstring`` is not in its list, as upstream)."""

MAX_RECURSION_DEPTH = 50
"""rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH."""

_FIELD_TYPE_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_ROS_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_NO_NS_RE = re.compile(rf"^({_ROS_NAME})/({_ROS_NAME})$")
_WITH_NS_RE = re.compile(rf"^({_ROS_NAME})/({_ROS_NAME})/({_ROS_NAME})$")

MsgLoader = Callable[[str, str, str], str]
"""``load(package, namespace, type_name) -> .msg text``; raises FileNotFoundError if absent."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/Type`` or ``pkg/msg/Type`` into ``(pkg, namespace, Type)``.

    Raises:
        SchemaError: if the name is not a ROS interface name.
    """
    match = _NO_NS_RE.match(type_name)
    if match:
        return match.group(1), "msg", match.group(2)
    match = _WITH_NS_RE.match(type_name)
    if match:
        return match.group(1), match.group(2), match.group(3)
    raise SchemaError(
        f"invalid message type name {type_name!r}: expected 'pkg/msg/Type' or 'pkg/Type'"
    )


def normalize_type_name(type_name: str) -> str:
    """Return the canonical ``pkg/msg/Type`` form of a type name (as stored in bags)."""
    pkg, ns, name = split_type_name(type_name)
    return f"{pkg}/{ns}/{name}"


def parse_msg_dependencies(text: str, package: str) -> list[str]:
    """Return the non-primitive field types of one ``.msg`` text, sorted, without duplicates.

    Args:
        text: the raw ``.msg`` file contents.
        package: the package the file belongs to (context for bare type names).
    """
    deps: set[str] = set()
    for match in _FIELD_TYPE_RE.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


def delimiter(type_name: str) -> str:
    """The two-line delimiter that precedes a dependent definition."""
    return f"{MSG_DELIMITER_LINE}MSG: {type_name}\n"


def build_message_definition(
    root_type: str, load: MsgLoader, max_depth: int = MAX_RECURSION_DEPTH
) -> str:
    """Build the full ``ros2msg`` definition of ``root_type`` exactly as rosbag2 does.

    Args:
        root_type: ``pkg/msg/Type`` (or ``pkg/Type``).
        load: loads one ``.msg`` file, see :data:`MsgLoader`.
        max_depth: nesting limit (a cycle of types would otherwise recurse forever).

    Raises:
        SchemaNotFoundError: a ``.msg`` file of the root type or a dependency is missing.
        SchemaError: bad type name or nesting deeper than ``max_depth``.
    """
    cache: dict[str, tuple[str, list[str]]] = {}
    seen: set[str] = set()

    def spec(type_name: str) -> tuple[str, list[str]]:
        if type_name not in cache:
            pkg, ns, name = split_type_name(type_name)
            try:
                text = load(pkg, ns, name)
            except (FileNotFoundError, LookupError) as err:
                raise SchemaNotFoundError(
                    f"no definition for {type_name!r} (needed by {root_type!r}): looked for "
                    f"share/{pkg}/{ns}/{name}.msg in the ament index; is package {pkg!r} "
                    "built and sourced?"
                ) from err
            cache[type_name] = (text, parse_msg_dependencies(text, pkg))
        return cache[type_name]

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise SchemaError(f"reached max recursion depth resolving definition of {root_type}")
        text, deps = spec(type_name)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts.append("\n")
                parts.append(delimiter(dep))
                parts.append(append(dep, depth - 1))
        return "".join(parts)

    return append(root_type, max_depth)


def split_message_definition(full_text: str) -> list[tuple[str, str]]:
    """Split a full ``ros2msg`` definition into ``[(type_name, text), ...]``.

    The root definition comes first with an empty type name. Used by ``slip_bag info`` to
    list dependencies and by tests; decoding itself is done by ``mcap_ros2``.
    """
    out: list[tuple[str, str]] = []
    name = ""
    current: list[str] = []
    lines = full_text.split("\n")
    i = 0
    while i < len(lines):
        line = lines[i]
        if line == MSG_DELIMITER_LINE.rstrip("\n") and i + 1 < len(lines) and (
            lines[i + 1].startswith("MSG: ")
        ):
            out.append((name, "\n".join(current)))
            name = lines[i + 1][len("MSG: "):].strip()
            current = []
            i += 2
            continue
        current.append(line)
        i += 1
    out.append((name, "\n".join(current)))
    return out
