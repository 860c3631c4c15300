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
