"""Signed distances with coal: gradients match finite differences (discrete and swept), feet in
contact are exempt from the floor, adjacent links are never paired; a meshed box gives the box's
distances, and a mesh's floor is no collision for the feet on it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from friction_walk.config import load_robot_config
from friction_walk.model.posture import planar_pose, standing_configuration
from friction_walk.scenario import Obstacle
from friction_walk.wholebody.collision import CollisionModel, _pair_gaps, _tf
from friction_walk.wholebody.environment import Environment, TriangleMesh
from friction_walk.wholebody.meshes import box_on_floor_mesh, grid_patch
from friction_walk.wholebody.params import CollisionParams

EPS = 1e-6


class _WithBox:
    obstacles = (Obstacle((0.22, 0.1, 0.025), (0.05, 0.3, 0.05)),)


@pytest.fixture(scope="module")
def q_stand(leg_ik):
    return standing_configuration(leg_ik, load_robot_config().standing)


@pytest.fixture(scope="module")
def model(robot, q_stand):
    return CollisionModel.from_scenario(robot, _WithBox, CollisionParams(), q_stand)


def _lifted(robot, leg_ik, q_stand, x, z, yaw, rng):
    q = leg_ik.solve(robot.base_pose(q_stand), {"l": planar_pose(x, 0.1, yaw, z), "r": planar_pose(0, -0.1, 0)}, q_stand)
    return pin.integrate(robot.model, q, rng.normal(0.0, 0.02, robot.nv))


def _by_key(terms):
    return {(t.link, t.other): t for t in terms}


def test_discrete_gradients_match_finite_differences(robot, leg_ik, q_stand, model, rng):
    q = _lifted(robot, leg_ik, q_stand, 0.15, 0.02, 0.1, rng)
    terms = model.discrete(model.state(q), {"r_foot"}, 0.15)
    kinds = {t.other for t in terms}
    assert {"floor", "obstacle_0", "r_foot"} <= kinds | {t.link for t in terms}
    for key, term in _by_key(terms).items():
        def dist(x):
            return _by_key(model.discrete(model.state(x), {"r_foot"}, 1.0, gradients=False))[key].distance
        fd = np.array([(dist(pin.integrate(robot.model, q, e)) - dist(pin.integrate(robot.model, q, -e))) / (2 * EPS)
                       for e in EPS * np.eye(robot.nv)])
        np.testing.assert_allclose(term.gradients[0], fd, atol=1e-4, err_msg=str(key))


def test_swept_gradients_match_finite_differences(robot, leg_ik, q_stand, model, rng):
    qa = _lifted(robot, leg_ik, q_stand, 0.05, 0.03, 0.1, rng)
    qb = _lifted(robot, leg_ik, q_stand, 0.30, 0.04, -0.1, rng)
    terms = model.swept(model.state(qa), model.state(qb), {"r_foot"}, 0.15, (0, 1))
    assert ("l_foot", "obstacle_0") in _by_key(terms)
    for key, term in _by_key(terms).items():
        def dist(a, b):
            return _by_key(model.swept(model.state(a), model.state(b), {"r_foot"}, 1.0, gradients=False))[key].distance
        for k, (q, other) in enumerate(((qa, qb), (qb, qa))):
            def f(x):
                return dist(x, other) if k == 0 else dist(other, x)
            fd = np.array([(f(pin.integrate(robot.model, q, e)) - f(pin.integrate(robot.model, q, -e))) / (2 * EPS)
                           for e in EPS * np.eye(robot.nv)])
            np.testing.assert_allclose(term.gradients[k], fd, atol=1e-5, err_msg=f"{key} waypoint {k}")


def test_swept_volume_sees_an_obstacle_the_waypoints_miss(robot, leg_ik, q_stand, model):
    """Both waypoints clear the box; the hull between them goes through it."""
    pelvis = robot.base_pose(q_stand)
    pelvis[0, 3] = 0.2
    qa, qb = (leg_ik.solve(pelvis, {"l": planar_pose(x, 0.1, 0, 0.03), "r": planar_pose(0.2, -0.1, 0)}, q_stand)
              for x in (0.0, 0.40))
    discrete = [t.distance for q in (qa, qb) for t in model.discrete(model.state(q), {"r_foot"}, 0.05)
                if t.link == "l_foot" and t.other == "obstacle_0"]
    assert all(d > 0.02 for d in discrete)
    swept = _by_key(model.swept(model.state(qa), model.state(qb), {"r_foot"}, 0.05))
    assert swept[("l_foot", "obstacle_0")].distance < 0


def test_feet_in_contact_are_exempt_from_the_floor(model, q_stand):
    state = model.state(q_stand)
    floor = [t for t in model.discrete(state, {"l_foot", "r_foot"}, 0.02) if t.other == "floor"]
    assert floor == []
    floor = [t.link for t in model.discrete(state, {"r_foot"}, 0.02) if t.other == "floor"]
    assert floor == ["l_foot"]


def test_adjacent_links_are_never_paired(model):
    names = {(model.names[i], model.names[k]) for i, k in model.pairs}
    assert ("l_thigh", "l_shank") not in names and ("base_link", "l_thigh") not in names
    assert ("l_foot", "r_foot") in names


# -- a mesh environment -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def mesh_model(model):
    """The same box as ``model``'s obstacle, as a floor-and-box triangle mesh."""
    ob = _WithBox.obstacles[0]
    mesh = box_on_floor_mesh(ob.center, ob.size, spacing=0.02)
    return model.with_environment(Environment.floor(CollisionParams().floor_thickness).with_meshes(mesh))


