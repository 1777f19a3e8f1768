"""Bad options of ``simulate`` and ``run`` are refused before any work: exit 2, one line on
stderr naming the parameter, its value and what is allowed, never a traceback.

References: the documented ranges (docs/semantics.md: delay bounds >= 0, ``-1`` = the dead
time only inside parameter files; a trace only with ``delay_model trace``), the machine's
``MemAvailable`` for the memory estimates of :mod:`ros_fdsmc.core.budget`, and the
controller interface of docs/controller.md (``step`` returns 2 torques).
"""

from __future__ import annotations

import pytest

from ros_fdsmc.cli import main


def one_line(capsys, argv: list[str]) -> str:
    """Run ``ros-fdsmc ARGV`` in this process; assert exit 2 and one stderr line; return it."""
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, (code, err)
    assert "Traceback" not in err[0]
    return err[0]


SHORT = ["--quiet", "--duration", "0.05"]


@pytest.mark.parametrize("cmd", [["simulate"], ["run", "--no-bag"]])
@pytest.mark.parametrize(("args", "needle"), [
    (["--delay-model", "uniform", "--delay-min", "-0.05", "--delay-max", "-0.02"],
     "`--delay-min` = -0.05 must be a finite number >= 0"),
    (["--delay-model", "uniform", "--delay-min", "0.01", "--delay-max", "-1"],
     "`--delay-max` = -1.0 must be a finite number >= 0"),
    (["--delay-model", "uniform", "--delay-trace", "t.csv"],
     "`relay_slave.delay_trace` = 't.csv' is read only by delay_model trace, not by "
     "`relay_slave.delay_model` = 'uniform'"),
    (["--out", "/nonexistent/dir/x.csv"],
     "`--out` = '/nonexistent/dir/x.csv': directory '/nonexistent/dir' does not exist"),
])
def test_bad_delay_and_out_options(capsys, tmp_path, monkeypatch, cmd, args, needle):
    """Refused before the run (in ``run``: before any process starts, nothing is written)."""
    monkeypatch.chdir(tmp_path)
    line = one_line(capsys, [*cmd, *SHORT, *args])
    assert needle in line, line
    assert not any(tmp_path.iterdir())


def test_negative_bound_in_a_parameter_file(capsys, tmp_path):
    """In a file only -1 means "the dead time"; another negative bound is refused."""
    f = tmp_path / "p.yaml"
    f.write_text("relay_slave:\n  ros__parameters:\n    delay_model: uniform\n"
                 "    delay_min: -0.05\n")
    line = one_line(capsys, ["simulate", *SHORT, "--params", str(f)])
    assert "`relay_slave.delay_min` = -0.05 s must be a delay >= 0 s" in line
    f.write_text("relay_slave:\n  ros__parameters:\n    delay_model: uniform\n"
                 "    delay_min: -1.0\n    delay_max: 0.02\n")
    assert main(["simulate", *SHORT, "--params", str(f), "--json"]) == 0
    out = capsys.readouterr().out
    assert '"delay_min": 0.015' in out and '"delay_max": 0.02' in out


def test_out_directory_and_unwritable(capsys, tmp_path):
    """``--out`` naming a directory, or in a directory this user cannot write: refused."""
    d = tmp_path / "d.csv"
    d.mkdir()
    assert "is a directory" in one_line(capsys, ["simulate", *SHORT, "--out", str(d)])
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        import os
        if os.access(ro, os.W_OK):  # root writes anywhere
            pytest.skip("this user can write into a read-only directory")
        assert "not writable" in one_line(capsys, ["simulate", *SHORT, "--out",
                                                   str(ro / "x.csv")])
    finally:
        ro.chmod(0o700)


@pytest.mark.parametrize(("argv", "needle"), [
    (["simulate", "--L", "1e9"], "`L` = 1000000000.0 s: the reference run (20001 samples) "
                                 "needs at least 8 TB of memory"),
    (["simulate", "--scenario", "chaos", "--L", "1e9"], "`L` = 1000000000.0 s"),
    (["simulate", "--duration", "1e9"], "`duration` = 1000000000.0 s: the reference run "
                                        "(1000000000001 samples) needs at least"),
    (["run", "--no-bag", "--L", "1e9"], "would need a history depth of 2000000000073 "
                                        "messages; allowed: at most 2147483647"),
    (["run", "--no-bag", "--duration", "1e9"], "`duration` = 1000000000.0 s: the graph"),
])
def test_runs_the_machine_cannot_hold(capsys, tmp_path, monkeypatch, argv, needle):
    """Memory estimates (bytes per sample x samples, delay-line slots) beyond MemAvailable,
    a DDS depth beyond int32: one line with the estimate and what this machine has."""
    monkeypatch.chdir(tmp_path)
    line = one_line(capsys, [*argv, "--quiet"])
    assert needle in line, line
    if "memory" in line:
        assert "available; allowed:" in line


