"""The rclpy code of the graph, and the only package that imports rclpy.

Graph nodes (``robot_sim``, ``relay``, ``master_pd``, ``controller``, ``clock`` on
``graph_node``, ``messages``, ``topic_qos``, ``tuning_params``, ``wall_ticker`` with
``wall_scheduler``, ``time_guard``); recording and playback (``recorder``,
``discovery_recorder``, ``player``, ``stream_clients``); runtime (``container``, ``spin``,
``in_process``, ``param_client``); multi-host watch (``part_watch``, ``probe``, ``peer_params``).
The rclpy-free protocol they speak is :mod:`ros_fdsmc.protocol`.

The package imports nothing on its own (importing it starts no rclpy): ``__all__`` lists
its modules.
"""

__all__ = [
    "clock",
    "container",
    "controller",
    "discovery_recorder",
    "graph_node",
    "in_process",
    "master_pd",
    "messages",
    "param_client",
    "part_watch",
    "peer_params",
    "player",
    "probe",
    "recorder",
    "relay",
    "robot_sim",
    "spin",
    "stream_clients",
    "time_guard",
    "topic_qos",
    "tuning_params",
    "wall_scheduler",
    "wall_ticker",
]
