"""Synthetic material-segmentation data rendered in the simulated world (``make-dataset``).

A *scene* is a random floor of textured material patches (a base patch with smaller ones on top),
a few textured boxes standing on it, and a far vertical sky backdrop; several camera *views* of
it are rendered (random position, height 0.8-1.8 m, yaw, pitch, roll, field of view, light
direction, shadow on/off). Labels come from PyBullet's body-id mask: each body is mapped to its
material; the plain ground around the patches and empty space are 255 (no label).

Splits never share a texture: every scene owns a block of 64 texture seeds whose index
``1 + 3 * (seed * 2**20 + scene) + split`` differs between splits for any seeds and scenes, so
test textures are never seen in training (block 0, seeds 0-63, belongs to no split: it is
config/world.yaml's default, used by the scenario renders and bag fixtures). Everything is drawn
from ``numpy.random.default_rng([split, seed, scene])``: a dataset is a pure function of its
arguments.

Views are rendered at ``supersample`` times the stored size and area-averaged down, which
removes the software renderer's texture aliasing and matches how the perception pipeline shrinks
camera images. A fraction of views use the Multisense SL's wide 1024x544 aspect and are squeezed
to the stored size, as the pipeline squeezes such a camera's frames to the model's input.

*Robot views* (``robot_view_fraction``): the robot stands on the floor and the view is its own
head camera's, neck pitched down to ``robot_neck_pitch`` (a head scan looks at its feet, 83° below
the horizon, far steeper than the free views): its arms, torso and legs are in the picture,
labelled 255 (no material: the planner's self filter removes them), so the model learns the
floor right up to the robot's silhouette instead of bleeding the body's colours into it. Up to
``robot_mock_ups`` small pieces of material (mostly cloth and paper, as the boxes) lie on the
floor in front of it, as in the paper's experiments. Both are drawn from a separate random
stream: datasets without robot views are unchanged.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Iterator

import numpy as np
import yaml
from tqdm import tqdm

from friction_walk.errors import FrictionWalkError
from friction_walk.materials import NO_LABEL, MaterialTable, load_materials
from friction_walk.perception.dataset import (material_label_map, resize_image, resize_labels, write_label_map,
                                              write_sample)

SPLITS = ("train", "val", "test")
SEEDS_PER_SCENE = 64  # texture seeds a scene may use: floor patches from 0, boxes from 32, sky 63
_BOX_SEED, _SKY_SEED = 32, 63
_MAX_INDEX = 1 << 20
MULTISENSE_ASPECT = 1024 / 544


class GeneratorError(FrictionWalkError):
    """The synthetic dataset generator was given impossible arguments."""


@dataclass(frozen=True)
class GeneratorConfig:
    """How scenes and views are drawn. Ranges are (low, high), uniform unless said."""

    width: int = 320  # [px] stored image size
    height: int = 240
    views_per_scene: int = 6
    supersample: int = 2  # render at this multiple of the size, then area-average down
    floor_half_extent: tuple[float, float] = (3.0, 8.0)  # [m] half side of the base floor
    base_tiles: int = 3  # the base floor is base_tiles x base_tiles patches of random materials
    patches: tuple[int, int] = (4, 12)  # patches on top of the base floor
    patch_side: tuple[float, float] = (0.3, 3.0)  # [m]
    boxes: tuple[int, int] = (0, 4)
    box_side: tuple[float, float] = (0.15, 1.0)  # [m]
    box_height: tuple[float, float] = (0.03, 1.0)  # [m]
    px_per_m: tuple[float, float] = (128.0, 256.0)  # floor texture resolution per scene
    camera_height: tuple[float, float] = (0.8, 1.8)  # [m]
    camera_region: float = 0.6  # cameras stand within this fraction of the half extent (floor ahead)
    pitch_deg: tuple[float, float] = (-5.0, 75.0)  # below the horizon; low pitches show the sky
    low_pitch_fraction: float = 0.35  # views with pitch below ``sky_pitch_deg``
    sky_pitch_deg: float = 25.0
    roll_deg: float = 5.0  # |roll| bound
    hfov_deg: tuple[float, float] = (60.0, 90.0)
    wide_fraction: float = 0.3  # views with the Multisense aspect, squeezed to width x height
    light_elevation_deg: tuple[float, float] = (25.0, 85.0)
    shadow_fraction: float = 0.5
    sky_distance: tuple[float, float] = (12.0, 20.0)  # [m] backdrop in front of the camera
    robot_view_fraction: float = 0.0  # views from the head camera of a robot standing in the scene
    robot_neck_pitch: tuple[float, float] = (0.85, 1.5)  # [rad] (config/world.yaml head_scan: 1.0, 1.45)
    robot_mock_ups: int = 2  # at most this many pieces of material laid in front of a robot view's robot
    mock_up_side: tuple[float, float] = (0.25, 0.7)  # [m]
    mock_up_ahead: tuple[float, float] = (0.25, 1.3)  # [m] their centres ahead of the robot

    def __post_init__(self) -> None:
        if self.width < 32 or self.height < 32:
            raise GeneratorError(f"image size {self.width}x{self.height} is too small (>= 32x32)")
        if self.views_per_scene < 1 or self.supersample < 1:
            raise GeneratorError("views_per_scene and supersample must be >= 1")
        if self.base_tiles < 1:
            raise GeneratorError("base_tiles must be >= 1")
        if self.patches[1] + self.base_tiles ** 2 > _BOX_SEED or self.boxes[1] > _SKY_SEED - _BOX_SEED:
            raise GeneratorError(f"at most {_BOX_SEED - 1} patches and {_SKY_SEED - _BOX_SEED} boxes per scene")
        if not 0.0 <= self.robot_view_fraction <= 1.0:
            raise GeneratorError(f"robot_view_fraction must lie in [0, 1], got {self.robot_view_fraction}")


# -- the scene description (pure data, drawn from the seed) --------------------------------------

@dataclass(frozen=True)
class Patch:
    material: str
    x: tuple[float, float]
    y: tuple[float, float]


@dataclass(frozen=True)
class Box:
    material: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    texture_seed: int


@dataclass(frozen=True)
class View:
    position: tuple[float, float, float]  # [m] camera optical centre
    yaw: float  # [rad] heading of the optical axis
    pitch: float  # [rad] below the horizon
    roll: float  # [rad]
    hfov_deg: float
    wide: bool  # Multisense aspect, squeezed
    light_direction: tuple[float, float, float]
    shadow: bool
    sky_distance: float  # [m]
    robot: tuple[float, float, float] | None = None  # (x, y, yaw) of a standing robot whose head camera
    # this is (position, yaw, pitch, roll, hfov and aspect then come from the robot and its camera)
    neck_pitch: float = 0.0  # [rad] the robot's neck, for a robot view


@dataclass(frozen=True)
class SceneSpec:
    split: str
    seed: int
    index: int
    texture_seed: int  # first seed of the scene's block; patch i uses texture_seed + i
    px_per_m: float
    patches: tuple[Patch, ...]  # the base tiles first, then the patches on top
    boxes: tuple[Box, ...]
    sky_seed: int
    views: tuple[View, ...]

    @property
    def texture_seeds(self) -> tuple[int, ...]:
        """Every texture seed this scene uses."""
        return (*(self.texture_seed + i for i in range(len(self.patches))), *(b.texture_seed for b in self.boxes),
                self.sky_seed)


def texture_block(split: str, seed: int, index: int) -> int:
    """First texture seed of scene ``index`` of a ``split`` drawn with ``seed`` (disjoint blocks)."""
    if split not in SPLITS:
        raise GeneratorError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    if not (0 <= seed < _MAX_INDEX and 0 <= index < _MAX_INDEX):
        raise GeneratorError(f"seed and scene index must lie in 0..{_MAX_INDEX - 1}, got {seed} and {index}")
    return SEEDS_PER_SCENE * (1 + 3 * (seed * _MAX_INDEX + index) + SPLITS.index(split))


#: Floor-like materials for the base patch; every material but sky may be one.
_BASE = ("asphalt", "grass", "rock", "sand", "snow", "water", "carpet", "ceramic", "cloth", "marble", "metal",
         "paper", "wood")
#: Objects on the floor: the paper's mock-ups (cloth, paper) and furniture-like materials.
_BOX_WEIGHTS = {"cloth": 3, "paper": 3, "metal": 2, "wood": 2, "carpet": 2, "rock": 2, "marble": 1, "ceramic": 1,
                "asphalt": 1, "snow": 1, "sand": 1, "grass": 1, "water": 1}
_BOX_NAMES = list(_BOX_WEIGHTS)
_BOX_P = np.array([_BOX_WEIGHTS[n] for n in _BOX_NAMES], float) / sum(_BOX_WEIGHTS.values())
_SKY_FLOOR_WEIGHT = 0.25  # relative weight of a sky-textured patch (the backdrop supplies most sky)


def _uniform(rng: np.random.Generator, r: tuple[float, float]) -> float:
    return float(rng.uniform(r[0], r[1]))


def draw_scene(split: str, seed: int, index: int, config: GeneratorConfig = GeneratorConfig(),
               materials: MaterialTable | None = None) -> SceneSpec:
    """The scene ``index`` of a split, as data (nothing rendered)."""
    materials = materials or load_materials()
    block = texture_block(split, seed, index)
    rng = np.random.default_rng([SPLITS.index(split), seed, index])
    names = materials.names
    L = _uniform(rng, config.floor_half_extent)
    edges = np.linspace(-L, L, config.base_tiles + 1)
    patches = [Patch(str(rng.choice(_BASE)), (float(x0), float(x1)), (float(y0), float(y1)))
               for x0, x1 in zip(edges, edges[1:]) for y0, y1 in zip(edges, edges[1:])]
    weights = np.array([_SKY_FLOOR_WEIGHT if n == "sky" else 1.0 for n in names])
    for _ in range(int(rng.integers(config.patches[0], config.patches[1] + 1))):
        sx, sy = _uniform(rng, config.patch_side), _uniform(rng, config.patch_side)
        cx, cy = rng.uniform(-L, L, 2)
        x = (max(-L, cx - sx / 2), min(L, cx + sx / 2))
        y = (max(-L, cy - sy / 2), min(L, cy + sy / 2))
        if x[1] - x[0] > 0.1 and y[1] - y[0] > 0.1:
            patches.append(Patch(str(rng.choice(names, p=weights / weights.sum())), x, y))
    boxes = []
    for j in range(int(rng.integers(config.boxes[0], config.boxes[1] + 1))):
        sx, sy, sz = _uniform(rng, config.box_side), _uniform(rng, config.box_side), _uniform(rng, config.box_height)
        cx, cy = rng.uniform(-0.8 * L, 0.8 * L, 2)
        boxes.append(Box(str(rng.choice(_BOX_NAMES, p=_BOX_P)), (float(cx), float(cy), sz / 2 + 1e-3),
                         (sx, sy, sz), float(rng.uniform(-np.pi, np.pi)), block + _BOX_SEED + j))
    views = [_draw_view(rng, config, L, boxes) for _ in range(config.views_per_scene)]
    if config.robot_view_fraction > 0.0:
        robot_rng = np.random.default_rng([SPLITS.index(split), seed, index, 1])
        views = [_robot_view(robot_rng, config, v) if robot_rng.random() < config.robot_view_fraction else v
                 for v in views]
        for v in views:
            if v.robot is not None:
                patches += _mock_ups(robot_rng, config, v.robot, _BOX_SEED - len(patches))
    return SceneSpec(split, seed, index, block, _uniform(rng, config.px_per_m), tuple(patches), tuple(boxes),
                     block + _SKY_SEED, tuple(views))


def _draw_view(rng: np.random.Generator, c: GeneratorConfig, L: float, boxes: list[Box]) -> View:
    for _ in range(100):  # keep the camera out of the boxes
        x, y = rng.uniform(-c.camera_region * L, c.camera_region * L, 2)
        if all(max(abs(x - b.center[0]), abs(y - b.center[1])) > max(b.size[:2]) / 1.4 + 0.3 for b in boxes):
            break
    h = _uniform(rng, c.camera_height)
    if rng.random() < c.low_pitch_fraction:
        pitch = rng.uniform(c.pitch_deg[0], c.sky_pitch_deg)
    else:
        pitch = rng.uniform(c.sky_pitch_deg, c.pitch_deg[1])
    az, el = rng.uniform(0, 2 * np.pi), np.radians(_uniform(rng, c.light_elevation_deg))
    light = (float(np.cos(el) * np.cos(az)), float(np.cos(el) * np.sin(az)), float(np.sin(el)))
    return View((float(x), float(y), h), float(rng.uniform(-np.pi, np.pi)), float(np.radians(pitch)),
                float(np.radians(rng.uniform(-c.roll_deg, c.roll_deg))), _uniform(rng, c.hfov_deg),
                bool(rng.random() < c.wide_fraction), light, bool(rng.random() < c.shadow_fraction),
                _uniform(rng, c.sky_distance))


def _robot_view(rng: np.random.Generator, c: GeneratorConfig, view: View) -> View:
    """``view`` turned into the head camera of a robot standing where its camera was (clear of boxes)."""
    return replace(view, robot=(view.position[0], view.position[1], view.yaw), wide=True,
                   neck_pitch=_uniform(rng, c.robot_neck_pitch))


def _mock_ups(rng: np.random.Generator, c: GeneratorConfig, robot: tuple[float, float, float], room: int) -> list[Patch]:
    """Up to ``robot_mock_ups`` pieces of material laid on the floor in front of a robot (the
    paper's experiments: cloth or paper on the lab floor), at most ``room`` of them."""
    out = []
    x, y, yaw = robot
    for _ in range(min(room, int(rng.integers(0, c.robot_mock_ups + 1)))):
        ahead, side = _uniform(rng, c.mock_up_ahead), rng.uniform(-0.5, 0.5)
        cx, cy = x + ahead * np.cos(yaw) - side * np.sin(yaw), y + ahead * np.sin(yaw) + side * np.cos(yaw)
        sx, sy = _uniform(rng, c.mock_up_side), _uniform(rng, c.mock_up_side)
        out.append(Patch(str(rng.choice(_BOX_NAMES, p=_BOX_P)), (float(cx - sx / 2), float(cx + sx / 2)),
                         (float(cy - sy / 2), float(cy + sy / 2))))
    return out


def optical_pose(position: tuple[float, float, float], yaw: float, pitch: float, roll: float = 0.0) -> np.ndarray:
    """4x4 world pose of an optical frame (z forward, x right, y down) looking along ``yaw``,
    ``pitch`` below the horizon, rolled by ``roll`` about its axis."""
    f = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), -np.sin(pitch)])
    r = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    d = np.cross(f, r)
    cr, sr = np.cos(roll), np.sin(roll)
    r, d = cr * r + sr * d, -sr * r + cr * d
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = r, d, f, position
    return pose


