"""The recorder's ROS parameters as one validated, frozen dataclass (no rclpy at import).

:meth:`RecorderParams.declare` declares every parameter on a node (so ``ros2 param`` lists them)
and builds the dataclass; :meth:`RecorderParams.__post_init__` refuses a malformed value with a
one-line :class:`~ros_fdsmc.errors.ParameterError` naming it and the allowed range.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from typing import Any

from ros_fdsmc.errors import ParameterError

#: Topic of the recorder's progress messages.
PROGRESS_TOPIC = "/recorder/progress"
#: Topics never recorded when discovering the graph.
DEFAULT_EXCLUDE = ("/rosout", "/parameter_events", PROGRESS_TOPIC)


def _strings(values: Any) -> tuple[str, ...]:
    return tuple(v for v in (values or ()) if v)


@dataclass(frozen=True)
class RecorderParams:
    """Parameters of :class:`ros_fdsmc.nodes.recorder.Recorder` (see its docstring).

    The field's ``metadata["doc"]`` is the parameter's ROS description; list parameters are
    declared with ``[""]`` (a typed empty list) and stored without empty entries.
    """

    bag: str = field(default="", metadata={"doc": "bag directory to create"})
    topics: tuple[str, ...] = field(default=(), metadata={
        "doc": "'/name:pkg/msg/Type' entries; [] = discover"})
    optional_topics: tuple[str, ...] = field(default=(), metadata={
        "doc": "topics the start-up handshake does not wait on (may have no publisher)"})
    exclude: tuple[str, ...] = field(default=DEFAULT_EXCLUDE,
                                     metadata={"doc": "topics not discovered"})
    compression: str = field(default="", metadata={"doc": "'' or 'zstd'"})
    force: bool = field(default=False, metadata={"doc": "overwrite an existing bag"})
    run_config: str = field(default="", metadata={"doc": "the run's parameters, JSON"})
    stamp_policy: tuple[str, ...] = field(default=(), metadata={
        "doc": "'/topic=header|data0|receive|auto|index:H_NS'"})
    strict_stamps: tuple[str, ...] = field(default=(), metadata={
        "doc": "'/topic=STEP_NS': write only the next stamp (0, STEP, 2 STEP, ...); "
               "'/topic=max:STEP_NS': 0 first, then newer by at most STEP; "
               "'/topic=acked': 0 first, then newer but not beyond the recorder's own last "
               "acknowledgement (a topic like /clock that follows it); drop and count the "
               "rest"})
    validate: tuple[str, ...] = field(default=(), metadata={
        "doc": "'/topic=joint_state:H_NS' or '/topic=array:COL,COL,...:H_NS': write only "
               "messages the graph's consumers accept (two joints, finite, on the H_NS grid; "
               "the columns, finite, a whole index k), stamped k H_NS; drop and count the "
               "rest (combine with strict_stamps)"})
    queue_depth: int = field(default=0, metadata={"doc": "0 = KEEP_ALL, else KEEP_LAST depth"})
    reliability: str = field(default="reliable", metadata={"doc": "reliable | best_effort"})
    progress_every: int = field(default=64, metadata={"doc": "messages per progress"})
    progress_period: float = field(default=0.02, metadata={
        "doc": "wall s between progress/ack checks when messages were written"})
    durability: str = field(default="volatile", metadata={"doc": "volatile | transient_local"})
    status_path: str = field(default="", metadata={
        "doc": "JSON file with counts and newest stamps, rewritten with each progress"})
    ack_topic: str = field(default="/recorder/ack", metadata={
        "doc": "Clock ack topic, '' = none"})
    ack_topics: tuple[str, ...] = field(default=(), metadata={
        "doc": "topics the ack covers; [] = all"})
    flush_period: float = field(default=1.0, metadata={"doc": "flush period, wall s"})
    discovery_period: float = field(default=0.5, metadata={"doc": "scan period, wall s"})
    realtime_priority: int = field(default=0, metadata={
        "doc": "SCHED_FIFO priority of the recorder's threads, 0 = normal (a wall-clock run "
               "sets 10: below its graph's 20, so the graph's ticks come first, above every "
               "normal task, so the recorder keeps up on a busy machine)"})

    def __post_init__(self) -> None:
        if not self.bag:
            raise ParameterError("`bag` = ''; allowed: a directory path to create")
        if self.compression not in ("", "zstd"):
            raise ParameterError(f"`compression` = {self.compression!r}; allowed: '' or 'zstd'")
        if self.queue_depth < 0:
            raise ParameterError(f"`queue_depth` = {self.queue_depth}; allowed: integer >= 0")
        if self.reliability not in ("reliable", "best_effort"):
            raise ParameterError(f"`reliability` = {self.reliability!r}; allowed: 'reliable' "
                                 "or 'best_effort'")
        if self.durability not in ("volatile", "transient_local"):
            raise ParameterError(f"`durability` = {self.durability!r}; allowed: 'volatile' or "
                                 "'transient_local'")
        if not self.progress_period > 0:
            raise ParameterError(f"`progress_period` = {self.progress_period} s; allowed: > 0")
        if self.progress_every < 0:
            raise ParameterError(f"`progress_every` = {self.progress_every}; allowed: >= 0")
        if not self.flush_period > 0 or not self.discovery_period > 0:
            raise ParameterError(f"`flush_period` = {self.flush_period}, `discovery_period` = "
                                 f"{self.discovery_period} s; allowed: > 0")
        self.config()  # validate the JSON now
        self.strict()
        self.validators()

    def validators(self) -> dict[str, tuple[str, tuple[str, ...], int]]:
        """``validate`` as ``{topic: (kind, columns, h_ns)}``, kind ``joint_state`` or
        ``array`` (columns empty for ``joint_state``)."""
        out = {}
        for entry in self.validate:
            topic, _, spec = entry.partition("=")
            kind, _, rest = spec.partition(":")
            cols, _, h_ns = rest.rpartition(":")
            columns = tuple(c for c in cols.split(",") if c)
            ok = (topic.startswith("/") and h_ns.isdigit() and int(h_ns) >= 1 and
                  (kind == "joint_state" and not cols or kind == "array" and len(columns) > 1))
            if not ok:
                raise ParameterError(f"`validate` entry {entry!r}; allowed: "
                                     "'/topic=joint_state:H_NS' or "
                                     "'/topic=array:COL,COL,...:H_NS' (H_NS >= 1)")
            out[topic] = (kind, columns, int(h_ns))
        return out

    def strict(self) -> dict[str, tuple[int, str]]:
        """``strict_stamps`` as ``{topic: (step_ns, mode)}``.

        ``'/topic=STEP_NS'``: stamps 0, STEP, 2 STEP, ... exactly (mode ``'exact'``);
        ``'/topic=max:STEP_NS'``: 0 first, then each newer than the last by at most STEP
        (``'max'``); ``'/topic=acked'``: 0 first, then each newer than the last and not beyond
        the recorder's last acknowledgement (``'acked'``, step 0): for ``/clock``, which never
        passes the acknowledgement and, kept as the latest sample only, may skip some.
        """
        out = {}
        for entry in self.strict_stamps:
            topic, _, step = entry.partition("=")
            if topic.startswith("/") and step == "acked":
                out[topic] = (0, "acked")
                continue
            mode = "max" if step.startswith("max:") else "exact"
            step = step.removeprefix("max:")
            if not topic.startswith("/") or not step.isdigit() or int(step) < 1:
                raise ParameterError(f"`strict_stamps` entry {entry!r}; allowed: "
                                     "'/topic=STEP_NS', '/topic=max:STEP_NS' with STEP_NS a "
                                     "whole number >= 1, or '/topic=acked'")
            out[topic] = (int(step), mode)
        return out

    def config(self) -> dict | None:
        """``run_config`` parsed (None if empty).

        Raises
        ------
        ParameterError
            Not valid JSON, or not a JSON object.
        """
        if not self.run_config:
            return None
        try:
            config = json.loads(self.run_config)
        except ValueError as exc:
            raise ParameterError(f"`run_config` is not valid JSON: {exc}") from None
        if not isinstance(config, dict):
            raise ParameterError("`run_config` must be a JSON object")
        return config

    @classmethod
    def ros_defaults(cls) -> list[tuple[str, Any, str]]:
        """``(name, default, description)`` of every field as a ROS parameter, in field order
        (a tuple's default as a string array, ``[""]`` when empty: ROS has no empty-array
        type to infer)."""
        return [(f.name, (list(f.default) or [""]) if isinstance(f.default, tuple) else f.default,
                 f.metadata["doc"]) for f in fields(cls)]

    @classmethod
    def from_ros(cls, values: dict[str, Any]) -> RecorderParams:
        """The validated parameters from the declared ROS values (name -> value)."""
        out: dict[str, Any] = {}
        for f in fields(cls):
            default, value = f.default, values[f.name]
            if isinstance(default, tuple):
                value = _strings(value)
            elif isinstance(default, float):
                value = float(value)
            elif isinstance(default, int) and not isinstance(default, bool):
                value = int(value)
            out[f.name] = value
        return cls(**out)
