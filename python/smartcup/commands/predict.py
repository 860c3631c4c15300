"""``smartcup predict``: yaw predictions for every row of a dataset CSV.

Writes one CSV row per input row with the columns phi_model_based_deg and
phi_mlp_deg (degrees in [0, 360), empty = no direction in the eq. 1 dead-band);
integer engines add their raw integer columns (e.g. phi_model_based_cdeg,
phi_mlp_cdeg). The input's phi_deg and delta_mm columns are optional.
"""

from __future__ import annotations

import argparse
import io
import sys

import numpy as np

from smartcup.commands._common import add_doc_parser, add_model_option

DEADBAND_MAX_PA = (2**32 - 1) // 100  # 42,949,672 Pa = uint32 cPa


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
    p.add_argument(
        "--deadband-pa",
        type=float,
        default=0.0,
        metavar="PA",
        help="eq. 1 dead-band: no direction when |v| < PA (default: 0 = off)",
    )
    p.set_defaults(func=run)


def format_columns(cols: dict[str, np.ndarray]) -> str:
    names = list(cols)
    str_cols = []
    for name in names:
        a = np.asarray(cols[name])
        if np.issubdtype(a.dtype, np.integer):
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
    model = load_model(args.model or default_model_path())
    ds = load_data(args.data, require_labels=False)
    cols = ENGINES[args.engine].fn(model, ds, float(args.deadband_pa))
    for k, v in cols.items():
        if np.shape(v) != (len(ds),):
            raise SmartcupError(f"engine {args.engine}: column {k} has the wrong length")
    text = format_columns(cols)
    if args.out == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
    else:
        atomic_write_bytes(args.out, text.encode())
    return 0
