"""The simulated world is physically honest: per-patch friction, standing, slipping, falling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from friction_walk.scenario import load_scenario, parse_scenario
from friction_walk.sim.bullet import pb
from friction_walk.sim.execution import Executor, ExecutionError, JointTrajectory
from friction_walk.sim.physics import GRAVITY
from friction_walk.sim.world import SimWorld, floor_cells

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
THREE_PATCHES = {
    "name": "three_patches",
    "floor": [{"material": "metal", "x": [-1, 3], "y": [-1.5, -0.5]},
              {"material": "wood", "x": [-1, 3], "y": [-0.5, 0.5]},
              {"material": "ceramic", "x": [-1, 3], "y": [0.5, 1.5]}],
    "true_friction": {"metal": 0.2, "wood": 0.84, "ceramic": 1.0},
    "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
    "goal": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
}


def test_overlapping_patches_become_disjoint_cells():
    s = load_scenario(SCENARIOS / "lab_cloth.yaml")
    cells = floor_cells(s)
    area = sum((c.x[1] - c.x[0]) * (c.y[1] - c.y[0]) for c in cells)
    assert area == pytest.approx(2.2 * 2.0)
    cloth = [c for c in cells if s.floor[c.patch].material == "cloth"]
    assert len(cloth) == 1 and cloth[0].x == (0.35, 0.75) and cloth[0].y == (-0.45, -0.05)


def test_box_pushed_at_2mps_slides_v2_over_2mug():
    world = SimWorld.build(parse_scenario(THREE_PATCHES), with_robot=False)
    c = world.client
    try:
        for y, mu in ((-1.0, 0.2), (0.0, 0.84), (1.0, 1.0)):
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.1, 0.1, 0.05], physicsClientId=c)
            box = pb.createMultiBody(2.0, shape, -1, [0.0, y, 0.05], physicsClientId=c)
            # friction of a pair is the product in Bullet: 1.0 on the box makes the floor's value the pair's
            pb.changeDynamics(box, -1, lateralFriction=1.0, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
            world.step(200)
            x0 = pb.getBasePositionAndOrientation(box, physicsClientId=c)[0][0]
            pb.resetBaseVelocity(box, [2.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=c)
            world.step(int(2.0 / (mu * GRAVITY) / 0.001) + 500)
            x1 = pb.getBasePositionAndOrientation(box, physicsClientId=c)[0][0]
            expected = 2.0 ** 2 / (2.0 * mu * GRAVITY)
            assert x1 - x0 == pytest.approx(expected, rel=0.05), f"mu={mu}"
            pb.removeBody(box, physicsClientId=c)
    finally:
        world.close()


def test_a_patch_with_its_own_friction_gets_it_in_the_physics():
    """A wet strip on the wood: its floor cells hold 0.3, the wood around it the file's 0.84."""
    data = {**THREE_PATCHES, "floor": THREE_PATCHES["floor"] + [{"material": "wood", "x": [0.5, 1.0], "y": [-0.5, 0.5],
                                                                "true_friction": 0.3}]}
    scenario = parse_scenario(data)
    world = SimWorld.build(scenario, with_robot=False)
    try:
        seen = set()
        for body in world.floor_bodies:
            (x, y, _), _ = pb.getBasePositionAndOrientation(body, physicsClientId=world.client)
            mu = pb.getDynamicsInfo(body, -1, physicsClientId=world.client)[1]
            assert mu == pytest.approx(float(scenario.friction_at(x, y))), (x, y)
            seen.add(round(mu, 3))
        assert {0.2, 0.3, 0.84, 1.0} <= seen
    finally:
        world.close()


def _hold(world, seconds):
    q = world.q_start[7:]
    return JointTrajectory(np.array([0.0, seconds]), tuple(world.robot.joint_names), np.stack([q, q]))


STANDS = [  # (scenario, left foot, right foot, material under both feet)
    ("lab_wood_ceramic.yaml", (0.2, 0.55, 0.0), (0.2, 0.35, 0.0), 13),
    ("lab_wood_ceramic.yaml", (0.2, -0.35, 0.0), (0.2, -0.55, 0.0), 8),
    ("lab_cloth.yaml", (0.55, -0.15, 0.0), (0.55, -0.35, 0.0), 9),
    ("lab_cloth.yaml", (0.0, 0.1, 0.0), (0.0, -0.1, 0.0), -2),  # the start stance: wood + ceramic
]


@pytest.mark.parametrize("name, left, right, material", STANDS)
def test_standing_still_10_s_on_every_lab_patch(name, left, right, material):
    import yaml

    data = yaml.safe_load((SCENARIOS / name).read_text())
    data["start"] = {"left": list(left), "right": list(right)}
    world = SimWorld.build(parse_scenario(data))
    try:
        report = Executor(world).run(_hold(world, 10.0))
    finally:
        world.close()
    assert not report.fell, report.fall_reason
    assert report.max_slip < 1e-3
    for foot in report.feet.values():
        assert foot.in_contact[1:].all()  # contacts exist from the first physics step on
        if material >= 0:
            assert (foot.material == material).all()
    total = report.feet["l"].normal_force[-1] + report.feet["r"].normal_force[-1]
    assert total == pytest.approx(world.robot.mass * GRAVITY, rel=0.02)


