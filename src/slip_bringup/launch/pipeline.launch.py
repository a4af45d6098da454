"""Launch a SlipGuard graph on a full ROS 2 install (launch_ros), from the same graph YAML.

    ros2 launch slip_bringup pipeline.launch.py graph:=ingest config_dir:=$PWD/config

Reads ``<config_dir>/pipeline_<graph>.yaml`` (the file ``slip_pipeline launch <graph>`` uses)
and starts every node with the same params files, inline parameters, namespace, name and
remappings, so both tools bring up the same graph, each node in a process of its own; a
node's ``rt_priority`` reaches it as the environment slip_pipeline sets (the nodes spun by
slip_bringup.node_utils make their threads SCHED_FIFO before they spin; rokad_driver's and
rokad_sim's own main() do not: use ``chrt`` for them). Not used here (no ``launch`` on PyPI).
"""

import os
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from slip_bringup.core.graph import load_graph, resolve_graph_path
from slip_bringup.core.realtime import realtime_env


def _nodes(context, *args, **kwargs):
    config_dir = Path(LaunchConfiguration("config_dir").perform(context))
    graph = load_graph(resolve_graph_path(LaunchConfiguration("graph").perform(context),
                                          config_dir))
    actions = []
    for spec in graph.nodes:
        parameters = [str(p) for p in spec.params]
        if spec.parameters:
            parameters.append(dict(spec.parameters))
        actions.append(Node(
            package=spec.package, executable=spec.executable, name=spec.name or None,
            namespace=spec.namespace or None, parameters=parameters,
            remappings=list(spec.remappings), arguments=list(spec.args), output="screen",
            respawn=False, on_exit=None,
            additional_env=realtime_env(spec.rt_priority) or None,
        ))
    return actions


def generate_launch_description():  # noqa: D103 (launch entry point)
    default_config = os.path.join(os.environ.get("SLIPGUARD_ROOT", os.getcwd()), "config")
    return LaunchDescription([
        DeclareLaunchArgument("graph", default_value="ingest",
                              description="graph name: config/pipeline_<graph>.yaml"),
        DeclareLaunchArgument("config_dir", default_value=default_config,
                              description="folder with the graph and params files"),
        OpaqueFunction(function=_nodes),
    ])
