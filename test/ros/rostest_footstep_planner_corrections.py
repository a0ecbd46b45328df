#!/usr/bin/env python3
"""rostest: an operator corrects the map. The lab cloth reads as carpet (the model's mistake, made
here by relabelling the cloth of the published cloud), so the first plan steps on it; the operator
sets the region to cloth with /friction/set_region_material and the next plan goes around it. Bad
corrections are refused with one line and change nothing; "clear" removes them."""

import sys
import unittest
from dataclasses import replace

import rospy
import rostest
from geometry_msgs.msg import Point32, PointStamped, PolygonStamped, Pose2D
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.sole_polygon import zero_friction_share
from friction_walk.ros.cloud_conversions import cloud_to_msg
from friction_walk.scenario import FootPose, load_scenario
from friction_walk.srv import PlanFootsteps, SetRegionMaterial


def pose(x, y, yaw=0.0):
    return Pose2D(x=x, y=y, theta=yaw)


def region(vertices, frame="map"):
    msg = PolygonStamped()
    msg.header.frame_id = frame
    msg.polygon.points = [Point32(x=x, y=y, z=0.0) for x, y in vertices]
    return msg


class CorrectionsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_footstep_planner_corrections", anonymous=True)
        cls.scenario = load_scenario(SCENARIO_DIR / "lab_cloth.yaml")
        cls.cloth = next(p for p in cls.scenario.floor if p.material == "cloth")
        seen = replace(cls.scenario, floor=tuple(replace(p, material="carpet") if p is cls.cloth else p
                                                 for p in cls.scenario.floor))
        cls.markers = []
        rospy.Subscriber("/footstep_planner/correction_markers", MarkerArray, cls.markers.append)
        cls.pub = rospy.Publisher("/friction/cloud", PointCloud2, queue_size=1, latch=True)
        rospy.wait_for_service("/footstep_planner/plan", timeout=90.0)
        rospy.wait_for_service("/friction/set_region_material", timeout=10.0)
        cls.plan_srv = rospy.ServiceProxy("/footstep_planner/plan", PlanFootsteps)
        cls.correct = rospy.ServiceProxy("/friction/set_region_material", SetRegionMaterial)
        cls.pub.publish(cloud_to_msg(ground_truth_cloud(seen), rospy.Time.now()))
        rospy.sleep(3.0)

    def plan(self):
        s, g = self.scenario.start, self.scenario.goal
        res = self.plan_srv(pose(s.left.x, s.left.y), pose(s.right.x, s.right.y), pose(g.left.x, g.left.y),
                            pose(g.right.x, g.right.y), "", 0.0, 0.0).plan
        self.assertTrue(res.plan_found, res.reason)
        return res

    def on_cloth(self, plan) -> int:
        n = 0
        for st in plan.stances:
            for inside, p in ((st.left_in_contact, st.left), (st.right_in_contact, st.right)):
                n += inside and zero_friction_share(self.scenario, FootPose(p.x, p.y, p.theta)) > 0.0
        return n

    def regions_drawn(self) -> int:
        rospy.sleep(0.5)
        last = self.markers[-1].markers if self.markers else []
        return sum(m.type == Marker.LINE_STRIP for m in last)

    def test_a_an_operator_correction_turns_the_plan_around_the_cloth(self):
        self.assertGreater(self.on_cloth(self.plan()), 0, "seen as carpet, the cloth should be walked on")
        (x0, x1), (y0, y1) = self.cloth.x, self.cloth.y
        square = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        for vertices, material, frame, why in (
                (square, "velvet", "map", "unknown material"),
                ([(x0, y0), (x1, y1), (x1, y0), (x0, y1)], "cloth", "map", "intersects itself"),
                (square, "cloth", "odom", "frame 'odom'")):
            res = self.correct(region(vertices, frame), material)
            self.assertFalse(res.success)
            self.assertIn(why, res.message)
            self.assertNotIn("\n", res.message)
        self.assertEqual(self.regions_drawn(), 0)
        self.assertGreater(self.on_cloth(self.plan()), 0, "a refused correction changed the map")

        res = self.correct(region(square), "cloth")
        self.assertTrue(res.success, res.message)
        self.assertEqual(self.regions_drawn(), 1)
        self.assertEqual(self.on_cloth(self.plan()), 0)

        res = self.correct(region([]), "clear")
        self.assertTrue(res.success, res.message)
        self.assertIn("cleared 1 of 1", res.message)
        self.assertEqual(self.regions_drawn(), 0)

    def test_b_corners_clicked_in_rviz_become_a_correction(self):
        """rviz's Publish Point tool: four corners, then the first again, through the correction tool."""
        pub = rospy.Publisher("/clicked_point", PointStamped, queue_size=10)
        deadline = rospy.Time.now() + rospy.Duration(10.0)
        while pub.get_num_connections() == 0 and rospy.Time.now() < deadline:
            rospy.sleep(0.1)
        (x0, x1), (y0, y1) = self.cloth.x, self.cloth.y
        wrong = PointStamped()
        wrong.header.frame_id = "odom"
        pub.publish(wrong)  # dropped with a warning
        for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0 + 0.01, y0)):
            click = PointStamped()
            click.header.frame_id = "map"
            click.point.x, click.point.y = x, y
            pub.publish(click)
            rospy.sleep(0.2)
        deadline = rospy.Time.now() + rospy.Duration(15.0)
        while self.regions_drawn() != 1 and rospy.Time.now() < deadline:
            pass
        self.assertEqual(self.regions_drawn(), 1)
        self.assertEqual(self.on_cloth(self.plan()), 0)


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "footstep_planner_corrections", CorrectionsTest, sys.argv)
