"""`smartcup bench --quick --json` measures every target and writes the documented rows."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from smartcup.bench.models import random_model
from smartcup.cli import main
from smartcup.modelfile import save_model

pytestmark = [pytest.mark.cross, pytest.mark.emu]

KEYS = {"target", "opt", "impl", "what", "metric", "value"}


@pytest.fixture(scope="module")
def quick_rows(tmp_path_factory) -> tuple[list[dict], str]:
    for tool in ("arm-none-eabi-gcc", "avr-gcc"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")
    d = tmp_path_factory.mktemp("bench")
    model = d / "model.json"
    save_model(random_model(1), model)
    out = d / "bench.json"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["bench", "--quick", "--model", str(model), "--json", str(out)])
    assert rc == 0
    return json.loads(Path(out).read_text()), buf.getvalue()


def _find(rows, **kw):
    return [r for r in rows if all(r.get(k) == v for k, v in kw.items())]


def test_rows_have_documented_keys(quick_rows) -> None:
    rows, _ = quick_rows
    assert rows
    for r in rows:
        assert set(r) >= KEYS, r
        assert isinstance(r["value"], (int, float))
        if r["metric"].startswith("ratio_vs_"):
            assert r["impl"] == "smartcup-int"
            assert r["metric"] in ("ratio_vs_emlearn", "ratio_vs_float-c")
            assert "of" in r


def test_every_target_and_figure_is_there(quick_rows) -> None:
    rows, text = quick_rows
    for target in ("cortex-m4", "cortex-m0plus"):
        for what in ("eq1", "mlp"):
            (r,) = _find(rows, target=target, impl="smartcup-int", what=what,
                         metric="instructions")
            assert r["value"] > 0
            assert r["opt"] == "-Os"
        for impl in ("emlearn", "float-c"):
            assert _find(rows, target=target, impl=impl, what="mlp", metric="instructions")
        for metric in ("flash_bytes", "ram_bytes"):
            assert _find(rows, target=target, impl="smartcup-int", what="core+model",
                         metric=metric)
        assert _find(rows, target=target, impl="smartcup-int", what="mlp", metric="stack_bytes")
    for what in ("eq1", "mlp"):
        assert _find(rows, target="atmega328p", impl="smartcup-int", what=what, metric="cycles")
    assert _find(rows, target="atmega328p", impl="emlearn", what="mlp", metric="cycles")
    for impl in ("python-int", "float-torch", "float-onnx", "emlearn", "float-c"):
        assert _find(rows, target="host", impl=impl, metric="predictions_per_s"), impl
    assert _find(rows, target="host", impl="smartcup-int", metric="predictions_per_s")
    assert _find(rows, target="host", what="verify", metric="verify_seconds")
    assert _find(rows, target="cortex-m0plus", what="mlp", metric="ratio_vs_emlearn",
                 of="instructions")
    # the peers' angles agree with the float model on the counted vectors
    for r in _find(rows, metric="max_err_deg"):
        assert r["value"] < 0.01, r
    assert "ours/emlearn" in text and "cortex-m4" in text


def test_bad_section_is_a_one_line_error(capsys) -> None:
    assert main(["bench", "--only", "gpu"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("smartcup: error:") and len(err.strip().splitlines()) == 1
