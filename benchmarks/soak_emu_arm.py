"""Soak test of the emulated Cortex-M4 board (emu-arm): a long binary stream with random
garbage injected between valid request frames.

    python benchmarks/soak_emu_arm.py [--seconds 180] [--garbage-max 96] [--window 8]
                                      [--seed 1] [--json PATH]

One board is booted (QEMU mps2-an386, loopback TCP with nodelay). The binary stream runs
the whole time (every sensor cycle, about 166 Hz). The host keeps up to --window requests
in flight: PING (random payload), PREDICT (1..14 random vectors, checked against the
Python integer reference), SET_SIM_PRESSURE (random pressures, so the sensor path moves),
SAMPLE and INFO; before every request it writes 0..--garbage-max random bytes.

The garbage is random bytes except that (a) the text commands 's', 'i', 't' are replaced
(they are commands of the protocol, not noise, and would switch the device's mode), and
(b) a garbage chunk that happens to decode as a frame with a valid CRC-16 (probability
2^-16 per chunk: it would be a real command) is drawn again. Everything else (0x01 frame
starts, oversize runs, broken COBS, stray 0x00) is left in.

Prints: valid frames sent, answered, lost (no reply within 2 s; goal 0), replies that did
not match their request, PREDICT mismatches, garbage bytes and the device's framing-error
replies, stream frames received and stream gaps (seq), and the stack high-water mark
(bytes of stack never used, from INFO) at the start and the end. Not run in CI.
"""

from __future__ import annotations

import argparse
import json
import random
import select
import socket
import struct
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

REPLY_TIMEOUT = 2.0
TEXT_CMDS = {ord("s"), ord("i"), ord("t")}


@dataclass
class Figures:
    seconds: float = 0.0
    sent: int = 0
    answered: int = 0
    lost: int = 0
    wrong_replies: int = 0
    predict_vectors: int = 0
    predict_mismatches: int = 0
    garbage_bytes: int = 0
    garbage_redrawn: int = 0
    framing_error_replies: int = 0
    stream_frames: int = 0
    stream_gaps: int = 0
    stream_invalid_records: int = 0
    stack_unused_start: int | None = None
    stack_unused_end: int | None = None
    device_counters: dict[str, int] = field(default_factory=dict)
    by_command: dict[str, int] = field(default_factory=dict)


def would_be_a_frame(garbage: bytes) -> bool:
    """True if the device, reading ``garbage`` from its TEXT state, would find a frame
    with a good CRC in it (then it would execute it: noise must not be a command)."""
    from smartcup.hil import protocol as pr

    state, buf = "text", bytearray()
    for b in garbage:
        if state == "text":
            if b == 0x01:
                state, buf = "frame", bytearray([b])
        elif b == 0x00:
            try:
                pr.decode_raw(pr.cobs_decode(bytes(buf)))
                return True
            except pr.ProtocolError:
                pass
            state = "text"
        elif len(buf) < pr.MAX_ENCODED:
            buf.append(b)
    if state == "frame":  # closed by the next valid frame's leading 0x00
        try:
            pr.decode_raw(pr.cobs_decode(bytes(buf)))
            return True
        except pr.ProtocolError:
            pass
    return False


