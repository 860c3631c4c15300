"""The firmware application's structure (docs/firmware.md, "The application's layers"):
includes only go down the layers, and the only state is the one sc_app_t that app.c owns
(plus app_core.c's private trace buffer and sc_policy.c's private history of the search
policy): no object with external linkage anywhere in
src/app/, checked on the compiled objects."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from smartcup.paths import firmware_dir

FW = firmware_dir()
APP = FW / "src" / "app"

#: Layer of every header of src/app/ (and hal.h); a file may include its own layer or lower.
LAYER = {
    "sc_proto.h": 0, "sc_status.h": 0, "sc_cupstate.h": 0, "sc_bytes.h": 0, "sc_version.h": 0,
    "cobs.h": 0, "crc16.h": 0, "hal.h": 0, "smartcup.h": 0, "smartcup_model.h": 0, "sc_cup.h": 0,
    "sc_chambers.h": 0,
    "sc_mlp.c": 0,  # the core's MLP driver, compiled again by sc_policy.c
    "mprls.h": 1, "pca9546a.h": 1, "app_core.h": 1, "sc_policy.h": 1,
    "sensors.h": 2, "frame.h": 2,
    "app_state.h": 3,
    "dispatch.h": 4,
    "app.h": 5,
}
#: Layer of every source file.
SOURCE_LAYER = {
    "cobs.c": 0, "crc16.c": 0, "mprls.c": 1, "pca9546a.c": 1, "app_core.c": 1, "sc_policy.c": 1,
    "sensors.c": 2, "frame.c": 2, "dispatch.c": 4, "app.c": 5,
}


def includes(path: Path) -> list[str]:
    return [Path(m).name for m in re.findall(r'^#include "([^"]+)"', path.read_text(), re.M)]


def test_every_file_has_a_layer() -> None:
    assert {p.name for p in APP.glob("*.c")} == set(SOURCE_LAYER)
    assert {p.name for p in APP.glob("*.h")} <= set(LAYER)
    assert not (APP / "app_internal.h").exists()


def test_includes_only_go_down() -> None:
    for path in [*APP.glob("*.c"), *APP.glob("*.h")]:
        own = SOURCE_LAYER[path.name] if path.suffix == ".c" else LAYER[path.name]
        for inc in includes(path):
            if path.suffix == ".c" and inc == path.with_suffix(".h").name:
                continue  # a source file's own header
            assert LAYER[inc] <= own, f"{path.name} (layer {own}) includes {inc} ({LAYER[inc]})"


def test_the_only_state_is_the_app_struct(tmp_path: Path) -> None:
    cc = shutil.which("gcc") or shutil.which("cc")
    nm = shutil.which("nm")
    if cc is None or nm is None:
        pytest.fail("gcc and nm needed")
    state: dict[str, set[str]] = {}
    for src in sorted(APP.glob("*.c")):
        obj = tmp_path / (src.stem + ".o")
        subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1",
                        "-fno-common", f"-I{FW / 'src'}", f"-I{APP}",
                        f"-I{FW / 'lib' / 'smartcup' / 'src'}", f"-I{FW / 'include'}",
                        "-c", str(src), "-o", str(obj)], check=True, capture_output=True)
        out = subprocess.run([nm, str(obj)], check=True, capture_output=True, text=True).stdout
        syms = [line.split() for line in out.splitlines() if len(line.split()) == 3]
        exported = [n for _, t, n in syms if t in "BDCG"]
        assert not exported, f"{src.name} exports data objects {exported}"
        private = {n.split(".")[0] for _, t, n in syms if t in "bdg"}
        if private:
            state[src.name] = private
    assert state == {"app.c": {"app"}, "app_core.c": {"trace_buf"}}
    # the image's policy (POLICY_HEADER_DIR): its history, private to sc_policy.c
    obj = tmp_path / "sc_policy_on.o"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1",
                    "-fno-common", "-DSC_HAVE_POLICY=1", f"-I{FW / 'lib' / 'smartcup' / 'src'}",
                    f"-I{FW / 'include' / 'policy'}", "-c", str(APP / "sc_policy.c"),
                    "-o", str(obj)], check=True, capture_output=True)
    out = subprocess.run([nm, str(obj)], check=True, capture_output=True, text=True).stdout
    syms = [line.split() for line in out.splitlines() if len(line.split()) == 3]
    assert not [n for _, t, n in syms if t in "BDCG"]
    assert {n.split(".")[0] for _, t, n in syms if t in "bdg"} == {"pol_g", "pol_k", "pol_frames"}
