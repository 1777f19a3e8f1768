"""The ROS 2 manifest and layout files agree with the Python package.

References: REP 149 (package.xml format 3: name, version, exec_depend, export/build_type);
the ROS packages the project depends on are the ``ros-jazzy-*`` wheels of ``pyproject.toml``
(``ros-jazzy-sensor-msgs`` is the ROS package ``sensor_msgs``); the node executables are the
node modules of ``ros_fdsmc.nodes`` that the graph starts (:func:`nodes_for`) plus the
recorder and the container.
"""

from __future__ import annotations

import os
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

from ros_fdsmc.protocol.topology import nodes_for
from ros_fdsmc.sim.scenario import build_scenario

ROOT = Path(__file__).resolve().parents[2]


def _manifest() -> ET.Element:
    return ET.parse(ROOT / "package.xml").getroot()


def test_manifest_is_format_3_ament_python_with_the_project_version():
    """format 3, name ros_fdsmc, pyproject's version, build type ament_python."""
    root = _manifest()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert root.get("format") == "3"
    assert root.findtext("name") == project["name"] == "ros_fdsmc"
    assert root.findtext("version") == project["version"]
    assert root.findtext("export/build_type") == "ament_python"
    assert root.findtext("license") == project["license"]


def test_every_ros_dependency_is_an_exec_depend():
    """Each ``ros-jazzy-*`` dependency of pyproject.toml is an ``exec_depend`` of package.xml."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    ros = {d.removeprefix("ros-jazzy-").replace("-", "_") for d in project["dependencies"]
           if d.startswith("ros-jazzy-")}
    exec_depends = {e.text for e in _manifest().findall("exec_depend")}
    assert ros and ros <= exec_depends


def test_an_executable_per_node_module():
    """``resource/lib/<module>`` exists, is executable and runs ``ros_fdsmc.nodes.<module>``
    for every node module of the graph (all scenarios), the recorder and the container; the
    resource-index marker exists."""
    modules = {spec.module for name in ("chaos", "sync-nominal")
               for spec in nodes_for(build_scenario(name, duration=0.1))}
    modules |= {"recorder", "container"}
    lib = ROOT / "resource" / "lib"
    assert {p.name for p in lib.iterdir()} == modules
    for module in modules:
        exe = lib / module
        assert os.access(exe, os.X_OK), exe
        assert f"from ros_fdsmc.nodes.{module} import main" in exe.read_text()
    assert (ROOT / "resource" / "ros_fdsmc").is_file()
