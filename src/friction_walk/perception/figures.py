"""Evaluation pictures: the confusion matrix, the reliability of P(zero-friction material), and the
paper's Fig. 3 layout (image | most likely material | friction quantile, white μ = 0 and black μ = 1)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from friction_walk.materials import NO_LABEL, MaterialTable, load_materials

if TYPE_CHECKING:
    from friction_walk.perception.traversability import TraversabilityReport


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only; never a window
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: Path | str) -> Path:
    """Write ``fig`` to ``path`` (its folder made) and free it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_confusion(confusion: np.ndarray, class_names: list[str] | tuple[str, ...], path: Path | str,
                   title: str = "") -> Path:
    """Row-normalized confusion matrix (rows = true class, so the diagonal is per-class accuracy)."""
    plt = _pyplot()
    conf = np.asarray(confusion, np.float64)
    rows = conf.sum(1, keepdims=True)
    norm = np.divide(conf, rows, out=np.zeros_like(conf), where=rows > 0)
    k = len(class_names)
    fig, ax = plt.subplots(figsize=(0.55 * k + 2.5, 0.55 * k + 1.8), dpi=110)
    im = ax.imshow(norm, vmin=0.0, vmax=1.0, cmap="Blues")
    for i in range(k):
        for j in range(k):
            if norm[i, j] >= 0.005:
                ax.text(j, i, f"{100 * norm[i, j]:.0f}", ha="center", va="center", fontsize=7,
                        color="white" if norm[i, j] > 0.5 else "black")
    labels = [f"{n} ({int(r)})" if r == 0 else n for n, r in zip(class_names, rows[:, 0])]
    ax.set_xticks(range(k), class_names, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(k), labels, fontsize=8)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title or "confusion (% of true-class pixels)", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.04)
    fig.tight_layout()
    return _save(plt, fig, path)


def quantile_gray(quantile: np.ndarray) -> np.ndarray:
    """(H, W) uint8: white μ = 0, black μ = 1 (the paper's figures)."""
    return (255.0 * (1.0 - np.clip(quantile, 0.0, 1.0)) + 0.5).astype(np.uint8)


def plot_examples(images: list[np.ndarray], predictions: list[np.ndarray], quantiles: list[np.ndarray],
                  path: Path | str, truths: list[np.ndarray] | None = None, eta: float = 0.95,
                  materials: MaterialTable | None = None) -> Path:
    """One row per image: image | most likely material | Q_{1-η} (and the ground truth if given),
    with a colour legend of the materials."""
    plt = _pyplot()
    materials = materials or load_materials()
    colors = materials.colors
    cols = 4 if truths is not None else 3
    n = len(images)
    h, w = images[0].shape[:2]
    fig, axes = plt.subplots(n, cols, figsize=(cols * 2.6 * w / max(w, h) + 0.3, n * 2.6 * h / max(w, h) + 1.1),
                             dpi=110, squeeze=False)
    titles = ["image", "most likely material", f"friction quantile $Q_{{{1 - eta:.2f}}}$"] + (
        ["ground truth"] if truths is not None else [])
    for r in range(n):
        panels = [images[r], colors[predictions[r]], quantile_gray(quantiles[r])]
        if truths is not None:
            t = truths[r]
            panels.append(np.where((t == NO_LABEL)[..., None], 0, colors[np.minimum(t, len(colors) - 1)]).astype(np.uint8))
        for c, panel in enumerate(panels):
            ax = axes[r, c]
            ax.imshow(panel, cmap="gray" if panel.ndim == 2 else None, vmin=0, vmax=255, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(titles[c], fontsize=8)
    handles = [plt.Rectangle((0, 0), 1, 1, color=np.array(m.color) / 255.0) for m in materials]
    fig.legend(handles, materials.names, loc="lower center", ncol=7, fontsize=7, frameon=False)
    fig.text(0.99, 0.005, "quantile: white μ = 0, black μ = 1", ha="right", va="bottom", fontsize=6)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return _save(plt, fig, path)


def plot_traversability(report: TraversabilityReport, path: Path | str, title: str = "") -> Path:
    """Reliability of P(zero-friction material): per bin of P0, its mean against the share of those
    pixels truly zero-friction (on the diagonal = as likely as it says), dots sized by pixel count;
    the 1 - η line is where the planner's quantile drops to 0."""
    plt = _pyplot()
    bins = [b for b in report.bins if b[2] > 0]
    fig, ax = plt.subplots(figsize=(5.2, 4.6), dpi=110)
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, label="as likely as it says")
    if bins:
        n = np.array([b[2] for b in bins], float)
        ax.scatter([b[3] for b in bins], [b[4] for b in bins], s=20 + 300 * n / n.max(), color="tab:blue",
                   zorder=3, label="bins of P0 (area: pixels)")
        ax.plot([b[3] for b in bins], [b[4] for b in bins], color="tab:blue", lw=1)
    ax.axvline(1.0 - report.eta, color="tab:red", ls="--", lw=1, label=f"1 - η = {1.0 - report.eta:.2f}: Q = 0 beyond")
    ax.set_xscale("symlog", linthresh=0.01)
    ax.set_yscale("symlog", linthresh=0.01)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("predicted P(zero-friction material)")
    ax.set_ylabel("share truly zero-friction")
    ax.set_title(title or f"traversable read as 0: {report.traversable_read_zero:.3f}; "
                          f"zero-friction read as > 0: {report.untraversable_read_positive:.3f}", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return _save(plt, fig, path)
