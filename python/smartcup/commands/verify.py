"""``smartcup verify``: bit-exactness of an engine against the Python integer reference.

    smartcup verify --engine host [--model PATH] [--vectors N] [--data CSV] [--layers]
                    [--json PATH] [--seed S]
    smartcup verify --port URL | --board emu-arm [--model PATH] [--vectors N] [--window N] ...

The vector set, engines and comparison live in smartcup.verification; an engine
registered there (``register_engine``) is selectable with ``--engine``. Device engines
add their own options (e.g. ``--port``/``--board``) in :func:`add_engine_options` and
read them from the ``options`` dict built by :func:`engine_options`.
Exit status: 0 when every vector matched, 1 on any mismatch, 2 on an error.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from smartcup import verification as ver
from smartcup.commands.train import seed_type


def add_engine_options(p: argparse.ArgumentParser) -> None:
    """Engine-specific options (device engines add --port/--board here)."""
    from smartcup.hil.device_verify import add_device_options

    add_device_options(p)


def engine_options(args: argparse.Namespace) -> dict[str, Any]:
    """Options handed to the engine factory."""
    return {"defines": tuple(getattr(args, "define", None) or ())}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "verify",
        help="prove the C core bit-exact with the Python integer reference",
        description="Compare an engine's integer outputs (eq. 1 and MLP; with --layers every "
        "intermediate) with the Python integer reference on boundary, dataset and random "
        "vectors. Exit 1 on any mismatch.",
    )
    p.add_argument("--engine", default="host", choices=sorted(ver.ENGINES),
                   help="engine to verify (default: host, the C core built with the host compiler)")
    p.add_argument("--model", type=Path, default=None,
                   help="model file (default: the committed default model)")
    p.add_argument("--vectors", type=int, default=ver.DEFAULT_VECTORS, metavar="N",
                   help="total number of vectors (default 1,000,000; boundaries and --data "
                   "samples first, random vectors fill up to N)")
    p.add_argument("--data", type=Path, default=None, metavar="CSV",
                   help="also verify every sample of this dataset (always all of them, even "
                   "beyond N)")
    p.add_argument("--layers", action="store_true",
                   help="compare every intermediate of the MLP (trace), not only the outputs")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write a JSON summary")
    p.add_argument("--seed", type=seed_type, default=0,
                   help="seed of the random vectors (default 0)")
    p.add_argument("--define", action="append", metavar="MACRO", help=argparse.SUPPRESS)
    add_engine_options(p)
    p.set_defaults(func=run)


def load_int_model(path: Path | None):
    """Model file (default: the committed default model) -> (float model, int model)."""
    from smartcup.errors import SmartcupError
    from smartcup.fixedpoint.quantize import quantize
    from smartcup.modelfile import load_model
    from smartcup.paths import default_model_path

    mp = path or default_model_path()
    if path is None and not mp.exists():
        raise SmartcupError(f"no default model at {mp}: pass --model PATH")
    model = load_model(mp)
    return model, quantize(model)


def run(args: argparse.Namespace) -> int:
    from smartcup.errors import SmartcupError

    if getattr(args, "port", None) or getattr(args, "board", None):
        from smartcup.hil.device_verify import device_run

        return device_run(args)  # --port/--board: the device engine
    if args.vectors is None:
        args.vectors = ver.DEFAULT_VECTORS
    if args.vectors < 0:
        raise SmartcupError("--vectors must be >= 0")
    if args.vectors == 0 and args.data is None:
        # 0 vectors would "pass" without comparing anything.
        raise SmartcupError("--vectors 0 without --data: nothing to verify (give N >= 1)")
    _, im = load_int_model(args.model)
    dataset = None
    if args.data is not None:
        from smartcup.dataset import load_data

        # CSV, or the lab's .mat logs, as everywhere a dataset is read
        dataset = load_data(args.data, require_labels=False)
    vectors = ver.generate_vectors(args.vectors, seed=args.seed, im=im, dataset=dataset)
    engine = ver.ENGINES[args.engine](im, engine_options(args))
    try:
        res = ver.run_verification(engine, im, vectors, layers=args.layers)
    finally:
        engine.close()
    what = ver.checked_outputs(args.layers)
    print(f"verify --engine {res.engine}: model {res.model_hash}, {res.vectors} vectors "
          f"({what})")
    print("  " + res.mismatch_summary())
    print(f"  {res.vectors_per_s:,.0f} vectors/s ({res.seconds:.2f} s)")
    if res.first is not None:
        print("  " + res.first.describe(), file=sys.stderr)
    if args.json is not None:
        from smartcup.modelfile import atomic_write_bytes

        atomic_write_bytes(args.json, (json.dumps(res.to_json(), indent=1) + "\n").encode())
    return 1 if res.mismatches else 0
