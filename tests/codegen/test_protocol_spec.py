"""The protocol spec (codegen/protocol.toml) is the one source of the C and Python numbers."""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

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
    doc = (ROOT / rp.DOC).read_text()
    assert rp.splice_doc(doc, rp.render_doc_tables()) == doc, "docs/protocol.md tables stale"
    assert rp.main(["--check", "--root", str(ROOT)]) == 0


def test_doc_tables_name_every_command_and_layout() -> None:
    tables = rp.render_doc_tables()
    spec = rp.load_spec()
    for name, (code, *_c) in spec["commands"].items():
        assert f"| 0x{code:02X} | {name} |" in tables
    for lname in spec["layouts"]:
        assert f"| `{lname}` |" in tables
    assert "`predict_request` then n x `predict_vector` (1 + 4N n bytes)" in tables
    assert "| `record` | 16 + 9 N |" in tables and "| `set_mux` | 1 + N |" in tables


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
        for name in spec[section]:
            value = rp.resolve_constants(spec)[name] if "constants" in section else \
                spec[section][name][0]
            if value == "N":  # the chamber count: C's SC_N_CH, Python's 4-chamber value
                assert f"#define {c_prefix}{name} SC_N_CH " in (APP / "sc_proto.h").read_text()
                assert getattr(ps, py_prefix + name) == 4 == ps.fault_target_mux(4)
                assert ps.fault_target_mux(6) == 6
                continue
            assert d[c_prefix + name] == value, (section, name)
            assert getattr(ps, py_prefix + name) == value, (section, name)
    assert d["SC_MAX_PAYLOAD"] + d["SC_RAW_OVERHEAD"] == ps.MAX_RAW == 245


def test_the_full_scale_is_one_key_and_every_limit_derives_from_it() -> None:
    spec = rp.load_spec()
    text = rp.SPEC_PATH.read_text()
    assert text.count("17236893") == 1
    values = rp.resolve_constants(spec)
    for name in ("TARE_MAX_CPA", "DEADBAND_MAX_CPA", "THRESHOLD_MAX_CPA"):
        section = "cup_constants" if name.startswith("THRESHOLD") else "constants"
        assert spec[section][name][0] == "FULL_SCALE_CPA"
        assert values[name] == ps.FULL_SCALE_CPA == 17236893 == getattr(ps, name)


def test_a_reference_to_no_constant_is_refused() -> None:
    spec = rp.load_spec()
    spec["constants"]["DEADBAND_MAX_CPA"][0] = "NO_SUCH_CONSTANT"
    with pytest.raises(ValueError, match="DEADBAND_MAX_CPA"):
        rp.render_all(spec)


#: Every limit the firmware checks, by the name C and Python give it.
LIMITS = ["FULL_SCALE_CPA", "TARE_MAX_CPA", "DEADBAND_MAX_CPA", "DEADBAND_DEFAULT_CPA",
          "THRESHOLD_MIN_CPA", "THRESHOLD_MAX_CPA", "DEFAULT_CONTACT_CPA", "DEFAULT_SEAL_CPA",
          "AUTO_TARE_MIN_CPA", "AUTO_TARE_MAX_CPA", "AUTO_TARE_SPREAD_CPA", "TARE_MAX_N",
          "TARE_DEFAULT_N", "PREDICT_MAX", "TRACE_WINDOW", "MAX_PAYLOAD"]


