"""Acceptance audit of the Python core's user-facing promises (README, docs/usage.md):
spreadsheet-style CSVs load, bad cells are named, outputs go where asked or fail in one
line, the evaluate table runs for the lab's head, verify does not pass vacuously."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup.dataset.table import load_dataset
from smartcup.errors import DatasetError

HEADER = "p1_pa,p2_pa,p3_pa,p4_pa,p_atm_pa,phi_deg,delta_mm"
ROW = "100100,100200,100300,100400,101325,45,10"


def _write(tmp_path, data: bytes, name: str = "d.csv"):
    p = tmp_path / name
    p.write_bytes(data)
    return p


def test_excel_export_loads(tmp_path):
    """Excel's "CSV UTF-8": BOM, CRLF, padding columns with no name, a row of empty cells."""
    text = f"\ufeff{HEADER},,\r\n{ROW},,\r\n{ROW},,\r\n,,,,,,,,\r\n"
    ds = load_dataset(_write(tmp_path, text.encode("utf-8")))
    assert len(ds) == 2
    np.testing.assert_array_equal(ds.p[1], [100100, 100200, 100300, 100400])
    np.testing.assert_array_equal(ds.phi_deg, [45.0, 45.0])


def test_trailing_separator_and_spaces(tmp_path):
    p = _write(tmp_path, f" {HEADER.replace(',', ' , ')} \n{ROW.replace(',', ' ,')},\n".encode())
    ds = load_dataset(p)
    assert len(ds) == 1 and ds.delta_mm[0] == 10.0


@pytest.mark.parametrize("cell", ["1_0", "\uff11\uff10", "0x10", "4 5", "--1"])
def test_not_plain_numbers_are_refused(tmp_path, cell):
    """float() would take '1_0' (10) and full-width digits; a data file must not."""
    p = _write(tmp_path, f"{HEADER}\n{ROW}\n{ROW.replace(',45,', f',{cell},')}\n".encode())
    with pytest.raises(DatasetError, match=r"d\.csv: row 2 .*column phi_deg: not a number"):
        load_dataset(p)


@pytest.mark.parametrize("cell", ["nan", "NaN", "-inf", "Infinity"])
def test_nonfinite_still_named(tmp_path, cell):
    p = _write(tmp_path, f"{HEADER}\n{ROW.replace('100300', cell)}\n".encode())
    with pytest.raises(DatasetError, match=r"row 1 .*column p3_pa: .* is not finite"):
        load_dataset(p)


def test_short_row_names_the_missing_column(tmp_path):
    p = _write(tmp_path, f"{HEADER}\n{ROW}\n{ROW.rsplit(',', 1)[0]}\n".encode())
    with pytest.raises(DatasetError, match=r"row 2 .*line 3\), column delta_mm: missing cell"):
        load_dataset(p)


def test_duplicate_known_column_still_refused(tmp_path):
    p = _write(tmp_path, f"{HEADER},phi_deg\n{ROW},3\n".encode())
    with pytest.raises(DatasetError, match="duplicate column 'phi_deg'"):
        load_dataset(p)


def test_outputs_into_new_dirs_and_clear_errors(tmp_path, run_cli):
    data = _write(tmp_path, f"{HEADER}\n{ROW}\n".encode())
    out = tmp_path / "a" / "b" / "p.csv"
    assert run_cli("predict", "--data", data, "--out", out)[0] == 0
    assert out.read_text().splitlines()[0] == "phi_model_based_deg,phi_mlp_deg,cup_state"
    code, _, err = run_cli("predict", "--data", data, "--out", tmp_path / "a")
    assert code == 2 and err.count("\n") == 1
    assert "is a directory" in err and ".tmp" not in err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run_cli("predict", "--data", data, "--out", blocker / "p.csv")
    assert code == 2 and err.count("\n") == 1 and "cannot create the directory" in err


