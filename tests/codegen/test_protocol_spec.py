"""The protocol spec (codegen/protocol.toml) is the one source of the C and Python numbers."""

from __future__ import annotations

import re
import struct
from pathlib import Path

from smartcup import protocol_spec as ps
from smartcup.codegen import render_protocol as rp

ROOT = Path(__file__).resolve().parents[2]
APP = ROOT / "firmware" / "src" / "app"


def _defines(path: Path) -> dict[str, int]:
    out = {}
    for m in re.finditer(r"^#define (SC_\w+) (0x[0-9A-Fa-f]+|\d+)u?L?\b", path.read_text(), re.M):
        out[m.group(1)] = int(m.group(2), 0)
    return out


def test_committed_files_are_the_rendering_of_the_spec() -> None:
    for rel, text in rp.render_all().items():
        assert (ROOT / rel).read_text() == text, f"{rel} is stale: python -m " \
            "smartcup.codegen.render_protocol"
    assert rp.main(["--check", "--root", str(ROOT)]) == 0


def test_rendering_is_deterministic() -> None:
    assert rp.render_all() == rp.render_all(rp.load_spec())


def test_c_and_python_carry_the_same_numbers() -> None:
    d = {**_defines(APP / "sc_proto.h"), **_defines(APP / "sc_status.h"),
         **_defines(APP / "sc_cupstate.h")}
    spec = rp.load_spec()
    assert d["SC_PROTO_VERSION"] == ps.PROTO_VERSION == spec["version"]
    for section, c_prefix, py_prefix in [
        ("constants", "SC_", ""), ("commands", "SC_CMD_", "CMD_"), ("errors", "SC_ERR_", "ERR_"),
        ("faults", "SC_FAULT_", "FAULT_"), ("fault_targets", "SC_FAULT_TARGET_", "FAULT_TARGET_"),
        ("status", "SC_ST_", "ST_"), ("cup_states", "SC_STATE_", "STATE_"),
        ("cup_constants", "SC_", ""),
        ("cup_flags", "SC_CUP_", "CUP_"), ("info_flags", "SC_INFO_FLAG_", "INFO_FLAG_"),
    ]:
        for name, (value, *_rest) in spec[section].items():
            assert d[c_prefix + name] == value, (section, name)
            assert getattr(ps, py_prefix + name) == value, (section, name)
    assert d["SC_MAX_PAYLOAD"] + d["SC_RAW_OVERHEAD"] == ps.MAX_RAW == 245


def test_layout_offsets_agree_and_pack_without_gaps() -> None:
    d = _defines(APP / "sc_proto.h")
    for lname, fields, st, length in [("RECORD", ps.RECORD_FIELDS, ps.RECORD_STRUCT,
                                       ps.RECORD_LEN),
                                      ("INFO", ps.INFO_FIELDS, ps.INFO_STRUCT, ps.INFO_LEN)]:
        assert st.size == length == d[f"SC_{lname}_LEN"]
        end = 0
        for f in fields:
            assert f.offset == end == d[f"SC_{lname}_OFF_{f.name.upper()}"]
            end += rp.TYPES[f.type][0] * f.count
        assert end == length
    # the documented positions of the fields every client relies on
    off = {f.name: f.offset for f in ps.RECORD_FIELDS}
    assert (off["status"], off["eq1"], off["mlp"], off["cup"]) == (46, 48, 50, 45)
    info = {f.name: f.offset for f in ps.INFO_FIELDS}
    assert (info["model_hash"], info["counters"], info["contact_cpa"]) == (24, 84, 128)


def test_unpack_round_trip() -> None:
    values = (7, 9, 1, 2, 3, 4, -1, -2, -3, -4, 0x40, 0x40, 0x40, 0xFF, 0x0F, 2, 0x8000, 100,
              35999)
    raw = ps.RECORD_STRUCT.pack(*values)
    rec = ps.unpack(ps.RECORD_FIELDS, ps.RECORD_STRUCT, raw)
    assert rec["p_cpa"] == (1, 2, 3, 4) and rec["gauge_cpa"] == (-1, -2, -3, -4)
    assert (rec["cup"], rec["status"], rec["mlp"]) == (2, 0x8000, 35999)
    assert struct.unpack_from("<H", raw, 46)[0] == 0x8000


def test_counters_struct_in_info_order() -> None:
    text = (APP / "sc_proto.h").read_text()
    body = text[text.index("typedef struct {"):text.index("} sc_counters_t;")]
    assert tuple(re.findall(r"uint32_t (\w+);", body)) == ps.COUNTER_NAMES
    assert len(ps.COUNTER_NAMES) == next(f.count for f in ps.INFO_FIELDS
                                         if f.name == "counters")


def test_check_reports_a_stale_file(tmp_path: Path, capsys) -> None:
    for rel in rp.OUTPUTS:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("stale\n")
    (tmp_path / "pyproject.toml").write_text("")
    assert rp.main(["--check", "--root", str(tmp_path)]) == 1
    assert "out of date" in capsys.readouterr().err
    assert rp.main(["--root", str(tmp_path)]) == 0
    assert rp.main(["--check", "--root", str(tmp_path)]) == 0
