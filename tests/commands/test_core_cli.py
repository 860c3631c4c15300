"""CLI end to end (in-process): simulate -> train -> evaluate --json -> predict -> export;
and the error paths: one line on stderr, exit status 2, no traceback."""

import json

import numpy as np
import pytest

SMALL = ["--offsets", "7:14:7", "--yaw-step", "30", "--samples-per-pose", "10"]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("cli")


def test_end_to_end(workdir, run_cli):
    data = workdir / "sweep.csv"
    model = workdir / "model.json"
    code, out, err = run_cli(
        "simulate", "--out", data, "--seed", "1", *SMALL, "--json", workdir / "sim.json"
    )
    assert code == 0, err
    assert "240 samples, 24 poses" in out
    assert json.loads((workdir / "sim.json").read_text())["samples"] == 240
    header = data.read_text().splitlines()[0]
    assert header == "p1_pa,p2_pa,p3_pa,p4_pa,p_atm_pa,phi_deg,delta_mm,pose_id"

    code, out, err = run_cli(
        "train",
        "--data",
        data,
        "--out",
        model,
        "--epochs",
        "3",
        "--seed",
        "2",
        "--json",
        workdir / "train.json",
    )
    assert code == 0, err
    assert "validation RMSE" in out
    first = model.read_bytes()
    code, _, err = run_cli("train", "--data", data, "--out", model, "--epochs", "3", "--seed", "2")
    assert code == 0 and model.read_bytes() == first  # deterministic under a fixed seed

    ej = workdir / "eval.json"
    code, out, err = run_cli(
        "evaluate",
        "--data",
        data,
        "--runs",
        "2",
        "--epochs",
        "2",
        "--json",
        ej,
        "--plot",
        workdir / "fig2.png",
    )
    assert code == 0, err
    assert "17.23 +/- 0.61" in out and "20.49 +/- 0.30" in out
    rep = json.loads(ej.read_text())
    assert rep["samples"] == 240 and rep["runs"] == 2
    for m in ("model_based", "mlp"):
        e = rep["methods"][m]
        assert np.isfinite(e["rmse_deg_mean"]) and np.isfinite(e["rmse_deg_std"])
        assert set(e["rmse_deg_by_offset_mm"]) == {"7", "14"}
    assert (workdir / "fig2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    code, out, err = run_cli("evaluate", "--data", data, "--model", model, "--json", ej)
    assert code == 0, err
    rep = json.loads(ej.read_text())
    assert rep["runs"] == 1 and rep["val_samples"] == 48  # the model's own 20 % split

    preds = {}
    for engine in ("float", "onnx"):
        out_csv = workdir / f"pred_{engine}.csv"
        code, _, err = run_cli(
            "predict", "--data", data, "--model", model, "--engine", engine, "--out", out_csv
        )
        assert code == 0, err
        lines = out_csv.read_text().splitlines()
        assert lines[0] == "phi_model_based_deg,phi_mlp_deg,cup_state" and len(lines) == 241
        # a plate edge at 7..14 mm: the cup is in contact on every row, so no gated cell
        assert all(ln.endswith(",contact") for ln in lines[1:])
        preds[engine] = np.array([[float(x) for x in ln.split(",")[:2]] for ln in lines[1:]])
    # float64 numpy vs float32 onnxruntime: see test_core_onnx for the 1e-3 deg bound
    d = np.abs(preds["float"] - preds["onnx"])
    assert np.minimum(d, 360 - d).max() < 1e-3

    code, out, err = run_cli("predict", "--data", data, "--model", model)  # stdout
    assert code == 0 and out.count("\n") == 241

    code, out, err = run_cli("export", "--model", model, "--onnx", workdir / "m.onnx")
    assert code == 0, err
    assert (workdir / "m.onnx").stat().st_size > 1000


def test_predict_without_labels_and_deadband(tmp_path, run_cli):
    f = tmp_path / "in.csv"
    f.write_text(
        "p1_pa,p2_pa,p3_pa,p4_pa,p_atm_pa\n101325,101325,101325,101225,101325\n"
        "101324,101325,101325,101325,101325\n"
    )
    code, out, err = run_cli("predict", "--data", f, "--deadband-pa", "10")
    assert code == 0, err
    rows = out.splitlines()
    assert rows[1].startswith("45.000000,")
    assert rows[2].startswith(",")  # |v| = 1.4 Pa < 10 Pa: no direction (empty cell)


def _one_line_error(code, out, err):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("smartcup: error: "), err
    assert "Traceback" not in err


def test_error_paths(tmp_path, run_cli):
    bad = tmp_path / "bad.csv"
    bad.write_text(
        "p1_pa,p2_pa,p3_pa,p4_pa,p_atm_pa,phi_deg,delta_mm\n1,2,3,4,5,6,7\n1,2,3,4,5,400,7\n"
    )
    corrupt = tmp_path / "m.json"
    corrupt.write_text('{"format": "smartcup-mlp", "format_version": 1, "archi')
    cases = [
        ("train", "--data", tmp_path / "missing.csv", "--out", tmp_path / "x.json"),
        ("train", "--data", bad, "--out", tmp_path / "x.json"),
        ("evaluate", "--data", bad),
        ("predict", "--data", bad, "--model", corrupt),
        ("export", "--model", corrupt, "--onnx", tmp_path / "x.onnx"),
        ("export",),
        ("simulate", "--out", tmp_path / "s.csv", "--offsets", "7:x"),
        ("simulate", "--out", tmp_path / "s.csv", "--samples", "3"),
        ("evaluate", "--data", bad, "--runs", "0"),
        ("predict", "--data", bad, "--deadband-pa", "-1"),
    ]
    for args in cases:
        _one_line_error(*run_cli(*args))
    assert not (tmp_path / "x.json").exists() and not (tmp_path / "x.onnx").exists()
    msg = run_cli("train", "--data", bad, "--out", tmp_path / "x.json")[2]
    assert "row 2" in msg and "phi_deg" in msg


def test_failed_run_keeps_existing_output(tmp_path, run_cli):
    out = tmp_path / "model.json"
    out.write_text("precious")
    bad = tmp_path / "bad.csv"
    bad.write_text("p1_pa\n1\n")
    _one_line_error(*run_cli("train", "--data", bad, "--out", out))
    assert out.read_text() == "precious"


def test_help_for_every_command(run_cli):
    for cmd in ("simulate", "train", "evaluate", "export", "predict"):
        with pytest.raises(SystemExit) as exc:
            run_cli(cmd, "--help")
        assert exc.value.code == 0
