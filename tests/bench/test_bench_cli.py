"""`smartcup bench --quick --json` measures every target and writes the documented rows."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from smartcup.cli import main
from smartcup.hil.bench.models import SOURCES, random_bench_model
from smartcup.hil.bench.run import QUICK
from smartcup.model.modelfile import save_model

pytestmark = [pytest.mark.cross, pytest.mark.emu]

KEYS = {"target", "opt", "impl", "what", "metric", "value"}
MEASURED = ("instructions", "instructions_max", "cycles", "cycles_max", "cycles_est",
            "cycles_est_max", "stack_bytes", "max_err_deg")


DOC: dict[str, Path] = {}
"""Where the quick run wrote its --markdown document."""


@pytest.fixture(scope="module")
def quick_rows(tmp_path_factory) -> tuple[list[dict], str]:
    for tool in ("arm-none-eabi-gcc", "avr-gcc"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")
    d = tmp_path_factory.mktemp("bench")
    model = d / "model.json"
    save_model(random_bench_model(1), model)
    out = d / "bench.json"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["bench", "--quick", "--model", str(model), "--json", str(out),
                   "--markdown", str(d / "doc" / "bench.md")])
    assert rc == 0
    DOC["path"] = d / "doc" / "bench.md"
    return json.loads(Path(out).read_text()), buf.getvalue()


def test_markdown_doc_has_the_method_and_every_row(quick_rows) -> None:
    rows, _ = quick_rows
    text = DOC["path"].read_text()
    assert text.startswith("# smartcup bench")
    assert "## How the figures are made" in text and "cycles_est" in text
    lines = [ln for ln in text.splitlines() if ln.startswith("| ")]
    assert lines[0].startswith("| target | opt | what | metric | source | n | smartcup-int |")
    for src in SOURCES:
        assert any(f"| {src} | {QUICK.n_vec} |" in ln for ln in lines), src
    # one markdown line per table line: as many as (target, opt, what, metric, source) keys
    keys = {(r["target"], r["opt"], r["what"], r.get("of", r["metric"]) if
             r["metric"].startswith("ratio_vs_") else r["metric"], r.get("source", ""))
            for r in rows}
    assert len(lines) - 1 == len(keys)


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
            for src in SOURCES:
                (r,) = _find(rows, target=target, impl="smartcup-int", what=what,
                             metric="instructions", source=src)
                assert r["value"] > 0
                assert r["opt"] == "-Os"
                assert r["n"] == QUICK.n_vec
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


def test_measured_rows_keep_n_and_source(quick_rows) -> None:
    rows, text = quick_rows
    seen: dict[tuple, set[str]] = {}
    for r in rows:
        if r["target"] == "host" or r["metric"] not in MEASURED:
            continue
        assert r["source"] in SOURCES, r
        assert r["n"] == QUICK.n_vec, r
        seen.setdefault((r["target"], r["impl"], r["what"], r["metric"]), set()).add(
            r["source"])
    assert seen
    for key, srcs in seen.items():  # every implementation on every source
        assert srcs == set(SOURCES), key
    for impl in ("smartcup-int", "emlearn", "float-c"):
        assert ("cortex-m0plus", impl, "mlp", "instructions") in seen
        assert ("atmega328p", impl, "mlp", "cycles") in seen
    head = text.splitlines()[1].split()
    assert head[:6] == ["target", "opt", "what", "metric", "source", "n"]
    for src in SOURCES:
        assert any(line.split()[4:6] == [src, str(QUICK.n_vec)]
                   for line in text.splitlines()[3:] if len(line.split()) > 6), src


def test_draw_figures_of_our_core(quick_rows) -> None:
    """Per source, figure over data and target of our core: the pool mean, the 95th
    percentile of the draws' means and the per-vector max, each with its pool and
    draws; the max bounds the others, and the bench's own draw's max is in the pool's
    range of values."""
    rows, text = quick_rows
    for target, metric in (("cortex-m4", "instructions"), ("cortex-m4", "cycles_est"),
                           ("cortex-m0plus", "instructions"), ("atmega328p", "cycles")):
        for what in ("eq1", "mlp"):
            for src in SOURCES:
                got = {}
                for kind in ("draw_mean", "draw_p95", "vec_max"):
                    (r,) = _find(rows, target=target, impl="smartcup-int", what=what,
                                 metric=f"{metric}_{kind}", source=src)
                    assert (r["n"], r["pool"], r["draws"]) == (QUICK.n_vec, QUICK.n_pool,
                                                               QUICK.draws), r
                    got[kind] = r["value"]
                assert 0 < got["draw_mean"] <= got["vec_max"]
                assert got["draw_p95"] <= got["vec_max"]
    assert "instructions_draw_p95" in text


def test_sizes_of_the_subset_and_the_full_api(quick_rows) -> None:
    rows, _ = quick_rows
    for target in ("cortex-m4", "cortex-m0plus", "atmega328p"):
        (sub,) = _find(rows, target=target, impl="smartcup-int", what="core+model",
                       metric="flash_bytes")
        (full,) = _find(rows, target=target, impl="smartcup-int", what="full-api",
                        metric="flash_bytes")
        assert 0 < sub["value"] < full["value"]
        assert _find(rows, target=target, impl="smartcup-int", what="full-api",
                     metric="ram_bytes")


def test_m4_rows_carry_a_cycle_estimate(quick_rows) -> None:
    rows, text = quick_rows
    for src in SOURCES:
        (ins,) = _find(rows, target="cortex-m4", impl="smartcup-int", what="mlp",
                       metric="instructions", source=src)
        (cyc,) = _find(rows, target="cortex-m4", impl="smartcup-int", what="mlp",
                       metric="cycles_est", source=src)
        assert cyc["value"] > ins["value"]  # loads and taken branches cost more than 1
        assert "estimate" in cyc["note"]
    assert not _find(rows, target="cortex-m0plus", metric="cycles_est")
    assert "cycles_est" in text and "an estimate" in text


@pytest.mark.parametrize("kind", ["missing", "not-a-checkout"])
def test_bad_cmsis_nn_dir_is_a_one_line_error(kind: str, tmp_path, capsys) -> None:
    d = tmp_path / "nope" if kind == "missing" else tmp_path
    assert main(["bench", "--quick", "--only", "arm", "--cmsis-nn", str(d)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("smartcup: error: --cmsis-nn:") and len(err.strip().splitlines()) == 1
    assert str(d) in err
