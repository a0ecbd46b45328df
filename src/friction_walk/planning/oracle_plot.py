"""A picture of the oracle tables: what a step costs and how much friction it needs, per timing.

For both kinds of transition at the grid pose nearest a plain forward step, one heat map of f_cost
and one of f_RCOF over the timing pairs (Δt, Δt'), and f_RCOF of the fastest pair over the step's
length: slower steps cost more and need less friction, longer ones need more (paper eq. 2-3).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from friction_walk.planning.oracle_tables import LIFT, PLACE, OracleTables  # noqa: E402

KIND_NAMES = {LIFT: "lift (double → single support)", PLACE: "place (single → double support)"}


def _nearest(axis: tuple[float, ...], value: float) -> int:
    return int(np.argmin(np.abs(np.asarray(axis) - value)))


def plot_oracle_tables(tables: OracleTables, path: Path | str,
                       pose: tuple[float, float, float] = (0.06, -0.24, 0.0)) -> Path:
    """Write the picture to ``path``; ``pose``: the moving sole relative to a left stance sole."""
    g = tables.grid
    ix, iy, ia = _nearest(g.x, pose[0]), _nearest(g.y, pose[1]), _nearest(g.yaw, pose[2])
    n = len(g.timings)
    fig, axes = plt.subplots(2, 3, figsize=(14, 8))
    ticks = [f"{t:g}" for t in g.timings]
    fastest = int(np.argmin(g.timing_pairs.sum(axis=1)))
    for row, kind in enumerate((LIFT, PLACE)):
        for col, (values, name, cmap) in enumerate(((tables.cost, "f_cost [N²·m²·s]", "viridis"),
                                                   (tables.rcof, "f_RCOF", "magma"))):
            ax = axes[row, col]
            grid = values[kind, ix, iy, ia].reshape(n, n)  # [Δt, Δt']
            im = ax.imshow(grid, origin="lower", cmap=cmap)
            mid = np.nanmean(grid[np.isfinite(grid)]) if np.isfinite(grid).any() else 0.0
            for i in range(n):
                for j in range(n):
                    ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=7,
                            color="w" if grid[i, j] < mid else "k")
            ax.set_xticks(range(n), ticks)
            ax.set_yticks(range(n), ticks)
            ax.set_xlabel("Δt' [s]")
            ax.set_ylabel("Δt [s]")
            ax.set_title(f"{KIND_NAMES[kind]}: {name}", fontsize=9)
            fig.colorbar(im, ax=ax, fraction=0.046)
        ax = axes[row, 2]
        for j, y in enumerate(g.y):
            ax.plot(g.x, tables.rcof[kind, :, j, ia, fastest], marker="o", label=f"y = {y:+.2f} m")
        ax.set_xlabel("forward offset x of the moving sole [m]")
        ax.set_ylabel(f"f_RCOF at Δt = Δt' = {g.timing_pairs[fastest][0]:g} s")
        ax.set_title(f"{KIND_NAMES[kind]}: friction the fastest timing needs", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Oracle tables ({tables.meta.get('runs', '?')} whole-body pipeline runs); heat maps at the "
                 f"moving sole ({g.x[ix]:+.2f}, {g.y[iy]:+.2f}, {g.yaw[ia]:+.2f}) of the stance sole")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
