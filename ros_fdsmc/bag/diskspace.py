"""Room to close a bag on a full device: a space reserve, free space, and the device's name.

A bag that fills its device must still be closed (summary, footer, ``metadata.yaml``), which
needs a few hundred kB. :class:`SpaceReserve` holds that room from the start: a file in the bag
directory of :data:`RESERVE_BYTES` allocated blocks (``posix_fallocate``). Before each chunk
the MCAP writer asks :func:`free_bytes`; when the chunk would not fit with the margin, it
releases the reserve, writes that last chunk into the freed room, and the bag is closed
(:class:`~ros_fdsmc.errors.DiskFullError`, whose message names the bag and
:func:`device_of`).
"""

from __future__ import annotations

import os
from pathlib import Path

#: Name of the reserve file inside the bag directory (removed when the bag closes).
RESERVE_NAME = ".space_reserve"
#: Bytes the summary, footer and metadata.yaml may need at most (the graph's bags: < 64 kB).
CLOSE_MARGIN = 256 * 1024


class SpaceReserve:
    """``size`` bytes allocated in ``directory`` until :meth:`release`.

    On a file system without ``posix_fallocate`` (or too full already) the reserve is empty
    (``size`` 0) and the writer only has the margin check.
    """

    def __init__(self, directory: Path, size: int) -> None:
        self.path = Path(directory) / RESERVE_NAME
        self.size = 0
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_WRONLY | os.O_TRUNC, 0o600)
        except OSError:
            return
        try:
            os.posix_fallocate(fd, 0, size)
            self.size = size
        except OSError:
            pass
        finally:
            os.close(fd)

    def release(self) -> int:
        """Delete the reserve; the bytes it freed."""
        freed, self.size = self.size, 0
        self.path.unlink(missing_ok=True)
        return freed


def free_bytes(path: str | Path) -> int:
    """Bytes an unprivileged writer may still use on the device of ``path``."""
    st = os.statvfs(path)
    return st.f_bavail * st.f_frsize


def device_of(path: str | Path) -> str:
    """``'DEVICE mounted at MOUNTPOINT'`` of ``path`` (from ``/proc/self/mounts``)."""
    p = Path(path).absolute()
    while not os.path.ismount(p) and p != p.parent:
        p = p.parent
    device = "?"
    try:
        for line in Path("/proc/self/mounts").read_text().splitlines():
            fields = line.split()
            if len(fields) > 2 and fields[1] == str(p):
                device = f"{fields[0]} ({fields[2]})"
    except OSError:
        pass
    return f"{device} mounted at {p}"
