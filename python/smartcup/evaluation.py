"""The paper's table: RMSE of phi for eq. 1 and the MLP, mean +/- std over K runs.

Each run k = 0..K-1 re-splits the data 80/20 with seed ``seed + k``, trains a fresh
MLP on the training part and evaluates every registered method on the validation
part. With a given trained model (``evaluate_model``) there is one run, on the
model's own validation split (recomputed from its stored seed and split settings
when the dataset's SHA-256 matches the model's; on any other dataset every row is
evaluated).

Extension point: :func:`register_method` adds a row, ``fn(model, split) -> phi
degrees (NaN = no direction)``. The integer path registers ``mlp_int`` and
``model_based_int`` from its plugin module (see :mod:`smartcup.engines`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from smartcup.angles import rmse_deg
from smartcup.dataset import Dataset
from smartcup.errors import SmartcupError
from smartcup.model_based import predict_eq1_deg
from smartcup.modelfile import MLPModel, predict_deg
from smartcup.training import TrainConfig, dataset_split, fit, split_indices

MethodFn = Callable[[MLPModel, Dataset], np.ndarray]

PAPER_RMSE_DEG: dict[str, tuple[float, float]] = {
    "mlp": (17.23, 0.61),
    "model_based": (20.49, 0.30),
}
"""The paper's Table (Lee et al. 2024): RMSE of phi, mean +/- std, degrees."""
PAPER_SAMPLES = 25273


@dataclass(frozen=True)
class Method:
    name: str
    fn: MethodFn
    description: str = ""
    paper: str | None = None  # key into PAPER_RMSE_DEG for the "paper" column
    # Which models the method can run on (None: all). A method that does not apply to
    # the model (e.g. the integer path on the lab's sigmoid360 head) is left out of the
    # default "all methods" set, and an error only when asked for by --methods.
    applies: Callable[[MLPModel], bool] | None = None


METHODS: dict[str, Method] = {}


def register_method(
    name: str,
    fn: MethodFn,
    description: str = "",
    paper: str | None = None,
    applies: Callable[[MLPModel], bool] | None = None,
) -> None:
    """Add (or replace) an evaluation method; rows appear in registration order."""
    METHODS[name] = Method(name, fn, description, paper, applies)


def applicable(names: list[str], model: MLPModel) -> tuple[list[str], list[str]]:
    """(methods that apply to ``model``, methods left out)."""
    keep = [m for m in names if METHODS[m].applies is None or METHODS[m].applies(model)]
    return keep, [m for m in names if m not in keep]


register_method(
    "model_based",
    lambda model, ds: predict_eq1_deg(ds.gauge_pa),
    "paper eq. 1 (float)",
    "model_based",
)
register_method("mlp", lambda model, ds: predict_deg(model, ds.gauge_pa), "float MLP", "mlp")


@dataclass
class RunResult:
    seed: int
    rmse: dict[str, float]
    by_offset: dict[str, dict[str, float]]
    no_direction: dict[str, int]
    val_idx: np.ndarray
    predictions: dict[str, np.ndarray]
    train_seconds: float = 0.0


@dataclass
class Report:
    samples: int
    runs: list[RunResult]
    train_samples: int
    val_samples: int
    methods: list[str]
    source: str = "retrained"  # or "model"
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "samples": self.samples,
            "runs": len(self.runs),
            "train_samples": self.train_samples,
            "val_samples": self.val_samples,
            "source": self.source,
            "seeds": [r.seed for r in self.runs],
            "methods": {},
        }
        out.update(self.extra)
        for m in self.methods:
            vals = np.array([r.rmse[m] for r in self.runs], dtype=float)
            offs = sorted({k for r in self.runs for k in r.by_offset.get(m, {})}, key=float)
            entry: dict[str, Any] = {
                "rmse_deg_mean": _num(np.mean(vals)),
                "rmse_deg_std": _num(np.std(vals)) if len(vals) > 1 else 0.0,
                "rmse_deg_runs": [_num(v) for v in vals],
                "rmse_deg_by_offset_mm": {
                    k: _num(np.mean([r.by_offset[m][k] for r in self.runs if k in r.by_offset[m]]))
                    for k in offs
                },
                "no_direction": int(sum(r.no_direction[m] for r in self.runs)),
            }
            meth = METHODS.get(m)
            if meth is not None and meth.paper in PAPER_RMSE_DEG:
                pm, ps = PAPER_RMSE_DEG[meth.paper]
                entry["paper_rmse_deg_mean"] = pm
                entry["paper_rmse_deg_std"] = ps
            out["methods"][m] = entry
        return out