@pytest.mark.parametrize("mu, slips", [(0.1, True), (1.0, False)])
def test_foot_pushed_sideways_slips_only_when_the_force_exceeds_mu_n(mu, slips):
    data = {**THREE_PATCHES, "floor": [{"material": "marble", "x": [-1, 1], "y": [-1, 1]}],
            "true_friction": {"marble": mu}}
    world = SimWorld.build(parse_scenario(data))
    foot = world.body.link_index["r_foot"]
    body = world.body.body
    push = 2.5 * 0.1 * world.robot.mass * GRAVITY / 2.0  # 2.5 x (0.1 x the foot's normal force) [N]

    def shove(t):
        if 1.0 <= t <= 2.0:
            pb.applyExternalForce(body, foot, [0.0, -push, 0.0], [0.0, 0.0, 0.0], pb.LINK_FRAME,
                                  physicsClientId=world.client)
    try:
        report = Executor(world).run(_hold(world, 2.5), stop_on_fall=False, on_step=shove)
    finally:
        world.close()
    right = report.feet["r"]
    if slips:
        assert right.max_slip > 0.01
        during = (report.times > 1.2) & (report.times < 1.9) & right.in_contact
        assert np.nanmax(right.rcof[during]) == pytest.approx(mu, rel=0.15)  # friction saturates at mu
    else:
        assert right.max_slip < 1e-3


def test_fall_is_detected():
    world = SimWorld.build(parse_scenario(THREE_PATCHES))
    names = tuple(world.robot.joint_names)
    q = world.q_start[7:].copy()
    bent = q.copy()
    for side in "lr":
        bent[names.index(f"{side}_hip_pitch")] = -1.6  # fold forward: the robot falls on its face
    try:
        report = Executor(world).run(JointTrajectory(np.array([0.0, 0.3]), names, np.stack([q, bent])), settle=3.0)
    finally:
        world.close()
    assert report.fell and report.fall_reason


def test_bad_trajectories_are_rejected():
    with pytest.raises(ExecutionError, match="increase strictly"):
        JointTrajectory(np.array([0.0, 0.0]), ("l_knee_pitch",), np.zeros((2, 1)))
    with pytest.raises(ExecutionError, match="NaN"):
        JointTrajectory(np.array([0.0, 1.0]), ("l_knee_pitch",), np.array([[0.0], [np.nan]]))
    world = SimWorld.build(parse_scenario(THREE_PATCHES))
    try:
        with pytest.raises(ExecutionError, match="lacks"):
            Executor(world).run(JointTrajectory(np.array([0.0, 1.0]), ("l_wrist",), np.zeros((2, 1))))
    finally:
        world.close()


def test_a_change_appears_at_its_time_with_its_friction_and_looks():
    """A towel dropped on the tiles at 0.05 s and a box at 0.1 s (DESIGN.md section 6 changes):
    before, the camera sees ceramic there and nothing stands on it; after, a cloth slab with
    cloth's physics μ and labels, and the box, and the world's scenario says cloth."""
    data = {**parse_scenario_data("lab_wood_ceramic.yaml"),
            "changes": [{"at_s": 0.05, "floor": [{"material": "cloth", "x": [0.4, 0.8], "y": [-0.35, -0.05]}]},
                        {"at_s": 0.1, "obstacles": [{"center": [1.2, 0.5, 0.1], "size": [0.2, 0.2, 0.2]}]}]}
    scenario = parse_scenario(data)
    world = SimWorld.build(scenario)
    cloth = 9
    try:
        def cloth_pixels():
            return int(np.sum(world.label_image(world.render_camera("left").segmentation) == cloth))

        assert cloth_pixels() == 0 and world.scenario.material_at(0.6, -0.2) != cloth
        bodies, boxes = len(world.floor_bodies), len(world.obstacle_bodies)
        world.step(int(0.06 / world.robot_config.simulation.time_step) + 1)
        assert world.changes_applied == 1 and len(world.floor_bodies) == bodies + 1
        assert world.scenario.material_at(0.6, -0.2) == cloth and len(world.scenario.changes) == 1
        towel = next(b for b, m in world.floor_bodies.items() if m == cloth)
        assert pb.getDynamicsInfo(towel, -1, physicsClientId=world.client)[1] == pytest.approx(
            scenario.physics_friction("cloth"))
        assert cloth_pixels() > 500
        assert len(world.obstacle_bodies) == boxes
        world.step(int(0.05 / world.robot_config.simulation.time_step) + 1)
        assert len(world.obstacle_bodies) == boxes + 1 and not world.scenario.changes
    finally:
        world.close()


def parse_scenario_data(name: str) -> dict:
    import yaml

    return yaml.safe_load((SCENARIOS / name).read_text())
