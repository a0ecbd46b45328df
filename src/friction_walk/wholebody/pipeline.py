"""Whole-body planning end to end: footstep plan → optimization → interpolation → stabilization →
a dense joint trajectory with its ZMP, cost and RCOF (paper IV-B and IV-C).

``WholeBodyPlanner(...).plan(footstep_plan)`` is the one entry point the command line, the ROS node
and the oracle builder share. The first waypoint is the robot's current posture (``q_start``,
default the standing posture on the plan's first stance), held fixed by the optimizer, so the
trajectory starts where the robot is.

The collision environment is the planner's (the floor and the scenario's obstacles), or the
``environment`` a call passes (the ROS node adds the latest ``/friction/mesh``); meshes are cropped
to the plan's stances (wholebody/mesh_obstacles.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from friction_walk.config import load_robot_config
from friction_walk.errors import FrictionWalkError
from friction_walk.model.dimensions import sole_torsion_lever
from friction_walk.model.leg_ik import LegIK
from friction_walk.model.posture import standing_configuration
from friction_walk.model.robot import RobotModel
from friction_walk.planning.footsteps import FootstepPlan
from friction_walk.scenario import Scenario
from friction_walk.sim.execution import JointTrajectory
from friction_walk.wholebody.collision import CollisionModel
from friction_walk.wholebody.environment import Environment, Region
from friction_walk.wholebody.evaluation import evaluate
from friction_walk.wholebody.initial_guess import initial_guess
from friction_walk.wholebody.interpolation import (Samples, contact_sides, interpolate, interpolate_values,
                                                   nearest_sample, sample_times, slerp)
from friction_walk.wholebody.kinematics import quaternion_matrices, rotation_quaternions
from friction_walk.wholebody.params import WholeBodyParams, load_wholebody_params
from friction_walk.wholebody.problem import WholeBodyProblem
from friction_walk.wholebody.schedule import Schedule, build_schedule
from friction_walk.wholebody.sqp import SQPReport, solve_sqp
from friction_walk.wholebody.gaze import Gaze
from friction_walk.wholebody.zmp import RunningWaist, StabilizationResult, Stabilizer

SIDES = ("l", "r")
#: [m] how far q_start's soles may be from the plan's first stance
START_TOLERANCE = 0.01


class WholeBodyError(FrictionWalkError):
    """A footstep plan the whole-body planner cannot turn into a trajectory."""


@dataclass(frozen=True)
class WholeBodyResult:
    """A dense, stabilized whole-body trajectory and how it was made."""

    times: np.ndarray  # (N,) [s] from the start of the trajectory (padding included)
    q: np.ndarray  # (N, nq) configurations (Pinocchio layout)
    trajectory: JointTrajectory  # joints only, for the simulator / the ROS message
    waypoints: np.ndarray  # (T, nq) optimized waypoints
    waypoint_times: np.ndarray  # (T,) [s] on the same clock as ``times``
    zmp_reference: np.ndarray  # (N, 2) [m]
    zmp: np.ndarray  # (N, 2) [m] multibody ZMP of ``q``
    com: np.ndarray  # (N, 3) [m]
    contacts: tuple[tuple[str, ...], ...]  # feet down at each sample
    segment: np.ndarray  # (N,) int: sample between waypoints segment and segment + 1 (-1, T-1: padding)
    soles: dict[str, np.ndarray]  # per side, (N, 4, 4) sole poses of ``q``
    sqp: SQPReport
    stabilization_errors: tuple[float, ...]  # [m] max ZMP error per iteration
    stabilized: bool  # the ZMP error reached the tolerance
    cost: float  # f_cost = ∫ ‖τ_static‖² dt [N²·m²·s]
    rcof: float  # f_RCOF (dimensionless)
    rcof_per_side: dict[str, float]
    torque_sq: np.ndarray  # (N,) ‖τ_static‖² per sample [N²·m²]
    rcof_samples: np.ndarray  # (N,) max friction demand (evaluation.friction_demand) over the feet down
    timings_s: dict[str, float] = field(default_factory=dict)  # per stage

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def stance_window(self, k: int) -> tuple[float, float]:
        """(f_cost, f_RCOF) of the part of the trajectory that stance ``k`` of the plan stands for:
        from its first waypoint to the next stance's (the time its timing p = (Δt, Δt') spans), the
        cost integrated over it by the trapezoid rule, f_RCOF the largest demand strictly inside it:
        the sample on a waypoint between two stances is a blend of both stances' accelerations (a
        finite difference across the waypoint), so a slow stance next to a fast one would read the
        fast one's demand there. The oracle tables are filled from these."""
        wt = self.waypoint_times
        if not 0 <= k < len(wt) // 2 - 1:
            raise WholeBodyError(f"stance {k} has no following stance in a plan of {len(wt) // 2}")
        inside = (self.times >= wt[2 * k] - 1e-9) & (self.times <= wt[2 * k + 2] + 1e-9)
        t = self.times[inside]
        return float(np.trapezoid(self.torque_sq[inside], t)), self.stance_rcof(k)

    def stance_rcof(self, k: int) -> float:
        """f_RCOF strictly inside the time stance ``k`` stands for (see ``stance_window``); the last
        stance's runs to the trajectory's end."""
        wt = self.waypoint_times
        if not 0 <= k < len(wt) // 2:
            raise WholeBodyError(f"stance {k} is not in a plan of {len(wt) // 2}")
        end = wt[2 * k + 2] - 1e-9 if 2 * k + 2 < len(wt) else np.inf
        interior = (self.times > wt[2 * k] + 1e-9) & (self.times < end)
        return float(self.rcof_samples[interior].max()) if interior.any() else 0.0

    def summary(self) -> dict:
        return {"duration_s": self.duration, "cost": self.cost, "rcof": self.rcof,
                "sqp_iterations": self.sqp.iterations, "sqp_status": self.sqp.status,
                "max_violation": self.sqp.max_violation,
                "zmp_errors_m": list(self.stabilization_errors), "timings_s": dict(self.timings_s)}


