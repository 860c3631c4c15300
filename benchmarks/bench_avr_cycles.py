"""Cycle-accurate figures of the Arduino firmware on the emulated Uno (emu-avr).

    python benchmarks/bench_avr_cycles.py [--model PATH] [--vectors N] [--loops N] [--json PATH]

The Uno build (avr-gcc -Os against Debian's Arduino AVR core) runs in the simavr
runner, which times every call of the named functions exactly (simavr is cycle
accurate): from the function's first instruction to the instruction after its RET,
with and without the interrupt handlers that ran meanwhile (timer 0, UART, TWI).

- eq. 1 and MLP: ``sc_eq1_predict`` / ``sc_mlp_predict_flags`` (the MLP entry of PREDICT
  and of the stream) on injected PREDICT frames.
- full loop: the binary stream running, all four chambers valid: from one conversion
  start of chamber 0 to the next (start 4 conversions, wait for them, read the 4
  sensors over I2C at 400 kHz, tare, eq. 1, MLP, send the record). Reported as the
  loop period and the cycles the CPU was awake (not sleeping in hal_idle) per loop.

I2C timing in simavr 1.6: each data byte and each SLA+R costs 9 SCL periods of the
TWBR-derived clock (40 cycles at 400 kHz), but an SLA+W address phase and START/STOP
take no time, so a real 400 kHz bus adds about 9 x 40 = 360 cycles per write
transaction; the script prints that correction separately.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

F_CPU = 16_000_000
SCL_CYCLES_400K = F_CPU // 400_000  # 40


def us(cycles: float) -> float:
    return cycles * 1e6 / F_CPU


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=None,
                    help="model file (default: the committed default model)")
    ap.add_argument("--vectors", type=int, default=280, help="injected vectors (default 280)")
    ap.add_argument("--loops", type=int, default=60, help="sensor loops to time (default 60)")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    args = ap.parse_args(argv)

    from smartcup.hil import protocol as pr
    from smartcup.hil.launch_avr import launch_profiled
    from smartcup.hil.launchers import model_header_dir
    from smartcup.paths import default_model_path

    model = args.model or default_model_path()
    funcs = ["sc_eq1_predict", "sc_mlp_predict_flags", "sc_sensors_poll"]
    board, ctl = launch_profiled(funcs, model_header_dir=model_header_dir(model))
    rows: list[dict[str, object]] = []
    with board:
        dev = pr.Device(board.url, timeout=5.0)
        dev.sync()
        info = dev.info()
        rng = np.random.default_rng(1)
        g = rng.integers(-3_000_000, 300_000, size=(args.vectors, 4))
        ctl.reset_cycles()
        dev.predict(g.tolist())
        st = ctl.cycles()["regions"]
        for name, what in (("sc_eq1_predict", "eq1"), ("sc_mlp_predict_flags", "mlp")):
            r = st[name]
            n = r["count"]
            rows.append({"what": what, "calls": n, "cycles_min": r["pure_min"],
                         "cycles_mean": r["pure_total"] / n, "cycles_max": r["pure_max"],
                         "with_isr_mean": r["incl_total"] / n})

        # the sensor loop, streaming, every chamber valid and tared
        base = [10132500, 10131000, 10134025, 10129977]
        dev.set_sim_pressure(base)
        dev.tare(n=2)
        dev.set_sim_pressure([p - d for p, d in zip(base, (150000, 20000, 90000, 400000),
                                                    strict=True)])
        dev.stream_start()
        for _ in range(3):  # settle into the steady state
            dev.read_stream(2.0)
        s0 = ctl.state()
        ctl.reset_cycles()
        t0 = time.perf_counter()
        got = []
        while len(got) < args.loops:
            s = dev.read_stream(2.0)
            if s is None:
                raise SystemExit("stream stalled")
            got.append(s)
        wall = time.perf_counter() - t0
        st = ctl.cycles()["regions"]
        s1 = ctl.state()
        dev.stream_stop()
        dev.close()
    if not all(s.all_valid for s in got):
        raise SystemExit("a streamed record was invalid")
    loop = st["conv_period"]
    n = loop["count"]
    sens = st["sc_sensors_poll"]
    loops_seen = s1["conversions"][0] - s0["conversions"][0]
    w_tx = (s1["i2c_write_starts"] - s0["i2c_write_starts"]) / max(1, loops_seen)
    tx = (s1["i2c_starts"] - s0["i2c_starts"]) / max(1, loops_seen)
    nbytes = (s1["i2c_bytes"] - s0["i2c_bytes"]) / max(1, loops_seen)
    bus_fix = w_tx * 9 * SCL_CYCLES_400K
    rows.append({"what": "loop_period", "calls": n, "cycles_min": loop["incl_min"],
                 "cycles_mean": loop["incl_total"] / n, "cycles_max": loop["incl_max"]})
    rows.append({"what": "loop_awake", "calls": n, "cycles_min": loop["cpu_min"],
                 "cycles_mean": loop["cpu_total"] / n, "cycles_max": loop["cpu_max"]})
    rows.append({"what": "loop_sensor_io", "calls": n,
                 "cycles_mean": sens["incl_total"] / n})

    print(f"emu-avr (ATmega328P @ 16 MHz, simavr), model {info.model_hash}, firmware "
          f"{'.'.join(map(str, info.firmware_version))}")
    print(f"{'what':<16}{'calls':>7}{'min':>11}{'mean':>13}{'max':>11}   us @16 MHz (mean)")
    labels = {"eq1": "eq. 1", "mlp": "MLP", "loop_period": "loop period",
              "loop_awake": "loop CPU awake", "loop_sensor_io": "loop I2C driver"}
    for r in rows:
        mn = r.get("cycles_min")
        mx = r.get("cycles_max")
        mean = float(r["cycles_mean"])  # type: ignore[arg-type]
        print(f"{labels[str(r['what'])]:<16}{r['calls']:>7}"
              f"{(str(mn) if mn is not None else '-'):>11}{mean:>13,.1f}"
              f"{(str(mx) if mx is not None else '-'):>11}   {us(mean):,.1f}")
    print(f"eq. 1 / MLP: cycles without interrupt handlers; 'with ISRs' means: "
          f"eq. 1 {rows[0]['with_isr_mean']:,.1f}, MLP {rows[1]['with_isr_mean']:,.1f}")
    print(f"per loop on the bus: {tx:.0f} transactions ({w_tx:.0f} writes), {nbytes:.0f} data "
          f"bytes; a real 400 kHz bus adds ~{bus_fix:,.0f} cycles ({us(bus_fix):,.0f} us) of "
          "SLA+W phases that simavr does not time")
    period = float(rows[2]["cycles_mean"])  # type: ignore[arg-type]
    print(f"loop rate: {F_CPU / period:,.1f} Hz simulated ({F_CPU / (period + bus_fix):,.1f} Hz "
          f"with the bus correction); {args.loops / wall:,.1f} records/s wall clock here")
    if args.json:
        out = {"board": "emu-avr", "f_cpu": F_CPU, "model_hash": info.model_hash,
               "rows": rows, "i2c_per_loop": {"transactions": tx, "write_transactions": w_tx,
                                              "data_bytes": nbytes,
                                              "sla_w_correction_cycles": bus_fix}}
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
