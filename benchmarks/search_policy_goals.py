"""The search policy against the issue's goals, paired trials (docs/search.md, "The search
policy", results).

    python benchmarks/search_policy_goals.py [--seeds 0,1,2,3] [--trials 500]
        [--policy PATH] [--steps-mm 1,0.5] [--methods policy,policy_int] [--json out.json]

The lab polygons, the default cup (``--cup 0``), 100 steps, R = 5 mm, the runner's trials
of every seed (the same as ``smartcup search --seed S --trials N``). For every step cap
L of ``--steps-mm`` (``smartcup search --step-mm L``) the cells: the anchor (eq1 /
plain), mlp / trek and, for each policy method, method / follow. Printed per cell and
pooled over the seeds: the feasible trials that do not start sealed (``moved``), the
seals among them (``moved %``), and on the moved trials that both the cell and the
anchor (and both the cell and trek) seal, the median steps of each.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from smartcup.model.modelfile import load_model
from smartcup.paths import default_model_path
from smartcup.search.methods import close_sources, make_sources
from smartcup.search.physics import PhysicsParams
from smartcup.search.runner import TrialResult, run_benchmark
from smartcup.search.worlds import WorldSource


def _paired(a: list[TrialResult], b: list[TrialResult]) -> tuple[int, float | None,
                                                                float | None]:
    both = [(x.steps, y.steps) for x, y in zip(a, b, strict=True)
            if x.feasible and not x.start_sealed and x.sealed and y.sealed]
    if not both:
        return 0, None, None
    s = np.array(both, dtype=float)
    return len(both), float(np.median(s[:, 0])), float(np.median(s[:, 1]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--trials", type=int, default=500)
    ap.add_argument("--policy", default=None)
    ap.add_argument("--steps-mm", default="1,0.5")
    ap.add_argument("--methods", default="policy,policy_int")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    caps = [float(c) for c in a.steps_mm.split(",")]
    pmethods = [m for m in a.methods.split(",") if m]
    model = load_model(default_model_path())
    rows: list[dict[str, Any]] = []
    pooled: dict[tuple[float, str], dict[str, list[TrialResult]]] = {}
    t0 = time.time()
    for cap in caps:
        for seed in seeds:
            src = make_sources(["eq1", "mlp", *pmethods], model, policy_path=a.policy)
            try:
                world = WorldSource("lab", 5.0)
                cells = {}
                for s, ctl in [(src[0], "plain"), (src[1], "trek")] + [(p, "follow")
                                                                       for p in src[2:]]:
                    c = run_benchmark(world, [s], [ctl], {}, a.trials, 100, seed,
                                      physics=PhysicsParams(), step_cap_mm=cap)[0]
                    cells[f"{s.name}/{ctl}"] = c.results
            finally:
                close_sources(src)
            for name, res in cells.items():
                pooled.setdefault((cap, name), {}).setdefault("res", []).extend(res)
                pooled[(cap, name)].setdefault("anchor", []).extend(cells["eq1/plain"])
                pooled[(cap, name)].setdefault("trek", []).extend(cells["mlp/trek"])
                rows.append(_row(cap, str(seed), name, res, cells["eq1/plain"],
                                 cells["mlp/trek"]))
    for (cap, name), d in pooled.items():
        rows.append(_row(cap, "pooled", name, d["res"], d["anchor"], d["trek"]))
    print(f"lab polygons, cup 0, 100 steps, seeds {a.seeds}, {a.trials} trials each "
          f"({time.time() - t0:.0f} s)")
    print(f"{'step':>4} {'seed':>6} {'cell':18} {'moved':>5} {'sealed':>6} {'moved %':>7} "
          f"{'both/anchor':>11} {'med':>5} {'anchor':>6} {'both/trek':>9} {'med':>5} "
          f"{'trek':>5}")
    for r in rows:
        def f(v: Any) -> str:
            return "-" if v is None else f"{v:g}"
        print(f"{r['step_cap_mm']:>4g} {r['seed']:>6} {r['cell']:18} {r['moved']:>5} "
              f"{r['sealed_moved']:>6} {100 * r['moved_rate']:>7.1f} {r['both_anchor']:>11} "
              f"{f(r['median_steps_vs_anchor']):>5} {f(r['anchor_median_steps']):>6} "
              f"{r['both_trek']:>9} {f(r['median_steps_vs_trek']):>5} "
              f"{f(r['trek_median_steps']):>5}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"seeds": seeds, "trials": a.trials, "rows": rows}, fh, indent=1)
    return 0


def _row(cap: float, seed: str, name: str, res: list[TrialResult], anchor: list[TrialResult],
         trek: list[TrialResult]) -> dict[str, Any]:
    moved = [r for r in res if r.feasible and not r.start_sealed]
    sealed = sum(1 for r in moved if r.sealed)
    na, ma, aa = _paired(res, anchor)
    nt, mt, tt = _paired(res, trek)
    return {"step_cap_mm": cap, "seed": seed, "cell": name, "moved": len(moved),
            "sealed_moved": sealed, "moved_rate": sealed / len(moved) if moved else 0.0,
            "both_anchor": na, "median_steps_vs_anchor": ma, "anchor_median_steps": aa,
            "both_trek": nt, "median_steps_vs_trek": mt, "trek_median_steps": tt}


if __name__ == "__main__":
    raise SystemExit(main())
