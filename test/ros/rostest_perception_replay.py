#!/usr/bin/env python3
"""rostest: a replayed lab bag goes through perception, the mesh node and the footstep planner's
friction map. Every frame yields the four perception outputs and a mesh, with the image's size and
frame; malformed images, depth and camera_info sent before the bag plays do not stop the node. The
bag starts paused and is resumed once the node has subscribed, so a slow start (a cold numba cache)
cannot lose frames.

Both fixture layouts replay: the first (raw colour, 32FC1 depth, /tf) and the Multisense driver's
(JPEG /compressed colour, mono16 disparity with the right camera_info's baseline, /tf and a
latched /tf_static; perception_replay_multisense.test).

The materials of the lab scene are where they belong: per pixel against the sim's true labels
(recorded in the bag), and in the world. Each ``/friction/cloud`` carries the 14 class
probabilities (the UINT8 ``p_<material>`` fields); placed in the map by the bag's tf, the most
probable class of its floor points is the scenario's true material (``Scenario.material_at``) on
most of each material's floor, and so is it in the planner node's fused map (``~map_cloud``, sent
on a plan request once all frames are in), which carries the fused probabilities too.

``~materials`` are the materials held to these bars. The shipped model does not see the lab
cloth (it reads it as metal, ceramic and carpet: issue #17, models/README.md), so
perception_replay_cloth.test checks wood and ceramic around the cloth and only reports the cloth's
share; add cloth there once a model recognizes it."""

import sys
import threading
import time
import unittest

import numpy as np
import rosbag
import rosgraph
import rospy
import rostest
import tf2_ros
from geometry_msgs.msg import Pose2D
from pcl_msgs.msg import PolygonMesh
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_srvs.srv import SetBool

from friction_walk.materials import load_materials
from friction_walk.msg import FrictionMapInfo
from friction_walk.ros.cloud_conversions import PROBABILITY_FIELDS, msg_to_cloud
from friction_walk.ros.conversions import image_to_msg, msg_to_image, pose_at_stamp
from friction_walk.scenario import load_scenario
from friction_walk.srv import PlanFootsteps

# the shipped model on the bags: 0.98 of the labelled pixels per frame, wood and ceramic each >= 0.97
MIN_FRAME_ACCURACY = 0.9
MIN_MATERIAL_RECALL = 0.9
# Floor points (|z| < 2 cm in the map) whose most probable class is the true material, per material.
# Measured with the shipped model (segnet_default.pt at its 160x120 input, flip average, as the node runs it):
#   lab_wood_ceramic: per frame wood 0.973-0.990, ceramic 0.985-0.990; fused map wood 0.989, ceramic 0.986;
#   lab_cloth: per frame wood 0.984-0.995, ceramic 0.955-0.984; fused wood 0.996, ceramic 0.974 (cloth 0.000).
# 0.9 sits 5 points under the worst frame: a model that confuses the two floors, or a cloud put in
# the wrong place (tf, the p_* fields, the map's fusion), falls far below it (the two floors are
# each about half of the view), while ordinary retraining noise does not.
MIN_FLOOR_AGREEMENT = 0.9
MIN_MAP_AGREEMENT = 0.9
FLOOR_Z = 0.02  # [m]
OUTPUTS = {"/friction/material_labels": Image, "/friction/material_image": Image,
           "/friction/quantile_image": Image, "/friction/cloud": PointCloud2, "/friction/mesh": PolygonMesh}
NAMES = load_materials().names


def floor_agreement(cloud, scenario) -> dict:
    """{material id: (share of its floor points whose argmax probability is it, points)} of a cloud
    in the map frame (points with data, near z = 0, on the scenario's floor, with probabilities)."""
    xyz = cloud.xyz.reshape(-1, 3)
    p = cloud.probabilities.reshape(-1, len(NAMES))
    ok = np.isfinite(xyz).all(axis=1) & (np.abs(xyz[:, 2]) < FLOOR_Z) & (p.sum(axis=1) > 0)
    truth = scenario.material_at(xyz[ok, 0], xyz[ok, 1])
    best = p[ok].argmax(axis=1)
    return {int(m): (float(np.mean(best[truth == m] == m)), int(np.sum(truth == m))) for m in np.unique(truth)
            if m >= 0}


def subscribers_of(topic) -> set:
    """Names of the nodes the master lists as subscribers of ``topic``."""
    _, subscribers, _ = rosgraph.Master(rospy.get_name()).getSystemState()
    return next((set(nodes) for t, nodes in subscribers if t == topic), set())


def pose(f):
    return Pose2D(x=f.x, y=f.y, theta=f.yaw)


