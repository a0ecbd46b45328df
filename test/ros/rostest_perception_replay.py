#!/usr/bin/env python3
"""rostest: a replayed lab bag goes through perception and the mesh node. Every frame yields the
four perception outputs and a mesh, with the image's size and frame; malformed images, depth and
camera_info sent before the bag plays do not stop the node. The bag starts paused and is resumed
once the node has subscribed, so a slow start (a cold numba cache) cannot lose frames. The
materials of the lab scene are where the sim's true labels (recorded in the bag) put them."""

import sys
import threading
import time
import unittest

import numpy as np
import rosbag
import rospy
import rostest
from pcl_msgs.msg import PolygonMesh
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_srvs.srv import SetBool

from friction_walk.ros.cloud_conversions import msg_to_cloud
from friction_walk.ros.conversions import image_to_msg, msg_to_image

# the shipped model on this bag: 0.98 of the labelled pixels per frame, wood and ceramic each >= 0.97
MIN_FRAME_ACCURACY = 0.9
MIN_MATERIAL_RECALL = 0.9
OUTPUTS = {"/friction/material_labels": Image, "/friction/material_image": Image,
           "/friction/quantile_image": Image, "/friction/cloud": PointCloud2, "/friction/mesh": PolygonMesh}


class PerceptionReplayTest(unittest.TestCase):
    def test_every_frame_is_processed(self):
        rospy.init_node("test_perception_replay", anonymous=True)
        with rosbag.Bag(rospy.get_param("~bag")) as bag:
            frames = {m.header.stamp.to_sec(): m for _, m, _ in bag.read_messages(["/multisense/left/image_rect_color"])}
            truth = {m.header.stamp.to_sec(): m for _, m, _ in bag.read_messages(["/sim/material_labels"])}
        got = {t: {} for t in OUTPUTS}
        lock = threading.Lock()

        def store(topic):
            def cb(msg):
                with lock:
                    got[topic][msg.header.stamp.to_sec()] = msg
            return cb
        subs = [rospy.Subscriber(t, c, store(t), queue_size=20, buff_size=2 ** 26) for t, c in OUTPUTS.items()]
        # malformed input while the bag waits to start: wrong encoding, wrong size, no data
        img = rospy.Publisher("/multisense/left/image_rect_color", Image, queue_size=5)
        depth = rospy.Publisher("/multisense/depth", Image, queue_size=5)
        info = rospy.Publisher("/multisense/left/camera_info", CameraInfo, queue_size=5, latch=True)
        deadline = time.time() + 120.0  # the node subscribes once warmed up (numba may compile first)
        while time.time() < deadline and min(p.get_num_connections() for p in (img, depth, info)) == 0:
            time.sleep(0.2)  # wall time: /use_sim_time is on and the bag's clock has not started
        self.assertGreater(min(p.get_num_connections() for p in (img, depth, info)), 0, "perception never subscribed")
        for k, t in enumerate((0.1, 0.2, 0.3)):
            stamp = rospy.Time.from_sec(t)
            if k == 0:
                img.publish(image_to_msg(np.zeros((4, 4), np.uint16), "mono16", stamp, "cam"))
            elif k == 1:
                img.publish(image_to_msg(np.zeros((20, 30, 3), np.uint8), "rgb8", stamp, "cam"))
                depth.publish(image_to_msg(np.full((20, 30), np.nan, np.float32), "32FC1", stamp, "cam"))
            else:
                img.publish(Image(header=rospy.Header(stamp=stamp), encoding="rgb8", width=30, height=20, step=90))
                depth.publish(image_to_msg(np.ones((20, 30), np.float32), "32FC1", stamp, "cam"))
            time.sleep(0.3)
        info.publish(CameraInfo(width=30, height=20))  # no intrinsics
        time.sleep(1.0)
        rospy.wait_for_service("/player/pause_playback", 30.0)
        self.assertTrue(rospy.ServiceProxy("/player/pause_playback", SetBool)(False).success, "bag did not resume")
        deadline = time.time() + 60.0
        while time.time() < deadline and not rospy.is_shutdown():
            with lock:
                if all(set(frames) <= set(got[t]) for t in OUTPUTS):
                    break
            time.sleep(0.2)
        for s in subs:
            s.unregister()
        for topic in OUTPUTS:
            self.assertEqual(sorted(set(frames) & set(got[topic])), sorted(frames), f"{topic}: frames missing")
        for t in sorted(frames):
            labels = msg_to_image(got["/friction/material_labels"][t], ("mono8",))
            gt = msg_to_image(truth[t], ("mono8",))
            self.assertEqual(labels.shape, gt.shape)
            self.assertTrue(np.all(labels < 14))
            q = msg_to_image(got["/friction/quantile_image"][t], ("32FC1",))
            self.assertTrue(np.all((q >= 0) & (q <= 1.5)))
            cloud = msg_to_cloud(got["/friction/cloud"][t])
            self.assertEqual(cloud.xyz.shape, (gt.shape[0], gt.shape[1], 3))
            self.assertEqual(cloud.frame_id, "multisense/left_camera_optical_frame")
            np.testing.assert_array_equal(cloud.material, labels)
            self.assertGreater(len(got["/friction/mesh"][t].polygons), 1000)
            self.assert_materials_where_they_belong(labels, gt, t)

    def assert_materials_where_they_belong(self, labels, gt, stamp):
        """Each material of the scene (wood and ceramic tiles) is the one SegNet names on most of
        its own pixels, and the frame's labelled pixels are mostly right."""
        known = gt != 255
        self.assertGreaterEqual(float(np.mean(labels[known] == gt[known])), MIN_FRAME_ACCURACY, f"frame {stamp}")
        for material in np.unique(gt[known]):
            mine = gt == material
            self.assertGreaterEqual(float(np.mean(labels[mine] == material)), MIN_MATERIAL_RECALL,
                                    f"frame {stamp}: material {material}")


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "perception_replay", PerceptionReplayTest, sys.argv)
