"""A scenario built in PyBullet: textured floor patches with their true friction, obstacles, and
the robot standing at the start stance.

Overlapping patches ("a later patch lies on top") are split into non-overlapping cells, each a
static box with the friction of its top material, so that a foot touches exactly one friction
value and no two floor surfaces fight at the same height. Each cell shows the part of its patch's
texture under it (UVs in meters / patch size), so a patch looks continuous and at physical scale.
"""

from __future__ import annotations

import hashlib
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from friction_walk.config import RobotConfig, load_robot_config
from friction_walk.materials import NO_LABEL, MaterialTable, load_materials
from friction_walk.model.leg_ik import LegIK
from friction_walk.model.posture import standing_configuration
from friction_walk.model.robot import RobotModel
from friction_walk.scenario import Scenario
from friction_walk.sim.bullet import pb
from friction_walk.sim.bullet_robot import BulletRobot, PositionGains
from friction_walk.sim.camera import CameraFrame, CameraModel, render
from friction_walk.sim.physics import connect
from friction_walk.sim.textures import make_texture
from friction_walk.sim.world_config import WorldConfig, load_world_config

LEFT_OPTICAL = "multisense/left_camera_optical_frame"
RIGHT_OPTICAL = "multisense/right_camera_optical_frame"


@dataclass(frozen=True)
class FloorCell:
    """A rectangle of the floor covered by one patch (the top one there)."""

    patch: int  # index into scenario.floor
    x: tuple[float, float]
    y: tuple[float, float]


def floor_cells(scenario: Scenario) -> list[FloorCell]:
    """Split the floor into rectangles on the grid of all patch edges, each owned by its top patch."""
    xs = sorted({v for p in scenario.floor for v in p.x})
    ys = sorted({v for p in scenario.floor for v in p.y})
    cells = []
    for x0, x1 in zip(xs, xs[1:]):
        for y0, y1 in zip(ys, ys[1:]):
            cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
            top = [i for i, p in enumerate(scenario.floor) if p.x[0] <= cx <= p.x[1] and p.y[0] <= cy <= p.y[1]]
            if top:
                cells.append(FloorCell(top[-1], (x0, x1), (y0, y1)))
    return _merge_rows(cells)


def _merge_rows(cells: list[FloorCell]) -> list[FloorCell]:
    """Join cells of the same patch that continue each other along x (fewer bodies, same floor)."""
    cells = sorted(cells, key=lambda c: (c.y, c.x))
    out: list[FloorCell] = []
    for c in cells:
        if out and out[-1].patch == c.patch and out[-1].y == c.y and out[-1].x[1] == c.x[0]:
            out[-1] = FloorCell(c.patch, (out[-1].x[0], c.x[1]), c.y)
        else:
            out.append(c)
    return out


_TEXTURE_DIR = Path(tempfile.gettempdir()) / "friction_walk_textures"


def _texture_file(material: str, size: tuple[float, float], seed: int, px_per_m: float) -> Path:
    """PNG of a patch texture, cached on disk by its parameters (PyBullet loads textures from files)."""
    key = hashlib.sha1(f"{material}|{size}|{seed}|{px_per_m}".encode()).hexdigest()[:16]
    path = _TEXTURE_DIR / f"{material}_{key}.png"
    if not path.exists():
        _TEXTURE_DIR.mkdir(parents=True, exist_ok=True)
        img = make_texture(material, size, seed, px_per_m)
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.png")
        cv2.imwrite(str(tmp), np.ascontiguousarray(img[::-1, :, ::-1]))  # image row 0 = v = 1 (top)
        tmp.replace(path)
    return path


