"""The master-slave graph as a ROS 2 launch file: ``ros2 launch ros_fdsmc master_slave.launch.py``.

The graph is the one ``ros-fdsmc run --scenario sync-nominal --controller fdsmc --duration 20
--bag bags/master-slave`` starts (:func:`ros_fdsmc.launch.description.graph_description` builds
both). Where ROS 2's ``launch`` and ``launch_ros`` are installed (a Jazzy install, after
``colcon build`` of this package) :func:`generate_launch_description` returns a
``launch.LaunchDescription`` of ``launch_ros`` nodes: the executables ``lib/ros_fdsmc/<node>``
with the same names, parameter files and parameters, and the recorder with the parameters
``ros-fdsmc run`` gives it. Without them (the project's own venv) it returns the project's
:class:`~ros_fdsmc.launch.description.LaunchDescription`, which the project's launcher runs:
``python master_slave.launch.py`` (it picks a free ROS domain and checks the bag).

``ros2 launch`` uses the ROS domain of the shell (``ROS_DOMAIN_ID``) and waits for every
process; the lockstep graph ends by itself after ``duration`` simulated seconds.
"""

import sys

import yaml

from ros_fdsmc.launch import GraphOptions
from ros_fdsmc.launch.description import LaunchDescription, Node, Recorder, graph_description

#: The run: scenario, duration, back-pressure, timeouts, bag (the defaults of ``ros-fdsmc run``).
RUN = GraphOptions(scenario="sync-nominal", controller="fdsmc", duration=20.0,
                   bag="bags/master-slave")


def _ros_parameters(node: Node) -> dict:
    """``node``'s ``-p`` parameters as a ``launch_ros`` dict: typed as ``-p name:=VALUE`` types
    them (YAML), node-qualified names (``relay_master:dead_time``) for this node unqualified."""
    out = {}
    for key, value in node.parameters.items():
        owner, _, name = key.rpartition(":")
        if owner and owner != node.name:
            continue
        out[name] = yaml.safe_load(value) if isinstance(value, str) else value
    return out


def _ros_description(desc: LaunchDescription):
    """``desc`` as a ``launch.LaunchDescription`` of ``launch_ros`` nodes (package ros_fdsmc)."""
    from launch import LaunchDescription as RosLaunchDescription
    from launch_ros.actions import Node as RosNode

    from ros_fdsmc.launch.commands import recorder_parameters

    actions = []
    for node in desc.nodes:
        actions.append(RosNode(
            package="ros_fdsmc", executable=node.module.rsplit(".", 1)[-1], name=node.name,
            parameters=[*node.param_files, _ros_parameters(node)],
            remappings=list(node.remappings.items()), output="screen"))
    rec = desc.recorder
    if isinstance(rec, Recorder):
        params = recorder_parameters(RUN.build_scenario(), RUN, rec.bag)
        actions.append(RosNode(package="ros_fdsmc", executable="recorder", name="recorder",
                               parameters=[params], output="screen"))
    return RosLaunchDescription(actions)


def generate_launch_description():
    """The graph: ROS 2's launch description if ``launch_ros`` is importable, else the
    project's."""
    desc = graph_description(RUN)
    try:
        import launch_ros  # noqa: F401 - only whether ROS 2's launch is installed
    except ImportError:
        return desc
    return _ros_description(desc)


def main() -> int:
    """Run the project's description with the project's launcher; print what it recorded."""
    from ros_fdsmc.launch.launcher import run_description

    run = run_description(graph_description(RUN), RUN)
    print(f"{RUN.duration:g} s simulated, {run.messages} messages; recorded "
          f"{sum(run.bag_counts.values())} messages into {run.bag}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
