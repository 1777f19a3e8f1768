"""Pure cores never import rclpy (house style: only ros_fdsmc.nodes does)."""

import subprocess
import sys

PURE = ["ros_fdsmc.core.robot", "ros_fdsmc.core.integrator", "ros_fdsmc.core.delay",
        "ros_fdsmc.sim", "ros_fdsmc.sim.batch", "ros_fdsmc.control.factory",
        "ros_fdsmc.analysis", "ros_fdsmc.fractional", "ros_fdsmc.cli"]


def test_cores_import_without_rclpy():
    """Import every pure module with rclpy made unimportable (sys.modules['rclpy'] = None)."""
    code = ("import sys, importlib; sys.modules['rclpy'] = None\n"
            f"for m in {PURE!r}: importlib.import_module(m)\n"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
