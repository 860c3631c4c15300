"""The device engine of ``smartcup verify`` catches a device that lies.

A fake device on loopback TCP speaks the binary protocol (PING, INFO, SET_DEADBAND,
PREDICT) and answers PREDICT with the Python integer reference, except that it
corrupts chosen vectors: verify must count exactly those, list them and exit 1.
"""

from __future__ import annotations

import json
import socket
import struct
import threading

import numpy as np
import pytest

from smartcup.hil import protocol as pr


class FakeDevice(threading.Thread):
    def __init__(self, im, corrupt_every: int) -> None:
        super().__init__(daemon=True)
        from smartcup.fixedpoint.modelhash import model_hash_bytes

        self.im = im
        self.hash = model_hash_bytes(im)
        self.corrupt_every = corrupt_every
        self.deadband = 1000
        self.served = 0
        self.corrupted = 0
        self.srv = socket.socket()
        self.srv.bind(("127.0.0.1", 0))
        self.srv.listen(1)
        self.url = f"socket://127.0.0.1:{self.srv.getsockname()[1]}"

    def info(self) -> bytes:
        p = bytearray(pr.INFO_LEN)
        p[0] = pr.PROTO_VERSION
        p[7] = 1
        p[8:15] = b"fake-m4"
        p[24:32] = self.hash
        p[32] = 1
        p[34] = 4
        p[35:40] = bytes([4, 16, 32, 16, 2])
        struct.pack_into("<HHB", p, 44, pr.MAX_PAYLOAD, 0, 0)
        struct.pack_into("<I", p, 52, self.deadband)
        struct.pack_into("<I", p, 72, 0xFFFFFFFF)
        return bytes(p)

    def reply(self, fr: pr.Frame) -> bytes:
        from smartcup.fixedpoint import reference as ref

        if fr.cmd == pr.CMD_PING:
            return pr.encode_frame(0x81, fr.seq, fr.payload)
        if fr.cmd == pr.CMD_INFO:
            return pr.encode_frame(0x82, fr.seq, self.info())
        if fr.cmd == pr.CMD_SET_DEADBAND:
            self.deadband = struct.unpack("<I", fr.payload)[0]
            return pr.encode_frame(0x8C, fr.seq, fr.payload)
        if fr.cmd == pr.CMD_PREDICT:
            n = fr.payload[0]
            g = np.frombuffer(fr.payload, dtype="<i4", offset=1).reshape(n, 4).astype(np.int64)
            eq1 = ref.eq1_predict(g, self.deadband)
            mlp = ref.mlp_predict(self.im, g).copy()
            out = bytearray([n])
            for k in range(n):
                self.served += 1
                if self.served % self.corrupt_every == 0:
                    mlp[k] = (int(mlp[k]) + 1) % 36000
                    self.corrupted += 1
                out += struct.pack("<HH", int(eq1[k]), int(mlp[k]))
            return pr.encode_frame(0x84, fr.seq, bytes(out))
        return pr.encode_frame(0xFF, fr.seq, bytes([pr.ERR_UNKNOWN_CMD, fr.cmd]))

    def run(self) -> None:
        while True:
            try:
                conn, _ = self.srv.accept()
            except OSError:
                return
            split = pr.StreamSplitter()
            with conn:
                while True:
                    data = conn.recv(65536)
                    if not data:
                        break
                    for it in split.feed(data):
                        if isinstance(it, pr.Frame):
                            conn.sendall(self.reply(it))


@pytest.fixture(scope="module")
def im():
    from smartcup.fixedpoint.quantize import quantize
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path

    return quantize(load_model(default_model_path()))


def test_verify_counts_lists_and_fails_on_every_corrupted_prediction(run_cli, tmp_path, im):
    dev = FakeDevice(im, corrupt_every=997)
    dev.start()
    out = tmp_path / "v.json"
    code, stdout, stderr = run_cli("verify", "--port", dev.url, "--vectors", "5000",
                                   "--json", out)
    dev.srv.close()
    assert code == 1, stdout + stderr
    d = json.loads(out.read_text())
    n_verified = d["vectors"]
    # the latency probe after verification also went through the fake device
    assert dev.corrupted >= 5
    expected = sum(1 for k in range(1, n_verified + 1) if k % 997 == 0)
    assert d["mismatches"] == d["methods"]["mlp_int"]["mismatches"] == expected
    assert d["methods"]["model_based_int"]["mismatches"] == 0
    listed = [ln for ln in stderr.splitlines() if ln.strip().startswith("mismatch: vector")]
    assert len(listed) == expected and all("mlp expected" in ln for ln in listed)


def test_verify_passes_on_an_honest_fake_device(run_cli, im):
    dev = FakeDevice(im, corrupt_every=10**9)
    dev.start()
    code, stdout, stderr = run_cli("verify", "--port", dev.url, "--vectors", "3000")
    dev.srv.close()
    assert code == 0, stdout + stderr
    assert "mismatches: 0" in stdout


def test_predict_on_the_device_engine_gives_the_int_engines_angles(run_cli, tmp_path, im,
                                                                   small_sweep_csv):
    dev = FakeDevice(im, corrupt_every=10**9)
    dev.start()
    out_dev, out_int = tmp_path / "dev.csv", tmp_path / "int.csv"
    code, stdout, stderr = run_cli("predict", "--engine", "device", "--port", dev.url,
                                   "--data", small_sweep_csv, "--out", out_dev,
                                   "--deadband-pa", "12")
    dev.srv.close()
    assert code == 0, stdout + stderr
    assert run_cli("predict", "--engine", "int", "--data", small_sweep_csv, "--out", out_int,
                   "--deadband-pa", "12")[0] == 0
    a = out_dev.read_text().splitlines()
    b = out_int.read_text().splitlines()
    # the same rows and angles; PREDICT replies carry no out-of-envelope flags, so the
    # device engine writes no mlp_out_of_envelope column
    cols_b = b[0].split(",")
    keep = [k for k, c in enumerate(cols_b) if c != "mlp_out_of_envelope"]
    assert a[0].split(",") == [cols_b[k] for k in keep]
    assert len(a) == len(b) > 100
    for ra, rb in zip(a[1:], b[1:], strict=True):
        fb = rb.split(",")
        assert ra.split(",") == [fb[k] for k in keep]
    assert dev.deadband == 1000  # the device's dead-band restored on close


def test_verify_refuses_a_device_option_for_the_host_engine(run_cli):
    code, _, stderr = run_cli("verify", "--engine", "host", "--port", "socket://127.0.0.1:9")
    assert code == 2 and "--port/--board select the device engine, not host" in stderr