# -- rendering -----------------------------------------------------------------------------------

@contextlib.contextmanager
def private_texture_cache() -> Iterator[Path]:
    """Send the world's texture PNGs to a folder of our own, deleted afterwards: a dataset makes
    thousands of one-use textures that must not fill (or race on) the shared cache in /tmp."""
    from friction_walk.sim import world as world_module

    saved = world_module._TEXTURE_DIR
    tmp = Path(tempfile.mkdtemp(prefix="friction_walk_dataset_textures_"))
    world_module._TEXTURE_DIR = tmp
    try:
        yield tmp
    finally:
        world_module._TEXTURE_DIR = saved
        shutil.rmtree(tmp, ignore_errors=True)


@dataclass
class RenderedView:
    rgb: np.ndarray  # (H, W, 3) uint8
    labels: np.ndarray  # (H, W) uint8 material ids, NO_LABEL = none


def render_scene(spec: SceneSpec, config: GeneratorConfig = GeneratorConfig(), n_views: int | None = None,
                 materials: MaterialTable | None = None, robot=None) -> list[RenderedView]:
    """Build the scene in PyBullet and render its first ``n_views`` views (default all)."""
    from friction_walk.scenario import parse_scenario
    from friction_walk.sim.bullet import pb
    from friction_walk.sim.camera import CameraModel, render
    from friction_walk.sim.world import LEFT_OPTICAL, SimWorld, add_textured_box
    from friction_walk.sim.world_config import WorldConfig

    materials = materials or load_materials()
    scenario = parse_scenario({
        "name": f"{spec.split}_{spec.seed}_{spec.index}",
        "floor": [{"material": p.material, "x": list(p.x), "y": list(p.y)} for p in spec.patches],
        "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
        "goal": {"left": [0.5, 0.1, 0.0], "right": [0.5, -0.1, 0.0]},
    }, source=f"synthetic scene {spec.index}", materials=materials)
    views = spec.views[:n_views]
    with_robot = any(v.robot is not None for v in views)
    world = SimWorld.build(scenario, WorldConfig(px_per_m=spec.px_per_m, texture_seed=spec.texture_seed),
                           robot=robot, materials=materials, with_robot=with_robot)
    try:
        bodies = dict(world.floor_bodies)
        for b in spec.boxes:
            body = add_textured_box(world.client, b.center, b.size, b.yaw, b.material, b.texture_seed, spec.px_per_m)
            bodies[body] = materials.by_name(b.material).id
        sky_size = (0.2, 60.0, 24.0)  # thin, wide, tall: covers a 90° view at 20 m
        sky = add_textured_box(world.client, (1e3, 0.0, sky_size[2] / 2), sky_size, 0.0, "sky", spec.sky_seed,
                               px_per_m=40.0)
        bodies[sky] = materials.by_name("sky").id
        lut = np.full(max(bodies) + 2, NO_LABEL, np.uint8)
        for body, material in bodies.items():
            lut[body] = material
        out = []
        # free views in a scene with a robot: the robot out of sight, under the floor
        hidden = _robot_configuration(world, (0.0, 0.0, 0.0), 0.0, z=-50.0) if with_robot else None
        for v in views:
            ss = config.supersample
            w = config.width * ss
            h = int(round(w / MULTISENSE_ASPECT)) if v.wide else config.height * ss
            if v.robot is None:
                camera = CameraModel.from_fov(w, h, v.hfov_deg, near=0.05, far=60.0)
                pose = optical_pose(v.position, v.yaw, v.pitch, v.roll)
                if hidden is not None:
                    world.body.reset(hidden)
            else:
                camera = replace(world.config.camera.scaled(w, h), far=60.0)
                q = _robot_configuration(world, v.robot, v.neck_pitch)
                world.body.reset(q)
                pose = world.robot.frame_pose(q, LEFT_OPTICAL)
            yaw = float(np.arctan2(pose[1, 2], pose[0, 2]))
            centre = pose[:2, 3] + v.sky_distance * np.array([np.cos(yaw), np.sin(yaw)])
            pb.resetBasePositionAndOrientation(sky, [*centre, sky_size[2] / 2], pb.getQuaternionFromEuler([0, 0, yaw]),
                                               physicsClientId=world.client)
            frame = render(world.client, camera, pose, v.light_direction, v.shadow)
            seg = frame.segmentation
            labels = lut[np.where((seg >= 0) & (seg < lut.size - 1), seg, lut.size - 1)]
            size = (config.width, config.height)
            out.append(RenderedView(resize_image(frame.rgb, size), resize_labels(labels, size)))
        return out
    finally:
        world.close()


