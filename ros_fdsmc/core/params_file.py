"""ROS 2 parameter files (``node_name: ros__parameters: {...}``) read without ROS.

The same YAML files feed the rclpy nodes (``--ros-args --params-file``) and the reference
simulation. A file maps node names to ``{"ros__parameters": {...}}``; the wildcard ``/**``
applies to every node, and a node may be written ``name`` or ``/name``. Later files override
earlier ones; within a file the node's own block overrides the wildcard.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ros_fdsmc.core import data_dirs
from ros_fdsmc.errors import ParameterFileError

WILDCARDS = ("/**", "**")


def config_dir() -> Path:
    """The ``msgs_config/`` directory (``$ROS_FDSMC_CONFIG_DIR`` overrides): the checkout's, or
    the copy inside an installed package (:func:`ros_fdsmc.core.data_dirs.config_dir`)."""
    return data_dirs.config_dir()


def default_param_files() -> list[Path]:
    """The parameter files every run starts from: ``msgs_config/params/default.yaml``."""
    return [config_dir() / "params" / "default.yaml"]


def read_param_file(path: str | os.PathLike) -> dict[str, dict[str, Any]]:
    """Read one parameter file into ``{node_name: {param: value}}``.

    Raises
    ------
    ParameterFileError
        The file is missing, is not YAML, or is not in the ``ros__parameters`` layout.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterFileError(f"parameter file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ParameterFileError(f"parameter file {str(path)!r} is not valid YAML{where}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParameterFileError(
            f"parameter file {str(path)!r} must map node names to 'ros__parameters' blocks")
    out: dict[str, dict[str, Any]] = {}
    for node, block in data.items():
        if not isinstance(block, dict) or "ros__parameters" not in block:
            raise ParameterFileError(
                f"parameter file {str(path)!r}: node {node!r} has no 'ros__parameters' block")
        params = block["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ParameterFileError(
                f"parameter file {str(path)!r}: 'ros__parameters' of {node!r} must be a mapping")
        name = "/**" if node in WILDCARDS else str(node).lstrip("/")
        out.setdefault(name, {}).update(_flatten(params))
    return out


def _flatten(params: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested parameter mappings become dotted names, as ROS 2 does."""
    flat: dict[str, Any] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


@dataclass
class ParamSet:
    """Parameters of every node, merged from files and overrides in order."""

    files: list[str] = field(default_factory=list)
    nodes: dict[str, dict[str, Any]] = field(default_factory=dict)

    @classmethod
    def load(cls, paths: list[str | os.PathLike] | None = None) -> ParamSet:
        """Merge the default files and then ``paths`` (later wins)."""
        ps = cls()
        for p in [*default_param_files(), *(paths or [])]:
            ps.merge_file(p)
        return ps

    def merge_file(self, path: str | os.PathLike) -> None:
        """Merge one parameter file on top of what is there."""
        for node, params in read_param_file(path).items():
            self.nodes.setdefault(node, {}).update(params)
        self.files.append(str(path))

    def set(self, node: str, **params: Any) -> None:
        """Override parameters of ``node`` (``"/**"`` for all)."""
        self.nodes.setdefault(node, {}).update(params)

    def for_node(self, node: str) -> dict[str, Any]:
        """The effective parameters of ``node``: wildcard first, then its own block."""
        merged = dict(self.nodes.get("/**", {}))
        merged.update(self.nodes.get(node.lstrip("/"), {}))
        return merged

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """Every node's effective parameters, for storing with a run."""
        return {n: self.for_node(n) for n in sorted(self.nodes) if n != "/**"}
