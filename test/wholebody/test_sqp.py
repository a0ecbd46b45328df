"""The SQP on eq. (6): converges on a 5-stance plan with the constraints satisfied, keeps the COM in
the support polygons, the swing foot above d_safe, and steps over a 5 cm obstacle — a box, or the
same box as a triangle mesh on a meshed floor, with the same result."""

from __future__ import annotations

import numpy as np
import pytest

from friction_walk.wholebody.meshes import box_on_floor_mesh
from friction_walk.wholebody.pipeline import WholeBodyPlanner
from friction_walk.wholebody.plans import flat_scenario, straight_plan
from friction_walk.wholebody.schedule import build_schedule
from friction_walk.wholebody.sqp import solve_sqp

TOL = 1e-3


def test_converges_with_constraints_satisfied(five_stance_result):
    rep = five_stance_result.sqp
    assert rep.converged and rep.status == "converged", rep.summary()
    assert rep.max_violation < TOL
    assert rep.iterations <= 20 and rep.cost > 0 and rep.time_s > 0


def test_optimization_lowers_the_cost(planner, five_stance_plan, five_stance_result):
    """The optimized waypoints cost less than the IK initial guess."""
    from friction_walk.wholebody.initial_guess import initial_guess
    from friction_walk.wholebody.problem import WholeBodyProblem

    schedule = build_schedule(five_stance_plan)
    q0 = planner.standing_start(five_stance_plan)
    problem = WholeBodyProblem(planner.robot, schedule, planner.params, planner.collision_model(q0), (0,))
    guess = initial_guess(planner.robot, planner.ik, schedule, q0, planner.params.cost.pelvis_height,
                          planner.params.initial_guess)
    assert five_stance_result.sqp.cost < 0.9 * problem.linearize(guess, derivatives=False).cost


def test_com_stays_in_the_support_polygons(robot, planner, five_stance_plan, five_stance_result):
    schedule = build_schedule(five_stance_plan)
    margin = planner.params.constraints.com_margin
    for wp, q in zip(schedule.waypoints, five_stance_result.waypoints):
        assert wp.polygon.signed_distance(robot.com(q)[:2]) <= -margin + TOL
        for side, target in wp.contacts.items():  # and the feet are on their placements
            np.testing.assert_allclose(robot.frame_pose(q, f"{side}_sole"), target, atol=TOL)
        base = robot.base_pose(q)
        assert abs(np.arctan2(base[2, 1], base[2, 2])) < TOL  # waist roll


def test_swing_foot_keeps_d_safe_from_the_floor(planner, five_stance_plan, five_stance_result):
    schedule = build_schedule(five_stance_plan)
    coll = planner.collision_model(five_stance_result.waypoints[0])
    d_safe = planner.params.collision.d_safe
    swings = 0
    for t, (wp, q) in enumerate(zip(schedule.waypoints, five_stance_result.waypoints)):
        exempt = {f"{s}_foot" for s in wp.contacts}
        for side in schedule.swing_sides(t):
            swings += 1
            floor = [x.distance for x in coll.discrete(coll.state(q), exempt, 0.2) if x.link == f"{side}_foot"
                     and x.other == "floor"]
            assert floor and min(floor) >= d_safe - TOL
    assert swings == 4
    # in the dense stabilized motion a foot in the air never dips into the floor, and keeps d_safe
    # (less what interpolation between waypoints shaves off) while it travels
    res = five_stance_result
    for side in "lr":
        air = np.array([side not in c for c in res.contacts])
        assert _lowest_corner(res.soles[side][air]).min() > -1e-6
        seg = res.segment
        travel = air & (seg >= 0) & (seg < len(schedule) - 1)
        travel &= np.array([side in schedule.swing_sides(s) and side in schedule.swing_sides(min(s + 1, len(schedule) - 1))
                            for s in seg])
        assert travel.any()
        assert _lowest_corner(res.soles[side][travel]).min() > d_safe - 0.003


def _lowest_corner(soles: np.ndarray) -> np.ndarray:
    corners = np.array([[x, y, 0.0, 1.0] for x in (-0.12, 0.12) for y in (-0.065, 0.065)])
    return np.einsum("nab,kb->nka", soles, corners)[..., 2].min(axis=1)


@pytest.fixture(scope="module")
def obstacle_result(robot, params):
    plan = straight_plan(3, 0.17, first="r")  # right 0 -> 0.17, left 0 -> 0.34 (over the box), right -> 0.34
    box = {"center": [0.17, 0.1, 0.025], "size": [0.04, 0.2, 0.05]}  # 10 cm between the left footprints
    planner = WholeBodyPlanner(robot, params, flat_scenario(plan, [box]))
    return planner, plan, planner.plan(plan)


