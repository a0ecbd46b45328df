#!/usr/bin/env python3
"""rostest: a footstep plan on /footstep_plan becomes a /whole_body_trajectory; a failed plan
gives a clear status and no trajectory."""

import sys
import time
import unittest

import rospy
import rostest
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from friction_walk.msg import FootstepPlan
from friction_walk.planning.footsteps import FootstepPlan as Plan
from friction_walk.ros.footstep_planner_node import plan_to_msg
from friction_walk.wholebody.plans import straight_plan


def wait(predicate, timeout):
    deadline = time.time() + timeout
    while not predicate() and time.time() < deadline and not rospy.is_shutdown():
        time.sleep(0.1)
    return predicate()


class WholeBodyNodeTest(unittest.TestCase):
    def test_plan_becomes_a_trajectory(self):
        rospy.init_node("test_wholebody_node", anonymous=True)
        trajs, status = [], []
        rospy.Subscriber("/whole_body_trajectory", JointTrajectory, trajs.append)
        rospy.Subscriber("/whole_body_status", String, lambda m: status.append(m.data))
        pub = rospy.Publisher("/footstep_plan", FootstepPlan, queue_size=1, latch=True)
        self.assertTrue(wait(lambda: pub.get_num_connections() > 0, 60), "the node did not subscribe")
        pub.publish(plan_to_msg(Plan(False, reason="goal on cloth"), "map"))
        self.assertTrue(wait(lambda: status, 30), "no status for a failed plan")
        self.assertTrue(status[-1].startswith("failed") and "goal on cloth" in status[-1], status[-1])
        self.assertEqual(trajs, [])
        plan = straight_plan(3)
        pub.publish(plan_to_msg(plan, "map"))
        self.assertTrue(wait(lambda: trajs, 120), "no trajectory")
        traj = trajs[-1]
        self.assertEqual(len(traj.joint_names), 24)
        self.assertGreater(len(traj.points), 100)
        times = [p.time_from_start.to_sec() for p in traj.points]
        self.assertTrue(all(b > a for a, b in zip(times, times[1:])))
        self.assertGreaterEqual(times[-1], plan.duration)
        self.assertTrue(status[-1].startswith("ok"), status[-1])


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "wholebody_node", WholeBodyNodeTest, sys.argv)
