#!/usr/bin/env python3
"""rostest: the sim node publishes every DESIGN.md topic at its rate, executes a trajectory and moves the head."""

import sys
import threading
import unittest

import numpy as np
import rospy
import rostest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, JointState
from stereo_msgs.msg import DisparityImage
from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from friction_walk.msg import ContactObservations, SoleStates, ExecutionReport
from friction_walk.paths import SCENARIO_DIR
from friction_walk.scenario import load_scenario
from friction_walk.perception.depth_sources import color_array, depth_meters
from friction_walk.ros.conversions import depth_to_meters, msg_to_image

TOPICS = {
    "/clock": Clock, "/joint_states": JointState, "/tf": TFMessage,
    "/multisense/left/image_rect_color": Image, "/multisense/left/image_rect_color/compressed": CompressedImage,
    "/multisense/left/camera_info": CameraInfo, "/multisense/left/image_rect_color/camera_info": CameraInfo,
    "/multisense/right/image_rect_color": Image, "/multisense/right/camera_info": CameraInfo,
    "/multisense/depth": Image, "/multisense/openni_depth": Image, "/multisense/left/disparity": Image,
    "/multisense/left/disparity_image": DisparityImage, "/sim/material_labels": Image,
}
CAMERA = ["/multisense/left/image_rect_color", "/multisense/left/camera_info", "/multisense/depth",
          "/multisense/right/image_rect_color", "/multisense/left/disparity", "/multisense/openni_depth",
          "/multisense/left/disparity_image", "/multisense/left/image_rect_color/compressed", "/sim/material_labels"]


def stamp_of(msg):
    if isinstance(msg, Clock):
        return msg.clock.to_sec()
    if isinstance(msg, TFMessage):
        return msg.transforms[0].header.stamp.to_sec()
    return msg.header.stamp.to_sec()


class SimNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_sim_node", anonymous=True)
        cls.rate = rospy.get_param("~camera_rate")
        cls.msgs = {t: [] for t in TOPICS}
        cls.lock = threading.Lock()
        cls.subs = [rospy.Subscriber(t, c, cls._store(t), queue_size=100, buff_size=2 ** 24) for t, c in TOPICS.items()]

    @classmethod
    def _store(cls, topic):
        def cb(msg):
            with cls.lock:
                cls.msgs[topic].append(msg)
        return cb

    def wait_for(self, predicate, timeout, what):
        deadline = rospy.get_rostime().to_sec() + timeout
        while not predicate():
            if rospy.is_shutdown() or rospy.get_rostime().to_sec() > deadline:
                self.fail(f"timed out after {timeout} s waiting for {what}")
            rospy.sleep(0.1)

    def _reports_and_state(self):
        """(the execution reports from now on, how many came latched, the newest joint state)."""
        self.wait_for(lambda: len(self.msgs["/joint_states"]) > 0, 60.0, "/joint_states")
        reports = []
        rospy.Subscriber("/sim/execution_report", ExecutionReport, reports.append)
        rospy.sleep(1.0)  # the latched report of an earlier test arrives first
        with self.lock:
            return reports, len(reports), self.msgs["/joint_states"][-1]

    def test_1_topics_arrive_at_their_rates(self):
        self.wait_for(lambda: all(len(self.msgs[t]) >= 5 for t in CAMERA), 120.0, "5 frames on every camera topic")
        with self.lock:
            snapshot = {t: list(v) for t, v in self.msgs.items()}
        for topic in TOPICS:
            self.assertGreater(len(snapshot[topic]), 0, topic)
        for topic in CAMERA:
            stamps = np.array([stamp_of(m) for m in snapshot[topic]])
            gaps = np.diff(stamps)
            self.assertTrue(np.all(gaps > 0), f"{topic} stamps must increase")
            # frames come every 1/rate of sim time (the renderer may skip one when it is slower)
            self.assertAlmostEqual(float(np.median(gaps)), 1.0 / self.rate, delta=0.5 / self.rate, msg=topic)
        js = np.array([stamp_of(m) for m in snapshot["/joint_states"]])
        self.assertAlmostEqual(float(np.median(np.diff(js))), 1.0 / 50.0, delta=0.005)
        left = msg_to_image(snapshot["/multisense/left/image_rect_color"][-1], ("rgb8",))
        self.assertEqual(left.shape, (170, 320, 3))
        depth = depth_to_meters(snapshot["/multisense/depth"][-1])
        labels = msg_to_image(snapshot["/sim/material_labels"][-1], ("mono8",))
        floor = np.isin(labels, [8, 13])
        self.assertGreater(floor.mean(), 0.3)
        self.assertTrue(np.all(np.isfinite(depth[floor])) and np.all((depth[floor] > 0.2) & (depth[floor] < 5.0)))
        info = snapshot["/multisense/right/camera_info"][-1]
        self.assertAlmostEqual(-info.P[3] / info.P[0], 0.07, places=6)
        # the driver's layout: every depth source gives the same depth (within its quantization), the
        # compressed colour decodes to the raw one (within JPEG's error)
        layout = ("/multisense/depth", "/multisense/openni_depth", "/multisense/left/disparity",
                  "/multisense/left/disparity_image", "/multisense/left/image_rect_color/compressed",
                  "/multisense/left/image_rect_color")
        stamp = max(set.intersection(*({round(stamp_of(m), 6) for m in snapshot[t]} for t in layout)))
        same = {t: next(m for m in snapshot[t] if round(stamp_of(m), 6) == stamp) for t in layout}
        depth = depth_to_meters(same["/multisense/depth"])
        labels = msg_to_image(next(m for m in snapshot["/sim/material_labels"] if round(stamp_of(m), 6) == stamp),
                              ("mono8",))
        floor = np.isin(labels, [8, 13])
        fx, baseline = info.P[0], -info.P[3] / info.P[0]
        for source, topic, tol in (("openni_depth", "/multisense/openni_depth", lambda z: 0.0006),
                                   ("disparity", "/multisense/left/disparity", lambda z: z * z / (16 * fx * baseline)),
                                   ("disparity_image", "/multisense/left/disparity_image", lambda z: 1e-4 * z)):
            other = depth_meters(source, same[topic], fx, baseline)
            np.testing.assert_array_less(np.abs(other[floor] - depth[floor]), tol(depth[floor]) + 1e-6)
        jpeg = color_array(same["/multisense/left/image_rect_color/compressed"])
        raw = msg_to_image(same["/multisense/left/image_rect_color"], ("rgb8",))
        self.assertLess(float(np.abs(jpeg.astype(float) - raw).mean()), 6.0)
        frames = {t.child_frame_id for t in snapshot["/tf"][-1].transforms}
        self.assertTrue({"odom", "base_link", "l_sole", "r_sole", "multisense/left_camera_optical_frame"} <= frames)

    def test_2_executes_a_trajectory(self):
        self.wait_for(lambda: len(self.msgs["/joint_states"]) > 0, 60.0, "/joint_states")
        reports, contacts, soles = [], [], []
        rospy.Subscriber("/sim/execution_report", ExecutionReport, reports.append)
        rospy.Subscriber("/friction/contact_observations", ContactObservations, contacts.append)
        rospy.Subscriber("/sim/sole_states", SoleStates, soles.append, queue_size=500)
        with self.lock:
            js = self.msgs["/joint_states"][-1]
        pub = rospy.Publisher("/whole_body_trajectory", JointTrajectory, queue_size=1, latch=True)
        bent = list(js.position)
        for name in ("l_shoulder_pitch", "r_shoulder_pitch"):
            bent[js.name.index(name)] -= 0.5  # raise both arms a little and bring them back
        traj = JointTrajectory(joint_names=list(js.name), points=[
            JointTrajectoryPoint(positions=list(js.position), time_from_start=rospy.Duration(0.0)),
            JointTrajectoryPoint(positions=bent, time_from_start=rospy.Duration(1.0)),
            JointTrajectoryPoint(positions=list(js.position), time_from_start=rospy.Duration(2.0))])
        bad = JointTrajectory(joint_names=["no_such_joint"], points=traj.points[:1])
        pub.publish(bad)  # dropped with an error; the node keeps running
        rospy.sleep(0.5)
        pub.publish(traj)
        self.wait_for(lambda: len(reports) > 0, 90.0, "/sim/execution_report")
        self.assertFalse(reports[-1].fell, reports[-1].fall_reason)
        self.assertLess(reports[-1].max_slip, 1e-3)
        self.assertGreaterEqual(reports[-1].duration, 2.0)
        # the feet stood through it: one footstep each, found from the contact forces alone, at the
        # scenario's start soles (map frame), held
        self.wait_for(lambda: len(contacts) > 0, 10.0, "/friction/contact_observations")
        obs = contacts[-1]
        self.assertEqual(obs.header.frame_id, "map")
        self.assertEqual(sorted(c.foot for c in obs.contacts), ["l", "r"])
        start = load_scenario(SCENARIO_DIR / "lab_wood_ceramic.yaml").start
        for c in obs.contacts:
            want = start.left if c.foot == "l" else start.right
            self.assertLess(np.hypot(c.sole.x - want.x, c.sole.y - want.y), 0.03, (c.sole, want))
            self.assertFalse(c.slipped)
            self.assertLessEqual(c.touchdown, c.liftoff)
            self.assertGreaterEqual(c.liftoff.to_sec() - c.touchdown.to_sec(), 1.9)
            self.assertLess(c.measured_rcof, 0.3)
            self.assertEqual(len(c.probabilities), 0)  # the sim holds no map
        # while it ran, the contact estimator's view at ~100 Hz: both soles loaded since their first
        # touch-down, still, and with a held force ratio once the 50 ms window is full
        during = [m for m in soles if m.header.stamp <= reports[-1].header.stamp]
        self.assertGreater(len(during), 100, "too few /sim/sole_states while the trajectory ran")
        last = during[-1]
        self.assertEqual(sorted(s.foot for s in last.soles), ["l", "r"])
        self.assertAlmostEqual(last.load_share, 0.3)
        for s in last.soles:
            self.assertTrue(s.loaded)
            self.assertGreaterEqual(s.touchdown, 1)
            self.assertLess(s.slip, 1e-3)
            self.assertTrue(0.0 <= s.held_ratio < 0.3, s.held_ratio)

    def test_3_moves_the_head_without_an_execution_report(self):
        reports, before, js = self._reports_and_state()
        neck = js.name.index("neck_pitch")
        start = js.position[neck]

        def neck_at(target):
            with self.lock:
                return abs(self.msgs["/joint_states"][-1].position[neck] - target) < 0.03
        pub = rospy.Publisher("/head_trajectory", JointTrajectory, queue_size=1, latch=True)
        self.wait_for(lambda: pub.get_num_connections() > 0, 30.0, "the sim to subscribe /head_trajectory")
        legs = JointTrajectory(joint_names=["neck_pitch", "l_knee_pitch"], points=[
            JointTrajectoryPoint(positions=[start - 0.4, 1.0], time_from_start=rospy.Duration(0.5))])
        pub.publish(legs)  # names a leg joint: dropped with an error
        rospy.sleep(1.5)
        self.assertTrue(neck_at(start), "a head trajectory naming a leg joint moved the neck")
        pub.publish(JointTrajectory(joint_names=["neck_pitch"], points=[
            JointTrajectoryPoint(positions=[start], time_from_start=rospy.Duration(0.0)),
            JointTrajectoryPoint(positions=[start - 0.4], time_from_start=rospy.Duration(0.5))]))
        self.wait_for(lambda: neck_at(start - 0.4), 30.0, "the neck to pitch up by 0.4 rad")
        rospy.sleep(1.0)
        self.assertEqual(len(reports), before, "a head motion must not publish an execution report")

    def test_4_a_trajectory_with_the_running_ones_stamp_is_spliced_in(self):
        """The receding-horizon contract: a trajectory's time 0 is its stamp (one ahead is waited
        for); one with the running trajectory's stamp replaces it from now on when it agrees up to
        now, and one that does not is dropped while the running one goes on."""
        reports, before, js = self._reports_and_state()
        arm = js.name.index("l_shoulder_pitch")
        base = list(js.position)

        def trajectory(stamp, *keys):
            """(time [s], left shoulder offset [rad]) key points of a 4 s trajectory."""
            msg = JointTrajectory(joint_names=list(js.name))
            msg.header.stamp = stamp
            for t, d in keys:
                q = list(base)
                q[arm] += d
                msg.points.append(JointTrajectoryPoint(positions=q, time_from_start=rospy.Duration.from_sec(t)))
            return msg

        stamp = rospy.Time.now() + rospy.Duration(1.0)  # ahead: the sim waits for it
        pub = rospy.Publisher("/whole_body_trajectory", JointTrajectory, queue_size=5, latch=True)
        rospy.sleep(0.5)
        pub.publish(trajectory(stamp, (0.0, 0.0), (4.0, 0.0)))
        rospy.sleep(0.6)

        def arm_at(target):
            with self.lock:
                return abs(self.msgs["/joint_states"][-1].position[arm] - (base[arm] + target)) < 0.03
        rospy.sleep(1.5)  # 1 s into the walk
        # disagrees with the running one already (at 0.5 s): dropped, the running one goes on
        pub.publish(trajectory(stamp, (0.0, 0.0), (0.5, -0.3), (4.0, -0.3)))
        rospy.sleep(1.0)
        self.assertTrue(arm_at(0.0), "a replan that disagrees with the past was spliced in")
        # agrees up to 4 s (the walk is ~2.6 s in), then raises the arm: spliced in
        pub.publish(trajectory(stamp, (0.0, 0.0), (4.0, 0.0), (5.0, -0.4), (6.0, -0.4)))
        self.wait_for(lambda: len(reports) > before, 60.0, "the execution report of the spliced walk")
        self.assertTrue(arm_at(-0.4), "the spliced trajectory did not take over")
        self.assertGreaterEqual(reports[-1].duration, 6.5)  # the spliced one's 6 s (+ settling), not the first's 4 s
        self.assertEqual(len(reports), before + 1, "a splice is one walk: one execution report")


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "sim_node", SimNodeTest, sys.argv)
