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
        help=f"model file (default: the committed default model, {default_model_path()})",
    )
