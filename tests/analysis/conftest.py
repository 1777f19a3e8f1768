"""Reference series shared by the analysis tests (built once per session)."""

import numpy as np
import pytest

from ros_fdsmc.analysis.reference_systems import henon_series, logistic_series, lorenz_series

LORENZ_DT = 0.01


@pytest.fixture(scope="session")
def lorenz_x() -> np.ndarray:
    """Lorenz x, 20 000 samples at dt = 0.01 (DOP853, rtol = atol = 1e-10)."""
    return lorenz_series(20_000, LORENZ_DT)[:, 0]


@pytest.fixture(scope="session")
def henon_x() -> np.ndarray:
    """Hénon (a = 1.4, b = 0.3) x, 10 000 iterations."""
    return henon_series(10_000)


@pytest.fixture(scope="session")
def logistic_x() -> np.ndarray:
    """Logistic map r = 4, 10 000 iterations."""
    return logistic_series(10_000)
