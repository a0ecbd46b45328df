#!/usr/bin/env python3
"""rostest: bringup.launch on lab_cloth — camera -> perception (SegNet, or the sim's true labels) -> head scan,
friction map -> plan -> whole body -> execution.

``~expect`` = ``walk``: the robot walks around the cloth to the goal, without falling or slipping, and
no planned sole has any part of its polygon on zero-friction ground (planning/sole_polygon.py).
``~expect`` = ``refuse``: where the perception cannot vouch for the ground the mission must not walk:
it gives up after its attempts with the planner's reason, nothing is executed, and the robot stands
where it started (what the shipped SegNet gets here today; bringup_lab_cloth_segnet_refuses.test).
``~replanned`` (optional, default false): with ``walk``, the mission replanned while walking
(bringup.launch replan:=true) and at least one replan was joined on; every *executed* footstep (the
sim's /friction/contact_observations) is then checked against the world as it is at the end (the
scenario's changes applied: a towel dropped mid-walk), since the plans made before it dropped
held stances that were never walked.
``~alarm`` (optional, "slip" or "force"): with ``replanned``, the mission's execution monitor saw
that alarm live (the sim's /sim/sole_states) and acted on it: after a slip, a replan from the next
double support was asked for at once (``~slip_limit``, as the mission's); after a force alarm, the robot halted and planned on standing.
``~map_check`` (optional, default false): with ``replanned``, the mission's map check found the
running plan broken on a newer map and acted: replanned from an earlier double support ("replan N
(map)") or, with none far enough ahead, halted.
``~reason_contains`` (optional, a list or comma-separated words, e.g. "goal,water"): with ``refuse``, each
word must be in the mission's final "failed: ..." status or the last published plan's reason
(bringup_goal_on_water_segnet_refuses.test: the right refusal, not one at the start)."""

import sys
import time
import unittest

import numpy as np
import rospy
import rostest
import tf2_ros
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from friction_walk.model.dimensions import sole_size
from friction_walk.msg import ContactObservations, ExecutionReport, FootstepPlan
from friction_walk.planning.sole_polygon import zero_friction_materials, zero_friction_share
from friction_walk.scenario import FootPose, load_scenario


