"""Footstep planning for a scenario file: its friction cloud, the oracle, the planner, one call.

Shared by ``friction_walk plan``, ``run-scenario`` and the tests, so all plan the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

from friction_walk.cloud import FrictionCloud
from friction_walk.config import load_robot_config
from friction_walk.errors import FrictionWalkError
from friction_walk.materials import MaterialTable
from friction_walk.model.dimensions import sole_size
from friction_walk.model.robot import RobotModel
from friction_walk.planning.config import PlannerConfig, load_planner_config
from friction_walk.planning.footsteps import FootstepPlan
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.oracle import Oracle, PhysicalModelOracle
from friction_walk.planning.oracle_tables import OracleTables, TableOracle
from friction_walk.planning.planner import FootstepPlanner
from friction_walk.planning.terrain import FrictionCapSource
from friction_walk.scenario import Scenario

PLANNERS = ("friction", "blind")


@dataclass(frozen=True)
class ScenarioPlan:
    cloud: FrictionCloud
    plan: FootstepPlan
    planner: FootstepPlanner


def default_oracle(robot: RobotModel | None = None, config: PlannerConfig | None = None) -> Oracle:
    """The oracle config/planner.yaml names (``oracle.kind``): the physical model or the tables."""
    config = config or load_planner_config()
    if config.oracle_kind == "tables":
        reach = config.stance.reach  # a swing lifts off where the stance sole's last step left it
        return TableOracle(OracleTables.load(config.oracle_tables), swing_from=(-reach.x[1], -reach.x[0]),
                           rcof_margin=config.oracle_rcof_margin, swing_yaw_from=(-reach.yaw[1], -reach.yaw[0]))
    return PhysicalModelOracle(robot or RobotModel(), load_robot_config().standing, config.oracle)


def plan_on_cloud(cloud: FrictionCloud, scenario: Scenario, planner: str = "friction",
                  config: PlannerConfig | None = None, oracle: Oracle | None = None,
                  from_camera: bool = False, materials: MaterialTable | None = None,
                  caps: FrictionCapSource | None = None, lift_first: str | None = None,
                  stood_friction: tuple[float, float] | None = None) -> ScenarioPlan:
    """Plan the scenario's start -> goal on ``cloud``; ``from_camera``: the cloud is what the
    robot's camera saw (the ground its body hides around the start stance is assumed);
    ``materials``: the friction p.d.f.s the planner believes (default config/materials.yaml);
    ``caps``: what experience says of places (a friction memory's caps on friction); ``lift_first``:
    the sole the first step lifts, ``stood_friction``: a standing robot's Q under its start soles as
    its last plan read it (FootstepPlanner.plan)."""
    if planner not in PLANNERS:
        raise FrictionWalkError(f"unknown planner {planner!r}; choose one of {', '.join(PLANNERS)}")
    config = config or load_planner_config()
    fp = FootstepPlanner(cloud, oracle or default_oracle(config=config), config, sole_size(), blind=planner == "blind",
                         fill_start=from_camera, materials=materials, caps=caps)
    return ScenarioPlan(cloud, fp.plan(scenario.start, scenario.goal, lift_first=lift_first,
                                       stood_friction=stood_friction), fp)


def warm_up(oracle: Oracle, config: PlannerConfig | None = None) -> float:
    """Plan a tiny scene (0.3 m on wood, a low box beside it) and throw the plan away: the compiled
    kernels of the terrain, the step geometry, the oracle and the heuristics load from numba's cache
    on first use (about a second), and the oracle computes its movement bound. A node calls this at
    start-up so that its first real plan is as fast as the later ones. Returns the seconds spent."""
    import time

    from friction_walk.scenario import parse_scenario
    t0 = time.perf_counter()
    scene = parse_scenario({"name": "warm_up", "floor": [{"material": "wood", "x": [-0.3, 0.6], "y": [-0.35, 0.35]}],
                            "obstacles": [{"center": [0.15, -0.32, 0.05], "size": [0.05, 0.05, 0.1]}],
                            "start": {"left": [0.0, 0.1, 0.0], "right": [0.0, -0.1, 0.0]},
                            "goal": {"left": [0.3, 0.1, 0.0], "right": [0.3, -0.1, 0.0]}})
    plan_scenario(scene, config=config, oracle=oracle)
    return time.perf_counter() - t0


def plan_scenario(scenario: Scenario, planner: str = "friction", config: PlannerConfig | None = None,
                  oracle: Oracle | None = None, materials: MaterialTable | None = None) -> ScenarioPlan:
    """Plan on the scenario's ground-truth friction cloud (perfect perception), the materials'
    p.d.f.s those of ``materials`` (default config/materials.yaml)."""
    config = config or load_planner_config()
    cloud = ground_truth_cloud(scenario, config.cloud_spacing, config.eta, materials)
    return plan_on_cloud(cloud, scenario, planner, config, oracle, materials=materials)