def _quad_visual(client: int, cell: FloorCell, patch_x: tuple[float, float], patch_y: tuple[float, float]) -> int:
    """A visual mesh for the cell's top face, UV-mapped into its patch's texture, relative to the cell centre."""
    cx, cy = (cell.x[0] + cell.x[1]) / 2.0, (cell.y[0] + cell.y[1]) / 2.0
    xs, ys = cell.x, cell.y
    verts = [[xs[0] - cx, ys[0] - cy, 0.0], [xs[1] - cx, ys[0] - cy, 0.0], [xs[1] - cx, ys[1] - cy, 0.0],
             [xs[0] - cx, ys[1] - cy, 0.0]]
    pw, ph = patch_x[1] - patch_x[0], patch_y[1] - patch_y[0]
    uvs = [[(x + cx - patch_x[0]) / pw, (y + cy - patch_y[0]) / ph] for x, y, _ in verts]
    return pb.createVisualShape(pb.GEOM_MESH, vertices=verts, indices=[0, 1, 2, 0, 2, 3], uvs=uvs,
                                normals=[[0, 0, 1]] * 4, physicsClientId=client)


def _box_mesh(size: tuple[float, float, float]) -> tuple[list, list, list, list]:
    """Vertices, triangle indices, UVs and normals of a box centred at the origin, each face with
    its own UVs spanning the whole texture (PyBullet's own box shape shows only part of one)."""
    hx, hy, hz = (s / 2.0 for s in size)
    faces = [  # (normal, u axis, v axis, half extents along normal, u, v)
        ((1, 0, 0), (0, 1, 0), (0, 0, 1), hx, hy, hz), ((-1, 0, 0), (0, -1, 0), (0, 0, 1), hx, hy, hz),
        ((0, 1, 0), (-1, 0, 0), (0, 0, 1), hy, hx, hz), ((0, -1, 0), (1, 0, 0), (0, 0, 1), hy, hx, hz),
        ((0, 0, 1), (1, 0, 0), (0, 1, 0), hz, hx, hy), ((0, 0, -1), (1, 0, 0), (0, -1, 0), hz, hx, hy),
    ]
    verts, idx, uvs, normals = [], [], [], []
    for n, u, v, hn, hu, hv in faces:
        n, u, v = np.array(n, float), np.array(u, float), np.array(v, float)
        base = len(verts)
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            verts.append((n * hn + u * su * hu + v * sv * hv).tolist())
            uvs.append([(su + 1) / 2.0, (sv + 1) / 2.0])
            normals.append(n.tolist())
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return verts, idx, uvs, normals


def add_textured_box(client: int, center: tuple[float, float, float], size: tuple[float, float, float], yaw: float,
                     material: str, seed: int, px_per_m: float = 256.0, friction: float | None = None) -> int:
    """A static box showing ``material``'s texture on every face at physical scale (the texture
    is drawn for the largest face). Returns the body id."""
    face = sorted(size)[-2:]
    path = _texture_file(material, (face[1], face[0]), seed, px_per_m)
    verts, idx, uvs, normals = _box_mesh(size)
    vis = pb.createVisualShape(pb.GEOM_MESH, vertices=verts, indices=idx, uvs=uvs, normals=normals,
                               physicsClientId=client)
    col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[s / 2.0 for s in size], physicsClientId=client)
    body = pb.createMultiBody(0.0, col, vis, list(center), pb.getQuaternionFromEuler([0.0, 0.0, yaw]),
                              physicsClientId=client)
    pb.changeVisualShape(body, -1, textureUniqueId=pb.loadTexture(str(path), physicsClientId=client),
                         rgbaColor=[1, 1, 1, 1], physicsClientId=client)
    if friction is not None:
        pb.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    return body


