"""The supervisor's end of a split part, with plain processes (no DDS: what is tested is the
rule over exit statuses and status files, ``ros_fdsmc.launch.supervise``)."""

import subprocess
import sys
import time

import pytest

from ros_fdsmc.errors import PeersMissingError
from ros_fdsmc.launch.options import GraphOptions
from ros_fdsmc.launch.supervise import PROBE, stop, supervise


def _procs(**cmds):
    return {name: subprocess.Popen(cmd) for name, cmd in cmds.items()}


def test_part_ends_when_its_nodes_finished_though_the_probe_saw_nothing(tmp_path):
    """Every node process of the part exited 0 (or is alive with its record written): the
    part is done although its probe never saw the peers nor /clock (static peers under load,
    a fresh-clone run); it returns at once instead of waiting out --peer-timeout."""
    procs = _procs(**{PROBE: ["sleep", "60"], "slave": [sys.executable, "-c", "pass"],
                      "slave_side": ["sleep", "60"]})
    (tmp_path / "relay_slave.npz").write_bytes(b"record")
    try:
        t0 = time.monotonic()
        supervise(procs, 1000, tmp_path, GraphOptions(duration=1.0, peer_timeout=20.0), None,
                  remote=["clock"], members={"slave_side": ("relay_slave",)})
        assert time.monotonic() - t0 < 5.0
    finally:
        stop(procs)


def test_part_without_nodes_still_waits_for_its_peers(tmp_path):
    """A part of the recorder alone has no node process to finish: its probe decides, and a
    probe that never finds the peers ends it with PeersMissingError after --peer-timeout."""
    procs = _procs(**{PROBE: ["sleep", "60"]})
    try:
        t0 = time.monotonic()
        with pytest.raises(PeersMissingError, match="peers never appeared within 1 s"):
            supervise(procs, 1000, tmp_path, GraphOptions(duration=1.0, peer_timeout=1.0),
                      None, remote=["clock"])
        assert time.monotonic() - t0 >= 1.0
    finally:
        stop(procs)
