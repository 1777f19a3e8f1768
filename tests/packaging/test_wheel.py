"""The package as a user installs it: a wheel in a fresh venv, run from an empty directory.

The wheel is built from a copy of the source tree (``pip wheel``, build isolation as a user's
``pip install .`` has it) and installed with ``--no-deps`` into a throwaway venv whose
dependencies come from the project venv through one ``.pth`` line (its site-packages only:
the project's editable install is a finder hook of that site-packages' own ``.pth``, which a
``.pth``-added directory does not run; every test checks that ``ros_fdsmc`` is the wheel's).
The ROS wheels' shared libraries are found through ``LD_LIBRARY_PATH``, which the project
venv's bootstrapper has set for this process and its children.

References: ``simulate`` in the wheel's venv equals the checkout's reference simulation (the
same code: equal, not close); the graph run's record counts are the lockstep's exact
counts (``ros-fdsmc run`` checks the bag against them and exits non-zero otherwise); the ament
layout is the one ``ament_index_python`` (the ROS wheel of it) looks up; the launch file's
graph is the one ``ros-fdsmc run`` builds (:func:`graph_description`).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from ros_fdsmc.cli import build_parser
from ros_fdsmc.cli.run import options_from_args
from ros_fdsmc.launch.description import graph_description

pytestmark = [pytest.mark.slow, pytest.mark.graph]

ROOT = Path(__file__).resolve().parents[2]
#: What a build never needs (caches, the venv, bags, the tests and docs).
SKIP = shutil.ignore_patterns(".git", ".venv", "bags", "build", "dist", "*.egg-info",
                              "__pycache__", ".pytest_cache", ".ruff_cache", "tests", "docs",
                              "out", "results", "*.pyc")


def _sh(cmd: list[str], cwd: Path, env: dict | None = None, timeout: float = 600):
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                         timeout=timeout)
    assert out.returncode == 0, f"{cmd}: exit {out.returncode}\n{out.stdout}\n{out.stderr}"
    return out


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A throwaway venv with the wheel installed (``--no-deps``); its prefix."""
    base = tmp_path_factory.mktemp("wheel")
    src, dist, prefix = base / "src", base / "dist", base / "venv"
    shutil.copytree(ROOT, src, ignore=SKIP)
    _sh([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(dist), str(src)],
        cwd=base)
    (wheel,) = dist.glob("ros_fdsmc-*.whl")
    _sh([sys.executable, "-m", "venv", "--without-pip", str(prefix)], cwd=base)
    py = prefix / "bin" / "python"
    site = _sh([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
               cwd=base).stdout.strip()
    deps = sysconfig.get_paths()["purelib"]  # the project venv's: dependencies only
    Path(site, "_project_deps.pth").write_text(deps + "\n")
    _sh([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
         str(wheel)], cwd=base)
    return prefix


@pytest.fixture
def empty(tmp_path) -> Path:
    """An empty working directory (no checkout around it)."""
    d = tmp_path / "empty"
    d.mkdir()
    return d


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "ROS_FDSMC_CONFIG_DIR")}
    return {**env, **extra}


def test_the_wheel_is_what_runs(venv, empty):
    """``ros_fdsmc`` and its ``msgs_config``/``launch_scripts`` come from the wheel's install
    (inside the venv), not from the checkout."""
    code = ("import ros_fdsmc; from ros_fdsmc.core.data_dirs import config_dir, launch_dir; "
            "print(ros_fdsmc.__file__); print(config_dir()); print(launch_dir())")
    lines = _sh([str(venv / "bin" / "python"), "-c", code], cwd=empty,
                env=_env()).stdout.split()
    for line in lines:
        assert Path(line).is_relative_to(venv), lines
    assert Path(lines[1], "params", "default.yaml").is_file()
    assert Path(lines[1], "fastdds.xml").is_file()
    assert Path(lines[2], "master_slave.launch.py").is_file()


def test_simulate_from_an_empty_directory(venv, empty):
    """``ros-fdsmc simulate --duration 0.5 --json`` from the wheel equals the checkout's
    reference simulation (same code, same parameters: equal link-2 RMSE)."""
    out = _sh([str(venv / "bin" / "ros-fdsmc"), "simulate", "--duration", "0.5", "--json"],
              cwd=empty, env=_env())
    wheel = json.loads(out.stdout)
    here = json.loads(_sh([sys.executable, "-m", "ros_fdsmc", "simulate", "--duration", "0.5",
                           "--json"], cwd=ROOT).stdout)
    for key in ("rmse", "diverged", "chattering", "max_abs_error"):
        assert wheel[key] == here[key], key


