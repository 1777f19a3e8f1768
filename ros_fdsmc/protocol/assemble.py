"""How the nodes' records become a :class:`SimResult` (no rclpy).

Each node writes its part of the run when it is done (``record_path``): the simulators their
states and applied torques, ``master_pd`` and ``controller`` their commands (and diagnostics).
:func:`assemble` puts them together in the reference simulation's format, so a graph run is
saved with :meth:`SimResult.save` exactly like ``ros-fdsmc simulate --out``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from ros_fdsmc.errors import GraphError
from ros_fdsmc.sim.result import RobotTrace, SimResult
from ros_fdsmc.sim.scenario import Scenario


def assemble(scenario: Scenario, records: Mapping[str, Mapping[str, Any]]) -> SimResult:
    """Build the :class:`SimResult` of a graph run from the nodes' records.

    Raises
    ------
    GraphError
        A record is missing or does not cover samples ``0 .. n``.
    """
    n1 = scenario.n_steps + 1

    def get(node: str, key: str, per_sample: bool = True) -> np.ndarray:
        try:
            a = np.asarray(records[node][key])
        except KeyError:
            raise GraphError(f"node {node!r} left no record {key!r}") from None
        if per_sample and a.shape[0] != n1:
            raise GraphError(f"node {node!r} recorded {a.shape[0]} samples of {key!r}, "
                             f"expected {n1}")
        return a

    def trace(robot: str, cmd_node: str) -> RobotTrace:
        rows = get(robot, "rows")
        return RobotTrace(theta=rows[:, 0:2], dtheta=rows[:, 2:4],
                          tau_cmd=get(cmd_node, "tau_cmd"), tau_app=rows[:, 4:6])

    master = trace("master", "master_pd")
    if scenario.slave is not None:
        slave = trace("slave", "controller")
        labels = tuple(str(s) for s in get("controller", "diagnostic_labels", False))
        diag = get("controller", "diagnostics").reshape(n1, len(labels))
        events = json.loads(str(records["controller"].get("events", "{}")))
    else:
        slave, labels, diag, events = None, (), np.zeros((n1, 0)), {}
    return SimResult(t=np.arange(n1) * scenario.control_period, master=master, slave=slave,
                     diagnostics=diag, diagnostic_labels=labels,
                     scenario=scenario.to_dict(), events=events)
