"""``$ROS_FDSMC_DOMAIN_ID`` (what ``make demo DOMAIN=N`` exports): the id of every run not
given one.

References: the allocator's contract (:func:`ros_fdsmc.launch.allocate_domain`): a requested
id is used even if another process holds it; ``--domain-id`` (an explicit request) wins.
"""

from __future__ import annotations

import pytest

from ros_fdsmc.errors import ParameterError
from ros_fdsmc.launch.domain import allocate_domain


def test_exported_id_is_used(domain_id, monkeypatch):
    """With the variable set to this test's id, an unrequested allocation returns it."""
    monkeypatch.setenv("ROS_FDSMC_DOMAIN_ID", str(domain_id))
    with allocate_domain() as lock:
        assert lock.domain_id == domain_id


def test_explicit_id_wins(domain_id, monkeypatch):
    """``allocate_domain(N)`` (``--domain-id N``) ignores the variable."""
    monkeypatch.setenv("ROS_FDSMC_DOMAIN_ID", "not read")
    with allocate_domain(domain_id) as lock:
        assert lock.domain_id == domain_id


@pytest.mark.parametrize("bad", ["abc", "102", "-1"])
def test_bad_value_is_one_line(bad, monkeypatch):
    """A value that is no id in 0..101: ParameterError naming the variable and its value."""
    monkeypatch.setenv("ROS_FDSMC_DOMAIN_ID", bad)
    with pytest.raises(ParameterError, match=rf"^\$ROS_FDSMC_DOMAIN_ID = '{bad}'; allowed: "
                                              r"an integer in 0\.\.101$"):
        allocate_domain()
