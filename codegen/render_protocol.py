"""Render the serial protocol's numbers (codegen/protocol.toml) into C and Python.

    python -m smartcup.codegen.render_protocol [--check] [--root DIR]

writes, under the repository root ``DIR`` (default: the checkout this module lives in),

* ``firmware/src/app/sc_proto.h``  -- version, limits, commands, errors, faults, boards,
  INFO flags, the counters struct, and the byte offsets of every payload layout;
* ``firmware/src/app/sc_status.h`` -- the status word's bits;
* ``firmware/src/app/sc_cupstate.h`` -- the cup states, the cup byte's flags, the
  thresholds and the automatic tare's bounds;
* ``python/smartcup/protocol_spec.py``       -- the same numbers and layouts for the host
  (:data:`PYTHON_SPEC`), with every command's request and reply forms (``PAYLOADS``);
* the payload tables of ``docs/protocol.md``, between its ``payloads`` markers.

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

from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN, N_CHAMBERS_PAPER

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

#: The chamber count of a 4-chamber image: the Python module's plain layout constants
#: (``RECORD_LEN``, ...) are its numbers; every chamber count is checked.
N_DEFAULT = N_CHAMBERS_PAPER
N_RANGE = range(N_CHAMBERS_MIN, N_CHAMBERS_MAX + 1)

#: The rendered Python module (relative to the repository root).
PYTHON_SPEC = "python/smartcup/protocol_spec.py"

#: Output file (relative to the repository root) -> template.
OUTPUTS: dict[str, str] = {
    "firmware/src/app/sc_proto.h": "sc_proto.h.j2",
    "firmware/src/app/sc_status.h": "sc_status.h.j2",
    "firmware/src/app/sc_cupstate.h": "sc_cupstate.h.j2",
    PYTHON_SPEC: "protocol_spec.py.j2",
}

#: The document whose payload tables are rendered (between the two marker lines).
DOC = "docs/protocol.md"
DOC_BEGIN = "<!-- payload tables: rendered from codegen/protocol.toml, do not edit -->"
DOC_END = "<!-- end of the rendered payload tables -->"


#: The symbolic count of a per-chamber array in a layout: the image's chamber count N
#: (INFO ``dims[0]``). C gets it as the macro ``SC_N_CH``, Python as the argument ``n``.
PER_CHAMBER = "N"


@dataclass(frozen=True)
class Field:
    """One field: ``count`` elements, or ``per_chamber`` (count N); its offset is
    ``offset + offset_n * N`` bytes."""

    name: str
    type: str
    count: int
    offset: int
    per_chamber: bool = False
    offset_n: int = 0

    @property
    def elem(self) -> int:
        return TYPES[self.type][0]

    @property
    def size(self) -> int:
        """Bytes for N = 4 (``size_at`` for any N)."""
        return self.size_at(N_DEFAULT)

    def size_at(self, n: int) -> int:
        return self.elem * (n if self.per_chamber else self.count)

    def count_at(self, n: int) -> int:
        return n if self.per_chamber else self.count

    def offset_at(self, n: int) -> int:
        return self.offset + self.offset_n * n

    @property
    def struct_code(self) -> str:
        return self.struct_code_at(N_DEFAULT)

    def struct_code_at(self, n: int) -> str:
        code, count = TYPES[self.type][1], self.count_at(n)
        return f"{count}s" if code == "s" else (code if count == 1 else f"{count}{code}")

    @property
    def c_offset(self) -> str:
        """The offset as a C expression of SC_N_CH."""
        return c_linear(self.offset, self.offset_n)

    @property
    def count_text(self) -> str:
        return PER_CHAMBER if self.per_chamber else str(self.count)


def load_spec(path: Path = SPEC_PATH) -> dict[str, Any]:
    with open(path, "rb") as f:
        spec = tomllib.load(f)
    return spec


def layout(fields: list[list[Any]]) -> list[Field]:
    """A layout's fields with their offsets; a count ``"N"`` is per chamber."""
    out: list[Field] = []
    off = off_n = 0
    for name, typ, count in fields:
        if typ not in TYPES:
            raise ValueError(f"layout field {name}: unknown type {typ!r}")
        per = count == PER_CHAMBER
        if not per and isinstance(count, (str, bool)):
            raise ValueError(f"layout field {name}: count {count!r} is neither a number "
                             f"nor {PER_CHAMBER!r}")
        f = Field(str(name), str(typ), 1 if per else int(count), off, per, off_n)
        out.append(f)
        if per:
            off_n += f.elem
        else:
            off += f.size
    return out


