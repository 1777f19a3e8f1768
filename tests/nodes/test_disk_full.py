"""A bag that fills its device: one line naming the bag and the device, the bag closed with
metadata of what was written, exit 1, no traceback (``run`` and ``record``).

Reference: the bag itself (``verify``: every CRC and count consistent, the count equal to
the number the message gives) on a 3 MiB tmpfs, which a 30 s recorded run (≈ 9 MB) fills.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from ros_fdsmc.bag.info import info
from ros_fdsmc.bag.verify import verify

pytestmark = pytest.mark.graph


@pytest.fixture
def tiny(tmp_path):
    """A 3 MiB tmpfs (needs root: mount)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mnt = tmp_path / "tiny"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mnt)]).returncode:
        pytest.skip("mount -t tmpfs failed (no CAP_SYS_ADMIN in this container)")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def _check(stderr: str, bag, prefix: str) -> None:
    assert "Traceback" not in stderr, stderr
    lines = [ln for ln in stderr.splitlines() if ln.startswith(prefix)]
    assert len(lines) == 1, stderr
    m = re.search(r"no space left on tmpfs \(tmpfs\) mounted at (\S+): bag (\S+) closed with "
                  r"the (\d+) messages written", lines[0])
    assert m, lines[0]
    assert m.group(1) == str(bag.parent) and m.group(2) == str(bag)
    assert (bag / "metadata.yaml").is_file()
    assert not (bag / ".space_reserve").exists()
    report = verify(bag)
    assert report.ok, report.problems
    summary = info(bag)
    assert not summary.recovered
    assert summary.message_count == int(m.group(3)) > 1000


def test_run_on_a_full_device(tiny, domain_id):
    """``run --duration 30 --bag`` on 3 MiB: exit 1, one line, the bag closed and sound."""
    bag = tiny / "bag"
    proc = subprocess.run(
        [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", "30",
         "--bag", str(bag), "--domain-id", str(domain_id)],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr
    _check(proc.stderr, bag, "ros-fdsmc run: error: recording stopped: ")


def test_record_on_a_full_device(tiny, domain_id, tmp_path):
    """``record --all`` of a running graph into 3 MiB: exit 1, one line, the bag closed."""
    bag = tiny / "bag"
    graph = subprocess.Popen(
        [sys.executable, "-m", "ros_fdsmc", "run", "--quiet", "--duration", "60",
         "--domain-id", str(domain_id)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        cwd=tmp_path)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "ros_fdsmc", "record", "--all", "--bag", str(bag),
             "--duration", "120", "--domain-id", str(domain_id)],
            capture_output=True, text=True, timeout=300)
    finally:
        graph.terminate()
        try:
            graph.wait(timeout=30)
        except subprocess.TimeoutExpired:
            graph.kill()
    assert proc.returncode == 1, proc.stderr
    _check(proc.stderr, bag, "record: error: ")
