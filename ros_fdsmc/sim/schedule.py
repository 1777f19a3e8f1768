"""Gain-change schedules: the reference simulation's side of live tuning.

A schedule is a list of changes ``(sample, parameter, value)``; the changes of sample ``k``
are applied together just before the controller steps sample ``k`` (the sample boundary the
graph's controller node uses for a live ``ros2 param set``, :mod:`ros_fdsmc.control.tuning`).

File formats (``ros-fdsmc simulate --schedule FILE``; docs/protocol.md, *Live tuning*):

CSV
    A header ``k,param,value`` or ``t,param,value`` (``t`` in s, a whole number of control
    periods), one change per row. Values written by :func:`write_schedule` are ``repr``
    floats, so they read back bit for bit.
YAML (``.yaml``/``.yml``)
    ``changes: [{k: 1200, param: lam, value: 0.3}, {t: 2.5, param: K_p, value: 40.0}]``
    (or the list alone).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from ros_fdsmc.core.validate import whole_periods
from ros_fdsmc.errors import ParameterError, ParameterFileError
from ros_fdsmc.sim.scenario import Scenario


@dataclass(frozen=True)
class Change:
    """One gain change: ``param`` becomes ``value`` from sample ``k`` on."""

    k: int
    param: str
    value: float


@dataclass(frozen=True)
class Schedule:
    """Changes in file order, stable-sorted by sample index."""

    changes: tuple[Change, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.changes)

    def by_sample(self) -> dict[int, dict[str, float]]:
        """``{k: {param: value}}`` (a later row of the same ``k`` and name wins)."""
        out: dict[int, dict[str, float]] = {}
        for c in self.changes:
            out.setdefault(c.k, {})[c.param] = c.value
        return out

    def rows(self) -> tuple[tuple[int, str, float], ...]:
        """``(k, param, value)`` per change."""
        return tuple((c.k, c.param, c.value) for c in self.changes)


def _row(scenario: Scenario, where: str, row: dict) -> Change:
    """One raw row (``k`` or ``t``, ``param``, ``value``) as a Change."""
    if not isinstance(row, dict):
        raise ParameterFileError(f"{where}: a change must be a mapping with k|t, param, value")
    if ("k" in row) == ("t" in row):
        raise ParameterFileError(f"{where}: give exactly one of `k` (sample) or `t` (s)")
    try:
        if "k" in row:
            kf = float(row["k"])
            if kf != int(kf):
                raise ValueError
            k = int(kf)
        else:
            k = whole_periods("t", float(row["t"]), scenario.control_period, minimum=0)
        value = float(row["value"])
    except (TypeError, ValueError, KeyError) as exc:
        raise ParameterFileError(f"{where}: `k`/`t` and `value` must be numbers ({exc})"
                                 ) from None
    except ParameterError as exc:
        raise ParameterFileError(f"{where}: {exc}") from None
    if not 0 <= k <= scenario.n_steps:
        raise ParameterFileError(f"{where}: `k` = {k}; allowed: 0 .. {scenario.n_steps} "
                                 "(the run's samples)")
    return Change(k, str(row.get("param", "")), value)


def _raw_rows(path: Path) -> list[tuple[str, dict]]:
    text = path.read_text()
    if path.suffix in (".yaml", ".yml"):
        import yaml

        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ParameterFileError(f"schedule {path}: not valid YAML: "
                                     f"{str(exc).splitlines()[0]}") from None
        if isinstance(doc, dict):
            doc = doc.get("changes")
        if not isinstance(doc, list):
            raise ParameterFileError(f"schedule {path}: expected a list `changes:` of "
                                     "{k|t, param, value}")
        return [(f"schedule {path} change {i + 1}", r) for i, r in enumerate(doc)]
    reader = csv.DictReader(text.splitlines())
    cols = set(reader.fieldnames or ())
    if not ({"param", "value"} <= cols and ("k" in cols) != ("t" in cols)):
        raise ParameterFileError(f"schedule {path}: CSV header {sorted(cols)}; allowed: "
                                 "k,param,value or t,param,value")
    return [(f"schedule {path} line {i + 2}", {c: v for c, v in r.items() if c in cols})
            for i, r in enumerate(reader)]


def load_schedule(path: str | Path, scenario: Scenario) -> Schedule:
    """Read and validate a schedule for ``scenario`` (each change applied in a dry run of a
    controller's tuning, so a value the live node would refuse is refused here).

    Raises
    ------
    ParameterFileError
        One line naming the file, the row, the parameter and what is allowed.
    """
    from ros_fdsmc.control.tuning import Tuner
    from ros_fdsmc.sim.controllers import make_controller

    path = Path(path)
    if not path.is_file():
        raise ParameterFileError(f"`--schedule` = {str(path)!r}: no such file")
    if scenario.slave is None:
        raise ParameterFileError(f"`--schedule` = {str(path)!r}: scenario "
                                 f"{scenario.name!r} has no slave controller to tune")
    rows = sorted(((_row(scenario, where, r), where) for where, r in _raw_rows(path)),
                  key=lambda cw: cw[0].k)
    tuner = Tuner(make_controller(scenario, keep_history=True))
    for c, where in rows:  # in the order the run applies them
        try:
            tuner.accept({c.param: c.value})
        except ParameterError as exc:
            raise ParameterFileError(f"{where}: {exc}") from None
    return Schedule(tuple(c for c, _ in rows))


def write_schedule(rows, path: str | Path) -> Path:
    """Write ``(k, param, value)`` rows as a ``k,param,value`` CSV (``repr`` floats)."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["k", "param", "value"])
        for k, name, value in rows:
            w.writerow([int(k), name, repr(float(value))])
    return path
