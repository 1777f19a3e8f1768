"""Where the project's data directories are: ``msgs_config/`` and ``launch_scripts/``.

They sit at the top of the source tree, beside the package. A built install (a wheel,
``pip install .``) carries copies inside the package, ``ros_fdsmc/_installed/<dir>/``
(``setup.py`` copies them at build time); a checkout or an editable install has no such copy
and reads the directories beside the package. :func:`data_dir` is the one lookup for both.
The ROS 2 layout of the same files (``share/ros_fdsmc/{config,launch}``) is for ``ros2 launch``
and ``ament_index_python``; the project itself never depends on the install prefix.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

#: Directory of the installed copies inside the package.
INSTALLED = "_installed"


def data_dir(name: str) -> Path:
    """The directory ``name`` (``msgs_config`` or ``launch_scripts``) of this install.

    Parameters
    ----------
    name : str
        A top-level directory of the source tree shipped with the package.

    Returns
    -------
    Path
        ``ros_fdsmc/_installed/<name>`` of a built install if it exists, else ``<name>`` beside
        the package (checkout, editable install). It may not exist (a broken install); the
        caller's "does not exist" error then names the path.
    """
    installed = resources.files("ros_fdsmc").joinpath(INSTALLED, name)
    if installed.is_dir():
        return Path(os.fspath(installed))
    return Path(__file__).resolve().parents[2] / name


def config_dir() -> Path:
    """``msgs_config/`` (parameters, topics, QoS, ``fastdds.xml``); ``$ROS_FDSMC_CONFIG_DIR``
    overrides it."""
    env = os.environ.get("ROS_FDSMC_CONFIG_DIR")
    return Path(env) if env else data_dir("msgs_config")


def launch_dir() -> Path:
    """``launch_scripts/`` (the launch file and the example nodes)."""
    return data_dir("launch_scripts")
