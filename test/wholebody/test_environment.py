"""The collision environment's types and a mesh's obstacle pieces: bad meshes are named, the ground
is no obstacle, a box bump meshed gives the box back, cropping keeps only the plan's region."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from friction_walk.wholebody.environment import Environment, MeshError, Region, TriangleMesh
from friction_walk.wholebody.mesh_obstacles import MIN_WIDTH, mesh_obstacle
from friction_walk.wholebody.meshes import box_on_floor_mesh, grid_patch
from friction_walk.wholebody.params import CollisionParams

P = CollisionParams()
EVERYWHERE = Region((-10.0, -10.0), (10.0, 10.0), P.mesh_max_height)
CENTER, SIZE = (0.17, 0.1, 0.025), (0.04, 0.2, 0.05)


def _pieces(mesh, region=EVERYWHERE):
    return mesh_obstacle(mesh, region, P.mesh_ground_tolerance, P.mesh_resolution, P.mesh_cell_size)


TRI = np.array([[0, 1, 2]])
V3 = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@pytest.mark.parametrize("vertices, triangles, match", [
    (np.zeros((3, 2)), TRI, r"vertices must be \(N, 3\)"),
    (V3, np.array([0, 1, 2]), r"triangles must be \(M, 3\)"),
    (V3, np.zeros((0, 3), int), "empty"),
    (V3, np.array([[0, 1, 3]]), "indices run from 0 to 3, but there are 3 vertices"),
    (V3, np.array([[-1, 1, 2]]), "indices run from -1"),
    (V3, TRI.astype(float), "must be integers"),
    (np.vstack([V3[:2], [np.nan, 0.0, 0.0]]), TRI, "vertex 2 of triangle 0 is"),
])
def test_bad_meshes_are_named(vertices, triangles, match):
    with pytest.raises(MeshError, match=match):
        TriangleMesh(vertices, triangles, name="camera_mesh")


def test_unused_nan_vertices_are_allowed_and_compacted():
    v = np.vstack([[np.nan] * 3, V3, [np.inf] * 3])
    mesh = TriangleMesh(v, TRI + 1)
    small = mesh.compact()
    np.testing.assert_array_equal(small.vertices, V3)
    np.testing.assert_array_equal(small.triangles, TRI)


def test_transformed_maps_vertices_and_keeps_triangles():
    mesh = box_on_floor_mesh(CENTER, SIZE, frame_id="camera")
    pose = np.eye(4)
    c, s = np.cos(0.3), np.sin(0.3)
    pose[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    pose[:3, 3] = [0.1, -0.2, 1.4]
    there = mesh.transformed(pose, "map")
    assert there.frame_id == "map"
    back = there.transformed(np.linalg.inv(pose), "camera")
    np.testing.assert_allclose(back.vertices, mesh.vertices, atol=1e-12)
    np.testing.assert_array_equal(back.triangles, mesh.triangles)


def test_environment_names_must_differ():
    env = Environment.floor(0.1)
    with pytest.raises(MeshError, match="floor"):
        Environment(env.boxes, (box_on_floor_mesh(CENTER, SIZE, name="floor"),))


def test_the_ground_is_no_obstacle():
    """A floor with ripples below the ground tolerance gives no piece."""
    v, t = grid_patch([-0.5, -0.5, 0.0], [1.0, 0, 0], [0, 1.0, 0], 0.02)
    v[:, 2] = 0.9 * P.mesh_ground_tolerance * np.sin(37.0 * v[:, 0]) * np.cos(23.0 * v[:, 1])
    ob = _pieces(TriangleMesh(v, t))
    assert ob.pieces == () and ob.n_used == 0 and ob.n_triangles == len(t)


@pytest.mark.parametrize("spacing", [0.02, 0.005, 1.0])  # 1 m: two triangles per face, sampled finer
def test_a_box_bump_gives_the_box_back(spacing):
    ob = _pieces(box_on_floor_mesh(CENTER, SIZE, spacing=spacing))
    lo, hi = np.array(CENTER) - np.array(SIZE) / 2, np.array(CENTER) + np.array(SIZE) / 2
    pts = np.vstack(ob.pieces)
    assert np.all(pts >= lo - MIN_WIDTH / 2 - 1e-9) and np.all(pts <= hi + MIN_WIDTH / 2 + 1e-9)
    np.testing.assert_allclose(pts.min(axis=0), lo, atol=MIN_WIDTH)
    np.testing.assert_allclose(pts.max(axis=0), hi, atol=MIN_WIDTH)
    # and they fill it: every point of a grid inside the box is inside some piece
    axes = [np.linspace(a + 1e-4, b - 1e-4, 9) for a, b in zip(lo, hi)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = np.zeros(len(grid), bool)
    for piece in ob.pieces:
        eq = ConvexHull(piece).equations
        inside |= (grid @ eq[:, :3].T + eq[:, 3] <= 1e-9).all(axis=1)
    assert inside.all(), grid[~inside][:5]
    assert len(ob.pieces) <= 10


def test_a_yawed_box_stays_inside_its_footprint():
    yaw = 0.5
    ob = _pieces(box_on_floor_mesh(CENTER, (0.1, 0.2, 0.08), spacing=0.01, yaw=yaw))
    c, s = np.cos(yaw), np.sin(yaw)
    local = (np.vstack(ob.pieces)[:, :2] - CENTER[:2]) @ np.array([[c, -s], [s, c]])
    assert np.all(np.abs(local) <= np.array([0.05, 0.1]) + P.mesh_resolution)
    assert np.abs(local).max(axis=0) == pytest.approx([0.05, 0.1], abs=P.mesh_resolution)


def test_the_mesh_is_cropped_to_the_region():
    mesh = box_on_floor_mesh(CENTER, SIZE)
    assert _pieces(mesh, Region((0.5, -1.0), (1.0, 1.0), 2.0)).pieces == ()
    assert _pieces(mesh, Region((-1.0, -1.0), (1.0, 1.0), 0.005)).pieces == ()  # all above max_height
    half = _pieces(mesh, Region((-1.0, -1.0), (1.0, 0.1), 2.0))  # only the bump's y <= 0.1 half
    pts = np.vstack(half.pieces)
    assert pts[:, 1].max() <= 0.1 + MIN_WIDTH and pts[:, 1].min() == pytest.approx(0.0, abs=MIN_WIDTH)


def test_region_around_points():
    r = Region.around(np.array([[0.0, -0.1], [0.5, 0.1]]), 0.5, 2.0)
    assert r.lo == pytest.approx((-0.5, -0.6)) and r.hi == pytest.approx((1.0, 0.6))
    np.testing.assert_array_equal(r.contains(np.array([[0.0, 0.0, 1.0], [1.1, 0.0, 0.0], [0.0, 0.0, 2.1]])),
                                  [True, False, False])
