"""Randomized scenes for the friction-aware against friction-blind suite (issue 20), and whether
each can be crossed at all, judged from the layout alone.

A scene is a scenario mapping (DESIGN.md section 6, what ``parse_scenario`` reads): a base floor
and 1-4 more rectangular patches, 2-5 distinct materials in all; 0-2 boxes between start and goal;
a goal 1-3 m ahead of a start in double support. Each material's true μ is drawn from its table
p.d.f. truncated at 0, so the planner's chance constraint meets the tails it is meant for; the
point masses at 0 (water, cloth, ...) take their physics value instead (PyBullet cannot hold 0).
A share of the patches can be *wet*: they look like their material but hold ``WET_FACTOR`` of
the draw. Materials are distinct within a scene because a scenario's true friction is per
material.

Feasibility does not ask the planner: a scene is feasible when both start soles and both goal
soles (grown by one 2 cm grid cell) rest on ground whose true μ exceeds what a slow step needs, and a corridor at least a sole
wide of such ground, clear of the boxes, connects them (a flood fill on a 2 cm grid of the ground
eroded by half a sole width). The true μ of a point mass at 0 is 0: the value its patch gets in
PyBullet (which cannot hold 0) does not make it ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.stats import truncnorm

from friction_walk.materials import MaterialTable, load_materials
from friction_walk.model.dimensions import sole_size
from friction_walk.scenario import FootPose, Scenario, parse_scenario, rectangles_overlap

#: the share of its dry friction a wet patch holds
WET_FACTOR = 0.3
#: [m] the feasibility grid
FEASIBILITY_CELL = 0.02
#: [m] the floor beyond the start and the goal
MARGIN = 0.6
HALF_WIDTH = 1.0  # [m] the floor spans y in [-HALF_WIDTH, HALF_WIDTH]


@dataclass(frozen=True)
class SuiteScene:
    """One generated scene: its scenario mapping, the true μ per material, which are wet, and the
    layout's own verdict on whether it can be crossed."""

    index: int
    data: dict  # the scenario mapping (parse_scenario's input), true friction included
    wet: tuple[str, ...]  # materials whose patch is wet
    feasible: bool
    reason: str  # why not ("" when feasible)

    @property
    def scenario(self) -> Scenario:
        return parse_scenario(self.data, source=f"suite scene {self.index}")


def _true_mu(rng: np.random.Generator, mean: float, std: float, physics: float) -> float:
    """A draw of the material's p.d.f. truncated at 0 (its physics value for a point mass at 0)."""
    if std <= 0.0:
        return float(physics if mean <= 0.0 else mean)
    a = (0.0 - mean) / std
    return float(truncnorm.rvs(a, np.inf, loc=mean, scale=std, random_state=rng))


def slow_step_friction(oracle) -> float:
    """What a slow step needs on ``oracle``: the larger f_RCOF of a 0.1 m straight step's lift and
    placement at the slowest timing pair (as the oracle holds it to Q: margin and swing included);
    an oracle without tables: its friction floor."""
    tables = getattr(oracle, "tables", None)
    if tables is None:
        return float(oracle.friction_floor())
    g = tables.grid

    def nearest(axis, v):
        return int(np.argmin(np.abs(np.asarray(axis) - v)))
    slowest = int(np.argmax(g.timing_pairs.sum(axis=1)))
    return float(oracle.effective_rcof[:, nearest(g.x, 0.1), nearest(g.y, -0.24), nearest(g.yaw, 0.0), slowest].max())


def random_scene(seed: int, index: int, wet_share: float = 0.0, materials: MaterialTable | None = None,
                 slow_step: float = 0.064, sole: tuple[float, float] | None = None) -> SuiteScene:
    """Scene ``index`` of the suite with ``seed``: the same pair always gives the same scene.
    ``slow_step``: the friction a slow step needs (``slow_step_friction`` of the planner's oracle;
    the default is the shipped tables', 0.064)."""
    materials = materials or load_materials()
    sole = sole or sole_size()
    rng = np.random.default_rng([int(seed), int(index)])
    distance = float(rng.uniform(1.0, 3.0))
    goal_y = float(rng.uniform(-0.4, 0.4))
    x0, x1 = -MARGIN, distance + MARGIN
    n_patches = int(rng.integers(2, 6))
    names = [str(n) for n in rng.choice(materials.names, size=n_patches, replace=False)]
    # the base floor must hold the feet somewhere: a traversable material
    traversable = [n for n in names if materials.by_name(n).traversable]
    if not traversable:
        names[0] = str(rng.choice([m.name for m in materials if m.traversable]))
    elif not materials.by_name(names[0]).traversable:
        i = names.index(traversable[0])
        names[0], names[i] = names[i], names[0]
    floor = [{"material": names[0], "x": [x0, x1], "y": [-HALF_WIDTH, HALF_WIDTH]}]
    for name in names[1:]:
        w, h = float(rng.uniform(0.3, 1.2)), float(rng.uniform(0.3, 2.0 * HALF_WIDTH))
        cx, cy = float(rng.uniform(0.2, distance - 0.2)), float(rng.uniform(-HALF_WIDTH + h / 2, HALF_WIDTH - h / 2))
        floor.append({"material": name, "x": [cx - w / 2, cx + w / 2], "y": [cy - h / 2, cy + h / 2]})
    wet = tuple(n for n in names if rng.random() < wet_share and materials.by_name(n).traversable)
    true = {}
    for n in names:
        m = materials.by_name(n)
        mu = _true_mu(rng, m.friction_mean, m.friction_std, m.physics_friction)
        true[n] = round(max(min(mu * (WET_FACTOR if n in wet else 1.0), 2.0), 0.01), 4)
    start = {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]}
    goal = {"left": [distance, goal_y + 0.1, 0.0], "right": [distance, goal_y - 0.1, 0.0]}
    obstacles = []
    for _ in range(int(rng.integers(0, 3))):
        for _try in range(20):  # a box clear of the start and goal soles
            size = [float(rng.uniform(0.15, 0.4)), float(rng.uniform(0.15, 0.4)), float(rng.uniform(0.1, 0.4))]
            center = [float(rng.uniform(0.4, distance - 0.4)), float(rng.uniform(-0.8, 0.8)), size[2] / 2]
            box = {"center": center, "size": size, "yaw": float(rng.uniform(-0.5, 0.5))}
            if not any(_box_touches(box, FootPose(*f), sole, 0.1)
                       for st in (start, goal) for f in st.values()):
                obstacles.append(box)
                break
    data = {"name": f"suite_{seed}_{index}", "floor": floor, "true_friction": true, "obstacles": obstacles,
            "start": start, "goal": goal}
    feasible, reason = judge_feasibility(parse_scenario(data, source=f"suite scene {index}", materials=materials),
                                         slow_step, sole, materials)
    return SuiteScene(index, data, wet, feasible, reason)