def test_train_before_simulate_says_what_to_do(tmp_path, run_cli, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for cmd in ("train", "evaluate"):
        code, _, err = run_cli(cmd)
        assert code == 2 and err.count("\n") == 1
        assert "data/sweep.csv" in err and "smartcup simulate" in err


def test_verify_zero_vectors_is_not_a_pass(tmp_path, run_cli):
    code, _, err = run_cli("verify", "--vectors", "0")
    assert code == 2 and "nothing to verify" in err
    data = _write(tmp_path, f"{HEADER}\n{ROW}\n{ROW}\n".encode())
    code, out, _ = run_cli("verify", "--vectors", "0", "--data", data)
    assert code == 0 and "2 vectors" in out


def test_verify_data_reads_mat_logs(lab_mat_log, run_cli):
    """README: .mat logs load 'wherever a dataset is read', verify --data included."""
    mat = lab_mat_log
    code, out, err = run_cli("verify", "--vectors", "1", "--data", mat)
    assert code == 0, err
    assert "10 vectors" in out  # the 10 samples after the 10 tare samples


def test_evaluate_sigmoid360_head_runs(small_sweep_csv, tmp_path, run_cli):
    """README: evaluate --head sigmoid360 gives a table; the integer MLP (sincos only)
    is left out with a note instead of the whole command failing."""
    import json

    js = tmp_path / "e.json"
    code, out, err = run_cli("evaluate", "--data", small_sweep_csv, "--head", "sigmoid360",
                             "--epochs", "1", "--runs", "1", "--json", js)
    assert code == 0, err
    rep = json.loads(js.read_text())
    assert {"model_based", "mlp", "model_based_int"} <= set(rep["methods"])
    assert "mlp_int" not in rep["methods"] and rep["skipped_methods"] == ["mlp_int"]
    assert "not applicable to head sigmoid360: mlp_int" in out
    code, _, err = run_cli("evaluate", "--data", small_sweep_csv, "--head", "sigmoid360",
                           "--epochs", "1", "--runs", "1", "--methods", "mlp_int")
    assert code == 2 and "sigmoid360" in err and err.count("\n") == 1


def test_mat_log_with_per_sample_p_atm_column(tmp_path):
    """A .mat log whose matrix carries the CSV's p_atm_pa column: used row by row as the
    tare, every sample kept (no 10 tare samples dropped)."""
    sio = pytest.importorskip("scipy.io")
    from smartcup.dataset.matlab import load_mat_pose

    data = np.array([[100100.0, 100200, 100300, 100400, 101325],
                     [100000.0, 100000, 100000, 100000, 101300]])
    cols = np.array(["p1_pa", "p2_pa", "p3_pa", "p4_pa", "p_atm_pa"], dtype=object)
    mat = tmp_path / "run_xoffset_9_theta_30.mat"
    sio.savemat(mat, {"pressure": {"data": data, "columns": cols}})
    ds = load_mat_pose(mat)
    np.testing.assert_array_equal(ds.p, data[:, :4])
    np.testing.assert_array_equal(ds.p_atm, [101325.0, 101300.0])
    np.testing.assert_array_equal(ds.gauge_pa[1], [-1300.0] * 4)
    assert ds.phi_deg.tolist() == [30.0, 30.0] and ds.delta_mm.tolist() == [9.0, 9.0]


def test_bench_json_into_a_new_directory(tmp_path, run_cli, monkeypatch):
    """bench --json wrote with Path.write_text: a missing directory failed after the whole
    (minutes long) run, and a failure could leave a half-written file."""
    import json

    import smartcup.hil.bench.run as bench_run

    row = {"target": "host", "opt": "", "impl": "smartcup-int", "what": "mlp",
           "metric": "predictions_per_s", "value": 1.0, "n": 1, "note": ""}
    monkeypatch.setattr(bench_run, "run_bench", lambda *a, **k: [row])
    out = tmp_path / "new" / "dir" / "bench.json"
    code, _, err = run_cli("bench", "--only", "host", "--json", out)
    assert code == 0, err
    assert json.loads(out.read_text()) == [row]
    assert not [p for p in out.parent.iterdir() if p.name.endswith(".tmp")]


def test_pose_id_labels_any_text(tmp_path):
    """The dataset format: extra columns allowed, e.g. a pose id. Users' pose ids are often names;
    they load (numbered by first appearance) instead of failing as 'not a number'."""
    text = f"{HEADER},pose_id\n{ROW},plate_a\n{ROW},plate_b\n{ROW},plate_a\n{ROW},1.5\n"
    ds = load_dataset(_write(tmp_path, text.encode()))
    assert ds.pose_id.tolist() == [0, 1, 0, 2]
    ds = load_dataset(_write(tmp_path, f"{HEADER},pose_id\n{ROW},7\n{ROW},3.0\n".encode()))
    assert ds.pose_id.tolist() == [7, 3]  # integers stay as written


def test_training_divergence_and_bad_rho_are_clear(small_sweep_csv, tmp_path, run_cli):
    """--rho 5 or a huge --lr made NaN weights, reported as '<model>: invalid model:
    layers[0] contains a non-finite value'."""
    out = tmp_path / "m.json"
    code, _, err = run_cli("train", "--data", small_sweep_csv, "--out", out, "--rho", "5")
    assert code == 2 and "--rho must be in [0, 1)" in err
    code, _, err = run_cli("train", "--data", small_sweep_csv, "--out", out, "--lr", "1e6",
                           "--epochs", "2")
    assert code == 2 and "training diverged" in err and "--lr" in err
    assert err.count("\n") == 1 and not out.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("simulate", "--offsets", "7:inf"), "--offsets: cannot parse"),
        (("simulate", "--yaw-step", "1e-9"), "fewer than one per pose"),
        (("simulate", "--yaw-step", "0.001", "--samples-per-pose", "1000"), "at most"),
        (("simulate", "--radius-mm", "nan"), "--radius-mm must be a finite number"),
        (("simulate", "--radius-mm", "inf"), "--radius-mm must be a finite number"),
        (("simulate", "--seed", "-1"), "argument --seed: seed -1 outside"),
        (("train", "--seed", "-5"), "argument --seed: seed -5 outside"),
        (("train", "--seed", str(2**64)), "outside 0..2**63-1"),
        (("evaluate", "--seed", "x"), "invalid seed 'x'"),
        (("verify", "--seed", "-1", "--vectors", "1"), "argument --seed"),
        (("predict", "--data", "x.csv", "--deadband-pa", "1e30"), "--deadband-pa must be in"),
    ],
)
def test_bad_numbers_are_one_line_errors(tmp_path, capsys, monkeypatch, args, message):
    """Each of these was a traceback (OverflowError, MemoryError, ValueError from numpy
    or torch) or, for a NaN radius, a file of NaN pressures with exit 0."""
    from smartcup.cli import main

    monkeypatch.chdir(tmp_path)
    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse usage errors exit from parse_args
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert err.startswith("smartcup: error: ")
    assert not (tmp_path / "data" / "sweep.csv").exists()


def test_predict_with_blank_label_cells(tmp_path, run_cli):
    """predict: phi_deg/delta_mm optional; a template whose label cells are empty loads
    for predict (column dropped) and is still an error for train."""
    text = f"{HEADER}\n100100,100200,100300,100400,101325,,\n100100,100200,100300,100400,101325,,\n"
    data = _write(tmp_path, text.encode())
    ds = load_dataset(data, require_labels=False)
    assert ds.phi_deg is None and ds.delta_mm is None and len(ds) == 2
    code, out, err = run_cli("predict", "--data", data)
    assert code == 0, err
    assert len(out.splitlines()) == 3
    with pytest.raises(DatasetError, match=r"row 1 .*column phi_deg: not a number"):
        load_dataset(data)
