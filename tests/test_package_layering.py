"""The Python layers depend one way: the core library (python/smartcup, apart from the CLI)
imports neither the code generator nor the harness; codegen renders from the core and
never imports the harness; the harness uses both; only the CLI sits on top.

Checked twice: statically (every import statement, top-level or inside a function) and by
importing every core module from the source tree with only python/ on the path."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "python" / "smartcup"


def _module_name(path: Path, base: Path, prefix: str) -> str:
    rel = path.relative_to(base).with_suffix("")
    parts = [prefix, *rel.parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, module: str) -> set[str]:
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def _core_files() -> list[tuple[Path, str]]:
    files = []
    for p in sorted(CORE.rglob("*.py")):
        rel = p.relative_to(CORE)
        if rel.parts[0] in ("commands",) or rel.name in ("cli.py", "__main__.py"):
            continue
        files.append((p, _module_name(p, CORE, "smartcup")))
    return files


def _offenders(files: list[tuple[Path, str]], forbidden: tuple[str, ...]) -> list[str]:
    bad = []
    for path, module in files:
        for name in sorted(_imports(path, module)):
            if any(name == f or name.startswith(f + ".") for f in forbidden):
                bad.append(f"{path.name} ({module}) imports {name}")
    return bad


def test_core_imports_neither_codegen_nor_hil() -> None:
    files = _core_files()
    assert len(files) > 30  # the walk found the library
    assert _offenders(files, ("smartcup.hil", "smartcup.codegen", "smartcup.commands",
                              "smartcup.cli")) == []


def test_codegen_imports_no_harness_and_no_cli() -> None:
    files = [(p, _module_name(p, ROOT / "codegen", "smartcup.codegen"))
             for p in sorted((ROOT / "codegen").rglob("*.py"))]
    assert files
    assert _offenders(files, ("smartcup.hil", "smartcup.commands", "smartcup.cli")) == []


def test_harness_imports_no_cli() -> None:
    files = [(p, _module_name(p, ROOT / "hil", "smartcup.hil"))
             for p in sorted((ROOT / "hil").rglob("*.py"))]
    assert files
    assert _offenders(files, ("smartcup.commands", "smartcup.cli")) == []


def test_the_checker_sees_a_forbidden_import(tmp_path: Path) -> None:
    """The static check resolves relative and function-level imports (so it can fail)."""
    pkg = tmp_path / "search"
    pkg.mkdir()
    f = pkg / "x.py"
    f.write_text("def f():\n    from ..hil import protocol\n    import smartcup.codegen.render\n")
    names = _imports(f, "smartcup.search.x")
    assert "smartcup.hil.protocol" in names and "smartcup.codegen.render" in names
    assert len(_offenders([(f, "smartcup.search.x")], ("smartcup.hil", "smartcup.codegen"))) >= 2


_IMPORT_ALL = r"""
import importlib, sys
# Only the source tree's python/ provides smartcup: drop the installed package's finder.
sys.meta_path = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
sys.path = [p for p in sys.path if not p.endswith(("__editable__", ".egg-link"))]
sys.path.insert(0, sys.argv[1])
for n in [m for m in list(sys.modules) if m == "smartcup" or m.startswith("smartcup.")]:
    del sys.modules[n]
import smartcup
assert smartcup.__file__.startswith(sys.argv[1]), smartcup.__file__
for name in sys.argv[2:]:
    importlib.import_module(name)
from smartcup.search import HapticSearch
print(HapticSearch.__module__)
try:
    import smartcup.hil
except ModuleNotFoundError:
    print("no harness")
"""


def test_source_tree_imports_every_core_module_with_only_python_on_the_path() -> None:
    modules = [m for _, m in _core_files()]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    res = subprocess.run([sys.executable, "-c", _IMPORT_ALL, str(ROOT / "python"), *modules],
                         capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    lines = res.stdout.splitlines()
    assert lines[0].startswith("smartcup.search")
    if lines[-1] != "no harness":
        pytest.fail("smartcup.hil was importable from python/ alone: " + res.stdout)
