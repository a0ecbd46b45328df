#!/usr/bin/env python3
"""rostest: replaying a bag fixture with `rosbag play` delivers every topic it holds."""

import sys
import unittest

import rosbag
import rospy
import rostest
from rospy.msg import AnyMsg


class BagReplayTest(unittest.TestCase):
    def test_every_topic_arrives(self):
        rospy.init_node("test_bag_replay", anonymous=True)
        with rosbag.Bag(rospy.get_param("~bag")) as bag:
            counts = {t: i.message_count for t, i in bag.get_type_and_topic_info().topics.items()}
        self.assertIn("/multisense/left/image_rect_color", counts)
        got = {t: 0 for t in counts}

        def make(topic):
            def cb(_msg):
                got[topic] += 1
            return cb
        subs = [rospy.Subscriber(t, AnyMsg, make(t), queue_size=100, buff_size=2 ** 24) for t in counts]
        deadline = rospy.Time.now() + rospy.Duration(40.0)
        while any(got[t] < n for t, n in counts.items()) and rospy.Time.now() < deadline and not rospy.is_shutdown():
            rospy.sleep(0.1)
        for s in subs:
            s.unregister()
        self.assertEqual(got, counts)


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "bag_replay", BagReplayTest, sys.argv)
