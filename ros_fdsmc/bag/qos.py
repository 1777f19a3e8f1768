"""Offered QoS profiles as rosbag2 stores them: defaults, named presets, normalisation.

:func:`normalize_qos` turns what a recorder discovers (mappings of policy names, rosbags
:class:`~rosbags.interfaces.Qos` tuples, a preset name or the YAML text of a version-8
``metadata.yaml``) into rosbags ``Qos`` tuples, refusing unknown keys and policy values.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos

from ros_fdsmc.errors import ParameterError

_QOS_DEFAULTS: dict[str, Any] = {
    "history": "keep_last",
    "depth": 10,
    "reliability": "reliable",
    "durability": "volatile",
    "deadline": {"sec": 0, "nsec": 0},
    "lifespan": {"sec": 0, "nsec": 0},
    "liveliness": "automatic",
    "liveliness_lease_duration": {"sec": 0, "nsec": 0},
    "avoid_ros_namespace_conventions": False,
}
#: Named QoS profiles accepted by :meth:`BagWriter.add_topic` (rclpy's presets of that name).
QOS_PRESETS: dict[str, dict[str, Any]] = {
    "default": {},
    "sensor_data": {"depth": 5, "reliability": "best_effort"},
    "transient_local": {"depth": 1, "durability": "transient_local"},
}


def _qos_dict(item: Mapping[str, Any] | Qos, where: str) -> dict[str, Any]:
    if isinstance(item, Qos):
        return {"_qos": item}
    if not isinstance(item, Mapping):
        raise ParameterError(
            f"`qos` entry {where} must be a mapping of QoS policies, got {item!r}"
        )
    unknown = set(item) - set(_QOS_DEFAULTS)
    if unknown:
        raise ParameterError(
            f"`qos` entry {where} has unknown keys {sorted(unknown)}; allowed: "
            f"{sorted(_QOS_DEFAULTS)}"
        )
    return {**_QOS_DEFAULTS, **item}


def normalize_qos(qos: Sequence[Mapping[str, Any] | Qos] | str | None) -> list[Qos]:
    """Return offered QoS profiles as rosbags :class:`~rosbags.interfaces.Qos` tuples.

    Parameters
    ----------
    qos : list of dict or Qos, str or None
        ``None``: no profile recorded (``ros2 bag`` then uses its defaults when playing).
        A list of mappings with the keys of rosbag2's metadata (``history``, ``depth``,
        ``reliability``, ``durability``, ``deadline``, ``lifespan``, ``liveliness``,
        ``liveliness_lease_duration``, ``avoid_ros_namespace_conventions``); missing keys
        take rclpy's default profile (keep_last 10, reliable, volatile, durations 0 =
        unspecified). Policies are names (``"best_effort"``) or rmw enum integers.
        A string: one of :data:`QOS_PRESETS`, or the YAML text of such a list (as in the
        ``offered_qos_profiles`` field of a version-8 ``metadata.yaml``).

    Raises
    ------
    ParameterError
        A malformed profile.
    """
    if qos is None:
        return []
    if isinstance(qos, str):
        if qos in QOS_PRESETS:
            qos = [QOS_PRESETS[qos]]
        else:
            import yaml

            try:
                loaded = yaml.safe_load(qos)
            except yaml.YAMLError as exc:
                raise ParameterError(f"`qos` is neither a preset nor valid YAML: {exc}") from None
            if loaded is None:
                return []
            if not isinstance(loaded, list):
                raise ParameterError(
                    f"`qos` = {qos!r} is neither a preset {sorted(QOS_PRESETS)} nor a YAML "
                    "list of QoS profiles"
                )
            qos = loaded
    if isinstance(qos, Mapping | Qos):
        qos = [qos]
    out: list[Qos] = []
    for i, item in enumerate(qos):
        dct = _qos_dict(item, f"#{i}")
        if "_qos" in dct:
            out.append(dct["_qos"])
            continue
        try:
            (parsed,) = parse_qos([dct])  # type: ignore[list-item]
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"`qos` entry #{i} = {dict(item)!r} is malformed: {exc}") from None
        bad = [k for k in ("history", "reliability", "durability", "liveliness")
               if getattr(parsed, k).name == "UNKNOWN" and str(dct[k]).lower() != "unknown"]
        if bad:
            raise ParameterError(
                f"`qos` entry #{i} has unknown policy values: "
                + ", ".join(f"{k}={dct[k]!r}" for k in bad)
            )
        out.append(parsed)
    return out
