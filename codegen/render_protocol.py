"""Render the serial protocol's numbers (codegen/protocol.toml) into C and Python.

    python -m smartcup.codegen.render_protocol [--check] [--root DIR]

writes, under the repository root ``DIR`` (default: the checkout this module lives in),

* ``firmware/src/app/sc_proto.h``  -- version, limits, commands, errors, faults, boards,
  INFO flags, the counters struct, and the byte offsets of every payload layout;
* ``firmware/src/app/sc_status.h`` -- the status word's bits;
* ``firmware/src/app/sc_cupstate.h`` -- the cup states, the cup byte's flags, the
  thresholds and the automatic tare's bounds;
* ``hil/protocol_spec.py``         -- the same numbers and layouts for the host.

``--check`` writes nothing and exits 1 if a file differs from its rendering. The output
is deterministic (no dates, no paths): the same spec gives byte-identical files.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

HERE = Path(__file__).resolve().parent
SPEC_PATH = HERE / "protocol.toml"
TEMPLATE_DIR = HERE / "templates"

#: Field types of a layout: (size in bytes, struct code, C type).
TYPES: dict[str, tuple[int, str, str]] = {
    "u8": (1, "B", "uint8_t"), "i8": (1, "b", "int8_t"),
    "u16": (2, "H", "uint16_t"), "i16": (2, "h", "int16_t"),
    "u32": (4, "I", "uint32_t"), "i32": (4, "i", "int32_t"),
    "char": (1, "s", "char"),
}

#: Output file (relative to the repository root) -> template.
OUTPUTS: dict[str, str] = {
    "firmware/src/app/sc_proto.h": "sc_proto.h.j2",
    "firmware/src/app/sc_status.h": "sc_status.h.j2",
    "firmware/src/app/sc_cupstate.h": "sc_cupstate.h.j2",
    "hil/protocol_spec.py": "protocol_spec.py.j2",
}


@dataclass(frozen=True)
class Field:
    name: str
    type: str
    count: int
    offset: int

    @property
    def size(self) -> int:
        return TYPES[self.type][0] * self.count

    @property
    def struct_code(self) -> str:
        code = TYPES[self.type][1]
        return f"{self.count}s" if code == "s" else (code if self.count == 1
                                                      else f"{self.count}{code}")


def load_spec(path: Path = SPEC_PATH) -> dict[str, Any]:
    with open(path, "rb") as f:
        spec = tomllib.load(f)
    return spec


def layout(fields: list[list[Any]]) -> list[Field]:
    out: list[Field] = []
    off = 0
    for name, typ, count in fields:
        if typ not in TYPES:
            raise ValueError(f"layout field {name}: unknown type {typ!r}")
        f = Field(str(name), str(typ), int(count), off)
        out.append(f)
        off += f.size
    return out


def c_literal(v: int, signed: bool = False) -> str:
    """A C99 literal, unsigned unless ``signed``; L where int may be 16 bits (AVR)."""
    suffix = ("" if signed else "u") + ("L" if v > 0x7FFF else "")
    return f"{v}{suffix}"


def _constants(section: dict[str, list[Any]]) -> list[tuple[str, int, str, bool]]:
    """Constants: [value, comment] or [value, comment, "signed"] (compared with int32)."""
    out = []
    for k, v in section.items():
        if len(v) == 3 and v[2] != "signed":
            raise ValueError(f"constant {k}: the third element may only be \"signed\"")
        out.append((k, int(v[0]), str(v[1]), len(v) == 3))
    return out


def _entries(section: dict[str, list[Any]]) -> list[tuple[str, int, str]]:
    return [(k, int(v[0]), str(v[1])) for k, v in section.items()]


def context(spec: dict[str, Any]) -> dict[str, Any]:
    layouts = {name: layout(fields) for name, fields in spec["layouts"].items()}
    faults = _entries(spec["faults"])
    return {
        "version": int(spec["version"]),
        "constants": _constants(spec["constants"]),
        "commands": _entries(spec["commands"]),
        "errors": _entries(spec["errors"]),
        "fault_targets": _entries(spec["fault_targets"]),
        "faults": faults,
        "fault_max": max(v for _, v, _ in faults),
        "status": _entries(spec["status"]),
        "cup_constants": _constants(spec["cup_constants"]),
        "cup_states": _entries(spec["cup_states"]),
        "cup_flags": _entries(spec["cup_flags"]),
        "info_flags": _entries(spec["info_flags"]),
        "text_commands": _entries(spec["text_commands"]),
        "sampling": _constants(spec["sampling"]),
        "mux": _constants(spec["mux"]),
        "boards": [(k, int(v[0]), str(v[1])) for k, v in spec["boards"].items()],
        "counters": [(str(n), str(c)) for n, c in spec["counters"]["order"]],
        "layouts": layouts,
        "layout_len": {n: sum(f.size for f in fs) for n, fs in layouts.items()},
    }


def _env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True)
    env.filters["c"] = c_literal
    env.filters["hex"] = lambda v, w=2: f"0x{int(v):0{w}X}"
    return env


def render_all(spec: dict[str, Any] | None = None) -> dict[str, str]:
    """{relative output path: text} for every output."""
    ctx = context(spec if spec is not None else load_spec())
    env = _env()
    return {rel: env.get_template(tpl).render(**ctx) for rel, tpl in OUTPUTS.items()}


def default_root() -> Path:
    """The checkout this module lives in (codegen/ sits at the repository root)."""
    return HERE.parent


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m smartcup.codegen.render_protocol",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a rendered file differs")
    ap.add_argument("--root", type=Path, default=None, help="repository root")
    args = ap.parse_args(argv)
    root = args.root or default_root()
    if not (root / "pyproject.toml").is_file() or not (root / "firmware").is_dir():
        print(f"render_protocol: error: {root} is not a smartcup checkout (no pyproject.toml "
              "or firmware/); run it from an editable install or pass --root", file=sys.stderr)
        return 2
    stale = []
    for rel, text in render_all().items():
        path = root / rel
        old = path.read_text() if path.exists() else None
        if old == text:
            continue
        stale.append(rel)
        if not args.check:
            path.write_text(text)
    if args.check and stale:
        print("render_protocol: out of date: " + ", ".join(stale), file=sys.stderr)
        return 1
    for rel in stale:
        print(f"wrote {rel}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
