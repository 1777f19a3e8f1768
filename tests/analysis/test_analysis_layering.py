"""The analysis library imports numpy/scipy only: never rclpy, rosbags or mcap."""

import subprocess
import sys

MODULES = [
    "ros_fdsmc.analysis.metrics",
    "ros_fdsmc.analysis.spectrum",
    "ros_fdsmc.analysis.poincare",
    "ros_fdsmc.analysis.embedding",
    "ros_fdsmc.analysis.neighbours",
    "ros_fdsmc.analysis.rosenstein",
    "ros_fdsmc.analysis.benettin",
    "ros_fdsmc.analysis.reference_systems",
    "ros_fdsmc.bench.analysis",
]


def test_analysis_imports_without_ros_or_bags():
    """Import every module with rclpy, rosbags, mcap and matplotlib made unimportable."""
    code = (
        "import sys, importlib\n"
        "for b in ('rclpy', 'rosbags', 'mcap', 'matplotlib'): sys.modules[b] = None\n"
        f"for m in {MODULES!r}: importlib.import_module(m)\n"
        "print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
