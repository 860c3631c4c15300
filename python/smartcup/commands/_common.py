"""Argparse pieces shared by several subcommands."""

from __future__ import annotations

import argparse


def add_doc_parser(sub: argparse._SubParsersAction, name: str, help: str,
                   doc: str) -> argparse.ArgumentParser:
    """A subparser whose description is the module docstring ``doc`` after its ``: ``."""
    return sub.add_parser(
        name,
        help=help,
        description=doc.split(": ", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def add_model_option(p: argparse.ArgumentParser) -> None:
    """``--model PATH``, defaulting (None) to the committed default model."""
    from smartcup.paths import default_model_path

    p.add_argument(
        "--model",
        default=None,
        metavar="PATH",
        help=f"model file (default: the committed default model of the data's chamber "
        f"count: {default_model_path()} for 4, cups3_model.json / cups6_model.json beside "
        "it for 3 / 6)",
    )


def default_model_or_error(n_chambers: int) -> str:
    """The shipped default model of ``n_chambers`` (a path), or a one-line error."""
    from smartcup.errors import SmartcupError
    from smartcup.paths import default_model_for

    p = default_model_for(n_chambers)
    if p is None:
        raise SmartcupError(f"no committed model for {n_chambers} chambers: pass --model PATH "
                            "(e.g. from 'smartcup train' on a recording of that cup)")
    return str(p)