class PerceptionReplayTest(unittest.TestCase):
    def test_every_frame_is_processed(self):
        rospy.init_node("test_perception_replay", anonymous=True)
        self.scenario = load_scenario(rospy.get_param("~scenario"))
        self.materials = [NAMES.index(n) for n in rospy.get_param("~materials", ["wood", "ceramic"])]
        self.tf = tf2_ros.Buffer(cache_time=rospy.Duration(1000.0), debug=False)  # the bag's tf, for the checks
        with rosbag.Bag(rospy.get_param("~bag")) as bag:
            # the first layout has raw colour, the driver's only /compressed; tf moving and static
            topics = bag.get_type_and_topic_info().topics
            color = next(t for t in ("/multisense/left/image_rect_color", "/multisense/left/image_rect_color/compressed")
                         if t in topics)
            frames = {m.header.stamp.to_sec(): m for _, m, _ in bag.read_messages([color])}
            truth = {m.header.stamp.to_sec(): m for _, m, _ in bag.read_messages(["/sim/material_labels"])}
            for topic, m, _ in bag.read_messages(["/tf", "/tf_static"]):
                for t in m.transforms:
                    if topic == "/tf_static":
                        self.tf.set_transform_static(t, "bag")
                    else:
                        self.tf.set_transform(t, "bag")
        map_infos = []
        rospy.Subscriber("/footstep_planner/map_info", FrictionMapInfo, map_infos.append)
        maps = []
        rospy.Subscriber("/footstep_planner/map_cloud", PointCloud2, maps.append, buff_size=2 ** 26)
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
        # every consumer of the clouds is subscribed before the bag plays: the planner node starts
        # seconds after perception on a slow machine, and a cloud sent before it listens is lost
        consumers = {"/friction_mesh", "/footstep_planner", rospy.get_name()}
        deadline = time.time() + 120.0
        while time.time() < deadline and not consumers <= subscribers_of("/friction/cloud"):
            time.sleep(0.2)
        self.assertLessEqual(consumers, subscribers_of("/friction/cloud"), "a node never subscribed /friction/cloud")
        deadline = time.time() + 30.0
        while time.time() < deadline and min(s.get_num_connections() for s in subs) == 0:
            time.sleep(0.2)
        self.assertGreater(min(s.get_num_connections() for s in subs), 0, "the test never connected to an output")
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
            self.assert_probabilities(got["/friction/cloud"][t], cloud, labels)
            camera = pose_at_stamp(self.tf, "map", cloud.frame_id, rospy.Time.from_sec(t), rospy.Duration(0.0),
                                   "a cloud")
            self.assert_floor_agrees(cloud.transformed(camera, "map"), MIN_FLOOR_AGREEMENT, f"frame {t:.1f}")
        self.assert_fused_map_agrees(frames, map_infos, maps)

    def assert_materials_where_they_belong(self, labels, gt, stamp):
        """Each material of ``~materials`` (wood and ceramic tiles) is the one SegNet names on most
        of its own pixels, and their pixels are mostly right."""
        known = np.isin(gt, self.materials)
        self.assertGreaterEqual(float(np.mean(labels[known] == gt[known])), MIN_FRAME_ACCURACY, f"frame {stamp}")
        for material in np.unique(gt[known]):
            mine = gt == material
            self.assertGreaterEqual(float(np.mean(labels[mine] == material)), MIN_MATERIAL_RECALL,
                                    f"frame {stamp}: material {NAMES[material]}")

    def assert_probabilities(self, msg, cloud, labels):
        """The cloud carries the 14 class probabilities (UINT8 p_<material>): rows of the softmax
        (sum 1 within the quantization, 14 x 1/510) on points with data, whose argmax is the label."""
        self.assertEqual([f.name for f in msg.fields if f.name.startswith("p_")], list(PROBABILITY_FIELDS))
        p = cloud.probabilities
        self.assertIsNotNone(p, "the cloud has no class probabilities")
        self.assertEqual(p.shape, (*labels.shape, len(NAMES)))
        valid = cloud.valid
        self.assertLess(float(np.abs(p[valid].sum(axis=-1) - 1.0).max()), len(NAMES) / 510 + 1e-6)
        # ties after the 1/255 quantization may pick another class than the float argmax did
        self.assertGreater(float(np.mean(p.argmax(axis=-1)[valid] == labels[valid])), 0.99)

    def assert_floor_agrees(self, cloud, bar, what):
        shares = floor_agreement(cloud, self.scenario)
        rospy.loginfo("%s: floor points whose most probable class is the true material: %s", what,
                      ", ".join(f"{NAMES[m]} {a:.3f} of {n}" for m, (a, n) in sorted(shares.items())))
        for m in self.materials:
            if m in shares:
                self.assertGreaterEqual(shares[m][0], bar, f"{what}: {NAMES[m]} {shares[m][0]:.3f} of {shares[m][1]} "
                                                           "floor points read as their own material")
        self.assertTrue(any(m in shares and shares[m][1] > 1000 for m in self.materials),
                        f"{what}: no floor of {[NAMES[m] for m in self.materials]} seen")

    def assert_fused_map_agrees(self, frames, map_infos, maps):
        """Once the planner node's map holds every frame, a plan request publishes the fused map."""
        deadline = time.time() + 60.0
        while time.time() < deadline and not (map_infos and len(map_infos[-1].cloud_stamps) >= len(frames)):
            time.sleep(0.2)
        self.assertTrue(map_infos, "the footstep planner fused no cloud")
        held = {round(s.to_sec(), 3) for s in map_infos[-1].cloud_stamps}
        self.assertEqual(held, {round(t, 3) for t in frames}, "the planner's map does not hold every frame")
        rospy.wait_for_service("/footstep_planner/plan", 30.0)
        s, g = self.scenario.start, self.scenario.goal
        rospy.ServiceProxy("/footstep_planner/plan", PlanFootsteps)(pose(s.left), pose(s.right), pose(g.left),
                                                                    pose(g.right), "", 0.0, 0.0)
        deadline = time.time() + 10.0
        while time.time() < deadline and not maps:
            time.sleep(0.1)
        self.assertTrue(maps, "no ~map_cloud after a plan request")
        self.assertEqual([f.name for f in maps[-1].fields if f.name.startswith("p_")], list(PROBABILITY_FIELDS))
        fused = msg_to_cloud(maps[-1])
        self.assertEqual(fused.frame_id, "map")
        self.assertIsNotNone(fused.probabilities, "the fused map lost the class probabilities")
        self.assert_floor_agrees(fused, MIN_MAP_AGREEMENT, "fused map")


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "perception_replay", PerceptionReplayTest, sys.argv)
