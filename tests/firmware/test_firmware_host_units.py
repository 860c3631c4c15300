"""The firmware's C unit tests (firmware/tests/: COBS, CRC, receiver, dispatcher, drivers,
sensor cycle with faults, application) built and run under -fsanitize=undefined,address:
on the committed 4-chamber model's image with gcc and clang, and on 3- and 6-chamber
images (the committed cups3 / cups6 models' format-2 headers) with gcc."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from smartcup.hil.launchers import model_header_dir
from smartcup.paths import data_dir, firmware_dir

#: (compiler, chamber count): 4 is the committed default model's image
CASES = [("gcc", 4), ("clang", 4), ("gcc", 3), ("gcc", 6)]


@pytest.mark.parametrize(("cc", "n"), CASES)
def test_c_unit_tests_sanitized(cc: str, n: int, tmp_path: Path) -> None:
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} not installed (see .ci/setup)")
    args = ["make", "-s", "-C", str(firmware_dir()), "host-tests", f"BUILD={tmp_path}",
            f"HOST_CC={cc}"]
    if n != 4:
        hdr = model_header_dir(data_dir() / f"cups{n}_model.json")
        assert hdr is not None
        args.append(f"MODEL_HEADER_DIR={hdr}")
    res = subprocess.run(args, capture_output=True, text=True, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    m = re.search(r"(\d+) checks, (\d+) failures, (\d+) chambers", out)
    assert m is not None, out[-3000:]
    checks, failures, chambers = (int(x) for x in m.groups())
    assert (failures, chambers) == (0, n)
    assert checks > 100_000
