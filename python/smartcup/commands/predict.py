"""``smartcup predict``: yaw predictions for every row of a dataset CSV.

Writes one CSV row per input row with the columns phi_model_based_deg and
phi_mlp_deg (degrees in [0, 360), empty = no direction); integer engines add
their raw integer columns (e.g. phi_model_based_cdeg, phi_mlp_cdeg, 65535 = no
direction) and mlp_out_of_envelope (1 in contact rows where the integer MLP left its
calibrated ranges, 0 in every other row, as the device's records; not from --engine
device, whose PREDICT replies carry the angles only);
the last column, cup_state, is free, contact, sealed or unknown. The input's
phi_deg and delta_mm columns are optional. The engines are the predictors of
smartcup.predictors; --engine device runs on a board (--port URL or --board NAME).

The defaults are the firmware's: a direction (both methods) only where the cup
state is contact -- the rule of smartcup.cupstate on the gauge pressures
rounded to cPa, exactly as the device classifies each sensor cycle, with
--contact-pa 80 and --seal-pa 15000 -- and the eq. 1 dead-band --deadband-pa
10. ``smartcup evaluate`` scores the predictors ungated (the paper's table).
"""

from __future__ import annotations

import argparse
import io
import sys
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from smartcup.commands._common import add_doc_parser, add_model_option, default_model_or_error

if TYPE_CHECKING:
    from smartcup.predictors import OpenOptions, Outputs, Predictor

from smartcup.protocol_spec import DEADBAND_MAX_CPA, THRESHOLD_MAX_CPA, THRESHOLD_MIN_CPA

#: The firmware's SET_DEADBAND and SET_THRESHOLDS ranges (the protocol spec's), checked
#: for every engine so that host and device accept the same inputs.
DEADBAND_MAX_PA = DEADBAND_MAX_CPA / 100
THRESHOLD_MIN_PA = THRESHOLD_MIN_CPA / 100
THRESHOLD_MAX_PA = THRESHOLD_MAX_CPA / 100


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.predictors import PREDICTORS

    p = add_doc_parser(sub, "predict", "predict the yaw for every row of a CSV", __doc__)
    p.add_argument("--data", required=True, metavar="CSV", help="input dataset CSV")
    add_model_option(p)
    p.add_argument("--out", default="-", metavar="PATH", help="output CSV (default: stdout)")
    p.add_argument(
        "--engine",
        default="float",
        choices=list(PREDICTORS),
        help="; ".join(f"{e.name}: {e.description}" for e in PREDICTORS.values())
        + " (default: float)",
    )
    from smartcup.hil.device_verify import add_device_options

    add_device_options(p, verify=False)
    from smartcup.cupstate import (
        DEFAULT_CONTACT_CPA,
        DEFAULT_DEADBAND_CPA,
        DEFAULT_SEAL_CPA,
    )

    p.add_argument(
        "--deadband-pa",
        type=float,
        default=DEFAULT_DEADBAND_CPA / 100,
        metavar="PA",
        help="eq. 1 dead-band: no direction when |v| < PA (default: %(default)g, the "
        "firmware's; 0 = off)",
    )
    p.add_argument(
        "--contact-pa",
        type=float,
        default=DEFAULT_CONTACT_CPA / 100,
        metavar="PA",
        help="contact when the four chambers' vacuum sums to >= PA (default: %(default)g, "
        "the firmware's)",
    )
    p.add_argument(
        "--seal-pa",
        type=float,
        default=DEFAULT_SEAL_CPA / 100,
        metavar="PA",
        help="sealed when every chamber's vacuum is >= PA (default: %(default)g, the "
        "firmware's)",
    )
    p.set_defaults(func=run)


def gate_columns(cols: dict[str, np.ndarray], gauge_pa: np.ndarray, contact_cpa: int,
                 seal_cpa: int) -> dict[str, np.ndarray]:
    """Adds ``cup_state`` and gates every angle column outside contact: degrees to NaN,
    centidegrees to 65535 (the device's "no direction"), the out-of-envelope flag to 0
    (as the device: the flag goes with the MLP's angle)."""
    from smartcup.cupstate import CupState, classify_cpa, gate_envelope_flag
    from smartcup.fixedpoint.reference import NO_ANGLE, pa_to_cpa

    g = np.asarray(gauge_pa, dtype=np.float64)
    state = classify_cpa(pa_to_cpa(np.where(np.isfinite(g), g, 0.0)), contact_cpa, seal_cpa)
    state = np.where(np.isfinite(g).all(axis=1), state, CupState.UNKNOWN)
    off = state != CupState.CONTACT
    out: dict[str, np.ndarray] = {}
    for name, a in cols.items():
        a = np.asarray(a)
        if name.endswith("_cdeg"):
            out[name] = np.where(off, NO_ANGLE, a).astype(np.int64)
        elif name.endswith("_deg"):
            out[name] = np.where(off, np.nan, a.astype(np.float64))
        elif name == "mlp_out_of_envelope":
            out[name] = gate_envelope_flag(a, state)
        else:
            out[name] = a
    labels = np.array([c.label for c in CupState], dtype=object)
    out["cup_state"] = labels[state]
    return out


