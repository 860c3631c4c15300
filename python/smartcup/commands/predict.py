"""``smartcup predict``: yaw predictions for every row of a dataset CSV.

Writes one CSV row per input row with the columns phi_model_based_deg and
phi_mlp_deg (degrees in [0, 360), empty = no direction); integer engines add
their raw integer columns (e.g. phi_model_based_cdeg, phi_mlp_cdeg, 65535 = no
direction); the last column, cup_state, is free, contact, sealed or unknown.
The input's phi_deg and delta_mm columns are optional.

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

import numpy as np

from smartcup.commands._common import add_doc_parser, add_model_option

DEADBAND_MAX_PA = (2**32 - 1) // 100  # 42,949,672 Pa = uint32 cPa
#: SET_THRESHOLDS range of the firmware: 1..17236893 cPa
THRESHOLD_MIN_PA = 0.01
THRESHOLD_MAX_PA = 172368.93


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.engines import ENGINES, load_plugins

    load_plugins()
    p = add_doc_parser(sub, "predict", "predict the yaw for every row of a CSV", __doc__)
    p.add_argument("--data", required=True, metavar="CSV", help="input dataset CSV")
    add_model_option(p)
    p.add_argument("--out", default="-", metavar="PATH", help="output CSV (default: stdout)")
    p.add_argument(
        "--engine",
        default="float",
        choices=list(ENGINES),
        help="; ".join(f"{e.name}: {e.description}" for e in ENGINES.values())
        + " (default: float)",
    )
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
    centidegrees to 65535 (the device's "no direction")."""
    from smartcup.cupstate import CupState, classify_cpa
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
        else:
            out[name] = a
    labels = np.array([c.label for c in CupState], dtype=object)
    out["cup_state"] = labels[state]
    return out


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
    from smartcup.dataset import load_data
    from smartcup.engines import ENGINES
    from smartcup.errors import SmartcupError
    from smartcup.modelfile import atomic_write_bytes, load_model
    from smartcup.paths import default_model_path

    if not 0 <= args.deadband_pa <= DEADBAND_MAX_PA:
        # the integer engines take it as a uint32 in cPa; any |v| is below this anyway
        raise SmartcupError(f"--deadband-pa must be in 0..{DEADBAND_MAX_PA:,} Pa")
    thresholds = {}
    for opt in ("contact_pa", "seal_pa"):
        v = float(getattr(args, opt))
        cpa = int(np.rint(v * 100.0)) if np.isfinite(v) else 0
        if not 1 <= cpa <= 17236893:
            raise SmartcupError(f"--{opt.replace('_', '-')} must be in "
                                f"{THRESHOLD_MIN_PA}..{THRESHOLD_MAX_PA} Pa (the firmware's "
                                "range, 1..17236893 cPa)")
        thresholds[opt] = cpa
    model = load_model(args.model or default_model_path())
    ds = load_data(args.data, require_labels=False)
    cols = ENGINES[args.engine].fn(model, ds, float(args.deadband_pa))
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
