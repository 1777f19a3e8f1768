"""What a run's outcome *is*: it tracks, stays bounded without tracking, or diverges.

``tracks``    link-2 RMSE over the run's late window (5 s to the end; the whole run after
              0.1 s for runs shorter than 6 s) at most :data:`TRACKS` rad;
``bounded``   does not track, and the largest tracking error of the run (either link) is at
              most :data:`BOUNDED` = pi rad: the arms stay on the same side of their reference;
``diverged``  neither: the error exceeded pi, or went above the loop's 10 rad divergence
              limit (the run then stops being integrated) or non-finite.

Window names follow the run (``rmse_link2_5_6`` for a 6 s run, never ``5_20``).
"""

from __future__ import annotations

import math

from ros_fdsmc.sim.result import RMSE_WINDOWS

#: Tracking threshold on the late-window link-2 RMSE (rad).
TRACKS = 1e-2
#: Largest error (rad) of a bounded run.
BOUNDED = math.pi
#: The classes, in order of merit.
CLASSES = ("tracks", "bounded", "diverged")
#: Draws below which a cell's statistics are the draws themselves, not percentiles.
MIN_DRAWS_FOR_PERCENTILES = 20


def window_columns(duration: float) -> tuple[str, ...]:
    """RMSE column names of a run of ``duration`` s: late window first, each link."""
    return tuple(f"rmse_link{j}_{t0:g}_{min(t1, duration):g}" for t0, t1 in
                 reversed(RMSE_WINDOWS) for j in (1, 2))


def late_metric(duration: float) -> str:
    """The link-2 RMSE column classes and maps use: from 5 s, or from 0.1 s below 6 s."""
    t0 = 5.0 if duration >= 6.0 else 0.1
    return f"rmse_link2_{t0:g}_{min(20.0, duration):g}"


def classify(rmse_link2: float, max_error: float, diverged: bool) -> str:
    """The class of one run (module docstring); NaN metrics count as not tracking."""
    if diverged or not max_error <= BOUNDED:
        return "diverged"
    if rmse_link2 <= TRACKS:
        return "tracks"
    return "bounded"


def class_of(row: dict, duration: float) -> str:
    """:func:`classify` of a table row."""
    return classify(row[late_metric(duration)], row["max_error"], row["diverged"])
