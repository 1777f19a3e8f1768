"""Starting, supervising and stopping a run's processes (no rclpy).

The supervisor polls the processes and the ``progress`` status file (written by the clock node,
or by the peer probe in a part without it): a process that exits non-zero stops the run
(:class:`~ros_fdsmc.errors.NodeDiedError`), so does a run without progress for
``stall_timeout`` s, and a split part first waits for its peers (``peers.json``).
"""

from __future__ import annotations

import ctypes
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

from ros_fdsmc.errors import GraphError, NodeDiedError, PeersMissingError
from ros_fdsmc.launch.external import stall_note
from ros_fdsmc.launch.liveliness import WATCH, notify_peers, peers_agreed, watch_error
from ros_fdsmc.launch.options import GraphOptions
from ros_fdsmc.protocol.status import read_progress, read_status, write_status
from ros_fdsmc.protocol.topology import RECORDER

#: Seconds a node gets to stop after SIGINT before it is killed.
STOP_GRACE_S = 3.0
#: Log lines shown of a node that died.
TAIL_LINES = 15
#: Process name (log, ``pids.json``) of the peer probe of a split run.
PROBE = "peers"


def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    try:
        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def start(commands: list[tuple[str, list[str]]], env: dict[str, str], workdir: Path,
          members: dict[str, tuple[str, ...]] | None = None) -> dict[str, subprocess.Popen]:
    """Start ``(name, command)`` processes, each logging to ``<workdir>/<name>.log``, in their
    own session and killed with the launcher; write ``pids.json``.

    ``members`` names the nodes of each container process: ``pids.json`` maps each of them
    to the container's pid too, and ``<node>.log`` links to the container's log.
    A process that fails to start stops the ones started before it.
    """
    procs: dict[str, subprocess.Popen] = {}
    try:
        for name, cmd in commands:
            (workdir / f"{name}.log").unlink(missing_ok=True)  # may be an earlier run's link
            with open(workdir / f"{name}.log", "wb") as log:
                procs[name] = subprocess.Popen(
                    cmd, env=env, stdin=subprocess.DEVNULL,
                    stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                    preexec_fn=_die_with_parent)
    except BaseException:
        stop(procs)
        raise
    pids = {n: p.pid for n, p in procs.items()}
    for proc, nodes in (members or {}).items():
        for node in nodes:
            pids.setdefault(node, pids[proc])
            link = workdir / f"{node}.log"
            link.unlink(missing_ok=True)
            link.symlink_to(f"{proc}.log")
    write_status(workdir / "pids.json", pids)
    return procs


def recorder_error(workdir: Path) -> GraphError | None:
    """The recorder's own reason for stopping (its status file: e.g. the device is full, the
    bag closed with what was written), as a one-line error; None if it gave none."""
    error = read_status(workdir / "recorder_status.json", {}).get("error")
    return GraphError(f"recording stopped: {error}") if error else None


def died(name: str, rc: int, workdir: Path, members: dict[str, tuple[str, ...]]
         ) -> GraphError:
    """The error of process ``name`` that exited with ``rc``; a container names the node
    that failed in it (its status file) or, killed, every node it ran; a recorder that
    stopped for a reason it gave (:func:`recorder_error`) says that reason in one line."""
    why = f"signal {-rc}" if rc < 0 else f"status {rc}"
    if name == RECORDER and (err := recorder_error(workdir)) is not None:
        return err
    if name not in members:
        return NodeDiedError(f"node {name!r} died ({why}); the other nodes were stopped",
                             name, tail(workdir / f"{name}.log"))
    failed = read_status(workdir / f"{name}_status.json", {}).get("failed")
    if failed:
        return NodeDiedError(f"node {failed!r} (in container {name!r}) failed ({why}); the "
                             "other nodes were stopped", failed, tail(workdir / f"{name}.log"))
    nodes = ", ".join(map(repr, members[name]))
    return NodeDiedError(f"container {name!r} of nodes {nodes} died ({why}); the other nodes "
                         "were stopped", members[name][0], tail(workdir / f"{name}.log"))


def _no_peers(opts: GraphOptions, workdir: Path, domain_id: int, remote: list[str]
              ) -> PeersMissingError:
    missing = read_status(workdir / "peers.json", {}).get("missing", remote)
    how = (f"discovery {opts.discovery}"
           + (f", static peers {','.join(opts.peers)}" if opts.peers else ""))
    hint = (" (LOCALHOST discovery finds other hosts only through --peers)"
            if opts.discovery == "localhost" and not opts.peers else "")
    return PeersMissingError(
        f"peers never appeared within {opts.peer_timeout:g} s: no node "
        f"{', '.join(m.replace('_', '-') for m in missing)} on ROS domain {domain_id} "
        f"({how}){hint}; start the other part(s) with the same --domain-id, scenario and "
        "discovery options, or raise --peer-timeout", list(missing))


