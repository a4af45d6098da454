"""Graph descriptions for ``slip_pipeline``: parse, validate and turn into ROS arguments.

A graph file (``config/pipeline_<name>.yaml``) lists the nodes to start::

    graph: ingest
    description: both legs' IMU ingest and both shoes' ingest
    nodes:
      - label: left_imu_ingest          # unique, used in logs and errors
        package: slip_detection
        executable: imu_ingest
        namespace: /left                # optional
        name: imu_ingest                # optional node-name remap
        params: [subject.yaml, imu_ingest.yaml]   # params files, relative to the graph file
        parameters: {input_reliability: reliable}  # optional inline overrides (-p)
        remappings: {imu/leg: imu/leg_aligned}     # optional
        args: []                        # optional extra executable arguments
        required: true                  # a required node that dies stops the graph
        process: rokad                  # optional: nodes naming the same process share one
                                        # (e.g. rokad_driver + rokad_sim on python-can's
                                        # in-process virtual bus); default: a process each
        rt_priority: 40                 # optional: SCHED_FIFO priority 1..99 of the node's
                                        # process (a group takes its nodes' highest), applied
                                        # before it spins (slip_bringup.core.realtime);
                                        # default 0: normal scheduling

Every node gets the same ``--ros-args`` in the multi-process and the single-process mode.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from slip_bringup.core.realtime import RealtimeError, check_priority

_NODE_KEYS = {"label", "package", "executable", "namespace", "name", "params", "parameters",
              "remappings", "args", "required", "process", "rt_priority"}


class GraphError(ValueError):
    """The graph file is invalid; the message names the file, the node and the fix."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of a graph."""

    label: str
    package: str
    executable: str
    namespace: str = ""
    name: str = ""
    params: tuple[Path, ...] = ()
    parameters: tuple[tuple[str, Any], ...] = ()
    remappings: tuple[tuple[str, str], ...] = ()
    args: tuple[str, ...] = ()
    required: bool = True
    process: str = ""  # nodes with the same non-empty process name share one process
    rt_priority: int = 0  # SCHED_FIFO priority of the node's process (0: normal scheduling)

    def overrides_yaml(self) -> str:
        """The inline ``parameters`` as a params file for this node alone, passed last.

        A ``-p name:=value`` lands in rcl's ``/**`` entry, which the first params file
        (``subject.yaml``) already opened, so a node section of a later file
        (``/left/imu_ingest:`` in ``imu_ingest.yaml``) overrides it. rcl applies the sections
        in the order their keys first appear: a ``/**/*`` section that only this last file
        opens is applied after all others, whatever the node's name (the file is given to
        this node only).
        """
        return yaml.safe_dump({"/**/*": {"ros__parameters": dict(self.parameters)}},
                              default_flow_style=False, sort_keys=False)

    def ros_args(self, overrides_file: Path | None = None) -> list[str]:
        """The ``--ros-args ...`` list this node is started with (both modes).

        Args:
            overrides_file: where :meth:`overrides_yaml` was written; passed as the last
                params file. Without it the inline parameters become ``-p`` arguments
                (only right when no params file sets them for this node).
        """
        out = ["--ros-args"]
        if self.namespace:
            out += ["-r", f"__ns:={self.namespace}"]
        if self.name:
            out += ["-r", f"__node:={self.name}"]
        for path in self.params:
            out += ["--params-file", str(path)]
        if overrides_file is not None and self.parameters:
            out += ["--params-file", str(overrides_file)]
        else:
            for key, value in self.parameters:
                out += ["-p", f"{key}:={format_parameter(value)}"]
        for src, dst in self.remappings:
            out += ["-r", f"{src}:={dst}"]
        return out


@dataclass(frozen=True)
class Graph:
    """A parsed graph file."""

    name: str
    path: Path
    description: str
    nodes: tuple[NodeSpec, ...] = field(default_factory=tuple)


