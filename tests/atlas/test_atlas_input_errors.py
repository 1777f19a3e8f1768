"""``atlas`` with a damaged directory or a port that is not a Dask scheduler: exit 2 and one
line, never a traceback or a hang.

References: the JSON written by ``atlas`` (:meth:`AtlasSpec.to_json`) is the only accepted
``atlas.json``; the engine's documented connect timeout (``CONNECT_TIMEOUT`` = 8 s, the
error within 15 s). The servers below are plain TCP servers on 127.0.0.1 started by the test.
"""

from __future__ import annotations

import socket
import threading
import time

import pytest

from ros_fdsmc.cli import main


@pytest.mark.parametrize(("text", "needle"), [
    ("", "is not valid JSON (it is empty)"),
    ('{"axes": {', "is not valid JSON (line 1: Expecting property name"),
    ("[1, 2]", "is not an atlas spec written by `ros-fdsmc atlas`"),
    ('{"axes": 3, "samples": 1}', "is not an atlas spec written by `ros-fdsmc atlas`"),
])
def test_broken_atlas_json_is_one_line(capsys, tmp_path, text, needle):
    """``--resume DIR`` and ``show DIR ROW`` on an empty, cut or foreign ``atlas.json``."""
    (tmp_path / "atlas.json").write_text(text)
    for argv in (["atlas", "--resume", str(tmp_path), "--quiet"],
                 ["atlas", "show", str(tmp_path), "0"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0] and "atlas.json" in err[0], err


class PlainServer:
    """A TCP server on 127.0.0.1 that is not Dask: it sends ``banner`` on accept (or nothing)
    and keeps the connection open until :meth:`close`."""

    def __init__(self, banner: bytes) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.banner, self.conns, self.stop = banner, [], threading.Event()
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        self.sock.settimeout(0.2)
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            self.conns.append(conn)
            if self.banner:
                conn.sendall(self.banner)

    def close(self) -> None:
        self.stop.set()
        for c in self.conns:
            c.close()
        self.sock.close()


@pytest.mark.parametrize(("banner", "needle"), [
    (b"SSH-2.0-OpenSSH_9.6\r\n", "not a Dask scheduler (its answer failed the Dask handshake"),
    pytest.param(b"", "no Dask scheduler answered within 10 s", marks=pytest.mark.slow),
])
def test_scheduler_that_is_not_dask(capsys, tmp_path, banner, needle):
    """An SSH-like banner decodes as a frame of 2.8 EiB (numpy's MemoryError before); a
    silent server never completes the handshake: one line within 15 s either way."""
    server = PlainServer(banner)
    try:
        t0 = time.monotonic()
        rc = main(["atlas", "--axis", "uncertainty=0", "--duration", "0.1", "--quiet",
                   "--scheduler", f"tcp://127.0.0.1:{server.port}", "--out",
                   str(tmp_path / "x")])
        took = time.monotonic() - t0
    finally:
        server.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and took < 15.0, (rc, took, err)
    assert len(err) == 1 and f"tcp://127.0.0.1:{server.port}" in err[0] and needle in err[0]
