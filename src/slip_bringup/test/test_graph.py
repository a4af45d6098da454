from pathlib import Path

import pytest
import yaml
from slip_bringup.core.graph import GraphError, format_parameter, load_graph, resolve_graph_path

CONFIG = Path(__file__).resolve().parents[3] / "config"


def write(tmp_path: Path, text: str) -> Path:
    (tmp_path / "a.yaml").write_text("/**:\n  ros__parameters: {x: 1}\n")
    p = tmp_path / "pipeline_g.yaml"
    p.write_text(text)
    return p


def test_shipped_graphs_parse_and_name_existing_params_files():
    graphs = sorted(CONFIG.glob("pipeline_*.yaml"))
    assert graphs, "config/ must ship at least one graph"
    for g in graphs:
        graph = load_graph(g)
        assert graph.nodes
        for n in graph.nodes:
            assert all(p.is_file() for p in n.params)


def test_ros_args_are_the_same_list_a_user_would_type(tmp_path):
    g = load_graph(write(tmp_path, """
nodes:
  - {package: slip_detection, executable: imu_ingest, namespace: /left, params: [a.yaml],
     parameters: {input_reliability: reliable, input_depth: 1000, flag: true, v: [1.0, 2.0]},
     remappings: {imu/leg: imu/leg2}}
"""))
    (n,) = g.nodes
    assert n.label == "left_imu_ingest"
    assert n.ros_args(None) == [
        "--ros-args", "-r", "__ns:=/left", "--params-file", str((tmp_path / "a.yaml").resolve()),
        "-p", "input_reliability:=reliable", "-p", "input_depth:=1000", "-p", "flag:=true",
        "-p", "v:=[1.0, 2.0]", "-r", "imu/leg:=imu/leg2",
    ]


@pytest.mark.parametrize("text, fragment", [
    ("nodes: []", "no nodes"),
    ("nodes: [{package: p}]", "'executable' is required"),
    ("nodes: [{package: p, executable: e, params: [missing.yaml]}]", "not found"),
    ("nodes: [{package: p, executable: e, namespace: left}]", "must be absolute"),
    ("nodes: [{package: p, executable: e, colour: red}]", "unknown keys"),
    ("nodes: [{package: p, executable: e}, {package: p, executable: e}]", "appears twice"),
    ("graph: [", "cannot read"),
    ("nodes: [{package: p, executable: e, rt_priority: 100}]", "rt_priority must be"),
    ("nodes: [{package: p, executable: e, rt_priority: -1}]", "rt_priority must be"),
    ("nodes: [{package: p, executable: e, rt_priority: high}]", "rt_priority must be"),
    ("nodes: [{package: p, executable: e, rt_priority: true}]", "rt_priority must be"),
])
def test_bad_graphs_say_what_to_fix(tmp_path, text, fragment):
    with pytest.raises(GraphError, match=fragment):
        load_graph(write(tmp_path, text))


def test_resolve_by_name_or_path(tmp_path):
    p = write(tmp_path, "nodes: [{package: p, executable: e}]")
    assert resolve_graph_path("g", tmp_path) == p.resolve()
    assert resolve_graph_path(str(p), Path("/nonexistent")) == p.resolve()
    with pytest.raises(GraphError, match="known graphs: g"):
        resolve_graph_path("nope", tmp_path)


def test_format_parameter():
    assert format_parameter(False) == "false"
    assert format_parameter(0.5) == "0.5"
    assert format_parameter(["a", "b"]) == '["a", "b"]'


def test_overrides_file_is_passed_last(tmp_path):
    g = load_graph(write(tmp_path, """
nodes:
  - {package: slip_detection, executable: imu_ingest, namespace: /left, params: [a.yaml],
     parameters: {input_reliability: reliable}}
"""))
    (n,) = g.nodes
    assert yaml.safe_load(n.overrides_yaml()) == {
        "/**/*": {"ros__parameters": {"input_reliability": "reliable"}}}
    args = n.ros_args(tmp_path / "o.yaml")
    assert args[-2:] == ["--params-file", str(tmp_path / "o.yaml")]
    assert "-p" not in args


@pytest.mark.ros
def test_inline_parameters_win_over_node_sections_of_shared_files(tmp_path, ros_context):
    # the shipped ingest graph: subject.yaml (/** wildcard) + imu_ingest.yaml (/left/imu_ingest
    # section says best_effort) + the graph's inline reliable override
    from slip_detection.imu_ingest import ImuIngest

    (spec,) = [n for n in load_graph(CONFIG / "pipeline_ingest.yaml").nodes
               if n.label == "left_imu_ingest"]
    override = tmp_path / "o.yaml"
    override.write_text(spec.overrides_yaml())
    node = ImuIngest(cli_args=spec.ros_args(override), context=ros_context)
    try:
        assert node.get_parameter("input_reliability").value == "reliable"
        assert node.get_parameter("input_depth").value == 1000
        assert node.get_parameter("silence_timeout").value == 0.1  # from imu_ingest.yaml
    finally:
        node.destroy_node()