def prediction_columns(out: Outputs) -> dict[str, np.ndarray]:
    """The CSV columns of a session's outputs, in order: phi_model_based_deg, phi_mlp_deg
    (degrees, NaN = no direction), then for an integer predictor phi_model_based_cdeg,
    phi_mlp_cdeg (65535 = no direction) and, where the implementation reports it,
    mlp_out_of_envelope (1 when the integer MLP left its calibrated ranges, else 0)."""
    cols: dict[str, np.ndarray] = {"phi_model_based_deg": out.deg("eq1"),
                                   "phi_mlp_deg": out.deg("mlp")}
    if out.eq1_cdeg is not None and out.mlp_cdeg is not None:
        cols["phi_model_based_cdeg"] = np.asarray(out.eq1_cdeg, dtype=np.int64)
        cols["phi_mlp_cdeg"] = np.asarray(out.mlp_cdeg, dtype=np.int64)
    if out.out_of_envelope is not None:
        cols["mlp_out_of_envelope"] = (np.asarray(out.out_of_envelope) != 0).astype(np.int64)
    return cols


def device_options(pred: Predictor, args: argparse.Namespace) -> OpenOptions:
    """The device options of ``args`` for ``pred``; a one-line error when --port/--board
    are given to a predictor that is not a device, or missing for one that is."""
    from smartcup.errors import SmartcupError
    from smartcup.predictors import OpenOptions

    port, board = getattr(args, "port", None), getattr(args, "board", None)
    if pred.device and not (port or board):
        raise SmartcupError(f"engine {args.engine} needs --port URL or --board NAME")
    if (port or board) and not pred.device:
        raise SmartcupError(f"--port/--board select a device; engine {args.engine} is not one")
    return OpenOptions(port=port, board=board, window=getattr(args, "window", None))


def format_columns(cols: dict[str, np.ndarray]) -> str:
    names = list(cols)
    str_cols = []
    for name in names:
        a = np.asarray(cols[name])
        if a.dtype == object:
            str_cols.append([str(x) for x in a])
        elif np.issubdtype(a.dtype, np.integer):
            str_cols.append([str(int(x)) for x in a])
        else:
            str_cols.append(["" if not np.isfinite(x) else f"{x:.6f}" for x in a.astype(float)])
    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    n = len(str_cols[0]) if str_cols else 0
    for i in range(n):
        buf.write(",".join(c[i] for c in str_cols) + "\n")
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    from smartcup.dataset.table import load_data
    from smartcup.errors import SmartcupError
    from smartcup.model.modelfile import atomic_write_bytes, load_model
    from smartcup.predictors import get

    db = float(args.deadband_pa)
    if not (np.isfinite(db) and db >= 0 and int(np.rint(db * 100.0)) <= DEADBAND_MAX_CPA):
        raise SmartcupError(f"--deadband-pa must be in 0..{DEADBAND_MAX_PA} Pa (the firmware's "
                            f"range, 0..{DEADBAND_MAX_CPA} cPa)")
    thresholds = {}
    for opt in ("contact_pa", "seal_pa"):
        v = float(getattr(args, opt))
        cpa = int(np.rint(v * 100.0)) if np.isfinite(v) else 0
        if not THRESHOLD_MIN_CPA <= cpa <= THRESHOLD_MAX_CPA:
            raise SmartcupError(f"--{opt.replace('_', '-')} must be in "
                                f"{THRESHOLD_MIN_PA}..{THRESHOLD_MAX_PA} Pa (the firmware's "
                                f"range, {THRESHOLD_MIN_CPA}..{THRESHOLD_MAX_CPA} cPa)")
        thresholds[opt] = cpa
    pred = get(args.engine)
    options = device_options(pred, args)
    ds = load_data(args.data, require_labels=False)
    model_path = args.model or default_model_or_error(ds.n_chambers)
    model = load_model(model_path)
    if ds.n_chambers != model.inputs:
        raise SmartcupError(f"{args.data}: {ds.n_chambers} chambers, but the model "
                            f"{model_path} takes {model.inputs} inputs")
    with pred.open(model, replace(options, model_path=args.model), args.engine) as session:
        cols = prediction_columns(session.predict(ds.gauge_pa, float(args.deadband_pa)))
    for k, v in cols.items():
        if np.shape(v) != (len(ds),):
            raise SmartcupError(f"engine {args.engine}: column {k} has the wrong length")
    cols = gate_columns(cols, ds.gauge_pa, thresholds["contact_pa"], thresholds["seal_pa"])
    text = format_columns(cols)
    if args.out == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
    else:
        atomic_write_bytes(args.out, text.encode())
    return 0
