"""``smartcup export``: write a trained model in other forms (ONNX, ...).

Every output option comes from the exporter registry
(:func:`smartcup.engines.register_exporter`): ``--onnx PATH`` is built in; the
integer path's plugin adds ``--header PATH`` (see smartcup.engines).
"""

from __future__ import annotations

import argparse

from smartcup.errors import SmartcupError


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.engines import EXPORTERS, load_plugins
    from smartcup.paths import default_model_path

    load_plugins()
    p = sub.add_parser(
        "export",
        help="export a trained model (ONNX, C header, ...)",
        description=__doc__.split(": ", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--model",
        default=None,
        metavar="PATH",
        help=f"model file (default: the committed default model, {default_model_path()})",
    )
    # Extension point: one option per registered exporter (smartcup.engines.EXPORTERS).
    for ex in EXPORTERS.values():
        p.add_argument(ex.option, dest=f"export_{ex.dest}", metavar=ex.metavar, help=ex.help)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from smartcup.engines import EXPORTERS
    from smartcup.modelfile import load_model
    from smartcup.paths import default_model_path

    chosen = [(ex, getattr(args, f"export_{ex.dest}", None)) for ex in EXPORTERS.values()]
    chosen = [(ex, out) for ex, out in chosen if out]
    if not chosen:
        opts = " / ".join(f"{ex.option} {ex.metavar}" for ex in EXPORTERS.values())
        raise SmartcupError(f"nothing to export: give {opts}")
    model_path = str(args.model or default_model_path())
    model = load_model(model_path)
    for ex, out in chosen:
        print(ex.fn(model, model_path, out, args))
    return 0