@pytest.mark.parametrize("cmd", [["simulate"], ["run", "--no-bag"]])
def test_substeps_beyond_a_day(capsys, tmp_path, cmd):
    """``substeps: 1e9``: at least 1 us per RK4 step x 1e9 x 20001 samples > 86400 s."""
    f = tmp_path / "p.yaml"
    f.write_text("slave:\n  ros__parameters:\n    substeps: 1000000000\n")
    line = one_line(capsys, [*cmd, "--quiet", "--params", str(f)])
    assert "`slave.substeps` = 1000000000:" in line and "allowed: an estimate up to 86400" \
        in line, line


def test_budget_lets_ordinary_runs_through():
    """The default scenario, an hour of it, and a 1 s dead time pass both checks (a bound
    that refused them would be a defect); MemAvailable is read from /proc/meminfo."""
    from ros_fdsmc.core import budget
    from ros_fdsmc.protocol.lockstep import history_depth
    from ros_fdsmc.sim import build_scenario

    assert budget.available_memory() > 2**20
    for sc in (build_scenario(), build_scenario(duration=3600.0),
               build_scenario("chaos", L=1.0)):
        budget.check_simulate(sc)
        budget.check_graph(sc, history_depth(100, budget.max_delay_steps(sc)))


BAD_CONTROLLERS = '''
class Raises:
    def __init__(self, **kw): pass
    def step(self, k, t, m, s):
        if k == 3:
            raise RuntimeError("boom")
        return (0.0, 0.0)
class Shape:
    def __init__(self, **kw): pass
    def step(self, k, t, m, s): return (0.0, 0.0, 0.0)
class Nothing:
    def __init__(self, **kw): pass
    def step(self, k, t, m, s): return None
class Strings:
    def __init__(self, **kw): pass
    def step(self, k, t, m, s): return ("a", "b")
class Infinite:
    def __init__(self, **kw): pass
    def step(self, k, t, m, s): return (float("inf"), 0.0)
class Diag:
    diagnostic_labels = ("e1",)
    def __init__(self, **kw): self.diagnostics = ()
    def step(self, k, t, m, s): return (0.0, 0.0)
'''


@pytest.mark.parametrize(("cls", "needle"), [
    ("Raises", "Raises.step at sample 3 (t = 0.003 s) raised RuntimeError: boom"),
    ("Shape", "Shape.step at sample 0 (t = 0.0 s) returned (0.0, 0.0, 0.0); allowed: 2 real"),
    ("Nothing", "Nothing.step at sample 0 (t = 0.0 s) returned None; allowed: 2 real"),
    ("Strings", "Strings.step at sample 0 (t = 0.0 s) returned ('a', 'b'); allowed: 2 real"),
    ("Infinite", "Infinite.step at sample 0 (t = 0.0 s) returned (inf, 0.0); allowed: 2 "
                 "finite"),
    ("Diag", "Diag.step at sample 0 (t = 0.0 s) left diagnostics (); allowed: 1 numbers"),
])
def test_faulty_user_controller(capsys, tmp_path, cls, needle):
    """``simulate``: one line naming the option, the class, the sample and the fault."""
    (tmp_path / "bad.py").write_text(BAD_CONTROLLERS)
    line = one_line(capsys, ["simulate", *SHORT, "--controller-module",
                             f"{tmp_path / 'bad.py'}:{cls}"])
    assert line.startswith("ros-fdsmc simulate: error: `--controller-module` = ")
    assert needle in line, line


def test_graph_node_calls_the_same_check(tmp_path):
    """The controller the graph's node builds (make_controller) is the checked one: its
    step raises the same ParameterError, so ``run`` names the class and sample too."""
    from ros_fdsmc.errors import ParameterError
    from ros_fdsmc.sim import build_scenario
    from ros_fdsmc.sim.controllers import controller_config, make_controller

    (tmp_path / "bad.py").write_text(BAD_CONTROLLERS)
    sc = build_scenario(duration=0.01, controller=controller_config(
        "pd", module=f"{tmp_path / 'bad.py'}:Nothing"))
    ctrl = make_controller(sc)
    with pytest.raises(ParameterError, match=r"Nothing.step at sample 7 \(t = 0.007 s\) "
                                             "returned None"):
        ctrl.step(7, 0.007, (0.0,) * 6, (0.0,) * 6)


def test_atlas_replay_is_not_checked_for_a_file_out(capsys):
    """``atlas replay`` shares the scenario options but its parent's ``--out`` is the atlas
    directory: the file check of simulate/run's ``--out`` must not apply to it."""
    assert main(["atlas", "replay", "--duration", "0.05", "--controller", "pd"]) == 0
    assert capsys.readouterr().out.strip().startswith("{")
