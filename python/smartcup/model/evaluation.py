"""The paper's table: RMSE of phi for eq. 1 and the MLP, mean +/- std over K runs.

Each run k = 0..K-1 re-splits the data 80/20 with seed ``seed + k``, trains a fresh
MLP on the training part and evaluates every registered method on the validation
part. With a given trained model (``evaluate_model``) there is one run, on the
model's own validation split (recomputed from its stored seed and split settings
when the dataset's SHA-256 matches the model's; on any other dataset every row is
evaluated).

The rows (:data:`METHODS`) are predictors of :mod:`smartcup.predictors` and one of their
outputs, run ungated with dead-band 0: ``model_based`` and ``mlp`` are the ``float``
predictor's eq. 1 and MLP, ``model_based_int`` and ``mlp_int`` the ``int`` predictor's (the
integer path's Python reference). Adding a row is one :class:`Method` line below.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from smartcup.dataset.table import Dataset
from smartcup.errors import SmartcupError
from smartcup.model.angles import rmse_deg
from smartcup.model.modelfile import MLPModel
from smartcup.model.training import TrainConfig, dataset_split, fit, split_indices

PAPER_RMSE_DEG: dict[str, tuple[float, float]] = {
    "mlp": (17.23, 0.61),
    "model_based": (20.49, 0.30),
}
"""The paper's Table (Lee et al. 2024): RMSE of phi, mean +/- std, degrees."""
PAPER_SAMPLES = 25273


@dataclass(frozen=True)
class Method:
    """A row: ``predictor``'s ``output`` (``eq1`` or ``mlp``, see smartcup.predictors)."""

    name: str
    predictor: str
    output: str
    description: str = ""
    paper: str | None = None  # key into PAPER_RMSE_DEG for the "paper" column
    # Which models the method can run on (None: all). A method that does not apply to
    # the model (e.g. the integer path on the lab's sigmoid360 head) is left out of the
    # default "all methods" set, and an error only when asked for by --methods.
    applies: Callable[[MLPModel], bool] | None = None

    def predict(self, model: MLPModel, ds: Dataset) -> np.ndarray:
        """phi degrees of every row of ``ds`` (NaN = no direction)."""
        from smartcup.predictors import get

        with get(self.predictor).open(model) as session:
            return session.predict(ds.gauge_pa, 0.0, (self.output,)).deg(self.output)


def _int_path_takes(model: MLPModel) -> bool:
    """Whether the integer path takes a model of this chamber count: always for 4 inputs
    (a model it refuses otherwise is an error when run); for other counts, whether it
    quantises (the default methods leave the integer rows out when it does not)."""
    if model.inputs == 4:
        return True
    from smartcup.fixedpoint.quantize import int_model

    try:
        int_model(model)
    except SmartcupError:
        return False
    return True


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("model_based", "float", "eq1", "paper eq. 1 (float)", "model_based"),
        Method("mlp", "float", "mlp", "float MLP", "mlp"),
        Method("model_based_int", "int", "eq1", "eq. 1, integer path (cPa -> cdeg)",
               "model_based", applies=lambda model: _int_path_takes(model)),
        # The integer MLP exists for the sincos head only (quantize refuses sigmoid360):
        # evaluate leaves mlp_int out of its default methods for other heads.
        Method("mlp_int", "int", "mlp", "MLP, integer path (int8 weights, int16 activations)",
               "mlp", applies=lambda model: model.head == "sincos" and _int_path_takes(model)),
    )
}
"""The rows of the table, in order (the default set is all that apply to the model)."""


def applicable(names: list[str], model: MLPModel) -> tuple[list[str], list[str]]:
    """(methods that apply to ``model``, methods left out)."""
    keep = [m for m in names if METHODS[m].applies is None or METHODS[m].applies(model)]
    return keep, [m for m in names if m not in keep]


