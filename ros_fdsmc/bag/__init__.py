"""rosbag2 bags with MCAP storage: writing raw CDR bytes, reading, and recovering cut bags.

This package imports rosbags and mcap, never rclpy. See ``docs/bags.md``.
"""

from ros_fdsmc.bag.reader import (
    Bag,
    BagInfo,
    BagRecoveryWarning,
    TopicInfo,
    info,
    open_bag,
    read_messages,
    read_raw,
)
from ros_fdsmc.bag.writer import (
    RUN_CONFIG_KEY,
    RUN_CONFIG_TOPIC,
    BagWriter,
    TopicHandle,
    normalize_qos,
    write_run_config,
)

__all__ = [
    "RUN_CONFIG_KEY",
    "RUN_CONFIG_TOPIC",
    "Bag",
    "BagInfo",
    "BagRecoveryWarning",
    "BagWriter",
    "TopicHandle",
    "TopicInfo",
    "info",
    "normalize_qos",
    "open_bag",
    "read_messages",
    "read_raw",
    "write_run_config",
]
