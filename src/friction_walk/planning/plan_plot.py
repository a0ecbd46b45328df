"""Top-down pictures of what the footstep planner works on and makes: the material and friction
clouds (white μ = 0, black μ = 1, as the paper's figures), and the plan, soles coloured by the
friction quantile under them."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from friction_walk.cloud import FrictionCloud  # noqa: E402
from friction_walk.planning.footsteps import FootstepPlan  # noqa: E402
from friction_walk.scenario import FootPose, Stance  # noqa: E402


def friction_raster(cloud: FrictionCloud, resolution: float = 0.02) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The minimum friction quantile per ``resolution`` cell of the floor (NaN where no point)."""
    c = cloud.flat_valid() if cloud.organized else cloud
    floor = c.xyz[:, 2] < 0.05  # obstacles are drawn apart
    xy, q = c.xyz[floor, :2], c.friction_quantile[floor]
    if len(xy) == 0:
        return np.full((1, 1), np.nan), (0.0, 1.0, 0.0, 1.0)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    shape = np.ceil((hi - lo) / resolution).astype(int) + 1
    idx = np.floor((xy - lo) / resolution).astype(int)
    grid = np.full((shape[1], shape[0]), np.inf)
    np.minimum.at(grid, (idx[:, 1], idx[:, 0]), q)
    grid[np.isinf(grid)] = np.nan
    return grid, (lo[0], lo[0] + shape[0] * resolution, lo[1], lo[1] + shape[1] * resolution)


def material_raster(cloud: FrictionCloud, resolution: float = 0.02) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """An RGB image of the floor's material labels per ``resolution`` cell (the materials' display
    colours; white where no point), on the same cells as ``friction_raster``."""
    from friction_walk.materials import load_materials

    c = cloud.flat_valid() if cloud.organized else cloud
    floor = c.xyz[:, 2] < 0.05
    xy, m = c.xyz[floor, :2], c.material[floor].astype(int)
    if len(xy) == 0:
        return np.ones((1, 1, 3)), (0.0, 1.0, 0.0, 1.0)
    colours = np.array([mat.color for mat in load_materials()], float) / 255.0
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    shape = np.ceil((hi - lo) / resolution).astype(int) + 1
    idx = np.floor((xy - lo) / resolution).astype(int)
    image = np.ones((shape[1], shape[0], 3))
    known = m < len(colours)
    image[idx[known, 1], idx[known, 0]] = colours[m[known]]
    return image, (lo[0], lo[0] + shape[0] * resolution, lo[1], lo[1] + shape[1] * resolution)


def plot_cloud(cloud: FrictionCloud, path: Path, title: str = "") -> None:
    """The friction cloud seen from above: its material labels (the most likely class per point)
    beside its friction quantile Q (white 0, black 1): the paper's Fig. 6 (b, c)."""
    from matplotlib.patches import Patch

    from friction_walk.materials import load_materials

    materials = load_materials()
    image, extent = material_raster(cloud)
    grid, extent_q = friction_raster(cloud)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    axes[0].imshow(image, origin="lower", extent=extent)
    c = cloud.flat_valid() if cloud.organized else cloud
    present = sorted(set(int(v) for v in np.unique(c.material[c.xyz[:, 2] < 0.05])) & set(range(len(materials))))
    axes[0].legend(handles=[Patch(color=np.array(materials.materials[i].color) / 255.0, label=materials.materials[i].name)
                            for i in present], fontsize=7, loc="upper right")
    axes[0].set_title("material (most likely class)", fontsize=9)
    im = axes[1].imshow(1.0 - np.clip(grid, 0, 1), origin="lower", extent=extent_q, cmap="gray", vmin=0, vmax=1)
    cbar = fig.colorbar(im, ax=axes[1], fraction=0.04)
    cbar.set_ticks([0, 0.5, 1])
    cbar.set_ticklabels(["1", "0.5", "0"])
    cbar.set_label("friction quantile Q")
    axes[1].set_title("friction quantile Q (white 0, black 1)", fontsize=9)
    for ax in axes:
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _sole(ax, pose: FootPose, sole: tuple[float, float], **kw) -> None:
    ax.add_patch(Polygon(pose.corners(sole), closed=True, **kw))


def _start_and_goal(ax, start: Stance, goal: Stance, sole: tuple[float, float]) -> None:
    """The start (dashed) and goal (dotted) soles, drawn over the plan."""
    for stance, style in ((start, "--"), (goal, ":")):
        for foot in (stance.left, stance.right):
            _sole(ax, foot, sole, fill=False, edgecolor="tab:green", linestyle=style, linewidth=2)


def _map_axes(cloud: FrictionCloud):
    """A figure with the cloud's friction raster (obstacles in red)."""
    grid, extent = friction_raster(cloud)
    fig, ax = plt.subplots(figsize=(8, 7))
    im = ax.imshow(1.0 - np.clip(grid, 0, 1), origin="lower", extent=extent, cmap="gray", vmin=0, vmax=1)
    cbar = fig.colorbar(im, ax=ax, fraction=0.04)
    cbar.set_label("friction quantile Q (white 0, black 1)")
    cbar.set_ticks([0, 0.5, 1])
    cbar.set_ticklabels(["1", "0.5", "0"])
    c = cloud.flat_valid() if cloud.organized else cloud
    high = c.xyz[:, 2] >= 0.05
    if high.any():
        ax.scatter(c.xyz[high, 0], c.xyz[high, 1], s=1, c="tab:red", label="obstacles")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    return fig, ax


def plot_plans(cloud: FrictionCloud, plans: list[FootstepPlan], start: Stance, goal: Stance,
               sole: tuple[float, float], path: Path, title: str = "", labels: list[str] | None = None) -> None:
    """Several plans over one map (the plan at each replan, issue 22): each plan's soles outlined in
    its own colour, later plans drawn over earlier ones."""
    fig, ax = _map_axes(cloud)
    colors = plt.get_cmap("plasma")(np.linspace(0.0, 0.85, max(len(plans), 1)))
    for i, plan in enumerate(plans):
        for j, (_, f) in enumerate(plan.footsteps()):
            _sole(ax, FootPose(f.x, f.y, f.yaw), sole, fill=False, edgecolor=colors[i], linewidth=1.3, alpha=0.9,
                  label=(labels[i] if labels else f"plan {i}") if j == 0 else None)
    _start_and_goal(ax, start, goal, sole)
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_plan(cloud: FrictionCloud, plan: FootstepPlan, start: Stance, goal: Stance, sole: tuple[float, float],
              path: Path, title: str = "") -> None:
    fig, ax = _map_axes(cloud)
    cmap = plt.get_cmap("viridis")
    for side, f in plan.footsteps():
        color = cmap(min(1.0, f.friction) if np.isfinite(f.friction) else 1.0)
        _sole(ax, FootPose(f.x, f.y, f.yaw), sole, facecolor=color, edgecolor="tab:blue" if side == "l" else "tab:orange",
              alpha=0.85, linewidth=1.5)
    _start_and_goal(ax, start, goal, sole)
    status = (f"{len(plan.stances)} stances, cost {plan.cost:.0f}, ε {plan.epsilon:.2f}, {plan.planning_time_s:.2f} s"
              if plan.plan_found else f"no plan: {plan.reason}")
    ax.set_title((title + "\n" if title else "") + status, fontsize=9)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, 1))
    fig.colorbar(sm, ax=ax, fraction=0.04, label="Q under the sole (blue edge: left, orange: right)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