@dataclass
class RunResult:
    seed: int
    rmse: dict[str, float]
    by_offset: dict[str, dict[str, float]]
    no_direction: dict[str, int]
    val_idx: np.ndarray
    predictions: dict[str, np.ndarray]
    train_seconds: float = 0.0
    by_cup: dict[str, dict[str, float]] = field(default_factory=dict)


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
            cups = sorted({k for r in self.runs for k in r.by_cup.get(m, {})}, key=int)
            if cups:
                # a cup is in the validation side of some runs only: mean over those runs
                entry["rmse_deg_by_cup"] = {
                    k: _num(np.mean([r.by_cup[m][k] for r in self.runs if k in r.by_cup[m]]))
                    for k in cups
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


DEFAULT_OFFSET_BIN_MM = 1.0


def offset_bins(delta_mm: np.ndarray, width_mm: float = DEFAULT_OFFSET_BIN_MM) -> np.ndarray:
    """Bin label of every offset: the bin's lower edge ``floor(d / w) * w`` as text ("7" is
    [7, 8) mm for 1 mm bins, "7.5" is [7.5, 8) for 0.5 mm bins); width 0 keeps every
    distinct offset as its own bin."""
    d = np.asarray(delta_mm, dtype=np.float64)
    if width_mm == 0:
        return np.array([_offset_key(x) for x in d], dtype=object)
    if not (width_mm > 0 and np.isfinite(width_mm)):
        raise SmartcupError(f"--offset-bins must be a width in mm >= 0, got {width_mm}")
    # a small tolerance so that 7.999999999 (a float artefact of 8) bins as 8
    lo = np.floor(d / width_mm + 1e-9) * width_mm
    lo = np.round(lo, 9)
    return np.array([_offset_key(x) for x in lo], dtype=object)


def run_methods(
    model: MLPModel, val: Dataset, methods: list[str], bin_mm: float = DEFAULT_OFFSET_BIN_MM
) -> tuple[dict[str, float], dict[str, dict[str, float]], dict[str, int], dict[str, np.ndarray]]:
    if val.phi_deg is None:
        raise SmartcupError(f"{val.name}: evaluation needs a phi_deg column")
    mlp = [m for m in methods if METHODS[m].output == "mlp"]
    if mlp and model.inputs != val.n_chambers:
        raise SmartcupError(f"{val.name}: {val.n_chambers} chambers, but the model takes "
                            f"{model.inputs} inputs (method {mlp[0]})")
    rmse: dict[str, float] = {}
    by_off: dict[str, dict[str, float]] = {}
    nodir: dict[str, int] = {}
    preds: dict[str, np.ndarray] = {}
    bins = None if val.delta_mm is None else offset_bins(val.delta_mm, bin_mm)
    for m in methods:
        pred = np.asarray(METHODS[m].predict(model, val), dtype=np.float64)
        if pred.shape != (len(val),):
            raise SmartcupError(f"method {m} returned shape {pred.shape}, expected ({len(val)},)")
        preds[m] = pred
        rmse[m] = rmse_deg(pred, val.phi_deg)
        nodir[m] = int(np.count_nonzero(~np.isfinite(pred)))
        by_off[m] = {}
        if bins is not None:
            for d in sorted(set(bins.tolist()), key=float):
                sel = bins == d
                by_off[m][d] = rmse_deg(pred[sel], val.phi_deg[sel])
    return rmse, by_off, nodir, preds


def per_cup(val: Dataset, preds: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """RMSE of every method on every cup of ``val`` (empty without a cup_id column)."""
    if val.cup_id is None or val.phi_deg is None:
        return {}
    out: dict[str, dict[str, float]] = {}
    for m, pred in preds.items():
        out[m] = {}
        for c in np.unique(val.cup_id):
            sel = val.cup_id == c
            out[m][str(int(c))] = rmse_deg(pred[sel], val.phi_deg[sel])
    return out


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
    bin_mm: float = DEFAULT_OFFSET_BIN_MM,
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
        rmse, by_off, nodir, preds = run_methods(res.model, val, names, bin_mm)
        results.append(RunResult(ck.seed, rmse, by_off, nodir, va, preds, res.seconds,
                                 per_cup(val, preds) if cfg.split == "cup" else {}))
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
                "loss": cfg.loss,
            },
            "offset_bin_mm": bin_mm,
            **({"skipped_methods": skipped} if skipped else {}),
            **({"chambers": ds.n_chambers} if ds.n_chambers != 4 else {}),
        },
    )


def model_split(model: MLPModel, ds: Dataset) -> tuple[np.ndarray, np.ndarray, str]:
    """The model's own (train, val) split of ``ds``, or (all, all) if ds is other data."""
    if model.data.get("sha256") == ds.sha256 and ds.sha256 and "calibration" in model.training:
        idx = np.arange(len(ds))
        return idx, idx, "all rows (the model's calibration recording)"
    if model.data.get("sha256") == ds.sha256 and ds.sha256:
        frac = float(model.training.get("train_fraction", 0.8))
        split = str(model.training.get("split", "sample"))
        groups = None
        if split == "pose":
            if ds.pose_id is None:
                raise SmartcupError(f"{ds.name}: the model used a pose split; need pose_id")
            groups = ds.pose_id
        elif split == "cup":
            if ds.cup_id is None:
                raise SmartcupError(f"{ds.name}: the model used a cup split; need cup_id")
            groups = ds.cup_id
        tr, va = split_indices(len(ds), model.seed, frac, groups)
        return tr, va, "model validation split"
    idx = np.arange(len(ds))
    return np.array([], dtype=np.int64), idx, "all rows (not the model's training data)"


