"""``--controller-module PATH:CLASS``: a user's controller class in the reference and the graph.

References: the example class ``launch_scripts/my_pd_controller.py:MyPD`` does the built-in
``pd``'s arithmetic in the same order on the same doubles, so ``simulate`` with it equals
``simulate --controller pd`` exactly (difference 0.0, compared with ``array_equal``); the graph
runs the same class in its controller node, so ``run`` equals ``simulate`` with the module
exactly (the graph ≡ reference rule), diagnostics (the class's tracking errors) included.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
MODULE = f"{ROOT / 'launch_scripts' / 'my_pd_controller.py'}:MyPD"


def cli(*args: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd, env=env)


def test_simulate_module_equals_builtin_pd(tmp_path):
    """The example class in the reference equals the built-in pd bit for bit (theta, dtheta,
    applied and commanded torques of both robots); its diagnostics are the tracking errors
    ``theta_d - theta_s`` (checked against the reference at each t)."""
    for name, extra in (("m", ("--controller-module", MODULE)), ("p", ("--controller", "pd"))):
        r = cli("simulate", "--quiet", "--duration", "2", "--out", str(tmp_path / f"{name}.npz"),
                *extra)
        assert r.returncode == 0, r.stderr
    with np.load(tmp_path / "m.npz") as m, np.load(tmp_path / "p.npz") as p:
        floats = [k for k in p.files if p[k].dtype.kind == "f"]
        assert len(floats) >= 17
        for k in floats:
            assert np.array_equal(m[k], p[k]), k
        qd = (np.pi / 4) * np.sin(0.5 * np.pi * m["t"])
        assert np.allclose(m["e2"], qd - m["slave_theta2"], rtol=0, atol=1e-15)


@pytest.mark.parametrize(("spec", "needle"), [
    ("nowhere.py:MyPD", "no Python file"),
    (f"{MODULE.rpartition(':')[0]}:Nope", "defines no class 'Nope'"),
    (MODULE.rpartition(":")[0], "must be PATH:CLASS"),
    (f"{Path(__file__)}:cli", "defines no class 'cli'"),
])
def test_bad_module_is_a_usage_error(tmp_path, spec, needle):
    """Bad PATH/CLASS: one line naming `--controller-module`, exit 2 (simulate and run)."""
    for cmd in (("simulate",), ("run", "--no-bag")):
        r = cli(*cmd, "--quiet", "--duration", "0.1", "--controller-module", spec, cwd=tmp_path)
        assert r.returncode == 2, (cmd, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "`--controller-module`" in lines[0] and needle in lines[0]


def test_class_without_step_and_failing_import(tmp_path):
    """A class without ``step`` and a file that raises on import: exit 2, one line."""
    (tmp_path / "bad.py").write_text("class NoStep:\n    pass\n")
    (tmp_path / "boom.py").write_text("raise RuntimeError('boom')\n")
    for spec, needle in ((f"{tmp_path / 'bad.py'}:NoStep", "has no method step"),
                         (f"{tmp_path / 'boom.py'}:X", "RuntimeError: boom")):
        r = cli("simulate", "--quiet", "--duration", "0.1", "--controller-module", spec)
        assert r.returncode == 2 and needle in r.stderr, r.stderr


@pytest.mark.graph
@pytest.mark.slow
def test_graph_runs_the_same_class(tmp_path):
    """``run --controller-module`` equals ``simulate --controller-module`` bit for bit, the
    diagnostics columns included; the bag's run config names the class."""
    pytest.importorskip("rclpy")
    from ros_fdsmc.bag.reader import info

    g, s = tmp_path / "g.npz", tmp_path / "s.npz"
    r = cli("run", "--quiet", "--duration", "1", "--controller-module", MODULE, "--bag",
            str(tmp_path / "bag"), "--out", str(g), timeout=300)
    assert r.returncode == 0, r.stderr
    assert " 0 rejected" in r.stdout and "(all published)" in r.stdout
    r = cli("simulate", "--quiet", "--duration", "1", "--controller-module", MODULE,
            "--out", str(s))
    assert r.returncode == 0, r.stderr
    with np.load(g) as a, np.load(s) as b:
        assert sorted(a.files) == sorted(b.files) and "e1" in a.files
        for k in b.files:
            if b[k].dtype.kind == "f":
                assert np.array_equal(a[k], b[k]), k
    ctrl = info(tmp_path / "bag").run_config["controller"]
    assert ctrl["type"] == "module" and ctrl["module"] == MODULE