def _num(x: float) -> float | None:
    x = float(x)
    return round(x, 6) if np.isfinite(x) else None


def _offset_key(d: float) -> str:
    return str(int(d)) if float(d).is_integer() else repr(float(d))


def run_methods(
    model: MLPModel, val: Dataset, methods: list[str]
) -> tuple[dict[str, float], dict[str, dict[str, float]], dict[str, int], dict[str, np.ndarray]]:
    if val.phi_deg is None:
        raise SmartcupError(f"{val.name}: evaluation needs a phi_deg column")
    rmse: dict[str, float] = {}
    by_off: dict[str, dict[str, float]] = {}
    nodir: dict[str, int] = {}
    preds: dict[str, np.ndarray] = {}
    for m in methods:
        pred = np.asarray(METHODS[m].fn(model, val), dtype=np.float64)
        if pred.shape != (len(val),):
            raise SmartcupError(f"method {m} returned shape {pred.shape}, expected ({len(val)},)")
        preds[m] = pred
        rmse[m] = rmse_deg(pred, val.phi_deg)
        nodir[m] = int(np.count_nonzero(~np.isfinite(pred)))
        by_off[m] = {}
        if val.delta_mm is not None:
            for d in np.unique(val.delta_mm):
                sel = val.delta_mm == d
                by_off[m][_offset_key(d)] = rmse_deg(pred[sel], val.phi_deg[sel])
    return rmse, by_off, nodir, preds


def resolve_methods(names: list[str] | None) -> list[str]:
    if not names:
        return list(METHODS)
    unknown = [n for n in names if n not in METHODS]
    if unknown:
        raise SmartcupError(
            f"unknown method {', '.join(unknown)} (available: {', '.join(METHODS)})"
        )
    return list(names)


def evaluate(
    ds: Dataset,
    runs: int = 5,
    seed: int = 0,
    cfg: TrainConfig | None = None,
    methods: list[str] | None = None,
    progress: bool = False,
) -> Report:
    """K runs: re-split with seed + k, retrain, evaluate every method on validation."""
    if runs < 1:
        raise SmartcupError("--runs must be >= 1")
    if ds.phi_deg is None:
        raise SmartcupError(f"{ds.name}: evaluation needs a phi_deg column")
    cfg = cfg or TrainConfig()
    names = resolve_methods(methods)
    skipped: list[str] = []
    results = []
    it = range(runs)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="evaluate", unit="run", leave=False, disable=None)
    n_tr = n_va = 0
    for k in it:
        ck = replace(cfg, seed=int(seed) + k)
        tr, va = dataset_split(ds, ck)
        res = fit(ds, ck, progress=progress, split=(tr, va))
        if not methods and k == 0:  # default set: leave out what this head cannot run
            names, skipped = applicable(names, res.model)
        val = ds.subset(va)
        rmse, by_off, nodir, preds = run_methods(res.model, val, names)
        results.append(RunResult(ck.seed, rmse, by_off, nodir, va, preds, res.seconds))
        n_tr, n_va = int(tr.size), int(va.size)
    return Report(
        len(ds),
        results,
        n_tr,
        n_va,
        names,
        "retrained",
        {
            "train_config": {
                "epochs": cfg.epochs,
                "batch_size": cfg.batch_size,
                "lr": cfg.lr,
                "head": cfg.head,
                "split": cfg.split,
            },
            **({"skipped_methods": skipped} if skipped else {}),
        },
    )


