"""Pictures of whole-body results: reference vs achieved ZMP with the support polygons."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from friction_walk.wholebody.pipeline import WholeBodyResult  # noqa: E402
from friction_walk.wholebody.schedule import sole_corners, support_polygon  # noqa: E402


def support_polygons(result: WholeBodyResult) -> list[tuple[np.ndarray, np.ndarray]]:
    """(sample indices, (m, 2) polygon corners) for each run of samples with the same feet down."""
    out = []
    start = 0
    n = len(result.times)
    for i in range(1, n + 1):
        if i == n or result.contacts[i] != result.contacts[start] or np.any(
                [not np.allclose(result.soles[s][i], result.soles[s][start], atol=1e-6) for s in result.contacts[start]]):
            soles = {s: result.soles[s][start] for s in result.contacts[start]}
            out.append((np.arange(start, i), support_polygon(soles, result.contacts[start]).corners))
            start = i
    return out


def plot_zmp(result: WholeBodyResult, path: Path | str, title: str = "") -> None:
    """Top view (support polygons, reference and achieved ZMP) and x(t), y(t) with the ZMP error."""
    fig = plt.figure(figsize=(11, 7))
    top = fig.add_subplot(1, 2, 1)
    for side, colour in (("l", "tab:blue"), ("r", "tab:red")):
        seen = set()
        for i, c in enumerate(result.contacts):
            if side in c:
                key = tuple(np.round(result.soles[side][i][:2, 3], 4))
                if key not in seen:
                    seen.add(key)
                    corners = sole_corners(result.soles[side][i])
                    top.fill(corners[:, 0], corners[:, 1], color=colour, alpha=0.15, lw=0)
    for _, corners in support_polygons(result):
        loop = np.vstack([corners, corners[:1]])
        top.plot(loop[:, 0], loop[:, 1], color="0.6", lw=0.6)
    top.plot(result.zmp_reference[:, 0], result.zmp_reference[:, 1], "k--", lw=1.2, label="reference ZMP")
    top.plot(result.zmp[:, 0], result.zmp[:, 1], color="tab:green", lw=1.0, label="multibody ZMP")
    top.plot(result.com[:, 0], result.com[:, 1], color="tab:orange", lw=0.8, label="COM")
    top.set_aspect("equal")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.legend(loc="upper left", fontsize=8)
    top.grid(True, alpha=0.3)
    for k, (label, row) in enumerate((("x [m]", 1), ("y [m]", 2))):
        ax = fig.add_subplot(3, 2, 2 * row)
        ax.plot(result.times, result.zmp_reference[:, k], "k--", lw=1.0, label="reference")
        ax.plot(result.times, result.zmp[:, k], color="tab:green", lw=0.8, label="achieved")
        ax.set_ylabel(f"ZMP {label}")
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8)
    ax = fig.add_subplot(3, 2, 6)
    ax.plot(result.times, 1000.0 * np.linalg.norm(result.zmp_reference - result.zmp, axis=1), color="tab:purple", lw=0.8)
    ax.set_ylabel("ZMP error [mm]")
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    errs = ", ".join(f"{1000 * e:.1f}" for e in result.stabilization_errors)
    fig.suptitle(title or f"ZMP compensation: max error per iteration [mm] {errs}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
