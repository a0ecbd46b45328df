#!/usr/bin/env python3
"""rostest: ~friction_closing reaches the planner node (on ~sole_friction minimum, the only rule it
goes with); it plans through segmentation specks, but not onto the cloth (no part of any sole
polygon), where the node without it finds a speck under the start foot. A closing asked for with
the sole mixture stops the node at start-up."""

import sys
import unittest

import numpy as np
import rospy
import rostest
from geometry_msgs.msg import Pose2D
from sensor_msgs.msg import PointCloud2

from friction_walk.cloud import FrictionCloud
from friction_walk.paths import SCENARIO_DIR
from friction_walk.planning.config import load_planner_config
from friction_walk.planning.ground_truth import ground_truth_cloud
from friction_walk.planning.sole_polygon import zero_friction_materials, zero_friction_share
from friction_walk.ros.cloud_conversions import cloud_to_msg
from friction_walk.scenario import FootPose, load_scenario
from friction_walk.srv import PlanFootsteps

SPECK_PITCH = 0.06  # [m] a 2 cm square of friction 0 every 6 cm: under every sole, thinner than 2 x 3 cm


def speckled(cloud: FrictionCloud) -> FrictionCloud:
    x, y = cloud.xyz[:, 0], cloud.xyz[:, 1]
    speck = ((np.mod(x, SPECK_PITCH) < 0.02) & (np.mod(y, SPECK_PITCH) < 0.02))
    q = np.where(speck, 0.0, cloud.friction_quantile).astype(np.float32)
    return FrictionCloud(cloud.xyz, cloud.rgb, cloud.material, cloud.friction_mean, q, cloud.frame_id, cloud.stamp)


def pose(f):
    return Pose2D(x=f.x, y=f.y, theta=f.yaw)


class FrictionClosingTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_footstep_planner_closing", anonymous=True)
        cls.scenario = load_scenario(SCENARIO_DIR / "lab_cloth.yaml")
        cls.pub = rospy.Publisher("/friction/cloud", PointCloud2, queue_size=1, latch=True)
        for name in ("planner_closed", "planner_raw", "planner_physical"):
            rospy.wait_for_service(f"/{name}/plan", timeout=60.0)
        cls.pub.publish(cloud_to_msg(speckled(ground_truth_cloud(cls.scenario)), rospy.Time.now()))
        rospy.sleep(3.0)  # the nodes convert the cloud

    def plan(self, node):
        s, g = self.scenario.start, self.scenario.goal
        return rospy.ServiceProxy(f"/{node}/plan", PlanFootsteps)(pose(s.left), pose(s.right), pose(g.left),
                                                                   pose(g.right), "", 0.0, 0.0).plan

    def test_the_closed_planner_goes_around_the_cloth_through_the_specks(self):
        res = self.plan("planner_closed")
        self.assertTrue(res.plan_found, res.reason)
        for st in res.stances:
            for down, p in ((st.left_in_contact, st.left), (st.right_in_contact, st.right)):
                if down:  # the whole sole polygon (1 cm grid), not its centre
                    foot = FootPose(p.x, p.y, p.theta)
                    self.assertEqual(zero_friction_share(self.scenario, foot), 0.0,
                                     f"a sole at ({p.x:.3f}, {p.y:.3f}, {p.theta:.2f}) on "
                                     f"{zero_friction_materials(self.scenario, foot)}")

    def test_the_oracle_parameter_reaches_the_node(self):
        tables, physical = self.plan("planner_closed"), self.plan("planner_physical")
        self.assertTrue(tables.plan_found and physical.plan_found, physical.reason)
        # the same chance constraints, other oracles: each plan's timings come from its own oracle's
        # candidates (the tables' fast gait starts at 0.25 s phases, the physical model's at 0.5 s)
        table_timings = set(load_planner_config().oracle_grid.timings)
        model_timings = set(load_planner_config().oracle.timings)
        for plan, allowed in ((tables, table_timings), (physical, model_timings)):
            used = {round(t, 6) for st in plan.stances for t in st.timing}
            self.assertTrue(used <= {round(t, 6) for t in allowed}, (used, allowed))
        self.assertLess(min(t for st in tables.stances for t in st.timing), min(model_timings))
        self.assertNotAlmostEqual(tables.cost, physical.cost, delta=0.02 * physical.cost)

    def test_a_closing_on_the_sole_mixture_is_refused_at_start_up(self):
        """~friction_closing closes per-point quantiles before a minimum: with ~sole_friction mixture
        the node ends at start-up with one line (the others have been serving for seconds by now)."""
        import rosnode

        self.assertNotIn("/planner_closing_on_mixture", rosnode.get_node_names())
        with self.assertRaises(rospy.ROSException):
            rospy.wait_for_service("/planner_closing_on_mixture/plan", timeout=1.0)

    def test_without_closing_a_speck_under_the_start_foot_stops_the_plan(self):
        res = self.plan("planner_raw")
        self.assertFalse(res.plan_found)
        self.assertIn("friction quantile 0.00", res.reason)


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "footstep_planner_closing", FrictionClosingTest, sys.argv)
