"""What a whole sole stands on in a scenario: the ground truth that tests judge plans by.

"No sole on the cloth" must hold for the whole sole polygon, not its centre: a sole whose centre is
on wood can still have its toe on the cloth. ``sole_points`` samples the sole rectangle (the
robot's, ``model.dimensions.sole_size``, yawed as ``FootPose.corners``) on a grid of ``spacing``
(default 1 cm) in the sole's own frame, edges and corners included; ``sole_materials`` gives the
scenario's true material under each sample (``Scenario.material_at``, -1 off the floor), and
``zero_friction_share`` the share of the samples on a material with zero friction (cloth, water,
paper, ...: ``Material.traversable`` false). Exact for the scenarios' axis-aligned floor patches up
to the spacing: a patch reaching less than ``spacing`` into the sole can slip between samples, but
every corner and every edge point ``spacing`` apart is checked.
"""

from __future__ import annotations

import numpy as np

from friction_walk.materials import MaterialTable, load_materials
from friction_walk.model.dimensions import sole_size
from friction_walk.scenario import FootPose, Scenario

SPACING = 0.01  # [m]


def sole_points(foot: FootPose, sole: tuple[float, float] | None = None, spacing: float = SPACING) -> np.ndarray:
    """(M, 2) world points [m] covering the sole rectangle (length, width) at ``foot`` on a grid at
    most ``spacing`` apart, its boundary and corners included."""
    if not spacing > 0.0:
        raise ValueError(f"spacing must be > 0 m, got {spacing}")
    length, width = sole or sole_size()
    u = np.linspace(-length / 2.0, length / 2.0, int(np.ceil(length / spacing)) + 1)
    v = np.linspace(-width / 2.0, width / 2.0, int(np.ceil(width / spacing)) + 1)
    local = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1).reshape(-1, 2)
    c, s = np.cos(foot.yaw), np.sin(foot.yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([foot.x, foot.y])  # as FootPose.corners


def sole_materials(scenario: Scenario, foot: FootPose, sole: tuple[float, float] | None = None,
                   spacing: float = SPACING, materials: MaterialTable | None = None) -> np.ndarray:
    """(M,) true material id under each of ``sole_points`` (-1 off the floor)."""
    p = sole_points(foot, sole, spacing)
    return scenario.material_at(p[:, 0], p[:, 1], materials)


def zero_friction_share(scenario: Scenario, foot: FootPose, sole: tuple[float, float] | None = None,
                        spacing: float = SPACING, materials: MaterialTable | None = None) -> float:
    """Share [0, 1] of the sole polygon on zero-friction material (0 = the whole sole is clear)."""
    materials = materials or load_materials()
    zero = np.array([not m.traversable for m in materials])
    ids = sole_materials(scenario, foot, sole, spacing, materials)
    return float(np.mean((ids >= 0) & zero[np.clip(ids, 0, None)]))


def zero_friction_materials(scenario: Scenario, foot: FootPose, sole: tuple[float, float] | None = None,
                            spacing: float = SPACING, materials: MaterialTable | None = None) -> list[str]:
    """Names of the zero-friction materials anywhere under the sole polygon (for a test's message)."""
    materials = materials or load_materials()
    ids = np.unique(sole_materials(scenario, foot, sole, spacing, materials))
    return [materials[int(i)].name for i in ids if i >= 0 and not materials[int(i)].traversable]
