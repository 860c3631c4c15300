"""The search policy's header: the integer policy rendered through the direction model's
template (:func:`smartcup.codegen.render.render_header`, ``SC_MODEL_POLICY`` set;
docs/search.md, "The search policy")."""

from __future__ import annotations

import hashlib
from typing import Any

from smartcup.codegen.render import render_header
from smartcup.search.policy import DIR_TABLE, HISTORY, N_DIRS, N_FEATURES, Policy, int_policy


def header_policy() -> dict[str, Any]:
    """The policy macros of the header (the feature layout and the direction table)."""
    return {"history": HISTORY, "dirs": N_DIRS,
            "cos": ", ".join(str(c) for c, _s in DIR_TABLE),
            "sin": ", ".join(str(s) for _c, s in DIR_TABLE)}


def policy_header(p: Policy, policy_bytes: bytes | None = None) -> str:
    """The policy's smartcup_model.h: the integer policy through the direction model's
    template (:func:`smartcup.codegen.render.render_header`), SC_MODEL_POLICY set."""
    t = p.training
    meta = {"description": f"search policy {N_FEATURES}-"
                           + "-".join(str(h) for h in p.net.hidden) + "-2",
            "model_sha256": hashlib.sha256(policy_bytes).hexdigest() if policy_bytes else "n/a",
            "data_name": f"{t.get('method', 'n/a')} rollouts, lab polygons, "
                         f"cup {t.get('cup', '0')}",
            "data_samples": t.get("readings", "n/a"), "data_sha256": "n/a",
            "train_samples": t.get("readings", "n/a"), "val_samples": 0,
            "seed": p.net.seed, "val_rmse": "n/a", "mb_rmse": "n/a"}
    return render_header(int_policy(p), meta, policy=header_policy())
