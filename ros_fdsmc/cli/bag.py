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
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ros_fdsmc.bag.info import BagInfo
    from ros_fdsmc.bag.verify import VerifyReport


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
    from ros_fdsmc.bag.info import info
    from ros_fdsmc.bag.verify import verify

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
    lines = [_line("Verify", f"{state}: {checked}, {report.message_count} messages counted")]
    if report.first_corrupt_chunk:
        lines.append(f"  first corrupt chunk: {report.first_corrupt_chunk}")
    lines += [f"  ! {p}" for p in report.problems]
    return "\n".join(lines)


#: A duration at or above this many seconds is rosbag2's "infinite" (RMW_DURATION_INFINITE is
#: 9223372036.854775807 s; Fast DDS reports 2147483647.999999999 s, the older infinite).
INFINITE_S = 2147483647


def _duration_word(t: dict[str, int]) -> str:
    if t["sec"] >= INFINITE_S:
        return "infinite"
    return f"{t['sec'] + t['nsec'] * 1e-9:g}s"


def qos_words(q: dict[str, Any]) -> str:
    """One offered QoS profile in rosbag2's words: ``keep_last 1, reliable, transient_local,
    deadline infinite, ...`` (history ``unknown`` is what discovery reports of a publisher;
    zero durations, the RMW defaults, are left out)."""
    if "unparsed" in q:
        return "unparsed"
    history = (f"keep_last {q['depth']}" if q["history"] == "keep_last" else
               f"history {q['history']}")
    words = [history, q["reliability"], q["durability"]]
    for key, word in (("deadline", "deadline"), ("lifespan", "lifespan")):
        if q[key]["sec"] or q[key]["nsec"]:
            words.append(f"{word} {_duration_word(q[key])}")
    liveliness = q.get("liveliness", "automatic")
    lease = q["liveliness_lease_duration"]
    words.append(f"liveliness {liveliness}" + (
        f" (lease {_duration_word(lease)})" if lease["sec"] or lease["nsec"] else ""))
    return ", ".join(words)


def _qos_short(qos: list[dict[str, Any]]) -> str:
    return "; ".join(qos_words(q) for q in qos) if qos else "-"


def _size(n: int) -> str:
    """``16.6 KiB``: bytes as ``ros2 bag info`` prints them."""
    size, unit = float(n), "B"
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if size < 1024 or unit == "TiB":
            break
        size /= 1024
    return f"{int(size)} B" if unit == "B" else f"{size:.1f} {unit}"


def _stamp(seconds: float | None) -> str:
    """``Jan  1 1970 00:00:00.500000000 (0.500000000)``: a stamp as ``ros2 bag info`` prints
    it (UTC here; the graph's stamps are sim time, k h from 0)."""
    if seconds is None:
        return "-"
    import datetime

    ns = round(seconds * 1e9)
    when = datetime.datetime.fromtimestamp(ns // 10**9, tz=datetime.UTC)
    return (f"{when:%b} {when.day:2d} {when:%Y %H:%M:%S}.{ns % 10**9:09d} "
            f"({ns // 10**9}.{ns % 10**9:09d})")


def _flatten(prefix: str, value: Any, out: list[tuple[str, str]]) -> None:
    if isinstance(value, dict) and value:
        for key in sorted(value):
            _flatten(f"{prefix}.{key}" if prefix else str(key), value[key], out)
    else:
        out.append((prefix, json.dumps(value)))


def _line(key: str, value: str) -> str:
    return f"{key + ':':<19}{value}"


def format_info(summary: BagInfo) -> str:
    """Return what ``ros-fdsmc bag info`` prints: ``ros2 bag info``'s lines and words (Files,
    Bag size, Storage id, ROS Distro, Duration, Start, End, Messages, Topic information), each
    topic's offered QoS in rosbag2's words, then what only this project's bags hold."""
    import os

    size = sum(os.path.getsize(f) for f in summary.files if os.path.isfile(f))
    names = [os.path.basename(f) for f in summary.files]
    duration = "-" if summary.duration_s is None else f"{summary.duration_s:.9f}s"
    lines = [
        _line("Files", names[0] if names else "-"),
        *[" " * 19 + f for f in names[1:]],
        _line("Bag size", _size(size)),
        _line("Storage id", "mcap"),
        _line("ROS Distro", summary.ros_distro or "-"),
        _line("Duration", duration),
        _line("Start", _stamp(summary.start_s)),
        _line("End", _stamp(summary.end_s)),
        _line("Messages", str(summary.message_count)),
    ]
    width = max((len(t.name) for t in summary.topics), default=0)
    twidth = max((len(t.msgtype) for t in summary.topics), default=0)
    cwidth = max((len(str(t.count)) for t in summary.topics), default=0)
    for i, t in enumerate(summary.topics):
        row = (f"Topic: {t.name:<{width}} | Type: {t.msgtype:<{twidth}} | "
               f"Count: {t.count:<{cwidth}} | Serialization Format: {t.serialization_format}")
        lines.append(_line("Topic information", row) if i == 0 else " " * 19 + row)
    if not summary.topics:
        lines.append(_line("Topic information", ""))
    lines.append(_line("QoS (offered)", ""))
    lines += [f"  {t.name:<{width}}  {_qos_short(t.qos)}" for t in summary.topics]
    version = f"rosbag2 metadata v{summary.version}" if summary.version is not None else (
        "no metadata.yaml")
    lines += [_line("Bag", summary.path), _line("Metadata", version),
              _line("Compression", summary.compression), _line("CRCs", summary.crcs),
              _line("Recovered", "yes" if summary.recovered else "no")]
    lines.append(_line("Run config", "" if summary.run_config is not None else "-"))
    if summary.run_config is not None:
        flat: list[tuple[str, str]] = []
        _flatten("", summary.run_config, flat)
        kw = max((len(k) for k, _ in flat), default=0)
        lines += [f"  {k:<{kw}} = {v}" for k, v in flat]
    from ros_fdsmc.bag.run_config import RUN_CONFIG_KEY

    other = {k: v for k, v in summary.custom_data.items() if k != RUN_CONFIG_KEY}
    if other:
        lines.append(_line("Custom data", ""))
        kw = max(len(k) for k in other)
        lines += [f"  {k:<{kw}} = {v}" for k, v in sorted(other.items())]
    if summary.warnings:
        lines.append(_line("Warnings", ""))
        lines += [f"  ! {w}" for w in summary.warnings]
    return "\n".join(line.rstrip() for line in lines)
