#!/usr/bin/env python3
"""rostest: bringup.launch on lab_cloth — camera -> perception (SegNet, or the sim's true labels) -> head scan,
friction map -> plan -> whole body -> the robot walks around the cloth to the goal."""

import sys
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from std_msgs.msg import String

from friction_walk.model.dimensions import sole_size
from friction_walk.msg import ExecutionReport, FootstepPlan
from friction_walk.scenario import FootPose, load_scenario


class BringupTest(unittest.TestCase):
    def test_walks_around_the_cloth_to_the_goal(self):
        rospy.init_node("test_bringup", anonymous=True)
        scenario = load_scenario(rospy.get_param("~scenario"))
        plans, reports = [], []
        rospy.Subscriber("/footstep_plan", FootstepPlan, plans.append)
        rospy.Subscriber("/sim/execution_report", ExecutionReport, reports.append)
        status = []  # the mission's last word: "failed: ..." once it has given up (no report will come)
        rospy.Subscriber("/mission/status", String, lambda m: status.append(m.data))
        buffer = tf2_ros.Buffer()
        tf2_ros.TransformListener(buffer)
        deadline = time.time() + 540.0  # wall time: the whole system shares two cores
        while (not reports and not (status and status[-1].startswith("failed: ")) and time.time() < deadline
               and not rospy.is_shutdown()):
            time.sleep(0.5)
        self.assertTrue(plans, "no footstep plan was published")
        plan = plans[-1]
        self.assertTrue(plan.plan_found, plan.reason)
        self.assertTrue(reports, "the robot never finished a trajectory")
        report = reports[-1]
        self.assertFalse(report.fell, report.fall_reason)
        self.assertLess(report.max_slip, 0.01)
        for st in plan.stances:
            for down, p in ((st.left_in_contact, st.left), (st.right_in_contact, st.right)):
                if down:
                    c = FootPose(p.x, p.y, p.theta).corners(sole_size())
                    self.assertFalse(np.any(scenario.material_at(c[:, 0], c[:, 1]) == 9), "a sole on the cloth")
        for link, goal in (("l_sole", scenario.goal.left), ("r_sole", scenario.goal.right)):
            t = buffer.lookup_transform("map", link, rospy.Time(0), rospy.Duration(5.0)).transform.translation
            self.assertLess(np.hypot(t.x - goal.x, t.y - goal.y), 0.05, f"{link} is not at the goal")


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "bringup_lab_cloth", BringupTest, sys.argv)
