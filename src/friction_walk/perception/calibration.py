"""Calibration of the friction quantile on held-out lab scenes: the chance constraint promises
P(RCOF ≤ μ) ≥ η whenever RCOF ≤ Q, so the perceived Q must lie at or below the floor's true
friction for at least a fraction η of floor pixels.

"True friction" is the friction the simulated floor has: ``Scenario.physics_friction``, which is
the materials table mean when a scenario names none (wood 0.88, ceramic 0.97). A value drawn
from the material's N(μ, σ²) instead would make the expected fraction exactly η for a perfect
classifier (Q is that p.d.f.'s (1-η)-quantile), so a ≥ η test would be a coin flip; that
probability, P(μ ≥ Q) under the true material's p.d.f., is reported beside it.

Scenes are the paper's lab mock-up (scenarios/lab_wood_ceramic.yaml: wood beside ceramic tiles)
drawn with the *test* split's texture seeds, seen from head-camera poses of a standing robot
through the Multisense SL's wide image, squeezed to the model's input as the pipeline does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from friction_walk.materials import MaterialTable, load_materials
from friction_walk.perception.synthetic import (GeneratorConfig, Patch, SceneSpec, View, render_scene,
                                                texture_block)

#: scenarios/lab_wood_ceramic.yaml's floor.
LAB_FLOOR = (Patch("wood", (-0.6, 1.6), (0.0, 1.0)), Patch("ceramic", (-0.6, 1.6), (-1.0, 0.0)))
LAB_PX_PER_M = 256.0  # config/world.yaml's texture resolution


def lab_scene(index: int, seed: int = 0, views: int = 3) -> SceneSpec:
    """Lab scene ``index``: the lab floor with test-split textures, head-camera views near the start."""
    rng = np.random.default_rng([7, seed, index])
    block = texture_block("test", seed, index)
    vs = []
    for _ in range(views):
        az, el = rng.uniform(0, 2 * np.pi), np.radians(rng.uniform(35, 80))
        vs.append(View(position=(float(rng.uniform(-0.3, 0.1)), float(rng.uniform(-0.12, 0.12)),
                                 float(rng.uniform(1.25, 1.45))),
                       yaw=float(rng.uniform(-0.2, 0.2)), pitch=float(np.radians(rng.uniform(30, 55))),
                       roll=0.0, hfov_deg=80.0, wide=True,
                       light_direction=(float(np.cos(el) * np.cos(az)), float(np.cos(el) * np.sin(az)),
                                        float(np.sin(el))),
                       shadow=bool(rng.random() < 0.5), sky_distance=15.0))
    return SceneSpec("test", seed, index, block, LAB_PX_PER_M, LAB_FLOOR, (), block + 63, tuple(vs))


@dataclass(frozen=True)
class CalibrationResult:
    n_pixels: int  # floor pixels (true label wood or ceramic)
    fraction_below_true: float  # Q <= the floor's true friction
    expected_probability: float  # mean over pixels of P(μ >= Q), μ ~ the true material's p.d.f.
    per_material: dict[str, float]  # fraction_below_true per floor material
    accuracy: float  # most likely material == truth, on floor pixels

    def to_dict(self) -> dict:
        return {"n_pixels": self.n_pixels, "fraction_below_true": self.fraction_below_true,
                "expected_probability": self.expected_probability, "per_material": self.per_material,
                "accuracy": self.accuracy}


def calibrate(frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]], materials: MaterialTable | None = None
              ) -> CalibrationResult:
    """``frames``: (true labels, predicted labels, quantile) per image, all (H, W)."""
    materials = materials or load_materials()
    floor = [materials.by_name(p.material).id for p in LAB_FLOOR]
    truth = np.concatenate([t.ravel() for t, _, _ in frames])
    pred = np.concatenate([p.ravel() for _, p, _ in frames])
    q = np.concatenate([f.ravel() for _, _, f in frames]).astype(np.float64)
    keep = np.isin(truth, floor)
    truth, pred, q = truth[keep], pred[keep], q[keep]
    if truth.size == 0:
        raise ValueError("no floor pixel in the calibration frames")
    mu, sd = materials.means[truth], materials.stds[truth]
    below = q <= mu
    prob = np.where(sd > 0, 1.0 - ndtr((q - mu) / np.where(sd > 0, sd, 1.0)), (q <= mu).astype(float))
    per = {materials[i].name: float(below[truth == i].mean()) for i in floor if (truth == i).any()}
    return CalibrationResult(int(truth.size), float(below.mean()), float(prob.mean()), per,
                             float((pred == truth).mean()))


def render_lab_frames(perception, scenes: int = 4, views: int = 3, seed: int = 0, robot=None
                      ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Render lab scenes at the perception's input size and run it: (truth, predicted, Q) per view."""
    w, h = perception.input_size
    config = GeneratorConfig(width=w, height=h)
    frames = []
    for i in range(scenes):
        for view in render_scene(lab_scene(i, seed, views), config, robot=robot):
            fr = perception.segment(view.rgb)
            frames.append((view.labels, fr.labels, fr.friction_quantile))
    return frames


def render_head_scan(perception, scenario_path, size: tuple[int, int] = (512, 272)
                     ) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]:
    """The robot's own head scan (config/world.yaml ``head_scan``) at a scenario's start, rendered
    at ``size`` (bringup.launch's camera) with the robot in view, and the perception run on it:
    (neck pitch, true labels, predicted labels, Q) per view; the robot's pixels are unlabelled."""
    from friction_walk.scenario import load_scenario
    from friction_walk.sim.world import SimWorld

    world = SimWorld.build(load_scenario(scenario_path))
    try:
        out = []
        for pitch, _, frame in world.head_scan(world.config.camera.scaled(*size)):
            fr = perception.segment(frame.rgb)
            out.append((pitch, world.label_image(frame.segmentation), fr.labels, fr.friction_quantile))
        return out
    finally:
        world.close()