@dataclass
class SimWorld:
    """The scenario in a PyBullet client: floor bodies and their materials, obstacles, the robot."""

    scenario: Scenario
    client: int
    robot: RobotModel
    body: BulletRobot
    q_start: np.ndarray
    gains: PositionGains
    config: WorldConfig
    robot_config: RobotConfig
    floor_bodies: dict[int, int] = field(default_factory=dict)  # body id -> material id
    obstacle_bodies: list[int] = field(default_factory=list)
    background: int = -1
    materials: MaterialTable | None = None
    #: changes applied so far (``apply_changes``); ``scenario`` is the world as it is now
    changes_applied: int = 0
    #: [s] sim time: physics steps taken since the world was built
    time: float = 0.0
    #: [s] the sim time ``changes`` count from (DESIGN.md section 6: the start of the first
    #: trajectory); None: not yet, no change is made (the ROS sim sets it when the walk begins)
    changes_from: float | None = 0.0

    @classmethod
    def build(cls, scenario: Scenario, config: WorldConfig | None = None, robot_config: RobotConfig | None = None,
              robot: RobotModel | None = None, materials: MaterialTable | None = None,
              with_robot: bool = True) -> "SimWorld":
        config = config or load_world_config()
        robot_config = robot_config or load_robot_config()
        materials = materials or load_materials()
        robot = robot or RobotModel()
        client = connect(robot_config.simulation)
        world = cls(scenario, client, robot, None, None,  # type: ignore[arg-type]
                    PositionGains(robot_config.simulation.position_gain, robot_config.simulation.velocity_gain),
                    config, robot_config)
        world.materials = materials
        world._add_floor(materials)
        world._add_obstacles(world.scenario.obstacles)
        world.apply_changes(0.0)
        if with_robot:
            ik = LegIK(robot)
            s = scenario.start
            world.q_start = standing_configuration(ik, robot_config.standing, s.left.as_tuple(), s.right.as_tuple())
            world.body = BulletRobot(client, robot, world.q_start)
            world.body.command_positions(world.q_start[7:], world.gains)
        return world

    def _add_floor(self, materials: MaterialTable) -> None:
        c, t = self.client, self.config.floor_thickness
        textures = {i: self._patch_texture(patch, self.config.texture_seed + i)
                    for i, patch in enumerate(self.scenario.floor)}
        for cell in floor_cells(self.scenario):
            self._add_floor_body(cell, self.scenario.floor[cell.patch], textures[cell.patch], 0.0, t, materials)
        # plain ground around the patches, a little lower so it never competes with them
        xmin, xmax, ymin, ymax = self.scenario.bounds
        half = [(xmax - xmin) / 2.0 + 10.0, (ymax - ymin) / 2.0 + 10.0, t / 2.0]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[0.32, 0.33, 0.35, 1], physicsClientId=c)
        self.background = pb.createMultiBody(0.0, col, vis, [(xmin + xmax) / 2, (ymin + ymax) / 2, -t / 2 - 0.002],
                                             physicsClientId=c)
        pb.changeDynamics(self.background, -1, lateralFriction=self.config.background_friction, physicsClientId=c)

    def _patch_texture(self, patch, seed: int) -> int:
        """PyBullet's id of the patch's material texture at its size (``seed``: which variant)."""
        size = (patch.x[1] - patch.x[0], patch.y[1] - patch.y[0])
        path = _texture_file(patch.material, size, seed, self.config.px_per_m)
        return pb.loadTexture(str(path), physicsClientId=self.client)

    def _add_floor_body(self, cell: FloorCell, patch, texture: int, top: float, thickness: float,
                        materials: MaterialTable) -> int:
        """A floor box over ``cell`` whose top face is at ``top`` [m], textured with its patch's
        texture and holding the patch's physics μ."""
        c = self.client
        half = [(cell.x[1] - cell.x[0]) / 2.0, (cell.y[1] - cell.y[0]) / 2.0, thickness / 2.0]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, collisionFramePosition=[0, 0, -thickness / 2.0],
                                      physicsClientId=c)
        centre = [(cell.x[0] + cell.x[1]) / 2.0, (cell.y[0] + cell.y[1]) / 2.0, top]
        body = pb.createMultiBody(0.0, col, _quad_visual(c, cell, patch.x, patch.y), centre, physicsClientId=c)
        pb.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1], physicsClientId=c)
        pb.changeDynamics(body, -1, lateralFriction=self.scenario.patch_friction(patch, materials),
                          frictionAnchor=1, physicsClientId=c)
        self.floor_bodies[body] = materials.by_name(patch.material).id
        return body

    def apply_changes(self, t: float) -> int:
        """Make the scenario's changes due by ``t`` [s] on their clock (``changes_from``; DESIGN.md
        section 6 ``changes``):
        each new floor patch is a 2 mm slab on top of the floor (a towel, a wet mat: higher than
        every patch before it, so it is what a foot touches and what the camera sees), with its
        material's texture and its physics μ; each new box a box. ``scenario`` becomes the world
        as it now is (``Scenario.at``). Returns how many changes were made."""
        due = [ch for ch in self.scenario.changes if ch.at_s <= t]
        if not due:
            return 0
        materials = self.materials or load_materials()
        for change in due:
            self.changes_applied += 1
            top = 0.002 * self.changes_applied
            for k, patch in enumerate(change.floor):
                texture = self._patch_texture(patch, self.config.texture_seed + 1000 * self.changes_applied + k)
                self._add_floor_body(FloorCell(-1, patch.x, patch.y), patch, texture, top, 0.002, materials)
            self._add_obstacles(change.obstacles)
        self.scenario = self.scenario.at(t)
        return len(due)

    def _add_obstacles(self, obstacles) -> None:
        c = self.client
        for ob in obstacles:
            half = [s / 2.0 for s in ob.size]
            col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[0.55, 0.45, 0.35, 1], physicsClientId=c)
            quat = pb.getQuaternionFromEuler([0.0, 0.0, ob.yaw])
            self.obstacle_bodies.append(pb.createMultiBody(0.0, col, vis, list(ob.center), quat, physicsClientId=c))

    # -- sensing --------------------------------------------------------------------------------
    @property
    def ground_bodies(self) -> list[int]:
        """Everything a foot may stand on."""
        return [*self.floor_bodies, self.background]

    def label_image(self, segmentation: np.ndarray) -> np.ndarray:
        """Ground-truth material ids (uint8, NO_LABEL = none) from a PyBullet body-id mask."""
        lut_size = max([*self.floor_bodies, self.background, *self.obstacle_bodies, self.body.body if self.body else 0]) + 2
        lut = np.full(lut_size, NO_LABEL, dtype=np.uint8)
        for body, material in self.floor_bodies.items():
            lut[body] = material
        seg = np.where(segmentation >= 0, segmentation & ((1 << 24) - 1), lut_size - 1)
        return lut[np.clip(seg, 0, lut_size - 1)]

    def render_camera(self, side: str = "left", camera: CameraModel | None = None,
                      q: np.ndarray | None = None) -> CameraFrame:
        """Render the head camera (``side`` = left or right) at the robot's current (or given) pose."""
        camera = camera or self.config.camera
        frame = LEFT_OPTICAL if side == "left" else RIGHT_OPTICAL
        pose = self.robot.frame_pose(self.body.configuration() if q is None else q, frame)
        return render(self.client, camera, pose, self.config.light_direction, self.config.shadow)

    def head_scan(self, camera: CameraModel | None = None) -> list[tuple[float, np.ndarray, CameraFrame]]:
        """The standing robot's head scan (config ``head_scan``): (neck pitch, configuration, left
        camera frame) per view, the robot posed in each; it is put back at ``q_start`` after."""
        neck = self.robot.q_index("neck_pitch")
        views = []
        for pitch in self.config.head_scan:
            q = self.q_start.copy()
            q[neck] = pitch
            self.body.reset(q)
            views.append((float(pitch), q, self.render_camera("left", camera=camera, q=q)))
        self.body.reset(self.q_start)
        return views

    def step(self, n: int = 1) -> None:
        """``n`` physics steps; the scenario's changes appear when their time comes."""
        dt = self.robot_config.simulation.time_step
        for _ in range(n):
            pb.stepSimulation(physicsClientId=self.client)
            self.time += dt
            if (self.scenario.changes and self.changes_from is not None
                    and self.scenario.changes[0].at_s <= self.time - self.changes_from):
                self.apply_changes(self.time - self.changes_from)

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)
