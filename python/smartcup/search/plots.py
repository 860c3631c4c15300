"""``smartcup search --plot``: a trajectory grid and box plots (matplotlib, Agg)."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from smartcup.model.modelfile import atomic_write_bytes


def _draw_surface(ax: Any, geom: Any, box: tuple[float, float, float, float]) -> None:
    import shapely
    from shapely.geometry import box as sbox

    g = geom.intersection(sbox(*box))
    for poly in getattr(g, "geoms", [g]):
        if poly.is_empty or poly.geom_type != "Polygon":
            continue
        x, y = poly.exterior.xy
        ax.fill(x, y, fc="0.8", ec="0.3", lw=0.6)
        for ring in poly.interiors:
            x, y = ring.xy
            ax.fill(x, y, fc="white", ec="0.3", lw=0.6)
    del shapely


def trajectory_png(trials: list[tuple[Any, Any, str]], path: str | Path,
                   title: str = "") -> None:
    """Grid of trials: (world, TrialResult, label). Surface grey, eroded set (where the
    cup fits) green, path red dots, start circle blue, final cup circle black."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, len(trials))
    cols = int(np.ceil(np.sqrt(n)))
    rows = int(np.ceil(n / cols))
    fig, axs = plt.subplots(rows, cols, figsize=(3 * cols, 3 * rows), squeeze=False)
    for ax in axs.flat:
        ax.axis("off")
    for ax, (world, res, label) in zip(axs.flat, trials, strict=False):
        p = np.array(res.path) if res.path else np.array([[*world.start_xy, 0.0]])
        r = world.radius_mm
        lo = p[:, :2].min(axis=0) - 3 * r
        hi = p[:, :2].max(axis=0) + 3 * r
        span = float(max(hi - lo))
        c = (lo + hi) / 2
        box = (c[0] - span / 2, c[1] - span / 2, c[0] + span / 2, c[1] + span / 2)
        _draw_surface(ax, world.surface, box)
        er = world.eroded
        if not er.is_empty:
            from shapely.geometry import box as sbox

            eg = er.intersection(sbox(*box))
            for poly in getattr(eg, "geoms", [eg]):
                if poly.geom_type == "Polygon" and not poly.is_empty:
                    x, y = poly.exterior.xy
                    ax.fill(x, y, fc=(0.3, 0.8, 0.3, 0.5), ec="none")
        ax.plot(p[:, 0], p[:, 1], "-", color="r", lw=0.5)
        ax.plot(p[:, 0], p[:, 1], ".", color="r", ms=2)
        t = np.linspace(0, 2 * np.pi, 64)
        ax.plot(p[0, 0] + r * np.cos(t), p[0, 1] + r * np.sin(t), color="b", lw=0.6)
        ax.plot(p[-1, 0] + r * np.cos(t), p[-1, 1] + r * np.sin(t), color="k", lw=0.6)
        ax.set_xlim(box[0], box[2])
        ax.set_ylim(box[1], box[3])
        ax.set_aspect("equal")
        ax.set_title(f"{label}: {'sealed' if res.sealed else res.cause} in {res.steps}",
                     fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def boxplot_png(cells: list[Any], path: str | Path, title: str = "") -> None:
    """Steps and path length of the sealed trials, one box per cell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [f"{c.method}\n{c.controller}" for c in cells]
    steps = [[r.steps for r in c.results if r.sealed] or [np.nan] for c in cells]
    paths = [[r.path_mm for r in c.results if r.sealed] or [np.nan] for c in cells]
    rates = [c.summary()["seal_rate"] for c in cells]
    fig, axs = plt.subplots(3, 1, figsize=(max(6.0, 0.8 * len(cells)), 9), sharex=True)
    pos = list(range(1, len(cells) + 1))
    axs[0].bar(pos, [100 * (r or 0) for r in rates], color="0.5")
    axs[0].set_ylabel("sealed, % of feasible")
    axs[1].boxplot(steps, positions=pos)
    axs[1].set_ylabel("steps to seal")
    axs[2].boxplot(paths, positions=pos)
    axs[2].set_ylabel("path to seal, mm")
    axs[2].set_xticks(pos, labels, fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def _save(fig: Any, path: str | Path) -> None:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
