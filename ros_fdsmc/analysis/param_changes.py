"""The live gain changes a tuned graph run recorded, and the schedule that replays them.

The controller node publishes each applied change on ``/controller/param_changes``
(``data = [k, param_id, value]``, docs/protocol.md, *Live tuning*). :func:`read_changes` reads
them back from a bag; :func:`bag_schedule` writes them as the ``k,param,value`` CSV that
``ros-fdsmc simulate --schedule`` applies at the same samples, so the reference reproduces
the live-tuned run bit for bit (``ros-fdsmc bag schedule BAG --out FILE``).
"""

from __future__ import annotations

from pathlib import Path

from ros_fdsmc.control.tuning import parameter_name
from ros_fdsmc.sim.schedule import write_schedule

#: The change topic (``ros_fdsmc.protocol.topology.PARAM_CHANGES``).
CHANGES_TOPIC = "/controller/param_changes"


def read_changes(bag: str | Path) -> tuple[tuple[int, str, float], ...]:
    """``(k, name, value)`` of every recorded change, by sample (``()`` if none)."""
    from ros_fdsmc.bag import info, read_messages

    if CHANGES_TOPIC not in {t.name for t in info(bag).topics}:
        return ()
    rows = [(int(m.data[0]), parameter_name(float(m.data[1])), float(m.data[2]))
            for _topic, _typ, _stamp, m in read_messages(bag, [CHANGES_TOPIC])]
    return tuple(sorted(rows, key=lambda r: r[0]))


def bag_schedule(bag: str | Path, out: str | Path) -> tuple[Path, int]:
    """Write the schedule of ``bag``'s recorded changes to ``out`` (CSV); the path and the
    number of changes."""
    rows = read_changes(bag)
    return write_schedule(rows, out), len(rows)
