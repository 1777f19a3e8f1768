"""The lockstep protocol (``ros_fdsmc.protocol.lockstep``) without DDS.

Every expectation is the protocol as ``docs/graph.md`` states it (exact integers, no tolerance):
reordered, duplicated and missing indices are rejected without moving the expectation; a
simulator advances only with its torque and within the window; ``/clock`` visits exactly the
multiples of the stride and the last sample, whatever order its sources report in.
"""

from __future__ import annotations

import itertools

import pytest

from ros_fdsmc.errors import ParameterError
from ros_fdsmc.protocol.lockstep import (
    AckTracker,
    AdvanceGate,
    ClockMerger,
    NextIndex,
    RejectedMessage,
    history_depth,
    relay_lookahead,
    relay_target,
    validate_stride,
)


def test_next_index_rejects_duplicates_gaps_and_reordering():
    """0, 1 accepted; a duplicate 1, a gap 3 and an old 0 are rejected and leave 2 expected."""
    idx = NextIndex("sample")
    idx.take(0)
    idx.take(1)
    for bad in (1, 3, 0, -1):
        with pytest.raises(RejectedMessage, match=f"sample {bad}, expected 2"):
            idx.take(bad)
    assert idx.next == 2
    idx.take(2)
    assert idx.next == 3


def test_relay_zero_history_and_restamping():
    """Depth d pre-publishes 0..d-1 (never past n) and re-stamps k as k + d up to n."""
    assert list(relay_lookahead(3, 10)) == [0, 1, 2]
    assert list(relay_lookahead(5, 2)) == [0, 1, 2]
    assert list(relay_lookahead(0, 10)) == []
    assert relay_target(4, 3, 10) == 7
    assert relay_target(7, 3, 10) == 10
    assert relay_target(8, 3, 10) is None


def test_advance_gate_needs_torque_and_window():
    """Window 2: k -> k+1 needs ack >= k - 1; the torque of n ends the run without a step."""
    gate = AdvanceGate(n=4, window=2)
    assert gate.pop() is None  # no torque yet
    for tau in range(5):
        gate.push((float(tau), 0.0))
    assert gate.pop() == (0, (0.0, 0.0))  # 0 + 1 - 2 = -1 <= ack -1
    assert gate.pop() is None  # step 1 -> 2 needs ack >= 0
    assert gate.acknowledge(0) and not gate.acknowledge(0)  # monotone: a repeat is no news
    assert gate.pop() == (1, (1.0, 0.0))
    assert gate.pop() is None  # the window edge: step 2 -> 3 needs ack >= 1
    gate.acknowledge(5)
    assert [gate.pop() for _ in range(3)] == [(2, (2.0, 0.0)), (3, (3.0, 0.0)),
                                              (4, (4.0, 0.0))]
    assert gate.finished and gate.k == 4
    gate.push((9.0, 9.0))
    assert gate.pop() is None  # nothing after the last sample


def test_clock_merger_visits_stride_multiples_and_last_in_any_order():
    """Stride 4, n = 10: /clock is 0, 4, 8, 10 for every interleaving of two robots."""
    for order in itertools.permutations(["m"] * 3 + ["s"] * 3):
        merger = ClockMerger(n=10, stride=4, sources=["m", "s"])
        prog = {"m": -1, "s": -1}
        out = []
        for src in order:
            prog[src] = min(prog[src] + 4, 10)
            if merger.update(src, prog[src]):
                out += list(merger.due())
        merger.update("m", 10)
        merger.update("s", 10)
        out += list(merger.due())
        assert out == [0, 4, 8, 10], order
        assert merger.finished


def test_clock_merger_waits_for_the_slowest_and_ignores_old_acks():
    """The acknowledgement source holds /clock back; a lower ack is no news."""
    merger = ClockMerger(n=20, stride=5, sources=["master", "/recorder/ack"])
    assert merger.update("master", 12) and list(merger.due()) == []
    assert merger.update("/recorder/ack", 7) and list(merger.due()) == [0, 5]
    assert not merger.update("/recorder/ack", 6)
    assert merger.update("/recorder/ack", 20) and list(merger.due()) == [10]
    merger.update("master", 20)
    assert list(merger.due()) == [15, 20]


def test_stride_must_fit_the_window():
    """1 <= stride <= window, else a one-line ParameterError naming the parameter."""
    validate_stride(64, 64)
    for bad in (0, 65, True):
        with pytest.raises(ParameterError, match="`--clock-stride`"):
            validate_stride(bad, 64, "--clock-stride")


def test_ack_tracker_handshake_then_newest_minimum():
    """No ack before every topic has a message and all is matched; then first stamps, then the
    smallest newest stamp, each only when it grows."""
    ack = AckTracker(["/a", "/b"])
    first = {"/a": 0, "/b": 0}
    assert ack.next_ack({"/a": 50, "/b": -1}, first, lambda: True) is None
    assert ack.next_ack({"/a": 50, "/b": 30}, first, lambda: False) is None
    assert ack.next_ack({"/a": 50, "/b": 30}, first, lambda: True) == 0 and ack.behind
    assert ack.next_ack({"/a": 50, "/b": 30}, first, lambda: False) == 30 and not ack.behind
    assert ack.next_ack({"/a": 60, "/b": 30}, first, lambda: False) is None
    assert ack.next_ack({"/a": 60, "/b": 40, "/c": -1}, first, lambda: False) == 40


def test_history_depth_is_the_documented_formula():
    """window + 2 d + 9 (msgs_config/topics.yaml: 64 + 2*15 + 9 = 103)."""
    assert history_depth(64, 15) == 103
    assert history_depth(1, 0) == 10


def test_next_index_tells_a_conflicting_repeat_from_a_replay():
    """Reference: the index rules of docs/protocol.md. A repeat of one of the last ``keep``
    accepted indices with the same values is out of sequence (a replay, harmless); with other
    values it is a conflict (two publishers: the accepted one may be forged); the
    expectation is unchanged by either."""
    from ros_fdsmc.protocol.lockstep import ConflictingSample, NextIndex, OutOfSequence
    from ros_fdsmc.protocol.rejections import untrusted

    s = NextIndex(keep=3)
    for k in range(5):
        s.take(k, (float(k), -float(k)))
    with pytest.raises(OutOfSequence) as replay:
        s.take(3, (3.0, -3.0))
    assert not isinstance(replay.value, ConflictingSample)
    with pytest.raises(ConflictingSample):
        s.take(4, (1e3, -1e3))
    with pytest.raises(OutOfSequence) as old:  # beyond the kept values: only out of sequence
        s.take(1, (1e3, -1e3))
    assert not isinstance(old.value, ConflictingSample)
    assert s.next == 5
    logs = {"relay_slave": {"/slave/tau_cmd": {"counts": {"conflicting": 1},
                                                "publishers": ["/controller", "/flood"]}}}
    why = untrusted(logs)
    assert "'relay_slave'" in why and "/slave/tau_cmd" in why and "/flood" in why
    assert untrusted({"relay_slave": {"/slave/tau_cmd": {"counts": {"malformed": 9}}}}) is None