class BringupTest(unittest.TestCase):
    def test_bringup_on_the_lab_cloth(self):
        rospy.init_node("test_bringup", anonymous=True)
        scenario = load_scenario(rospy.get_param("~scenario"))
        expect = rospy.get_param("~expect", "walk")
        self.assertIn(expect, ("walk", "refuse"))
        words = rospy.get_param("~reason_contains", [])
        self.reason_words = [w.strip() for w in (words.split(",") if isinstance(words, str) else words) if w.strip()]
        plans, reports, clouds, trajectories = [], [], [], []
        rospy.Subscriber("/whole_body_trajectory", JointTrajectory, trajectories.append)
        rospy.Subscriber("/footstep_plan", FootstepPlan, plans.append)
        rospy.Subscriber("/sim/execution_report", ExecutionReport, reports.append)
        rospy.Subscriber("/friction/cloud", PointCloud2, lambda m: clouds.append(m.width * m.height))
        status = []  # the mission's last word: "failed: ..." once it has given up (no report will come)
        rospy.Subscriber("/mission/status", String, lambda m: status.append(m.data))
        self.replanned = bool(rospy.get_param("~replanned", False))
        self.contacts, self.wholebody_status = [], []
        rospy.Subscriber("/friction/contact_observations", ContactObservations, self.contacts.append)
        rospy.Subscriber("/whole_body_status", String, lambda m: self.wholebody_status.append(m.data))
        self.status = status
        buffer = tf2_ros.Buffer()
        tf2_ros.TransformListener(buffer)
        deadline = time.time() + 540.0  # wall time: the whole system shares two cores

        def over() -> bool:
            last = status[-1] if status else ""
            if self.replanned:  # a walk that halts short of the goal is tried again from where it stands
                return last.startswith(("walk done", "failed: no plan after ", "failed: no whole-body trajectory"))
            return bool(reports) or last.startswith("failed: ")
        while not over() and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.5)
        self.assertTrue(plans, "no footstep plan was published")
        self.assertTrue(clouds and max(clouds) > 0, "no friction cloud came from the camera")
        if expect == "walk":
            self._walked_around_the_cloth(scenario, plans[-1], reports, buffer)
        else:
            self._refused_to_walk(scenario, plans, trajectories, reports, status, buffer)

    def _walked_around_the_cloth(self, scenario, plan, reports, buffer):
        self.assertTrue(reports, "the robot never finished a trajectory")
        report = reports[-1]
        if self.replanned:
            deadline = time.time() + 30.0  # the walk's footsteps follow its report, with its stamp
            while not any(c.header.stamp >= report.header.stamp for c in self.contacts) and time.time() < deadline:
                time.sleep(0.2)
            slid = [f"{c.foot} at ({c.sole.x:.2f}, {c.sole.y:.2f}) {1e3 * c.slip:.0f} mm"
                    for c in self._executed() if c.slipped]
            self.assertFalse(report.fell, f"{report.fall_reason}; slipped: {slid}")
            self.assertLess(report.max_slip, 0.01, f"slipped: {slid}; mission: {self.status[-4:]}")
        self.assertFalse(report.fell, report.fall_reason)
        self.assertLess(report.max_slip, 0.01)
        if self.replanned:  # the last plan published may be a replan that found nothing: the walk went on
            self._replanned_around(scenario.at(float("inf")), buffer)
            return
        self.assertTrue(plan.plan_found, plan.reason)
        for k, st in enumerate(plan.stances):
            for down, p in ((st.left_in_contact, st.left), (st.right_in_contact, st.right)):
                if down:  # the whole sole polygon (1 cm grid), not its centre or corners
                    foot = FootPose(p.x, p.y, p.theta)
                    self.assertEqual(zero_friction_share(scenario, foot, sole_size()), 0.0,
                                     f"stance {k}: a sole at ({p.x:.3f}, {p.y:.3f}) on "
                                     f"{zero_friction_materials(scenario, foot, sole_size())}")
        self._soles_at(buffer, scenario.goal, 0.05, "the goal")

    def _replanned_around(self, world, buffer):
        joined = [s for s in self.wholebody_status if s.startswith("ok: replan")]
        self.assertTrue(joined, f"no replan was joined on; whole-body status: {self.wholebody_status[-3:]}")
        self.assertTrue(self._executed(), "no executed footsteps were published")
        for c in self._executed():
            foot = FootPose(c.sole.x, c.sole.y, c.sole.theta)
            self.assertEqual(zero_friction_share(world, foot, sole_size()), 0.0,
                             f"the {c.foot} sole touched down at ({c.sole.x:.3f}, {c.sole.y:.3f}) on "
                             f"{zero_friction_materials(world, foot, sole_size())}")
        self._soles_at(buffer, world.goal, 0.05, "the goal")
        deadline = time.time() + 10.0
        while not self.status[-1].startswith("walk done") and time.time() < deadline:
            time.sleep(0.2)
        self.assertTrue(self.status[-1].startswith("walk done"), self.status[-1])
        if rospy.get_param("~map_check", False):
            acted = [s for s in self.status if s.startswith("map check: ") and (" (map) from stance " in s or
                                                                                "; halting at " in s)]
            self.assertTrue(acted, f"the map check neither replanned nor halted; mission: {self.status[-8:]}")
        alarm = rospy.get_param("~alarm", "")
        if alarm:
            seen = [s for s in self.status if s.startswith("monitor: ")]
            self.assertTrue(seen, f"the monitor raised no alarm; mission: {self.status[-6:]}")
            if alarm == "slip":
                self.assertTrue(any("slid" in s and "(slip)" in s for s in seen), seen)
                limit = float(rospy.get_param("~slip_limit", 0.005))
                self.assertTrue(any(c.slip > limit for c in self._executed()), "no executed footstep slid")
            else:
                self.assertTrue(any("held force ratio" in s and "halting" in s for s in seen), seen)
                self.assertTrue(any("(stop)" in s for s in self.status), "no stop replan after the halt")
            self.assertNotIn("; 0 monitor alarms", self.status[-1])

    def _executed(self):
        """Every executed footstep the sim published for the walk (a slipping one at once, the others
        after the walk)."""
        return [c for m in self.contacts for c in m.contacts]

    def _refused_to_walk(self, scenario, plans, trajectories, reports, status, buffer):
        self.assertTrue(status and status[-1].startswith("failed: no plan after "), status[-1:] or "no status")
        self.assertIn("friction quantile", status[-1])  # the planner's one-line reason, passed on
        for word in self.reason_words:
            self.assertTrue(word in status[-1] or word in (plans[-1].reason or ""),
                            f"{word!r} is not in the refusal: {status[-1]!r} / {plans[-1].reason!r}")
        self.assertFalse([p for p in plans if p.plan_found], "a plan was made on ground the map cannot vouch for")
        self.assertFalse(trajectories, "a whole-body trajectory was sent to the robot")
        self.assertFalse(reports, "a trajectory was executed")
        self._soles_at(buffer, scenario.start, 0.01, "the start")

    def _soles_at(self, buffer, stance, tolerance, where):
        for link, foot in (("l_sole", stance.left), ("r_sole", stance.right)):
            t = buffer.lookup_transform("map", link, rospy.Time(0), rospy.Duration(5.0)).transform.translation
            self.assertLess(np.hypot(t.x - foot.x, t.y - foot.y), tolerance, f"{link} is not at {where}")


if __name__ == "__main__":
    rostest.rosrun("friction_walk", "bringup_lab_cloth", BringupTest, sys.argv)
