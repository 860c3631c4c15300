"""The shipped 4-chamber default model (docs/calibration.md, "The default model"):
the file every command and the firmware's committed header default to, the paper's
reproduction beside it; the documented recipe, an integer path that passes the overflow proof and is
bit-exact on the host C core, within 0.1 deg of the float MLP per cup and inside its
envelope on unseen cups, and below eq. 1 on them (a small deterministic sample of the
documented measurement)."""

from __future__ import annotations

from smartcup.fixedpoint.quantize import quantize
from smartcup.model.modelfile import load_model
from smartcup.paths import data_dir, default_model_path, paper_model_path


def test_the_defaults_resolve_to_the_shipped_files():
    assert default_model_path() == data_dir() / "default_model.json"
    assert paper_model_path() == data_dir() / "paper_model.json"
    shipped = sorted(p.name for p in data_dir().glob("*.json"))
    assert "search_model.json" not in shipped and "candidate_model.json" not in shipped
    # the paper's reproduction: trained on the default sweep (simulate --seed 0)
    paper = load_model(paper_model_path())
    assert paper.data["name"] == "sweep.csv" and paper.data["samples"] == 25273


def test_default_model_recipe_and_integer_path(unseen_cups_check):
    path = default_model_path()
    model = load_model(path)
    assert model.head == "sincos" and list(model.hidden) == [16, 32, 16]
    quantize(model)  # raises if the overflow proof fails
    # 800 cups x 72 yaws x 8 offsets x 2 samples (640 cups trained on) and 100,000
    # search readings of cup 0 (80,000 trained on), training seed 1
    assert model.data["name"] == "cups800.csv+search-task-r5-seed1-cup0"
    assert (model.data["samples"], model.training["train_samples"], model.seed) == (
        1021600, 817280, 1)
    t = model.training
    assert (t["split"], t["epochs"], t["batch_size"], t["lr"], t["snap_epochs"]) == (
        "cup", 60, 256, 3e-3, 2)
    assert "aug_gain_sigma" not in t
    unseen_cups_check(path)


def test_evaluate_about_lists_every_committed_model(run_cli):
    from smartcup.model.shipped import SHIPPED

    files = {p.name for p in data_dir().glob("*.json")}
    assert files == {m.file for m in SHIPPED}  # every committed model is described
    code, out, _ = run_cli("evaluate", "--about")
    assert code == 0
    for m in SHIPPED:
        assert f"{m.file}\n  job:        {m.job}\n  trained on: {m.trained_on}\n" in out
        for f in m.figures:
            assert f"  measured:   {f.text}\n              ({f.command})\n" in out
    paper = next(m for m in SHIPPED if m.file == "paper_model.json")
    assert "evaluate --model python/smartcup/data/paper_model.json" in paper.figures[0].command


def test_the_paper_model_renders_the_headers_the_firmware_carried_before():
    """Golden: paper_model.json is byte for byte the former default; its headers are the
    ones the firmware committed until the default changed (sha256 of each)."""
    import hashlib

    from smartcup.codegen.render import model_dsp_header, model_header
    from smartcup.fixedpoint.modelhash import model_hash
    from smartcup.fixedpoint.quantize import quantize

    p = paper_model_path()
    m = load_model(p)
    assert hashlib.sha256(p.read_bytes()).hexdigest() == (
        "095acc6db231e0d9a3e6762e27968a356931be4c8defe970f3c8828a7fc409fe")
    assert model_hash(quantize(m)) == "34a614dd3c126bdc"
    assert hashlib.sha256(model_header(m, p.read_bytes()).encode()).hexdigest() == (
        "acbf539aa7ed73d2e8a3c78a40d0d48deed918064cd515c59dc4670f756cee33")
    assert hashlib.sha256(model_dsp_header(m).encode()).hexdigest() == (
        "c8eaae829db7a30d80358b205d96da7f5dde29ac92d59404e43f2cab1ab600df")


def test_the_paper_table_from_paper_model(run_cli, tmp_path):
    """docs/usage.md's one command: simulate, then evaluate paper_model.json on its own
    validation split (RMSE rounded to the table's 2 decimals)."""
    import json

    sweep, out = tmp_path / "sweep.csv", tmp_path / "eval.json"
    assert run_cli("simulate", "--out", sweep)[0] == 0
    code, stdout, err = run_cli("evaluate", "--data", sweep, "--model", paper_model_path(),
                                "--json", out)
    assert code == 0, err
    assert "runs: 1 (model validation split)" in stdout
    got = {k: round(v["rmse_deg_mean"], 2) for k, v in
           json.loads(out.read_text())["methods"].items()}
    assert got == {"model_based": 20.86, "mlp": 17.11, "model_based_int": 20.86,
                   "mlp_int": 17.10}