def test_short_graph_from_an_empty_directory(venv, empty, domain_id):
    """``ros-fdsmc run --duration 0.5`` from the wheel: the graph runs, records its bag in the
    empty directory and the recording check (every lockstep message in the bag) passes."""
    _sh([str(venv / "bin" / "ros-fdsmc"), "run", "--duration", "0.5", "--quiet",
         "--domain-id", str(domain_id), "--bag", "bags/short"], cwd=empty, env=_env())
    assert (empty / "bags" / "short" / "metadata.yaml").is_file()
    info = json.loads(_sh([str(venv / "bin" / "ros-fdsmc"), "bag", "info", "bags/short",
                           "--json"], cwd=empty, env=_env()).stdout)
    counts = {t["name"]: t["count"] for t in info["topics"]}
    assert counts["/slave/joint_states"] == 501  # k = 0 .. 500 at h = 1 ms


def test_ament_index_finds_the_share_directory(venv, empty):
    """With ``AMENT_PREFIX_PATH`` = the venv prefix, ``ament_index_python`` finds the package:
    resource-index marker, ``share/ros_fdsmc/{package.xml,config,launch}`` and the node
    executables under ``lib/ros_fdsmc/`` (what ``ros2 run``/``ros2 launch`` look up)."""
    code = ("from ament_index_python.packages import get_package_share_directory as g, "
            "get_package_prefix as p; print(g('ros_fdsmc')); print(p('ros_fdsmc'))")
    share, prefix = _sh([str(venv / "bin" / "python"), "-c", code], cwd=empty,
                        env=_env(AMENT_PREFIX_PATH=str(venv))).stdout.split()
    share = Path(share)
    assert share == venv / "share" / "ros_fdsmc" and Path(prefix) == venv
    assert "<build_type>ament_python</build_type>" in (share / "package.xml").read_text()
    assert (share / "config" / "params" / "default.yaml").is_file()
    assert (share / "config" / "fastdds.xml").is_file()
    assert (share / "launch" / "master_slave.launch.py").is_file()
    for exe in ("clock", "robot_sim", "relay", "master_pd", "controller", "recorder"):
        assert os.access(venv / "lib" / "ros_fdsmc" / exe, os.X_OK), exe


def test_installed_launch_file_is_the_run_graph(venv, empty):
    """``share/ros_fdsmc/launch/master_slave.launch.py``, loaded by the wheel's Python (no ROS 2
    launch installed), returns the project's description: the nodes, parameters and recorder
    of ``ros-fdsmc run --scenario sync-nominal --controller fdsmc --duration 20 --bag
    bags/master-slave``, its parameter files those of the install."""
    code = (
        "import json, runpy, sys; "
        "m = runpy.run_path(sys.argv[1]); d = m['generate_launch_description']()\n"
        "print(json.dumps({'nodes': [[n.name, n.module, dict(n.parameters), "
        "list(n.param_files)] for n in d.nodes], 'bag': d.recorder.bag}))")
    launch = venv / "share" / "ros_fdsmc" / "launch" / "master_slave.launch.py"
    got = json.loads(_sh([str(venv / "bin" / "python"), "-c", code, str(launch)], cwd=empty,
                         env=_env()).stdout)
    opts = options_from_args(build_parser().parse_args(
        ["run", "--scenario", "sync-nominal", "--controller", "fdsmc", "--duration", "20",
         "--bag", "bags/master-slave"]))
    want = graph_description(opts)
    assert got["bag"] == want.recorder.bag
    assert [n[:2] for n in got["nodes"]] == [[n.name, n.module] for n in want.nodes]
    for (_, _, params, files), node in zip(got["nodes"], want.nodes, strict=True):
        assert params == json.loads(json.dumps(dict(node.parameters)))
        assert [Path(f).name for f in files] == [Path(f).name for f in node.param_files]
        assert all(Path(f).is_relative_to(venv) for f in files)