def layout_len(fields: list[Field]) -> tuple[int, int]:
    """A layout's length as (a, b): a + b * N bytes."""
    return (sum(f.elem * f.count for f in fields if not f.per_chamber),
            sum(f.elem for f in fields if f.per_chamber))


def c_linear(a: int, b: int) -> str:
    """a + b * SC_N_CH as a C expression (a plain literal when b is 0)."""
    if b == 0:
        return f"{a}u"
    return f"({a}u + {b}u * SC_N_CH)" if a else f"({b}u * SC_N_CH)"


@dataclass(frozen=True)
class Form:
    """One allowed form of a payload: no bytes (``layout`` None, ``any_bytes`` False), any
    bytes, a layout, or a layout followed by ``item`` layouts counted by ``count_field``."""

    text: str
    layout: str | None = None
    item: str | None = None
    count_field: str | None = None
    any_bytes: bool = False


def parse_form(text: str, layouts: dict[str, list[Field]]) -> Form:
    t = text.strip()
    if t == "":
        return Form(t)
    if t == "bytes":
        return Form(t, any_bytes=True)
    head, plus, rest = t.partition("+")
    head = head.strip()
    if head not in layouts:
        raise ValueError(f"payload form {text!r}: unknown layout {head!r}")
    if not plus:
        return Form(t, layout=head)
    item, star, field = (x.strip() for x in rest.partition("*"))
    if item not in layouts or not star or field not in {f.name for f in layouts[head]}:
        raise ValueError(f"payload form {text!r}: expected 'LAYOUT + ITEM * FIELD'")
    return Form(t, layout=head, item=item, count_field=field)


#: The spec's sections of named numbers.
CONSTANT_SECTIONS = ("constants", "cup_constants", "sampling", "mux")


def resolve_constants(spec: dict[str, Any]) -> dict[str, int]:
    """Every constant of [constants], [cup_constants], [sampling] and [mux] as a number: a
    value naming another constant takes that constant's number (one level)."""
    raw = {k: v[0] for sec in CONSTANT_SECTIONS for k, v in spec.get(sec, {}).items()}
    out: dict[str, int] = {}
    for k, v in raw.items():
        if isinstance(v, str):
            ref = raw.get(v)
            if not isinstance(ref, int):
                raise ValueError(f"constant {k}: {v!r} is not a constant with a number")
            out[k] = ref
        else:
            out[k] = int(v)
    return out


def c_literal(v: int, signed: bool = False) -> str:
    """A C99 literal, unsigned unless ``signed``; L where int may be 16 bits (AVR)."""
    suffix = ("" if signed else "u") + ("L" if v > 0x7FFF else "")
    return f"{v}{suffix}"


def _constants(section: dict[str, list[Any]], values: dict[str, int]
               ) -> list[tuple[str, int, str, bool]]:
    """Constants: [value, comment] or [value, comment, "signed"] (compared with int32);
    a value naming another constant is that constant's number, said in the comment."""
    out = []
    for k, v in section.items():
        if len(v) == 3 and v[2] != "signed":
            raise ValueError(f"constant {k}: the third element may only be \"signed\"")
        comment = str(v[1]) if not isinstance(v[0], str) else f"= {v[0]}: {v[1]}"
        out.append((k, values[k], comment, len(v) == 3))
    return out


def _entries(section: dict[str, list[Any]]) -> list[tuple[str, Any, str]]:
    """[value, comment] entries; a value may be "N", the chamber count (fault targets)."""
    return [(k, v[0] if v[0] == PER_CHAMBER else int(v[0]), str(v[1]))
            for k, v in section.items()]


