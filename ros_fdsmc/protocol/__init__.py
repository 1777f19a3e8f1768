"""The graph protocol, without rclpy: what the nodes, the launcher, the bench and the command
line agree on.

Modules: :mod:`~ros_fdsmc.protocol.topology` (node specs, topic names, types and QoS kinds,
``PROTOCOL_VERSION``), :mod:`~ros_fdsmc.protocol.lockstep` (the lockstep rules: next index,
advance gate, clock merger, acknowledgements), :mod:`~ros_fdsmc.protocol.rowlog` (the nodes'
record rows), :mod:`~ros_fdsmc.protocol.assemble` (records -> ``SimResult``),
:mod:`~ros_fdsmc.protocol.status` (the status files), :mod:`~ros_fdsmc.protocol.dds_profile`
(the Fast DDS profile's environment), :mod:`~ros_fdsmc.protocol.recorder_params` (the
recorder's validated parameters), :mod:`~ros_fdsmc.protocol.rejections` (the rejection
counter) and :mod:`~ros_fdsmc.protocol.parts` (the part watch's rule of a split run). The rclpy
side of each is in :mod:`ros_fdsmc.nodes`.
"""

__all__ = [
    "assemble",
    "dds_profile",
    "lockstep",
    "parts",
    "recorder_params",
    "rejections",
    "rowlog",
    "status",
    "topology",
]
