#!/usr/bin/env python3
"""rostest: the planner node plans on a published cloud, and reports an unreachable goal clearly,
writing the failed request to ``~failed_plan_dir``, from which the library plans it again."""

import shutil
import sys
import unittest
from pathlib import Path

import rospy
import rostest
from geometry_msgs.msg import Pose2D
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.plan_request import load_plan_request, replan
from friction_walk.planning.sole_polygon import zero_friction_materials, zero_friction_share
from friction_walk.ros.cloud_conversions import cloud_to_msg
from friction_walk.scenario import FootPose, load_scenario
from friction_walk.srv import PlanFootsteps


def pose(x, y, yaw=0.0):
    return Pose2D(x=x, y=y, theta=yaw)


class FootstepPlannerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_footstep_planner", anonymous=True)
        cls.scenario = load_scenario(SCENARIO_DIR / "lab_cloth.yaml")
        cloud = cloud_to_msg(ground_truth_cloud(cls.scenario), rospy.Time.now())
        cls.pub = rospy.Publisher("/friction/cloud", PointCloud2, queue_size=1, latch=True)
        cls.markers = []
        rospy.Subscriber("/footstep_markers", MarkerArray, cls.markers.append)
        rospy.wait_for_service("/footstep_planner/plan", timeout=60.0)
        cls.plan = rospy.ServiceProxy("/footstep_planner/plan", PlanFootsteps)
        cls.pub.publish(cloud)
        rospy.sleep(3.0)  # the node converts the cloud

    def test_plans_around_the_cloth(self):
        s, g = self.scenario.start, self.scenario.goal
        res = self.plan(pose(s.left.x, s.left.y), pose(s.right.x, s.right.y), pose(g.left.x, g.left.y),
                        pose(g.right.x, g.right.y), "", 0.0, 0.0).plan
        self.assertTrue(res.plan_found, res.reason)
        self.assertGreater(len(res.stances), 10)
        self.assertEqual(res.header.frame_id, "map")
        for st in res.stances:
            for inside, p in ((st.left_in_contact, st.left), (st.right_in_contact, st.right)):
                if inside:  # the whole sole polygon (1 cm grid), not its centre
                    foot = FootPose(p.x, p.y, p.theta)
                    self.assertEqual(zero_friction_share(self.scenario, foot), 0.0,
                                     f"a sole at ({p.x:.3f}, {p.y:.3f}, {p.theta:.2f}) on "
                                     f"{zero_friction_materials(self.scenario, foot)}")
        deadline = rospy.Time.now() + rospy.Duration(10.0)
        while not self.markers and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        self.assertTrue(self.markers and len(self.markers[-1].markers) > 10)

    def test_unreachable_goal_gives_a_clear_status(self):
        s = self.scenario.start
        res = self.plan(pose(s.left.x, s.left.y), pose(s.right.x, s.right.y), pose(0.55, -0.15), pose(0.55, -0.35),
                        "", 0.0, 0.0).plan
        self.assertFalse(res.plan_found)
        self.assertIn("is on cloth", res.reason)
        folder = Path(rospy.get_param("~failed_plan_dir"))
        try:
            files = sorted(folder.glob("failed_plan_*.npz"))
            self.assertEqual(len(files), 1, f"failed requests written: {files}")
            request = load_plan_request(files[0])
            self.assertEqual((request.reason, request.goal.left.x, request.goal.right.y), (res.reason, 0.55, -0.35))
            self.assertEqual(request.settings["time_budget"], 90.0)
            self.assertGreater(len(request.cloud.xyz), 10000)
            self.assertEqual(replan(request).reason, res.reason)
        finally:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "footstep_planner", FootstepPlannerTest, sys.argv)