def sizes_at(layouts: dict[str, list[Field]], n: int) -> dict[str, int]:
    """Every layout's length in bytes for an image of ``n`` chambers."""
    return {name: sum(f.size_at(n) for f in fs) for name, fs in layouts.items()}


def predict_max_at(values: dict[str, int], sizes: dict[str, int]) -> int:
    """PREDICT's batch bound: the most vectors whose request fits MAX_PAYLOAD."""
    return (values["MAX_PAYLOAD"] - sizes["predict_request"]) // sizes["predict_vector"]


def payloads(spec: dict[str, Any], layouts: dict[str, list[Field]]
             ) -> dict[str, dict[str, list[Form]]]:
    """{command: {"request": forms, "reply": forms}} for every command, checked for every
    chamber count N: each form parses, the forms of one direction differ in length
    (fixed-length forms), the largest PREDICT batch (at least one vector) fits both ways,
    the TRACE window fits."""
    table = spec.get("payloads", {})
    if set(table) != set(spec["commands"]):
        missing = sorted(set(spec["commands"]) ^ set(table))
        raise ValueError(f"[payloads] and [commands] differ: {', '.join(missing)}")
    values = resolve_constants(spec)
    out: dict[str, dict[str, list[Form]]] = {}
    for cmd, entry in table.items():
        out[cmd] = {}
        for direction in ("request", "reply"):
            out[cmd][direction] = [parse_form(str(t), layouts) for t in entry.get(direction, [])]
    for n_ch in N_RANGE:
        size = sizes_at(layouts, n_ch)
        for cmd, dirs in out.items():
            for direction, forms in dirs.items():
                lengths = [size[f.layout] if f.layout else 0 for f in forms
                           if not f.any_bytes and f.item is None]
                if len(set(lengths)) != len(lengths):
                    raise ValueError(f"{cmd} {direction}: two forms of the same length "
                                     f"(N = {n_ch})")
        n = predict_max_at(values, size)
        if n < 1:
            raise ValueError(f"PREDICT: no vector fits MAX_PAYLOAD (N = {n_ch})")
        for f in out["PREDICT"]["request"] + out["PREDICT"]["reply"]:
            assert f.layout is not None and f.item is not None
            if size[f.layout] + n * size[f.item] > values["MAX_PAYLOAD"]:
                raise ValueError(f"PREDICT batch {n}: {f.text} exceeds MAX_PAYLOAD "
                                 f"(N = {n_ch})")
        for f in out["TRACE"]["reply"]:
            assert f.layout is not None and f.item is not None
            if size[f.layout] + values["TRACE_WINDOW"] * size[f.item] > values["MAX_PAYLOAD"]:
                raise ValueError(f"TRACE_WINDOW: {f.text} exceeds MAX_PAYLOAD")
        if size["info"] > values["MAX_PAYLOAD"]:
            raise ValueError(f"info exceeds MAX_PAYLOAD (N = {n_ch})")
    return out


def context(spec: dict[str, Any]) -> dict[str, Any]:
    layouts = {name: layout(fields) for name, fields in spec["layouts"].items()}
    faults = _entries(spec["faults"])
    values = resolve_constants(spec)
    lens = {n: layout_len(fs) for n, fs in layouts.items()}
    return {
        "version": int(spec["version"]),
        "constants": _constants(spec["constants"], values),
        "commands": _entries(spec["commands"]),
        "errors": _entries(spec["errors"]),
        "fault_targets": _entries(spec["fault_targets"]),
        "faults": faults,
        "fault_max": max(v for _, v, _ in faults),
        "status": _entries(spec["status"]),
        "cup_constants": _constants(spec["cup_constants"], values),
        "cup_states": _entries(spec["cup_states"]),
        "cup_flags": _entries(spec["cup_flags"]),
        "info_flags": _entries(spec["info_flags"]),
        "text_commands": _entries(spec["text_commands"]),
        "sampling": _constants(spec["sampling"], values),
        "mux": _constants(spec["mux"], values),
        "boards": [(k, int(v[0]), str(v[1])) for k, v in spec["boards"].items()],
        "counters": [(str(n), str(c)) for n, c in spec["counters"]["order"]],
        "layouts": layouts,
        "layout_len": sizes_at(layouts, N_DEFAULT),
        "layout_lin": lens,
        "layout_c_len": {n: c_linear(*ab) for n, ab in lens.items()},
        "per_chamber": {n for n, (_a, b) in lens.items() if b},
        "n_default": N_DEFAULT,
        "n_min": N_CHAMBERS_MIN,
        "n_max": N_CHAMBERS_MAX,
        "predict_max_default": predict_max_at(values, sizes_at(layouts, N_DEFAULT)),
        "payloads": payloads(spec, layouts),
        "reply_flag": values["REPLY_FLAG"],
    }


