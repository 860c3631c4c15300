"""The C core's compile switches are listed once, in smartcup.h, each with its default:
every SC_ macro the core's sources test with #ifdef / #ifndef / defined() (include
guards and the model header's SC_MODEL_* apart) is in that list, and the list names
nothing the sources do not test."""

from __future__ import annotations

import re
from pathlib import Path

from smartcup.paths import firmware_dir

_DIRECTIVE = re.compile(r"^\s*#\s*(ifdef|ifndef|if|elif)\b(.*)$")
_DEFINED = re.compile(r"defined\s*\(?\s*(SC_\w+)")


def core_src_dir() -> Path:
    return firmware_dir() / "lib" / "smartcup" / "src"


def _tested_switches() -> set[str]:
    names: set[str] = set()
    for path in sorted(core_src_dir().iterdir()):
        if path.suffix not in (".c", ".h", ".S"):
            continue
        for line in path.read_text().splitlines():
            m = _DIRECTIVE.match(line)
            if m is None:
                continue
            kind, rest = m.groups()
            if kind in ("ifdef", "ifndef"):
                found = re.findall(r"^\s*(SC_\w+)", rest)
            else:
                found = _DEFINED.findall(rest)
            names.update(n for n in found
                         if not n.endswith("_H") and not n.startswith("SC_MODEL_"))
    return names


def _listed_switches() -> dict[str, str]:
    text = (core_src_dir() / "smartcup.h").read_text()
    start = text.index("---- compile switches")
    block = text[start:text.index("*/", start)]
    entries: dict[str, str] = {}
    name = ""
    for line in block.splitlines():
        m = re.match(r"^ \*   (SC_\w+)", line)
        if m:
            name = m.group(1)
            entries[name] = ""
        elif name and re.match(r"^ \*\s{20,}", line):
            entries[name] += line
        else:
            name = ""
    return entries


def test_every_switch_is_listed_once_in_smartcup_h() -> None:
    listed = _listed_switches()
    assert set(listed) == _tested_switches()
    assert "SC_USE_REF_KERNELS" in listed and "SC_TEST_FLIP_ROUNDING" in listed


def test_every_listed_switch_states_its_default() -> None:
    for name, text in _listed_switches().items():
        assert "Default:" in text, name


def test_no_other_core_file_tells_how_to_set_a_switch() -> None:
    """Other files refer to smartcup.h: none of them writes -DSC_<switch>."""
    names = _listed_switches()
    for path in sorted(core_src_dir().iterdir()):
        if path.name == "smartcup.h" or path.suffix not in (".c", ".h", ".S"):
            continue
        for line in path.read_text().splitlines():
            if "-D" in line and any(f"-D{n}" in line for n in names):
                raise AssertionError(f"{path.name}: {line.strip()}")
