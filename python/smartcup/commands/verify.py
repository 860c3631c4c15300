"""``smartcup verify``: bit-exactness of an engine against the Python integer reference.

    smartcup verify [--engine host] [--model PATH] [--vectors N] [--data CSV] [--layers]
                    [--json PATH] [--seed S]
    smartcup verify --port URL | --board emu-arm [--model PATH] [--vectors N] [--window N] ...

An engine is an integer predictor of smartcup.predictors: ``host`` (the default; the
host C core, the predictor ``c``), ``device`` (selected by ``--port``/``--board``) or
``int`` (the reference itself). Every engine runs the same path,
:func:`smartcup.verification.verify`. Exit status: 0 when every vector matched, 1 on any
mismatch, 2 on an error.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from smartcup import verification as ver
from smartcup.commands.train import seed_type

DEFAULT_ENGINE = "host"
"""The engine without --engine, --port or --board: the host C core (as it is printed)."""


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.hil.device_verify import add_device_options
    from smartcup.predictors import names

    p = sub.add_parser(
        "verify",
        help="prove the C core bit-exact with the Python integer reference",
        description="Compare an engine's integer outputs (eq. 1 and MLP; with --layers every "
        "intermediate) with the Python integer reference on boundary, dataset and random "
        "vectors. Exit 1 on any mismatch.",
    )
    p.add_argument("--engine", default=None, metavar="NAME",
                   help=f"engine to verify: {', '.join(names('integer', aliases=True))} "
                   "(default: host, the C core built with the host compiler; --port/--board "
                   "select device)")
    p.add_argument("--model", type=Path, default=None,
                   help="model file (default: the committed default model)")
    p.add_argument("--vectors", type=int, default=None, metavar="N",
                   help="total number of vectors (default 1,000,000, on a device 20,000; "
                   "boundaries and --data samples first, random vectors fill up to N)")
    p.add_argument("--data", type=Path, default=None, metavar="CSV",
                   help="also verify every sample of this dataset (always all of them, even "
                   "beyond N)")
    p.add_argument("--layers", action="store_true",
                   help="compare every intermediate of the MLP (trace), not only the outputs")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write a JSON summary")
    p.add_argument("--seed", type=seed_type, default=0,
                   help="seed of the random vectors (default 0)")
    p.add_argument("--define", action="append", metavar="MACRO", help=argparse.SUPPRESS)
    add_device_options(p)
    p.set_defaults(func=run)


def load_int_model(path: Path | None):
    """Model file (default: the committed default model) -> (float model, int model)."""
    from smartcup.errors import SmartcupError
    from smartcup.fixedpoint.quantize import int_model
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path

    mp = path or default_model_path()
    if path is None and not mp.exists():
        raise SmartcupError(f"no default model at {mp}: pass --model PATH")
    model = load_model(mp)
    return model, int_model(model)


def run(args: argparse.Namespace) -> int:
    from smartcup.errors import SmartcupError
    from smartcup.predictors import OpenOptions, get

    device = bool(args.port or args.board)
    name = args.engine or ("device" if device else DEFAULT_ENGINE)
    pred = get(name, kind="integer")
    if device and not pred.device:
        raise SmartcupError(f"--port/--board select the device engine, not {name}")
    n = pred.verify_vectors if args.vectors is None else args.vectors
    if n < 0:
        raise SmartcupError("--vectors must be >= 0")
    if n == 0 and args.data is None and not pred.device:
        # 0 vectors would "pass" without comparing anything.
        raise SmartcupError("--vectors 0 without --data: nothing to verify (give N >= 1)")
    model, im = load_int_model(args.model)
    dataset = None
    if args.data is not None:
        from smartcup.dataset.table import load_data

        # CSV, or the lab's .mat logs, as everywhere a dataset is read
        dataset = load_data(args.data, require_labels=False)
    vectors = ver.generate_vectors(n, seed=args.seed, im=im, dataset=dataset)
    options = OpenOptions(model_path=str(args.model) if args.model else None,
                          defines=tuple(args.define or ()), port=args.port, board=args.board,
                          window=args.window, sensor_vectors=args.sensor_vectors)
    with pred.open(model, options, as_name=name) as engine:
        res, rep = ver.verify(engine, im, vectors, layers=args.layers, seed=args.seed)
    ver.print_report(res, rep, args.layers)
    if args.json is not None:
        from smartcup.model.modelfile import atomic_write_bytes

        atomic_write_bytes(args.json,
                           (json.dumps(ver.report_json(res, rep), indent=1) + "\n").encode())
    return 1 if res.mismatches or rep.failed else 0
