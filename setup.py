"""Build steps ``pyproject.toml`` cannot declare (everything else is there).

1. The top-level ``msgs_config/`` and ``launch_scripts/`` are copied into the built package as
   ``ros_fdsmc/_installed/<dir>/``: any install (wheel, ``pip install .``, a Dask worker image)
   carries them, and :func:`ros_fdsmc.core.data_dirs.data_dir` finds them with
   ``importlib.resources``. An editable install or a checkout reads the checkout's own
   directories instead (nothing is copied).
2. The ROS 2 (ament) layout through ``data_files``, relative to the install prefix: the
   resource-index marker, ``share/ros_fdsmc/{package.xml,config,launch}`` and the node
   executables under ``lib/ros_fdsmc/`` (what ``ros2 run`` and ``ros2 launch`` look up). With
   ``colcon build`` the prefix is the workspace's ``install/ros_fdsmc``; with pip, the venv.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

PACKAGE = "ros_fdsmc"
#: Top-level directories shipped inside the package (``ros_fdsmc/_installed/<dir>``).
DATA_DIRS = ("msgs_config", "launch_scripts")


def _files(directory: str, pattern: str = "*") -> list[str]:
    return sorted(str(p) for p in Path(directory).glob(pattern)
                  if p.is_file() and "__pycache__" not in p.parts)


def _tree(directory: str, target: str) -> list[tuple[str, list[str]]]:
    """``data_files`` entries for ``directory`` and every sub-directory under ``target``."""
    dirs = [Path(directory), *sorted(p for p in Path(directory).rglob("*")
                                    if p.is_dir() and "__pycache__" not in p.parts)]
    return [(str(Path(target) / d.relative_to(directory)).rstrip("/."), _files(str(d)))
            for d in dirs if _files(str(d))]


class BuildPyWithData(build_py):
    """``build_py`` that also copies :data:`DATA_DIRS` into the built package."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the checkout's directories
        for name in DATA_DIRS:
            for src in _files(name, "**/*"):
                dst = Path(self.build_lib, PACKAGE, "_installed", src)
                self.mkpath(str(dst.parent))
                self.copy_file(src, str(dst))


setup(
    cmdclass={"build_py": BuildPyWithData},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/ros_fdsmc"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *_tree("msgs_config", f"share/{PACKAGE}/config"),
        (f"share/{PACKAGE}/launch", _files("launch_scripts")),
        (f"lib/{PACKAGE}", _files("resource/lib")),
    ],
)
