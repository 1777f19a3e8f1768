"""The atlas's default chunking (``ros_fdsmc.atlas.spec.auto_chunk``)."""

from ros_fdsmc.atlas.spec import AUTO_CHUNK_MAX, AUTO_CHUNK_MIN, AtlasSpec, auto_chunk


def test_auto_chunk_spreads_rows_within_bounds():
    """Rows spread evenly over the workers (ceil), never below 64 nor above 1024."""
    assert auto_chunk(2048, 2) == 1024
    assert auto_chunk(1001, 2) == 501
    assert auto_chunk(10, 2) == AUTO_CHUNK_MIN == 64
    assert auto_chunk(100_000, 2) == AUTO_CHUNK_MAX == 1024
    assert auto_chunk(500, 0) == 500  # no worker count: one worker


def test_default_chunking_gives_one_chunk_per_worker_per_controller():
    """4 cells x 128 draws x 2 controllers on 2 workers: chunk 512, i.e. one chunk per
    controller (chunks never span two controllers)."""
    spec = AtlasSpec(axes={"uncertainty": (0.0, 0.2, 0.4, 0.6)}, samples=128,
                     controllers=("fdsmc", "pd"), duration=1.0)
    chunk = auto_chunk(spec.n_rows, 2)
    assert chunk == 512
    from dataclasses import replace

    assert replace(spec, chunk=chunk).chunks == [(0, 512), (512, 1024)]
