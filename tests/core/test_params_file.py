"""ROS 2 parameter files: layout, wildcard merging, errors."""

import pytest

from ros_fdsmc.core.params_file import ParamSet, read_param_file
from ros_fdsmc.errors import ParameterError, ParameterFileError
from ros_fdsmc.sim import build_scenario


def test_wildcard_then_node_block(tmp_path):
    """`/**` applies to every node; the node's own block (with or without '/') wins."""
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    a: 1\n    b: 2\n"
                 "/slave:\n  ros__parameters:\n    b: 3\n    nested: {x: 4}\n")
    ps = ParamSet()
    ps.merge_file(f)
    assert ps.for_node("slave") == {"a": 1, "b": 3, "nested.x": 4}
    assert ps.for_node("master") == {"a": 1, "b": 2}


def test_defaults_give_the_papers_scenario():
    """default.yaml holds the paper's numbers: L = 5 ms / 15 ms, K_p = K_d = 4, h = 1 ms."""
    sc = build_scenario("sync-nominal")
    assert (sc.master.delay_steps, sc.slave.delay_steps) == (5, 15)
    assert (sc.master_pd.K_p, sc.master_pd.K_d) == (4.0, 4.0)
    assert sc.control_period == 0.001
    assert build_scenario("sync-uncertain").slave.params.l1 == 0.15


def test_user_file_overrides(tmp_path):
    """A --params file overrides the defaults per node."""
    f = tmp_path / "u.yaml"
    f.write_text("slave:\n  ros__parameters:\n    m2: 2.0\nrelay_slave:\n"
                 "  ros__parameters:\n    dead_time: 0.010\n")
    sc = build_scenario("sync-nominal", param_files=[f])
    assert sc.slave.params.m2 == 2.0 and sc.slave.delay_steps == 10


@pytest.mark.parametrize("text,match", [
    ("a: [1, 2\n", "not valid YAML at line"),
    ("- 1\n- 2\n", "must map node names"),
    ("slave:\n  params: {}\n", "no 'ros__parameters'"),
])
def test_malformed_files(tmp_path, text, match):
    """Malformed files raise ParameterFileError with the file name and the problem."""
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ParameterFileError, match=match):
        read_param_file(f)


def test_bad_values_name_parameter_and_range(tmp_path):
    """A non-positive mass or a dead time off the 1 ms grid raises ParameterError (exactly:
    it is a value error, not a malformed file) naming the parameter and the allowed range."""
    f = tmp_path / "u.yaml"
    f.write_text("slave:\n  ros__parameters:\n    m1: -1\n")
    with pytest.raises(ParameterError, match=r"slave: `m1` = -1 must be") as exc:
        build_scenario("sync-nominal", param_files=[f])
    assert type(exc.value) is ParameterError
    assert str(exc.value) == "slave: `m1` = -1 must be a finite number > 0"
    f.write_text("relay_slave:\n  ros__parameters:\n    dead_time: 0.0155\n")
    with pytest.raises(ParameterError, match=r"`relay_slave.dead_time` = 0.0155 s must be a whole"
                       ) as exc:
        build_scenario("sync-nominal", param_files=[f])
    assert type(exc.value) is ParameterError
    assert str(exc.value) == ("`relay_slave.dead_time` = 0.0155 s must be a whole number >= 0 "
                              "of control periods of 0.001 s")