def _lifted_states(robot, leg_ik, q_stand, model, rng, n):
    for _ in range(n):
        x, z, yaw = rng.uniform(0.05, 0.3), rng.uniform(0.0, 0.08), rng.uniform(-0.3, 0.3)
        yield model.state(_lifted(robot, leg_ik, q_stand, x, z, yaw, rng))


def test_a_meshed_box_gives_the_box_distances(robot, leg_ik, q_stand, model, mesh_model, rng):
    """Discrete and swept: apart, the mesh's distance is the box's; penetrating, the deepest piece's
    penetration, a little less than the box's where the link could leave that piece sideways."""
    states = list(_lifted_states(robot, leg_ik, q_stand, model, rng, 24))
    seen = []
    for a, b in zip(states, states[1:]):
        pairs = (("discrete", model.discrete(a, {"r_foot"}, 0.1), mesh_model.discrete(a, {"r_foot"}, 0.1)),
                 ("swept", model.swept(a, b, {"r_foot"}, 0.1), mesh_model.swept(a, b, {"r_foot"}, 0.1)))
        for kind, box, mesh in pairs:
            box = {t.link: t.distance for t in box if t.other == "obstacle_0"}
            mesh = {t.link: t.distance for t in mesh if t.other == "mesh"}
            assert box.keys() == mesh.keys(), kind
            for link, d in box.items():
                if d >= 0:
                    assert mesh[link] == pytest.approx(d, abs=1e-6), (kind, link)
                else:
                    assert d - 1e-6 <= mesh[link] < min(0.0, d + 0.004), (kind, link, d)
            seen += list(box.values())
    assert min(seen) < -0.01 and max(seen) > 0.02  # penetrations and clearances were compared


def test_a_mesh_is_one_object(robot, leg_ik, q_stand, mesh_model, rng):
    """A link gets one term per mesh, however many pieces are near it."""
    assert len(mesh_model.mesh_obstacles[0].pieces) > 1
    for state in _lifted_states(robot, leg_ik, q_stand, mesh_model, rng, 8):
        links = [t.link for t in mesh_model.discrete(state, {"r_foot"}, 0.2) if t.other == "mesh"]
        assert len(links) == len(set(links))


def test_mesh_gradients_match_finite_differences(robot, leg_ik, q_stand, mesh_model, rng):
    q = _lifted(robot, leg_ik, q_stand, 0.15, 0.02, 0.1, rng)
    terms = [t for t in mesh_model.discrete(mesh_model.state(q), {"r_foot"}, 0.15) if t.other == "mesh"]
    assert terms
    for term in terms:
        def dist(x):
            return _by_key(mesh_model.discrete(mesh_model.state(x), {"r_foot"}, 1.0, gradients=False))[
                (term.link, "mesh")].distance
        fd = np.array([(dist(pin.integrate(robot.model, q, e)) - dist(pin.integrate(robot.model, q, -e))) / (2 * EPS)
                       for e in EPS * np.eye(robot.nv)])
        np.testing.assert_allclose(term.gradients[0], fd, atol=1e-4, err_msg=term.link)


def test_feet_standing_on_a_mesh_floor_are_not_in_collision(robot, model, q_stand):
    """The mesh's ground is the floor's: no mesh term for a foot on it, in contact or not."""
    v, t = grid_patch([-0.5, -0.6, 0.0], [1.5, 0.0, 0.0], [0.0, 1.2, 0.0], 0.01)
    floor_only = model.with_environment(Environment.floor(0.1).with_meshes(TriangleMesh(v, t)))
    assert floor_only.mesh_obstacles[0].pieces == ()
    state = floor_only.state(q_stand)
    assert [x for x in floor_only.discrete(state, {"l_foot", "r_foot"}, 0.05) if x.other in ("mesh", "floor")] == []
    assert {x.link for x in floor_only.discrete(state, set(), 0.05) if x.other != "mesh"} >= {"l_foot", "r_foot"}


def test_the_broad_phase_bounds_never_exceed_the_distances(robot, leg_ik, q_stand, model, rng):
    """The axis gaps that cull link-object and link-link checks before coal runs are lower bounds of
    coal's signed distances, so culling at the threshold drops no term (random postures near the
    floor and the box, both feet lifted in turn)."""
    checked = 0
    for trial in range(12):
        q = _lifted(robot, leg_ik, q_stand, rng.uniform(0.05, 0.3), rng.uniform(0.02, 0.04), rng.uniform(-0.1, 0.1), rng)
        q = pin.integrate(robot.model, q, rng.normal(0.0, 0.2, robot.nv) * (np.arange(robot.nv) >= 6))
        st = model.state(q)
        for g in range(len(model.geoms)):
            envs = np.arange(len(model.env_geoms))
            bounds = model._axis_gaps(st.vertices[g, :model._nvert[g]], envs)
            for e, bound in zip(envs, bounds):
                d, *_ = model._distance(model.geoms[g], _tf(st.poses[g]), model.env_geoms[e], model.env_tfs[e])
                assert bound <= d + 1e-9, (model.names[g], model.env_names[e], bound, d)
                checked += bound > 0
        pi, pk = model._pair_index
        for i, k, bound in zip(pi, pk, _pair_gaps(st, pi, pk)):
            d, *_ = model._distance(model.geoms[i], _tf(st.poses[i]), model.geoms[k], _tf(st.poses[k]))
            assert bound <= d + 1e-9, (model.names[i], model.names[k], bound, d)
            checked += bound > 0
    assert checked > 100  # the bounds are informative, not all negative
