"""Cortex-M instructions and flash of the C core at a git revision beside the working tree.

    python benchmarks/bench_compare_rev.py --rev REV [--source sim] [--n 2000] [--pool]

Builds ``firmware/lib/smartcup/src`` (``*.c``, ``*.S`` and its headers) as of REV
and as in the working tree with the committed model's header, counts eq. 1 and
sc_mlp_predict on the same vectors (smartcup.hil.bench.models.source_vectors_pa) with
the issued-instruction counter, checks every result against the Python integer
reference, and prints one line per (target, opt, revision): mean and max
instructions, and the bench-subset flash. ``--pool``: the vectors are the source's
whole pool instead (smartcup.hil.bench.models.source_pool_pa) and each figure is the
pool mean, the 95th percentile of 1,000 random n-vector draws' means and the
per-vector max (smartcup.hil.bench.draws), as the bench's draw rows.
"""

from __future__ import annotations

import argparse
import struct
import subprocess

import numpy as np

from smartcup.hil.bench import build, ours
from smartcup.hil.bench.armcount import ArmImage
from smartcup.hil.bench.draws import draw_stats
from smartcup.hil.bench.models import SOURCES, bench_model, source_pool_pa, source_vectors_pa
from smartcup.hil.bench.run import OURS_CALLS, OURS_PROTOS, int_reference
from smartcup.hil.ccore import core_src_dir
from smartcup.paths import firmware_dir


def core_at(rev: str, header: str) -> list[build.Source]:
    root = firmware_dir().parent
    names = subprocess.run(["git", "ls-tree", "--name-only", rev, "firmware/lib/smartcup/src/"],
                           capture_output=True, text=True, check=True, cwd=root).stdout.split()
    srcs = []
    for n in names:
        if n.endswith((".c", ".S", ".h")):  # the revision's own headers, found beside
            text = subprocess.run(["git", "show", f"{rev}:{n}"], capture_output=True,
                                  text=True, check=True, cwd=root).stdout
            srcs.append(build.Source(n.rsplit("/", 1)[-1], text))
    return [*srcs, build.Source("smartcup_model.h", header)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", required=True, help="git revision to compare with")
    ap.add_argument("--source", default="sim", choices=SOURCES)
    ap.add_argument("--n", type=int, default=2000, help="vectors (default 2000)")
    ap.add_argument("--pool", action="store_true",
                    help="measure the source's whole pool; print draw mean, p95, max")
    args = ap.parse_args()
    model = bench_model()
    g_pa = (source_pool_pa(model, args.source) if args.pool
            else source_vectors_pa(model, args.source, args.n))
    g = np.rint(g_pa * 100.0).astype(np.int64)
    want_eq1, want_mlp = int_reference(model, g)
    cores = {args.rev: core_at(args.rev, ours.model_header(model)),
             "worktree": ours.core_sources(model)}
    print(f"source {args.source}, n {args.n}" + (f", pool {len(g)}" if args.pool else ""))
    for tname in ("cortex-m4", "cortex-m0plus"):
        for opt in build.OPTS:
            for label, core in cores.items():
                im = build.build_image(build.TARGETS[tname], opt, "cmp-" + label[:12],
                                       [*core, build.entry_source(OURS_PROTOS, OURS_CALLS)],
                                       include_dirs=[] if label == args.rev
                                       else [core_src_dir()])
                a = ArmImage(im.elf)
                figs = []
                for fn, extra, want in (("sc_eq1_predict", [0], want_eq1),
                                        ("sc_mlp_predict", [], want_mlp)):
                    counts = []
                    for k, v in enumerate(g):
                        a.write(a.scratch, struct.pack("<4i", *v))
                        r = a.call(fn, [a.scratch, *extra])
                        if r.r0 != int(want[k]):
                            raise SystemExit(f"{label} {tname} {opt} {fn}: vector {k} differs")
                        counts.append(r.instructions)
                    if args.pool:
                        mean, p95, vmax = draw_stats(counts, args.n)
                        figs.append(f"{fn[3:]} {mean:8.1f} p95 {p95:8.1f} max {vmax:5.0f}")
                    else:
                        figs.append(f"{fn[3:]} {np.mean(counts):8.1f} max {max(counts):5d}")
                print(f"{tname:14s} {opt}  {label:10s}  {'  '.join(figs)}  "
                      f"flash {im.flash_ram()[0]}", flush=True)


if __name__ == "__main__":
    main()