def make_garbage(rng: random.Random, nmax: int, fig: Figures) -> bytes:
    while True:
        n = rng.randrange(nmax + 1)
        g = bytes(b if b not in TEXT_CMDS else 0x7E for b in rng.randbytes(n))
        if not would_be_a_frame(g):
            return g
        fig.garbage_redrawn += 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--garbage-max", type=int, default=96)
    ap.add_argument("--window", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    from smartcup.fixedpoint import reference as ref
    from smartcup.fixedpoint.modelhash import model_hash
    from smartcup.fixedpoint.quantize import quantize
    from smartcup.hil import protocol as pr
    from smartcup.hil.launchers import launch
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path

    rng = random.Random(args.seed)
    fig = Figures()
    names = {v: k for k, v in vars(pr).items() if k.startswith("CMD_")}
    with launch("emu-arm") as eb:
        dev = pr.Device(eb.url, timeout=2.0)
        dev.sync()
        info = dev.info()
        im = quantize(load_model(default_model_path()))
        check_predict = model_hash(im) == info.model_hash
        fig.stack_unused_start = info.stack_unused
        dev.tare(values=[10132500] * 4)
        dev.stream_start()
        sock: socket.socket = dev._ser._socket  # the same TCP connection, raw from here on
        was_blocking = sock.getblocking()
        sock.setblocking(True)
        split = pr.StreamSplitter()
        inflight: dict[int, tuple[float, int, bytes, object]] = {}
        seq = 0
        last_stream_seq: int | None = None
        t0 = time.monotonic()
        end = t0 + args.seconds
        next_report = t0 + 10

        def request() -> None:
            nonlocal seq
            seq = seq % 255 + 1
            while seq in inflight:
                seq = seq % 255 + 1
            r = rng.random()
            expect: object = None
            if r < 0.45:
                cmd, payload = pr.CMD_PING, rng.randbytes(rng.randrange(65))
                expect = payload
            elif r < 0.85:
                n = rng.randrange(1, 15)
                g = np.array([[rng.randrange(-2_000_000, 2_000_001) for _ in range(4)]
                              for _ in range(n)], dtype=np.int64)
                cmd = pr.CMD_PREDICT
                payload = bytes([n]) + struct.pack(f"<{4 * n}i", *g.ravel().tolist())
                expect = g
            elif r < 0.93:
                cmd = pr.CMD_SET_SIM_PRESSURE
                payload = struct.pack("<4I", *(rng.randrange(9_000_000, 10_200_000)
                                               for _ in range(4)))
            elif r < 0.97:
                cmd, payload = pr.CMD_SAMPLE, b""
                if any(v[1] == pr.CMD_SAMPLE for v in inflight.values()):
                    cmd, payload, expect = pr.CMD_PING, b"s", b"s"
            else:
                cmd, payload = pr.CMD_INFO, b""
            garbage = make_garbage(rng, args.garbage_max, fig)
            fig.garbage_bytes += len(garbage)
            sock.sendall(garbage + pr.encode_frame(cmd, seq, payload))
            inflight[seq] = (time.monotonic(), cmd, payload, expect)
            fig.sent += 1
            fig.by_command[names[cmd]] = fig.by_command.get(names[cmd], 0) + 1

        def handle(fr: pr.Frame) -> None:
            nonlocal last_stream_seq
            if fr.cmd == pr.CMD_STREAM_DATA:
                fig.stream_frames += 1
                if last_stream_seq is not None and fr.seq != (last_stream_seq + 1) % 256:
                    fig.stream_gaps += 1
                last_stream_seq = fr.seq
                s = pr.Sample.parse(fr.payload, fr.seq)
                if not s.all_valid:
                    fig.stream_invalid_records += 1
                return
            if fr.cmd == pr.CMD_ERROR and fr.seq == 0:
                fig.framing_error_replies += 1
                return
            req = inflight.get(fr.seq)
            if req is None or fr.cmd != (req[1] | pr.REPLY_FLAG):
                fig.wrong_replies += 1
                return
            del inflight[fr.seq]
            fig.answered += 1
            _, cmd, _payload, expect = req
            if cmd == pr.CMD_PING and fr.payload != expect:
                fig.wrong_replies += 1
            elif cmd == pr.CMD_PREDICT and check_predict:
                g = expect
                n = len(g)  # type: ignore[arg-type]
                got = np.array(struct.unpack_from(f"<{2 * n}H", fr.payload, 1)).reshape(n, 2)
                db = np.full(n, pr.DEADBAND_DEFAULT_CPA, dtype=np.int64)
                want_eq1 = ref.eq1_predict(g, db)
                want_mlp = ref.mlp_predict(im, g)
                fig.predict_vectors += n
                fig.predict_mismatches += int((got[:, 0] != want_eq1).sum()
                                              + (got[:, 1] != want_mlp).sum())
            elif cmd == pr.CMD_INFO:
                i = pr.Info.parse(fr.payload)
                fig.stack_unused_end = i.stack_unused
                fig.device_counters = asdict(i.counters)

        while True:
            now = time.monotonic()
            if now < end:
                while len(inflight) < args.window:
                    request()
            elif not inflight:
                break
            r, _, _ = select.select([sock], [], [], 0.01)
            if r:
                data = sock.recv(65536)
                if not data:
                    raise SystemExit("emu-arm closed the connection")
                for it in split.feed(data):
                    if isinstance(it, pr.Frame):
                        handle(it)
            now = time.monotonic()
            for s, (t, *_rest) in list(inflight.items()):
                if now - t > REPLY_TIMEOUT:
                    del inflight[s]
                    fig.lost += 1
            if now >= next_report and now < end:
                next_report += 10
                print(f"  {now - t0:6.0f} s: sent {fig.sent}, answered {fig.answered}, "
                      f"lost {fig.lost}, stream {fig.stream_frames}", flush=True)
        fig.seconds = time.monotonic() - t0
        # final state through the normal client (drains the stream first)
        sock.setblocking(was_blocking)
        dev._split = split
        dev.stream_stop()
        final = dev.info()
        fig.stack_unused_end = final.stack_unused
        fig.device_counters = asdict(final.counters)
        dev.close()

    print(f"soak emu-arm: {fig.seconds:.0f} s, garbage 0..{args.garbage_max} bytes before "
          f"each of {fig.sent} valid request frames")
    print(f"  valid frames: sent {fig.sent}, answered {fig.answered}, lost {fig.lost}, "
          f"wrong replies {fig.wrong_replies}")
    print(f"  by command: {fig.by_command}")
    print(f"  PREDICT: {fig.predict_vectors} vectors checked, {fig.predict_mismatches} "
          f"mismatches" + ("" if check_predict else " (device runs another model: unchecked)"))
    print(f"  garbage: {fig.garbage_bytes} bytes ({fig.garbage_redrawn} chunks redrawn as "
          f"CRC-valid frames), {fig.framing_error_replies} framing-error replies")
    print(f"  stream: {fig.stream_frames} frames, {fig.stream_gaps} gaps, "
          f"{fig.stream_invalid_records} records with an invalid chamber")
    print(f"  stack never used: {fig.stack_unused_start} bytes at start, "
          f"{fig.stack_unused_end} bytes at the end")
    print(f"  device counters: {fig.device_counters}")
    if args.json:
        args.json.write_text(json.dumps(asdict(fig), indent=1) + "\n")
    return 0 if fig.lost == 0 and fig.wrong_replies == 0 and fig.predict_mismatches == 0 \
        and fig.stream_gaps == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
