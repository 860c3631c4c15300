"""The search policy's header: the integer policy rendered through the direction model's
template (:func:`smartcup.codegen.render.render_header`, ``SC_MODEL_POLICY`` set;
docs/search.md, "The search policy").

    python -m smartcup.codegen.render_policy [--check] [--policy FILE] [--out PATH]

writes the header of the policy FILE (default: the committed
``python/smartcup/data/search_policy.json``) to PATH (default: the checkout's
``firmware/include/policy/smartcup_model.h``, the policy every firmware image carries
by default, make variable ``POLICY_HEADER_DIR``). ``--check`` writes nothing and exits 1
when PATH differs from the rendering. The output is deterministic: the same policy file
gives a byte-identical header.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path
from typing import Any

from smartcup.codegen.render import render_header
from smartcup.search.policy import DIR_TABLE, HISTORY, N_DIRS, N_FEATURES, Policy, int_policy

#: The committed policy header, relative to the repository root.
POLICY_HEADER = "firmware/include/policy/smartcup_model.h"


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


def policy_file_header(path: str | Path) -> str:
    """The header of the policy file ``path`` (its bytes give the header's model_sha256)."""
    from smartcup.search.policy import load_policy

    return policy_header(load_policy(path), Path(path).read_bytes())


def main(argv: list[str] | None = None) -> int:
    from smartcup.errors import SmartcupError
    from smartcup.search.policy import default_policy_path

    ap = argparse.ArgumentParser(prog="python -m smartcup.codegen.render_policy",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if the header differs from its rendering")
    ap.add_argument("--policy", default=None, help="policy file (default: the committed one)")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"header to write (default: <checkout>/{POLICY_HEADER})")
    args = ap.parse_args(argv)
    out = args.out or Path(__file__).resolve().parent.parent / POLICY_HEADER
    try:
        text = policy_file_header(args.policy or default_policy_path())
    except SmartcupError as exc:
        print(f"smartcup: error: {exc}", file=sys.stderr)
        return 2
    old = out.read_text() if out.exists() else None
    if old == text:
        return 0
    if args.check:
        print(f"render_policy: out of date: {out}", file=sys.stderr)
        return 1
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
