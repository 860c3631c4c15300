"""The firmware's C unit tests (firmware/tests/: COBS, CRC, receiver, dispatcher, drivers,
sensor cycle with faults, application) built and run under -fsanitize=undefined,address."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from smartcup.paths import firmware_dir


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_c_unit_tests_sanitized(cc: str, tmp_path: Path) -> None:
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} not installed (see .ci/setup)")
    res = subprocess.run(
        ["make", "-s", "-C", str(firmware_dir()), "host-tests", f"BUILD={tmp_path}",
         f"HOST_CC={cc}"], capture_output=True, text=True, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    assert " 0 failures" in out
    checks = int(out.split(" checks,")[0].split()[-1])
    assert checks > 100_000