def _robot_configuration(world, stance: tuple[float, float, float], neck_pitch: float, z: float = 0.0) -> np.ndarray:
    """The world's standing configuration (at the origin, facing +x) moved to ``stance`` (x, y, yaw)
    and ``z`` up, with the neck at ``neck_pitch``."""
    x, y, yaw = stance
    c, s = np.cos(yaw), np.sin(yaw)
    move = np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]])
    q = world.robot.configuration(move @ world.robot.base_pose(world.q_start), world.q_start[7:])
    q[world.robot.q_index("neck_pitch")] = neck_pitch
    return q


# -- datasets ------------------------------------------------------------------------------------

@dataclass
class GeneratedDataset:
    root: Path
    names: list[str] = field(default_factory=list)
    scenes: list[SceneSpec] = field(default_factory=list)
    pixel_counts: np.ndarray | None = None  # (K,) labelled pixels per class


def scene_plan(count: int, views_per_scene: int) -> list[int]:
    """Views rendered per scene for ``count`` images (the last scene may render fewer)."""
    if count < 1:
        raise GeneratorError(f"--count must be >= 1, got {count}")
    full, rest = divmod(count, views_per_scene)
    return [views_per_scene] * full + ([rest] if rest else [])


def _render_and_write(out: Path, spec: SceneSpec, n_views: int, config: GeneratorConfig,
                      materials: MaterialTable, robot, cache: Path) -> tuple[list[str], np.ndarray]:
    """Render one scene's views into the dataset folder; (sample names, pixels per class)."""
    names, counts = [], np.zeros(len(materials), np.int64)
    for k, view in enumerate(render_scene(spec, config, n_views, materials, robot)):
        name = f"s{spec.index:05d}_v{k:02d}"
        write_sample(out, name, view.rgb, view.labels)
        names.append(name)
        valid = view.labels[view.labels != NO_LABEL]
        counts += np.bincount(valid, minlength=len(materials))[:len(materials)]
    for p in cache.iterdir():  # a scene's textures are never used again
        p.unlink(missing_ok=True)
    return names, counts


