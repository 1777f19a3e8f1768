"""ros_fdsmc: fractional dynamic sliding mode control of delay-chaotic pneumatic robots.

Layering: ``core``, ``fractional``, ``control``, ``sim`` and ``analysis`` import only numpy and
scipy; ``bag`` adds rosbags/mcap; ``protocol`` is the graph protocol without rclpy; only
``nodes`` imports rclpy (``tests/test_layering.py``).
"""

__version__ = "0.1.0"

__all__ = ["__version__"]

# a worker process of an atlas dies with the atlas (ros_fdsmc/lifeline.py); first thing
import os as _os

if _os.environ.get("ROS_FDSMC_DIE_WITH"):
    from ros_fdsmc.lifeline import die_with_parent as _die_with_parent

    _die_with_parent()
