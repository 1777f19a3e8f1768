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


def test_part_rtf_from_the_probe_span_scaled_to_the_run(tmp_path):
    """A part without the clock times its run from the probe's /clock span: a probe that
    discovered /clock at t = 0.5 s of a 2 s run and saw 1.5 s of sim time in 0.5 s of wall
    time gives RTF 3 (not 4); one that saw a single /clock gives an unknown RTF (NaN), never a
    division by zero (seen in a fresh-clone run)."""
    import json
    import math

    from ros_fdsmc.launch.outcome import collect

    sc = GraphOptions(duration=2.0).build_scenario()
    status = tmp_path / "peers.json"
    status.write_text(json.dumps({"found": True, "wall_first": 10.0, "wall_last": 10.5,
                                  "ns_first": 500_000_000, "ns_last": 2_000_000_000}))
    assert collect(sc, tmp_path, [], 0).rtf == pytest.approx(3.0, rel=1e-12)
    status.write_text(json.dumps({"found": True, "wall_first": 10.0, "wall_last": 10.0,
                                  "ns_first": 2_000_000_000, "ns_last": 2_000_000_000}))
    assert math.isnan(collect(sc, tmp_path, [], 0).rtf)
    status.write_text(json.dumps({"found": True, "wall_first": None, "wall_last": None}))
    assert math.isnan(collect(sc, tmp_path, [], 0).rtf)
