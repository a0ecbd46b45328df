"""Scenario files (DESIGN.md section 6): floor patches of materials, true friction, obstacles, and
the start and goal stances, parsed into typed objects and validated.

Every problem is reported as a ``ScenarioError`` whose one-line message names the file and what
is wrong, so the command line can print it without a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from friction_walk.errors import FrictionWalkError
from friction_walk.materials import MaterialTable, load_materials
from friction_walk.model.dimensions import sole_size


class ScenarioError(FrictionWalkError):
    """A scenario file is malformed or describes an impossible situation."""


@dataclass(frozen=True)
class FloorPatch:
    """An axis-aligned rectangle of one material on z = 0."""

    material: str
    x: tuple[float, float]  # [m]
    y: tuple[float, float]  # [m]
    true_friction: float | None = None  # this patch's own physics μ (a wet strip); None: the material's

    def contains(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        return (px >= self.x[0]) & (px <= self.x[1]) & (py >= self.y[0]) & (py <= self.y[1])


@dataclass(frozen=True)
class Obstacle:
    """A static box [m], rotated by ``yaw`` [rad] about z."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0


@dataclass(frozen=True)
class WorldChange:
    """What appears at sim time ``at_s`` [s] (DESIGN.md section 6 ``changes``: a towel dropped on the
    path, a box pushed in): floor patches on top of everything before them, and boxes."""

    at_s: float
    floor: tuple["FloorPatch", ...] = ()
    obstacles: tuple[Obstacle, ...] = ()


