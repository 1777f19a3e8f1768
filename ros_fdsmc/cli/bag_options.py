"""The bag options ``run`` and ``record`` share: the same choices, defaults and words."""

from __future__ import annotations

import argparse

#: ``--compression`` choices: ``none`` or zstd-compressed MCAP chunks (what rosbag2's MCAP
#: storage calls its ``zstd`` chunk compression).
COMPRESSIONS = ("none", "zstd")


def add_compression_option(p: argparse.ArgumentParser) -> None:
    """Add ``--compression {none,zstd}`` (default none)."""
    p.add_argument("--compression", choices=COMPRESSIONS, default="none",
                   type=lambda text: text or "none",  # the former spelling of none: ""
                   help="compression of the bag's MCAP chunks: none or zstd "
                        "(default %(default)s)")


def compression_of(args: argparse.Namespace) -> str:
    """``--compression`` as the bag writer takes it: ``""`` (none) or ``"zstd"``."""
    return "" if args.compression in (None, "", "none") else args.compression