@pytest.mark.parametrize("n_ch", [3, 4, 6, 8])
def test_compiled_c_limits_equal_the_python_spec(tmp_path: Path, n_ch: int) -> None:
    """The rendered headers compiled with the C core's smartcup.h for an image of n_ch
    chambers (SC_N_CH): every limit as C sees it (after integer promotion) equals the
    Python spec, and the core's input clamp SC_P_MAX_CPA is the spec's full scale. The
    payload lengths and offsets as well: C's expressions of SC_N_CH equal Python's
    functions of n."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.fail("a C compiler is needed")
    layouts = [(n.upper(), f) for n, fs in rp.context(rp.load_spec())["layouts"].items()
               for f in fs]
    lines = ['#include <stdio.h>', f"#define SC_N_CH ((uint8_t){n_ch})",
             '#include "sc_proto.h"', '#include "sc_cupstate.h"',
             '#include "smartcup.h"', "int main(void) {"]
    lines.append('    printf("FAULT_TARGET_MUX %lld\\n", (long long)SC_FAULT_TARGET_MUX);')
    lines += [f'    printf("{n} %lld\\n", (long long)SC_{n});' for n in LIMITS]
    lines.append('    printf("P_MAX_CPA %lld\\n", (long long)SC_P_MAX_CPA);')
    for lname, f in layouts:
        key = f"{lname}_OFF_{f.name.upper()}"
        lines.append(f'    printf("{key} %lld\\n", (long long)SC_{key});')
    for lname in {n for n, _ in layouts}:
        lines.append(f'    printf("{lname}_LEN %lld\\n", (long long)SC_{lname}_LEN);')
    lines += ["    return 0;", "}"]
    src = tmp_path / "limits.c"
    src.write_text("\n".join(lines) + "\n")
    exe = tmp_path / "limits"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{APP}",
                    f"-I{ROOT / 'firmware' / 'lib' / 'smartcup' / 'src'}", str(src), "-o",
                    str(exe)], check=True, capture_output=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    got = {k: int(v) for k, v in (ln.split() for ln in out.splitlines())}
    for n in LIMITS:
        assert got[n] == (ps.predict_max(n_ch) if n == "PREDICT_MAX" else getattr(ps, n)), n
    assert got["P_MAX_CPA"] == ps.FULL_SCALE_CPA
    assert got["FAULT_TARGET_MUX"] == ps.fault_target_mux(n_ch) == n_ch
    for lname, f in layouts:
        fields = ps.layout_fields(lname.lower(), n_ch)
        assert got[f"{lname}_OFF_{f.name.upper()}"] == next(
            x.offset for x in fields if x.name == f.name)
        assert got[f"{lname}_LEN"] == ps.layout_len(lname.lower(), n_ch) == \
            ps.layout_struct(lname.lower(), n_ch).size
        if n_ch == 4:  # the plain constants are the 4-chamber image's
            assert ps.layout_fields(lname.lower(), 4) == getattr(ps, f"{lname}_FIELDS")
            assert got[f"{lname}_LEN"] == getattr(ps, f"{lname}_LEN")
    # the per-chamber arrays have n_ch elements, the rest do not depend on it
    assert ps.record_len(n_ch) == 16 + 9 * n_ch and ps.info_len(n_ch) == 128 + 5 * n_ch
    assert ps.predict_max(n_ch) == (ps.MAX_PAYLOAD - 1) // (4 * n_ch)


def test_every_command_has_its_payloads() -> None:
    spec = rp.load_spec()
    assert {getattr(ps, f"CMD_{n}") for n in spec["commands"]} == set(ps.PAYLOADS)
    for cmd, (request, reply) in ps.PAYLOADS.items():
        assert reply, f"command 0x{cmd:02x} has no reply form"
        for form in request + reply:
            for name in (form.layout, form.item):
                assert name is None or hasattr(ps, f"{name.upper()}_STRUCT")
    predict_req, predict_reply = ps.PAYLOADS[ps.CMD_PREDICT]
    assert predict_req == (ps.Form("predict_request", "predict_vector", "n"),)
    assert predict_reply == (ps.Form("predict_reply", "predict_result", "n"),)
    n = ps.PREDICT_MAX  # the largest batch fits both ways, one more does not
    assert ps.PREDICT_REQUEST_LEN + n * ps.PREDICT_VECTOR_LEN <= ps.MAX_PAYLOAD
    assert ps.PREDICT_REQUEST_LEN + (n + 1) * ps.PREDICT_VECTOR_LEN > ps.MAX_PAYLOAD
    assert ps.TRACE_REPLY_LEN + ps.TRACE_WINDOW * ps.TRACE_VALUE_LEN <= ps.MAX_PAYLOAD


def test_a_payload_table_that_misses_a_command_is_refused() -> None:
    spec = rp.load_spec()
    del spec["payloads"]["TRACE"]
    with pytest.raises(ValueError, match="TRACE"):
        rp.render_all(spec)
    spec = rp.load_spec()
    spec["payloads"]["TARE"]["request"] = ["tare_values", "predict_vector"]  # both 16 bytes
    with pytest.raises(ValueError, match="same length"):
        rp.render_all(spec)
    spec = rp.load_spec()
    spec["constants"]["MAX_PAYLOAD"][0] = 12  # no 4-chamber PREDICT vector fits
    with pytest.raises(ValueError, match="PREDICT"):
        rp.render_all(spec)
    spec = rp.load_spec()
    spec["layouts"]["set_mux"][1][2] = "M"  # a count neither a number nor N
    with pytest.raises(ValueError, match="neither a number"):
        rp.render_all(spec)


@pytest.mark.parametrize("n_ch", [3, 4, 6])
def test_layout_offsets_agree_and_pack_without_gaps(n_ch: int) -> None:
    d = _defines(APP / "sc_proto.h")
    spec = rp.load_spec()
    for lname in spec["layouts"]:
        u = lname.upper()
        fields, st = ps.layout_fields(lname, n_ch), ps.layout_struct(lname, n_ch)
        per = lname in ps.PER_CHAMBER_LAYOUTS
        assert st.size == ps.layout_len(lname, n_ch)
        assert per or st.size == d[f"SC_{u}_LEN"]
        end = 0
        for f, raw in zip(fields, spec["layouts"][lname], strict=True):
            assert f.count == (n_ch if raw[2] == "N" else raw[2])
            assert f.offset == end
            if f"SC_{u}_OFF_{f.name.upper()}" in d:  # offsets before any per-chamber array
                assert f.offset == d[f"SC_{u}_OFF_{f.name.upper()}"]
            end += rp.TYPES[f.type][0] * f.count
        assert end == st.size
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
