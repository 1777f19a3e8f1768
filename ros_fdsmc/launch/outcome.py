"""The outcome of a run: the nodes' records (``<workdir>/<node>.npz``) and :class:`GraphRun`."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ros_fdsmc.errors import GraphError
from ros_fdsmc.protocol.assemble import assemble
from ros_fdsmc.protocol.status import read_status
from ros_fdsmc.protocol.topology import nodes_for
from ros_fdsmc.sim.result import SimResult
from ros_fdsmc.sim.scenario import Scenario


@dataclass
class GraphRun:
    """Outcome of :func:`run_graph`.

    Attributes
    ----------
    result : SimResult
        The trajectories, in the reference simulation's format.
    step_wall_s : float
        Wall seconds from ``/clock = t_0`` to ``/clock = t_n`` (start-up excluded).
    messages : int
        Messages published by all nodes.
    domain_id : int
        The domain the run used.
    rejected : dict
        Rejected messages per node.
    rejections : dict
        Per node (the recorder included), its rejections per topic and reason and the
        topic's publishers (:meth:`ros_fdsmc.protocol.rejections.RejectionLog.as_dict`).
    bag : Path or None
        The bag the run was recorded into.
    bag_counts : dict
        Messages recorded per topic (each equals what its node published).
    records : dict
        The records (``.npz`` contents) of the nodes run here, by node name.
    part : tuple of str
        The graph nodes this launcher ran (all of them unless the run was split).
    """

    result: SimResult | None
    step_wall_s: float
    messages: int
    domain_id: int
    rejected: dict[str, int] = field(default_factory=dict)
    rejections: dict[str, dict] = field(default_factory=dict)
    bag: Path | None = None
    bag_counts: dict[str, int] = field(default_factory=dict)
    records: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    part: tuple[str, ...] = ()
    duration: float = float("nan")

    @property
    def rtf(self) -> float:
        """Real-time factor: sim seconds per wall second over the stepping phase (NaN when
        the stepping phase was not timed: a split part's probe saw at most one ``/clock``)."""
        return self.duration / self.step_wall_s if self.step_wall_s > 0 else float("nan")


def read_records(workdir: str | Path, names: list[str]) -> dict[str, dict[str, np.ndarray]]:
    """The records (``<workdir>/<node>.npz``) of ``names``, e.g. to :func:`assemble` the
    parts of a split run (each part's ``--log-dir``).

    Raises
    ------
    GraphError
        A node left no record.
    """
    records = {}
    for name in names:
        path = Path(workdir) / f"{name}.npz"
        if not path.is_file():
            raise GraphError(f"node {name!r} finished without writing its record {path}")
        with np.load(path) as z:
            records[name] = {k: z[k] for k in z.files}
    return records


def collect(sc: Scenario, workdir: Path, names: list[str], domain_id: int) -> GraphRun:
    records = read_records(workdir, names)
    messages = sum(int(r["n_published"]) for r in records.values())
    rejected = {name: int(r["rejected"]) for name, r in records.items()}
    rejections = {name: json.loads(str(r["rejections"])) for name, r in records.items()
                  if "rejections" in r}
    if "clock" in records:
        clock = records["clock"]
        wall = float(clock["wall_last"]) - float(clock["wall_first"])
    else:  # the probe followed /clock (wall times on this host)
        st = read_status(workdir / "peers.json", {})
        first, last = st.get("wall_first"), st.get("wall_last")  # None: /clock never seen
        wall = np.nan if first is None or last is None else float(last) - float(first)
        # the probe may discover /clock late: scale its wall span to the whole run
        seen_s = (st.get("ns_last", 0) - st.get("ns_first", 0)) * 1e-9
        wall = wall * float(sc.duration) / seen_s if seen_s > 0 else np.nan
    whole = all(spec.name in records for spec in nodes_for(sc))
    return GraphRun(result=assemble(sc, records) if whole else None, step_wall_s=wall,
                    messages=messages, domain_id=domain_id, rejected=rejected,
                    rejections={n: r for n, r in rejections.items() if r},
                    records=records, part=tuple(names), duration=float(sc.duration))
