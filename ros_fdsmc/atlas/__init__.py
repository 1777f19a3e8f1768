"""Robustness atlas: many uncertain slaves, delays, noises and gains, batched in numpy and
spread over processes or a Dask cluster (``ros-fdsmc atlas``; docs/atlas.md).

Modules: :mod:`~ros_fdsmc.atlas.axes` (axis names, ranges, ``--axis`` parsing),
:mod:`~ros_fdsmc.atlas.spec` (grid, rows, chunks, each row's scenario),
:mod:`~ros_fdsmc.atlas.engine` (local / Dask engines, resume), :mod:`~ros_fdsmc.atlas.table`
(the tidy CSV), :mod:`~ros_fdsmc.atlas.maps` (heat maps), :mod:`~ros_fdsmc.atlas.atlas_report`.
Dask is imported only inside the engine, when asked for.
"""

__all__ = [
    "atlas_report",
    "axes",
    "classes",
    "delay_axes",
    "engine",
    "maps",
    "spec",
    "table",
    "title_maps",
]
