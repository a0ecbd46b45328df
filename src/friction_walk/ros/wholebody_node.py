"""The whole-body planner as a ROS node: a footstep plan in, a joint trajectory out.

Subscribes ``/footstep_plan`` (friction_walk/FootstepPlan, as the footstep planner node publishes
it); for each found plan runs optimization → interpolation → stabilization in a worker thread and
publishes ``/whole_body_trajectory`` (trajectory_msgs/JointTrajectory, times from the plan's start)
and a one-line status on ``/whole_body_status`` ("ok: ..." or "failed: <reason>"). The collision
environment is the scenario's floor and obstacles (``~scenario``) or the floor alone.
"""

from __future__ import annotations

import threading

import rospy
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from friction_walk.errors import FrictionWalkError
from friction_walk.msg import FootstepPlan as FootstepPlanMsg
from friction_walk.planning.footsteps import FootPlacement, FootstepPlan, PlannedStance
from friction_walk.ros.conversions import trajectory_to_msg
from friction_walk.ros.params import get_param, run_node
from friction_walk.scenario import load_scenario


def plan_from_msg(msg: FootstepPlanMsg) -> FootstepPlan:
    stances = []
    for s in msg.stances:
        left = FootPlacement(s.left.x, s.left.y, s.left.theta) if s.left_in_contact else None
        right = FootPlacement(s.right.x, s.right.y, s.right.theta) if s.right_in_contact else None
        stances.append(PlannedStance(left, right, (float(s.timing[0]), float(s.timing[1]))))
    return FootstepPlan(msg.plan_found, tuple(stances), msg.cost, msg.epsilon, msg.expansions, msg.planning_time,
                        msg.reason)


class WholeBodyNode:
    def __init__(self) -> None:
        from friction_walk.wholebody.pipeline import WholeBodyPlanner

        path = get_param("~scenario", "")
        scenario = load_scenario(path) if path else None
        self.planner = WholeBodyPlanner(scenario=scenario)
        self.pub_traj = rospy.Publisher("/whole_body_trajectory", JointTrajectory, queue_size=1, latch=True)
        self.pub_status = rospy.Publisher("/whole_body_status", String, queue_size=1, latch=True)
        self._pending: FootstepPlanMsg | None = None
        self._event = threading.Condition()
        rospy.Subscriber("/footstep_plan", FootstepPlanMsg, self._on_plan, queue_size=1)
        threading.Thread(target=self._run, name="wholebody", daemon=True).start()
        rospy.loginfo("wholebody: ready (collision environment: %s)", path or "the floor")

    def _on_plan(self, msg: FootstepPlanMsg) -> None:
        with self._event:
            self._pending = msg  # newest wins
            self._event.notify()

    def _run(self) -> None:
        while not rospy.is_shutdown():
            with self._event:
                while self._pending is None and not rospy.is_shutdown():
                    self._event.wait(0.5)
                msg, self._pending = self._pending, None
            if msg is not None:
                self._plan(msg)

    def _plan(self, msg: FootstepPlanMsg) -> None:
        if not msg.plan_found:
            self._status(f"failed: the footstep plan has no solution ({msg.reason})")
            return
        try:
            result = self.planner.plan(plan_from_msg(msg))
        except FrictionWalkError as exc:
            self._status(f"failed: {exc}")
            return
        self.pub_traj.publish(trajectory_to_msg(result.trajectory, rospy.Time.now()))
        self._status(f"ok: trajectory of {result.duration:.1f} s, {len(result.times)} points, "
                     f"cost {result.cost:.0f}, RCOF {result.rcof:.3f}, stabilized={result.stabilized}")

    def _status(self, text: str) -> None:
        (rospy.loginfo if text.startswith("ok") else rospy.logerr)("wholebody: %s", text)
        self.pub_status.publish(String(data=text))


def main() -> None:
    run_node("wholebody_planner", WholeBodyNode)
