"""The atlas's tidy table: one CSV row per run, written chunk by chunk, assembled in row order.

Floats are written with ``repr`` (they read back bit for bit); NaN marks a metric a run does not
have (a diverged run's RMSEs, a window shorter than the run). ``diverged`` is 0 or 1.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

from ros_fdsmc.atlas.spec import AtlasSpec, metric_columns
from ros_fdsmc.errors import DataError

SPEC_FILE = "atlas.json"
TABLE_FILE = "atlas.csv"


def columns(spec: AtlasSpec) -> list[str]:
    """Header of the table: row, controller, sample, seed, one column per axis, metrics."""
    return ["row", "controller", "sample", "seed", *spec.axes, *metric_columns(spec.duration,
                                                                             spec.controllers)]


def chunk_path(out: Path, index: int) -> Path:
    """File of chunk ``index``."""
    return Path(out) / "chunks" / f"chunk-{index:06d}.csv"


def _cell(v) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_chunk(path: Path, rows: list[dict]) -> None:
    """Write a finished chunk atomically (a partial file never looks finished)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    names = list(rows[0])
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for r in rows:
            w.writerow([_cell(r[n]) for n in names])
    os.replace(tmp, path)


def read_rows(path: Path) -> list[dict]:
    """Rows of a chunk or table file (strings; see :func:`typed`)."""
    with Path(path).open(newline="") as fh:
        return list(csv.DictReader(fh))


def typed(row: dict) -> dict:
    """A table row with numbers parsed (``row``, ``sample``, ``seed`` int; metrics float)."""
    out = {}
    for k, v in row.items():
        if k in ("row", "sample", "seed"):
            out[k] = int(v)
        elif k in ("controller", "class"):
            out[k] = v
        elif k == "diverged":
            out[k] = v == "1"
        else:
            out[k] = float(v)
    return out


def missing_chunks(spec: AtlasSpec, out: Path) -> list[int]:
    """Indices of the chunks without a finished file under ``out``."""
    return [i for i in range(len(spec.chunks)) if not chunk_path(out, i).is_file()]


def assemble(spec: AtlasSpec, out: Path) -> Path:
    """Write ``out/atlas.csv`` from every chunk file, in row order."""
    names = columns(spec)
    path = Path(out) / TABLE_FILE
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for i, (lo, hi) in enumerate(spec.chunks):
            rows = read_rows(chunk_path(out, i))
            if [int(r["row"]) for r in rows] != list(range(lo, hi)):
                raise DataError(f"chunk file {chunk_path(out, i)} does not hold rows {lo}-{hi - 1}")
            for r in rows:
                w.writerow([r[n] for n in names])
    os.replace(tmp, path)
    return path


def load_spec(out: Path) -> AtlasSpec:
    """The spec stored in an atlas directory."""
    p = Path(out) / SPEC_FILE
    if not p.is_file():
        raise DataError(f"{str(out)!r} is not an atlas directory (no {SPEC_FILE})")
    import json

    from ros_fdsmc.errors import FdsmcError

    what = "an atlas spec written by `ros-fdsmc atlas` (start again with another --out)"
    try:
        spec = AtlasSpec.from_json(p.read_text())
        spec.n_rows  # noqa: B018 - the grid must unfold from the stored axes
    except FdsmcError as exc:
        raise DataError(f"{str(p)!r} is not {what}: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{str(p)!r} cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        why = "it is empty" if not exc.doc.strip() else f"line {exc.lineno}: {exc.msg}"
        raise DataError(f"{str(p)!r} is not valid JSON ({why}); it must be {what}") from None
    except (TypeError, ValueError, AttributeError, KeyError, IndexError) as exc:
        raise DataError(f"{str(p)!r} is not {what} ({type(exc).__name__}: {exc})") from None
    return spec


def load_table(out: Path) -> list[dict]:
    """The assembled table, typed."""
    p = Path(out) / TABLE_FILE
    if not p.is_file():
        raise DataError(f"{str(p)!r} does not exist (the atlas is unfinished: --resume it)")
    return [typed(r) for r in read_rows(p)]
