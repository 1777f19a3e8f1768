"""A slave controller that is late now and then (a test helper for ``--controller-module``).

``launch_scripts/my_pd_controller.py:MyPD``, except that at every :data:`EVERY`-th step it
sleeps :data:`SLEEP_S` (longer than the control period) before answering: in a wall-clock run
its ticks after that start late (deadline misses) while the graph goes on.
"""

import importlib.util
import time
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "launch_scripts" / "my_pd_controller.py"
_spec = importlib.util.spec_from_file_location("my_pd_controller", EXAMPLE)
_example = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_example)

#: A late step every EVERY steps, SLEEP_S long (s).
EVERY = 400
SLEEP_S = 0.006


class LatePD(_example.MyPD):
    """MyPD with a :data:`SLEEP_S` sleep at steps ``EVERY, 2 EVERY, ...``."""

    def step(self, k, t, master, slave):
        """MyPD's command, late at every :data:`EVERY`-th step."""
        if k and k % EVERY == 0:
            time.sleep(SLEEP_S)
        return super().step(k, t, master, slave)
