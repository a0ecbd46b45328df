#!/usr/bin/env python3
"""rostest: /robot_description parses into the 24-joint humanoid and /joint_states arrive."""

import sys
import unittest
import xml.etree.ElementTree as ET

import rospy
import rostest
from sensor_msgs.msg import JointState

from friction_walk.model.robot import RobotModel


class RobotDescriptionTest(unittest.TestCase):
    def setUp(self) -> None:
        rospy.init_node("test_robot_description", anonymous=True)
        self.expected = rospy.get_param("~expected_actuated_joints")

    def test_description_parses(self) -> None:
        xml = rospy.get_param("/robot_description")
        root = ET.fromstring(xml)
        revolute = [j.get("name") for j in root.iter("joint") if j.get("type") == "revolute"]
        self.assertEqual(len(revolute), self.expected)
        robot = RobotModel(urdf_xml=xml)
        self.assertEqual(len(robot.joint_names), self.expected)
        self.assertEqual(sorted(robot.joint_names), sorted(revolute))
        self.assertAlmostEqual(robot.mass, 63.9, places=6)

    def test_joint_states_arrive(self) -> None:
        received = []
        sub = rospy.Subscriber("/joint_states", JointState, received.append)
        deadline = rospy.Time.now() + rospy.Duration(20.0)
        while len(received) < 10 and rospy.Time.now() < deadline and not rospy.is_shutdown():
            rospy.sleep(0.05)
        sub.unregister()
        self.assertGreaterEqual(len(received), 10, "fewer than 10 /joint_states messages in 20 s")
        msg = received[-1]
        self.assertEqual(len(msg.name), self.expected)
        self.assertEqual(len(msg.position), self.expected)
        robot = RobotModel(urdf_xml=rospy.get_param("/robot_description"))
        for name, value in zip(msg.name, msg.position):
            i = robot.joint_names.index(name)
            self.assertGreaterEqual(value, robot.limits.lower[i] - 1e-9, name)
            self.assertLessEqual(value, robot.limits.upper[i] + 1e-9, name)
        stamps = [m.header.stamp.to_sec() for m in received]
        self.assertTrue(all(b > a for a, b in zip(stamps, stamps[1:])), "stamps do not increase")


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "robot_description", RobotDescriptionTest, sys.argv)
