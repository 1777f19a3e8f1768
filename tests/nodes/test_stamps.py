"""The one ``data[0]`` parser of ``ros_fdsmc.bag.stamps`` against rosbags' CDR serializer.

Reference: ``rosbags`` serialises ``std_msgs/Float64MultiArray`` in both byte orders with 0..3
layout dimensions and labels of every padding length; the parser must find ``data[0]`` at
exactly the value written (doubles are copied, so equality is exact).
"""

from __future__ import annotations

import numpy as np
import pytest

from ros_fdsmc.bag.stamps import data0, data0_offset, stamp_from_data0, stamp_from_index
from ros_fdsmc.bag.writer import jazzy_typestore


def _array(ts, labels, data, little=True) -> bytes:
    dim = ts.types["std_msgs/msg/MultiArrayDimension"]
    layout = ts.types["std_msgs/msg/MultiArrayLayout"](
        dim=[dim(label=lb, size=len(data), stride=len(data)) for lb in labels], data_offset=0)
    msg = ts.types["std_msgs/msg/Float64MultiArray"](layout=layout,
                                                     data=np.asarray(data, dtype=float))
    raw = ts.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray", little_endian=little)
    return bytes(raw)


@pytest.mark.parametrize("little", [True, False])
@pytest.mark.parametrize("labels", [[], ["k"], ["k,tau1,tau2"], ["ab", "abc", "abcdefg"]])
def test_data0_matches_rosbags_in_both_byte_orders(little, labels):
    """data[0] read back exactly; the index policy gives round(k) * h_ns twice (cache path)."""
    ts = jazzy_typestore()
    raw = _array(ts, labels, [42.0, 1.5, -2.5], little)
    assert data0_offset(raw)[0] == ("<" if little else ">")
    assert data0(raw) == 42.0
    assert stamp_from_data0(raw) == 42_000_000_000
    stamp = stamp_from_index(5_000_000)
    assert stamp(raw) == stamp(raw) == 210_000_000


def test_empty_short_and_negative_arrays_have_no_stamp():
    """No data, a truncated buffer, a negative or NaN data[0]: None (receive time is used)."""
    ts = jazzy_typestore()
    empty = _array(ts, ["k"], [])
    full = _array(ts, ["k"], [3.0])
    assert data0_offset(empty) is None and data0(full[:-4]) is None and data0(b"\x00\x01") is None
    assert stamp_from_data0(_array(ts, ["k"], [-1.0])) is None
    assert stamp_from_index(1)(_array(ts, ["k"], [float("nan")])) is None
    assert stamp_from_index(1)(empty) is None
