"""The candidate 4-chamber default model (docs/calibration.md, "The candidate default
model"): the documented recipe, an integer path that passes the overflow proof and is
bit-exact on the host C core, within 0.1 deg of the float MLP per cup and inside its
envelope on unseen cups, and below eq. 1 on them (a small deterministic sample of the
documented measurement)."""

from __future__ import annotations

import json

import numpy as np

from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.quantize import int_model, quantize
from smartcup.model.modelfile import load_model
from smartcup.paths import data_dir


def test_candidate_model_recipe_and_integer_path(tmp_path, run_cli):
    from smartcup.dataset.table import load_dataset
    from smartcup.hil.ccore import load_core

    path = data_dir() / "candidate_model.json"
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
    data = tmp_path / "unseen.csv"
    assert run_cli("simulate", "--cups", "4", "--seed", "2", "--yaw-step", "10",
                   "--samples-per-pose", "2", "--out", data)[0] == 0
    out = tmp_path / "e.json"
    assert run_cli("evaluate", "--model", path, "--data", data, "--split", "cup",
                   "--methods", "model_based,mlp,mlp_int", "--json", out)[0] == 0
    j = json.loads(out.read_text())["methods"]
    mlp, eq1, it = (j[m]["rmse_deg_by_cup"] for m in ("mlp", "model_based", "mlp_int"))
    assert sum(mlp.values()) < sum(eq1.values())
    assert all(abs(it[c] - mlp[c]) < 0.1 for c in mlp)
    g = ref.pa_to_cpa(load_dataset(data).gauge_pa)
    im = int_model(model)
    angle, flags = ref.mlp_predict_flags(im, g)
    assert np.count_nonzero(flags) <= 0.02 * len(g)
    c_angle, c_flags = load_core(im).predict_flags(g)
    assert np.array_equal(c_angle, angle) and np.array_equal(c_flags, flags)