_WORKER: dict = {}


def _worker_init() -> None:
    """Each worker process gets its own texture folder (scenes delete their textures when done)."""
    from multiprocessing import util

    from friction_walk.model.robot import RobotModel
    from friction_walk.sim import world as world_module

    tmp = Path(tempfile.mkdtemp(prefix="friction_walk_dataset_textures_"))
    world_module._TEXTURE_DIR = tmp
    util.Finalize(None, shutil.rmtree, args=(str(tmp), True), exitpriority=10)
    _WORKER.update(cache=tmp, robot=RobotModel(), materials=load_materials())


def _worker_scene(out: Path, spec: SceneSpec, n_views: int, config: GeneratorConfig) -> tuple[list[str], np.ndarray]:
    return _render_and_write(out, spec, n_views, config, _WORKER["materials"], _WORKER["robot"], _WORKER["cache"])


def make_dataset(out: Path | str, count: int, split: str, seed: int = 0, config: GeneratorConfig = GeneratorConfig(),
                 progress: bool = True, materials: MaterialTable | None = None, workers: int = 1) -> GeneratedDataset:
    """Render ``count`` images of ``split`` into the dataset folder ``out`` (doc/perception.md):
    images/, labels/ (raw ids = material ids), labels.yaml, and dataset.yaml recording the
    arguments and every scene's texture seeds. ``workers`` > 1 renders scenes in parallel
    processes; the result is the same (every scene depends on its own seeds only)."""
    from friction_walk.model.robot import RobotModel

    out = Path(out)
    if split not in SPLITS:
        raise GeneratorError(f"--split must be one of {', '.join(SPLITS)}, got {split!r}")
    if workers < 1:
        raise GeneratorError(f"--workers must be >= 1, got {workers}")
    if out.exists() and any(out.iterdir()):
        raise GeneratorError(f"{out} exists and is not empty; choose a new folder (datasets are never mixed)")
    materials = materials or load_materials()
    plan = scene_plan(count, config.views_per_scene)
    texture_block(split, seed, len(plan) - 1)  # validates the seed range up front
    out.mkdir(parents=True, exist_ok=True)
    write_label_map(out, material_label_map(materials))
    result = GeneratedDataset(out, pixel_counts=np.zeros(len(materials), np.int64))
    specs = [draw_scene(split, seed, index, config, materials) for index in range(len(plan))]
    bar = tqdm(total=count, desc=f"make-dataset {split}", unit="img", disable=not progress)
    if workers == 1:
        robot = RobotModel()
        with private_texture_cache() as cache:
            outputs = []
            for spec, n_views in zip(specs, plan):
                outputs.append(_render_and_write(out, spec, n_views, config, materials, robot, cache))
                bar.update(n_views)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_worker_init) as pool:
            futures = [pool.submit(_worker_scene, out, spec, n, config) for spec, n in zip(specs, plan)]
            outputs = []
            for f, n_views in zip(futures, plan):
                outputs.append(f.result())
                bar.update(n_views)
    bar.close()
    for (names, counts), spec in zip(outputs, specs):
        result.names += names
        result.pixel_counts += counts
        result.scenes.append(spec)
    _write_manifest(result, count, split, seed, config, materials)
    return result


