"""rosbag2 bags with MCAP storage: writing raw CDR bytes, reading, recovering and verifying.

This package imports rosbags and mcap, never rclpy. One module per job (see ``docs/bags.md``):
``qos`` (offered QoS profiles), ``run_config`` (the stored run configuration), ``typestore``,
``mcap_writer`` (the MCAP storage plugin, with CRCs), ``writer`` (:class:`BagWriter`),
``metadata`` (opening and validating a bag), ``scan`` (streaming and recovery), ``info``,
``verify`` (CRCs and message counts) and ``reader`` (messages in stamp order).
"""

from ros_fdsmc.bag.info import BagInfo, TopicInfo, info
from ros_fdsmc.bag.metadata import Bag, open_bag
from ros_fdsmc.bag.qos import normalize_qos
from ros_fdsmc.bag.reader import read_messages, read_raw
from ros_fdsmc.bag.run_config import RUN_CONFIG_KEY, RUN_CONFIG_TOPIC, write_run_config
from ros_fdsmc.bag.scan import BagRecoveryWarning
from ros_fdsmc.bag.typestore import jazzy_typestore
from ros_fdsmc.bag.verify import VerifyReport, verify
from ros_fdsmc.bag.writer import BagWriter, TopicHandle

__all__ = [
    "RUN_CONFIG_KEY",
    "RUN_CONFIG_TOPIC",
    "Bag",
    "BagInfo",
    "BagRecoveryWarning",
    "BagWriter",
    "TopicHandle",
    "TopicInfo",
    "VerifyReport",
    "info",
    "jazzy_typestore",
    "normalize_qos",
    "open_bag",
    "read_messages",
    "read_raw",
    "verify",
    "write_run_config",
]
