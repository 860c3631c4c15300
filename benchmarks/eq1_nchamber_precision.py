"""Precision of the integer eq. 1 for n chambers against the float eq. 1.

Run:  python benchmarks/eq1_nchamber_precision.py [--vectors N] [--seed S] [--json PATH]

For each chamber count n = 3..8, N gauge vectors like a cup near a plate edge
(``smartcup.fixedpoint.testing.random_gauge_pa``: a common vacuum up to 70 hPa times a
per-chamber factor 0.05..1, rounded to cPa), the integer eq. 1 (the Python reference,
which the C core equals bit for bit) against the float eq. 1 of the same cPa, both
without dead-band. Prints, per range of the float |v| (Pa), the largest and the RMS
wrapped angle error in degrees, and the share of vectors in each range. It asserts
nothing (tests/fixedpoint/test_nchamber_integer.py checks the per-vector bound).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

BINS_PA = ((10.0, 100.0), (100.0, 1000.0), (1000.0, float("inf")))


def measure(n: int, vectors: int, seed: int) -> dict[str, object]:
    from smartcup.fixedpoint import reference as ref
    from smartcup.fixedpoint.testing import random_gauge_pa
    from smartcup.model.angles import wrapped_error_deg
    from smartcup.model.eq1 import eq1_vector, predict_eq1_deg

    rng = np.random.default_rng(seed + n)
    g = np.rint(random_gauge_pa(vectors, rng, chambers=n) * 100.0).astype(np.int64)
    got = ref.eq1_predict(g, 0).astype(np.float64) / 100.0
    phi = predict_eq1_deg(g / 100.0)
    vx, vy = eq1_vector(g / 100.0)
    mag = np.hypot(vx, vy)
    rows = []
    for lo, hi in BINS_PA:
        k = (mag >= lo) & (mag < hi)
        err = wrapped_error_deg(got[k], phi[k])
        rows.append({"v_pa": [lo, hi], "share": float(k.mean()),
                     "max_deg": float(err.max()) if k.any() else None,
                     "rms_deg": float(np.sqrt((err**2).mean())) if k.any() else None})
    return {"n": n, "bins": rows}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vectors", type=int, default=200_000, help="vectors per n (200,000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", metavar="PATH", help="write the figures as JSON")
    args = ap.parse_args()
    out = [measure(n, args.vectors, args.seed) for n in range(3, 9)]
    head = "".join(f" | |v| {lo:g}..{hi:g} Pa: max / rms deg (share)" for lo, hi in BINS_PA)
    print(f"n{head}")
    for r in out:
        cells = "".join(
            f" | {b['max_deg']:.3f} / {b['rms_deg']:.4f} ({100 * b['share']:.0f} %)"
            for b in r["bins"])  # type: ignore[attr-defined]
        print(f"{r['n']}{cells}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"vectors": args.vectors, "seed": args.seed, "rows": out}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