def _write_manifest(result: GeneratedDataset, count: int, split: str, seed: int, config: GeneratorConfig,
                    materials: MaterialTable) -> None:
    manifest = {
        "generator": "friction_walk make-dataset",
        "split": split, "seed": seed, "count": count,
        "config": json_plain(asdict(config)),
        "pixels_per_class": {n: int(c) for n, c in zip(materials.names, result.pixel_counts)},
        "scenes": [{"index": s.index, "texture_seeds": [int(t) for t in s.texture_seeds],
                    "materials": sorted({p.material for p in s.patches} | {b.material for b in s.boxes} | {"sky"})}
                   for s in result.scenes],
    }
    (result.root / "dataset.yaml").write_text(yaml.safe_dump(manifest, sort_keys=False, width=120))


def json_plain(value):
    """Tuples to lists, recursively (YAML/JSON friendly)."""
    if isinstance(value, dict):
        return {k: json_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_plain(v) for v in value]
    return value


def read_manifest(root: Path | str) -> dict:
    """dataset.yaml of a generated dataset (safe loading)."""
    path = Path(root) / "dataset.yaml"
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise GeneratorError(f"cannot read {path}: {exc}") from None
    if not isinstance(data, dict):
        raise GeneratorError(f"{path} is not a dataset manifest")
    return data