@dataclass(frozen=True)
class DenseMotion:
    """Interpolated waypoints before stabilization."""

    samples: Samples
    q: np.ndarray  # (N, nq)
    contacts: list[tuple[str, ...]]  # feet down per sample
    soles: dict[str, np.ndarray]  # per side (N, 4, 4) targets: placements while down, interpolated in the air
    zmp_reference: np.ndarray  # (N, 2) the interpolated COM xy of the waypoints


class WholeBodyPlanner:
    """Plans whole-body trajectories for one robot in one environment."""

    def __init__(self, robot: RobotModel | None = None, params: WholeBodyParams | None = None,
                 scenario: Scenario | None = None, collision: bool = True) -> None:
        self.robot = robot or RobotModel()
        self.params = params or load_wholebody_params()
        self.scenario = scenario
        #: the default collision environment: the floor and the scenario's obstacles
        self.environment = Environment.from_scenario(scenario, self.params.collision.floor_thickness)
        self.ik = LegIK(self.robot)
        self.stabilizer = Stabilizer(self.robot, self.ik)
        self.gaze = Gaze(self.robot, self.params.gaze) if self.params.gaze.enabled else None
        self.standing = load_robot_config().standing
        self._collision = collision
        self._collision_model: CollisionModel | None = None

    def standing_start(self, plan: FootstepPlan) -> np.ndarray:
        """The standing posture on the plan's first stance (as SimWorld places the robot)."""
        first = plan.stances[0]
        return standing_configuration(self.ik, self.standing, tuple(first.left.as_list()), tuple(first.right.as_list()))

    def collision_model(self, q_ref: np.ndarray, environment: Environment | None = None,
                        region: Region | None = None) -> CollisionModel | None:
        """The robot against ``environment`` (default the planner's), its meshes cropped to ``region``."""
        if not self._collision:
            return None
        if self._collision_model is None:
            self._collision_model = CollisionModel(self.robot, self.environment, self.params.collision, q_ref)
        if environment is None or environment is self.environment:
            return self._collision_model
        return self._collision_model.with_environment(environment, region)

    def region(self, schedule: Schedule) -> Region:
        """Where the robot can be during ``schedule``: its soles' bounding box grown by ``mesh_margin``."""
        c = self.params.collision
        xy = [pose[:2, 3] for wp in schedule.waypoints for pose in (*wp.contacts.values(), *wp.swing.values())]
        return Region.around(np.array(xy), c.mesh_margin, c.mesh_max_height)

    def optimize(self, schedule: Schedule, q_start: np.ndarray, environment: Environment | None = None):
        """Initial guess and SQP against ``environment`` (default the planner's); returns (problem, SQPResult)."""
        p = self.params
        collision = self.collision_model(q_start, environment, self.region(schedule))
        problem = WholeBodyProblem(self.robot, schedule, p, collision, fixed_waypoints=(0,))
        Q0 = initial_guess(self.robot, self.ik, schedule, q_start, p.cost.pelvis_height, p.initial_guess)
        return problem, solve_sqp(problem, Q0, p.sqp)

    def interpolate(self, schedule: Schedule, waypoints: np.ndarray, replan: bool = False) -> DenseMotion:
        """The waypoints sampled densely (Hermite), with the feet's targets, the head looking at the
        steps ahead (wholebody/gaze.py; for a ``replan``, from its first waypoint on: what comes
        before it is not executed) and the reference ZMP."""
        s = self.params.stabilization
        samples = sample_times(schedule, s.sample_rate, s.pad_start, s.pad_end)
        Q = interpolate(waypoints, samples)
        contacts = contact_sides(schedule, samples)
        soles = self._sole_targets(schedule, samples, Q, waypoints, contacts)
        if self.gaze is not None:
            Q[:, self.gaze.q_index] = self.gaze.neck_trajectory(
                Q, samples.times, contacts, soles, start=waypoints[0][self.gaze.q_index],
                hold_until=float(samples.waypoint_times[0]) if replan else -np.inf)
        zmp_ref = interpolate_values(np.array([self.robot.com(q)[:2] for q in waypoints]), samples)
        return DenseMotion(samples, Q, contacts, soles, zmp_ref)

    def stabilize(self, motion: DenseMotion, running: RunningWaist | None = None) -> StabilizationResult:
        """``motion`` stabilized; with ``running``, continued from that waist state at its first
        waypoint (a replan taking over from a walking robot), not from rest."""
        s = self.params.stabilization
        seam = nearest_sample(motion.samples.times, motion.samples.waypoint_times[0])
        return self.stabilizer.stabilize(motion.q, motion.soles, motion.zmp_reference, motion.samples.dt,
                                         s.zmp_tolerance, s.max_iterations, s.gain, running, seam)

    def plan(self, plan: FootstepPlan, q_start: np.ndarray | None = None,
             environment: Environment | None = None, running: RunningWaist | None = None) -> WholeBodyResult:
        """The stabilized trajectory of ``plan`` from ``q_start`` (default: standing on its first stance),
        collision-free in ``environment`` (default: the planner's floor and obstacles). ``running``: the
        waist's state at ``q_start`` when the robot walks there (a replan; default at rest).

        Check ``result.sqp.converged`` and ``result.stabilized``: a result is returned either way, so
        that callers (the oracle) can record how far off it is."""
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        schedule = build_schedule(plan)
        q_start = self.standing_start(plan) if q_start is None else np.asarray(q_start, dtype=float)
        self._check_start(schedule, q_start)
        _, sqp = self.optimize(schedule, q_start, environment)
        timings["optimization"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        motion = self.interpolate(schedule, sqp.Q, replan=running is not None)
        timings["interpolation"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        stab = self.stabilize(motion, running)
        timings["stabilization"] = time.perf_counter() - t2
        t3 = time.perf_counter()
        kin = self.stabilizer.kin
        poses = kin.joint_poses(stab.Q)
        sole_poses = {side: kin.frame_poses(poses, f"{side}_sole") for side in SIDES}
        samples, contacts = motion.samples, motion.contacts
        costs = evaluate(kin, poses, stab.dynamics, sole_poses, contacts, samples.dt, self.params.cost.moment_length,
                         sole_torsion_lever(self.params.cost.sole_pressure))
        timings["evaluation"] = time.perf_counter() - t3
        traj = JointTrajectory(samples.times, tuple(self.robot.joint_names), stab.Q[:, 7:])
        return WholeBodyResult(samples.times, stab.Q, traj, sqp.Q, samples.waypoint_times, stab.zmp_reference,
                               stab.dynamics.zmp, stab.dynamics.com, tuple(contacts), samples.segment, sole_poses,
                               sqp.report, stab.errors, stab.converged, costs.f_cost, costs.rcof, costs.rcof_per_side,
                               costs.torque_sq, costs.ratio, timings)

    def _check_start(self, schedule: Schedule, q_start: np.ndarray) -> None:
        for side, target in schedule.waypoints[0].contacts.items():
            err = np.linalg.norm(self.robot.frame_pose(q_start, f"{side}_sole")[:3, 3] - target[:3, 3])
            if err > START_TOLERANCE:
                raise WholeBodyError(f"the robot's {side} sole is {err:.3f} m from the plan's first stance; "
                                     "plan from the stance the robot stands on")

    def _sole_targets(self, schedule: Schedule, samples: Samples, Q: np.ndarray, waypoints: np.ndarray,
                      contacts: list[tuple[str, ...]]) -> dict[str, np.ndarray]:
        """Per side (N, 4, 4): the planned placement while down; while in the air, the sole pose of the
        waypoints interpolated in Cartesian space (position by the Hermite profile, orientation by
        slerp), so the foot moves inside the swept volume the optimizer checked — joint-space
        interpolation of a long swing sags several cm below it."""
        kin = self.stabilizer.kin
        wp_poses = kin.joint_poses(waypoints)
        a = np.clip(samples.segment, 0, len(waypoints) - 1)
        b = np.where(samples.segment < 0, 0, np.clip(samples.segment + 1, 0, len(waypoints) - 1))
        h = samples.h
        soles = {}
        for side in SIDES:
            w = kin.frame_poses(wp_poses, f"{side}_sole")
            out = np.zeros((len(Q), 4, 4))
            out[:, 3, 3] = 1.0
            out[:, :3, 3] = w[a, :3, 3] + h[:, None] * (w[b, :3, 3] - w[a, :3, 3])
            quat = slerp(rotation_quaternions(w[a, :3, :3]), rotation_quaternions(w[b, :3, :3]), h)
            out[:, :3, :3] = quaternion_matrices(quat)
            soles[side] = out
        wps = schedule.waypoints
        for i, (seg, down) in enumerate(zip(samples.segment, contacts)):
            wp = wps[min(max(seg, 0), len(wps) - 1)]
            for side in down:
                soles[side][i] = wp.contacts[side]
        return soles
