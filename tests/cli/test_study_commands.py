"""``ros-fdsmc lyapunov`` and ``ros-fdsmc reproduce --demo``: the success paths."""

import json
import math
import subprocess
import sys

import pytest


def _cli(*args: str, cwd=None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ros_fdsmc", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


@pytest.mark.slow
def test_lyapunov_cli_equals_the_library(tmp_path):
    """Reference: ``max_lyapunov_delay`` with the same settings in this process (seeded, so
    the same floats): --json prints one list with one object per L whose exponent, standard
    error and per-seed exponents are equal, per_sample = exponent × 0.05 s, and the signs are
    the chaos study's (negative at 5 ms, period 1; positive at 15 ms, chaotic). The text form
    prints one line per L. Short runs (2 s after a 1 s transient, 2 seeds): values differ from
    the long-run ones, which the chaos-study tests pin."""
    from ros_fdsmc.analysis.delay_lyapunov import max_lyapunov_delay

    args = ("--L", "0.005", "0.015", "--duration", "2", "--transient", "1", "--seeds", "2",
            "--quiet")
    r = _cli("lyapunov", *args, "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert [row["L"] for row in rows] == [0.005, 0.015]
    for row in rows:
        ref = max_lyapunov_delay(row["L"], duration=2.0, transient=1.0, seeds=2)
        assert row["exponent_per_s"] == ref.exponent
        assert row["stderr_per_s"] == ref.stderr
        assert row["exponents_per_s"] == list(ref.exponents)
        assert row["per_sample"] == pytest.approx(ref.exponent * 0.05, rel=1e-15)
        assert (row["duration"], row["transient"], row["seeds"]) == (2.0, 1.0, 2)
        assert math.isfinite(row["exponent_per_s"])
    assert rows[0]["exponent_per_s"] < 0 < rows[1]["exponent_per_s"]
    text = _cli("lyapunov", *args, cwd=tmp_path)
    assert text.returncode == 0, text.stderr
    lines = text.stdout.strip().splitlines()
    assert len(lines) == 2, text.stdout
    for line, row, ms in zip(lines, rows, (5, 15), strict=True):
        assert line.startswith(f"L = {ms} ms: lambda = {row['exponent_per_s']:+.4f} "
                               f"+- {row['stderr_per_s']:.4f} 1/s (2 seeds, 2 s)"), line
        assert line.endswith(f"per 0.05 s sample: {row['per_sample']:+.4f}"), line
    assert not any(tmp_path.iterdir())  # it writes nothing