def format_parameter(value: Any) -> str:
    """Render a parameter value for ``-p name:=value`` (YAML syntax, as ros2 run expects)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value
    if isinstance(value, Sequence):
        return json.dumps(list(value))
    raise GraphError(f"unsupported inline parameter value {value!r}")


def resolve_graph_path(name_or_path: str, config_dir: Path) -> Path:
    """Find a graph by path, by name in ``config_dir`` (pipeline_<name>.yaml or <name>.yaml)."""
    direct = Path(name_or_path)
    if direct.suffix in (".yaml", ".yml") and direct.is_file():
        return direct.resolve()
    for candidate in (config_dir / f"pipeline_{name_or_path}.yaml",
                      config_dir / f"{name_or_path}.yaml"):
        if candidate.is_file():
            return candidate.resolve()
    known = sorted(p.stem.removeprefix("pipeline_") for p in config_dir.glob("pipeline_*.yaml"))
    raise GraphError(
        f"no graph {name_or_path!r}: not a file and not in {config_dir} "
        f"(known graphs: {', '.join(known) or 'none'})"
    )


def load_graph(path: Path) -> Graph:
    """Parse and validate a graph file (params files must exist)."""
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise GraphError(f"{path}: cannot read the graph: {err}") from err
    if not isinstance(doc, Mapping) or not isinstance(doc.get("nodes"), list):
        raise GraphError(f"{path}: expected a mapping with a 'nodes' list")
    nodes: list[NodeSpec] = []
    labels: set[str] = set()
    for i, raw in enumerate(doc["nodes"]):
        nodes.append(_node(path, i, raw))
        if nodes[-1].label in labels:
            raise GraphError(f"{path}: node label {nodes[-1].label!r} appears twice")
        labels.add(nodes[-1].label)
    if not nodes:
        raise GraphError(f"{path}: the graph has no nodes")
    return Graph(name=str(doc.get("graph", path.stem)), path=path,
                 description=str(doc.get("description", "")), nodes=tuple(nodes))


def _node(path: Path, index: int, raw: Any) -> NodeSpec:
    where = f"{path}: node #{index + 1}"
    if not isinstance(raw, Mapping):
        raise GraphError(f"{where}: expected a mapping")
    unknown = set(raw) - _NODE_KEYS
    if unknown:
        raise GraphError(f"{where}: unknown keys {sorted(unknown)}; allowed: {sorted(_NODE_KEYS)}")
    for key in ("package", "executable"):
        if not isinstance(raw.get(key), str) or not raw[key]:
            raise GraphError(f"{where}: '{key}' is required")
    label = str(raw.get("label") or f"{raw.get('namespace', '').strip('/')}_{raw['executable']}"
                ).strip("_")
    where = f"{path}: node {label!r}"
    params = []
    for p in raw.get("params", []) or []:
        full = (path.parent / str(p)).resolve()
        if not full.is_file():
            raise GraphError(f"{where}: params file {p!r} not found (looked at {full})")
        params.append(full)
    parameters = raw.get("parameters", {}) or {}
    remappings = raw.get("remappings", {}) or {}
    if not isinstance(parameters, Mapping) or not isinstance(remappings, Mapping):
        raise GraphError(f"{where}: 'parameters' and 'remappings' must be mappings")
    try:
        rt_priority = check_priority(raw.get("rt_priority", 0))
    except RealtimeError as err:
        raise GraphError(f"{where}: {err}") from err
    ns = str(raw.get("namespace", "") or "")
    if ns and not ns.startswith("/"):
        raise GraphError(f"{where}: namespace {ns!r} must be absolute (start with '/')")
    return NodeSpec(
        label=label, package=raw["package"], executable=raw["executable"], namespace=ns,
        name=str(raw.get("name", "") or ""), params=tuple(params),
        parameters=tuple((str(k), v) for k, v in parameters.items()),
        remappings=tuple((str(k), str(v)) for k, v in remappings.items()),
        args=tuple(str(a) for a in raw.get("args", []) or []),
        required=bool(raw.get("required", True)), process=str(raw.get("process", "") or ""),
        rt_priority=rt_priority,
    )


def process_groups(graph: Graph) -> list[tuple[str, tuple[NodeSpec, ...]]]:
    """The processes of the multi-process mode: (process name, its nodes), in graph order.

    A node without ``process`` gets a process of its own, named after its label.
    """
    groups: dict[str, list[NodeSpec]] = {}
    for spec in graph.nodes:
        key = spec.process or f"node:{spec.label}"
        groups.setdefault(key, []).append(spec)
    return [(k.removeprefix("node:"), tuple(v)) for k, v in groups.items()]
