"""No traceback reaches the user: every subcommand, given bad arguments or bad inputs
(truncated / corrupt / foreign model files, datasets with NaN or out-of-range rows, missing
or unwritable paths, unreachable devices), exits non-zero with exactly one stderr line
starting "smartcup: error:" (run in-process; one case through the real entry point)."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import traceback
from pathlib import Path

import pytest

from smartcup.paths import default_model_path


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory, small_sweep_csv: Path) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("robust")
    rows = small_sweep_csv.read_text().splitlines()

    def w(name: str, text: str | bytes) -> Path:
        p = d / name
        (p.write_bytes if isinstance(text, bytes) else p.write_text)(text)  # type: ignore[operator]
        return p

    def with_row(k: int, cells: dict[int, str]) -> str:
        r = rows[k].split(",")
        for i, v in cells.items():
            r[i] = v
        return "\n".join([*rows[:k], ",".join(r), *rows[k + 1:40]]) + "\n"

    m = default_model_path().read_text()
    model = json.loads(m)
    model["format_version"] = 99
    return {
        "good": small_sweep_csv,
        "nan": w("nan.csv", with_row(6, {2: "nan"})),           # data row 6
        "inf": w("inf.csv", with_row(3, {0: "inf"})),
        "neg": w("neg.csv", with_row(9, {1: "-5.0"})),
        "huge": w("huge.csv", with_row(12, {3: "1e12"})),
        "phi": w("phi.csv", with_row(4, {5: "400"})),
        "ragged": w("ragged.csv", "\n".join([*rows[:5], "1,2,3", *rows[6:10]]) + "\n"),
        "empty_csv": w("empty.csv", ""),
        "cols": w("cols.csv", "a,b\n1,2\n"),
        "binary_csv": w("binary.csv", bytes(range(256)) * 4),
        "trunc": w("trunc.json", m[: len(m) // 2]),
        "empty_model": w("empty.json", ""),
        "corrupt": w("corrupt.json", m.replace('"relu"', '"tanh"')),
        "version": w("version.json", json.dumps(model)),
        "notjson": w("notjson.json", "hello"),
        "binary_model": w("binary.json", bytes(range(256))),
        "dir": d,
    }


def _cases(f: dict[str, Path]) -> list[tuple[list[str], str | None]]:
    """(argv, a word the error line must contain: e.g. the row number or the file)."""
    good, under_file = str(f["good"]), str(f["good"]) + "/sub/out"
    return [
        # argument errors (argparse): one line, like every other error
        (["nonsense"], "invalid choice"),
        ([], "COMMAND"),
        (["simulate", "--samples", "abc"], "--samples"),
        (["simulate", "--bogus"], "--bogus"),
        (["simulate", "--radius-mm", "-1"], "--radius-mm"),
        (["simulate", "--yaw-step", "0"], "--yaw-step"),
        (["simulate", "--offsets", "a,b"], "--offsets"),
        (["simulate", "--out", under_file + ".csv"], None),
        (["train", "--data", good, "--lr", "x"], "--lr"),
        (["train", "--data", good, "--epochs", "0"], "--epochs"),
        (["predict"], "--data"),
        (["emulate"], "--board"),
        (["emulate", "--board", "nope"], "nope"),
        (["flash", "--board", "nope"], "nope"),
        (["stream"], "--port"),
        (["stream", "--port", "socket://127.0.0.1:1", "--duration", "-1"], "--duration"),
        (["verify", "--vectors", "-1"], "--vectors"),
        (["evaluate", "--data", good, "--runs", "0"], "--runs"),
        (["bench", "--only", "bogus"], "bogus"),
        (["demo", "--samples-per-pose", "0"], "--samples-per-pose"),
        (["demo", "--vectors", "0"], "--vectors"),
        (["demo", "--search-trials", "-1"], "--search-trials"),
        (["search", "--trials", "0"], "--trials"),
        (["search", "--world", str(f["nan"])], "line 1"),
        # datasets: the error names the row
        (["train", "--data", str(f["nan"]), "--epochs", "1"], "row 6"),
        (["train", "--data", str(f["inf"]), "--epochs", "1"], "row 3"),
        (["train", "--data", str(f["neg"]), "--epochs", "1"], "row 9"),
        (["predict", "--data", str(f["huge"])], "row 12"),
        (["evaluate", "--data", str(f["nan"]), "--model", str(default_model_path())], "row 6"),
        (["verify", "--data", str(f["neg"]), "--vectors", "10"], "row 9"),
        (["train", "--data", str(f["phi"]), "--epochs", "1"], "row 4"),
        (["train", "--data", str(f["ragged"]), "--epochs", "1"], "row 5"),
        (["train", "--data", str(f["empty_csv"])], "empty"),
        (["train", "--data", str(f["cols"])], "missing columns"),
        (["predict", "--data", str(f["binary_csv"])], "UTF-8"),
        (["train", "--data", str(f["dir"]) + "/missing.csv"], "not found"),
        # model files: truncated, empty, corrupt, foreign format version, not a model
        (["export", "--model", str(f["trunc"]), "--onnx", under_file], "truncated"),
        (["export", "--model", str(f["empty_model"]), "--header", under_file], "empty"),
        (["export", "--model", str(f["corrupt"]), "--header", under_file], "tanh"),
        (["export", "--model", str(f["version"]), "--onnx", under_file], "format_version"),
        (["predict", "--data", good, "--model", str(f["notjson"])], "notjson.json"),
        (["predict", "--data", good, "--model", str(f["binary_model"]), "--engine", "c"],
         "binary.json"),
        (["predict", "--data", good, "--model", str(f["trunc"]), "--engine", "int"],
         "trunc.json"),
        (["evaluate", "--data", good, "--model", str(f["version"])], "format_version"),
        (["verify", "--model", str(f["trunc"]), "--vectors", "10"], "trunc.json"),
        (["bench", "--model", str(f["corrupt"])], "corrupt.json"),
        (["export", "--model", str(f["dir"]), "--onnx", under_file], "directory"),
        # outputs that cannot be written
        (["export", "--header", under_file + ".h"], None),
        (["predict", "--data", good, "--out", under_file + ".csv"], None),
        # devices that are not there
        (["verify", "--port", "/dev/smartcup-nonexistent", "--vectors", "10"], "nonexistent"),
        (["verify", "--port", "socket://127.0.0.1:1", "--vectors", "10"], "127.0.0.1:1"),
        (["stream", "--port", "socket://127.0.0.1:1", "--csv", under_file], "127.0.0.1:1"),
        (["stream", "--port", "/dev/smartcup-nonexistent"], "nonexistent"),
        (["flash", "--board", "uno", "--port", "/dev/smartcup-nonexistent"], "nonexistent"),
        (["record", "--port", "/dev/smartcup-nonexistent", "--out", under_file + ".csv",
          "--yaw", "0", "--offset", "10"], "nonexistent"),
        (["record", "--port", "/dev/smartcup-nonexistent", "--out", under_file + ".csv",
          "--poses", str(f["dir"]) + "/missing.txt"], "missing.txt"),
        (["calibrate", "--model", str(f["trunc"]), "--data", good, "--out", under_file],
         "trunc.json"),
        (["calibrate", "--model", str(f["trunc"]).replace("trunc", "missing"), "--data", good,
          "--out", under_file], "not found"),
    ]


def _run(argv: list[str]) -> tuple[object, str]:
    from smartcup.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc: object = main(argv)
        except SystemExit as e:  # argparse
            rc = e.code
        except BaseException:  # would reach the user as a traceback
            rc = "exception"
            traceback.print_exc(file=err)
    return rc, err.getvalue()


def test_every_subcommand_refuses_bad_input_with_one_line(files: dict[str, Path]) -> None:
    from smartcup.cli import COMMANDS

    cases = _cases(files)
    covered = {argv[0] for argv, _ in cases if argv}
    assert covered >= set(COMMANDS), set(COMMANDS) - covered  # every subcommand has a case
    bad = []
    for argv, word in cases:
        rc, err = _run(argv)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        ok = (rc not in (0, None, "exception") and len(lines) == 1
              and lines[0].startswith("smartcup: error:") and "Traceback" not in err
              and (word is None or word in lines[0]))
        if not ok:
            bad.append(f"{' '.join(argv)!r}: exit {rc}: {err.strip()[:400]}")
    assert not bad, "\n".join(bad)


def test_real_entry_point_prints_no_traceback(files: dict[str, Path]) -> None:
    """The console script itself (python -m smartcup): exit 2, one line, no traceback."""
    res = subprocess.run([sys.executable, "-m", "smartcup", "predict", "--data",
                          str(files["nan"])], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 2
    assert res.stderr.strip().count("\n") == 0 and res.stderr.startswith("smartcup: error:")
    assert "row 6" in res.stderr and "Traceback" not in res.stderr
