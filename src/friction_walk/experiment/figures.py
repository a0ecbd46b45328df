"""The experiment's pictures that no single run draws: the footstep plan's collision boxes (the
paper's Fig. 6 d) and the walk's frames side by side."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from friction_walk.planning.config import PlannerConfig  # noqa: E402
from friction_walk.planning.footsteps import FootstepPlan  # noqa: E402
from friction_walk.scenario import FootPose, Scenario  # noqa: E402


def _rectangle(cx: float, cy: float, yaw: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[length, width], [-length, width], [-length, -width], [length, -width]]) / 2.0
    return local @ np.array([[c, s], [-s, c]]) + (cx, cy)


def plot_collision_boxes(scenario: Scenario, plan: FootstepPlan, config: PlannerConfig, sole: tuple[float, float],
                         path: Path | str, title: str = "") -> None:
    """The boxes the footstep planner kept free of obstacles along ``plan``: per double support the
    trunk box between the soles (``stance.trunk_box``), per placement the swing foot's box (the sole
    grown by ``foot_clearance``), drawn over the scenario's floor patches and obstacles."""
    from friction_walk.materials import load_materials

    materials = load_materials()
    fig, ax = plt.subplots(figsize=(8, 6))
    for patch in scenario.floor:
        colour = np.array(materials.by_name(patch.material).color) / 255.0
        (x0, x1), (y0, y1) = patch.x, patch.y
        ax.add_patch(Polygon([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], closed=True, facecolor=colour, alpha=0.35,
                             edgecolor="none"))
        ax.text((x0 + x1) / 2, (y0 + y1) / 2, patch.material, fontsize=7, ha="center", alpha=0.7)
    for ob in scenario.obstacles:
        ax.add_patch(Polygon(_rectangle(ob.center[0], ob.center[1], ob.yaw, ob.size[0], ob.size[1]), closed=True,
                             facecolor="tab:red", alpha=0.8, label="obstacle"))
    p = config.stance
    length, width = p.trunk_box[0], p.trunk_box[1]
    for s in plan.stances:
        if s.left is not None and s.right is not None:
            cx, cy = (s.left.x + s.right.x) / 2, (s.left.y + s.right.y) / 2
            yaw = math.atan2(math.sin(s.left.yaw) + math.sin(s.right.yaw), math.cos(s.left.yaw) + math.cos(s.right.yaw))
            ax.add_patch(Polygon(_rectangle(cx, cy, yaw, length, width), closed=True, fill=False, edgecolor="tab:purple",
                                 linewidth=0.8, alpha=0.6))
    for side, f in plan.footsteps():
        grown = (sole[0] + 2 * p.foot_clearance, sole[1] + 2 * p.foot_clearance)
        ax.add_patch(Polygon(FootPose(f.x, f.y, f.yaw).corners(grown), closed=True, fill=False,
                             edgecolor="tab:blue" if side == "l" else "tab:orange", linewidth=1.2))
    xmin, xmax, ymin, ymax = scenario.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title((title + "\n" if title else "") + f"trunk boxes ({length:.2f} × {width:.2f} m, purple) and swing-foot "
                 f"boxes (sole + {p.foot_clearance * 100:.0f} cm; blue left, orange right)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def frame_strip(frames: list[Path], path: Path | str) -> bool:
    """The walk's frames side by side in one image; False when there are none to put together."""
    import cv2

    images = [cv2.imread(str(f)) for f in frames]
    images = [im for im in images if im is not None]
    if not images:
        return False
    h = min(im.shape[0] for im in images)
    images = [cv2.resize(im, (int(im.shape[1] * h / im.shape[0]), h)) for im in images]
    cv2.imwrite(str(path), np.hstack(images))
    return True
