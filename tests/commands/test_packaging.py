"""A plain (non-editable) `pip install .` must carry everything the CLI needs."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("git") is None:
        pytest.skip("git not available")
    work = tmp_path_factory.mktemp("pkg")
    src = work / "src"
    # Install from the tracked files only, as a clean clone would.
    files = subprocess.run(
        ["git", "ls-files", "-z"], cwd=REPO, check=True, capture_output=True
    ).stdout.split(b"\0")
    for name in filter(None, files):
        rel = Path(os.fsdecode(name))
        if not (REPO / rel).is_file():
            continue
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, src / rel)
    target = work / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(src),
        ],
        check=True,
        capture_output=True,
    )
    return target


def _run(target: Path, code: str) -> str:
    env = dict(os.environ, PYTHONPATH=str(target))
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=target.parent,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return out.stdout


def test_cli_help_from_plain_install(installed: Path) -> None:
    out = _run(
        installed,
        "import sys; from smartcup.cli import main; sys.argv=['smartcup','--help']; main()",
    )
    assert "COMMAND" in out or "usage" in out


def test_resources_come_from_the_installed_package(installed: Path) -> None:
    out = _run(
        installed,
        "from smartcup import paths; print(paths.firmware_dir()); print(paths.codegen_dir())",
    )
    fw, cg = (Path(p) for p in out.split())
    assert str(installed) in str(fw) and str(installed) in str(cg)
    assert (fw / "Makefile").is_file()
    assert (fw / "src" / "hal.h").is_file()
    tracked = subprocess.run(
        ["git", "ls-files", "firmware"], cwd=REPO, check=True, capture_output=True, text=True
    ).stdout.split()
    wanted = [t for t in tracked if t.endswith((".c", ".h", ".cpp", ".mk", ".ld"))]
    missing = [t for t in wanted if not (fw / Path(t).relative_to("firmware")).is_file()]
    assert missing == []


def test_every_tracked_package_file_is_installed(installed: Path) -> None:
    tracked = subprocess.run(
        ["git", "ls-files", "python/smartcup", "codegen", "hil"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    roots = {
        "python/smartcup": installed / "smartcup",
        "codegen": installed / "smartcup" / "codegen",
        "hil": installed / "smartcup" / "hil",
    }
    missing = []
    for t in tracked:
        if not t.endswith((".py", ".j2", ".json")):
            continue
        for prefix, root in roots.items():
            if t.startswith(prefix + "/"):
                if not (root / t[len(prefix) + 1 :]).is_file():
                    missing.append(t)
                break
    assert missing == []