def _env() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True)
    env.filters["c"] = c_literal
    env.filters["hex"] = lambda v, w=2: f"0x{int(v):0{w}X}"
    env.filters["form"] = _form_md
    env.filters["pyform"] = _form_py
    env.filters["lenmd"] = _len_md
    env.filters["lenpy"] = _len_py
    return env


def _form_py(f: Form) -> str:
    """A payload form as a protocol_spec.Form expression."""
    if f.any_bytes:
        return "Form(None, any_bytes=True)"
    if f.item is None:
        return f"Form({f.layout!r})".replace("'", '"')
    return f'Form("{f.layout}", "{f.item}", "{f.count_field}")'


def _form_md(f: Form, lens: dict[str, tuple[int, int]]) -> str:
    """A payload form in the document's words (lengths a + b N for N chambers)."""
    if f.any_bytes:
        return "0..MAX_PAYLOAD bytes, any"
    if f.layout is None:
        return "0 bytes"
    if f.item is None:
        a, b = lens[f.layout]
        return f"`{f.layout}` ({_len_md((a, b))} byte{'' if (a, b) == (1, 0) else 's'})"
    a, b = lens[f.item]
    item = str(a) if not b else (f"{b}N" if not a else f"({_len_md((a, b))})")
    return (f"`{f.layout}` then {f.count_field} x `{f.item}` "
            f"({_len_md(lens[f.layout])} + {item} {f.count_field} bytes)")


def _len_md(ab: tuple[int, int]) -> str:
    """A layout's length in the document's words: a, or a + b N."""
    a, b = ab
    if not b:
        return str(a)
    bn = "N" if b == 1 else f"{b} N"
    return f"{a} + {bn}" if a else bn


def _len_py(ab: tuple[int, int]) -> str:
    """A layout's length as a Python expression of n."""
    a, b = ab
    if not b:
        return str(a)
    return f"{a} + {b} * n" if a else f"{b} * n"


def render_all(spec: dict[str, Any] | None = None) -> dict[str, str]:
    """{relative output path: text} for every output file."""
    ctx = context(spec if spec is not None else load_spec())
    env = _env()
    return {rel: env.get_template(tpl).render(**ctx) for rel, tpl in OUTPUTS.items()}


def render_doc_tables(spec: dict[str, Any] | None = None) -> str:
    """The payload tables of docs/protocol.md (the text between the marker lines)."""
    ctx = context(spec if spec is not None else load_spec())
    return _env().get_template("payload_tables.md.j2").render(**ctx)


def splice_doc(doc: str, tables: str) -> str:
    """``doc`` with the text between its marker lines replaced by ``tables``."""
    if doc.count(DOC_BEGIN) != 1 or doc.count(DOC_END) != 1:
        raise ValueError(f"{DOC} needs one line {DOC_BEGIN!r} and one {DOC_END!r}")
    head, rest = doc.split(DOC_BEGIN + "\n", 1)
    _old, tail = rest.split(DOC_END, 1)
    return head + DOC_BEGIN + "\n" + tables + DOC_END + tail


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
    outputs = render_all()
    doc_path = root / DOC
    if doc_path.exists():
        try:
            outputs[DOC] = splice_doc(doc_path.read_text(), render_doc_tables())
        except ValueError as exc:
            print(f"render_protocol: error: {exc}", file=sys.stderr)
            return 2
    for rel, text in outputs.items():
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
