"""What an atlas computes: the grid, its rows and chunks, and each row's scenario.

Rows are numbered in the order controller, grid cell (the axes' Cartesian product, the last
axis fastest), Monte-Carlo sample. Sample ``s`` has seed ``seed + s`` in every cell (common
random numbers: the same ``xi`` of the uncertainty model and the same noise stream across the
map, so neighbouring cells differ by the axis, not by the draw). Chunks are runs of ``chunk``
consecutive rows of one controller; the chunking is part of the spec, so an interrupted and
resumed atlas, or one run on another engine, computes the same chunks.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property

from ros_fdsmc.atlas.axes import AXES
from ros_fdsmc.atlas.delay_axes import check_delay_axes, relay_params, row_delay
from ros_fdsmc.control.afdsmc import AFDSMCConfig
from ros_fdsmc.control.fdsmc import FDSMCConfig
from ros_fdsmc.control.smc import SMCConfig
from ros_fdsmc.core.validate import choice, positive, positive_int, whole_periods
from ros_fdsmc.errors import ParameterError
from ros_fdsmc.sim.batch_loop import Member
from ros_fdsmc.sim.controllers import controller_config, resolved_config
from ros_fdsmc.sim.noise import NODE as NOISE_NODE
from ros_fdsmc.sim.noise import NoiseSpec
from ros_fdsmc.sim.result import RMSE_WINDOWS
from ros_fdsmc.sim.scenario import Scenario, build_scenario
from ros_fdsmc.sim.uncertainty import draw_xi, scaled

#: Controllers the batched simulator runs.
ATLAS_CONTROLLERS = ("fdsmc", "dsmc", "smc-bl", "pd", "afdsmc")
#: Metric columns of a 20 s atlas, in order (:func:`metric_columns` names them by the run).
METRICS = tuple(f"rmse_link{j}_{t0:g}_{t1:g}" for t0, t1 in reversed(RMSE_WINDOWS)
                for j in (1, 2)) + ("tv_per_s", "max_error", "class", "diverged",
                                    "diverged_at_s")


#: Columns of an atlas with the adaptive FDSMC: its estimates at the end of the run (NaN for
#: the other controllers and for diverged runs). ``param_error``: largest relative error of
#: the model it uses, over the five base parameters ``(J1, J2, beta, D1, D2)`` of the row's
#: slave; ``dead_time_hat``: the dead time it identified (s); ``dead_time_error``: that minus
#: the relay's dead time (s; under jitter, the centre of the delay range).
ESTIMATE_COLUMNS = ("param_error", "dead_time_hat", "dead_time_error")


def metric_columns(duration: float, controllers: tuple[str, ...] = ()) -> tuple[str, ...]:
    """Metric columns of an atlas of ``duration`` s runs: the RMSE windows named by the run
    (:func:`~ros_fdsmc.atlas.classes.window_columns`), then :data:`METRICS`' others, then
    :data:`ESTIMATE_COLUMNS` when ``controllers`` holds ``afdsmc``."""
    from ros_fdsmc.atlas.classes import window_columns

    extra = ESTIMATE_COLUMNS if "afdsmc" in controllers else ()
    return window_columns(duration) + METRICS[4:] + extra


#: Bounds of the automatic chunk size (batched runs per work unit). The batched loop's cost
#: per scenario-step falls with the batch (numpy call overhead shared): 20 s FDSMC runs,
#: one core, about 4 runs/s at B = 64, 20 at 512 and 25 at 1024, little more beyond.
AUTO_CHUNK_MIN, AUTO_CHUNK_MAX = 64, 1024


def auto_chunk(n_rows: int, workers: int) -> int:
    """The default chunk: the rows spread evenly over ``workers``, within
    [:data:`AUTO_CHUNK_MIN`, :data:`AUTO_CHUNK_MAX`] (each worker gets about one large batch,
    so none idles while the batches stay in the fast range)."""
    per_worker = -(-n_rows // max(workers, 1))
    return min(max(per_worker, AUTO_CHUNK_MIN), AUTO_CHUNK_MAX)


@dataclass(frozen=True)
class AtlasSpec:
    """Everything an atlas depends on (stored as ``atlas.json`` next to the table).

    Parameters
    ----------
    axes : dict of name -> tuple of float
    samples : int
        Monte-Carlo draws per cell.
    controllers : tuple of str
    scenario : {'sync-nominal', 'sync-uncertain'}
        Base scenario (its slave is the centre of the uncertainty box).
    duration : float
        Simulated time (s).
    seed : int
        Seed of sample 0.
    chunk : int
        Rows per work unit.
    """

    axes: dict = field(default_factory=dict)
    samples: int = 1
    controllers: tuple = ("fdsmc",)
    scenario: str = "sync-nominal"
    duration: float = 20.0
    seed: int = 0
    chunk: int = 64

    def __post_init__(self) -> None:
        object.__setattr__(self, "axes", {k: tuple(float(v) for v in vs)
                                          for k, vs in self.axes.items()})
        object.__setattr__(self, "controllers", tuple(self.controllers))
        positive_int("samples", self.samples)
        positive_int("chunk", self.chunk)
        positive("duration", self.duration)
        choice("scenario", self.scenario, ("sync-nominal", "sync-uncertain"))
        if not self.controllers:
            raise ParameterError("`--controllers` is empty; allowed: " + ",".join(
                ATLAS_CONTROLLERS))
        for c in self.controllers:
            choice("--controllers", c, ATLAS_CONTROLLERS)
        for name in self.axes:
            if name not in AXES:
                raise ParameterError(f"axis {name!r} is unknown")
        h = self.base.control_period
        for name in ("dead_time", "assumed_dead_time"):
            for v in self.axes.get(name, ()):
                whole_periods(f"--axis {name}", v, h, minimum=0)
        check_delay_axes(self.axes, self.base.slave.dead_time, h)
        if "afdsmc" in self.controllers:
            for name in ("dead_time", "assumed_dead_time"):
                if any(round(v / h) == 0 for v in self.axes.get(name, ())):
                    raise ParameterError(f"--axis {name} = 0 with --controllers afdsmc: the "
                                         "batched afdsmc identifies the dead time from a start "
                                         f"guess of at least one period ({name} >= {h!r} s)")

    def to_json(self) -> str:
        """The spec as JSON (``from_json`` reads it back)."""
        d = asdict(self)
        d["axes"] = {k: list(v) for k, v in self.axes.items()}
        return json.dumps(d, indent=1)

    @classmethod
    def from_json(cls, text: str) -> AtlasSpec:
        """Read :meth:`to_json`."""
        return cls(**json.loads(text))

    @cached_property
    def base(self) -> Scenario:
        """The base scenario (controller block filled per row)."""
        return build_scenario(self.scenario, duration=self.duration)

    @cached_property
    def cells(self) -> list[dict]:
        """The grid cells, each ``{axis: value}``."""
        names = list(self.axes)
        grid = itertools.product(*self.axes.values())
        return [dict(zip(names, vals, strict=True)) for vals in grid]

    @property
    def n_rows(self) -> int:
        """Number of runs."""
        return len(self.controllers) * len(self.cells) * self.samples

    def row(self, r: int) -> dict:
        """``{'row', 'controller', 'sample', 'seed', axis...}`` of row ``r``."""
        if not 0 <= r < self.n_rows:
            raise ParameterError(f"row {r} outside [0, {self.n_rows - 1}]")
        per_ctrl = len(self.cells) * self.samples
        c, rest = divmod(r, per_ctrl)
        cell, s = divmod(rest, self.samples)
        return {"row": r, "controller": self.controllers[c], "sample": s,
                "seed": self.seed + s, **self.cells[cell]}

    @cached_property
    def chunks(self) -> list[tuple[int, int]]:
        """``(first_row, stop_row)`` of every chunk."""
        per_ctrl = len(self.cells) * self.samples
        out = []
        for c in range(len(self.controllers)):
            lo, hi = c * per_ctrl, (c + 1) * per_ctrl
            out += [(a, min(a + self.chunk, hi)) for a in range(lo, hi, self.chunk)]
        return out


def _overrides(kind: str, row: dict) -> dict:
    """Controller-block parameters of a row (the axes that are this controller's gains)."""
    if kind == "pd":
        return {}
    fields = (AFDSMCConfig if kind == "afdsmc" else FDSMCConfig
              if kind in ("fdsmc", "dsmc", "paper") else SMCConfig).__dataclass_fields__
    return {k: row[k] for k in row if k in fields and k in AXES
            and AXES[k].group not in ("uncertain-delay", "noise")}


def row_scenario(spec: AtlasSpec, row: dict) -> tuple[Scenario, NoiseSpec]:
    """The loop scenario of a row (what ``ros-fdsmc simulate`` with its parameter file runs)."""
    base = spec.base
    kind = row["controller"]
    u = row.get("uncertainty", 0.0)
    slave = scaled(base.slave.params, u, draw_xi(row["seed"])) if u else base.slave.params
    h = base.control_period
    d = (whole_periods("dead_time", row["dead_time"], h) if "dead_time" in row
         else base.slave.delay_steps)
    model, d, told = row_delay(row, d, h)  # atlas/delay_axes.py
    ctrl = controller_config(kind)
    ctrl["params"] = _overrides(kind, row)
    if told and kind in ("fdsmc", "dsmc"):
        ctrl["params"].update(told)
    relay = replace(base.slave, params=slave, dead_time=d * h, delay_steps=d)
    if model is not None:
        relay = replace(relay, delay=model)
    sc = replace(base, slave=relay, controller=ctrl)
    noise = NoiseSpec(row.get("noise_theta", 0.0), row.get("noise_dtheta", 0.0),
                      seed=row["seed"])
    return sc, noise


def row_member(spec: AtlasSpec, row: dict) -> Member:
    """The batched simulator's member of a row."""
    sc, noise = row_scenario(spec, row)
    return Member(sc.slave.params, sc.slave.delay_steps, resolved_config(sc), noise,
                  delay=sc.slave_delay)


def row_param_file(spec: AtlasSpec, row: dict) -> dict:
    """The ROS 2 parameter-file content reproducing a row on top of the base scenario."""
    sc, noise = row_scenario(spec, row)
    h = sc.control_period
    out = {"slave": {"ros__parameters": dict(sc.slave.params.as_dict())},
           "relay_slave": {"ros__parameters": {"dead_time": sc.slave.dead_time}}}
    if any(k in row for k in ("delay_min", "delay_max", "delay_loss", "delay_jitter")):
        out["relay_slave"]["ros__parameters"].update(relay_params(sc.slave.delay, h))
    if sc.controller["params"]:
        out["controller"] = {"ros__parameters": dict(sc.controller["params"])}
    if noise.active:
        out[NOISE_NODE] = {"ros__parameters": {"theta": noise.theta, "dtheta": noise.dtheta,
                                               "seed": noise.seed}}
    return out
