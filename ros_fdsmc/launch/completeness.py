"""The end of a recorded run: has the recorder written everything, and did it close the bag?

No rclpy: the recorder's ``recorder_status.json`` (counts and newest stamps per topic) is
compared with what the nodes published (their records), then the recorder gets SIGINT.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import numpy as np

from ros_fdsmc.errors import GraphError, NodeDiedError
from ros_fdsmc.launch.options import Part
from ros_fdsmc.launch.supervise import recorder_error, tail
from ros_fdsmc.protocol.lockstep import period_ns
from ros_fdsmc.protocol.status import read_int_map
from ros_fdsmc.protocol.topology import (
    PARAM_CHANGES,
    RECORDER,
    event_topics,
    published_topics,
    recorded_per_node,
    shortfall,
)
from ros_fdsmc.sim.scenario import Scenario

#: Wall seconds the recorder gets to close the bag after SIGINT at the end of a run.
RECORDER_CLOSE_S = 30.0


def _expected_counts(sc: Scenario, workdir: Path, local: tuple[str, ...], wall: bool = False
                     ) -> dict[str, tuple[int, list[str]]]:
    """Messages per node that the bag must hold: a local node's own count (its record); a
    node of another part publishes ``n + 1`` samples on each of its streams (every stream
    carries each ``k = 0 .. n`` once, the relays' zeros included), and ``/clock``, whose
    count depends on wall timing, is complete when its newest stamp is ``t_n`` (``-1``).
    In the wall-clock mode a relay of another part releases as many commands as arrived in
    time (lost, late or held at the end: not ``n + 1``); its count cannot be known here and
    is not checked (its schedule in the bag lists each command it released)."""
    expected = {}
    for node, topics in published_topics(sc).items():
        names = [t for t, _ in topics]
        if wall and node not in local and node.startswith("relay_"):
            continue
        if node in local:
            with np.load(workdir / f"{node}.npz") as z:
                expected[node] = (int(z["n_published"]), names)
        else:
            expected[node] = (-1 if node == "clock" else (sc.n_steps + 1) * len(names), names)
    if event_topics(sc) and "controller" in local:  # live gain changes: as many as applied
        with np.load(workdir / "controller.npz") as z:
            n = len(z["param_changes"]) if "param_changes" in z.files else 0
        expected[PARAM_CHANGES] = (n, [PARAM_CHANGES])
    return expected


def finish_recording(procs: dict[str, subprocess.Popen], sc: Scenario, workdir: Path,
                      stall_timeout: float, part: Part | None = None,
                      wall: bool = False) -> dict[str, int]:
    """Every node has finished: wait until the recorder has written all they published,
    then SIGINT it (it closes the bag); returns the recorded counts per topic.

    Raises
    ------
    GraphError
        The recorder stopped making progress short of the published counts, or did not
        close the bag cleanly.
    """
    local = part.local if part is not None else tuple(published_topics(sc))
    expected = _expected_counts(sc, workdir, local, wall)
    t_n = sc.n_steps * period_ns(sc.control_period)
    rec, status_path = procs.get(RECORDER), workdir / "recorder_status.json"
    last, last_change, counts = -1, time.monotonic(), {}

    def complete(n: int, ts: list[str]) -> bool:
        if n < 0:
            return read_int_map(status_path, "newest_ns").get("/clock", -1) >= t_n
        return sum(counts.get(t, 0) for t in ts) >= n

    if rec is None:  # it ran in the graph's container, which closed the bag before exiting 0
        counts = read_int_map(status_path, "counts")
        _check_counts(expected, counts)
        return counts
    while True:
        counts = read_int_map(status_path, "counts")
        if all(complete(n, ts) for n, ts in expected.values()):
            break
        total, now = sum(counts.values()), time.monotonic()
        if rec.poll() is not None:
            if (err := recorder_error(workdir)) is not None:
                raise err
            raise NodeDiedError(f"node {RECORDER!r} died (status {rec.returncode}) before "
                                "recording the end of the run", RECORDER,
                                tail(workdir / f"{RECORDER}.log"))
        if total > last:
            last, last_change = total, now
        elif now - last_change > stall_timeout:
            raise GraphError("the recorder lost messages: recorded/published per node "
                             f"{shortfall(expected, counts)}" + _rejected_note(status_path))
        time.sleep(0.02)  # poll period of the supervisor, not a synchronisation
    rec.send_signal(signal.SIGINT)
    try:
        rc = rec.wait(timeout=RECORDER_CLOSE_S)
    except subprocess.TimeoutExpired:
        rec.kill()
        rec.wait()
        raise GraphError(f"the recorder did not close the bag within {RECORDER_CLOSE_S:g} s; "
                         "it was killed (the bag is recoverable: ros-fdsmc bag info)") from None
    if rc != 0:
        if (err := recorder_error(workdir)) is not None:
            raise err
        raise NodeDiedError(f"node {RECORDER!r} exited with status {rc} closing the bag",
                            RECORDER, tail(workdir / f"{RECORDER}.log"))
    _check_counts(expected, counts)
    return counts


def _rejected_note(status_path: Path) -> str:
    """What the recorder refused, when that explains a shortfall (e.g. a robot that diverged
    publishes non-finite samples, which the recorder's validation rejects as malformed)."""
    from ros_fdsmc.protocol.status import read_status

    status = read_status(status_path, {})
    rej = status.get("rejections") if isinstance(status, dict) else None
    if not rej:
        return ""
    parts = [f"{topic}: " + ", ".join(f"{n} {why}" for why, n in v.get("counts", {}).items())
             for topic, v in rej.items()]
    return ("; the recorder rejected " + "; ".join(parts)
            + " (malformed includes non-finite values: did a robot diverge?)")


def _check_counts(expected: dict[str, tuple[int, list[str]]], counts: dict[str, int]) -> None:
    """Raise GraphError unless the bag holds exactly what each node published."""
    for n, (got, want) in recorded_per_node(expected, counts).items():
        if want >= 0 and got != want:
            raise GraphError(f"node {n!r} published {want} messages, the bag has {got}")
