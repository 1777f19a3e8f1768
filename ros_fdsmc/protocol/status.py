"""Status files the graph's processes share with the launcher, without rclpy.

Four of them, all in a run's work directory: ``progress`` (the newest sample index, written
by the clock node or the peer probe), ``peers.json`` (the probe), ``recorder_status.json`` (the
recorder's counts) and ``pids.json`` (the launcher). A writer replaces the file atomically
(:func:`write_status`: temp file, then ``os.replace``), so a reader never sees half a file; a
reader tolerates a file that is missing or not yet written (:func:`read_status`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def write_status(path: str | Path, value: Any) -> None:
    """Replace ``path`` atomically with ``value``: JSON, or an ``int`` as one line."""
    text = f"{value}\n" if isinstance(value, int) else json.dumps(value)
    tmp = f"{path}.tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def read_status(path: str | Path, default: Any = None) -> Any:
    """The JSON value in ``path``, or ``default`` if it is missing or malformed."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return default


def read_progress(path: str | Path) -> int:
    """The sample index in a ``progress`` file; ``-1`` if there is none yet."""
    value = read_status(path, -1)
    return value if isinstance(value, int) and not isinstance(value, bool) else -1


def read_int_map(path: str | Path, key: str) -> dict[str, int]:
    """``{name: int}`` under ``key`` of a JSON status file; ``{}`` if missing or malformed."""
    try:
        return {k: int(v) for k, v in read_status(path, {})[key].items()}
    except (KeyError, TypeError, ValueError, AttributeError):
        return {}
