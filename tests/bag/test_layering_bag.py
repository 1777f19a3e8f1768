"""ros_fdsmc.bag and the bag CLI import rosbags/mcap only, never rclpy (house style)."""

import subprocess
import sys


def test_bag_modules_import_without_rclpy():
    """Import the bag modules with rclpy made unimportable (sys.modules['rclpy'] = None)."""
    code = ("import sys, importlib; sys.modules['rclpy'] = None\n"
            "for m in ['ros_fdsmc.bag.writer', 'ros_fdsmc.bag.reader', 'ros_fdsmc.bag',\n"
            "          'ros_fdsmc.cli.bag', 'ros_fdsmc.bench.bag_speed']:\n"
            "    importlib.import_module(m)\n"
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
