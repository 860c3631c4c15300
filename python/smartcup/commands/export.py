"""``smartcup export``: write a trained model in other forms (ONNX, ...).

Every output option comes from the exporter registry (:mod:`smartcup.codegen.exporters`):
``--onnx PATH`` (the float MLP as ONNX) and ``--header PATH`` (the fixed-point C header).
"""

from __future__ import annotations

import argparse

from smartcup.commands._common import add_doc_parser, add_model_option
from smartcup.errors import SmartcupError


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.codegen.exporters import EXPORTERS

    p = add_doc_parser(sub, "export", "export a trained model (ONNX, C header, ...)", __doc__)
    add_model_option(p)
    # Extension point: one option per registered exporter (smartcup.codegen.exporters.EXPORTERS).
    for ex in EXPORTERS.values():
        p.add_argument(ex.option, dest=f"export_{ex.dest}", metavar=ex.metavar, help=ex.help)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from smartcup.codegen.exporters import EXPORTERS
    from smartcup.model.modelfile import load_model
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
