"""Worker processes that die with the process that started them (no rclpy, no numpy).

A process that starts workers sets :data:`PARENT_ENV` to its own pid in their environment
(:func:`parent_env`); a worker calls :func:`die_with_parent` as early as it can — the package's
``__init__`` does, so a ``spawn`` worker is covered from its first import, long before the
heavy ones. The kernel then SIGKILLs the worker when its parent dies (``PR_SET_PDEATHSIG``),
and a worker whose parent is already gone exits at once. The multiprocessing resource
tracker exits by itself once its last client (parent and workers) is gone.
"""

from __future__ import annotations

import os
import signal

#: Environment variable holding the pid a worker must die with.
PARENT_ENV = "ROS_FDSMC_DIE_WITH"


def die_with_parent() -> None:
    """``PR_SET_PDEATHSIG(SIGKILL)`` if :data:`PARENT_ENV` names this process's parent; exit
    at once if the parent is gone already (nothing where ``prctl`` does not exist)."""
    want = os.environ.get(PARENT_ENV, "")
    if not want.isdigit():
        return
    if os.getppid() != int(want):
        if os.getppid() == 1 or not _alive(int(want)):
            os._exit(1)  # orphaned while starting
        return  # a grandchild (not ours to bind)
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != int(want):  # the parent died between the check and the call
        os._exit(1)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def parent_env() -> dict[str, str]:
    """``{PARENT_ENV: this pid}``, to put into the workers' environment."""
    return {PARENT_ENV: str(os.getpid())}