def _box_corners(box: dict, grow: float = 0.0) -> np.ndarray:
    sx, sy = box["size"][0] / 2 + grow, box["size"][1] / 2 + grow
    c, s = math.cos(box["yaw"]), math.sin(box["yaw"])
    local = np.array([[sx, sy], [-sx, sy], [-sx, -sy], [sx, -sy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array(box["center"][:2])


def _box_touches(box: dict, foot: FootPose, sole: tuple[float, float], clearance: float) -> bool:
    """Whether the box, grown by ``clearance``, overlaps the sole rectangle."""
    return rectangles_overlap(_box_corners(box, clearance), foot.corners(sole))


def _inside_boxes(scenario: Scenario, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.zeros(x.shape, bool)
    for ob in scenario.obstacles:
        c, s = math.cos(ob.yaw), math.sin(ob.yaw)
        dx, dy = x - ob.center[0], y - ob.center[1]
        u, v = c * dx + s * dy, -s * dx + c * dy
        out |= (np.abs(u) <= ob.size[0] / 2) & (np.abs(v) <= ob.size[1] / 2)
    return out


def judge_feasibility(scenario: Scenario, slow_step_friction: float, sole: tuple[float, float] | None = None,
                      materials: MaterialTable | None = None,
                      cell: float = FEASIBILITY_CELL) -> tuple[bool, str]:
    """(feasible, reason) from the layout alone (the module docstring's rule)."""
    materials = materials or load_materials()
    sole = sole or sole_size()
    xmin, xmax, ymin, ymax = scenario.bounds
    xs, ys = np.arange(xmin + cell / 2, xmax, cell), np.arange(ymin + cell / 2, ymax, cell)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    mat = scenario.material_at(gx, gy, materials)
    # a point mass at 0 (water, cloth, snow, ...) holds nothing by its p.d.f.: its physics value only
    # stands in for the 0 that PyBullet cannot simulate (the patch is a slide, not a floor)
    traversable = np.array([m.traversable for m in materials])

    def holds(m: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        # the top patch's own physics μ (a wet strip has its own), a point mass at 0 never
        mu = np.nan_to_num(scenario.friction_at(x, y, materials), nan=0.0)
        return (m >= 0) & traversable[np.maximum(m, 0)] & (mu > slow_step_friction) & ~_inside_boxes(scenario, x, y)

    good = holds(mat, gx, gy)
    # a sole-wide corridor: its centre line keeps half a sole width of good ground on every side
    r = int(math.ceil(sole[1] / 2 / cell))
    disk = np.hypot(*np.mgrid[-r:r + 1, -r:r + 1]) <= r
    centre = ndimage.binary_erosion(good, structure=disk, border_value=0)

    def sole_holds(foot: FootPose) -> bool:
        # the sole grown by one cell, sampled every 5 mm (finer than the grid: a patch corner a
        # centimetre from the sole's edge is under it for any perception of it)
        u, v = np.meshgrid(np.linspace(-sole[0] / 2 - cell, sole[0] / 2 + cell, int(sole[0] / 0.005) + 9),
                           np.linspace(-sole[1] / 2 - cell, sole[1] / 2 + cell, int(sole[1] / 0.005) + 9))
        c, s = math.cos(foot.yaw), math.sin(foot.yaw)
        x, y = foot.x + c * u - s * v, foot.y + s * u + c * v
        m = scenario.material_at(x, y, materials)
        return bool(holds(m, x, y).all())

    for what, stance in (("start", scenario.start), ("goal", scenario.goal)):
        for side, foot in (("left", stance.left), ("right", stance.right)):
            if not sole_holds(foot):
                return False, f"the {what} {side} sole is not all on ground that holds a slow step"
    labels, _ = ndimage.label(centre, structure=np.ones((3, 3)))

    def region(stance) -> set[int]:
        near = np.zeros_like(centre)
        for foot in (stance.left, stance.right):
            near |= np.hypot(gx - foot.x, gy - foot.y) <= max(sole) / 2 + 2 * cell
        return set(np.unique(labels[near & centre]).tolist()) - {0}

    if not region(scenario.start) & region(scenario.goal):
        return False, "no corridor a sole wide of ground that holds a slow step connects start and goal"
    return True, ""
