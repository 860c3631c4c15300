"""Serial-link figures of the emulated Cortex-M4 board (emu-arm, QEMU mps2-an386).

    python benchmarks/bench_emu_arm_link.py [--vectors N] [--json PATH]

Prints, for one booted board on loopback TCP (nodelay):
- PING round trip by payload size (ms);
- PREDICT throughput (vectors/s, frames/s, bytes/s) by the number of frames in flight;
- host CPU of the idle emulator (WFI between SysTick interrupts), percent of one core;
- the sensor cycle rate while the binary stream runs (cycles/s) and the stack high-water.

QEMU is not cycle accurate: these are figures of the emulated link on this host (they
move with host load), not of the real board at 115200 baud.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        parts = f.read().rsplit(")", 1)[1].split()
    return (int(parts[11]) + int(parts[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vectors", type=int, default=14 * 1000)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    from smartcup.hil.device_verify import DeviceSession
    from smartcup.hil.launchers import launch

    res: dict[str, object] = {}
    with launch("emu-arm") as board:
        eng = DeviceSession(board.url)
        dev = eng.dev
        ping = {}
        for n in (0, 16, 64, 240):
            lat = []
            for _ in range(100):
                t0 = time.perf_counter()
                dev.ping(bytes([0x55]) * n)
                lat.append((time.perf_counter() - t0) * 1e3)
            ping[n] = statistics.median(lat)
            print(f"PING {n:3d} B payload: median round trip {ping[n]:.2f} ms")
        res["ping_rtt_ms"] = ping
        rng = np.random.default_rng(0)
        g = rng.integers(-200_000, 200_000, size=(args.vectors, 4)).astype(np.int32)
        db = np.zeros(len(g), dtype=np.uint32)
        thr = {}
        for w in (1, 8, 48):
            eng.pipe.window = w
            f0, b0 = eng.pipe.frames, eng.pipe.bytes_out
            t0 = time.perf_counter()
            eng.pipe.run(g, db, eng._db)
            dt = time.perf_counter() - t0
            fr, by = eng.pipe.frames - f0, eng.pipe.bytes_out - b0
            thr[w] = {"vectors_per_s": len(g) / dt, "frames_per_s": fr / dt,
                      "bytes_per_s": by / dt}
            print(f"PREDICT, {w:2d} frames in flight: {len(g) / dt:8,.0f} vectors/s "
                  f"{fr / dt:6,.0f} frames/s {by / dt:8,.0f} B/s to the device")
        res["predict"] = thr
        lat = eng.measure_latency(300)
        res["predict_rtt_ms"] = lat
        print(f"PREDICT of 1 vector: median round trip {lat['median_ms']:.2f} ms, "
              f"p99 {lat['p99_ms']:.2f} ms")
        c1 = dev.info().cycles
        dev.stream_start()
        t0 = time.monotonic()
        time.sleep(3)
        dev.stream_stop()
        c2 = dev.info().cycles
        rate = (c2 - c1) / (time.monotonic() - t0)
        res["sensor_cycles_per_s"] = rate
        print(f"sensor cycles while streaming: {rate:.0f} /s")
        info = dev.info()
        res["stack_unused_bytes"] = info.stack_unused
        print(f"stack never used: {info.stack_unused} of 8192 bytes")
        eng.close()
        time.sleep(1)
        c0, t0 = cpu_seconds(board.pid), time.monotonic()
        time.sleep(5)
        idle = (cpu_seconds(board.pid) - c0) / (time.monotonic() - t0) * 100
        res["idle_cpu_percent"] = idle
        print(f"idle emulator: {idle:.1f} % of one host core")
    print(f"host load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    if args.json:
        args.json.write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
