"""Exact cycle counts of marked code regions on an AVR, from simavr (cycle accurate).

A small C runner linked with libsimavr (Debian's libsimavr-dev) loads an AVR ELF
image and watches three general-purpose I/O registers the bench harness writes:

- ``GPIOR0 = 1``: region start, ``GPIOR0 = 2``: region end (the runner keeps
  ``cycle(end) - cycle(start)``), ``GPIOR0 = 3``: end of one record (the runner
  prints ``R <cycles> <result bytes in hex>``), ``GPIOR0 = 0xFF``: done;
  ``GPIOR0 = m`` for 0x10 <= m <= 0xFE: a mark (the runner prints ``M <m> <cycle>``;
  the record that follows keeps its marks in order);
- ``GPIOR1 = b``: appends the byte b to the current record's result bytes;
- reading ``GPIOR2``: the next byte of the input file (0 past its end), so a
  harness can take any number of input vectors without holding them in flash.

Both markers are the same ``out`` instruction, so their own cycles cancel but
for a constant that the harness measures with an empty region and subtracts.
The runner is built once with the host compiler into the cache directory.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from smartcup.errors import SmartcupError
from smartcup.paths import cache_dir

RUNNER_C = r"""
/* smartcup bench: simavr region cycle counter (see smartcup/bench/avrcount.py). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_io.h>

#define GPIOR0 0x3E
#define GPIOR1 0x4A
#define GPIOR2 0x4B

static unsigned char *input;
static size_t n_input, pos_input;

static uint8_t on_gpior2(avr_t *avr, avr_io_addr_t addr, void *p) {
    (void)avr; (void)addr; (void)p;
    return pos_input < n_input ? input[pos_input++] : 0;
}

static avr_cycle_count_t t_start, t_region;
static unsigned char res[64];
static unsigned nres;
static int done;

static void on_gpior0(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *p) {
    (void)addr; (void)p;
    avr->data[GPIOR0] = v;
    if (v == 1) { t_start = avr->cycle; nres = 0; }
    else if (v == 2) { t_region = avr->cycle - t_start; }
    else if (v == 3) {
        printf("R %llu ", (unsigned long long)t_region);
        for (unsigned i = 0; i < nres; i++) printf("%02x", res[i]);
        printf("\n");
        nres = 0;
    } else if (v == 0xFF) { done = 1; }
    else if (v >= 0x10) { printf("M %u %llu\n", v, (unsigned long long)avr->cycle); }
}

static void on_gpior1(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *p) {
    (void)addr; (void)p;
    avr->data[GPIOR1] = v;
    if (nres < sizeof res) res[nres++] = v;
}

int main(int argc, char **argv) {
    if (argc != 5 && argc != 6) {
        fprintf(stderr, "usage: %s MCU FREQ ELF MAXCYCLES [INPUT]\n", argv[0]);
        return 2;
    }
    if (argc == 6) {
        FILE *f = fopen(argv[5], "rb");
        if (!f) { fprintf(stderr, "cannot read %s\n", argv[5]); return 2; }
        fseek(f, 0, SEEK_END);
        long len = ftell(f);
        fseek(f, 0, SEEK_SET);
        input = malloc(len > 0 ? (size_t)len : 1u);
        n_input = len > 0 ? fread(input, 1, (size_t)len, f) : 0;
        fclose(f);
    }
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[3], &fw) != 0) {
        fprintf(stderr, "cannot read %s\n", argv[3]);
        return 2;
    }
    avr_t *avr = avr_make_mcu_by_name(argv[1]);
    if (!avr) { fprintf(stderr, "unknown mcu %s\n", argv[1]); return 2; }
    avr_init(avr);
    avr->log = 0;
    avr->frequency = (uint32_t)strtoul(argv[2], NULL, 10);
    avr_load_firmware(avr, &fw);
    avr_register_io_write(avr, GPIOR0, on_gpior0, NULL);
    avr_register_io_write(avr, GPIOR1, on_gpior1, NULL);
    avr_register_io_read(avr, GPIOR2, on_gpior2, NULL);
    unsigned long long maxc = strtoull(argv[4], NULL, 10);
    int state = cpu_Running;
    while (!done && avr->cycle < maxc) {
        state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) break;
    }
    fflush(stdout);
    if (!done) {
        fprintf(stderr, "avr stopped before the done marker (state %d, cycle %llu)\n",
                state, (unsigned long long)avr->cycle);
        return 1;
    }
    return 0;
}
"""


@dataclass
class Record:
    cycles: int
    result: bytes
    marks: list[tuple[int, int]] = field(default_factory=list)
    """(mark, absolute cycle) of the marks written since the previous record."""


def runner_path() -> Path:
    """Build (once, cached by source hash) and return the runner executable."""
    digest = hashlib.sha256(RUNNER_C.encode()).hexdigest()[:16]
    out_dir = cache_dir() / "bench" / f"avrcount-{digest}"
    exe = out_dir / "sc_avrcount"
    if exe.exists():
        return exe
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SmartcupError("no host C compiler (cc) found: install gcc")
    out_dir.mkdir(parents=True, exist_ok=True)
    src = out_dir / "sc_avrcount.c"
    src.write_text(RUNNER_C)
    tmp = out_dir / "sc_avrcount.tmp"
    cmd = [cc, "-O2", "-o", str(tmp), str(src), "-lsimavr", "-lelf", "-lpthread", "-lutil"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        # Some libsimavr builds link libelf statically; retry without -lelf.
        cmd.remove("-lelf")
        proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SmartcupError(
            "cannot build the simavr cycle counter (install simavr and libsimavr-dev): "
            + proc.stderr.strip().splitlines()[-1 if proc.stderr.strip() else 0][:200]
        )
    tmp.replace(exe)
    return exe


def run_records(
    elf: Path, mcu: str = "atmega328p", freq: int = 16_000_000, max_cycles: int = 20_000_000_000,
    input_bytes: bytes | None = None,
) -> list[Record]:
    """Run an AVR image under the counter (``input_bytes``: what reads of GPIOR2 return);
    the records it printed, in order."""
    import tempfile

    exe = runner_path()
    cmd = [str(exe), mcu, str(freq), str(elf), str(max_cycles)]
    with tempfile.TemporaryDirectory() as td:
        if input_bytes is not None:
            inp = Path(td) / "input.bin"
            inp.write_bytes(input_bytes)
            cmd.append(str(inp))
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        msg = (proc.stderr.strip().splitlines() or ["no message"])[-1]
        raise SmartcupError(f"simavr run of {elf.name} failed: {msg}")
    records = []
    marks: list[tuple[int, int]] = []
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "M":
            marks.append((int(parts[1]), int(parts[2])))
        elif len(parts) >= 2 and parts[0] == "R":
            records.append(Record(int(parts[1]), bytes.fromhex(parts[2] if len(parts) > 2 else ""),
                                  marks))
            marks = []
    return records
