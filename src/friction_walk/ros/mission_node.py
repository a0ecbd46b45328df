"""The mission: ask the footstep planner for a plan from the robot's stance to a goal stance once
perception has produced a friction cloud; the planner publishes the plan, the whole-body planner
turns it into a trajectory, the robot (or the sim) executes it.

Goal: ``~goal`` ([xl, yl, yawl, xr, yr, yawr], map frame) or the goal of ``~scenario``; a new goal
may come any time on ``/mission/goal`` (friction_walk/FootstepStance, both feet). The start is the
robot's sole frames from tf (map -> l_sole / r_sole), or ``~scenario``'s start before tf has them.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from std_msgs.msg import String

from friction_walk.msg import FootstepStance
from friction_walk.ros.params import ParameterError, get_param, run_node
from friction_walk.scenario import FootPose, Stance, load_scenario
from friction_walk.srv import PlanFootsteps


def _pose2d(p: FootPose):
    from geometry_msgs.msg import Pose2D

    return Pose2D(x=p.x, y=p.y, theta=p.yaw)


class MissionNode:
    def __init__(self) -> None:
        path = get_param("~scenario", "")
        scenario = load_scenario(path) if path else None
        goal = get_param("~goal", [], lambda g: len(g) in (0, 6), "[xl, yl, yawl, xr, yr, yawr]")
        if goal:
            self.goal = Stance(FootPose(*goal[:3]), FootPose(*goal[3:]))
        elif scenario is not None:
            self.goal = scenario.goal
        else:
            raise ParameterError("set ~goal [xl, yl, yawl, xr, yr, yawr] or ~scenario")
        self.fallback_start = scenario.start if scenario is not None else None
        self.frame = get_param("~frame_id", "map")
        self.retry = get_param("~retry_period", 2.0, lambda t: t > 0, "> 0 s")
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self.pub_status = rospy.Publisher("/mission/status", String, queue_size=1, latch=True)
        self._new_goal = threading.Event()
        self._new_goal.set()
        rospy.Subscriber("/mission/goal", FootstepStance, self._on_goal, queue_size=1)

    def _on_goal(self, msg: FootstepStance) -> None:
        if not (msg.left_in_contact and msg.right_in_contact):
            rospy.logerr("mission: a goal stance needs both feet; dropped")
            return
        self.goal = Stance(FootPose(msg.left.x, msg.left.y, msg.left.theta),
                           FootPose(msg.right.x, msg.right.y, msg.right.theta))
        self._new_goal.set()

    def _stance(self) -> Stance | None:
        feet = []
        for link in ("l_sole", "r_sole"):
            try:
                t = self.tf.lookup_transform(self.frame, link, rospy.Time(0), rospy.Duration(0.5))
            except tf2_ros.TransformException:
                return self.fallback_start
            q = t.transform.rotation
            yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
            feet.append(FootPose(t.transform.translation.x, t.transform.translation.y, yaw))
        return Stance(*feet)

    def _say(self, text: str) -> None:
        (rospy.loginfo if not text.startswith("failed") else rospy.logwarn)("mission: %s", text)
        self.pub_status.publish(String(data=text))

    def spin(self) -> None:
        rospy.wait_for_service("/footstep_planner/plan")
        plan = rospy.ServiceProxy("/footstep_planner/plan", PlanFootsteps)
        while not rospy.is_shutdown():
            if not self._new_goal.wait(0.5):
                continue
            start = self._stance()
            if start is None:
                rospy.sleep(self.retry)
                continue
            g = self.goal
            try:
                res = plan(_pose2d(start.left), _pose2d(start.right), _pose2d(g.left), _pose2d(g.right)).plan
            except rospy.ServiceException as exc:
                self._say(f"failed: the planner did not answer ({exc})")
                rospy.sleep(self.retry)
                continue
            if res.plan_found:
                self._new_goal.clear()
                self._say(f"planned {len(res.stances)} stances to ({np.mean([g.left.x, g.right.x]):.2f}, "
                          f"{np.mean([g.left.y, g.right.y]):.2f})")
            elif res.reason.startswith("no /friction/cloud"):
                rospy.sleep(self.retry)  # perception has not produced a cloud yet
            else:
                self._new_goal.clear()
                self._say(f"failed: {res.reason}")


def main() -> None:
    run_node("mission", MissionNode, lambda node: node.spin())
