#!/usr/bin/env python3
"""rostest: the footstep planner node with ~friction_memory learns executed footsteps from
/friction/contact_observations (the class mixture under each sole from its own map), saves the
memory, shows it in rviz markers, and plans the next walk off the place that slipped."""

import math
import sys
import unittest
from pathlib import Path

import rospy
import rostest
from geometry_msgs.msg import Pose2D
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

from friction_walk.knowledge.friction_memory import FrictionMemory
from friction_walk.msg import ContactObservation, ContactObservations
from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.ros.cloud_conversions import cloud_to_msg
from friction_walk.scenario import load_scenario
from friction_walk.srv import PlanFootsteps


def pose(x, y, yaw=0.0):
    return Pose2D(x=x, y=y, theta=yaw)


def soles(plan):
    """The plan's distinct footsteps (foot, x, y, yaw)."""
    out = []
    for st in plan.stances:
        for foot, inside, p in (("l", st.left_in_contact, st.left), ("r", st.right_in_contact, st.right)):
            key = (foot, round(p.x, 4), round(p.y, 4), round(p.theta, 4))
            if inside and key not in out:
                out.append(key)
    return out


class FootstepPlannerMemoryTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_footstep_planner_memory", anonymous=True)
        cls.scenario = load_scenario(SCENARIO_DIR / "wet_ceramic.yaml")
        cls.file = Path(rospy.get_param("/footstep_planner/friction_memory"))
        cls.markers = []
        rospy.Subscriber("/footstep_planner/memory_markers", MarkerArray, cls.markers.append)
        cls.pub_cloud = rospy.Publisher("/friction/cloud", PointCloud2, queue_size=1, latch=True)
        cls.pub_obs = rospy.Publisher("/friction/contact_observations", ContactObservations, queue_size=5)
        rospy.wait_for_service("/footstep_planner/plan", timeout=90.0)
        cls.plan_srv = rospy.ServiceProxy("/footstep_planner/plan", PlanFootsteps)
        cls.pub_cloud.publish(cloud_to_msg(ground_truth_cloud(cls.scenario), rospy.Time.now()))
        rospy.sleep(3.0)  # the node fuses the cloud

    @classmethod
    def tearDownClass(cls):
        cls.file.unlink(missing_ok=True)

    def plan(self):
        s, g = self.scenario.start, self.scenario.goal
        return self.plan_srv(pose(s.left.x, s.left.y), pose(s.right.x, s.right.y), pose(g.left.x, g.left.y),
                             pose(g.right.x, g.right.y), "", 0.0, 0.0).plan

    def test_a_slip_is_learned_and_the_next_plan_keeps_off_the_place(self):
        first = self.plan()
        self.assertTrue(first.plan_found, first.reason)
        steps = soles(first)
        wet = [s for s in steps if self.scenario.friction_at([s[1]], [s[2]])[0] < 0.3]
        self.assertTrue(wet, f"the first plan should cross the wet tiles (they look dry): {steps}")
        slipped = wet[0]
        # what the sim would measure: every footstep held at 0.15, the first on the wet tiles slid at 0.2
        bad = ContactObservations()
        bad.header.frame_id = "map"
        bad.contacts = [ContactObservation(foot="x", sole=pose(0.0, 0.0), measured_rcof=0.1)]
        self.pub_obs_wait()
        self.pub_obs.publish(bad)  # dropped with one line; the node keeps running
        msg = ContactObservations()
        msg.header.frame_id, msg.header.stamp = "map", rospy.Time.now()
        for s in steps:
            hit = s == slipped
            msg.contacts.append(ContactObservation(foot=s[0], sole=pose(s[1], s[2], s[3]),
                                                   measured_rcof=0.2 if hit else 0.15, slip=0.008 if hit else 0.0,
                                                   slipped=hit))
        self.pub_obs.publish(msg)
        deadline = rospy.Time.now() + rospy.Duration(30.0)
        while not (self.markers and self.markers[-1].markers[0].action == Marker.ADD) and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        self.assertTrue(self.markers, "no /footstep_planner/memory_markers")
        caps, touched = self.markers[-1].markers
        self.assertEqual(caps.action, Marker.ADD)
        self.assertGreater(len(touched.points), len(steps))
        memory = FrictionMemory.load(self.file)
        self.assertEqual(len(memory.observations), len(steps))
        self.assertEqual(sum(o.slipped for o in memory.observations), 1)

        second = self.plan()
        self.assertTrue(second.plan_found, second.reason)
        for foot, x, y, _ in soles(second):
            self.assertGreater(math.hypot(x - slipped[1], y - slipped[2]), 0.1,
                               f"the second plan puts the {foot} sole at ({x:.2f}, {y:.2f}), where it slipped")

    def pub_obs_wait(self):
        deadline = rospy.Time.now() + rospy.Duration(10.0)
        while self.pub_obs.get_num_connections() == 0 and rospy.Time.now() < deadline:
            rospy.sleep(0.1)


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "footstep_planner_memory", FootstepPlannerMemoryTest, sys.argv)
