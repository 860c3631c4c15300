"""The committed cups models of 3 and 6 chambers: the documented recipe, one input per
chamber, and below eq. 1 on a few unseen cups of their chamber count (a small deterministic
sample of the measurement of benchmarks/nchamber_cups.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import smartcup
from smartcup.dataset.simulator import SimParams, simulate_cups
from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.quantize import int_model
from smartcup.model.angles import rmse_deg
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import load_model, predict_deg

DATA = Path(smartcup.__file__).parent / "data"
# chambers -> (training cups, SHA-256 of the training CSV of the documented command, the
# recipe's options beyond the common ones: symmetry augmentation, per-cup loss weight)
RECIPES = {
    3: (1600, "88e4cf0444725d58039f184e805e39850427565ebc0f25891754c0425b7430e0",
        {"aug_symmetry": True, "cup_weight": 2.0}),
    6: (400, "fb653504ea813b72914f47d69a3dd8f75abcf57d71c1afa3120c945c0c463566",
        {"aug_symmetry": True, "cup_weight": 2.0}),
}


@pytest.mark.parametrize("n", sorted(RECIPES))
def test_cups_model_recipe_and_unseen_cups(n):
    model = load_model(DATA / f"cups{n}_model.json")
    cups, sha, extra = RECIPES[n]
    assert model.inputs == n
    assert (model.format_version, model.channel_map, model.body_offset_deg) == (
        2, tuple(range(n)), 0.0)
    # docs/usage.md, "Cups of 3 to 8 chambers": `simulate --chambers n --cups C --seed 11
    # --samples-per-pose 2` (72 yaws x 8 offsets x 2 samples per cup), 80 % of the cups
    # trained on, the cups model's options, training seed 1
    assert model.data["sha256"] == sha and model.data["name"] == f"cups{n}_train.csv"
    assert (model.data["samples"], model.training["train_samples"], model.seed) == (
        cups * 1152, round(0.8 * cups) * 1152, 1)
    t = model.training
    assert (t["split"], t["snap_epochs"], t["aug_gain_sigma"], t["epochs"], t["batch_size"],
            t["lr"], t["schedule"], t["loss"]) == (
        "cup", 2, 0.1, 30, 256, 3e-3, "cosine", "mean_wrapped_sq_rad_sincos")
    assert {k: t[k] for k in ("aug_symmetry", "cup_weight") if k in t} == extra
    # 6 unseen cups (population seed 2, never trained on), 10 deg yaw steps
    res = simulate_cups(6, SimParams(yaw_step_deg=10.0, samples_per_pose=2, n_chambers=n),
                        seed=2)
    g = res.p - res.p_atm[:, None]
    mlp, eq1 = predict_deg(model, g), predict_eq1_deg(g)
    m = np.array([rmse_deg(mlp[res.cup_id == c], res.phi_deg[res.cup_id == c]) for c in range(6)])
    e = np.array([rmse_deg(eq1[res.cup_id == c], res.phi_deg[res.cup_id == c]) for c in range(6)])
    assert m.mean() < e.mean()
    assert (m < e).sum() >= 4
    # the integer MLP within 0.1 deg RMSE of the float one on every cup (the goal; an
    # RMSE over float angles, so a tolerance)
    it = ref.cdeg_to_deg(ref.mlp_predict(int_model(model), ref.pa_to_cpa(g)))
    i = np.array([rmse_deg(it[res.cup_id == c], res.phi_deg[res.cup_id == c])
                  for c in range(6)])
    assert np.abs(i - m).max() < 0.1
