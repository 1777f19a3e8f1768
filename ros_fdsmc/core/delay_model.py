"""Uncertain delay: per-command delays and losses, and the newest-arrival rule (docs/semantics.md).

Each command ``j`` (sent at sample ``j``) gets a delay ``d_j`` in whole control periods,
``d_min <= d_j <= d_max``, or is lost. At sample ``k`` the actuator applies the newest command
that has arrived, the largest ``j`` with ``j + d_j <= k`` among the commands not lost; it holds
the last applied torque otherwise, and ``tau = 0`` before the first arrival.

:class:`DelayModel` is the validated model (``fixed``, ``uniform``, ``trace``, plus a loss
probability); :meth:`DelayModel.realize` draws the delays and losses of commands ``0..n`` by the
fixed randomness convention::

    rng = numpy.random.default_rng(seed)
    delays = rng.integers(d_min, d_max, endpoint=True, size=n + 1)   # periods
    lost = rng.random(n + 1) < loss

(``fixed`` and ``uniform`` both make these two calls, so a batched version can reproduce any
run; ``trace`` replaces ``delays`` and ORs its own losses into ``lost``).

:class:`NewestArrival` applies the rule incrementally, the way a relay node sees it: push
command ``j`` and get back the applied torques of the samples now decided. Sample ``k`` is
decided once every command that could still arrive by ``k`` is known, i.e. commands
``0..k - d_min`` (look-ahead ``d_min``); :meth:`NewestArrival.initial` gives the ``d_min``
samples decided before any command.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ros_fdsmc.core.validate import choice, whole_periods
from ros_fdsmc.errors import ParameterError

DELAY_MODELS = ("fixed", "uniform", "trace")
#: Column header of a trace file (delay in s per command; ``lost``, ``nan`` or empty = lost).
TRACE_HEADER = "delay_s"
_LOST_WORDS = {"", "lost", "nan"}
#: ``delay_min`` / ``delay_max`` value meaning "the relay's ``dead_time``" (a ROS parameter
#: needs a typed default); any other negative bound is refused.
UNSET = -1.0


@dataclass(frozen=True)
class DelayModel:
    """A validated delay model of one relay (delays in control periods).

    Parameters
    ----------
    kind : {'fixed', 'uniform', 'trace'}
    d_min, d_max : int
        Bounds of ``d_j`` (periods); equal for ``fixed``; the trace's range for ``trace``.
    loss : float
        Probability in [0, 1) that a command is lost (seeded).
    seed : int
        Seed of ``numpy.random.default_rng``.
    trace : bytes or tuple of int, optional
        ``trace`` only: per-command delays (periods), ``-1`` = lost, as the bytes of an int64
        array (8 bytes a command, hashable) or a tuple; repeated cyclically when the run has
        more commands.
    trace_path : str
        The trace file (for the record).
    """

    kind: str = "fixed"
    d_min: int = 0
    d_max: int = 0
    loss: float = 0.0
    seed: int = 0
    trace: bytes | tuple[int, ...] | None = None
    trace_path: str = ""

    @property
    def is_fixed(self) -> bool:
        """True when every command arrives after exactly ``d_min`` periods (today's relay)."""
        return self.kind == "fixed" and self.loss == 0.0

    def realize(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Delays (periods, int64) and losses (bool) of commands ``0..n`` (module docstring)."""
        rng = np.random.default_rng(self.seed)
        if self.kind == "trace":
            assert self.trace is not None
            t = self.trace
            head = (np.frombuffer(t, dtype=np.int64, count=min(n + 1, len(t) // 8))
                    if isinstance(t, bytes) else np.asarray(t[: n + 1], dtype=np.int64))
            tr = np.resize(head, n + 1)
            delays = np.where(tr < 0, self.d_min, tr)
            lost = (tr < 0) | (rng.random(n + 1) < self.loss)
            return delays, lost
        delays = rng.integers(self.d_min, self.d_max, endpoint=True, size=n + 1)
        lost = rng.random(n + 1) < self.loss
        return delays.astype(np.int64), lost

    def to_dict(self, h: float) -> dict:
        """JSON-able record (seconds, as the parameters are given)."""
        return {"delay_model": self.kind, "delay_min": self.d_min * h,
                "delay_max": self.d_max * h, "delay_loss": self.loss, "delay_seed": self.seed,
                "delay_trace": self.trace_path}


def delay_model_from(params: dict, dead_time_steps: int, h: float, node: str) -> DelayModel:
    """Validate the ``delay_*`` parameters of relay ``node`` (seconds) into a DelayModel.

    Parameters
    ----------
    params : dict
        ``delay_model``, ``delay_min``, ``delay_max`` (s; :data:`UNSET` (-1) or absent = the
        relay's ``dead_time``, any other negative value is refused), ``delay_loss``,
        ``delay_seed``, ``delay_trace`` (path; only with ``delay_model`` trace).
    dead_time_steps : int
        The relay's nominal dead time (periods): ``fixed`` uses it.
    h : float
        Control period (s).
    node : str
        Node name for the error messages (``relay_slave``).
    """
    kind = choice(f"{node}.delay_model", params.get("delay_model", "fixed"), DELAY_MODELS)
    loss = params.get("delay_loss", 0.0)
    if isinstance(loss, bool) or not isinstance(loss, (int, float)) or not 0.0 <= loss < 1.0:
        raise ParameterError(f"`{node}.delay_loss` = {loss!r} must be a probability in [0, 1)")
    seed = params.get("delay_seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"`{node}.delay_seed` = {seed!r} must be a whole number >= 0")
    bounds = []
    for key in ("delay_min", "delay_max"):
        v = params.get(key, UNSET)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v == UNSET:
            bounds.append(None)
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and v < 0:
            raise ParameterError(f"`{node}.{key}` = {v!r} s must be a delay >= 0 s (whole "
                                 f"control periods of {h!r} s), or {UNSET!r} for "
                                 f"`{node}.dead_time`")
        else:
            bounds.append(whole_periods(f"{node}.{key}", v, h, minimum=0))
    lo, hi = bounds
    if lo is not None and hi is not None and lo > hi:
        raise ParameterError(f"`{node}.delay_min` = {lo * h!r} s must be <= `{node}.delay_max` "
                             f"= {hi * h!r} s")
    path = params.get("delay_trace", "")
    if kind != "trace" and path:
        raise ParameterError(f"`{node}.delay_trace` = {str(path)!r} is read only by "
                             f"delay_model trace, not by `{node}.delay_model` = {kind!r} "
                             "(drop the trace or use delay_model trace)")
    if kind == "fixed":
        for key, v in zip(("delay_min", "delay_max"), bounds, strict=True):
            if v is not None and v != dead_time_steps:
                raise ParameterError(f"`{node}.{key}` = {v * h!r} s: the fixed model's delay is "
                                     f"`{node}.dead_time` = {dead_time_steps * h!r} s (use "
                                     "delay_model uniform for a range)")
        return DelayModel("fixed", dead_time_steps, dead_time_steps, float(loss), seed)
    if kind == "uniform":
        lo = dead_time_steps if lo is None else lo
        hi = dead_time_steps if hi is None else hi
        if lo > hi:
            raise ParameterError(f"`{node}.delay_min` = {lo * h!r} s must be <= "
                                 f"`{node}.delay_max` = {hi * h!r} s")
        return DelayModel("uniform", lo, hi, float(loss), seed)
    if not path:
        raise ParameterError(f"`{node}.delay_trace` is required by delay_model trace "
                             "(a CSV file of delays in s)")
    trace = trace_periods(path, h)
    got = trace[trace >= 0]
    tlo, thi = (int(got.min()), int(got.max())) if got.size else (0, 0)
    if (lo is not None and tlo < lo) or (hi is not None and thi > hi):
        raise ParameterError(f"`{node}.delay_trace` {path}: delays {tlo * h!r}..{thi * h!r} s "
                             "outside delay_min..delay_max")
    return DelayModel("trace", tlo, thi, float(loss), seed, trace.tobytes(), str(path))


def trace_periods(path: str | os.PathLike, h: float) -> np.ndarray:
    """:func:`read_trace` as an int64 array, in time and memory O(the file's size).

    A fast path parses the whole file in C (``numpy.fromstring`` over the bytes, ``lost`` /
    ``nan`` rows as NaN) and checks the values vectorised: 10^7 rows in seconds, where a
    row-by-row parse takes minutes. It is taken only when the file holds nothing but numbers,
    ``lost``/``nan`` words and line breaks, one value per line; anything else (blank rows,
    more columns, quoting, a bad value) goes through the row-by-row parser, which gives the same
    result and names the offending line.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ParameterError(f"`delay_trace` {p}: cannot read ({exc})") from None
    fast = _fast_trace(data, h)
    return fast if fast is not None else np.asarray(read_trace(p, h), dtype=np.int64)


#: Bytes the fast path of :func:`trace_periods` accepts (after lower-casing, ``lost`` -> nan).
_FAST_BYTES = b"0123456789.e+-na \t\r\n"


def _fast_trace(data: bytes, h: float) -> np.ndarray | None:
    """Periods of a plain trace file, or None when the row-by-row parser must decide.

    Memory: the file's bytes twice (lower-cased copy), the values (8 bytes a row) and
    temporaries of at most :data:`_BLOCK` rows.
    """
    import warnings

    cut = data.find(b"\n")
    if cut < 0 or data[:cut].strip() != TRACE_HEADER.encode():
        return None
    body = data[cut + 1:].lower().replace(b"lost", b"nan")
    if not body or body.translate(None, _FAST_BYTES) or not body.endswith(b"\n"):
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # stopping early is detected by the count below
        values = np.fromstring(body, dtype=float, sep="\n")
    rows = body.count(b"\n")
    del body
    if values.size != rows:
        return None  # a blank row (lost) or a value fromstring stopped at
    out = np.empty(values.size, dtype=np.int64)
    for i in range(0, values.size, _BLOCK):  # the checks of whole_periods, vectorised
        v = values[i:i + _BLOCK]
        lost = np.isnan(v)
        w = np.where(lost, 0.0, v)
        if not np.all(np.isfinite(w)) or (w.size and w.min() < 0):
            return None
        n = np.rint(w / h)
        if np.any(np.abs(n * h - w) > 1e-9 * np.maximum(1.0, w)):
            return None
        out[i:i + _BLOCK] = np.where(lost, -1, n.astype(np.int64))
    return out


#: Rows checked at a time by :func:`_fast_trace`.
_BLOCK = 1 << 20


def read_trace(path: str | os.PathLike, h: float) -> list[int]:
    """Per-command delays (periods; ``-1`` = lost) from a trace CSV (module docstring).

    The file has a header ``delay_s`` and one row per command ``j = 0, 1, ...``: the delay in
    s (a whole number of periods, >= 0) or ``lost`` / ``nan`` / empty for a lost command.
    """
    p = Path(path)
    try:
        with p.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"`delay_trace` {p}: cannot read ({exc})") from None
    if not rows or [c.strip() for c in rows[0]][:1] != [TRACE_HEADER]:
        raise ParameterError(f"`delay_trace` {p}: first line must be the header "
                             f"{TRACE_HEADER!r}")
    out = []
    for i, row in enumerate(rows[1:], start=2):
        cell = row[0].strip() if row else ""
        if cell.lower() in _LOST_WORDS:
            out.append(-1)
            continue
        try:
            v = float(cell)
        except ValueError:
            raise ParameterError(f"`delay_trace` {p} line {i}: {cell!r} is not a delay in s "
                                 "(a number, or lost)") from None
        if not math.isfinite(v) or v < 0:
            raise ParameterError(f"`delay_trace` {p} line {i}: {cell!r} must be >= 0 s")
        out.append(whole_periods(f"delay_trace {p} line {i}", v, h, minimum=0))
    if not out:
        raise ParameterError(f"`delay_trace` {p}: no rows after the header")
    return out


def write_trace(path: str | os.PathLike, delays_s, lost) -> Path:
    """Write a trace CSV: ``delays_s`` (s) per command, ``lost`` rows as ``lost``."""
    p = Path(path)
    with p.open("w", newline="") as fh:
        fh.write(TRACE_HEADER + "\n")
        for d, gone in zip(delays_s, lost, strict=True):
            fh.write("lost\n" if gone else f"{float(d)!r}\n")
    return p


class NewestArrival:
    """The newest-arrival rule over pushed commands (pure; a relay node's core).

    Parameters
    ----------
    delays : array_like of int, shape (n + 1,)
        ``d_j`` (periods) of commands ``0..n``.
    lost : array_like of bool, shape (n + 1,)
        Lost commands.
    d_min : int
        Smallest possible delay: the look-ahead (samples ``< j + d_min + 1`` are decided once
        command ``j`` is known).
    n : int
        Last sample index of the run.
    width : int
        Values per command (2 joints).
    """

    def __init__(self, delays, lost, d_min: int, n: int, width: int = 2) -> None:
        self.delays = np.asarray(delays, dtype=np.int64).tolist()
        self.lost = np.asarray(lost, dtype=bool).tolist()
        self.d_min = int(d_min)
        self.n = int(n)
        self.next_j = 0
        self._arrive: dict[int, tuple[int, tuple[float, ...]]] = {}
        self._cur: tuple[int, tuple[float, ...]] = (-1, (0.0,) * width)

    def initial(self) -> list[tuple[int, tuple[float, ...], int]]:
        """Samples ``0 .. d_min - 1``, decided before any command: ``(k, tau, j)``, tau = 0."""
        return [self._decide(k) for k in range(min(self.d_min, self.n + 1))]

    def push(self, j: int, tau: tuple[float, ...]) -> list[tuple[int, tuple[float, ...], int]]:
        """Record command ``j`` (in order 0, 1, ...); return the samples it decides.

        Returns
        -------
        list of (k, tau_applied, j_applied)
            Sample ``j + d_min`` (if within the run): the applied torque and the index of the
            command it is (``-1`` before the first arrival).
        """
        if j != self.next_j:
            raise ValueError(f"command {j} pushed, expected {self.next_j}")
        self.next_j = j + 1
        if not self.lost[j]:
            a = j + self.delays[j]
            if a <= self.n:
                self._arrive[a] = (j, tau)  # pushes in order: the last is the newest
        k = j + self.d_min
        return [self._decide(k)] if k <= self.n else []

    def _decide(self, k: int) -> tuple[int, tuple[float, ...], int]:
        hit = self._arrive.pop(k, None)
        if hit is not None and hit[0] > self._cur[0]:
            self._cur = hit
        return k, self._cur[1], self._cur[0]


def applied_indices(delays, lost, n: int) -> np.ndarray:
    """Index of the command applied at each sample ``0..n`` (-1 = none yet), vectorised.

    The same rule as :class:`NewestArrival` (the tests check both), for analysis of a run.
    """
    d = np.asarray(delays, dtype=np.int64)[: n + 1]
    j = np.arange(d.size)
    ok = ~np.asarray(lost, dtype=bool)[: n + 1] & (j + d <= n)
    best = np.full(n + 1, -1, dtype=np.int64)
    np.maximum.at(best, (j + d)[ok], j[ok])
    return np.maximum.accumulate(best)


class ArrivalLine:
    """A :class:`NewestArrival` with the interface of :class:`~ros_fdsmc.core.delay.DelayLine`.

    ``push(u[k])`` returns the torque applied at sample ``k`` (decided ``d_min`` samples
    earlier, so it is always ready): what the in-process reference needs.
    """

    def __init__(self, rule: NewestArrival) -> None:
        from collections import deque

        self.rule = rule
        self._ready = deque(tau for _, tau, _ in rule.initial())
        self.k = 0

    def push(self, sample: tuple[float, ...]) -> tuple[float, ...]:
        """Insert command ``u[k]``; return the torque applied at sample ``k``."""
        for _, tau, _ in self.rule.push(self.k, sample):
            self._ready.append(tau)
        self.k += 1
        return self._ready.popleft()


def make_line(model: DelayModel, n: int, width: int = 2):
    """The delay line of ``model`` over samples ``0..n``: a plain
    :class:`~ros_fdsmc.core.delay.DelayLine` for a fixed lossless model (today's relay, the
    same numbers), else an :class:`ArrivalLine` over the realised delays and losses."""
    from ros_fdsmc.core.delay import DelayLine

    if model.is_fixed:
        return DelayLine(model.d_min, width)
    delays, lost = model.realize(n)
    return ArrivalLine(NewestArrival(delays, lost, model.d_min, n, width))
