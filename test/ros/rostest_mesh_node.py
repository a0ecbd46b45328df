#!/usr/bin/env python3
"""rostest: the C++ mesh node turns an organized friction cloud into a mesh and a marker, and an
unorganized, an empty or an all-NaN cloud does not stop it. A cloud carrying the 14 class
probabilities (p_* UINT8 fields, 40-byte points instead of 28) gives the very same mesh."""

import sys
import unittest

import numpy as np
import rospy
import rostest
from pcl_msgs.msg import PolygonMesh
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker

from friction_walk.cloud import FrictionCloud
from friction_walk.ros.cloud_conversions import cloud_to_msg


def floor_cloud(h=48, w=64, nan=False, probabilities=False):
    """An organized cloud of a floor 1.2 m below a camera looking down (with class probabilities:
    wood where Q is high, cloth where it is low)."""
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    z = np.full((h, w), np.nan if nan else 1.2, np.float32)
    xyz = np.stack([(u - w / 2) / 50 * z, (v - h / 2) / 50 * z, z], axis=-1)
    q = np.where(u < w / 2, 0.2, 0.9).astype(np.float32)
    p = None
    if probabilities:
        p = np.zeros((h, w, 14), np.float32)
        p[..., 9] = np.where(u < w / 2, 0.8, 0.0)
        p[..., 13] = 1.0 - p[..., 9]
    return FrictionCloud(xyz, np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.uint8), q, q, "camera",
                         probabilities=p)


class MeshNodeTest(unittest.TestCase):
    def test_meshes_and_survives_bad_clouds(self):
        rospy.init_node("test_mesh_node", anonymous=True)
        meshes, markers = [], []
        subs = (rospy.Subscriber("/friction/mesh", PolygonMesh, meshes.append),
                rospy.Subscriber("/friction/mesh_marker", Marker, markers.append))
        pub = rospy.Publisher("/friction/cloud", PointCloud2, queue_size=10)
        deadline = rospy.Time.now() + rospy.Duration(20)
        # the node's subscription and this test's own ones to its outputs connect separately
        while min(e.get_num_connections() for e in (pub, *subs)) == 0 and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        good = cloud_to_msg(floor_cloud(), rospy.Time.now())
        flat = cloud_to_msg(FrictionCloud(np.zeros((10, 3), np.float32), np.zeros((10, 3), np.uint8),
                                          np.zeros(10, np.uint8), np.zeros(10, np.float32), np.zeros(10, np.float32),
                                          "camera"), rospy.Time.now())
        for bad in (flat, cloud_to_msg(floor_cloud(nan=True), rospy.Time.now()), PointCloud2()):
            pub.publish(bad)
            rospy.sleep(0.2)
        self.assertEqual(meshes, [])  # nothing meshed from bad clouds
        pub.publish(good)
        deadline = rospy.Time.now() + rospy.Duration(10)
        while (not meshes or not markers) and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        self.assertEqual(len(meshes), 1)
        mesh = meshes[0]
        self.assertEqual(mesh.header.frame_id, "camera")
        self.assertGreater(len(mesh.polygons), 2 * 60 * 40)
        self.assertTrue(all(len(p.vertices) == 3 for p in mesh.polygons))
        self.assertIn("intensity", [f.name for f in mesh.cloud.fields])
        colors = np.array([[c.r, c.g] for c in markers[-1].colors])
        self.assertTrue((colors[:, 1] > 0.8).any() and (colors[:, 0] > 0.7).any())  # high and low friction
        with_p = cloud_to_msg(floor_cloud(probabilities=True), rospy.Time.now())
        self.assertEqual((with_p.point_step, good.point_step), (40, 28))
        pub.publish(with_p)
        deadline = rospy.Time.now() + rospy.Duration(10)
        while len(meshes) < 2 and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        self.assertEqual(len(meshes), 2, "no mesh from a cloud with class probabilities")
        self.assertEqual([tuple(p.vertices) for p in meshes[1].polygons], [tuple(p.vertices) for p in mesh.polygons])
        self.assertEqual(bytes(meshes[1].cloud.data), bytes(mesh.cloud.data))  # x y z and Q read at their offsets


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "mesh_node", MeshNodeTest, sys.argv)
