"""Parameter validation: messages name the parameter, its value and the allowed range."""

import subprocess
import sys

import numpy as np
import pytest

from ros_fdsmc.errors import DataError, ParameterError
from ros_fdsmc.fractional import StreamingDifferintegral, differintegral


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"q": 2.5}, "`q` = 2.5 must lie in the open interval (-2, 2)"),
        ({"q": -2.0}, "`q` = -2.0 must lie in the open interval (-2, 2)"),
        ({"q": float("nan")}, "`q` = nan must be a finite number"),
        ({"dt": 0.0}, "`dt` = 0.0 must be a finite number > 0"),
        ({"dt": float("inf")}, "`dt` = inf must be a finite number"),
        ({"kind": "riemann"}, "`kind` = 'riemann' must be one of gl, rl, caputo"),
    ],
)
def test_batch_parameters(kwargs, message):
    """Each bad parameter raises ParameterError with the documented message."""
    args = {"f": np.ones(5), "q": 0.5, "dt": 1e-3, "kind": "rl"} | kwargs
    with pytest.raises(ParameterError) as info:
        differintegral(**args)
    assert str(info.value) == message


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"q": 2.0}, "`q`"),
        ({"dt": -1e-3}, "`dt`"),
        ({"kind": "x"}, "`kind`"),
        ({"method": "slow"}, "`method`"),
        ({"channels": 0}, "`channels`"),
        ({"near_field": 0}, "`near_field`"),
        ({"max_history": 1.5}, "`max_history`"),
    ],
)
def test_streaming_parameters(kwargs, name):
    """The streaming constructor validates every parameter, naming it."""
    args = {"q": 0.7, "dt": 1e-3} | kwargs
    q, dt = args.pop("q"), args.pop("dt")
    with pytest.raises(ParameterError, match=name):
        StreamingDifferintegral(q, dt, **args)


def test_batch_data_errors():
    """Non-finite or empty series and 3-D arrays are DataErrors."""
    with pytest.raises(DataError, match="non-finite"):
        differintegral([0.0, np.nan], 0.5, 1e-3)
    with pytest.raises(DataError, match="shape"):
        differintegral([], 0.5, 1e-3)
    with pytest.raises(DataError, match="shape"):
        differintegral(np.ones((2, 2, 2)), 0.5, 1e-3)


def test_no_rclpy_import():
    """The numerical core and its bench import without rclpy (house style layering)."""
    code = (
        "import sys; sys.modules['rclpy'] = None; "
        "import ros_fdsmc.fractional, ros_fdsmc.bench.fractional"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
