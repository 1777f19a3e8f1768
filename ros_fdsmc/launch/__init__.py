"""Launching the node graph as OS processes, without rclpy (``docs/graph.md``, *Launcher*).

=================  ===========================================================================
``options``        :class:`GraphOptions`, :class:`Part`, :func:`plan_part` (split runs)
``commands``       command lines and environment of every process, the recorder's parameters
``domain``         the ROS domain allocator and its lock files
``supervise``      starting, polling and stopping the processes
``completeness``   the recording-completion check at the end of a recorded run
``outcome``        the nodes' records and :class:`GraphRun`
``launcher``       :func:`run_graph`, :func:`run_description`
``description``    the launch-description API (``Node``, ``Recorder``, ``LaunchDescription``)
``external``       ``--external`` nodes: waiting for them, labelling the run
``liveliness``     the launcher's side of the part watch: fingerprint, command line, errors
=================  ===========================================================================

The status files the processes share are read and written by :mod:`ros_fdsmc.protocol.status`,
the graph's shape is :mod:`ros_fdsmc.protocol.topology`, the peer probe is the node
:mod:`ros_fdsmc.nodes.probe`.
"""

from ros_fdsmc.launch.commands import dds_env, recorder_parameters, run_config
from ros_fdsmc.launch.domain import DomainLock, allocate_domain
from ros_fdsmc.launch.launcher import run_graph
from ros_fdsmc.launch.options import MAX_DOMAIN_ID, GraphOptions, Part, plan_part
from ros_fdsmc.launch.outcome import GraphRun, read_records

__all__ = ["MAX_DOMAIN_ID", "DomainLock", "GraphOptions", "GraphRun", "Part", "allocate_domain",
           "dds_env", "plan_part", "read_records", "recorder_parameters", "run_config",
           "run_graph"]
