"""The long on-device bit-exactness proof: `smartcup verify --board B --vectors N`.

    python benchmarks/bench_verify_device.py [--board emu-arm] [--vectors 250000] [--json PATH]

Runs the CLI's verify on one emulated board (booted with the default model's header) and
prints the figures of its JSON report: vectors, PREDICT frames, frames with SET_DEADBAND,
mismatches per method (eq. 1 and the MLP), the sensor path's mismatches, vectors/s and
the wall time. Exit status 1 when any mismatch is reported or verify fails.

CI runs the same proof at 40,000 vectors (tests/hil/test_emu_arm_cli.py: every boundary
group whole plus random vectors); this script is the 250,000-vector run, which takes
minutes under QEMU and moves with host load.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--board", default="emu-arm", help="emulated board (default emu-arm)")
    ap.add_argument("--vectors", type=int, default=250_000)
    ap.add_argument("--json", type=Path, default=None, help="also write these figures here")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="smartcup-verify-") as tmp:
        report = Path(tmp) / "verify.json"
        cmd = [sys.executable, "-m", "smartcup", "verify", "--board", args.board,
               "--vectors", str(args.vectors), "--json", str(report)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0 or not report.exists():
            sys.stderr.write(proc.stdout + proc.stderr)
            print(f"verify failed (exit {proc.returncode}) after {wall:.1f} s")
            return 1
        d = json.loads(report.read_text())
    sp = d.get("sensor_path") or {}
    figures = {
        "board": d["board"], "vectors": d["vectors"], "predict_frames": d["predict_frames"],
        "frames": d["frames"], "mismatches": d["mismatches"],
        "mismatches_model_based_int": d["methods"]["model_based_int"]["mismatches"],
        "mismatches_mlp_int": d["methods"]["mlp_int"]["mismatches"],
        "sensor_path_vectors": sp.get("vectors", 0),
        "sensor_path_mismatches": sp.get("mismatches", 0),
        "vectors_per_s": round(d["vectors"] / d["seconds"], 1) if d.get("seconds") else None,
        "wall_s": round(wall, 1),
    }
    print(f"verify --board {figures['board']}: {figures['vectors']:,} vectors in "
          f"{figures['predict_frames']:,} PREDICT frames ({figures['frames']:,} frames with "
          f"SET_DEADBAND)")
    print(f"  mismatches: {figures['mismatches']} (model_based_int "
          f"{figures['mismatches_model_based_int']}, mlp_int {figures['mismatches_mlp_int']}); "
          f"sensor path {figures['sensor_path_vectors']:,} vectors, "
          f"{figures['sensor_path_mismatches']} mismatches")
    print(f"  {figures['vectors_per_s']:,} vectors/s, wall {figures['wall_s']} s")
    if args.json is not None:
        args.json.write_text(json.dumps(figures, indent=2, sort_keys=True) + "\n")
    return 1 if figures["mismatches"] or figures["sensor_path_mismatches"] else 0


if __name__ == "__main__":
    sys.exit(main())
