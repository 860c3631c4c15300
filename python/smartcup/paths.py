"""Where the installed package keeps its non-Python parts.

pyproject.toml maps codegen/, hil/ and firmware/ of the repository into the
``smartcup`` package, so the same lookups work from a source checkout, an
editable install and a plain ``pip install .``.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def _mapped(subpackage: str, repo_dir: str) -> Path:
    import importlib.util

    spec = importlib.util.find_spec(f"smartcup.{subpackage}")
    if spec is not None and spec.submodule_search_locations:
        for loc in spec.submodule_search_locations:
            p = Path(loc)
            if p.is_dir():
                return p
    return PACKAGE_DIR.parent.parent / repo_dir


def firmware_dir() -> Path:
    """The firmware/ tree (PlatformIO project, C core, ports, Makefile)."""
    return _mapped("firmware", "firmware")


def codegen_dir() -> Path:
    """The codegen/ package (Jinja2 templates and their renderer)."""
    return _mapped("codegen", "codegen")


def data_dir() -> Path:
    """Data shipped with the package (the committed models)."""
    return PACKAGE_DIR / "data"


def default_model_path() -> Path:
    """The 4-chamber default: trained on many simulated cups and on search readings
    (docs/calibration.md, "The default model"); the firmware's committed header."""
    return data_dir() / "default_model.json"


def default_model_for(n_chambers: int) -> Path | None:
    """The shipped default of a cup of ``n_chambers``: :func:`default_model_path` for 4,
    the committed cups model of that count for 3 and 6 (``cups3_model.json``,
    ``cups6_model.json``, docs/usage.md), None for a count without one."""
    if n_chambers == 4:
        return default_model_path()
    p = data_dir() / f"cups{int(n_chambers)}_model.json"
    return p if p.is_file() else None


def paper_model_path() -> Path:
    """The paper's reproduction: the MLP trained on the default simulated sweep
    (``smartcup simulate --seed 0``); reproduces the paper's table (docs/usage.md)."""
    return data_dir() / "paper_model.json"


def cache_dir() -> Path:
    """Per-user build cache (compiled C core, firmware images), keyed by source hash."""
    import os

    base = os.environ.get("SMARTCUP_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "smartcup"
    )
    p = Path(base)
    p.mkdir(parents=True, exist_ok=True)
    return p
