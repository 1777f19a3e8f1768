#!/usr/bin/env python3
"""The master-slave node graph, written out as a launch description: copy it and edit it.

It is what ``ros-fdsmc run --scenario sync-nominal --controller fdsmc --duration 20 --bag
bags/master-slave`` starts (``tests/nodes/test_description.py`` checks that the command lines
are the same). Every node is a process; they find each other by name and topic on the run's
own ROS domain (docs/protocol.md is the contract of the topics). To try your own controller,
replace the ``controller`` node by your executable, e.g.::

    Node(name="controller", executable=["python3", "launch_scripts/external_pd_controller.py"],
         parameters={"duration": RUN.duration}),

Run: ``python launch_scripts/master_slave.py`` (the launcher picks a free ROS domain, waits
until every node finished, stops all on failure, and checks that the bag holds every message;
it refuses to overwrite the bag: change ``RUN.bag`` or pass ``force=True`` to run again).
"""

import sys

from ros_fdsmc.launch import GraphOptions
from ros_fdsmc.launch.description import (
    LaunchDescription,
    Node,
    Recorder,
    default_param_files,
)
from ros_fdsmc.launch.launcher import run_description

#: The run as the launcher sees it: scenario, duration, back-pressure, timeouts, bag.
RUN = GraphOptions(scenario="sync-nominal", controller="fdsmc", duration=20.0,
                   bag="bags/master-slave")

#: Parameters every node gets: they all build the same scenario from them.
COMMON = {
    "scenario": RUN.scenario,                # chaos | sync-nominal | sync-uncertain
    "controller": RUN.controller,            # the slave controller (controller node)
    "delay_placement": RUN.delay_placement,  # through-relay | at-actuator
    "duration": RUN.duration,                # simulated seconds
    "L": -1.0,                               # master dead time (s); < 0: from the files
    "window": RUN.window,                    # samples a simulator may run ahead of /clock
    "executor": RUN.executor,                # events | single
    "use_sim_time": "false",                 # no node reads its clock: every stamp is k h
    "clock_mode": RUN.clock,                 # lockstep | wall (docs/wallclock.md)
    "wall_inputs": RUN.wall_inputs,          # wall clock: reliable | best-effort inputs
}
#: msgs_config/params/default.yaml (robots, gains, delays), then your own files.
FILES = default_param_files(RUN.scenario)


def nodes(module: str, name: str, **extra) -> Node:
    """A node of this package (``ros_fdsmc.nodes.<module>``) with the common parameters."""
    return Node(name=name, module=f"ros_fdsmc.nodes.{module}",
                parameters={**COMMON, **extra}, param_files=FILES)


def generate_launch_description() -> LaunchDescription:
    """The graph: sim clock, master (robot, delay relay, PD), slave (robot, relay, controller)."""
    return LaunchDescription([
        # /clock in lockstep: waits for every consumer's acknowledgement (the recorder's too)
        nodes("clock", "clock", stride=RUN.clock_stride, ack_topics=["/recorder/ack"]),
        nodes("robot_sim", "master"),                  # /master/joint_states
        nodes("relay", "relay_master",                 # /master/tau_cmd -> tau_applied, L
              **{"relay_master:dead_time": 0.005}),
        nodes("master_pd", "master_pd"),               # PD on the reference
        nodes("robot_sim", "slave"),                   # the chaotic slave robot
        nodes("relay", "relay_slave"),                 # the slave's 15 ms dead time
        nodes("controller", "controller"),             # /slave/tau_cmd: swap for your own
        Recorder(bag=RUN.bag),                         # every data topic into an MCAP bag
    ])


def main() -> int:
    """Run the description; print what ``ros-fdsmc run`` prints."""
    run = run_description(generate_launch_description(), RUN)
    print(f"{RUN.duration:g} s simulated, {run.messages} messages, "
          f"{sum(run.rejected.values())} rejected; recorded "
          f"{sum(run.bag_counts.values())} messages into {run.bag}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
