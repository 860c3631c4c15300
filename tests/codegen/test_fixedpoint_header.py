"""The generated header: deterministic, self-contained, reproduces the committed one."""

from __future__ import annotations

import re

import pytest

from smartcup.cli import main
from smartcup.codegen.render import header_meta, render_header
from smartcup.fixedpoint.modelhash import model_hash
from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.model.modelfile import load_model, save_model
from smartcup.paths import default_model_path, firmware_dir


def test_render_is_deterministic_and_model_specific():
    m = random_model(41)
    a = render_header(quantize(m), header_meta(m))
    assert a == render_header(quantize(random_model(41)), header_meta(random_model(41)))
    b = render_header(quantize(random_model(42)), header_meta(random_model(42)))
    assert a != b
    assert f'#define SC_MODEL_HASH_HEX "{model_hash(quantize(m))}"' in a
    h = model_hash(quantize(m))
    init = ", ".join(f"0x{h[i:i + 2]}" for i in range(0, 16, 2))
    assert f"#define SC_MODEL_HASH_INIT {{ {init} }}" in a
    assert not re.search(r"20\d\d-\d\d-\d\d|\d\d:\d\d:\d\d", a)  # no timestamps
    assert "SC_PROGMEM" in a and "#define SC_MODEL_TRACE_LEN 135" in a


def test_export_header_cli_twice_gives_identical_bytes(tmp_path, capsys):
    mp = tmp_path / "m.json"
    save_model(random_model(43), mp)
    for name in ("a.h", "b.h"):
        assert main(["export", "--model", str(mp), "--header", str(tmp_path / name)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert (tmp_path / "a.h").read_bytes() == (tmp_path / "b.h").read_bytes()


def test_export_header_refuses_sigmoid360(tmp_path, capsys):
    mp = tmp_path / "s.json"
    save_model(random_model(1, head="sigmoid360"), mp)
    assert main(["export", "--model", str(mp), "--header", str(tmp_path / "x.h")]) == 2
    err = capsys.readouterr().err
    assert "sigmoid360' has no integer path" in err and "Traceback" not in err
    assert not (tmp_path / "x.h").exists()


def test_committed_header_is_the_export_of_the_committed_model(tmp_path):
    assert default_model_path().exists(), "python/smartcup/data/default_model.json is missing"
    out = tmp_path / "smartcup_model.h"
    assert main(["export", "--header", str(out)]) == 0
    committed = firmware_dir() / "include" / "smartcup_model.h"
    assert out.read_bytes() == committed.read_bytes(), (
        "firmware/include/smartcup_model.h is stale: run "
        "`smartcup export --header firmware/include/smartcup_model.h`")
    im = quantize(load_model(default_model_path()))
    assert f'"{model_hash(im)}"' in committed.read_text()


@pytest.mark.parametrize("name", ["sc_model_w", "sc_model_b", "sc_model_m", "sc_model_s",
                                  "sc_model_test_g", "sc_model_in_shift", "sc_model_dims"])
def test_tables_are_flash_resident_and_guarded(name):
    text = (firmware_dir() / "include" / "smartcup_model.h").read_text()
    m = re.search(rf"static const \w+ {name}\[[^\]]*\] SC_PROGMEM", text)
    assert m is not None
    assert text.index("#ifdef SC_MODEL_DEFINE_TABLES") < m.start()
