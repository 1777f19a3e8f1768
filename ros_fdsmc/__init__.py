"""ros_fdsmc: fractional dynamic sliding mode control of delay-chaotic pneumatic robots.

Layering: ``core``, ``fractional``, ``control``, ``sim`` and ``analysis`` import only numpy and
scipy; ``bag`` adds rosbags/mcap; only ``nodes`` imports rclpy.
"""

__version__ = "0.1.0"
