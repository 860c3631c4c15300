"""A noisy serial line from the device to the host (bit flips and dropped bytes in what
the device sends), between the host-port firmware and `smartcup stream --binary`: the
client drops every damaged frame (CRC / COBS), never turns one into a row, keeps
streaming, and reports nothing but rows of intact records; the request path (sync, the
simulated sweep's SET_SIM_PRESSURE) retries through the noise."""

from __future__ import annotations

import contextlib
import csv
import io
import math
import random
import re
import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from smartcup.hil import protocol as pr
from smartcup.hil.hostport import HostFirmware


class NoisyProxy:
    """Loopback TCP proxy: host->device bytes pass unchanged; device->host bytes get a
    flipped bit with probability ``flip`` and are dropped with probability ``drop``."""

    def __init__(self, target: str, flip: float, drop: float, seed: int = 1) -> None:
        host, port = target.removeprefix("socket://").split(":")
        self.upstream = socket.create_connection((host, int(port)))
        self.upstream.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.server = socket.socket()
        self.server.bind(("127.0.0.1", 0))
        self.server.listen(1)
        self.url = f"socket://127.0.0.1:{self.server.getsockname()[1]}"
        self.rng = random.Random(seed)
        self.flip, self.drop = flip, drop
        self.flipped = self.dropped = 0
        self.stop = False
        threading.Thread(target=self._serve, daemon=True).start()

    def _pipe(self, src: socket.socket, dst: socket.socket, noisy: bool) -> None:
        with contextlib.suppress(OSError):
            while not self.stop:
                data = src.recv(4096)
                if not data:
                    break
                if noisy:
                    out = bytearray()
                    for b in data:
                        r = self.rng.random()
                        if r < self.drop:
                            self.dropped += 1
                            continue
                        if r < self.drop + self.flip:
                            b ^= 1 << self.rng.randrange(8)
                            self.flipped += 1
                        out.append(b)
                    data = bytes(out)
                dst.sendall(data)

    def _serve(self) -> None:
        with contextlib.suppress(OSError):
            client, _ = self.server.accept()
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            threading.Thread(target=self._pipe, args=(client, self.upstream, False),
                             daemon=True).start()
            self._pipe(self.upstream, client, True)

    def close(self) -> None:
        self.stop = True
        for s in (self.server, self.upstream):
            with contextlib.suppress(OSError):
                s.close()


@pytest.fixture()
def noisy() -> Iterator[NoisyProxy]:
    with HostFirmware("tcp") as fw:
        px = NoisyProxy(fw.url, flip=1 / 3000, drop=1 / 3000)
        yield px
        px.close()


def test_stream_over_a_noisy_line_keeps_only_intact_rows(noisy: NoisyProxy,
                                                         tmp_path: Path) -> None:
    from smartcup.cli import main

    out = tmp_path / "rows.csv"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["stream", "--port", noisy.url, "--binary", "--duration", "4", "--csv",
                   str(out), "--quiet"])
    assert rc == 0, err.getvalue()
    assert "Traceback" not in err.getvalue()
    assert noisy.flipped + noisy.dropped > 10  # the line really was noisy
    rows = list(csv.DictReader(out.open()))
    assert len(rows) > 100
    cycles = [int(r["cycle"]) for r in rows]
    assert cycles == sorted(set(cycles))  # no duplicate or reordered record
    # A gap in the cycle numbers is a record lost to the noise, or one the session
    # dropped on purpose because its sensor cycle straddled a SET_SIM_PRESSURE pose
    # change (it reports how many). One damaged byte costs at most two frames (a lost
    # or forged 0x00 delimiter merges or splits frames), so the noise accounts for at
    # most 2 * (flips + drops) missing records, and for at least one.
    pose = re.search(r"\((\d+) rows of sensor cycles that straddled", err.getvalue())
    pose_dropped = int(pose.group(1)) if pose else 0
    lost = cycles[-1] - cycles[0] + 1 - len(cycles) - pose_dropped
    assert 0 < lost <= 2 * (noisy.flipped + noisy.dropped), (lost, pose_dropped)
    for r in rows:  # every row is an intact record: its fields agree with its status
        st = int(r["status"], 16)
        for i in range(4):
            p = float(r[f"p{i}_pa"])
            assert math.isnan(p) == bool(st & (1 << i))
            assert math.isnan(p) or 0 <= p <= 172368.93
        mlp = float(r["mlp_deg"])
        assert math.isnan(mlp) == bool(st & 0x4000)
        assert math.isnan(mlp) or 0 <= mlp < 360


def test_client_requests_survive_a_noisy_line() -> None:
    """Request/reply through the noise: the client retransmits after a lost or damaged
    reply and never accepts a damaged one."""
    with HostFirmware("tcp") as fw:
        px = NoisyProxy(fw.url, flip=1 / 1000, drop=1 / 1000, seed=2)
        dev = pr.Device(px.url, timeout=0.2, retries=6)
        dev.sync()
        rng = random.Random(2)
        for _ in range(200):
            tok = rng.randbytes(rng.randrange(1, 200))
            assert dev.ping(tok) == tok  # Device.ping also checks the echo
        assert px.flipped + px.dropped > 10
        assert dev.framing_errors_seen > 0  # damaged replies were seen and dropped
        dev.close()
        px.close()
