"""Figures: the paper's Fig. 2 (predicted vs true phi; data-driven left, model-based right)."""

from __future__ import annotations

import io
import os

import numpy as np

from smartcup.model.angles import rmse_deg
from smartcup.model.modelfile import atomic_write_bytes


def fig2_png(
    phi_true: np.ndarray,
    phi_mlp: np.ndarray,
    phi_model_based: np.ndarray,
    path: str | os.PathLike[str],
    title: str = "",
) -> None:
    """Scatter of predicted vs true yaw for both methods, written as a PNG (atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.8), dpi=110)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, pred, name in (
        (axes[0], phi_mlp, "Data-driven (MLP)"),
        (axes[1], phi_model_based, "Model-based (eq. 1)"),
    ):
        ok = np.isfinite(pred)
        ax.scatter(phi_true[ok], pred[ok], s=2, alpha=0.25, color="tab:blue", rasterized=True)
        ax.plot([0, 360], [0, 360], color="tab:red", lw=1)
        ax.set_xlim(0, 360)
        ax.set_ylim(0, 360)
        ax.set_xticks(range(0, 361, 60))
        ax.set_yticks(range(0, 361, 60))
        ax.set_aspect("equal")
        ax.set_xlabel("true yaw phi (deg)")
        ax.set_title(f"{name}\nRMSE {rmse_deg(pred, phi_true):.2f} deg")
        ax.grid(True, lw=0.3)
    axes[0].set_ylabel("predicted yaw phi (deg)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    atomic_write_bytes(path, buf.getvalue())
