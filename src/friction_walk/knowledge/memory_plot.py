"""A picture of what a friction memory has learned over a friction cloud (issue 21): the friction
quantile the map alone gives beside the one the planner reads after experience (the map's,
capped where the memory's places say less), with the place cells the robot's soles touched
outlined (green: every step there held, red: one slipped). Why a picture: a person deciding
whether to trust the robot on a floor wants to see where it learned what, at a glance."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from friction_walk.cloud import FrictionCloud  # noqa: E402
from friction_walk.knowledge.friction_memory import FrictionMemory  # noqa: E402
from friction_walk.planning.plan_plot import friction_raster  # noqa: E402


def learned_cloud(cloud: FrictionCloud, memory: FrictionMemory, eta: float) -> FrictionCloud:
    """``cloud`` with each point's quantile no more than the memory's cap there."""
    flat, caps = memory.cloud_caps(cloud, eta)
    q = np.minimum(flat.friction_quantile.astype(np.float64), caps).astype(np.float32)
    return replace(flat, friction_quantile=q)


def plot_memory(cloud: FrictionCloud, memory: FrictionMemory, eta: float, path: Path | str, title: str = "") -> Path:
    """Write the two-panel picture of the module docstring to ``path``."""
    path = Path(path)
    panels = (("the map alone", cloud), ("after experience: capped where the memory learned less",
                                         learned_cloud(cloud, memory, eta)))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    slipped = memory.touched_places()
    im = None
    for ax, (name, c) in zip(axes, panels):
        grid, extent = friction_raster(c)
        im = ax.imshow(np.clip(grid, 0, 1), origin="lower", extent=extent, cmap="viridis", vmin=0, vmax=1)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
    size = memory.place_size
    for (i, j), bad in sorted(slipped.items()):
        axes[1].add_patch(Rectangle((i * size, j * size), size, size, fill=False, lw=0.6,
                                    edgecolor="red" if bad else "lime"))
    fig.colorbar(im, ax=axes, fraction=0.03, label="friction quantile Q the planner reads")
    held = sum(not o.slipped for o in memory.observations)
    fig.suptitle(title or f"friction memory: {len(memory.observations)} footsteps ({held} held, "
                 f"{len(memory.observations) - held} slipped)", fontsize=10)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
