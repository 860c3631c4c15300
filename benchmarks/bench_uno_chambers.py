"""The Uno image per chamber count: flash, static RAM and the stack never used.

    python benchmarks/bench_uno_chambers.py [--chambers 3,4,6,8]

For each chamber count N, builds the Uno image (``make -C firmware uno``) of a
format-2 header of a random N-chamber model (seeded) on ports 0..N-1 (N = 4 is the
committed header itself), prints its flash and
static RAM (``avr-size``), boots it on emu-avr and drives its deepest paths (a full
PREDICT batch of ``predict_max(N)`` vectors, SELFTEST, an averaging TARE, SET_MUX, the
``?`` status lines, the extended text line), then prints the stack bytes never used
(stack painting: INFO ``stack_unused``). The Uno has 2,048 bytes of RAM.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from smartcup import protocol_spec as spec
from smartcup.fixedpoint.testing import random_model
from smartcup.hil import launchers
from smartcup.hil import protocol as pr
from smartcup.hil.bench import uno
from smartcup.model.modelfile import save_model


def chamber_header(d: Path, n: int) -> Path | None:
    """A header directory for an n-chamber image (None for 4: the committed header): the
    format-2 header of a random n-chamber model (seeded) on ports 0..N-1."""
    if n == 4:
        return None
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"random{n}.json"
    save_model(random_model(40 + n, chambers=n), path)
    return launchers.model_header_dir(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--chambers", default="3,4,6,8", help="chamber counts (default 3,4,6,8)")
    args = ap.parse_args(argv)
    counts = [spec.check_chambers(int(v)) for v in args.chambers.split(",")]
    print("| chambers | flash (of 32,256) | static RAM (of 2,048) | stack never used |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            hdr = chamber_header(Path(tmp) / f"h{n}", n)
            with launchers.launch("emu-avr", model_header_dir=hdr) as eb:
                flash, ram = uno.image_sizes(eb.image)
                with pr.Device(eb.url, timeout=2.0, retries=3) as d:
                    d.sync()
                    uno.deepest_paths(d, n)
                    unused = uno.stack_unused(d)
            print(f"| {n} | {flash:,} B | {ram:,} B | {unused:,} B |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