def model_split(model: MLPModel, ds: Dataset) -> tuple[np.ndarray, np.ndarray, str]:
    """The model's own (train, val) split of ``ds``, or (all, all) if ds is other data."""
    if model.data.get("sha256") == ds.sha256 and ds.sha256:
        frac = float(model.training.get("train_fraction", 0.8))
        split = str(model.training.get("split", "sample"))
        groups = None
        if split == "pose":
            if ds.pose_id is None:
                raise SmartcupError(f"{ds.name}: the model used a pose split; need pose_id")
            groups = ds.pose_id
        tr, va = split_indices(len(ds), model.seed, frac, groups)
        return tr, va, "model validation split"
    idx = np.arange(len(ds))
    return np.array([], dtype=np.int64), idx, "all rows (not the model's training data)"


def evaluate_model(model: MLPModel, ds: Dataset, methods: list[str] | None = None) -> Report:
    """One run with a given model on its validation split (or all rows of other data)."""
    names = resolve_methods(methods)
    skipped: list[str] = []
    if not methods:
        names, skipped = applicable(names, model)
    tr, va, what = model_split(model, ds)
    val = ds.subset(va)
    rmse, by_off, nodir, preds = run_methods(model, val, names)
    return Report(
        len(ds),
        [RunResult(model.seed, rmse, by_off, nodir, va, preds)],
        int(tr.size),
        int(va.size),
        names,
        "model",
        {"evaluated_on": what, "head": model.head,
         **({"skipped_methods": skipped} if skipped else {})},
    )


def format_table(rep: Report) -> str:
    """The paper's comparison as text."""
    j = rep.to_json()
    lines = []
    k = len(rep.runs)
    lines.append(
        f"samples: {rep.samples} (paper: {PAPER_SAMPLES}); train {rep.train_samples} / "
        f"validation {rep.val_samples} per run; runs: {k}"
        + (f" ({j['evaluated_on']})" if "evaluated_on" in j else "")
    )
    lines.append(f"{'method':<18}{'RMSE phi (deg)':>20}{'paper (deg)':>20}")
    for m in rep.methods:
        e = j["methods"][m]
        mine = _pm(e["rmse_deg_mean"], e["rmse_deg_std"] if k > 1 else None)
        paper = (
            _pm(e["paper_rmse_deg_mean"], e["paper_rmse_deg_std"])
            if "paper_rmse_deg_mean" in e
            else "-"
        )
        nd = f"  ({e['no_direction']} no direction)" if e["no_direction"] else ""
        lines.append(f"{m:<18}{mine:>20}{paper:>20}{nd}")
    if j.get("skipped_methods"):
        head = rep.extra.get("head") or rep.extra.get("train_config", {}).get("head")
        lines.append(f"(not applicable to head {head}: {', '.join(j['skipped_methods'])})")
    offs = sorted(
        {o for m in rep.methods for o in j["methods"][m]["rmse_deg_by_offset_mm"]}, key=float
    )
    if offs:
        lines.append("")
        lines.append("RMSE by offset (deg), mean over runs")
        lines.append(f"{'offset (mm)':<18}" + "".join(f"{o:>8}" for o in offs))
        for m in rep.methods:
            bo = j["methods"][m]["rmse_deg_by_offset_mm"]
            lines.append(f"{m:<18}" + "".join(_cell(bo.get(o)) for o in offs))
    return "\n".join(lines)


def _pm(m: float | None, s: float | None) -> str:
    if m is None:
        return "n/a"
    if s is None:  # a single run has no spread
        return f"{m:.2f}"
    return f"{m:.2f} +/- {s:.2f}"


def _cell(v: float | None) -> str:
    return f"{v:8.2f}" if v is not None else f"{'n/a':>8}"
