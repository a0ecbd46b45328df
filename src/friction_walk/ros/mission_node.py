"""The mission: look around, then ask the footstep planner for a plan from the robot's stance to a
goal stance; the planner publishes the plan, the whole-body planner turns it into a trajectory, the
robot (or the sim) executes it.

Goal: ``~goal`` ([xl, yl, yawl, xr, yr, yawr], map frame) or the goal of ``~scenario``; a new goal
may come any time on ``/mission/goal`` (friction_walk/FootstepStance, both feet). The start is the
robot's sole frames from tf (map -> l_sole / r_sole), or ``~scenario``'s start before tf has them.

Each attempt at a goal:

1. **Head scan.** One camera view does not show both the ground at the feet and the goal. The
   neck is sent through the pitches of ``~head_scan`` (default config/world.yaml ``head_scan``:
   first at the feet, then ahead) on ``/head_trajectory`` (trajectory_msgs/JointTrajectory of
   ``neck_pitch``, at ``~head_speed`` rad/s). At each pitch the node waits until ``/joint_states``
   says the neck is there (within ``~head_tolerance``, then ``~head_settle`` s), then until the
   planner's map (``/footstep_planner/map_info``) holds a cloud stamped since: that view is in.
   Afterwards the neck goes back to where it was (the posture the whole-body trajectory starts
   from) and the node checks that every view is still held. ``~scan_timeout`` [s] bounds each wait.
2. **Plan** on ``/footstep_planner/plan``.

A failed attempt (no plan, no answer, a view that never reached the map) is retried with a new
head scan after ``~retry_period`` s, ``~max_attempts`` times in all. ``/mission/status``
(std_msgs/String, latched) says what is happening in one line; failures start with "failed".
"""

from __future__ import annotations

import math
import threading

import numpy as np
import rospy
import tf2_ros
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from friction_walk.msg import FootstepStance, FrictionMapInfo
from friction_walk.ros.params import ParameterError, get_param, run_node
from friction_walk.scenario import FootPose, Stance, load_scenario
from friction_walk.sim.world_config import load_world_config
from friction_walk.srv import PlanFootsteps

NECK = "neck_pitch"


def _pose2d(p: FootPose):
    from geometry_msgs.msg import Pose2D

    return Pose2D(x=p.x, y=p.y, theta=p.yaw)


