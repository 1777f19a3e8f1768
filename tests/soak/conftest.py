"""The 600 s soak runs only when asked for (``make soak``: ``-m soak``); a plain ``pytest``
skips it, ``make test`` deselects it (``-m "not soak"``)."""

import pytest


def pytest_collection_modifyitems(config, items):
    if "soak" in (config.option.markexpr or "").replace("not soak", ""):
        return
    skip = pytest.mark.skip(reason="the 600 s soak runs with `make soak` (pytest -m soak)")
    for item in items:
        if item.get_closest_marker("soak") is not None:
            item.add_marker(skip)
