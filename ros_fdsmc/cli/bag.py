"""``ros-fdsmc bag``: inspect recorded rosbag2 bags.

``ros-fdsmc bag info BAG [--json]`` prints topics, types, message counts, stamps, duration,
offered QoS, compression and the stored run parameters; a bag whose recorder was killed is
read by recovery and the output says so. Bad input exits with status 2 and one line.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from ros_fdsmc.bag.reader import BagInfo, info
from ros_fdsmc.bag.writer import RUN_CONFIG_KEY


def add_parser(subparsers: Any) -> None:
    """Register ``bag`` and its sub-commands."""
    parser = subparsers.add_parser(
        "bag",
        help="inspect recorded rosbag2 (MCAP) bags",
        description=(
            "Inspect rosbag2 bags with MCAP storage written by the ros_fdsmc recorder "
            "(or by `ros2 bag record -s mcap`). Bags left by a killed recorder are recovered."
        ),
    )
    sub = parser.add_subparsers(dest="bag_command", metavar="ACTION")
    p_info = sub.add_parser(
        "info",
        help="print topics, types, counts, duration, QoS and the run parameters of a bag",
        description=(
            "Print a bag's topics with their types, message counts and offered QoS, its "
            "start/end stamps and duration, its compression, and the run configuration "
            "stored in it. A bag that was not closed properly is read by recovery and the "
            "warnings say how many messages were recovered."
        ),
    )
    p_info.add_argument("bag", metavar="BAG", help="bag directory (or one .mcap file)")
    p_info.add_argument(
        "--json", action="store_true", help="print the summary as JSON instead of a table"
    )
    parser.set_defaults(func=run, _bag_parser=parser)


def run(args: argparse.Namespace) -> int:
    """Run ``ros-fdsmc bag ...``; returns the exit status."""
    if getattr(args, "bag_command", None) != "info":
        args._bag_parser.print_help()
        return 2
    summary = info(args.bag)
    if args.json:
        print(json.dumps(summary.to_dict(), indent=2, sort_keys=False))
    else:
        print(format_info(summary))
    return 0


def _qos_short(qos: list[dict[str, Any]]) -> str:
    if not qos:
        return "-"
    parts = []
    for q in qos:
        if "unparsed" in q:
            parts.append("unparsed")
            continue
        text = f"{q['history']}({q['depth']}) {q['reliability']} {q['durability']}"
        for key in ("deadline", "lifespan", "liveliness_lease_duration"):
            t = q[key]
            if t["sec"] or t["nsec"]:
                text += f" {key}={t['sec'] + t['nsec'] * 1e-9:g}s"
        parts.append(text)
    return "; ".join(parts)


def _flatten(prefix: str, value: Any, out: list[tuple[str, str]]) -> None:
    if isinstance(value, dict) and value:
        for key in sorted(value):
            _flatten(f"{prefix}.{key}" if prefix else str(key), value[key], out)
    else:
        out.append((prefix, json.dumps(value)))


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.6f} s"


def format_info(summary: BagInfo) -> str:
    """Return the human-readable table ``ros-fdsmc bag info`` prints."""
    lines = [f"Bag:          {summary.path}"]
    version = f"rosbag2 v{summary.version}" if summary.version is not None else "no metadata"
    distro = f", ros_distro {summary.ros_distro}" if summary.ros_distro else ""
    lines.append(f"Storage:      mcap ({version}{distro})")
    lines.append(f"Files:        {', '.join(summary.files)}")
    lines.append(f"Compression:  {summary.compression}")
    lines.append(f"Messages:     {summary.message_count}")
    lines.append(f"Start:        {_seconds(summary.start_s)}")
    lines.append(f"End:          {_seconds(summary.end_s)}")
    lines.append(f"Duration:     {_seconds(summary.duration_s)}")
    lines.append(f"Recovered:    {'yes' if summary.recovered else 'no'}")
    rows = [("topic", "type", "count", "offered QoS")]
    rows += [(t.name, t.msgtype, str(t.count), _qos_short(t.qos)) for t in summary.topics]
    widths = [max(len(r[i]) for r in rows) for i in range(3)]
    lines.append("Topics:")
    for r in rows:
        lines.append(
            f"  {r[0]:<{widths[0]}}  {r[1]:<{widths[1]}}  {r[2]:>{widths[2]}}  {r[3]}".rstrip()
        )
    lines.append("Run config:" + ("   -" if summary.run_config is None else ""))
    if summary.run_config is not None:
        flat: list[tuple[str, str]] = []
        _flatten("", summary.run_config, flat)
        width = max((len(k) for k, _ in flat), default=0)
        lines += [f"  {k:<{width}} = {v}" for k, v in flat]
    other = {k: v for k, v in summary.custom_data.items() if k != RUN_CONFIG_KEY}
    if other:
        lines.append("Custom data:")
        width = max(len(k) for k in other)
        lines += [f"  {k:<{width}} = {v}" for k, v in sorted(other.items())]
    if summary.warnings:
        lines.append("Warnings:")
        lines += [f"  ! {w}" for w in summary.warnings]
    return "\n".join(lines)