def supervise(procs: dict[str, subprocess.Popen], n: int, workdir: Path, opts: GraphOptions,
               progress: Callable[[int, int], None] | None, *, domain_id: int = -1,
               remote: list[str] | None = None,
               members: dict[str, tuple[str, ...]] | None = None) -> None:
    """Poll the processes until every one but the recorder has exited 0.

    A split part first waits for its peers (the probe's ``peers.json``), for at most
    ``opts.peer_timeout`` s; the stall clock starts when they are there.
    """
    stall_timeout = opts.stall_timeout
    waiting = PROBE in procs
    last_k, last_change = -1, time.monotonic()
    done_at = None  # when every node had finished, if the peers' agreement was not yet seen
    node_procs = [nm for nm in procs if nm not in (RECORDER, WATCH, PROBE)]
    while True:
        nodes_running = probe_running = 0
        for name, p in procs.items():
            rc = p.poll()
            if rc is None:
                # a node process is done once every node in it wrote its record (its DDS
                # teardown may linger: seen once in a container after all its messages were
                # acknowledged); the probe once t_n was seen
                if name == PROBE:
                    probe_running = last_k < n
                elif name in node_procs:
                    nodes_running += not _recorded(name, workdir, members)
            elif name == WATCH:  # a peer differs, died or was lost (docs/multihost.md)
                err = watch_error(workdir, rc, tail(workdir / f"{name}.log"))
                stop(procs)
                raise err
            elif rc != 0 or name == RECORDER:
                why = f"signal {-rc}" if rc < 0 else f"status {rc}"
                notify_peers(procs, workdir, name, why)  # the other parts stop too
                stop(procs)
                raise died(name, rc, workdir, members or {})
        # the probe matters only while this part's nodes run (their finishing proves the peers
        # were there, even if the probe never discovered them: seen with static peers under
        # load), or in a part without nodes (a recorder alone)
        running = nodes_running + (probe_running and (nodes_running > 0 or not node_procs))
        now = time.monotonic()
        if not running:
            # a split part succeeds only once its watch saw every peer agree: a part can finish
            # before a differing peer's announcement has arrived (then the watch refuses)
            done_at = now if done_at is None else done_at
            if WATCH not in procs or peers_agreed(workdir, now - done_at):
                return
            if now - done_at > opts.peer_timeout:
                stop(procs)
                raise GraphError(f"this part finished, but its watch did not get every "
                                 f"peer part's announcement within {opts.peer_timeout:g} s, so "
                                 "their configuration is unconfirmed (see watch.log)")
            time.sleep(0.05)  # poll period of the supervisor, not a synchronisation
            continue
        if waiting:
            # Sim time running proves the peers are there, even before the probe has seen
            # every name (node-name discovery can lag behind the data's).
            if (read_status(workdir / "peers.json", {}).get("found")
                    or read_progress(workdir / "progress") >= 0):
                waiting, last_change = False, now
            elif now - last_change > opts.peer_timeout:
                err = _no_peers(opts, workdir, domain_id, remote or [])
                stop(procs)
                raise err
            time.sleep(0.05)  # poll period of the supervisor, not a synchronisation
            continue
        k = read_progress(workdir / "progress")
        if k > last_k:
            last_k, last_change = k, now
            if progress is not None:
                progress(k, n)
        elif now - last_change > stall_timeout:
            late = [nm for nm, p in procs.items() if p.poll() is None]
            stop(procs)
            raise GraphError(f"the graph made no progress for {stall_timeout:g} s (at sample "
                             f"{max(last_k, 0)} of {n}); still running: {', '.join(late)}"
                             + stall_note(opts.external))
        time.sleep(0.05)  # poll period of the supervisor, not a synchronisation


def _recorded(name: str, workdir: Path, members: dict[str, tuple[str, ...]] | None) -> bool:
    """Whether every graph node of process ``name`` has written its record (its part of the
    run is complete: :meth:`~ros_fdsmc.nodes.graph_node.GraphNode.finalize` writes it after
    every message it published was acknowledged)."""
    nodes = (members or {}).get(name, (name,))
    return all((workdir / f"{node}.npz").exists() for node in nodes)


def stop(procs: dict[str, subprocess.Popen]) -> None:
    """SIGINT every running node, wait up to :data:`STOP_GRACE_S`, then SIGKILL."""
    alive = [p for p in procs.values() if p.poll() is None]
    for p in alive:
        try:
            p.send_signal(signal.SIGINT)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + STOP_GRACE_S
    for p in alive:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def tail(path: Path, n: int = TAIL_LINES) -> str:
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return "(no log)"
    return "\n".join(lines[-n:]) or "(empty log)"
