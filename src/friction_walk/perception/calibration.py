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

**The fused map** (``fused_map_calibration``; DESIGN.md section 4, "Fusing views"): the same promise
for the friction map the planner plans on. Held-out scenes (``FUSED_SCENES``: the lab with a cloth
on the tiles, and outdoors asphalt, grass and a puddle, drawn with test-split textures) are seen by
the robot's own head scan, the views fused exactly as the planner node and ``run-scenario
--perception segnet`` fuse them, and every ground voxel's Q is compared with the true friction of
the material under it, per material and overall; beside it the same before fusion (every view's
points; every view's voxels) and with the nearest view winning each voxel, and the share of
traversable ground read as Q = 0. ``evaluate --fused-calibration`` writes it to metrics.json.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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


# -- the fused friction map (DESIGN.md section 4, "Fusing views") --------------------------------------

#: Texture seed of the fused-map scenes: test-split blocks (disjoint from training) of a seed no
#: test dataset, CI subset or lab calibration uses.
FUSED_SEED = 2000


@dataclass(frozen=True)
class FusedScene:
    """A held-out scene: a shipped scenario's floor and start stance, drawn with the textures of
    test-split block ``texture_block("test", FUSED_SEED, index)`` (the shipped scenarios use seeds
    below every split's blocks)."""

    name: str
    scenario: str  # file in scenarios/
    index: int


FUSED_SCENES = (FusedScene("lab wood + ceramic + cloth", "lab_cloth.yaml", 0),
                FusedScene("outdoor asphalt + grass + water", "outdoor_puddle.yaml", 1))
#: the lab scenarios more held-out scans are drawn from (``held_out_scenes``), in turn
LAB_SCENARIOS = ("lab_cloth.yaml", "lab_wood_ceramic.yaml")


def held_out_scenes(extra: int = 0) -> tuple[FusedScene, ...]:
    """``FUSED_SCENES`` and ``extra`` more held-out lab head scans (lab_cloth and lab_wood_ceramic
    in turn, each on its own test-split texture block after theirs). Why more: one scan is one
    cloth texture and one start; a model that misses that one cloth, or reads that one start
    cleanly, says little about the next (models/README.md, the 320x176 fine-tune)."""
    if extra < 0:
        raise ValueError(f"extra held-out scenes must be >= 0, got {extra}")
    first = max(s.index for s in FUSED_SCENES) + 1
    more = tuple(FusedScene(f"{Path(LAB_SCENARIOS[i % 2]).stem} #{first + i}", LAB_SCENARIOS[i % 2], first + i)
                 for i in range(extra))
    return FUSED_SCENES + more


GROUND_TOLERANCE = 0.02  # [m] a point or voxel this close to z = 0 is ground
#: what fused_map_calibration counts: every view's points (before fusion), every view's voxels
#: (each view alone), the map where the nearest view wins a voxel, the fused map
KINDS = ("points", "views", "nearest", "fused")
OVERLAP_KINDS = ("views", "nearest", "fused")  # the same restricted to voxels several views saw


def ground_calibration(cloud, scenario, materials: MaterialTable | None = None,
                       tolerance: float = GROUND_TOLERANCE, keep: np.ndarray | None = None) -> dict:
    """Counts of a map-frame cloud's ground points (|z| <= ``tolerance``, on a floor patch; and
    ``keep``, if given) against the true friction of the material under them
    (``Scenario.physics_friction``: the friction the simulated floor has; for zero-friction
    materials their small physical value): per material the points, those with Q <= true μ,
    and those with Q = 0."""
    materials = materials or load_materials()
    xyz = cloud.xyz.reshape(-1, 3)
    q = cloud.friction_quantile.reshape(-1).astype(np.float64)
    ok = np.isfinite(xyz).all(axis=1) & (np.abs(xyz[:, 2]) <= tolerance)
    if keep is not None:
        ok &= keep
    truth = np.full(len(xyz), -1)
    truth[ok] = scenario.material_at(xyz[ok, 0], xyz[ok, 1], materials)
    counts = {}
    for m in np.unique(truth[truth >= 0]):
        name = materials[int(m)].name
        sel = truth == m
        mu = scenario.physics_friction(name, materials)
        counts[name] = {"n": int(sel.sum()), "below": int((q[sel] <= mu).sum()), "zero": int((q[sel] <= 0).sum()),
                        "true_friction": float(mu), "traversable": bool(materials[int(m)].traversable)}
    return counts


def _summary(counts: dict) -> dict:
    """Shares from ``ground_calibration`` counts: Q <= true μ overall and per material, and the
    share of traversable ground read as Q = 0 (the planner may not step there)."""
    n = sum(c["n"] for c in counts.values())
    trav = [c for c in counts.values() if c["traversable"]]
    n_trav = sum(c["n"] for c in trav)
    return {"n": n, "fraction_below_true": sum(c["below"] for c in counts.values()) / max(n, 1),
            "q_zero_traversable": sum(c["zero"] for c in trav) / max(n_trav, 1),
            "per_material": {k: {"n": c["n"], "true_friction": c["true_friction"],
                                 "fraction_below_true": c["below"] / c["n"], "q_zero": c["zero"] / c["n"]}
                             for k, c in sorted(counts.items())}}


def _add_counts(total: dict, counts: dict) -> None:
    for k, c in counts.items():
        t = total.setdefault(k, {**c, "n": 0, "below": 0, "zero": 0})
        for f in ("n", "below", "zero"):
            t[f] += c[f]


def planner_readiness(cloud, scenario, materials: MaterialTable | None = None) -> dict:
    """What the footstep planner makes of a fused head-scan map (issue 17: the mission needs a
    plan, not only voxels that are calibrated on average): under each start sole, the ground hidden
    by the feet filled as the planner fills it (planning/start_region.py), the sole mixture's
    zero-friction mass and its quantile Q; and whether a plan to the scenario's goal is found
    (``plan_on_cloud``, as from the camera), or why not; and the planned footsteps that put part
    of the sole on truly zero-friction ground (the scenario's layout: a cloth the model misses),
    which make a found plan worse than a refusal."""
    from friction_walk.contact_records import sole_mixture
    from friction_walk.model.dimensions import sole_size
    from friction_walk.perception.friction import pixel_friction
    from friction_walk.planning.config import for_segmentation, load_planner_config
    from friction_walk.planning.scenario_planning import default_oracle, plan_on_cloud
    from friction_walk.planning.sole_polygon import zero_friction_share
    from friction_walk.planning.start_region import fill_start_region
    from friction_walk.scenario import FootPose

    materials = materials or load_materials()
    cfg, sole = for_segmentation(load_planner_config()), sole_size()
    zero = np.array([not m.traversable for m in materials])
    filled, _ = fill_start_region(cloud, scenario.start, sole, cfg.start_margin, cfg.cloud_spacing,
                                  radius=cfg.start_radius, eta=cfg.eta, materials=materials)
    soles = {}
    for side, f in (("left", scenario.start.left), ("right", scenario.start.right)):
        mix = sole_mixture(filled, f.x, f.y, f.yaw, sole)
        if mix is None:
            soles[side] = {"zero_friction_mass": None, "q": None}
            continue
        row = np.asarray(mix, np.float64)[None, :]
        soles[side] = {"zero_friction_mass": float(row[0, zero].sum()),
                       "q": float(pixel_friction(row, cfg.eta).quantile[0])}
    plan = plan_on_cloud(cloud, scenario, config=cfg, oracle=default_oracle(config=cfg), from_camera=True).plan
    unsafe = [{"side": side, "x": f.x, "y": f.y, "share": share, "q": f.friction}
              for side, f in plan.footsteps()
              if (share := zero_friction_share(scenario, FootPose(f.x, f.y, f.yaw), sole, materials=materials)) > 0.0]
    return {"start_soles": soles, "plan_found": bool(plan.plan_found), "stances": len(plan.stances),
            "reason": plan.reason, "footsteps_on_zero_friction": unsafe}


def fused_map_calibration(scenes: tuple[FusedScene, ...] = FUSED_SCENES, model=None, eta: float = 0.95,
                          camera_size: tuple[int, int] = (512, 272), perception=None) -> dict:
    """Calibration of the fused friction map on held-out scenes: the robot's head scan of each
    scene through the model (run_scenario.head_scan_clouds, at ``camera_size``: bringup.launch's
    camera by default), fused as the planner node and ``run-scenario --perception segnet`` fuse
    it (run_scenario.head_scan_map_params), and each observed ground voxel's Q compared with the
    true friction under it. Beside it, the same counts per cloud point before fusion (every
    view's points, as a concatenation of the clouds would give) and per voxel when the nearest
    view wins (the previous map). The promise (DESIGN.md section 4): Q <= true μ on >= η of the
    ground, per material and overall."""
    from dataclasses import replace

    from friction_walk.cloud import concatenate
    from friction_walk.paths import DEFAULT_MODEL, SCENARIO_DIR
    from friction_walk.perception.pipeline import FrictionPerception, PerceptionParams
    from friction_walk.planning.friction_map import FrictionMap, voxel_keys
    from friction_walk.run_scenario import head_scan_clouds, head_scan_map_params
    from friction_walk.scenario import load_scenario
    from friction_walk.sim.world import SimWorld
    from friction_walk.sim.world_config import load_world_config

    materials = load_materials()
    perception = perception or FrictionPerception(model or DEFAULT_MODEL, PerceptionParams(eta=eta))
    eta = perception.params.eta
    config = load_world_config()
    totals: dict[str, dict] = {k: {} for k in (*KINDS, *(f"overlap_{k}" for k in OVERLAP_KINDS))}
    out_scenes = []
    for scene in scenes:
        scenario = load_scenario(SCENARIO_DIR / scene.scenario)
        world = SimWorld.build(scenario, replace(config, texture_seed=texture_block("test", FUSED_SEED, scene.index)))
        try:
            clouds = head_scan_clouds(world, perception, config.camera.scaled(*camera_size))
        finally:
            world.close()
        params = head_scan_map_params(eta)
        views = []
        for cloud, origin in clouds:  # each view alone: its points averaged per voxel, no fusion
            m = FrictionMap(params, "map")
            m.add(cloud, origin)
            views.append(m.cloud())
        maps = {}
        for policy in ("nearest", "fuse"):
            m = FrictionMap(replace(params, policy=policy), "map")
            for cloud, origin in clouds:
                m.add(cloud, origin)
            maps[policy] = m.cloud()
        # voxels more than one view saw: where fusion decides
        view_keys = [voxel_keys(v.xyz.astype(np.float64), params.voxel_size) for v in views]
        keys, seen = np.unique(np.concatenate(view_keys), return_counts=True)
        shared = keys[seen > 1]
        record = {"name": scene.name, "scenario": scene.scenario,
                  "texture_seed": texture_block("test", FUSED_SEED, scene.index), "n_views": len(clouds)}
        evaluated = {"points": [(concatenate([c for c, _ in clouds], "map"), None)],
                     "views": [(v, None) for v in views], "nearest": [(maps["nearest"], None)],
                     "fused": [(maps["fuse"], None)],
                     "overlap_views": [(v, np.isin(k, shared)) for v, k in zip(views, view_keys)]}
        for kind in ("nearest", "fused"):
            c = maps["nearest" if kind == "nearest" else "fuse"]
            evaluated[f"overlap_{kind}"] = [(c, np.isin(voxel_keys(c.xyz.astype(np.float64), params.voxel_size),
                                                        shared))]
        for kind, parts in evaluated.items():
            counts: dict = {}
            for cloud, keep in parts:
                _add_counts(counts, ground_calibration(cloud, scenario, materials, keep=keep))
            _add_counts(totals[kind], counts)
            record[kind] = _summary(counts)
        record["planner"] = planner_readiness(maps["fuse"], scenario, materials)
        out_scenes.append(record)
    return {"eta": eta, "camera_size": list(camera_size), "input_size": list(perception.input_size),
            "texture_seed_base": FUSED_SEED, "ground_tolerance_m": GROUND_TOLERANCE, "scenes": out_scenes,
            **{kind: _summary(t) for kind, t in totals.items()}}


def fused_calibration_table(result: dict) -> str:
    """The figures of ``fused_map_calibration`` as text: per scene and material, the share of
    ground with Q <= true μ and (in brackets) with Q = 0, per cloud point, per view voxel, nearest
    view, fused; then the same on the voxels several views saw."""
    kinds = (*KINDS, *(f"overlap_{k}" for k in OVERLAP_KINDS))
    head = ["points", "views", "nearest", "fused", "ovl views", "ovl nearest", "ovl fused"]
    lines = [f"fused map calibration at eta {result['eta']} (camera {result['camera_size'][0]}x"
             f"{result['camera_size'][1]}, SegNet at {result['input_size'][0]}x{result['input_size'][1]}): "
             "share of ground with Q <= true friction (share with Q = 0); ovl = voxels several views saw",
             f"{'':28s} {'n fused':>8s} " + " ".join(f"{h:>13s}" for h in head)]
    for scene in [*result["scenes"], {"name": "all scenes", **{k: result[k] for k in kinds}}]:
        cells = [f"{scene[k]['fraction_below_true']:.3f} ({scene[k]['q_zero_traversable']:.3f})" for k in kinds]
        lines.append(f"{scene['name']:28s} {scene['fused']['n']:8d} " + " ".join(f"{c:>13s}" for c in cells)
                     + "  (Q = 0 on traversable ground)")
        for mat, f in scene["fused"]["per_material"].items():
            cells = [(f"{scene[k]['per_material'][mat]['fraction_below_true']:.3f} "
                      f"({scene[k]['per_material'][mat]['q_zero']:.3f})") if mat in scene[k]["per_material"]
                     else "-" for k in kinds]
            lines.append(f"  {mat:8s} true mu {f['true_friction']:.2f}  {f['n']:8d} "
                         + " ".join(f"{c:>13s}" for c in cells))
    lines.append("the planner on the fused map: start soles' zero-friction mass / Q (left, right); plan")
    for scene in result["scenes"]:
        r = scene.get("planner")
        if r is None:
            continue
        soles = ", ".join("-" if v["q"] is None else f"{v['zero_friction_mass']:.3f} / {v['q']:.2f}"
                          for v in r["start_soles"].values())
        unsafe = r.get("footsteps_on_zero_friction", [])
        plan = (f"found, {r['stances']} stances, {len(unsafe)} footsteps on zero-friction ground"
                if r["plan_found"] else f"refused: {r['reason']}")
        lines.append(f"  {scene['name']:28s} {soles}; {plan}")
    planned = [s["planner"] for s in result["scenes"] if s.get("planner") and s["planner"]["plan_found"]]
    unsafe = sum(1 for r in planned if r.get("footsteps_on_zero_friction"))
    lines.append(f"plans found on {len(planned)} of {len(result['scenes'])} scans, {unsafe} of them with footsteps on "
                 "zero-friction ground")
    return "\n".join(lines)
