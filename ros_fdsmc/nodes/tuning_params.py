"""Live tuning of the controller node through the standard ROS 2 parameter services.

``ros2 param set /controller lam 0.3`` (or any ``SetParameters`` /
``SetParametersAtomically`` client) changes a gain while the graph runs:

* **validated** in the node's ``on_set_parameters`` callback
  (:func:`ros_fdsmc.control.tuning.checked_config` over the changes already accepted): a bad
  value, a parameter that cannot change while running (every other parameter of the node is
  read-only now), or a change after the last sample is refused with the reason in
  ``SetParametersResult.reason``; nothing else changes then;
* **applied at the next sample boundary**: from the first sample ``k`` the controller steps
  after accepting it (all changes accepted before that step apply together);
* **logged** (``param lam = 0.3 from sample k = 1234``) and **published** on
  ``/controller/param_changes`` (``std_msgs/Float64MultiArray``, one message per parameter,
  ``data = [k, param_id, value]``, label ``k,param_id,value``, ids
  :data:`~ros_fdsmc.control.tuning.PARAMETER_IDS`; RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1000).
  The recorder records it (stamp ``k h``), outside the lockstep streams: it is not counted in
  the node's ``n_published`` but in its record's ``param_changes``.

``ros-fdsmc bag schedule BAG --out FILE`` turns the recorded changes into the schedule that
``ros-fdsmc simulate --schedule FILE`` replays at the same samples (bit for bit).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from std_msgs.msg import Float64MultiArray

from ros_fdsmc.control.tuning import Tuner, parameter_id, tunable
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.nodes.messages import RawArrayWriter
from ros_fdsmc.nodes.topic_qos import stream_qos

#: Columns of one change message.
CHANGE_COLUMNS = ("k", "param_id", "value")
#: History depth of the change topic (a late subscriber gets up to this many changes).
CHANGE_DEPTH = 1000


class LiveTuning:
    """The tunable gains of ``node``'s controller ``ctrl`` as ROS parameters.

    Call :meth:`before_step` just before every controller step. Create it at the end of the
    node's ``__init__`` (after every other parameter is declared).
    """

    def __init__(self, node: Any, ctrl: Any) -> None:
        self.node = node
        self.tuner = Tuner(ctrl)
        self.names = tunable(ctrl)
        #: Applied changes ``(k, name, value)``.
        self.rows: list[tuple[int, str, float]] = []
        for name, value in self.names.items():
            if not node.has_parameter(name):
                node.declare_parameter(name, value, ParameterDescriptor(
                    description="controller gain; tunable while running (applies from the "
                                "next sample)"))
        self.pub = (node.publisher(Float64MultiArray, "~/param_changes",
                                   stream_qos(CHANGE_DEPTH)) if self.names else None)
        self._writer = RawArrayWriter(CHANGE_COLUMNS)
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params: list) -> SetParametersResult:
        changes: dict[str, Any] = {}
        for p in params:
            if p.name not in self.names:
                return SetParametersResult(successful=False, reason=(
                    f"`{p.name}` is read-only while the graph runs; tunable: "
                    f"{', '.join(self.names) or 'none'}"))
            changes[p.name] = p.value
        if self.node.done:
            return SetParametersResult(successful=False, reason=(
                "the run is over (its last sample was stepped); nothing changed"))
        try:
            self.tuner.accept(changes)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def before_step(self, k: int) -> None:
        """Apply what was accepted since the last step, from sample ``k`` on; log, publish."""
        if not self.tuner.pending:
            return
        for row in self.tuner.apply(k):
            self.rows.append(row)
            _, name, value = row
            self.node.get_logger().info(f"param {name} = {value!r} from sample k = {k}")
            self.pub.publish(self._writer.fill(k, (float(parameter_id(name)), value)))

    def record(self) -> np.ndarray:
        """The applied changes as rows ``[k, param_id, value]``, shape (m, 3)."""
        return np.asarray([(k, parameter_id(n), v) for k, n, v in self.rows],
                          dtype=float).reshape(-1, 3)