def evaluate_model(model: MLPModel, ds: Dataset, methods: list[str] | None = None,
                   bin_mm: float = DEFAULT_OFFSET_BIN_MM, by_cup: bool = False) -> Report:
    """One run with a given model on its validation split (or all rows of other data).

    ``by_cup``: also per-cup figures (needs a cup_id column)."""
    names = resolve_methods(methods)
    skipped: list[str] = []
    if not methods:
        names, skipped = applicable(names, model)
    tr, va, what = model_split(model, ds)
    val = ds.subset(va)
    rmse, by_off, nodir, preds = run_methods(model, val, names, bin_mm)
    if by_cup and val.cup_id is None:
        raise SmartcupError(f"{ds.name}: per-cup figures need a cup_id column")
    cups = per_cup(val, preds) if by_cup else {}
    return Report(
        len(ds),
        [RunResult(model.seed, rmse, by_off, nodir, va, preds, 0.0, cups)],
        int(tr.size),
        int(va.size),
        names,
        "model",
        {"evaluated_on": what, "head": model.head, "offset_bin_mm": bin_mm,
         **({"skipped_methods": skipped} if skipped else {}),
         **({"chambers": ds.n_chambers} if ds.n_chambers != 4 else {})},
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
        what = f"head {head}"
        if rep.extra.get("chambers"):
            what = f"this model (head {head}, {rep.extra['chambers']} chambers)"
        lines.append(f"(not applicable to {what}: {', '.join(j['skipped_methods'])})")
    offs = sorted(
        {o for m in rep.methods for o in j["methods"][m]["rmse_deg_by_offset_mm"]}, key=float
    )
    if offs:
        lines.append("")
        width = rep.extra.get("offset_bin_mm", DEFAULT_OFFSET_BIN_MM)
        what = "distinct offsets" if not width else f"{width:g} mm bins, lower edge"
        lines.append(f"RMSE by offset (deg, {what}), mean over runs")
        lines.append(f"{'offset (mm)':<18}" + "".join(f"{o:>8}" for o in offs))
        for m in rep.methods:
            bo = j["methods"][m]["rmse_deg_by_offset_mm"]
            lines.append(f"{m:<18}" + "".join(_cell(bo.get(o)) for o in offs))
    cup_methods = [m for m in rep.methods if "rmse_deg_by_cup" in j["methods"][m]]
    if cup_methods:
        cups = sorted({c for m in cup_methods for c in j["methods"][m]["rmse_deg_by_cup"]},
                      key=int)
        lines.append("")
        lines.append(f"RMSE by cup (deg), {len(cups)} cups, mean over the runs that held each out")
        lines.append(f"{'cup':<8}" + "".join(f"{m:>18}" for m in cup_methods))
        for c in cups:
            lines.append(f"{c:<8}" + "".join(
                f"{_cell(j['methods'][m]['rmse_deg_by_cup'].get(c)):>18}" for m in cup_methods))
        base = "model_based" if "model_based" in cup_methods else None
        if base is not None:
            for m in cup_methods:
                if m.startswith(base):  # eq. 1 against itself (float / integer)
                    continue
                bm = j["methods"][m]["rmse_deg_by_cup"]
                bb = j["methods"][base]["rmse_deg_by_cup"]
                both = [c for c in cups if bm.get(c) is not None and bb.get(c) is not None]
                if both:
                    wins = sum(bm[c] < bb[c] for c in both)
                    mean_m = float(np.mean([bm[c] for c in both]))
                    mean_b = float(np.mean([bb[c] for c in both]))
                    pct = 100 * (1 - mean_m / mean_b)
                    rel = f"{pct:.1f} % lower" if pct >= 0 else f"{-pct:.1f} % higher"
                    lines.append(
                        f"{m}: mean over cups {mean_m:.2f} deg vs {base} {mean_b:.2f} "
                        f"({rel}), below {base} on {wins}/{len(both)} cups")
    return "\n".join(lines)


def _pm(m: float | None, s: float | None) -> str:
    if m is None:
        return "n/a"
    if s is None:  # a single run has no spread
        return f"{m:.2f}"
    return f"{m:.2f} +/- {s:.2f}"


def _cell(v: float | None) -> str:
    return f"{v:8.2f}" if v is not None else f"{'n/a':>8}"
