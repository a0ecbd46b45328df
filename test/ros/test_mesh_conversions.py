"""pcl_msgs/PolygonMesh <-> TriangleMesh: round trips through the ROS 1 wire bytes, the mesh node's
layout (organized PointXYZI with NaN pixels), polygons fanned, and bad meshes named."""

from __future__ import annotations

import io

import numpy as np
import pytest
import rospy
from pcl_msgs.msg import PolygonMesh, Vertices
from sensor_msgs.msg import PointCloud2, PointField

from friction_walk.ros.conversions import MessageError, transform_matrix, transform_msg
from friction_walk.ros.mesh_conversions import mesh_from_serialized, mesh_to_msg, msg_to_mesh
from friction_walk.wholebody.environment import MeshError, TriangleMesh
from friction_walk.wholebody.meshes import box_on_floor_mesh

CAMERA = "multisense/left_camera_optical_frame"


def _bytes(msg) -> bytes:
    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.getvalue()


def _pcl_mesh(h=6, w=8, nan_rows=(0,)) -> tuple[PolygonMesh, np.ndarray]:
    """A PolygonMesh as the mesh node writes it: an organized cloud of PCL PointXYZI (32-byte points:
    x y z, pad, intensity, pad), NaN rows without data, two triangles per grid square of valid pixels."""
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    pts = np.zeros((h, w, 8), "<f4")
    pts[..., 0], pts[..., 1], pts[..., 2], pts[..., 4] = (u - w / 2) * 0.05, (v - h / 2) * 0.05, 1.2, 0.7
    pts[list(nan_rows), :, :3] = np.nan
    fields = [PointField(name=n, offset=o, datatype=PointField.FLOAT32, count=1)
              for n, o in (("x", 0), ("y", 4), ("z", 8), ("intensity", 16))]
    cloud = PointCloud2(height=h, width=w, fields=fields, is_bigendian=False, point_step=32, row_step=32 * w,
                        data=pts.tobytes(), is_dense=False)
    tris = []
    for r in range(h - 1):
        if r in nan_rows or r + 1 in nan_rows:
            continue
        for c in range(w - 1):
            k = r * w + c
            tris += [[k, k + w, k + 1], [k + 1, k + w, k + w + 1]]
    msg = PolygonMesh(cloud=cloud, polygons=[Vertices(vertices=t) for t in tris])
    for header in (msg.header, msg.cloud.header):
        header.frame_id, header.stamp = CAMERA, rospy.Time(12, 500000000)
    return msg, pts.reshape(-1, 8)[:, :3]


def test_round_trip():
    mesh = box_on_floor_mesh((0.2, 0.0, 0.03), (0.1, 0.2, 0.06), frame_id=CAMERA)
    msg = mesh_to_msg(mesh, rospy.Time(3, 250000000))
    assert msg.header.frame_id == CAMERA and len(msg.polygons) == mesh.n_triangles
    for back in (msg_to_mesh(msg), mesh_from_serialized(_bytes(msg))):
        assert back.frame_id == CAMERA and back.stamp == pytest.approx(3.25)
        np.testing.assert_array_equal(back.triangles, mesh.triangles)
        np.testing.assert_allclose(back.vertices, mesh.vertices, atol=1e-7)  # FLOAT32 on the wire


def test_the_mesh_node_layout_is_read_and_compacted():
    msg, xyz = _pcl_mesh()
    mesh = mesh_from_serialized(_bytes(msg))
    assert mesh.frame_id == CAMERA and mesh.stamp == pytest.approx(12.5)
    assert mesh.n_triangles == 2 * 4 * 7 and len(mesh.vertices) == 5 * 8  # the NaN row is gone
    np.testing.assert_allclose(mesh.vertices[mesh.triangles], xyz[np.array([p.vertices for p in msg.polygons])])


def test_polygons_are_fanned_into_triangles():
    msg, xyz = _pcl_mesh(nan_rows=())
    msg.polygons = [Vertices(vertices=[0, 1, 9, 8]), Vertices(vertices=[1, 2, 3])]
    mesh = mesh_from_serialized(_bytes(msg))
    np.testing.assert_array_equal(mesh.vertices, xyz[[0, 1, 2, 3, 8, 9]])  # the used ones, in order
    np.testing.assert_array_equal(mesh.triangles, [[0, 1, 5], [0, 5, 4], [1, 2, 3]])


def test_the_header_frame_falls_back_to_the_clouds():
    msg, _ = _pcl_mesh()
    msg.header.frame_id, msg.header.stamp = "", rospy.Time(0)
    mesh = msg_to_mesh(msg)
    assert mesh.frame_id == CAMERA and mesh.stamp == pytest.approx(12.5)


def _bad(name):
    msg, _ = _pcl_mesh()
    if name == "empty":
        msg.polygons = []
    elif name == "empty message":
        msg = PolygonMesh()
    elif name == "nan vertex":
        msg.polygons.append(Vertices(vertices=[0, 1, 8]))  # row 0 is NaN
    elif name == "index":
        msg.polygons.append(Vertices(vertices=[0, 1, 999]))
    elif name == "segment":
        msg.polygons.append(Vertices(vertices=[9, 10]))
    elif name == "no z":
        msg.cloud.fields = msg.cloud.fields[:2]
    elif name == "no frame":
        msg.header.frame_id = msg.cloud.header.frame_id = ""
    return msg


@pytest.mark.parametrize("name, error, match", [
    ("empty", MeshError, r"empty \(0 triangles\)"),
    ("empty message", MessageError, "no frame_id"),
    ("nan vertex", MeshError, "not finite"),
    ("index", MeshError, "indices run from 0 to 999, but there are 48 vertices"),
    ("segment", MessageError, "polygon 56 .* has 2 vertices"),
    ("no z", MessageError, r"lacks the fields \['z'\]"),
    ("no frame", MessageError, "no frame_id"),
])
def test_bad_meshes_give_a_clear_error(name, error, match):
    with pytest.raises(error, match=match):
        msg_to_mesh(_bad(name))


def test_truncated_bytes_are_reported():
    data = _bytes(_pcl_mesh()[0])
    for cut in (3, 40, len(data) // 2, len(data) - 5):
        with pytest.raises(MessageError, match="truncated"):
            mesh_from_serialized(data[:cut])
    with pytest.raises(MessageError, match="bytes after its polygons"):
        mesh_from_serialized(data + b"\0\0")


def test_transform_into_the_planning_frame():
    """transform_matrix inverts transform_msg, and a mesh moved there and back is where it was."""
    mesh = box_on_floor_mesh((0.2, 0.0, 0.03), (0.1, 0.2, 0.06), frame_id=CAMERA)
    pose = np.eye(4)
    pose[:3, :3] = [[0.0, -0.6, 0.8], [-1.0, 0.0, 0.0], [0.0, -0.8, -0.6]]  # optical frame looking down-forward
    pose[:3, 3] = [0.05, 0.0, 1.42]
    t = transform_matrix(transform_msg(pose, rospy.Time(0), "map", CAMERA))
    np.testing.assert_allclose(t, pose, atol=1e-12)
    in_map = mesh.transformed(t, "map")
    assert isinstance(in_map, TriangleMesh) and in_map.frame_id == "map"
    np.testing.assert_allclose(in_map.transformed(np.linalg.inv(t), CAMERA).vertices, mesh.vertices, atol=1e-12)
