"""ROS domain ids: one allocator for the launcher, the bench and the tests (no rclpy).

A run holds ``<tmp>/ros_fdsmc-domain-<id>.lock`` (``flock``) for its ``ROS_DOMAIN_ID`` while it
runs, so two runs on one machine — two launchers, a bench beside a test session, two test
sessions — never share a domain. A requested id that another process holds is used unlocked
(the user knows best); an allocated one is always the first free id from a per-process offset.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

from ros_fdsmc.errors import GraphError, ParameterError
from ros_fdsmc.launch.options import MAX_DOMAIN_ID


def lock_path(domain_id: int) -> Path:
    """The lock file of ``domain_id``."""
    return Path(tempfile.gettempdir()) / f"ros_fdsmc-domain-{domain_id}.lock"


class DomainLock:
    """Holds the lock file of a ``ROS_DOMAIN_ID`` (:func:`lock_path`) until :meth:`release`.

    Parameters
    ----------
    requested : int, optional
        This id, locked if it is free and used unlocked if not; by default the first free id
        of ``1 .. 101``, starting at an offset of the process id.

    Raises
    ------
    GraphError
        Every id is locked by other runs.
    """

    def __init__(self, requested: int | None = None) -> None:
        self._fh: IO | None = None
        base = os.getpid() % MAX_DOMAIN_ID
        candidates = ([requested] if requested is not None else
                      [1 + (base + i) % MAX_DOMAIN_ID for i in range(MAX_DOMAIN_ID)])
        for dom in candidates:
            fh = open(lock_path(dom), "a+")
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                if requested is not None:  # explicit: the user knows best, run unlocked
                    self.domain_id = dom
                    return
                continue
            self._fh, self.domain_id = fh, dom
            return
        raise GraphError("no free ROS domain id in 1..101 (all locked by other runs)")

    @property
    def locked(self) -> bool:
        """Whether this object holds the lock."""
        return self._fh is not None

    def release(self) -> None:
        """Release the lock (idempotent)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> DomainLock:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.release()


#: An exported id for every run that is not given one (``make demo DOMAIN=N`` sets it).
DOMAIN_ENV = "ROS_FDSMC_DOMAIN_ID"


def allocate_domain(requested: int | None = None) -> DomainLock:
    """A held :class:`DomainLock` (the one allocator of launcher, bench and tests).

    ``ROS_DOMAIN_ID`` in the environment is *not* a request: every caller gets its own id.
    ``$ROS_FDSMC_DOMAIN_ID`` is: the id of every run not given one (``--domain-id`` wins).

    Raises
    ------
    ParameterError
        ``$ROS_FDSMC_DOMAIN_ID`` is not an integer in 0..101.
    """
    if requested is None and os.environ.get(DOMAIN_ENV, "").strip():
        text = os.environ[DOMAIN_ENV].strip()
        if not (text.isdigit() and 0 <= int(text) <= MAX_DOMAIN_ID):
            raise ParameterError(f"${DOMAIN_ENV} = {text!r}; allowed: an integer in "
                                 f"0..{MAX_DOMAIN_ID}")
        requested = int(text)
    return DomainLock(requested)