class ScanFailed(Exception):
    """A head scan that could not be completed (the reason is the message)."""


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
        self.max_attempts = get_param("~max_attempts", 3, lambda n: n >= 1, ">= 1")
        self.scan = [float(p) for p in get_param("~head_scan", list(load_world_config().head_scan),
                                                 lambda s: all(isinstance(p, (int, float)) for p in s),
                                                 "a list of neck pitches [rad]")]
        self.head_speed = get_param("~head_speed", 0.8, lambda v: v > 0, "> 0 rad/s")
        self.head_tolerance = get_param("~head_tolerance", 0.03, lambda v: v > 0, "> 0 rad")
        self.head_settle = get_param("~head_settle", 0.3, lambda v: v >= 0, ">= 0 s")
        self.scan_timeout = get_param("~scan_timeout", 60.0, lambda v: v > 0, "> 0 s")
        self.tf = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self.pub_status = rospy.Publisher("/mission/status", String, queue_size=1, latch=True)
        self.pub_head = rospy.Publisher("/head_trajectory", JointTrajectory, queue_size=1)
        self._state = threading.Condition()
        self._neck: tuple[float, float] | None = None  # (stamp, angle) of the newest joint state
        self._map_stamps: tuple[float, ...] = ()
        self._new_goal = threading.Event()
        self._new_goal.set()
        rospy.Subscriber("/mission/goal", FootstepStance, self._on_goal, queue_size=1)
        rospy.Subscriber("/joint_states", JointState, self._on_joints, queue_size=1)
        rospy.Subscriber("/footstep_planner/map_info", FrictionMapInfo, self._on_map, queue_size=5)

    # -- inputs ------------------------------------------------------------------------------------
    def _on_goal(self, msg: FootstepStance) -> None:
        if not (msg.left_in_contact and msg.right_in_contact):
            rospy.logerr("mission: a goal stance needs both feet; dropped")
            return
        self.goal = Stance(FootPose(msg.left.x, msg.left.y, msg.left.theta),
                           FootPose(msg.right.x, msg.right.y, msg.right.theta))
        self._new_goal.set()

    def _on_joints(self, msg: JointState) -> None:
        if NECK in msg.name and len(msg.position) == len(msg.name):
            with self._state:
                self._neck = (msg.header.stamp.to_sec(), float(msg.position[msg.name.index(NECK)]))
                self._state.notify_all()

    def _on_map(self, msg: FrictionMapInfo) -> None:
        with self._state:
            self._map_stamps = tuple(s.to_sec() for s in msg.cloud_stamps)
            self._state.notify_all()

    def _wait(self, ready, timeout: float) -> bool:
        """Wait (ROS time) until ``ready()`` holds (checked under the state lock)."""
        deadline = rospy.get_time() + timeout
        with self._state:
            while not ready():
                if rospy.is_shutdown() or rospy.get_time() > deadline:
                    return False
                self._state.wait(0.1)
        return True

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

    # -- head scan ---------------------------------------------------------------------------------
    def _move_head(self, pitch: float) -> float:
        """Send the neck to ``pitch`` and wait until it is there; returns the stamp it settled at."""
        if not self._wait(lambda: self._neck is not None, self.scan_timeout):
            raise ScanFailed(f"no /joint_states with {NECK} within {self.scan_timeout:.0f} s (is the robot running?)")
        if not self._wait(lambda: self.pub_head.get_num_connections() > 0, self.scan_timeout):
            raise ScanFailed(f"nobody executes /head_trajectory (is the robot running?) within {self.scan_timeout:.0f} s")
        with self._state:
            now = self._neck[1]
        duration = max(0.5, abs(pitch - now) / self.head_speed)
        msg = JointTrajectory(joint_names=[NECK], points=[
            JointTrajectoryPoint(positions=[now], time_from_start=rospy.Duration(0.0)),
            JointTrajectoryPoint(positions=[pitch], time_from_start=rospy.Duration.from_sec(duration))])
        msg.header.stamp = rospy.Time.now()
        self.pub_head.publish(msg)
        start = rospy.get_time()
        arrived: list[float] = []  # the stamp since which the neck has been within tolerance

        def there() -> bool:
            t, angle = self._neck
            if t < start + duration or abs(angle - pitch) > self.head_tolerance:
                arrived.clear()
                return False
            if not arrived:
                arrived.append(t)
            return t >= arrived[0] + self.head_settle

        if not self._wait(there, duration + self.scan_timeout):
            with self._state:
                angle = self._neck[1]
            raise ScanFailed(f"the neck did not reach pitch {pitch:.2f} rad (it is at {angle:.2f} rad)")
        with self._state:
            return self._neck[0]

    def _head_scan(self) -> list[tuple[float, float]]:
        """The scan of the module docstring; returns the stamp span the neck held each view."""
        if not self.scan:  # no scan configured: any cloud in the map will do
            if not self._wait(lambda: bool(self._map_stamps), self.scan_timeout):
                raise ScanFailed(f"no friction cloud reached the planner's map within {self.scan_timeout:.0f} s "
                                 "(is perception running?)")
            return []
        self._wait(lambda: self._neck is not None, self.scan_timeout)
        home = self._neck[1] if self._neck is not None else None
        views = []
        for i, pitch in enumerate(self.scan):
            self._say(f"head scan: view {i + 1}/{len(self.scan)}, neck pitch {pitch:.2f} rad")
            since = self._move_head(pitch)
            if not self._wait(lambda: any(s >= since for s in self._map_stamps), self.scan_timeout):
                raise ScanFailed(f"no friction cloud of view {i + 1} (neck pitch {pitch:.2f} rad) reached the "
                                 f"planner's map within {self.scan_timeout:.0f} s (is perception running?)")
            with self._state:
                views.append((since, self._neck[0]))
        if home is not None and abs(home - self.scan[-1]) > self.head_tolerance:
            self._move_head(home)
        with self._state:
            stamps = self._map_stamps
        lost = [i + 1 for i, (a, b) in enumerate(views) if not any(a <= s <= b for s in stamps)]
        if lost:
            raise ScanFailed(f"view(s) {', '.join(map(str, lost))} left the planner's map before planning "
                             "(raise the footstep planner's ~map_max_clouds or ~map_max_age)")
        return views

    # -- the mission -------------------------------------------------------------------------------
    def _attempt(self, plan, goal: Stance, k: int) -> str:
        """One head scan and plan; returns '' when planned, else why not."""
        start = self._stance()
        if start is None:
            return "the robot's stance is unknown (no tf map -> l_sole / r_sole and no ~scenario)"
        try:
            views = self._head_scan()
        except ScanFailed as exc:
            return f"head scan: {exc}"
        if views:
            self._say(f"head scan done: {len(views)} views in the map; planning (attempt {k}/{self.max_attempts})")
        try:
            res = plan(_pose2d(start.left), _pose2d(start.right), _pose2d(goal.left), _pose2d(goal.right)).plan
        except rospy.ServiceException as exc:
            return f"the planner did not answer ({exc})"
        if not res.plan_found:
            return res.reason
        self._say(f"planned {len(res.stances)} stances to ({np.mean([goal.left.x, goal.right.x]):.2f}, "
                  f"{np.mean([goal.left.y, goal.right.y]):.2f})")
        return ""

    def spin(self) -> None:
        rospy.wait_for_service("/footstep_planner/plan")
        plan = rospy.ServiceProxy("/footstep_planner/plan", PlanFootsteps)
        while not rospy.is_shutdown():
            if not self._new_goal.wait(0.5):
                continue
            self._new_goal.clear()
            goal = self.goal
            for k in range(1, self.max_attempts + 1):
                why = self._attempt(plan, goal, k)
                if not why or rospy.is_shutdown():
                    break
                if k == self.max_attempts:
                    self._say(f"failed: no plan after {k} attempts: {why}")
                    break
                self._say(f"failed (attempt {k}/{self.max_attempts}): {why}; retrying with a new head scan "
                          f"in {self.retry:.1f} s")
                rospy.sleep(self.retry)
                if self._new_goal.is_set():
                    break  # a new goal replaces this one


def main() -> None:
    run_node("mission", MissionNode, lambda node: node.spin())
