"""``ros-fdsmc bag``: inspect recorded rosbag2 bags.

``ros-fdsmc bag info BAG [--json] [--verify]`` prints topics, types, message counts, stamps,
duration, offered QoS, compression, whether CRCs are present and the stored run parameters; a
bag whose recorder was killed is read by recovery and the output says so. ``--verify`` also
checks every CRC and the message counts (:func:`ros_fdsmc.bag.verify.verify`), names the first
corrupt chunk and exits with status 1 if anything is wrong. Bad input exits with status 2 and
one line.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from ros_fdsmc.bag.info import BagInfo, info
from ros_fdsmc.bag.run_config import RUN_CONFIG_KEY
from ros_fdsmc.bag.verify import VerifyReport, verify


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
    p_info.add_argument(
        "--verify",
        action="store_true",
        help="check every CRC (chunks, data section, summary) and the message counts against "
        "the summary and metadata.yaml; exit 1 and name the first corrupt chunk if corrupt",
    )
    p_sched = sub.add_parser(
        "schedule",
        help="write the live gain changes a bag recorded as a `simulate --schedule` file",
        description=(
            "Read /controller/param_changes of a live-tuned graph run and write them as a "
            "k,param,value CSV: `ros-fdsmc simulate --schedule FILE` (same scenario options) "
            "then applies them at the same samples and reproduces the run bit for bit."
        ),
    )
    p_sched.add_argument("bag", metavar="BAG", help="bag directory (or one .mcap file)")
    p_sched.add_argument("--out", required=True, metavar="FILE.csv", help="schedule to write")
    parser.set_defaults(func=run, _bag_parser=parser)


def run(args: argparse.Namespace) -> int:
    """Run ``ros-fdsmc bag ...``; returns the exit status."""
    if getattr(args, "bag_command", None) == "schedule":
        import sys

        from ros_fdsmc.analysis.param_changes import bag_schedule

        path, n = bag_schedule(args.bag, args.out)
        print(f"wrote {path} ({n} change{'s' if n != 1 else ''})", file=sys.stderr)
        return 0
    if getattr(args, "bag_command", None) != "info":
        args._bag_parser.print_help()
        return 2
    summary = info(args.bag)
    report = verify(args.bag) if args.verify else None
    if args.json:
        doc = summary.to_dict()
        if report is not None:
            doc["verify"] = report.to_dict()
        print(json.dumps(doc, indent=2, sort_keys=False))
    else:
        print(format_info(summary))
        if report is not None:
            print(format_verify(report))
    return 0 if report is None or report.ok else 1


def format_verify(report: VerifyReport) -> str:
    """Return the ``Verify:`` block ``ros-fdsmc bag info --verify`` prints."""
    state = "OK" if report.ok else "CORRUPT"
    checked = (
        f"{report.chunks_checked} of {report.chunks} chunk CRCs checked"
        if report.crcs != "absent"
        else "no CRCs to check (bag written without CRCs)"
    )
    lines = [f"Verify:       {state}: {checked}, {report.message_count} messages counted"]
    if report.first_corrupt_chunk:
        lines.append(f"  first corrupt chunk: {report.first_corrupt_chunk}")
    lines += [f"  ! {p}" for p in report.problems]
    return "\n".join(lines)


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
    lines.append(f"CRCs:         {summary.crcs}")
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
