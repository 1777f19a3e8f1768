"""The run configuration stored in a bag: as JSON in ``custom_data`` and on ``/run_config``.

:func:`write_run_config` stores it (the ``/run_config`` message's chunk is flushed at once, so
it survives a SIGKILL of the recorder); :func:`parse_run_config` reads the text back.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ros_fdsmc.bag.typestore import jazzy_typestore
from ros_fdsmc.errors import ParameterError

#: Topic, type and ``custom_data`` key of the stored run configuration.
RUN_CONFIG_TOPIC = "/run_config"
RUN_CONFIG_TYPE = "std_msgs/msg/String"
RUN_CONFIG_KEY = "run_config"


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    if isinstance(obj, tuple | set | frozenset):
        return list(obj)
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


def run_config_json(config: Mapping[str, Any]) -> str:
    """Return the run configuration as the JSON text stored in bags (sorted keys)."""
    if not isinstance(config, Mapping):
        raise ParameterError(f"`config` must be a mapping, got {type(config).__name__}")
    try:
        return json.dumps(config, sort_keys=True, default=_jsonable, allow_nan=True)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`config` cannot be stored as JSON: {exc}") from None


def write_run_config(
    writer: Any,
    config: Mapping[str, Any],
    stamp_ns: int = 0,
    *,
    as_topic: bool = True,
) -> str:
    """Store the run configuration in the bag; returns the JSON text stored.

    The configuration goes into ``custom_data['run_config']`` (written at close) and, with
    ``as_topic``, as one ``std_msgs/msg/String`` message on ``/run_config`` (QoS
    transient_local, depth 1) whose chunk is flushed at once, so it survives a SIGKILL.

    Parameters
    ----------
    writer : ros_fdsmc.bag.writer.BagWriter
        An open writer (not imported here: the writer module imports this one).
    config : mapping
        JSON-serialisable configuration (dataclasses, tuples and numpy values are converted).
    stamp_ns : int
        Stamp of the ``/run_config`` message, nanoseconds.
    as_topic : bool
        Also write the ``/run_config`` message.
    """
    text = run_config_json(config)
    writer.set_custom_data(RUN_CONFIG_KEY, text)
    if as_topic:
        store = jazzy_typestore()
        handle = writer.topics.get(RUN_CONFIG_TOPIC) or writer.add_topic(
            RUN_CONFIG_TOPIC, RUN_CONFIG_TYPE, qos="transient_local", typestore=store
        )
        msg = store.types[RUN_CONFIG_TYPE](data=text)
        writer.write(handle, stamp_ns, store.serialize_cdr(msg, RUN_CONFIG_TYPE).tobytes())
        writer.flush()
    return text


def parse_run_config(text: str) -> dict[str, Any] | None:
    """Return the stored configuration text as a dict (JSON, else YAML), ``None`` if neither."""
    try:
        doc = json.loads(text)
    except ValueError:
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError:
            return None
    return doc if isinstance(doc, dict) else None
