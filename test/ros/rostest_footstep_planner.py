#!/usr/bin/env python3
"""rostest: the planner node plans on a published cloud, and reports an unreachable goal clearly,
writing the failed request to ``~failed_plan_dir``, from which the library plans it again; its
``~check`` judges a running plan's steps on the map (the plan holds; a sole moved onto the cloth
breaks the step onto it; a malformed request is answered, not crashed on)."""

import copy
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
from friction_walk.srv import CheckFootsteps, PlanFootsteps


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
        cls.check = rospy.ServiceProxy("/footstep_planner/check", CheckFootsteps)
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

    def test_check_judges_a_running_plan_on_the_map(self):
        s, g = self.scenario.start, self.scenario.goal
        res = self.plan(pose(s.left.x, s.left.y), pose(s.right.x, s.right.y), pose(g.left.x, g.left.y),
                        pose(g.right.x, g.right.y), "", 0.0, 0.0).plan
        self.assertTrue(res.plan_found, res.reason)
        stances = list(res.stances)
        held = self.check(stances=stances[2:])
        self.assertEqual(held.broken, -1, held.reason)
        self.assertGreater(held.map_stamp.to_sec(), 0.0)
        # a sole that lands later, moved onto the cloth (with the Q the plan read where it was)
        cloth = next(p for p in self.scenario.floor if p.material == "cloth")
        j = next(k for k in range(4, len(stances))
                 if stances[k].right_in_contact and not stances[k - 1].right_in_contact)
        moved = copy.deepcopy(stances)
        for k in range(j, len(moved)):
            if moved[k].right_in_contact and (moved[k].right.x, moved[k].right.y) == (stances[j].right.x,
                                                                                     stances[j].right.y):
                moved[k].right.x, moved[k].right.y = sum(cloth.x) / 2.0, sum(cloth.y) / 2.0
        broken = self.check(stances=moved[2:], first=2)
        self.assertEqual(broken.broken, j - 1 - 2, broken.reason)  # into the stances sent
        self.assertIn(f"the right sole of stance {j}", broken.reason)  # numbered as in the running plan
        bad = copy.deepcopy(stances[:3])
        bad[1].left_in_contact = bad[1].right_in_contact = False  # a stance with no foot down
        answer = self.check(stances=bad)
        self.assertEqual(answer.broken, -1)
        self.assertTrue(answer.reason.startswith("not checked:"), answer.reason)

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
