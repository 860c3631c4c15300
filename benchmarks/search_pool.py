"""Pool ``smartcup search --json`` files of several seeds into one table per cell.

    python benchmarks/search_pool.py s0.json s1.json s2.json s3.json

Counts add up over the files (each cell keyed by method, controller, cup and step
length); the pooled rates are the pooled counts' ratios: ``seal %`` over the feasible
trials, ``moved %`` over the feasible trials that do not start sealed. Medians do not
pool and are left out.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("files", nargs="+")
    a = ap.parse_args()
    keys = ("trials", "infeasible", "start_sealed", "sealed", "sealed_unsealed_start")
    pooled: dict[tuple, dict[str, int]] = defaultdict(lambda: dict.fromkeys(keys, 0))
    seeds = []
    for f in a.files:
        with open(f) as fh:
            doc = json.load(fh)
        seeds.append(doc["seed"])
        for c in doc["cells"]:
            k = (c["method"], c["controller"], c["cup"], c["step_mm"])
            for n in keys:
                pooled[k][n] += int(c[n])
    print(f"seeds {', '.join(str(s) for s in seeds)}")
    print(f"{'method':8} {'controller':13} {'cup':6} {'step mm':>7} {'trials':>6} "
          f"{'infeas':>6} {'start':>5} {'sealed':>6} {'seal %':>6} {'moved %':>7}")
    for (m, c, cup, step), v in pooled.items():
        feas = v["trials"] - v["infeasible"]
        moved = feas - v["start_sealed"]
        rate = f"{100 * v['sealed'] / feas:.1f}" if feas else "-"
        mrate = f"{100 * v['sealed_unsealed_start'] / moved:.1f}" if moved else "-"
        print(f"{m:8} {c:13} {cup:6} {step:>7.2f} {v['trials']:>6} {v['infeasible']:>6} "
              f"{v['start_sealed']:>5} {v['sealed']:>6} {rate:>6} {mrate:>7}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
