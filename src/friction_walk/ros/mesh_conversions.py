"""TriangleMesh <-> pcl_msgs/PolygonMesh (the C++ mesh node's ``/friction/mesh``).

A PolygonMesh's ``cloud`` is a sensor_msgs/PointCloud2 holding the vertices (fields x, y, z of
any numeric type, any layout; the mesh node writes PCL's 32-byte PointXYZI, organized, NaN where
a pixel had no data) and ``polygons`` lists vertex indices per polygon: triangles as the mesh node
makes them, larger convex polygons are fanned into triangles.

``mesh_from_serialized`` reads the message's ROS 1 wire bytes directly (a ``rospy.AnyMsg``
subscription): genpy builds one Python object per polygon, 0.4 s for the 277 k triangles of a
512×272 frame plus 0.1 s to gather their indices, while the triangles here are one numpy view of
the buffer (a few ms). ``msg_to_mesh`` takes a deserialized message through the same reader.
"""

from __future__ import annotations

import io
import struct

import numpy as np
import rospy
from pcl_msgs.msg import PolygonMesh, Vertices
from sensor_msgs.msg import PointCloud2, PointField

from friction_walk.ros.cloud_conversions import cloud_array
from friction_walk.ros.conversions import MessageError
from friction_walk.wholebody.environment import TriangleMesh

MESH_TYPE = "pcl_msgs/PolygonMesh"
_XYZ = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate("xyz")]


def mesh_to_msg(mesh: TriangleMesh, stamp: rospy.Time | None = None) -> PolygonMesh:
    """A PolygonMesh of ``mesh``: an unorganized FLOAT32 x y z cloud (16-byte points) and its triangles."""
    n = len(mesh.vertices)
    pts = np.zeros((n, 4), "<f4")
    pts[:, :3] = mesh.vertices
    cloud = PointCloud2(height=1, width=n, fields=list(_XYZ), is_bigendian=False, point_step=16, row_step=16 * n,
                        data=pts.tobytes(), is_dense=bool(np.isfinite(mesh.vertices).all()))
    msg = PolygonMesh(cloud=cloud, polygons=[Vertices(vertices=[int(i) for i in t]) for t in mesh.triangles])
    for header in (msg.header, msg.cloud.header):
        header.stamp = stamp if stamp is not None else rospy.Time.from_sec(mesh.stamp)
        header.frame_id = mesh.frame_id
    return msg


def msg_to_mesh(msg: PolygonMesh) -> TriangleMesh:
    """The TriangleMesh of a deserialized PolygonMesh (see ``mesh_from_serialized``)."""
    buf = io.BytesIO()
    msg.serialize(buf)
    return mesh_from_serialized(buf.getvalue())


def mesh_from_serialized(data: bytes) -> TriangleMesh:
    """The TriangleMesh of a PolygonMesh's wire bytes, over only the vertices its triangles use, in
    the frame and at the stamp of its header (or of its cloud's, where the mesh's is empty).

    ``MessageError`` for bytes that are not a whole PolygonMesh, a cloud without x y z, a polygon of
    fewer than 3 vertices; ``MeshError`` (environment.py) for no triangles, an index past the
    vertices or a NaN vertex a triangle uses."""
    r = _Reader(data)
    frame, stamp = r.header()
    cloud = r.cloud()
    triangles = r.triangles()
    if r.pos != len(r.buf):
        msg = f"PolygonMesh of {len(r.buf)} bytes has {len(r.buf) - r.pos} bytes after its polygons"
        raise MessageError(msg)
    frame = frame or cloud.header.frame_id
    stamp = stamp or cloud.header.stamp.to_sec()
    if not frame:
        msg = "PolygonMesh has no frame_id (neither its header nor its cloud's)"
        raise MessageError(msg)
    arr = cloud_array(cloud, ("x", "y", "z")).reshape(-1) if cloud.width * cloud.height else None
    xyz = np.zeros((0, 3)) if arr is None else np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(np.float64)
    return TriangleMesh(xyz, triangles, frame, stamp).compact()


class _Reader:
    """ROS 1 serialization (little-endian, uint32 lengths) of a PolygonMesh."""

    def __init__(self, data: bytes) -> None:
        self.buf = memoryview(data).cast("B")
        self.pos = 0

    def take(self, n: int, what: str) -> memoryview:
        if n < 0 or self.pos + n > len(self.buf):
            msg = (f"PolygonMesh truncated: {what} needs {n} bytes at byte {self.pos}, "
                   f"the message has {len(self.buf)}")
            raise MessageError(msg)
        out = self.buf[self.pos:self.pos + n]
        self.pos += n
        return out

    def u32(self, what: str) -> int:
        return struct.unpack("<I", self.take(4, what))[0]

    def u8(self, what: str) -> int:
        return self.take(1, what)[0]

    def string(self, what: str) -> str:
        raw = bytes(self.take(self.u32(what), what))
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            msg = f"PolygonMesh {what} is not UTF-8: {raw[:40]!r}"
            raise MessageError(msg) from exc

    def header(self) -> tuple[str, float]:
        self.u32("header seq")
        secs, nsecs = self.u32("header stamp"), self.u32("header stamp")
        return self.string("header frame_id"), secs + 1e-9 * nsecs

    def cloud(self) -> PointCloud2:
        frame, stamp = self.header()
        msg = PointCloud2(height=self.u32("cloud height"), width=self.u32("cloud width"))
        msg.header.frame_id, msg.header.stamp = frame, rospy.Time.from_sec(stamp)
        for _ in range(self.u32("cloud fields")):
            name = self.string("cloud field name")
            offset = self.u32("cloud field offset")
            msg.fields.append(PointField(name=name, offset=offset, datatype=self.u8("cloud field datatype"),
                                         count=self.u32("cloud field count")))
        msg.is_bigendian = bool(self.u8("cloud is_bigendian"))
        msg.point_step, msg.row_step = self.u32("cloud point_step"), self.u32("cloud row_step")
        msg.data = bytes(self.take(self.u32("cloud data"), "cloud data"))
        msg.is_dense = bool(self.u8("cloud is_dense"))
        return msg

    def triangles(self) -> np.ndarray:
        """(M, 3) int64: all-triangle meshes as one view of the buffer, others polygon by polygon."""
        n = self.u32("polygon count")
        rest = len(self.buf) - self.pos
        if rest == 16 * n:
            quads = np.frombuffer(self.buf, "<u4", count=4 * n, offset=self.pos).reshape(n, 4)
            if (quads[:, 0] == 3).all():
                self.pos += 16 * n
                return quads[:, 1:].astype(np.int64)
        out = []
        for k in range(n):
            size = self.u32(f"polygon {k}")
            idx = np.frombuffer(self.take(4 * size, f"polygon {k}"), "<u4").astype(np.int64)
            if size < 3:
                msg = f"polygon {k} of the PolygonMesh has {size} vertices; a mesh needs 3 or more"
                raise MessageError(msg)
            out.append(np.stack([np.full(size - 2, idx[0]), idx[1:-1], idx[2:]], axis=1))  # a fan
        return np.concatenate(out) if out else np.zeros((0, 3), np.int64)
