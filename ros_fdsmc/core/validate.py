"""Validators for configuration values.

Each returns the cleaned value or raises :class:`~ros_fdsmc.errors.ParameterError` whose message
names the parameter in backticks, the value given and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from ros_fdsmc.errors import ParameterError


def as_float(name: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise naming ``name``."""
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` = {value!r} is not a number") from None
    if not math.isfinite(out):
        raise ParameterError(f"`{name}` = {value!r} must be a finite number")
    return out


def positive(name: str, value: object) -> float:
    """Return ``value`` as a finite float > 0."""
    out = as_float(name, value)
    if out <= 0.0:
        raise ParameterError(f"`{name}` = {value!r} must be a finite number > 0")
    return out


def non_negative(name: str, value: object) -> float:
    """Return ``value`` as a finite float >= 0."""
    out = as_float(name, value)
    if out < 0.0:
        raise ParameterError(f"`{name}` = {value!r} must be a finite number >= 0")
    return out


def in_open_interval(name: str, value: object, lo: float, hi: float) -> float:
    """Return ``value`` as a float in the open interval (lo, hi)."""
    out = as_float(name, value)
    if not lo < out < hi:
        raise ParameterError(f"`{name}` = {value!r} must lie in the open interval ({lo}, {hi})")
    return out


def positive_int(name: str, value: object) -> int:
    """Return ``value`` as an int >= 1."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"`{name}` = {value!r} must be a whole number >= 1")
    if value != int(value) or value < 1:
        raise ParameterError(f"`{name}` = {value!r} must be a whole number >= 1")
    return int(value)


def choice(name: str, value: object, allowed: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``allowed``."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise ParameterError(f"`{name}` = {value!r} must be one of {', '.join(allowed)}")
    return str(value)


def whole_periods(name: str, value: float, period: float, *, minimum: int = 0) -> int:
    """Return ``value / period`` as an int, or raise if it is not a whole number of periods.

    Parameters
    ----------
    name : str
        Parameter name for the error message.
    value : float
        A duration (s).
    period : float
        The period (s).
    minimum : int
        Smallest allowed count.
    """
    value = as_float(name, value)
    n = round(value / period)
    if abs(n * period - value) > 1e-9 * max(1.0, abs(value)) or n < minimum:
        raise ParameterError(
            f"`{name}` = {value!r} s must be a whole number >= {minimum} of control periods "
            f"of {period!r} s"
        )
    return int(n)


def output_file(name: str, value: object, suffixes: Iterable[str]) -> str:
    """Return ``value`` if a file of that name can be written, checked before any work.

    Parameters
    ----------
    name : str
        Parameter name for the error message (``--out``).
    value : path-like
        The file to write.
    suffixes : iterable of str
        Allowed suffixes (``.csv``, ``.npz``).

    Raises
    ------
    ParameterError
        Wrong suffix, a directory of that name, a missing parent directory, or one this
        process may not write into.
    """
    import os
    from pathlib import Path

    suffixes = tuple(suffixes)
    path = Path(os.fspath(value))  # type: ignore[arg-type]
    if path.suffix not in suffixes:
        raise ParameterError(f"`{name}` = {str(path)!r} must end in "
                             f"{' or '.join(suffixes)}")
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ParameterError(f"`{name}` = {str(path)!r} is a directory; allowed: a file name")
    if not parent.is_dir():
        raise ParameterError(f"`{name}` = {str(path)!r}: directory {str(parent)!r} does not "
                             "exist (create it first)")
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists() and
                                                    not os.access(path, os.W_OK)):
        raise ParameterError(f"`{name}` = {str(path)!r}: not writable by this user")
    return str(path)
