"""Where the ATmega328P's MLP cycles go: sc_mlp_predict per stage, cycle-exact (simavr).

    python benchmarks/bench_avr_profile.py [--opt=-Os|--opt=-O2] [--source sim|train|uniform]
                                           [--vectors N] [--model PATH] [--json PATH]

Builds the bench's AVR image of our core (the same sources and header as
``smartcup bench``) with ``SC_BENCH_MARK(id)`` defined as a write of ``id`` to GPIOR0
(sc_mlp.c's stage hooks; no code without the define), runs ``sc_mlp_predict`` on the
bench's vectors of one source, checks every result against the Python integer
reference, and prints the mean cycles of each stage (mark to mark: the input stage,
each layer's dense kernel from the previous mark, so with the C glue of the layer loop,
its requantisation, the atan2) and of the whole call (the
bench's ``cycles``, measured in the same run; each mark adds its own few cycles, so the
stages sum to a little more than a build without marks). Also prints, per layer, the
mean number of nonzero inputs, from the Python reference's trace. The bench's vectors
are 4-chamber ones: a model of another chamber count is refused.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np

MARK = "SC_BENCH_MARK(id)=(*(volatile uint8_t *)0x3E = (uint8_t)(id))"  # GPIOR0


def stage_name(a: int, b: int) -> str:
    if (a, b) == (0x10, 0x11):
        return "input stage"
    if b == 0x51:
        return "atan2 + body offset"
    if 0x20 <= b < 0x30:
        return f"layer {b - 0x20 + 1} dense"
    if 0x30 <= b < 0x40:
        return f"layer {b - 0x30 + 1} requantisation"
    return f"glue {a:#x}->{b:#x}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--opt", default="-Os", choices=["-Os", "-O2"], help="--opt=-O2 or -Os")
    ap.add_argument("--source", default="sim", choices=["sim", "train", "uniform"])
    ap.add_argument("--vectors", type=int, default=2000, help="vectors (default 2,000)")
    ap.add_argument("--model", type=Path, default=None,
                    help="model file (default: the committed default model)")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    args = ap.parse_args(argv)

    from smartcup.errors import SmartcupError
    from smartcup.hil.bench import avr, build, ours
    from smartcup.hil.bench.models import source_vectors_pa
    from smartcup.hil.bench.run import int_reference
    from smartcup.hil.ccore import core_src_dir
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path

    try:
        model = load_model(args.model or default_model_path())
        g = np.rint(source_vectors_pa(model, args.source, args.vectors) * 100).astype(np.int64)
        spec = avr.AvrCall("uint16_t sc_mlp_predict(const int32_t *g)", "sc_mlp_predict(buf)",
                           "int32_t", "uint16_t")
        image = avr.build_run_image(build.TARGETS["atmega328p"], args.opt, "profile",
                                    ours.core_sources(model), spec, g.shape[1],
                                    include_dirs=[core_src_dir()], defines=(MARK,))
        res = avr.run(image, spec, g)
        _, want = int_reference(model, g)
    except SmartcupError as exc:
        print(f"smartcup: error: {exc}", file=sys.stderr)
        return 1
    bad = [k for k in range(len(g)) if int(res.results[k]) != int(want[k])]
    if bad:
        print(f"smartcup: error: vector {bad[0]} gave {res.results[bad[0]]}, the Python "
              f"reference {int(want[bad[0]])}", file=sys.stderr)
        return 1
    stages: dict[str, list[int]] = {}
    for marks in res.marks:
        for (a, ca), (b, cb) in itertools.pairwise(marks):
            stages.setdefault(stage_name(a, b), []).append(cb - ca)
    total = float(np.mean(res.cycles))
    print(f"atmega328p {args.opt} sc_mlp_predict, source {args.source}, {len(g)} vectors "
          f"(bit-exact): {total:,.1f} cycles")
    rows = {name: float(np.mean(v)) for name, v in stages.items()}
    for name, mean in rows.items():
        print(f"  {name:28s} {mean:9,.1f}")
    print(f"  {'outside the marks':28s} {total - sum(rows.values()):9,.1f}")
    nnz = _nonzero_inputs(model, g)
    for layer, mean in enumerate(nnz, start=1):
        print(f"  layer {layer} nonzero inputs (mean) {mean:6.2f}")
    if args.json is not None:
        args.json.write_text(json.dumps({"opt": args.opt, "source": args.source,
                                         "vectors": len(g), "cycles": total, "stages": rows,
                                         "nonzero_inputs": nnz}, indent=1) + "\n")
    return 0


def _nonzero_inputs(model, g: np.ndarray) -> list[float]:
    """Mean nonzero inputs of each layer (for the input layer: inputs != 0), from the
    Python integer reference's trace (q0, then per hidden layer its sums and outputs)."""
    from smartcup.fixedpoint.quantize import int_model
    from smartcup.fixedpoint.reference import mlp_forward

    im = int_model(model)
    _, tr = mlp_forward(im, g, trace=True)
    assert tr is not None
    widths = [lay.w.shape[0] for lay in im.layers]
    pos, width = 0, im.n_in
    out = []
    for k, w_out in enumerate(widths):
        out.append(float(np.mean(np.count_nonzero(tr[:, pos:pos + width], axis=1))))
        if k + 1 < len(widths):  # skip the input and the sums: the outputs are next
            pos += width + w_out
            width = w_out
    return out


if __name__ == "__main__":
    sys.exit(main())