@dataclass(frozen=True)
class FootPose:
    """A sole on the floor: x, y [m] and yaw [rad]."""

    x: float
    y: float
    yaw: float

    def corners(self, sole: tuple[float, float] | None = None) -> np.ndarray:
        """(4, 2) corners in the world of the sole rectangle (length, width) [m]; default the robot's."""
        length, width = sole or sole_size()
        hl, hw = length / 2.0, width / 2.0
        local = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return local @ np.array([[c, s], [-s, c]]) + np.array([self.x, self.y])

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)

    def covers(self, xy: np.ndarray, sole: tuple[float, float] | None = None, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: which of the (N, 2) world points lie on the sole rectangle grown by ``margin`` [m]."""
        length, width = sole or sole_size()
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        dx, dy = xy[:, 0] - self.x, xy[:, 1] - self.y
        return (np.abs(c * dx + s * dy) <= length / 2.0 + margin) & (np.abs(-s * dx + c * dy) <= width / 2.0 + margin)


@dataclass(frozen=True)
class Stance:
    """Both feet in double support."""

    left: FootPose
    right: FootPose


@dataclass(frozen=True)
class Scenario:
    name: str
    floor: tuple[FloorPatch, ...]
    true_friction: dict[str, float]  # physics μ per material, where the file overrides the default
    obstacles: tuple[Obstacle, ...]
    start: Stance
    goal: Stance
    source: str = "<memory>"
    changes: tuple[WorldChange, ...] = ()  # in time order; what the world becomes later

    def at(self, t: float) -> "Scenario":
        """The world at sim time ``t`` [s]: the changes due by then applied (their patches on top,
        their boxes added), the later ones still pending."""
        due = [c for c in self.changes if c.at_s <= t]
        if not due:
            return self
        return replace(self, floor=self.floor + tuple(p for c in due for p in c.floor),
                       obstacles=self.obstacles + tuple(o for c in due for o in c.obstacles),
                       changes=tuple(c for c in self.changes if c.at_s > t))

    def material_at(self, x: np.ndarray | float, y: np.ndarray | float, materials: MaterialTable | None = None) -> np.ndarray:
        """Material id under each (x, y); -1 off the floor. The last patch listed lies on top."""
        materials = materials or load_materials()
        px, py = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = np.full(px.shape, -1, dtype=int)
        for patch in self.floor:
            out[patch.contains(px, py)] = materials.by_name(patch.material).id
        return out

    def physics_friction(self, material: str, materials: MaterialTable | None = None) -> float:
        """The lateral friction a patch of ``material`` has in simulation (unless it has its own)."""
        if material in self.true_friction:
            return self.true_friction[material]
        return (materials or load_materials()).by_name(material).physics_friction

    def patch_friction(self, patch: FloorPatch, materials: MaterialTable | None = None) -> float:
        """The lateral friction of one patch in simulation: its own, else its material's."""
        return patch.true_friction if patch.true_friction is not None else self.physics_friction(patch.material, materials)

    def friction_at(self, x: np.ndarray | float, y: np.ndarray | float, materials: MaterialTable | None = None) -> np.ndarray:
        """The physics μ of the top patch under each (x, y); NaN off the floor."""
        px, py = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = np.full(px.shape, np.nan)
        for patch in self.floor:
            out[patch.contains(px, py)] = self.patch_friction(patch, materials)
        return out

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """xmin, xmax, ymin, ymax of the floor [m]."""
        xs = [v for p in self.floor for v in p.x]
        ys = [v for p in self.floor for v in p.y]
        return min(xs), max(xs), min(ys), max(ys)


# -- parsing ------------------------------------------------------------------------------------

def _pair(value, what: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{what} must be a pair [min, max] of numbers, got {value!r}") from None
    if not lo < hi:
        raise ScenarioError(f"{what} = [{lo}, {hi}] is empty: min must be < max")
    return lo, hi


def _patches(raw_list, what: str, materials: MaterialTable) -> list["FloorPatch"]:
    """Floor patches of a scenario list (``floor`` or a change's)."""
    patches = []
    for i, raw in enumerate(raw_list):
        if not isinstance(raw, dict) or not {"material", "x", "y"} <= set(raw) <= {"material", "x", "y", "true_friction"}:
            raise ScenarioError(f"{what}[{i}] must be {{material, x: [min, max], y: [min, max], true_friction (optional)}}")
        materials.by_name(str(raw["material"]))  # unknown material: names the known ones
        own = raw.get("true_friction")
        if own is not None:
            own = _friction(own, f"{what}[{i}].true_friction")
        patches.append(FloorPatch(str(raw["material"]), _pair(raw["x"], f"{what}[{i}].x"),
                                  _pair(raw["y"], f"{what}[{i}].y"), own))
    return patches


def _obstacles(raw_list, what: str) -> list[Obstacle]:
    """Boxes of a scenario list (``obstacles`` or a change's)."""
    if not isinstance(raw_list, list):
        raise ScenarioError(f"{what} must be a list of boxes")
    out = []
    for i, raw in enumerate(raw_list):
        if not isinstance(raw, dict) or not {"center", "size"} <= set(raw) <= {"center", "size", "yaw"}:
            raise ScenarioError(f"{what}[{i}] must be {{center: [x, y, z], size: [sx, sy, sz], yaw}}")
        size = _numbers(raw["size"], 3, f"{what}[{i}].size")
        if min(size) <= 0:
            raise ScenarioError(f"{what}[{i}].size must be positive")
        out.append(Obstacle(_numbers(raw["center"], 3, f"{what}[{i}].center"), size,
                            _numbers([raw.get("yaw", 0.0)], 1, f"{what}[{i}].yaw")[0]))
    return out


def _numbers(value, n: int, what: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{what} must be {n} numbers, got {value!r}") from None
    if len(out) != n or not all(np.isfinite(out)):
        raise ScenarioError(f"{what} must be {n} finite numbers, got {value!r}")
    return out


def _stance(value, what: str) -> Stance:
    if not isinstance(value, dict) or set(value) != {"left", "right"}:
        raise ScenarioError(f"{what} must have exactly 'left' and 'right' feet as [x, y, yaw]")
    return Stance(FootPose(*_numbers(value["left"], 3, f"{what}.left")),
                  FootPose(*_numbers(value["right"], 3, f"{what}.right")))


def rectangles_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex quadrilaterals given by their (4, 2) corners."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


def _friction(value, label: str) -> float:
    """A physics μ from a scenario file: a number in (0, 2]."""
    try:
        mu = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{label} must be a number, got {value!r}") from None
    if not 0.0 < mu <= 2.0:
        raise ScenarioError(f"{label} = {mu} must be in (0, 2]")
    return mu


def parse_scenario(data: object, source: str = "<memory>", materials: MaterialTable | None = None,
                   sole: tuple[float, float] | None = None) -> Scenario:
    """Validate a scenario mapping (as loaded from YAML) and build the ``Scenario``."""
    materials = materials or load_materials()
    sole = sole or sole_size()

    def fail(msg: str) -> ScenarioError:
        return ScenarioError(f"{source}: {msg}")

    try:
        if not isinstance(data, dict):
            raise ScenarioError("expected a mapping with name, floor, start and goal")
        unknown = set(data) - {"name", "floor", "true_friction", "obstacles", "start", "goal", "changes"}
        if unknown:
            raise ScenarioError(f"unknown keys {sorted(unknown)}")
        for key in ("floor", "start", "goal"):
            if key not in data:
                raise ScenarioError(f"missing '{key}'")
        if not isinstance(data["floor"], list) or not data["floor"]:
            raise ScenarioError("'floor' must be a non-empty list of patches")
        patches = _patches(data["floor"], "floor", materials)
        true_friction = {}
        for name, mu in (data.get("true_friction") or {}).items():
            materials.by_name(str(name))
            true_friction[str(name)] = _friction(mu, f"true_friction.{name}")
        obstacles = _obstacles(data.get("obstacles") or [], "obstacles")
        changes = []
        raw_changes = data.get("changes") or []
        if not isinstance(raw_changes, list):
            raise ScenarioError("'changes' must be a list of {at_s, floor, obstacles}")
        for i, raw in enumerate(raw_changes):
            if not isinstance(raw, dict) or "at_s" not in raw or not set(raw) <= {"at_s", "floor", "obstacles"}:
                raise ScenarioError(f"changes[{i}] must be {{at_s, floor: [patches], obstacles: [boxes]}}")
            at = _numbers([raw["at_s"]], 1, f"changes[{i}].at_s")[0]
            if at < 0:
                raise ScenarioError(f"changes[{i}].at_s = {at} must be >= 0 s")
            floor = raw.get("floor") or []
            if not isinstance(floor, list):
                raise ScenarioError(f"changes[{i}].floor must be a list of patches")
            changes.append(WorldChange(at, tuple(_patches(floor, f"changes[{i}].floor", materials)),
                                       tuple(_obstacles(raw.get("obstacles") or [], f"changes[{i}].obstacles"))))
        if [c.at_s for c in changes] != sorted(c.at_s for c in changes):
            raise ScenarioError("changes must be listed in the order of their at_s")
        scenario = Scenario(
            name=str(data.get("name", Path(source).stem)), floor=tuple(patches), true_friction=true_friction,
            obstacles=tuple(obstacles), start=_stance(data["start"], "start"), goal=_stance(data["goal"], "goal"),
            source=source, changes=tuple(changes),
        )
        for label, stance in (("start", scenario.start), ("goal", scenario.goal)):
            for side in ("left", "right"):
                corners = getattr(stance, side).corners(sole)
                if np.any(scenario.material_at(corners[:, 0], corners[:, 1], materials) < 0):
                    raise ScenarioError(f"{label} {side} foot at {getattr(stance, side).as_tuple()} is (partly) off the floor")
            if rectangles_overlap(stance.left.corners(sole), stance.right.corners(sole)):
                raise ScenarioError(f"{label} feet overlap: left {stance.left.as_tuple()}, right {stance.right.as_tuple()}")
    except ScenarioError as exc:
        raise fail(str(exc)) from None
    except FrictionWalkError as exc:  # unknown material names from the table
        raise fail(str(exc)) from None
    return scenario


def load_scenario(path: Path | str, materials: MaterialTable | None = None) -> Scenario:
    """Read and validate a scenario YAML file (safe loading: data only, never code)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        first = str(exc).replace("\n", " ")
        raise ScenarioError(f"{path}: malformed YAML: {first}") from None
    return parse_scenario(data, str(path), materials)
