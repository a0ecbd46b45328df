#!/usr/bin/env python3
"""rostest: the perception node under faults — malformed messages, a burst faster than it can
process (the newest frame wins, the backlog stays bounded), a restart mid-run, and stamps that
jump back (a bag replayed in a loop)."""

import subprocess
import sys
import time
import unittest

import numpy as np
import rospy
import rostest
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from friction_walk.ros.conversions import camera_info_msg, image_to_msg
from friction_walk.sim.camera import CameraModel

CAM = CameraModel.from_fov(640, 480, 80.0)


class PerceptionFaultsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_perception_faults", anonymous=True)
        cls.out = []
        cls.sub = rospy.Subscriber("/friction/quantile_image", Image,
                                   lambda m: cls.out.append((time.time(), m.header.stamp.to_sec())), queue_size=100)
        cls.img = rospy.Publisher("/multisense/left/image_rect_color", Image, queue_size=100)
        cls.depth = rospy.Publisher("/multisense/depth", Image, queue_size=100)
        cls.info = rospy.Publisher("/multisense/left/camera_info", CameraInfo, queue_size=10, latch=True)
        deadline = time.time() + 90
        # the node subscribes once warmed up; this test's own subscription to its output connects
        # separately (the master tells it of the node's publisher): an output sent before that is lost
        ends = (cls.img, cls.depth, cls.info, cls.sub)
        while time.time() < deadline and min(e.get_num_connections() for e in ends) == 0:
            time.sleep(0.2)
        rng = np.random.default_rng(0)
        cls.rgb = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
        cls.z = np.full((480, 640), 1.5, np.float32)
        cls.sent = {}

    def send(self, t):
        stamp = rospy.Time.from_sec(t)
        self.info.publish(camera_info_msg(CAM, stamp, "cam"))
        self.depth.publish(image_to_msg(self.z, "32FC1", stamp, "cam"))
        self.img.publish(image_to_msg(self.rgb, "rgb8", stamp, "cam"))
        self.sent[round(t, 6)] = time.time()

    def wait_output(self, stamp, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if any(abs(s - stamp) < 1e-6 for _, s in self.out):
                return True
            time.sleep(0.05)
        return False

    def test_0_compressed_colour_and_a_garbled_one(self):
        """A bag's colour is usually /compressed: a JPEG frame comes out; bytes that are no image are
        dropped with one line and the node keeps going (no raw colour has come yet: auto uses it)."""
        from friction_walk.ros.multisense_layout import compressed_msg

        comp = rospy.Publisher("/multisense/left/image_rect_color/compressed", CompressedImage, queue_size=10)
        deadline = time.time() + 30
        while time.time() < deadline and comp.get_num_connections() == 0:
            time.sleep(0.1)
        for t, good in ((0.3, False), (0.4, True)):
            stamp = rospy.Time.from_sec(t)
            self.info.publish(camera_info_msg(CAM, stamp, "cam"))
            self.depth.publish(image_to_msg(self.z, "32FC1", stamp, "cam"))
            msg = compressed_msg(self.rgb, stamp, "cam") if good else CompressedImage(format="jpeg", data=b"garbage")
            msg.header.stamp = stamp
            comp.publish(msg)
            time.sleep(0.3)
        self.assertTrue(self.wait_output(0.4, 30), "no output for a compressed frame")
        self.assertFalse(any(abs(s - 0.3) < 1e-6 for _, s in self.out), "a garbled image produced output")

    def test_1_malformed_then_a_burst(self):
        bad = image_to_msg(np.zeros((4, 4), np.uint16), "mono16", rospy.Time.from_sec(0.5), "cam")
        self.img.publish(bad)
        self.depth.publish(image_to_msg(np.full((480, 640), np.nan, np.float32), "32FC1", rospy.Time.from_sec(0.6), "cam"))
        self.img.publish(image_to_msg(self.rgb, "rgb8", rospy.Time.from_sec(0.6), "cam"))  # all-NaN depth
        self.send(1.0)
        self.assertTrue(self.wait_output(1.0, 60), "no output after malformed input")
        burst = [2.0 + 0.01 * k for k in range(30)]  # as fast as they can be sent: faster than any processing
        for t in burst:
            self.send(t)
        last_sent = time.time()
        self.assertTrue(self.wait_output(burst[-1], 20),
                        f"the newest frame of the burst was not processed; got {[s for _, s in self.out]}")
        time.sleep(1.0)  # anything still queued would come out now
        done = [(w, s) for w, s in self.out if s >= burst[0]]
        stamps = [s for _, s in done]
        # the newest frame wins: frames come out in stamp order and the newest one is the last
        self.assertEqual(stamps, sorted(stamps), f"an older frame came out after a newer one: {stamps}")
        self.assertAlmostEqual(stamps[-1], burst[-1], places=6)
        # the backlog stays bounded (queue size 1): once the burst has been sent, at most the frame in
        # work and the newest one come out, whatever the machine's speed (how fast: bench/bench_latency.py)
        after = [s for w, s in done if w > last_sent]
        self.assertLessEqual(len(after), 3, f"a backlog drained after the burst: {after}")

    def test_2_restarted_node_resumes(self):
        subprocess.run(["rosnode", "kill", "/perception"], check=True, capture_output=True, timeout=30)
        time.sleep(2.0)
        deadline = time.time() + 90
        t = 100.0
        while time.time() < deadline:
            self.send(t)
            if self.wait_output(t, 2.0):
                break
            t += 1.0
        else:
            self.fail("the respawned node never produced output")

    def test_3_time_jumping_back_is_not_a_late_frame(self):
        """A bag replayed in a loop starts its stamps again: the frames after the jump come out
        (only a frame a little older than the newest published one is a late frame to drop)."""
        self.send(200.0)
        self.assertTrue(self.wait_output(200.0, 20), "no output at t = 200 s")
        time.sleep(0.5)
        self.send(3.0)
        self.assertTrue(self.wait_output(3.0, 20), "the frame after time jumped back was dropped")


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "perception_faults", PerceptionFaultsTest, sys.argv)
