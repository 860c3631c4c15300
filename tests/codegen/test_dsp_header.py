"""smartcup_model_dsp.h, the Cortex-M4/M7 block stream: deterministic, the committed one
is the export of the committed model, and its words decode to the integer model."""

from __future__ import annotations

import re

import numpy as np

from smartcup.cli import main
from smartcup.codegen.render import dsp_blocks, render_dsp_header
from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.model.modelfile import save_model
from smartcup.paths import firmware_dir


def _stream(text: str) -> np.ndarray:
    body = text[text.index("sc_model_dsp_blocks["):]
    body = re.sub(r"/\*.*?\*/", "", body[body.index("{") + 1:body.index("};")], flags=re.S)
    return np.array([int(v.strip().rstrip("u"), 16) for v in body.split(",") if v.strip()],
                    dtype=np.uint64)


def _s32(v: int) -> int:
    return int(v) - (1 << 32) if int(v) >= 1 << 31 else int(v)


def _decode(words: np.ndarray, im) -> list[tuple]:
    """The stream read back as docs/fixed-point.md ("The DSP block stream") specifies:
    per layer (w, b, M) with M = None for the head."""
    pos = 0
    out = []
    for lay in im.layers:
        rows = 4 if lay.hidden else 2
        w = np.zeros((lay.n_out, lay.n_in), np.int64)
        b = np.zeros(lay.n_out, np.int64)
        big = np.zeros(lay.n_out, np.int64)
        for j in range(0, lay.n_out, rows):
            b[j:j + rows] = [_s32(v) for v in words[pos:pos + rows]]
            pos += rows
            for g in range(0, lay.n_in, 4):
                for r in range(rows):
                    word = int(words[pos])
                    pos += 1
                    raw = [(word >> (8 * k)) & 0xFF for k in range(4)]
                    w[j + r, g:g + 4] = [v - 256 if v >= 128 else v for v in raw]
            if lay.hidden:
                big[j:j + 4] = [int(v) for v in words[pos:pos + 4]]
                pos += 4
        out.append((w, b, big if lay.hidden else None))
    assert pos == len(words)
    return out


def test_committed_dsp_header_is_the_export_of_the_committed_model(tmp_path):
    out = tmp_path / "smartcup_model_dsp.h"
    assert main(["export", "--dsp-header", str(out)]) == 0
    committed = firmware_dir() / "include" / "smartcup_model_dsp.h"
    assert out.read_bytes() == committed.read_bytes(), (
        "firmware/include/smartcup_model_dsp.h is stale: run "
        "`smartcup export --dsp-header firmware/include/smartcup_model_dsp.h`")
    assert "#define SC_MODEL_DSP_BLOCKS 1" in committed.read_text()


def test_stream_decodes_to_the_integer_model():
    for seed, hidden in ((51, (16, 32, 16)), (52, (8, 4)), (53, (12, 8, 4))):
        im = quantize(random_model(seed, hidden=hidden))
        text = render_dsp_header(im)
        assert text == render_dsp_header(quantize(random_model(seed, hidden=hidden)))
        assert "#define SC_MODEL_DSP_BLOCKS 1" in text and "sc_model_dsp_blocks[" in text
        words = _stream(text)
        n = int(re.search(r"#define SC_MODEL_DSP_N_WORDS (\d+)", text).group(1))
        assert len(words) == n
        for (w, b, big), lay in zip(_decode(words, im), im.layers, strict=True):
            assert np.array_equal(w, lay.w) and np.array_equal(b, lay.b)
            if lay.hidden:
                want = np.asarray(lay.m, np.int64) << (32 - np.asarray(lay.s, np.int64))
                assert np.array_equal(big, want) and (big < 2**31).all()


def test_no_stream_where_the_kernels_do_not_apply(tmp_path, capsys):
    im = quantize(random_model(54, hidden=(6, 8)))
    blocks, reason = dsp_blocks(im)
    assert blocks == [] and "multiple of 4" in reason
    text = render_dsp_header(im)
    assert "#define SC_MODEL_DSP_BLOCKS 0" in text and "sc_model_dsp_blocks" not in text
    mp = tmp_path / "m.json"
    save_model(random_model(54, hidden=(6, 8)), mp)
    assert main(["export", "--model", str(mp), "--dsp-header", str(tmp_path / "d.h")]) == 0
    assert "no DSP block stream" in capsys.readouterr().out