@pytest.fixture(scope="module")
def mesh_obstacle_result(robot, params):
    """The same plan and box as ``obstacle_result``, the box and the floor given as a triangle mesh."""
    plan = straight_plan(3, 0.17, first="r")
    planner = WholeBodyPlanner(robot, params, flat_scenario(plan))
    mesh = box_on_floor_mesh([0.17, 0.1, 0.025], [0.04, 0.2, 0.05], spacing=0.02)
    environment = planner.environment.with_meshes(mesh)
    return planner, plan, planner.plan(plan, environment=environment), environment


def _assert_clears(coll, schedule, res, d_safe, obstacle):
    states = [coll.state(q) for q in res.waypoints]
    checked = 0
    for t, wp in enumerate(schedule.waypoints):
        exempt = {f"{s}_foot" for s in wp.contacts}
        for x in coll.discrete(states[t], exempt, 0.1):
            if x.other == obstacle:
                assert x.distance >= d_safe - TOL, (t, x.link)
                checked += 1
        if t + 1 < len(schedule):
            exempt |= {f"{s}_foot" for s in schedule.waypoints[t + 1].contacts}
            for x in coll.swept(states[t], states[t + 1], exempt, 0.1, (t, t + 1)):
                if x.other == obstacle:
                    assert x.distance >= d_safe - TOL, (t, x.link)
                    checked += 1
    assert checked > 0
    # the left sole passes over the box top (5 cm) with its lowest corner, in the dense motion
    over = np.abs(res.soles["l"][:, 0, 3] - 0.17) < 0.14
    assert _lowest_corner(res.soles["l"][over]).min() > 0.05


def test_clears_a_5cm_obstacle_between_stances(obstacle_result):
    planner, plan, res = obstacle_result
    assert res.sqp.converged and res.sqp.max_violation < TOL
    _assert_clears(planner.collision_model(res.waypoints[0]), build_schedule(plan), res,
                   planner.params.collision.d_safe, "obstacle_0")


def test_clears_a_meshed_obstacle_as_it_clears_the_box(obstacle_result, mesh_obstacle_result):
    planner, plan, res, environment = mesh_obstacle_result
    assert res.sqp.converged and res.sqp.max_violation < TOL
    schedule = build_schedule(plan)
    coll = planner.collision_model(res.waypoints[0], environment, planner.region(schedule))
    assert coll.mesh_obstacles[0].pieces
    _assert_clears(coll, schedule, res, planner.params.collision.d_safe, "mesh")
    _, _, box = obstacle_result  # the same motion as against the box, to a few mm (measured 7 mm at most)
    np.testing.assert_allclose(res.waypoints, box.waypoints, atol=0.01)
    for side in "lr":
        np.testing.assert_allclose(res.soles[side][:, :3, 3], box.soles[side][:, :3, 3], atol=0.005)
    assert res.cost == pytest.approx(box.cost, rel=0.02)


def test_iteration_limit_is_reported(planner, five_stance_plan):
    from dataclasses import replace

    schedule = build_schedule(five_stance_plan)
    q0 = planner.standing_start(five_stance_plan)
    problem, _ = planner.optimize(schedule, q0)
    from friction_walk.wholebody.initial_guess import initial_guess

    guess = initial_guess(planner.robot, planner.ik, schedule, q0, planner.params.cost.pelvis_height,
                          planner.params.initial_guess)
    res = solve_sqp(problem, guess, replace(planner.params.sqp, max_iterations=1))
    assert res.report.iterations == 1 and res.report.status.startswith("max_iterations")


def test_both_qp_solvers_reach_the_same_optimum(planner, five_stance_plan):
    """PIQP (the default) and OSQP solve the same convexifications: both converge with the
    constraints satisfied, to costs within 1 % (OSQP stops each QP at 1e-3, PIQP at 1e-6), and
    PIQP needs a few interior-point iterations per QP where ADMM needs hundreds."""
    from dataclasses import replace

    schedule = build_schedule(five_stance_plan)
    q0 = planner.standing_start(five_stance_plan)
    problem, _ = planner.optimize(schedule, q0)
    from friction_walk.wholebody.initial_guess import initial_guess

    guess = initial_guess(planner.robot, planner.ik, schedule, q0, planner.params.cost.pelvis_height,
                          planner.params.initial_guess)
    reports = {name: solve_sqp(problem, guess, replace(planner.params.sqp, qp_solver=name)).report
               for name in ("piqp", "osqp")}
    for rep in reports.values():
        assert rep.converged and rep.max_violation < TOL, rep.summary()
    assert reports["piqp"].cost == pytest.approx(reports["osqp"].cost, rel=0.01)
    assert reports["piqp"].osqp_iterations < 40 * reports["piqp"].iterations < reports["osqp"].osqp_iterations
